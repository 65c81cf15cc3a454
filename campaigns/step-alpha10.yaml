# How long a step the contact law really takes, at alpha 10 (issue 13: more strain per step). The packing of
# campaigns/accuracy-alpha10.yaml, imported from its store (run that campaign first), ramped at rate 1e-5 to
# strain 2e-3 at 0.5 ... 8 times the default step and at 32 and 16 steps per period of the packing's stiffest
# mode, with infinite friction, with sliding (mu = 0.1), and with the dashpot-dominated viscous law (mu = 0,
# c_t = 2). Steps above the stability limit measured on the packing's contact network are refused when the job
# starts (the c_t = 2 law at 6 and 8 times its default):
#   rodpack campaign run    campaigns/step-alpha10.yaml --workers 2
#   rodpack campaign report campaigns/step-alpha10.yaml
# Results: docs/accuracy.md, "Longer steps".
name: step-alpha10
store: ../runs/step-alpha10
backend: cpu
precision: f64
packing: { from: ../runs/accuracy-alpha10/jobs/9ece29b660fcc77b.h5, fire_tolerance: 1.0e-8, box_rule: small_rods }
law: { mu: [10, 0.1] }
protocols:
  - kind: ramp
    strain_rate: 1.0e-5
    time_step_over_default: [0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0]
    time_step_per_period: [32, 16]
    final_strain: 2.0e-3
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
  - kind: ramp
    law: { mu: 0, c_t: 2.0 }
    strain_rate: 1.0e-5
    time_step_over_default: [0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0]
    time_step_per_period: [32, 16]
    final_strain: 2.0e-3
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
