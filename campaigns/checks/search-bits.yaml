# Four small pressure searches (150 rods, alpha 2, two seeds, two targets): what `scripts/same-bits`
# runs with two binaries to show that a change keeps (or changes) the bits of packings made by a search
# and of a frictional quasistatic start-up on one of them. A minute or two of one core per binary.
#   scripts/same-bits /tmp/rodpack-old target/release/rodpack campaigns/checks/search-bits.yaml
name: search-bits
store: ../../runs/search-bits
backend: cpu
precision: f64
packing:
  - { n: 150, alpha: 2.0, phi: 0.74, pressure: [1.0e-3, 1.0e-4], seed: [1, 2], fire_tolerance: 1.0e-9 }
protocols:
  - kind: quasistatic
    law: { mu: 0.1 }
    strain_step: 1.0e-4
    final_strain: 5.0e-4
