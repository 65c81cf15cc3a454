# How long a step the contact law takes at alpha 40 (issue 26: the accuracy front of a default step from the
# packing's network), beside campaigns/step-alpha10.yaml. One packing near the paper's alpha-40 state point
# (phi 0.11, n: auto with the small-rods box rule; FIRE to 1e-6, the residual being the same start for every
# ramp), ramped at rate 1e-5 to strain 2e-3 at 0.5 ... 4 times the default step and at 32 and 16 steps per
# period of the packing's stiffest mode, for infinite friction, sliding (mu = 0.1) and the dashpot-dominated
# viscous law (mu = 0, c_t = 2). `campaign report` reads each step's error against half the default step
# (steps above the measured stability limit are refused); campaigns/step-alpha40-rate.yaml, on the same
# packing, what a decade of rate moves the curve at this rate. Run this file first:
#   rodpack campaign run    campaigns/step-alpha40.yaml --workers 2
#   rodpack campaign report campaigns/step-alpha40.yaml
# Results: docs/accuracy.md, "The step's accuracy front at alpha 10 and 40".
name: step-alpha40
store: ../runs/step-alpha40
backend: cpu
precision: f64
packing: { n: auto, n_min: 300, alpha: 40.0, phi: 0.11, seed: 1, fire_tolerance: 1.0e-6, box_rule: small_rods }
law: { mu: [10, 0.1] }
protocols:
  - kind: ramp
    strain_rate: 1.0e-5
    time_step_over_default: [0.5, 1.0, 2.0, 4.0]
    time_step_per_period: [32, 16]
    final_strain: 2.0e-3
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
  - kind: ramp
    law: { mu: 0, c_t: 2.0 }
    strain_rate: 1.0e-5
    time_step_over_default: [0.5, 1.0, 2.0, 4.0]
    time_step_per_period: [32, 16]
    final_strain: 2.0e-3
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
