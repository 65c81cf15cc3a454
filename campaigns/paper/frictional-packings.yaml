# Packings jammed with friction, below z = 8: the paper's open question (issue 25). The paper fits
# g_inf ~ (z - z_0) on frictionless packings (z > 8) and extrapolates z_0 (6 to 6.5); packings jammed with
# the frictional law on reach lower z, and put measured points where the paper has only its line.
#   rodpack campaign plan   campaigns/paper/frictional-packings.yaml
#   rodpack campaign run    campaigns/paper/frictional-packings.yaml --workers 2
#   cd python && python3 ../scripts/frictional_packings.py         # docs/frictional-packings.csv
#
# Packings: alpha 10 and 20, preparation mu 0 and 1e-3 ... 1, two seeds, compressed
# from random sequential addition at a quarter of phi by MD with the law on (docs/model-notes.md,
# "Frictional preparation") to a target pressure, then relaxed with the springs kept. phi is only the box
# rule's volume fraction here (n: auto at it; above the largest phi a packing reaches, the crossover study's
# 0.431 at alpha 10 and 0.257 at alpha 20 at 1e-3): the compression stops at the pressure.
#   mu = 0 is this protocol's own frictionless limit (the same MD compression, dashpots on, no spring),
#   beside the crossover study's frictionless packings (FIRE from random centres, phi rescaled to the
#   pressure: campaigns/paper/crossover.yaml, the same n, box rule and pressures). The two differ as
#   protocols do: the first packing here (mu = 1e-3, alpha 10, 1e-3) reached phi 0.4416 where the crossover
#   study's FIRE packings reached 0.431 at the same pressure, so the friction's effect is read against mu = 0
#   of the same protocol, and the protocol's against the crossover study.
#   The rate follows the pressure: the compression's dynamic stress (dashpot forces c_n eps_dot |D| with
#   |D| up to a rod length) must stay well below the contact forces of the target (f_n ~ p l / (z phi)):
#   at alpha 10 and eps_dot = 1e-4 the dashpot force is about 5e-4, a tenth of f_n at p = 1e-3 and about
#   f_n at 1e-4. So 1e-3 at the default 1e-4 and 1e-4 at 1e-5 (ten times the cost: the second grids).
#
# On every packing g_inf, the paper's question: the frictional quasistatic at mu = 10 (the springs of the
# preparation its start; sliding rare), as in the crossover study. On seed 1, g_0: the frictionless
# quasistatic, whose start drops the springs and relaxes the packing without them (it is not in balance
# without them; whether it stays jammed, and at what z and pressure, is in the run's start and first
# samples). Then g at each packing's own preparation mu (the issue's "the other"): the frictional
# quasistatic start-up with the law the packing was jammed with, from its springs, over 1.5 mu (past six
# crossovers at these pressures), the crossover study's schedule for that mu; one block per mu, chosen by
# `packings: { preparation_mu: ... }` (mu = 0's is the g_0 block's frictionless run on seed 1).
#
# The plan: 100 jobs (40 packings), about 34 h of one core at 8.7e5 particle-steps/s: the 1e-3 grids 3.8 h
# (alpha 10: 72 min, alpha 20: 2.6 h), the slow 1e-4 grids 30 h, the shear jobs 37 min (FIRE assumed:
# plan.rs). The 32 jobs at the preparation's own mu (added 2026-12-25, after the first 100) plan at 20 min
# more (27.6 h in all at the 1.09e6 particle-steps/s calibrated then); their relaxations to a relative
# tolerance will cost more than the plan's assumed FIRE iterations. The plan's compression is measured right (docs/model-notes.md, "Frictional preparation": 29396
# MD steps of 918 rods in 21-27 s of CPU); the relaxations and the shear jobs are its assumptions.
# Measured on the shared 2-core VM: docs/paper.md, "Below z = 8".
name: paper-frictional-packings
store: ../../runs/paper-frictional-packings
backend: cpu
precision: f64
packing:
  - { name: alpha10, n: auto, n_min: 300, alpha: 10.0, phi: 0.44, pressure: 1.0e-3, seed: [1, 2], fire_tolerance: 1.0e-8, box_rule: small_rods, law: { mu: [0.0, 1.0e-3, 1.0e-2, 0.1, 1.0] } }
  - { name: alpha20, n: auto, n_min: 300, alpha: 20.0, phi: 0.26, pressure: 1.0e-3, seed: [1, 2], fire_tolerance: 1.0e-8, box_rule: small_rods, law: { mu: [0.0, 1.0e-3, 1.0e-2, 0.1, 1.0] } }
  - { name: alpha10-slow, n: auto, n_min: 300, alpha: 10.0, phi: 0.44, pressure: 1.0e-4, seed: [1, 2], fire_tolerance: 1.0e-8, box_rule: small_rods, law: { mu: [0.0, 1.0e-3, 1.0e-2, 0.1, 1.0] }, compression_rate: 1.0e-5 }
  - { name: alpha20-slow, n: auto, n_min: 300, alpha: 20.0, phi: 0.26, pressure: 1.0e-4, seed: [1, 2], fire_tolerance: 1.0e-8, box_rule: small_rods, law: { mu: [0.0, 1.0e-3, 1.0e-2, 0.1, 1.0] }, compression_rate: 1.0e-5 }
protocols:
  # g_inf, delta_t/gamma, g_s at zero rate
  - kind: quasistatic
    law: { mu: 10 }
    first_strain: 1.0e-7
    strain_steps_per_decade: 5
    strain_step: 1.0e-4
    final_strain: 1.0e-3
  # g_0 on seed 1: the springs dropped
  - kind: quasistatic
    strain_step: 1.0e-4
    final_strain: 1.0e-3
    packings: [{ seed: 1 }]
  # g at the preparation's own friction (each block on the packings jammed with its mu); the first
  # increments relaxed to a hundredth of their load (the plan's note without it: up to 0.11 of it left)
  - kind: quasistatic
    law: { mu: 1.0e-3 }
    packings: { preparation_mu: 1.0e-3 }
    first_strain: 1.0e-8
    relative_tolerance: 0.01
    strain_steps_per_decade: 5
    strain_step: 3.75e-5
    final_strain: 1.5e-3
  - kind: quasistatic
    law: { mu: 1.0e-2 }
    packings: { preparation_mu: 1.0e-2 }
    first_strain: 1.0e-8
    relative_tolerance: 0.01
    strain_steps_per_decade: 5
    strain_step: 3.75e-4
    final_strain: 1.5e-2
  - kind: quasistatic
    law: { mu: 0.1 }
    packings: { preparation_mu: 0.1 }
    first_strain: 1.0e-8
    relative_tolerance: 0.01
    strain_steps_per_decade: 5
    strain_step: 3.75e-3
    final_strain: 0.15
  - kind: quasistatic
    law: { mu: 1.0 }
    packings: { preparation_mu: 1.0 }
    first_strain: 1.0e-8
    relative_tolerance: 0.01
    strain_steps_per_decade: 5
    strain_step: 7.5e-3
    final_strain: 1.5
