# The energy budget of the friction sweep at deep overlaps (docs/paper.md, "The energy budget of the friction
# sweep"; docs/accuracy.md, "The energy budget at deep overlaps"): the workstation study's frictional ramps at
# mu = 1e-5 and 1e-3 on its over-compressed alpha-20 packings (phi 0.26 and 0.29, largest delta/d_ij 0.67 and
# 0.89), whose balance (W - dE - D)/W missed by -2.0 and -34, at the default step, a half and a quarter of it.
# The packing rule, the rate, the final strain and the sampling are campaigns/paper/workstation.yaml's, so the
# packings have its ids (though the current FIRE relaxes them to other configurations than that store's:
# docs/accuracy.md). The ramps at time_step_over_default 1.0 run at the default step, as the
# workstation's, but the key is part of their ids (schemas/campaign.md), so they are new jobs, not its.
# Cut: with both packings and both frictions `plan` gave 14 jobs, 1.88e6 steps, about 103 min at one worker on
# the shared 2-core VM (5.975e5 particle-steps/s). Run first on phi 0.29 alone (the worse balance; 7 jobs, 54 min
# planned, 38.6 min measured), then phi 0.26 at mu = 1e-5 only (the second block, 4 jobs, 19.3 min; `packings`
# keeps the ids).
#   rodpack campaign plan campaigns/budget-alpha20.yaml
#   rodpack campaign run  campaigns/budget-alpha20.yaml --workers 1
name: budget-alpha20
store: ../runs/budget-alpha20
backend: auto
precision: f64
packing:
  - { n: auto, n_min: 300, alpha: 20.0, phi: [0.26, 0.29], seed: 1, fire_tolerance: 1.0e-8, box_rule: small_rods }
protocols:
  # the friction sweep's ramps (workstation.yaml, figure 5) at mu <= 1e-3, at three steps
  - kind: ramp
    packings: { phi: 0.29 }
    law: { mu: [1.0e-5, 1.0e-3] }
    strain_rate: 1.0e-5
    final_strain: 1.0e-2
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
    time_step_over_default: [1.0, 0.5, 0.25]
  # the same at phi 0.26, mu = 1e-5 only
  - kind: ramp
    packings: { phi: 0.26 }
    law: { mu: 1.0e-5 }
    strain_rate: 1.0e-5
    final_strain: 1.0e-2
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
    time_step_over_default: [1.0, 0.5, 0.25]
