# Stability on stiff and extreme requests, as a campaign (the cases a campaign grid can express; the rest of
# the stability suite, with its geometric cases, is `rodpack stability`: docs/stability.md).
# One packing of short rods (alpha = 1, nearly spheres) relaxed by FIRE from random positions at phi = 0.8
# (heavy overlaps), then every combination of
#   mu:        1e-7 (everything slides), 0.5, inf (never slides)
#   c_t:       0, c_n, 4 c_n  (c_n = 0.5)
#   k_t:       2/7 k_n (standard), k_n
#   time step: the default, and 0.9 of the stability limit
# ramped at 1e-2 to a strain of 1.5 (past 1: the Lees-Edwards offset wraps, pairs straddle the y faces at
# every offset). 37 jobs, about two minutes on one core of a laptop CPU.
#   rodpack campaign run    campaigns/extreme.yaml --workers 2
#   rodpack campaign status campaigns/extreme.yaml     # done or failed, with the diagnosis
#   rodpack campaign report campaigns/extreme.yaml     # energy balance, overlap, momentum, warnings
# Long rods (alpha = 80) need a box of three rod lengths (336): at phi = 0.1, at least 31984 rods; the
# campaign file refuses such a packing when it is read, so alpha = 80 is in the Rust suite only.
name: extreme
store: ../runs/extreme
backend: cpu
precision: f64
packing:
  n: 150
  alpha: 1.0
  phi: 0.8
  seed: 1
  fire_tolerance: 1.0e-8
law:
  mu: [1.0e-7, 0.5, inf]
  c_t: [0.0, 0.5, 2.0]
  k_t: [0.2857142857142857, 1.0]
protocols:
  - kind: ramp
    strain_rate: 1.0e-2
    final_strain: 1.5
    time_step_over_default: 1.0
    time_step_over_limit: 0.9
    sampling: { smallest_strain: 1.0e-3, per_decade: 3, linear: 15 }
