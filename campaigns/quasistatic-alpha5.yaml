# The frictional quasistatic shear (issue 23) against the MD ramps it replaces, at alpha 5, on one packing
# (the quickstart's first: alpha 5, phi 0.6, 700 rods, FIRE 1e-8); the alpha-10 twin is
# quasistatic-alpha10.yaml, whose fixed-window g_inf was rate-converged to six digits by 1e-6:
#   g_inf (mu = 10):          zero rate (logarithmic increments from 1e-7, and every 1e-4 or 2.5e-5, to 1e-3)
#                             against ramps at 1e-6 and 3e-7 (to 2e-3)
#   the crossover (mu = 0.1): zero rate to 3e-2 every 2.5e-4, against a ramp at 1e-6 to 3e-2
#   g_0:                      the frictionless quasistatic line
# Results: docs/accuracy.md, "Frictional quasistatic at alpha 5"; the curves in docs/quasistatic-alpha5.csv.
#   rodpack campaign run    campaigns/quasistatic-alpha5.yaml --workers 2
#   rodpack campaign report campaigns/quasistatic-alpha5.yaml
name: quasistatic-alpha5
store: ../runs/quasistatic-alpha5
backend: cpu
precision: f64
packing: { n: 700, alpha: 5.0, phi: 0.6, seed: 1, fire_tolerance: 1.0e-8 }
protocols:
  - kind: quasistatic
    strain_step: 1.0e-4
    final_strain: 1.0e-3
  - kind: quasistatic
    law: { mu: 10 }
    first_strain: 1.0e-7
    strain_steps_per_decade: 5
    strain_step: [1.0e-4, 2.5e-5]
    final_strain: 1.0e-3
  - kind: quasistatic
    law: { mu: 0.1 }
    first_strain: 1.0e-7
    strain_steps_per_decade: 5
    strain_step: 2.5e-4
    final_strain: 3.0e-2
  - kind: ramp
    law: { mu: 10 }
    strain_rate: [1.0e-6, 3.0e-7]
    final_strain: 2.0e-3
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
  - kind: ramp
    law: { mu: 0.1 }
    strain_rate: 1.0e-6
    final_strain: 3.0e-2
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 30 }
