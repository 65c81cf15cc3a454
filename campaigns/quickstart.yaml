# The quickstart: two small packings of rods of aspect ratio 5, start-up ramps at two frictions and one
# oscillation each, and the zero-rate limit: the frictionless quasistatic line (g_0) and a frictional
# quasistatic start-up past its crossover; a few minutes on a laptop CPU. The ramps are slow (2e-6) so that
# the small-strain modulus is read past the start-up transient (docs/observables.md); a faster ramp gives NaN
# with a warning. A quasistatic run has no rate and no transient: each strain increment is relaxed by FIRE
# with the contact history carried (docs/model-notes.md), on logarithmic increments from first_strain.
#   rodpack campaign plan campaigns/quickstart.yaml     # the jobs and what they cost
#   rodpack campaign run  campaigns/quickstart.yaml     # runs them into runs/quickstart
name: quickstart
store: ../runs/quickstart
backend: cpu
precision: f64
packing:
  n: 700
  alpha: 5.0
  phi: 0.6
  seed: [1, 2]
  fire_tolerance: 1.0e-8
law:
  mu: [1.0, inf]
  c_t: 0.05
protocols:
  - kind: ramp
    strain_rate: 2.0e-6
    final_strain: 0.002
    sampling: { smallest_strain: 1.0e-5, per_decade: 5, linear: 20 }
  - kind: oscillate
    amplitude: 1.0e-3
    strain_rate: 1.0e-3
    cycles: 2
    samples_per_cycle: 32
  - kind: quasistatic
    strain_step: 1.0e-4
    final_strain: 1.0e-3
  - kind: quasistatic
    law: { mu: 0.05 }
    first_strain: 1.0e-7
    strain_steps_per_decade: 5
    strain_step: 1.0e-3
    final_strain: 3.0e-2
