//! Random initial configurations, the starting points of packing preparation: uniformly random rods
//! (overlapping) and random sequential addition (no overlap).

use crate::boundary::{check_box, BoxRule, LeesEdwardsBox};
use crate::error::EngineError;
use crate::geometry::closest_points_segment_segment;
use crate::particle::{Shape, LARGE_DIAMETER, SMALL_DIAMETER};
use crate::state::Configuration;
use crate::vec3::{Real, Vec3};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` rods of aspect ratio `alpha`, exactly half of diameter 1 and half of diameter 1.4 (assigned at
/// random; the odd one out of an odd `n` is small), uniformly random centres and isotropic random axes,
/// in the cubic box that gives volume fraction `phi`. Reproducible from `seed` (ChaCha8).
/// Refused when the box would be smaller than the engine accepts (the default [`BoxRule`]), with the number
/// of rods that would fit.
pub fn random_configuration(n: usize, alpha: Real, phi: Real, seed: u64, skin: Real) -> Result<Configuration, EngineError> {
    random_configuration_under(n, alpha, phi, seed, skin, BoxRule::default())
}

/// [`random_configuration`] with the box edge checked by `rule`.
pub fn random_configuration_under(
    n: usize,
    alpha: Real,
    phi: Real,
    seed: u64,
    skin: Real,
    rule: BoxRule,
) -> Result<Configuration, EngineError> {
    check_request(n, alpha, phi)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut diameters: Vec<Real> = (0..n).map(|k| if k < n / 2 { LARGE_DIAMETER } else { SMALL_DIAMETER }).collect();
    diameters.shuffle(&mut rng);
    let shapes: Vec<Shape> = diameters.iter().map(|&d| Shape::with_aspect_ratio(d, alpha)).collect();
    let volume: Real = shapes.iter().map(Shape::volume).sum();
    let edge = (volume / phi).cbrt();
    let bx = LeesEdwardsBox::cubic(edge);
    check_box(&bx, &shapes, skin, rule)?;
    let positions = (0..n).map(|_| Vec3::new(rng.gen_range(0.0..edge), rng.gen_range(0.0..edge), rng.gen_range(0.0..edge))).collect();
    let axes = (0..n).map(|_| random_unit_vector(&mut rng)).collect();
    Ok(Configuration { bx, shapes, positions, axes })
}

/// A packing of `n` rods at `alpha` and `phi` this code can make: at least two rods, a finite aspect ratio,
/// a volume fraction in `(0, 1)`.
fn check_request(n: usize, alpha: Real, phi: Real) -> Result<(), EngineError> {
    if n < 2 {
        return Err(EngineError::InvalidInput(format!("n = {n}: a packing needs at least 2 rods")));
    }
    if !(alpha >= 0.0 && alpha.is_finite()) {
        return Err(EngineError::InvalidInput(format!("alpha = {alpha} must be finite and non-negative")));
    }
    if !(phi > 0.0 && phi < 1.0) {
        return Err(EngineError::InvalidInput(format!("phi = {phi} must lie in (0, 1)")));
    }
    Ok(())
}

/// The checks of [`random_configuration_under`] without making the rods (memory independent of `n`): what
/// a plan asks of every packing of a campaign file, however many rods it names.
pub fn check_packing_box(n: usize, alpha: Real, phi: Real, skin: Real, rule: BoxRule) -> Result<(), EngineError> {
    check_request(n, alpha, phi)?;
    let (large, small) = (Shape::with_aspect_ratio(LARGE_DIAMETER, alpha), Shape::with_aspect_ratio(SMALL_DIAMETER, alpha));
    let volume = (n / 2) as Real * large.volume() + (n - n / 2) as Real * small.volume();
    let edge = (volume / phi).cbrt();
    match check_box(&LeesEdwardsBox::cubic(edge), &[large, small], skin, rule) {
        // the count the box would need, of these rods (the check saw two shapes)
        Err(EngineError::BoxTooSmall { edge, required, reason, .. }) => {
            let particles_needed = (n as Real * (required / edge).powi(3)).ceil() as usize;
            Err(EngineError::BoxTooSmall { edge, required, reason, particles_needed })
        }
        other => other,
    }
}

/// Trials allowed for one rod of a random sequential addition before it is refused as too dense.
pub const ADDITION_TRIALS_PER_ROD: usize = 100_000;

/// The rods of `random` (a [`random_configuration`]: the same shapes in the same order) placed by random
/// sequential addition in the cubic box of volume fraction `phi`, at most `random`'s (so that the box,
/// no smaller, holds whatever box rule `random`'s held): rods are added one at a time, in their order, at
/// uniformly random centres with isotropic axes, and a trial that would overlap a rod already placed is
/// drawn again. The result has no overlap (backbone distance at least `(d_i + d_j)/2` for every pair).
/// Reproducible from `seed` (a ChaCha8 stream of its own, not the random start's). Refused for a `phi`
/// above `random`'s, and when a rod finds no place in [`ADDITION_TRIALS_PER_ROD`] trials (`phi` too close
/// to the saturation of the addition).
pub fn random_sequential_addition(random: &Configuration, phi: Real, seed: u64) -> Result<Configuration, EngineError> {
    let shapes = random.shapes.clone();
    let n = shapes.len();
    // the box of the random start's own phi, recomputed, may come out an ulp off it
    if !(phi > 0.0 && phi <= random.volume_fraction() * (1.0 + 1e-12)) {
        return Err(EngineError::InvalidInput(format!(
            "random sequential addition at phi = {phi}: it must lie in (0, {}], the volume fraction of the random start",
            random.volume_fraction()
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(ADDITION_STREAM);
    let volume: Real = shapes.iter().map(Shape::volume).sum();
    let edge = (volume / phi).cbrt();
    let bx = LeesEdwardsBox::cubic(edge);
    let reach = Shape::longest_reach(&shapes);
    let grid = CellGrid::new(edge, reach);
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); grid.cells()];
    let mut positions: Vec<Vec3> = Vec::with_capacity(n);
    let mut axes: Vec<Vec3> = Vec::with_capacity(n);
    for (i, shape) in shapes.iter().enumerate() {
        let mut placed = false;
        for _ in 0..ADDITION_TRIALS_PER_ROD {
            let p = Vec3::new(rng.gen_range(0.0..edge), rng.gen_range(0.0..edge), rng.gen_range(0.0..edge));
            let a = random_unit_vector(&mut rng);
            let overlaps = grid.neighbours(p).any(|c| {
                cells[c].iter().any(|&j| {
                    let j = j as usize;
                    let other = &shapes[j];
                    let d = bx.minimum_image(p - positions[j]);
                    let contact = 0.5 * (shape.diameter + other.diameter);
                    d.norm() < 0.5 * (shape.length + other.length) + contact
                        && closest_points_segment_segment(d, a, 0.5 * shape.length, axes[j], 0.5 * other.length).distance < contact
                })
            });
            if !overlaps {
                cells[grid.cell(p)].push(i as u32);
                positions.push(p);
                axes.push(a);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(EngineError::InvalidInput(format!(
                "random sequential addition at phi = {phi}: rod {i} of {n} found no place in {ADDITION_TRIALS_PER_ROD} trials; start \
                 the addition at a lower volume fraction"
            )));
        }
    }
    Ok(Configuration { bx, shapes, positions, axes })
}

/// The ChaCha8 stream of the random sequential addition (the random start draws from stream 0).
const ADDITION_STREAM: u64 = 1;

/// Cubic cells at least `reach` wide on a periodic cubic box: two rods whose centres are under `reach`
/// apart sit in the same or adjacent cells.
struct CellGrid {
    per_axis: usize,
    width: Real,
}

impl CellGrid {
    fn new(edge: Real, reach: Real) -> Self {
        let per_axis = ((edge / reach).floor() as usize).max(1);
        CellGrid { per_axis, width: edge / per_axis as Real }
    }

    fn cells(&self) -> usize {
        self.per_axis.pow(3)
    }

    fn coordinates(&self, p: Vec3) -> [usize; 3] {
        let c = |x: Real| ((x / self.width) as usize).min(self.per_axis - 1);
        [c(p.x), c(p.y), c(p.z)]
    }

    fn cell(&self, p: Vec3) -> usize {
        let [x, y, z] = self.coordinates(p);
        (x * self.per_axis + y) * self.per_axis + z
    }

    /// The cells around `p`'s (each once, also when there are fewer than three per axis).
    fn neighbours(&self, p: Vec3) -> impl Iterator<Item = usize> + '_ {
        let m = self.per_axis;
        let around = |c: usize| {
            let mut v: Vec<usize> = if m >= 3 { vec![(c + m - 1) % m, c, (c + 1) % m] } else { (0..m).collect() };
            v.dedup();
            v
        };
        let [x, y, z] = self.coordinates(p);
        let (xs, ys, zs) = (around(x), around(y), around(z));
        xs.into_iter().flat_map(move |a| {
            let zs = zs.clone();
            ys.clone().into_iter().flat_map(move |b| zs.clone().into_iter().map(move |c| (a * m + b) * m + c))
        })
    }
}

/// Largest `phi`, rounded down to two significant digits, at which `random_configuration(n, alpha, phi, seed,
/// skin)` is accepted (the box rule), found by bisection against [`random_configuration`] itself.
pub fn largest_accepted_phi(n: usize, alpha: Real, seed: u64, skin: Real) -> Result<Real, EngineError> {
    let ok = |phi: Real| random_configuration(n, alpha, phi, seed, skin).is_ok();
    let (mut lo, mut hi) = (1e-9, 0.999);
    if !ok(lo) {
        return Err(EngineError::InvalidInput(format!("no volume fraction admits {n} rods of aspect ratio {alpha}")));
    }
    if ok(hi) {
        return Ok(hi);
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if ok(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let unit = (10.0 as Real).powi(lo.log10().floor() as i32 - 1);
    let mut digits = (lo / unit).floor();
    let mut phi = digits * unit;
    while !ok(phi) && digits > 1.0 {
        digits -= 1.0;
        phi = digits * unit;
    }
    Ok(phi)
}

/// The smallest `n` at or above `start` that the box rule admits at `alpha, phi`: `start` itself when it
/// fits, else a multiple of 64. Returned with the refusal of `start`, if it was refused.
pub fn smallest_fitting_n(
    alpha: Real,
    phi: Real,
    seed: u64,
    skin: Real,
    start: usize,
) -> Result<(usize, Option<EngineError>), EngineError> {
    let mut n = start;
    let mut first_refusal = None;
    for _ in 0..20 {
        match random_configuration(n, alpha, phi, seed, skin) {
            Ok(_) => return Ok((n, first_refusal)),
            Err(e) => {
                let EngineError::BoxTooSmall { particles_needed, .. } = e else { return Err(e) };
                n = particles_needed.max(n + 1).div_ceil(64) * 64;
                first_refusal.get_or_insert(e);
            }
        }
    }
    Err(EngineError::InvalidInput(format!("no N found that fits alpha {alpha} at phi {phi}")))
}

/// The smallest even `n`, at least `at_least`, that `rule` admits at `alpha, phi` (`n: auto` of a campaign).
/// An even `n` has exactly half large rods whatever the seed, so the box, and the answer, do not depend on it.
pub fn smallest_admitted_even_n(alpha: Real, phi: Real, skin: Real, rule: BoxRule, at_least: usize) -> Result<usize, EngineError> {
    let admits = |n: usize| match random_configuration_under(n, alpha, phi, 0, skin, rule) {
        Ok(_) => Ok(None),
        Err(EngineError::BoxTooSmall { particles_needed, .. }) => Ok(Some(particles_needed)),
        Err(e) => Err(e),
    };
    let even = |n: usize| n.max(2).div_ceil(2) * 2;
    let start = even(at_least);
    let Some(needed) = admits(start)? else { return Ok(start) };
    // the box edge goes as n^(1/3): the refusal's estimate is within rounding of the answer; walk up from below it
    let mut n = even(needed.saturating_sub(4)).max(start);
    for _ in 0..64 {
        if admits(n)?.is_none() {
            return Ok(n);
        }
        n += 2;
    }
    Err(EngineError::InvalidInput(format!("no n found that fits alpha {alpha} at phi {phi}")))
}

/// Isotropic unit vector (Archimedes: uniform `z`, uniform azimuth).
pub fn random_unit_vector(rng: &mut impl Rng) -> Vec3 {
    let z: Real = rng.gen_range(-1.0..=1.0);
    let phi: Real = rng.gen_range(0.0..std::f64::consts::TAU);
    let s = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(s * phi.cos(), s * phi.sin(), z)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The check a plan makes without the rods refuses and admits what making the rods does, with the same
    /// count of rods a refused box would need.
    #[test]
    fn the_box_check_without_rods_agrees_with_making_them() {
        for (n, alpha, phi) in
            [(150, 1.0, 0.76), (2048, 10.0, 0.4), (300, 10.0, 0.4), (11104, 40.0, 0.14), (2000, 40.0, 0.1), (1, 1.0, 0.5)]
        {
            for rule in BoxRule::ALL {
                let made = random_configuration_under(n, alpha, phi, 1, 0.3, rule).map(drop);
                let checked = check_packing_box(n, alpha, phi, 0.3, rule);
                match (&made, &checked) {
                    (Ok(()), Ok(())) => {}
                    (
                        Err(EngineError::BoxTooSmall { particles_needed: a, .. }),
                        Err(EngineError::BoxTooSmall { particles_needed: b, .. }),
                    ) => {
                        assert!(a.abs_diff(*b) <= 1, "n {n} alpha {alpha} phi {phi}: {a} against {b}")
                    }
                    (Err(EngineError::InvalidInput(_)), Err(EngineError::InvalidInput(_))) => {}
                    _ => panic!("n {n} alpha {alpha} phi {phi} {rule:?}: {made:?} against {checked:?}"),
                }
            }
        }
        // a billion rods are checked as any other count
        assert!(check_packing_box(1_000_000_000, 10.0, 0.4, 0.3, BoxRule::default()).is_ok());
    }
    use crate::neighbour::DEFAULT_SKIN;

    #[test]
    fn half_small_half_large_and_the_requested_volume_fraction() {
        let c = random_configuration(401, 3.0, 0.3, 1, DEFAULT_SKIN).unwrap();
        let large = c.shapes.iter().filter(|s| s.diameter == LARGE_DIAMETER).count();
        assert_eq!(large, 200);
        assert!((c.volume_fraction() - 0.3).abs() < 1e-12);
        assert!(c.shapes.iter().all(|s| (s.length / s.diameter - 3.0).abs() < 1e-12));
        assert_eq!(c, random_configuration(401, 3.0, 0.3, 1, DEFAULT_SKIN).unwrap());
        assert_ne!(c, random_configuration(401, 3.0, 0.3, 2, DEFAULT_SKIN).unwrap());
    }

    #[test]
    fn random_sequential_addition_places_every_rod_without_overlap_in_the_random_starts_mixture() {
        let (n, alpha, phi) = (300, 5.0, 0.15);
        let random = random_configuration(n, alpha, phi, 4, DEFAULT_SKIN).unwrap();
        let c = random_sequential_addition(&random, phi, 4).unwrap();
        assert_eq!((&c.shapes, c.bx), (&random.shapes, random.bx), "the same rods in the same box as the random start");
        assert_eq!(c, random_sequential_addition(&random, phi, 4).unwrap());
        assert_ne!(c.positions, random.positions);
        // at a lower phi: a larger box; above the random start's: refused
        assert!(random_sequential_addition(&random, 0.5 * phi, 4).unwrap().bx.lengths.x > random.bx.lengths.x);
        assert!(random_sequential_addition(&random, 1.01 * phi, 4)
            .unwrap_err()
            .to_string()
            .contains("volume fraction of the random start"));
        let mut closest = Real::INFINITY;
        for i in 0..n {
            for j in 0..i {
                let (a, b) = (&c.shapes[i], &c.shapes[j]);
                let d = c.bx.minimum_image(c.positions[i] - c.positions[j]);
                let gap = closest_points_segment_segment(d, c.axes[i], 0.5 * a.length, c.axes[j], 0.5 * b.length).distance
                    - 0.5 * (a.diameter + b.diameter);
                closest = closest.min(gap);
            }
        }
        assert!(closest >= 0.0, "overlap of {}", -closest);
        assert!(c.axes.iter().all(|a| (a.norm() - 1.0).abs() < 1e-12));
        // too dense for the addition: refused, naming the fix
        let dense = random_configuration(200, 1.0, 0.6, 1, DEFAULT_SKIN).unwrap();
        let err = random_sequential_addition(&dense, 0.6, 1).unwrap_err().to_string();
        assert!(err.contains("lower volume fraction"), "{err}");
    }

    #[test]
    fn a_box_under_three_rod_lengths_is_refused_with_the_number_of_rods_needed() {
        let err = random_configuration(50, 20.0, 0.3, 1, DEFAULT_SKIN).unwrap_err();
        let EngineError::BoxTooSmall { particles_needed, .. } = err.clone() else { panic!("{err}") };
        let msg = err.to_string();
        assert!(msg.contains("three rod lengths") && msg.contains(&particles_needed.to_string()), "{msg}");
        // and the suggested number is indeed enough
        assert!(random_configuration(particles_needed, 20.0, 0.3, 1, DEFAULT_SKIN).is_ok());
    }

    /// The box rule in closed form, as `check_box` states it: the edge is at least three rod lengths and
    /// twice the reach of a pair; the largest volume fraction is the rods' volume over that edge cubed.
    fn box_rule_limit(n: usize, alpha: Real, skin: Real) -> Real {
        let c = random_configuration(n, alpha, 1e-6, 1, skin).unwrap();
        let volume: Real = c.shapes.iter().map(Shape::volume).sum();
        let l_max = c.shapes.iter().map(|s| s.length).fold(0.0, Real::max);
        let d_max = c.shapes.iter().map(|s| s.diameter).fold(0.0, Real::max);
        let edge = (3.0 * l_max).max(2.0 * (l_max + d_max + skin));
        volume / edge.powi(3)
    }

    #[test]
    fn the_largest_accepted_phi_is_the_box_rule_limit_rounded_down_to_two_digits() {
        for (n, alpha, expected_first_digits) in [(500, 10.0, None), (500, 40.0, None), (500, 0.5, Some(0.999))] {
            let phi = largest_accepted_phi(n, alpha, 1, DEFAULT_SKIN).unwrap();
            assert!(random_configuration(n, alpha, phi, 1, DEFAULT_SKIN).is_ok());
            let expected = expected_first_digits.unwrap_or_else(|| {
                let limit = box_rule_limit(n, alpha, DEFAULT_SKIN);
                let unit = (10.0 as Real).powi(limit.log10().floor() as i32 - 1);
                (limit / unit).floor() * unit
            });
            assert!((phi - expected).abs() <= 1e-12 * expected, "n {n} alpha {alpha}: {phi} against {expected}");
        }
    }

    #[test]
    fn the_smallest_admitted_even_n_is_admitted_and_two_fewer_is_not() {
        for (alpha, phi, rule) in [(40.0, 0.1, BoxRule::LongestRods), (40.0, 0.1, BoxRule::SmallRods), (5.0, 0.6, BoxRule::default())] {
            let n = smallest_admitted_even_n(alpha, phi, DEFAULT_SKIN, rule, 0).unwrap();
            assert_eq!(n % 2, 0);
            assert!(random_configuration_under(n, alpha, phi, 1, DEFAULT_SKIN, rule).is_ok(), "{alpha} {phi} {rule:?}: {n}");
            assert!(random_configuration_under(n - 2, alpha, phi, 1, DEFAULT_SKIN, rule).is_err(), "{alpha} {phi} {rule:?}: {n} - 2");
        }
        // the paper's alpha 40, phi 0.1: its 6144 rods fit the small-rods rule (box about 154 > 120), not the default (168)
        assert!(random_configuration_under(6144, 40.0, 0.1, 1, DEFAULT_SKIN, BoxRule::SmallRods).is_ok());
        let refused = random_configuration(6144, 40.0, 0.1, 1, DEFAULT_SKIN).unwrap_err();
        let EngineError::BoxTooSmall { edge, required, .. } = refused else { panic!("{refused}") };
        assert!((edge - 154.3).abs() < 0.1 && (required - 168.0).abs() < 1e-9, "{edge} {required}");
        assert!(smallest_admitted_even_n(40.0, 0.1, DEFAULT_SKIN, BoxRule::SmallRods, 0).unwrap() < 6144);
        // a backend continuing from such a packing needs the rule too
        let paper = random_configuration_under(6144, 40.0, 0.1, 1, DEFAULT_SKIN, BoxRule::SmallRods).unwrap();
        let law = crate::contact::ContactParameters::elastic();
        assert!(crate::cpu::CpuBackend::new(paper.clone(), law, crate::cpu::CpuOptions::default()).is_err());
        let small_rods = crate::cpu::CpuOptions {
            threads: 1,
            numerics: crate::numerics::NumericsOptions { box_rule: BoxRule::SmallRods, ..Default::default() },
            ..Default::default()
        };
        assert!(crate::cpu::CpuBackend::new(paper, law, small_rods).is_ok());
        // at least `at_least`, even
        assert_eq!(smallest_admitted_even_n(5.0, 0.6, DEFAULT_SKIN, BoxRule::default(), 1001).unwrap(), 1002);
    }

    #[test]
    fn the_smallest_fitting_n_is_start_when_it_fits_else_the_first_multiple_of_64_that_does() {
        assert_eq!(smallest_fitting_n(10.0, 0.4, 1, DEFAULT_SKIN, 2048).unwrap(), (2048, None));
        let (n, refusal) = smallest_fitting_n(40.0, 0.1, 1, DEFAULT_SKIN, 2048).unwrap();
        assert!(matches!(refusal, Some(EngineError::BoxTooSmall { .. })), "{refusal:?}");
        assert_eq!(n % 64, 0);
        assert!(random_configuration(n, 40.0, 0.1, 1, DEFAULT_SKIN).is_ok());
        assert!(random_configuration(n - 64, 40.0, 0.1, 1, DEFAULT_SKIN).is_err(), "{n} - 64 fits too");
        let invalid = smallest_fitting_n(40.0, 1.5, 1, DEFAULT_SKIN, 2048).unwrap_err();
        assert!(matches!(invalid, EngineError::InvalidInput(_)), "{invalid}");
    }
}
