# Accuracy against run time: one packing of 200 rods of aspect ratio 2 at phi = 0.7, ramped at mu = 0.1 to a
# strain of 0.05 (ten times the crossover strain), with every combination of
#   time step:      the default, a half and a quarter of it   (time_step_over_default)
#   strain rate:    1e-2, 1e-3, 1e-4                           (two decades)
#   FIRE tolerance: 1e-6 ... 1e-10                             (four decades; the packing is relaxed to each)
# 5 packings and 45 ramps, about 4 minutes on one core of a laptop CPU (2 workers: about half).
# Precision is not a setting here: both backends compute in f64 and a mixed mode is not offered (docs/gpu.md);
# the GPU backend agrees with the CPU to round-off, so `--backend gpu` changes the wall times, not the errors.
#   rodpack campaign run    campaigns/accuracy.yaml --workers 2
#   rodpack campaign report campaigns/accuracy.yaml   # table, runs/accuracy/report.{csv,png,h5}
# Results and the guide drawn from them: docs/accuracy.md.
name: accuracy
store: ../runs/accuracy
backend: cpu
precision: f64
packing:
  n: 200
  alpha: 2.0
  phi: 0.7
  seed: 1
  fire_tolerance: [1.0e-6, 1.0e-7, 1.0e-8, 1.0e-9, 1.0e-10]
law:
  mu: 0.1
protocols:
  - kind: ramp
    strain_rate: [1.0e-2, 1.0e-3, 1.0e-4]
    time_step_over_default: [1.0, 0.5, 0.25]
    final_strain: 0.05
    sampling: { smallest_strain: 1.0e-4, per_decade: 5, linear: 20 }
