# The frictional quasistatic shear (issue 23) against the MD ramps it replaces, at alpha 10, on one packing
# (the packing of accuracy-alpha10.yaml: alpha 10, phi 0.44, 870 rods, FIRE 1e-8; its jobs here that are
# also there have the same ids):
#   g_inf (mu = 10):         zero rate (logarithmic increments from 1e-7, and every 1e-4 or 2.5e-5, to 1e-3)
#                            against ramps at 1e-6, 3e-7, 1e-7 (to 2e-3, as accuracy-alpha10.yaml)
#   the crossover (mu = 0.1): zero rate to 3e-2 (the strain accuracy-alpha10.yaml's report asked for), every 1e-3 or 2.5e-4
#                            against a ramp at 1e-6 to 3e-2
#   g_0:                     the frictionless quasistatic line
# The cost of each is in its job file (cost/), side by side. Results: docs/accuracy.md, "Frictional
# quasistatic at alpha 10". `campaign plan` gives the MD ramps' cost; a quasistatic job's is an estimate of
# FIRE iterations per increment, not a measurement.
#   rodpack campaign plan   campaigns/quasistatic-alpha10.yaml
#   rodpack campaign run    campaigns/quasistatic-alpha10.yaml --workers 2
#   rodpack campaign report campaigns/quasistatic-alpha10.yaml
name: quasistatic-alpha10
store: ../runs/quasistatic-alpha10
backend: cpu
precision: f64
packing: { n: auto, n_min: 300, alpha: 10.0, phi: 0.44, seed: 1, fire_tolerance: 1.0e-8, box_rule: small_rods }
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
    strain_step: [1.0e-3, 2.5e-4]
    final_strain: 3.0e-2
  - kind: ramp
    law: { mu: 10 }
    strain_rate: [1.0e-6, 3.0e-7, 1.0e-7]
    final_strain: 2.0e-3
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
  - kind: ramp
    law: { mu: 0.1 }
    strain_rate: 1.0e-6
    final_strain: 3.0e-2
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 30 }
