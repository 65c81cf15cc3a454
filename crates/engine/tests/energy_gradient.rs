//! The elastic forces and torques are the gradient of the elastic energy `U = sum 1/2 k_n delta^2`, checked
//! by central differences of `U` over random pair geometries of every kind a packing holds: skew crossings,
//! a rod's end on another's side, end to end, nearly parallel side by side (in the full, the fading and the
//! switched-off zone of the regularisation) and nearly parallel staggered end to end, at overlaps up to
//! 0.9 `d_ij` (the largest seen in real packings). A force that is not the gradient of the energy makes a
//! minimiser climb (FIRE can then cycle, issue 22) and breaks the energy balance of the dynamics.
//!
//! Written once and run on both backends (`physics_suite!`; the GPU instances need an adapter with
//! SHADER_F64, see `common/harness.rs`).

mod common;
use common::*;
use rand::{Rng, SeedableRng};
use rodpack_engine::geometry::{closest_points_segment_segment, SIN2_FULL, SIN2_NONE};
use rodpack_engine::prelude::*;

/// The kinds of pair geometry the test draws.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Crossing,
    EndToSide,
    EndToEnd,
    /// Side by side, the axes `angle` radians apart.
    NearParallel,
    /// Nearly parallel, the ends overlapping over a short stretch along the axes.
    NearParallelStaggered,
}

const KINDS: [Kind; 5] = [Kind::Crossing, Kind::EndToSide, Kind::EndToEnd, Kind::NearParallel, Kind::NearParallelStaggered];

/// One drawn pair: the rods' shapes, centres and axes.
#[derive(Clone, Debug)]
struct Pair {
    kind: Option<Kind>,
    /// The cubic box's edge.
    edge: Real,
    shapes: [Shape; 2],
    positions: [Vec3; 2],
    axes: [Vec3; 2],
}

fn unit_random(rng: &mut impl Rng) -> Vec3 {
    loop {
        let v = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
        let n2 = v.norm2();
        if n2 > 0.01 && n2 <= 1.0 {
            return v.normalized();
        }
    }
}

/// A unit vector perpendicular to `n`.
fn perpendicular(n: Vec3, rng: &mut impl Rng) -> Vec3 {
    loop {
        let v = unit_random(rng);
        let p = v - n * v.dot(n);
        if p.norm() > 0.1 {
            return p.normalized();
        }
    }
}

/// A pair of `kind` whose exact backbone distance is `(1 - overlap) d_ij`, `overlap` in `(0, 0.9]`
/// (nearly parallel pairs: about that, the regularised distance is a little longer).
fn draw(kind: Kind, rng: &mut impl Rng) -> Pair {
    let diameter = |rng: &mut dyn rand::RngCore| if rng.gen_bool(0.5) { 1.0 } else { 1.4 };
    let alpha = [1.0, 4.0, 10.0, 40.0][rng.gen_range(0..4)];
    let shapes = [Shape::with_aspect_ratio(diameter(rng), alpha), Shape::with_aspect_ratio(diameter(rng), alpha)];
    let (h_i, h_j) = (0.5 * shapes[0].length, 0.5 * shapes[1].length);
    let d_ij = 0.5 * (shapes[0].diameter + shapes[1].diameter);
    let r = d_ij * (1.0 - rng.gen_range(0.01..0.9));
    let n_j = unit_random(rng);
    // the point on j's backbone the contact sits at, j at the origin
    let (n_i, point_i_minus_centre, point_j) = match kind {
        Kind::Crossing | Kind::EndToSide | Kind::EndToEnd => {
            let n_i = loop {
                let n = unit_random(rng);
                if 1.0 - n.dot(n_j).powi(2) > 0.05 {
                    break n;
                }
            };
            match kind {
                Kind::Crossing => {
                    // closest points inside both segments: the separation along n_i x n_j
                    let (s, t) = (rng.gen_range(-0.8..0.8) * h_i, rng.gen_range(-0.8..0.8) * h_j);
                    let e = n_i.cross(n_j).normalized();
                    (n_i, n_i * s, n_j * t + e * r)
                }
                Kind::EndToSide => {
                    // i's end at s = -h_i on j's side: e perpendicular to n_j, into i's segment
                    let e = loop {
                        let e = perpendicular(n_j, rng);
                        if e.dot(n_i) > 0.2 {
                            break e;
                        }
                    };
                    let t = rng.gen_range(-0.8..0.8) * h_j;
                    (n_i, n_i * -h_i, n_j * t + e * r)
                }
                _ => {
                    // i's end at -h_i against j's end at +h_j: e into both segments
                    let e = loop {
                        let e = unit_random(rng);
                        if e.dot(n_i) > 0.2 && e.dot(n_j) > 0.2 {
                            break e;
                        }
                    };
                    (n_i, n_i * -h_i, n_j * h_j + e * r)
                }
            }
        }
        Kind::NearParallel | Kind::NearParallelStaggered => {
            // tilted by up to 7 degrees: the full zone of the regularisation, its fading and beyond
            let angle = rng.gen_range(0.0..(SIN2_NONE * 1.5).sqrt().asin());
            let tilt_axis = perpendicular(n_j, rng);
            let n_i = n_j.rotated(tilt_axis, angle);
            let e = perpendicular(n_j, rng);
            let t = if kind == Kind::NearParallel { rng.gen_range(-0.5..0.5) * h_j } else { h_j };
            // staggered: i's end -h_i over j's end +h_j, overlapping along the axis by up to 0.3 d_ij
            let s = if kind == Kind::NearParallel { rng.gen_range(-0.5..0.5) * h_i } else { -h_i + rng.gen_range(0.0..0.3) * d_ij };
            (n_i, n_i * s, n_j * t + e * r)
        }
    };
    let centre = Vec3::new(0.5, 0.5, 0.5) * box_edge(&shapes);
    let r_i = centre + point_j - point_i_minus_centre;
    Pair { kind: Some(kind), edge: box_edge(&shapes), shapes, positions: [r_i, centre], axes: [n_i, n_j] }
}

/// A box the box rule admits for the pair (edge 3 l_max and more).
fn box_edge(shapes: &[Shape; 2]) -> Real {
    3.2 * (shapes[0].length + shapes[0].diameter).max(shapes[1].length + shapes[1].diameter).max(4.0)
}

fn state_of(p: &Pair, positions: [Vec3; 2], axes: [Vec3; 2]) -> SystemState {
    let c =
        Configuration { bx: LeesEdwardsBox::cubic(p.edge), shapes: p.shapes.to_vec(), positions: positions.to_vec(), axes: axes.to_vec() };
    at_rest(c, ContactParameters::elastic())
}

/// Largest deviation of `-dU/dx` and `-dU/dphi` (central differences) from the forces and torques on
/// both rods of a backend holding the pair, relative to the pair's largest force and torque, with what
/// it found. `b` must hold the pair's rods in its box (a device backend takes no other).
fn gradient_error(b: &mut dyn Backend, p: &Pair) -> (Real, String) {
    b.import_state(&state_of(p, p.positions, p.axes)).unwrap();
    let o = b.observe();
    assert_eq!(o.contacts, 1, "{p:?}: the pair must touch");
    let f = b.forces();
    let mut energy = |positions: [Vec3; 2], axes: [Vec3; 2]| {
        b.import_state(&state_of(p, positions, axes)).unwrap();
        b.observe().energies.normal
    };
    let h = 1e-6;
    let scale = f.forces[0].norm().max(f.torques[0].norm()).max(f.torques[1].norm()).max(1e-3);
    let mut worst: Real = 0.0;
    let mut what = String::new();
    for k in 0..2 {
        for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
            let (mut plus, mut minus) = (p.positions, p.positions);
            plus[k] += axis * h;
            minus[k] -= axis * h;
            let fd = -(energy(plus, p.axes) - energy(minus, p.axes)) / (2.0 * h);
            let e = (fd - f.forces[k].dot(axis)).abs() / scale;
            if e > worst {
                worst = e;
                what = format!("force on rod {k} along {axis:?}: -dU/dx {fd:e}, the backend's {:e}", f.forces[k].dot(axis));
            }
            let (mut plus, mut minus) = (p.axes, p.axes);
            plus[k] = p.axes[k].rotated(axis, h);
            minus[k] = p.axes[k].rotated(axis, -h);
            let fd = -(energy(p.positions, plus) - energy(p.positions, minus)) / (2.0 * h);
            let e = (fd - f.torques[k].dot(axis)).abs() / scale;
            if e > worst {
                worst = e;
                what = format!("torque on rod {k} about {axis:?}: -dU/dphi {fd:e}, the backend's {:e}", f.torques[k].dot(axis));
            }
        }
    }
    (worst, what)
}

fn forces_and_torques_are_the_gradient_of_the_energy_over_random_pair_geometries(make: Factory) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(22);
    let per_kind = 8;
    let mut regularised = [0usize; 2];
    for kind in KINDS {
        for _ in 0..per_kind {
            let p = draw(kind, &mut rng);
            let (h_i, h_j) = (0.5 * p.shapes[0].length, 0.5 * p.shapes[1].length);
            let cp = closest_points_segment_segment(p.positions[0] - p.positions[1], p.axes[0], h_i, p.axes[1], h_j);
            let d_ij = 0.5 * (p.shapes[0].diameter + p.shapes[1].diameter);
            assert!(cp.distance > 0.099 * d_ij && cp.distance < d_ij, "{p:?}: overlap outside (0, 0.9] d_ij");
            let sin2 = 1.0 - p.axes[0].dot(p.axes[1]).powi(2);
            if sin2 < SIN2_FULL {
                regularised[0] += 1;
            } else if sin2 < SIN2_NONE {
                regularised[1] += 1;
            }
            let mut b = make(&state_of(&p, p.positions, p.axes), false);
            let (worst, what) = gradient_error(&mut *b, &p);
            assert!(worst < 1e-6, "{:?} {p:?}: {what} (relative error {worst:e})", p.kind);
        }
    }
    // the draw reached both zones of the regularisation
    assert!(regularised[0] >= 2 && regularised[1] >= 2, "regularised pairs drawn (full, fading): {regularised:?}");
}

/// The pair of the alpha-10 packing (N 2300, phi 0.44, seed 7) that FIRE cycled on (issue 22), in its
/// packing's box, as FIRE held it at two iterations 1e-14 apart: the regularised minimisation ended on
/// either point of a Newton two-cycle, and the energy jumped by 7e-4 between them (the cycle's two states).
fn the_pair_fire_cycled_on_has_one_energy_and_it_is_the_potential_of_its_forces(make: Factory) {
    let shapes = [Shape::with_aspect_ratio(1.4, 10.0), Shape::with_aspect_ratio(1.0, 10.0)];
    let at = |positions: [Vec3; 2], axes: [Vec3; 2]| Pair { kind: None, edge: 43.44100556114225, shapes, positions, axes };
    let pairs = [
        at(
            [
                Vec3::new(27.04621596106825, 0.5945785868144428, 41.92218130013622),
                Vec3::new(31.273993526487573, 38.59781995948936, 42.06379113254558),
            ],
            [
                Vec3::new(-0.7269537542569853, 0.6817222876785881, -0.0824194252221361),
                Vec3::new(-0.7540952304338437, 0.6566711074793529, -0.01111035727456421),
            ],
        ),
        at(
            [
                Vec3::new(27.046215961068263, 0.5945785868144577, 41.922181300136224),
                Vec3::new(31.273993526487565, 38.59781995948935, 42.063791132545575),
            ],
            [
                Vec3::new(-0.726953754256986, 0.6817222876785872, -0.08241942522213667),
                Vec3::new(-0.7540952304338434, 0.6566711074793533, -0.011110357274564152),
            ],
        ),
    ];
    let mut b = make(&state_of(&pairs[0], pairs[0].positions, pairs[0].axes), false);
    let energies: Vec<Real> = pairs
        .iter()
        .map(|p| {
            b.import_state(&state_of(p, p.positions, p.axes)).unwrap();
            b.observe().energies.normal
        })
        .collect();
    assert!((energies[0] - energies[1]).abs() < 1e-12, "energies {energies:?} of two configurations 1e-14 apart");
    for p in &pairs {
        let (worst, what) = gradient_error(&mut *b, p);
        assert!(worst < 1e-6, "{what} (relative error {worst:e})");
    }
}

fn main() {
    let cases = physics_suite!(
        forces_and_torques_are_the_gradient_of_the_energy_over_random_pair_geometries,
        the_pair_fire_cycled_on_has_one_energy_and_it_is_the_potential_of_its_forces,
    );
    harness::run(cases);
}
