//! The two ends of the overlap of nearly parallel backbones, each as a point-to-segment closest pair.
//!
//! For nearly parallel rods the closest points of the two segments sit at one end of the interval where
//! they overlap (seen along the axis of i), and jump to the other end as the rods turn through parallel.
//! The distance is then `min(r_a, r_b)` of the distances at the two ends: a function with a V-shaped
//! cusp at parallel alignment. `crate::contact` blends the two ends smoothly inside a narrow zone (see
//! there); this query supplies them. Each end is either an end of i with its closest point on segment j,
//! or an end of j with its closest point on segment i, so each distance has the ordinary point-contact
//! gradient.

use crate::vec3::{Real, Vec3};

/// Only axes closer than this to parallel (`1 - (n_i.n_j)^2`, about 17 degrees) are considered.
pub const NEAR_PARALLEL_SIN2: Real = 0.09;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverlapEnd {
    pub s_i: Real,
    pub s_j: Real,
    /// The end is an end of j (projected onto i's axis) rather than an end of i.
    pub from_j: bool,
    /// `D + s_i n_i - s_j n_j`.
    pub separation: Vec3,
    pub distance: Real,
}

/// The two overlap ends, or `None` when the axes are not nearly parallel or the projections do not overlap.
pub fn near_parallel_ends(d: Vec3, n_i: Vec3, h_i: Real, n_j: Vec3, h_j: Real) -> Option<[OverlapEnd; 2]> {
    let b = n_i.dot(n_j);
    if 1.0 - b * b >= NEAR_PARALLEL_SIN2 {
        return None;
    }
    let di = n_i.dot(d);
    // j's ends project onto i's axis at s = -di + b t, t = -+h_j
    let (pa, pb) = (-di - b * h_j, -di + b * h_j);
    let (j_lo, j_hi, t_lo, t_hi) = if pa <= pb { (pa, pb, -h_j, h_j) } else { (pb, pa, h_j, -h_j) };
    let end = |from_j: bool, s_or_t: Real| -> OverlapEnd {
        if from_j {
            // end of j at t, closest point on i
            let t = s_or_t;
            let s = (n_i.dot(n_j * t - d)).clamp(-h_i, h_i);
            let separation = d + n_i * s - n_j * t;
            OverlapEnd { s_i: s, s_j: t, from_j: true, separation, distance: separation.norm() }
        } else {
            // end of i at s, closest point on j
            let s = s_or_t;
            let t = (n_j.dot(d + n_i * s)).clamp(-h_j, h_j);
            let separation = d + n_i * s - n_j * t;
            OverlapEnd { s_i: s, s_j: t, from_j: false, separation, distance: separation.norm() }
        }
    };
    // the overlap's end in i's parameter is j's projected end where that lies inside i
    let lo = if j_lo > -h_i { end(true, t_lo) } else { end(false, -h_i) };
    let hi = if j_hi < h_i { end(true, t_hi) } else { end(false, h_i) };
    if j_lo.max(-h_i) >= j_hi.min(h_i) {
        return None;
    }
    Some([lo, hi])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parallel_rods_overlapping_by_part_have_both_ends_at_the_same_distance() {
        // i along x centred at x = 1, j along x at 0, 0.9 apart in y: overlap s in [-3, 2] of i
        let [a, b] = near_parallel_ends(Vec3::new(1.0, 0.9, 0.0), Vec3::X, 3.0, Vec3::X, 3.0).unwrap();
        assert!((a.distance - 0.9).abs() < 1e-14 && (b.distance - 0.9).abs() < 1e-14);
        assert!((a.s_i + 3.0).abs() < 1e-14 && (b.s_i - 2.0).abs() < 1e-14);
        assert!((b.s_j - 3.0).abs() < 1e-14, "the upper end is j's end");
    }

    #[test]
    fn tilting_makes_one_end_closer() {
        let n_i = Vec3::new(1.0, 0.01, 0.0).normalized();
        let [a, b] = near_parallel_ends(Vec3::new(0.0, 0.9, 0.0), n_i, 3.0, Vec3::X, 3.0).unwrap();
        assert!(a.distance < 0.9 && b.distance > 0.9);
        assert!(((b.distance - a.distance) - 2.0 * 3.0 * 0.01).abs() < 1e-3);
    }

    #[test]
    fn skewed_or_disjoint_rods_have_no_overlap_ends() {
        assert!(near_parallel_ends(Vec3::new(0.0, 0.9, 0.0), Vec3::X, 3.0, Vec3::Y, 3.0).is_none());
        assert!(near_parallel_ends(Vec3::new(7.0, 0.9, 0.0), Vec3::X, 3.0, Vec3::X, 3.0).is_none());
    }
}
