# The zero-rate route at small friction (issue 23's validation at mu = 1e-3 and 1e-2), on the packing of
# quasistatic-alpha10.yaml (alpha 10, phi 0.44, 870 rods; same store, so the packing is reused): the
# frictional quasistatic start-up to about six crossovers against the slowest affordable MD ramp, its cost
# beside it. The crossover estimate of the packing's forces is 0.024 mu (the measured 0.038 mu at mu = 0.1).
#   rodpack campaign run  campaigns/quasistatic-alpha10-friction.yaml --workers 1
# Results: docs/accuracy.md, "Frictional quasistatic at alpha 10, small friction".
name: quasistatic-alpha10-friction
store: ../runs/quasistatic-alpha10
backend: cpu
precision: f64
packing: { n: auto, n_min: 300, alpha: 10.0, phi: 0.44, seed: 1, fire_tolerance: 1.0e-8, box_rule: small_rods }
protocols:
  - kind: quasistatic
    law: { mu: [1.0e-3, 1.0e-2] }
    first_strain: 1.0e-8
    strain_steps_per_decade: 5
    strain_step: [1.0e-5, 1.0e-4]
    final_strain: [3.0e-4, 3.0e-3]
    pair: [mu, strain_step, final_strain]
  - kind: ramp
    law: { mu: [1.0e-3, 1.0e-2] }
    strain_rate: [1.0e-7, 1.0e-6]
    final_strain: [3.0e-4, 3.0e-3]
    pair: [mu, strain_rate, final_strain]
    sampling: { smallest_strain: 1.0e-7, per_decade: 10, linear: 30 }
