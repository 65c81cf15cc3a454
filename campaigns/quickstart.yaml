# A small campaign that runs in about a minute on a laptop CPU (once `campaign run` exists):
# two packings of short rods, a friction sweep with start-up ramps, one oscillation, and the
# frictionless quasistatic reference. `rodpack campaign plan campaigns/quickstart.yaml` shows the jobs.
name: quickstart
store: ../runs/quickstart
backend: cpu
precision: f64
packing:
  n: 150
  alpha: 1.0
  phi: 0.76
  seed: [1, 2]
  fire_tolerance: 1.0e-10
law:
  mu: [0.05, 0.5, inf]
  c_t: 0.05
protocols:
  - kind: ramp
    strain_rate: 1.0e-4
    final_strain: 0.02
    sampling: { smallest_strain: 1.0e-5, per_decade: 5, linear: 20 }
  - kind: oscillate
    amplitude: 1.0e-3
    strain_rate: 1.0e-4
    cycles: 3
    samples_per_cycle: 32
  - kind: quasistatic
    strain_step: 1.0e-4
    final_strain: 2.0e-3
