# Is a strain rate of 1e-4 slow enough? The packing of accuracy.yaml at its tightest FIRE tolerance, ramped at
# 1e-4 and at 1e-5 with the default step (about 2 minutes; the 1e-5 ramp is 90 % of it). docs/accuracy.md.
#   rodpack campaign run    campaigns/accuracy-rate.yaml --workers 2
#   rodpack campaign report campaigns/accuracy-rate.yaml
name: accuracy-rate
store: ../runs/accuracy-rate
backend: cpu
precision: f64
packing: { n: 200, alpha: 2.0, phi: 0.7, seed: 1, fire_tolerance: 1.0e-10 }
law: { mu: 0.1 }
protocols:
  - kind: ramp
    strain_rate: [1.0e-4, 1.0e-5]
    final_strain: 0.05
    sampling: { smallest_strain: 1.0e-4, per_decade: 5, linear: 20 }
