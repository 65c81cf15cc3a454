# The paper's study (MODEL.md, "What the paper reports"), scaled to a 2-core workstation CPU: 208 jobs
# (13 packings; on each a quasistatic run, 13 ramps and an oscillation), 1.22e10 particle-steps by
# `rodpack campaign plan --json`: 4.3 h on one core at the 7.8e5 particle-steps/s docs/benchmarks.md measured
# for alpha 10 and 40 on a quiet core, so about 2.2 h with `--workers 2`, less the shear jobs on packings
# found below jamming (those at alpha 5, phi 0.56 and alpha 10, phi 0.40, 0.9e9 particle-steps, were
# measured unjammed), plus the packings' FIRE, which the plan only assumes. What it took on the shared
# 2-core machine, and what it gives against the paper: docs/paper.md, "The workstation run".
#   rodpack campaign plan    campaigns/paper/workstation.yaml      # the jobs and what they cost here
#   rodpack campaign run     campaigns/paper/workstation.yaml --workers 2
#   rodpack campaign figures campaigns/paper/workstation.yaml      # figures 1-8 into runs/paper-workstation/figures
# docs/paper.md sets each claim of the paper beside what this campaign gives.
#
# What is scaled, and what it costs in accuracy (docs/accuracy.md, docs/observables.md):
# - Sizes: alpha 5, 10 and 20 (the paper: up to 40), the smallest box the paper's rule admits (`n: auto`,
#   `box_rule: small_rods`: every edge three lengths of the small rods), at least 300 rods. Box edges about
#   17, 30 and 60; one seed (the scatter between seeds is not measured here; full.yaml has two).
# - Volume fractions: from jamming up, finely near it, where z jumps. Measured with this file's boxes
#   (docs/paper.md, "Packings"): alpha 5 at FIRE 1e-8: phi 0.56 unjammed (z 6.9), 0.57 z 10.2 ... 0.60 z 11.2;
#   at 1e-6: alpha 10: 0.40 unjammed (z 6.7), 0.45 z 11.0; alpha 20: 0.22 unjammed (z 6.4), 0.26 z 10.1.
#   Not far up: at alpha 5, phi 0.60 the largest overlap is already 0.114 d (the run warns above 0.1),
#   while the paper's packings sit near contact. Overlaps grow like (phi - phi_J)/phi_J, so the same step
#   in phi is a larger compression for longer rods: at alpha 20, phi 0.24 the overlaps have rms 0.055 d
#   (largest 0.45 d), and at 0.26 and 0.29 the largest delta/d_ij are 0.67 and 0.89. phi 0.23 was added after the
#   first run showed it (a new packing; the others and their jobs are unchanged); a new file would start
#   the alpha-20 list at 0.22 and stop at 0.25. Shear jobs on a packing found below jamming are skipped
#   with the reason (figure 8 brackets phi_J with it).
# - FIRE tolerance 1e-8: docs/accuracy.md measured 1e-6 within 1e-5 of 1e-10 on the modulus, but a packing
#   counts as jammed only with pressure above max(1e-6, 100 tol) (docs/model-notes.md), so at 1e-6 every
#   packing with pressure below 1e-4, the ones nearest jamming, would be skipped.
# - The moduli (figures 1-4) from ramps at mu = 10 at rate 5e-7, the displacements per strain with them.
#   docs/accuracy.md: the modulus moves by 6 % from rate 1e-4 to 1e-5 at alpha 2, and at alpha 10 by 3.9e-3 from
#   1e-6 to 1e-7 (the curve by 1.8e-4; the scatter between packings is ten times that); and the
#   fit window must start three shear-wave crossings of the box into the ramp (docs/observables.md: lo = 3
#   gammadot L/c, c = sqrt(g/rho)), which for L = 60, g_inf ~ 1e-2, rho ~ 0.24 is strain 4.5e-4 at 5e-7,
#   just below half the window's end 1e-3 (the window needs hi >= 2 lo).
#   The paper ramps at 1e-7. g_0 from quasistatic steps (no rate at all), the paper's own check.
# - The friction sweep (figure 5) at rate 1e-5 to strain 1e-2, mu = 1e-5 ... 1 on every packing (mu = 10 above):
#   the curves and their collapse over gamma/mu. At this rate the fit window of g cannot start before the
#   crossover of mu <= 0.1 (lo of several 1e-3 against hi = 0.005 mu), so the ramps give no crossover_strain and figure 5
#   shows the curves only: gamma_c ~ 0.05 mu needs the paper's rate 1e-7 (full.yaml). The paper notes that a
#   levelling-off of sigma/gamma at small gamma/mu is the mark of too fast a rate; expect it here.
# - One oscillation set (figure 6): gamma_0 = 1e-4 at mu = 1e-5, gamma_0 omega = 1e-6, three cycles.
# - Viscous dissipation (figure 7): mu = 0, c_t/c_n = 0.1, 1, 4 (c_n = 0.5: c_t = 0.05, 0.5, 2), rates 1e-4
#   and 1e-5 to strain 5e-3 (times t = 50 and 500: the early-time power law x^eps over t >= 10; the late
#   elastic regime x past tau ~ z^2 c_t / g_0 needs the paper's 1e-6 ... 1e-8).
name: paper-workstation
store: ../../runs/paper-workstation
backend: auto
precision: f64
packing:
  - { n: auto, n_min: 300, alpha: 5.0, phi: [0.56, 0.57, 0.58, 0.59, 0.60], seed: 1, fire_tolerance: 1.0e-8, box_rule: small_rods }
  - { n: auto, n_min: 300, alpha: 10.0, phi: [0.40, 0.42, 0.43, 0.44], seed: 1, fire_tolerance: 1.0e-8, box_rule: small_rods }
  - { n: auto, n_min: 300, alpha: 20.0, phi: [0.23, 0.24, 0.26, 0.29], seed: 1, fire_tolerance: 1.0e-8, box_rule: small_rods }
protocols:
  # g_0 of every packing (figures 1, 5, 7): frictionless strain steps, each minimised by FIRE
  - kind: quasistatic
    strain_step: 1.0e-4
    final_strain: 1.0e-3
  # g_inf, g_s, delta_t, delta_n, delta_y (figures 1-4): the paper's infinite friction
  - kind: ramp
    law: { mu: 10 }
    strain_rate: 5.0e-7
    final_strain: 2.0e-3
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
  # stress against strain over friction (figure 5)
  - kind: ramp
    law: { mu: [1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2, 0.1, 1.0] }
    strain_rate: 1.0e-5
    final_strain: 1.0e-2
    sampling: { smallest_strain: 1.0e-6, per_decade: 10, linear: 20 }
  # the strain cycle (figure 6): gamma_0 omega equal to the ramps' rate of figure 1
  - kind: oscillate
    law: { mu: 1.0e-5 }
    amplitude: 1.0e-4
    strain_rate: 1.0e-6
    cycles: 3
    samples_per_cycle: 64
  # viscous dissipation alone (figure 7)
  - kind: ramp
    law: { mu: 0, c_t: [0.05, 0.5, 2.0] }
    strain_rate: [1.0e-4, 1.0e-5]
    final_strain: 5.0e-3
    sampling: { smallest_strain: 1.0e-7, per_decade: 10, linear: 20 }
