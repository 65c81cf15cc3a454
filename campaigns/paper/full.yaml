# The paper's study at the paper's scale (MODEL.md, "What the paper reports"): alpha up to 40, the paper's
# box rule and 6144 rods, ramps at 1e-7 (moduli checked at 1e-8), mu = 1e-7 ... 1 and 10, the strain cycle at
# gamma_0 = 1e-4, mu = 1e-5, and the viscous sweep c_t/c_n = 0.1 ... 4 at mu = 0 over rates 1e-6 ... 1e-8.
#   rodpack campaign plan  campaigns/paper/full.yaml            # its cost on this CPU, job by job and block by block
#   rodpack campaign slurm campaigns/paper/full.yaml > full.sh  # one shard per array task (docs/cluster.md)
#   rodpack campaign run   campaigns/paper/full.yaml --shard K/N --workers W
# The plan: 264 jobs (32 packings of 6144 rods; on each a quasistatic run, the two moduli ramps and an
# oscillation; the friction sweep and the viscous sweep on one packing per alpha, `packings:` below),
# 5.75e12 particle-steps, about 2050 core-hours at 7.8e5 particle-steps/s per core (docs/benchmarks.md;
# `plan` prints each block's share): the moduli ramps 985 core-h (most of it the check at 1e-8), the
# friction sweep 448, the viscous sweep 525, the cycles 84. Before blocks could be attached to packings
# every block ran from every packing: 992 jobs, 2.49e13 particle-steps, 8860 core-h by today's plan (9900
# by the plan this header first quoted), of which the friction sweep 3580 and the viscous sweep 4200.
# docs/paper.md says what a GPU or a Slurm allocation changes. Every job is
# independent once its packing is made, so N array tasks divide the wall time by up to N; the GPU backend
# (`backend: auto` picks it on a GPU with f64) changes the per-job time by a factor not measured yet on a
# hardware GPU (docs/benchmarks.md). Jobs checkpoint between samples: a task killed at its time limit
# continues where it stopped.
#
# Settings: those of the paper where it states them (standard law k_n = 1, k_t = 2/7, c_n = 0.5, c_t = 0.05;
# mu = 10 for infinite friction; rate 1e-7 checked against 1e-8; moduli from strains near 1e-4); FIRE
# tolerance 1e-8 (docs/accuracy.md: 1e-6 is already 1e-5 from 1e-10 on the modulus at alpha 2; 1e-8 for
# margin at the larger alpha, where it was not measured). Volume fractions: one just below jamming (figure
# 8 brackets phi_J with it; its shear jobs are skipped with the reason) and three within about 10 % above it,
# where the packings sit near contact as the paper's do. The overlaps grow like (phi - phi_J)/phi_J, so the
# steps shrink with alpha: workstation.yaml measured phi_J in (0.56, 0.57] at alpha 5, (0.40, 0.42] at alpha
# 10 and just below 0.23 at alpha 20 (pressure 4e-5 there; at 0.24 the overlaps already have rms 0.055 d,
# at 0.29 the largest delta/d_ij is 0.89); at alpha 40 the paper's phi 0.11 is jammed with pressure 2.9e-4
# (docs/benchmarks.md, N 8724). Larger boxes jam a little more sharply: the lists may need a shift once the
# first packings are made (their `jammed` and largest overlap are in the index).
name: paper-full
store: ../../runs/paper-full
backend: auto
precision: f64
packing:
  - { name: alpha5, n: auto, n_min: 6144, alpha: 5.0, phi: [0.56, 0.57, 0.58, 0.60], seed: [1, 2], fire_tolerance: 1.0e-8, box_rule: small_rods }
  - { name: alpha10, n: auto, n_min: 6144, alpha: 10.0, phi: [0.40, 0.42, 0.43, 0.44], seed: [1, 2], fire_tolerance: 1.0e-8, box_rule: small_rods }
  - { name: alpha20, n: auto, n_min: 6144, alpha: 20.0, phi: [0.22, 0.23, 0.24, 0.25], seed: [1, 2], fire_tolerance: 1.0e-8, box_rule: small_rods }
  - { name: alpha40, n: auto, n_min: 6144, alpha: 40.0, phi: [0.10, 0.105, 0.11, 0.115], seed: [1, 2], fire_tolerance: 1.0e-8, box_rule: small_rods }
protocols:
  # g_0 (figures 1, 5, 7)
  - kind: quasistatic
    strain_step: 1.0e-4
    final_strain: 2.0e-3
  # g_inf, g_s, delta_t, delta_n, delta_y (figures 1-4), and the rate check of the moduli
  - kind: ramp
    law: { mu: 10 }
    strain_rate: [1.0e-7, 1.0e-8]
    final_strain: 2.0e-3
    sampling: { smallest_strain: 1.0e-7, per_decade: 10, linear: 20 }
  # stress against strain over friction (figure 5): to at least six crossover strains (0.3 mu) for
  # mu <= 1e-2, and for mu = 0.1 and 1 the stress at small gamma/mu; on one packing per alpha, the lowest
  # phi above jamming (the paper's alpha 40, phi 0.11; workstation.yaml's brackets at alpha 5 to 20), seed 1
  # (move a phi here if its packing comes out below jamming: its jobs are skipped)
  - kind: ramp
    packings: &near_jamming
      - { grid: alpha5, phi: 0.57, seed: 1 }
      - { grid: alpha10, phi: 0.42, seed: 1 }
      - { grid: alpha20, phi: 0.23, seed: 1 }
      - { grid: alpha40, phi: 0.11, seed: 1 }
    law: { mu: [1.0e-7, 1.0e-6, 1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2, 0.1, 1.0] }
    strain_rate: 1.0e-7
    final_strain: 1.0e-2
    sampling: { smallest_strain: 1.0e-8, per_decade: 10, linear: 40 }
  # the strain cycle (figure 6): gamma_0 omega equal to the ramps' rate; on every packing (the paper shows
  # one; the storage and loss moduli over z come from all of them, docs/paper.md, and it is 1 % of the cost)
  - kind: oscillate
    law: { mu: 1.0e-5 }
    amplitude: 1.0e-4
    strain_rate: 1.0e-7
    cycles: 3
    samples_per_cycle: 64
  # viscous dissipation alone (figure 7): c_t/c_n = 0.1 ... 4, on the friction sweep's packings
  - kind: ramp
    packings: *near_jamming
    law: { mu: 0, c_t: [0.05, 0.1, 0.25, 0.5, 1.0, 2.0] }
    strain_rate: [1.0e-6, 1.0e-7, 1.0e-8]
    final_strain: 1.0e-3
    sampling: { smallest_strain: 1.0e-9, per_decade: 10, linear: 20 }
