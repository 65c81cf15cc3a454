//! Closest points between two backbone segments.
//!
//! Segment i is `R_i + s n_i`, `s in [-h_i, h_i]`, segment j is `R_j + t n_j`, and `D = R_i - R_j`
//! is the (minimum-image) separation of the centres. We minimise `|D + s n_i - t n_j|` over the
//! rectangle, robustly:
//! - skew axes: the unconstrained minimiser, clamped, then the other parameter re-projected and clamped
//!   (exact for this convex problem);
//! - parallel and nearly parallel axes (`1 - (n_i.n_j)^2` below [`PARALLEL_TOLERANCE`]): every point of the
//!   overlap of the two projected intervals is (nearly) as close as any other, so we take the middle of
//!   that overlap, and the contact point does not jump from one end to the other as the rods turn;
//! - crossing backbones (`r -> 0`): the separation gives no direction, so the normal is `n_i x n_j`
//!   oriented along `D` (and for coincident parallel axes, a fixed perpendicular of `n_i`).

use crate::vec3::{Real, Vec3};

/// Below this value of `1 - (n_i.n_j)^2` the axes are treated as parallel. For `sin^2 theta < 1e-12`
/// the distance varies by less than `1e-6 l` along the overlap, far below any overlap we resolve.
pub const PARALLEL_TOLERANCE: Real = 1e-12;

/// Relative distance below which the backbones are taken to cross.
pub const CROSSING_TOLERANCE: Real = 1e-12;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosestPoints {
    /// Parameter of the closest point on segment i, in `[-h_i, h_i]`.
    pub s_i: Real,
    /// Parameter of the closest point on segment j, in `[-h_j, h_j]`.
    pub s_j: Real,
    /// `r_ij = D + s_i n_i - s_j n_j`, from the point on j to the point on i.
    pub separation: Vec3,
    /// `r = |r_ij|`.
    pub distance: Real,
    /// Unit normal `e`, from j towards i; well defined even when `r = 0`.
    pub normal: Vec3,
    /// The closest point is at an end of either backbone (`|s| = h`).
    pub is_end: bool,
}

/// Closest points of segments `s n_i, |s| <= h_i` (centred at `D`) and `t n_j, |t| <= h_j` (centred at 0).
/// `n_i` and `n_j` must be unit vectors.
#[inline]
pub fn closest_points_segment_segment(d: Vec3, n_i: Vec3, h_i: Real, n_j: Vec3, h_j: Real) -> ClosestPoints {
    let (s_i, s_j, separation) = closest_parameters(d, n_i, h_i, n_j, h_j);
    finish_closest_points(d, n_i, h_i, n_j, h_j, s_i, s_j, separation, separation.norm2())
}

/// The parameters `(s_i, s_j)` of the closest points and `r_ij`, without the distance and the normal (which
/// cost a square root and divisions that a pair found apart does not need).
#[inline]
pub fn closest_parameters(d: Vec3, n_i: Vec3, h_i: Real, n_j: Vec3, h_j: Real) -> (Real, Real, Vec3) {
    let b = n_i.dot(n_j);
    let di = n_i.dot(d);
    let dj = n_j.dot(d);
    let denom = 1.0 - b * b;

    let (s_i, s_j) = if denom > PARALLEL_TOLERANCE {
        // stationary point of r^2: s = b t - di, t = dj + b s
        let s = ((b * dj - di) / denom).clamp(-h_i, h_i);
        let t = dj + b * s;
        if t < -h_j || t > h_j {
            let t = t.clamp(-h_j, h_j);
            ((b * t - di).clamp(-h_i, h_i), t)
        } else {
            (s, t)
        }
    } else {
        // Parallel: j's segment projects onto i's axis as s = b t - di, t in [-h_j, h_j] (|b| = 1).
        let lo = -di - h_j;
        let hi = -di + h_j;
        let (a0, a1) = (lo.max(-h_i), hi.min(h_i));
        let s = if a0 <= a1 {
            0.5 * (a0 + a1)
        } else if hi < -h_i {
            -h_i
        } else {
            h_i
        };
        let t = (dj + b * s).clamp(-h_j, h_j);
        // re-projection keeps s where it is inside the overlap and snaps it to j's end outside it
        ((b * t - di).clamp(-h_i, h_i), t)
    };

    (s_i, s_j, d + n_i * s_i - n_j * s_j)
}

/// [`ClosestPoints`] from the output of [`closest_parameters`] and `|r_ij|^2`.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn finish_closest_points(
    d: Vec3,
    n_i: Vec3,
    h_i: Real,
    n_j: Vec3,
    h_j: Real,
    s_i: Real,
    s_j: Real,
    separation: Vec3,
    distance2: Real,
) -> ClosestPoints {
    let distance = distance2.sqrt();
    // |D| <= r + h_i + h_j, so far from crossing the test against `scale` needs no |D| (same decision)
    let crossing = !(distance > CROSSING_TOLERANCE * 2.0 * (distance + h_i + h_j + 1.0))
        && !(distance > CROSSING_TOLERANCE * d.norm().max(h_i + h_j).max(1.0));
    let normal = if crossing { crossing_normal(d, n_i, n_j) } else { separation / distance };
    let is_end = s_i.abs() >= h_i || s_j.abs() >= h_j;
    ClosestPoints { s_i, s_j, separation, distance, normal, is_end }
}

/// Normal for crossing backbones: along `n_i x n_j`, oriented by `D`; for coincident parallel axes
/// a fixed perpendicular of `n_i` (oriented by `D` where it can be).
fn crossing_normal(d: Vec3, n_i: Vec3, n_j: Vec3) -> Vec3 {
    let mut c = n_i.cross(n_j);
    if c.norm2() < PARALLEL_TOLERANCE {
        let helper = if n_i.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
        c = n_i.cross(helper);
    }
    let c = c.normalized();
    if c.dot(d) < 0.0 {
        -c
    } else {
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn unit(theta: Real, phi: Real) -> Vec3 {
        Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos())
    }

    fn brute_force(d: Vec3, n_i: Vec3, h_i: Real, n_j: Vec3, h_j: Real) -> Real {
        let m = 400;
        let mut best = Real::INFINITY;
        for a in 0..=m {
            let s = -h_i + 2.0 * h_i * a as Real / m as Real;
            // for fixed s the best t is the clamped projection: exact inner minimisation
            let t = (n_j.dot(d + n_i * s)).clamp(-h_j, h_j);
            best = best.min((d + n_i * s - n_j * t).norm());
        }
        best
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]
        #[test]
        fn matches_brute_force_on_random_pairs(
            dx in -6.0..6.0f64, dy in -6.0..6.0f64, dz in -6.0..6.0f64,
            t1 in 0.0..std::f64::consts::PI, p1 in 0.0..std::f64::consts::TAU, t2 in 0.0..std::f64::consts::PI, p2 in 0.0..std::f64::consts::TAU,
            h_i in 0.0..5.0f64, h_j in 0.0..5.0f64,
        ) {
            let (d, n_i, n_j) = (Vec3::new(dx, dy, dz), unit(t1, p1), unit(t2, p2));
            let c = closest_points_segment_segment(d, n_i, h_i, n_j, h_j);
            let bf = brute_force(d, n_i, h_i, n_j, h_j);
            // the grid over s is 400 points: the brute force is an upper bound within its spacing
            prop_assert!(c.distance <= bf + 1e-12, "{} > brute force {}", c.distance, bf);
            prop_assert!(c.distance >= bf - 2.0 * h_i / 400.0 - 1e-12);
            prop_assert!(c.s_i.abs() <= h_i && c.s_j.abs() <= h_j);
            prop_assert!(((d + n_i * c.s_i - n_j * c.s_j) - c.separation).max_abs() < 1e-12);
            prop_assert!((c.normal.norm() - 1.0).abs() < 1e-12);
        }

        #[test]
        fn swapping_the_rods_mirrors_the_result(
            dx in -4.0..4.0f64, dy in -4.0..4.0f64, dz in -4.0..4.0f64,
            t1 in 0.0..std::f64::consts::PI, p1 in 0.0..std::f64::consts::TAU, t2 in 0.0..std::f64::consts::PI, p2 in 0.0..std::f64::consts::TAU,
        ) {
            let (d, n_i, n_j) = (Vec3::new(dx, dy, dz), unit(t1, p1), unit(t2, p2));
            let a = closest_points_segment_segment(d, n_i, 2.0, n_j, 3.0);
            let b = closest_points_segment_segment(-d, n_j, 3.0, n_i, 2.0);
            prop_assert!((a.distance - b.distance).abs() < 1e-12);
        }
    }

    #[test]
    fn parallel_side_by_side_takes_the_middle_of_the_overlap() {
        // i centred at x = 1, j at 0, both along x, one unit apart in y: overlap s in [-2, 2] (i's frame)
        let c = closest_points_segment_segment(Vec3::new(1.0, 1.0, 0.0), Vec3::X, 3.0, Vec3::X, 3.0);
        assert!((c.distance - 1.0).abs() < 1e-14);
        assert!((c.s_i - (-0.5)).abs() < 1e-14, "s_i = {}", c.s_i);
        assert!((c.s_j - 0.5).abs() < 1e-14);
        assert!(!c.is_end);
        assert!((c.normal - Vec3::Y).max_abs() < 1e-14);
    }

    #[test]
    fn antiparallel_gives_the_same_contact_point() {
        let par = closest_points_segment_segment(Vec3::new(1.0, 1.0, 0.0), Vec3::X, 3.0, Vec3::X, 3.0);
        let anti = closest_points_segment_segment(Vec3::new(1.0, 1.0, 0.0), Vec3::X, 3.0, -Vec3::X, 3.0);
        assert!((par.distance - anti.distance).abs() < 1e-14);
        assert!((par.s_i - anti.s_i).abs() < 1e-14);
        assert!((par.s_j + anti.s_j).abs() < 1e-14);
    }

    #[test]
    fn nearly_parallel_agrees_with_parallel() {
        let tilt = 1e-7;
        let n_j = Vec3::new(1.0, tilt, 0.0).normalized();
        let a = closest_points_segment_segment(Vec3::new(1.0, 1.0, 0.0), Vec3::X, 3.0, n_j, 3.0);
        let b = closest_points_segment_segment(Vec3::new(1.0, 1.0, 0.0), Vec3::X, 3.0, Vec3::X, 3.0);
        assert!((a.distance - b.distance).abs() < 1e-6);
    }

    #[test]
    fn collinear_overlapping_rods_have_zero_distance_and_a_perpendicular_normal() {
        let c = closest_points_segment_segment(Vec3::new(1.0, 0.0, 0.0), Vec3::X, 2.0, Vec3::X, 2.0);
        assert!(c.distance < 1e-14);
        assert!(c.normal.dot(Vec3::X).abs() < 1e-14 && (c.normal.norm() - 1.0).abs() < 1e-14);
        assert!((c.s_i + 0.5).abs() < 1e-14 && (c.s_j - 0.5).abs() < 1e-14);
    }

    #[test]
    fn collinear_end_to_end() {
        // i from 4 to 8 on x, j from -2 to 2: end points 2 apart
        let c = closest_points_segment_segment(Vec3::new(6.0, 0.0, 0.0), Vec3::X, 2.0, Vec3::X, 2.0);
        assert!((c.distance - 2.0).abs() < 1e-14);
        assert!((c.s_i + 2.0).abs() < 1e-14 && (c.s_j - 2.0).abs() < 1e-14);
        assert!(c.is_end);
        assert!((c.normal - Vec3::X).max_abs() < 1e-14);
    }

    #[test]
    fn crossing_backbones_take_the_normal_along_the_cross_product() {
        let d = Vec3::new(0.0, 0.0, 1e-15);
        let c = closest_points_segment_segment(d, Vec3::X, 2.0, Vec3::Y, 2.0);
        assert!(c.distance < 1e-14);
        assert!((c.normal - Vec3::Z).max_abs() < 1e-14);
        let c = closest_points_segment_segment(-d, Vec3::X, 2.0, Vec3::Y, 2.0);
        assert!((c.normal + Vec3::Z).max_abs() < 1e-14);
        // crossing slightly apart: the normal is continuous with the exact one
        let c = closest_points_segment_segment(Vec3::new(0.0, 0.0, 1e-6), Vec3::X, 2.0, Vec3::Y, 2.0);
        assert!((c.normal - Vec3::Z).max_abs() < 1e-12 && !c.is_end);
    }

    #[test]
    fn end_to_side_is_an_end_contact() {
        // i along y, its lower end touches the middle of j (along x) from above
        let c = closest_points_segment_segment(Vec3::new(0.3, 3.0, 0.0), Vec3::Y, 2.0, Vec3::X, 2.0);
        assert!((c.s_i + 2.0).abs() < 1e-14 && (c.s_j - 0.3).abs() < 1e-14);
        assert!((c.distance - 1.0).abs() < 1e-14);
        assert!(c.is_end);
        assert!((c.normal - Vec3::Y).max_abs() < 1e-14);
    }

    #[test]
    fn skew_segments_in_the_middle_are_a_side_contact() {
        let c = closest_points_segment_segment(Vec3::new(0.2, 0.1, 0.9), Vec3::X, 2.0, Vec3::Y, 2.0);
        assert!((c.distance - 0.9).abs() < 1e-14 && !c.is_end);
        assert!((c.s_i + 0.2).abs() < 1e-14 && (c.s_j - 0.1).abs() < 1e-14);
    }
}
