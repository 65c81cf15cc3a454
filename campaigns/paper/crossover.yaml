# The crossover law across pressure and rod length, and the paper's alpha-40 state point (issue 24), on the
# zero-rate route: every curve a frictional quasistatic start-up (strain increments, each relaxed by FIRE
# with the contact history carried; docs/model-notes.md), MD ramps only as the check.
#   rodpack campaign plan   campaigns/paper/crossover.yaml            # the jobs and the cost of each block
#   rodpack campaign run    campaigns/paper/crossover.yaml --workers 2
#   python -m rodpack.figures runs/paper-crossover --only 1,5,6,8,9    # figure 9: the crossover law
#
# Packings: alpha 10, 20 and 40 at target pressures from just above jamming to 1e-3 (reached by rescaling
# phi at fixed n, docs/model-notes.md "prepare: a target pressure"), so that packings of different alpha
# are matched by their distance to jamming; two seeds each; the small-rods box rule with n_min 300 (the
# boxes of the workstation study: N about 870 at alpha 10). alpha 40 adds 3e-4, the pressure of the paper's
# state point (phi 0.11 reached p 2.9e-4 at N 8724, docs/benchmarks.md). FIRE to 1e-8: the least pressure a
# packing counts as jammed at is 100 times the tolerance, 1e-6, ten times below the lowest target.
#
# On every packing: g_0 (the frictionless quasistatic line), g_inf (mu = 10, zero rate), and the friction
# sweep mu = 1e-4 ... 1 to 1.5 mu (six crossovers where gamma_c <= 0.25 mu; the estimate from the
# packings' forces puts it at 0.02-0.2 mu), 40 linear increments after logarithmic ones from 1e-8; mu = 1
# stops at 0.3 (six crossovers only near jamming: the analysis says so where it does not reach them).
# On one packing per alpha (seed 1; 1e-4 at alpha 10 and 20, the state point's 3e-4 at alpha 40) the strain
# cycle at gamma_0 = 1e-4, at mu = 1e-4 (loop visible: (g_inf/g_0)(gamma_c/gamma_0) of order 1) and the
# paper's 1e-5; and at alpha 10 and 40 the MD ramps at mu = 10 and 0.01 (rate 1e-6) beside the quasistatic
# curves, the check of the zero-rate route (docs/accuracy.md, "Frictional quasistatic at alpha 10").
#
# The plan: 212 jobs (20 packings; 170 before the small-mu sweep from 1e-10 at 1e-5 was added on 2026-12-24,
# 12 jobs, 9 min; 182 before the frictionless g_0 from 1e-10 at 1e-5 and 1e-4, 12 jobs, 99 min planned; 194
# before the rest of the 1e-5 sweep from 1e-10, 18 jobs), about 5.9 h of one core at 8.3e5 particle-steps/s when it had 170, a third of it the four
# MD ramps; the quasistatic blocks at the FIRE iterations per increment measured at alpha 5 and 10 (plan.rs:
# 250 with friction, 5000 without), the packings at 6 minimisations of 20000 iterations each. Measured on the
# shared 2-core VM, loaded: the alpha-10 packings took 8 to 47 minutes each (FIRE near jamming: 5e5
# iterations in one minimisation at 1e-5), several times the plan's 2 minutes.
name: paper-crossover
store: ../../runs/paper-crossover
backend: cpu
precision: f64
packing:
  - { name: alpha10, n: auto, n_min: 300, alpha: 10.0, pressure: [1.0e-5, 1.0e-4, 1.0e-3], seed: [1, 2], fire_tolerance: 1.0e-8, box_rule: small_rods }
  - { name: alpha20, n: auto, n_min: 300, alpha: 20.0, pressure: [1.0e-5, 1.0e-4, 1.0e-3], seed: [1, 2], fire_tolerance: 1.0e-8, box_rule: small_rods }
  - { name: alpha40, n: auto, n_min: 300, alpha: 40.0, pressure: [1.0e-5, 1.0e-4, 3.0e-4, 1.0e-3], seed: [1, 2], fire_tolerance: 1.0e-8, box_rule: small_rods }
protocols:
  # g_0
  - kind: quasistatic
    strain_step: 1.0e-4
    final_strain: 1.0e-3
  # g_inf, delta_t/gamma, g_s at zero rate
  - kind: quasistatic
    law: { mu: 10 }
    first_strain: 1.0e-7
    strain_steps_per_decade: 5
    strain_step: 1.0e-4
    final_strain: 1.0e-3
  # the friction sweep: a final strain and an increment per mu
  - kind: quasistatic
    law: { mu: [1.0e-4, 1.0e-3, 1.0e-2, 0.1, 1.0] }
    first_strain: 1.0e-8
    strain_steps_per_decade: 5
    strain_step: [3.75e-6, 3.75e-5, 3.75e-4, 3.75e-3, 7.5e-3]
    final_strain: [1.5e-4, 1.5e-3, 1.5e-2, 0.15, 0.3]
    pair: [mu, strain_step, final_strain]
  # the small-mu sweep nearest jamming from 1e-10: at 1e-5 the crossover of mu = 1e-4 and 1e-3 lies at
  # 1.6e-8 and 1.6e-7 (the estimate from the packing's forces, 1.6e-4 mu at alpha 10), at or below the
  # block above's first sample, so neither curve gave a modulus or a crossover (docs/paper.md). Below a
  # strain of about 1e-9 an increment loads the contacts by less than FIRE's 1e-8, so each increment is
  # relaxed to a hundredth of its own load (relative_tolerance, docs/model-notes.md); the block's first
  # four curves, run without it, were affine there (their ids are in the store, not in this file). The
  # larger mu were added the same day: the sweep above gives moduli above g_inf at 1e-5 for mu 0.01 and
  # 0.1 (its first increments' residual relaxing through the soft modes), so 1e-5 has its whole sweep here
  - kind: quasistatic
    law: { mu: [1.0e-4, 1.0e-3, 1.0e-2, 0.1, 1.0] }
    relative_tolerance: 0.01
    first_strain: 1.0e-10
    strain_steps_per_decade: 5
    strain_step: [3.75e-6, 3.75e-5, 3.75e-4, 3.75e-3, 7.5e-3]
    final_strain: [1.5e-4, 1.5e-3, 1.5e-2, 0.15, 0.3]
    pair: [mu, strain_step, final_strain]
    packings: [{ pressure: 1.0e-5 }]
  # the strain cycle, one packing per alpha
  - kind: quasistatic
    law: { mu: [1.0e-4, 1.0e-5] }
    strain_step: 5.0e-6
    final_strain: 1.0e-4
    cycles: 2
    packings: &one_per_alpha
      - { grid: [alpha10, alpha20], pressure: 1.0e-4, seed: 1 }
      - { grid: alpha40, pressure: 3.0e-4, seed: 1 }
  # the MD check at alpha 10 and 40
  - kind: ramp
    law: { mu: [10, 0.01] }
    strain_rate: 1.0e-6
    final_strain: [2.0e-3, 1.5e-2]
    pair: [mu, final_strain]
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 30 }
    packings:
      - { grid: alpha10, pressure: 1.0e-4, seed: 1 }
      - { grid: alpha40, pressure: 3.0e-4, seed: 1 }
  # g_0 nearest jamming by its linear response (added 2026-12-24): frictionless, logarithmic increments
  # from 1e-10, each relaxed to a hundredth of its load. The g_0 block's increments of 1e-4 rearrange the
  # packings at 1e-5 and 1e-4 in their first increment, and the linear response by conjugate gradients
  # did not settle at 1e-5 (docs/paper.md)
  - kind: quasistatic
    relative_tolerance: 0.01
    first_strain: 1.0e-10
    strain_steps_per_decade: 5
    strain_step: 1.0e-7
    final_strain: 1.0e-6
    packings: [{ pressure: 1.0e-5 }, { pressure: 1.0e-4 }]
