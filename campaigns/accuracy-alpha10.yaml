# Accuracy in the paper's regime, at alpha 10: is workstation.yaml's rate slow enough, and what do the
# paper's 1e-7 and a smaller step change? One packing of workstation.yaml (alpha 10, phi 0.44, its box:
# n: auto, small-rods box rule, 870 rods; FIRE 1e-8), and on it
#   g_inf (mu = 10):        rates 1e-6, 3e-7, 1e-7 (workstation.yaml: 5e-7), and at 1e-6 the step halved and quartered
#   the crossover (mu = 0.1): rates 1e-6, 3e-7 to strain 2e-3 (about 6 crossover strains)
#   g_0:                    the quasistatic line, and the mu = 0 ramp at 1e-6 against it (the paper's own check)
#   the loop (mu = 1e-5, gamma_0 = 1e-4): gamma_0 omega = 1e-6 and 3e-7
# 1 packing and 11 shear jobs, about 3.3e9 particle-steps by `campaign plan`: 70 min on one core at the
# 7.8e5 particle-steps/s of docs/benchmarks.md, about 40 min with 2 workers (the 1e-7 ramp is a third of it).
# The FIRE tolerance is not varied here: docs/accuracy.md measured it at alpha 2 (1e-6 within 1e-5 of 1e-10
# on the modulus). Results: docs/accuracy.md, "Alpha 10, the paper's regime".
#   rodpack campaign run    campaigns/accuracy-alpha10.yaml --workers 2
#   rodpack campaign report campaigns/accuracy-alpha10.yaml
name: accuracy-alpha10
store: ../runs/accuracy-alpha10
backend: cpu
precision: f64
packing: { n: auto, n_min: 300, alpha: 10.0, phi: 0.44, seed: 1, fire_tolerance: 1.0e-8, box_rule: small_rods }
protocols:
  - kind: quasistatic
    strain_step: 1.0e-4
    final_strain: 1.0e-3
  - kind: ramp
    law: { mu: 10 }
    strain_rate: [1.0e-6, 3.0e-7, 1.0e-7]
    final_strain: 2.0e-3
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
  - kind: ramp
    law: { mu: 10 }
    strain_rate: 1.0e-6
    time_step_over_default: [0.5, 0.25]
    final_strain: 2.0e-3
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
  - kind: ramp
    law: { mu: 0.1 }
    strain_rate: [1.0e-6, 3.0e-7]
    final_strain: 2.0e-3
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
  - kind: ramp
    law: { mu: 0 }
    strain_rate: 1.0e-6
    final_strain: 1.0e-3
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
  - kind: oscillate
    law: { mu: 1.0e-5 }
    amplitude: 1.0e-4
    strain_rate: [1.0e-6, 3.0e-7]
    cycles: 3
    samples_per_cycle: 64
