# What a decade of rate moves the stress curve at alpha 40 (issue 26's accuracy front: a step's error must
# stay below a tenth of it), on the packing of campaigns/step-alpha40.yaml, imported from its store (run
# that campaign first): mu = 10 and mu = 0.1 at rates 1e-5 (the step study's) and 1e-6, default step, to
# strain 2e-3; mu = 10 at 1e-6 with half and four times the default step, and at 1e-7. `campaign report` reads the
# 1e-5 ramps against the 1e-6 ones (mu = 10: every ramp against the 1e-7 one).
#   rodpack campaign run    campaigns/step-alpha40-rate.yaml --workers 2
#   rodpack campaign report campaigns/step-alpha40-rate.yaml
# Results: docs/accuracy.md, "The step's accuracy front at alpha 10 and 40".
name: step-alpha40-rate
store: ../runs/step-alpha40-rate
backend: cpu
precision: f64
packing: { from: ../runs/step-alpha40/jobs/d7466e037ea604df.h5, fire_tolerance: 1.0e-6, box_rule: small_rods }
law: { mu: [10, 0.1] }
protocols:
  - kind: ramp
    strain_rate: [1.0e-5, 1.0e-6]
    final_strain: 2.0e-3
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
  # the step's error at the slower rate, mu = 10: against half the default step at 1e-6, the group's
  # reference (the default step's ramp at 1e-6 is the protocol above's)
  - kind: ramp
    law: { mu: 10 }
    strain_rate: 1.0e-6
    time_step_over_default: [0.5, 4.0]
    final_strain: 2.0e-3
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
  # what a decade of rate moves the curve at 1e-6, mu = 10: 1e-7 (about 25 minutes on two threads here)
  - kind: ramp
    law: { mu: 10 }
    strain_rate: 1.0e-7
    final_strain: 2.0e-3
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
