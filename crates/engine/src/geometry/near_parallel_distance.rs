//! A smooth distance for nearly parallel backbones, with its exact gradient.
//!
//! For nearly parallel rods the exact distance `min_s f(s)` (`f(s)` the distance from the point `s` of i's
//! backbone to segment j) has a cone-shaped singularity at parallel alignment: the minimiser jumps from one
//! end of the overlap to the other, the torque flips sign and never vanishes, and a minimiser such as FIRE
//! cannot converge. MODEL.md asks for the middle of the overlap when the axes are parallel; it is silent on
//! how to get there without a jump. Our choice (docs/model-notes.md): regularise the minimisation,
//!
//! `r_i = min_s [ f(s) + kappa/2 (s - s_c)^2 ]`, `kappa = chi(theta) 2 c delta_c / L^2`,
//!
//! with `s_c` and `L` the middle and the length of the overlap of the two backbones along i's axis,
//! `delta_c = d_ij - f(s_c)` the overlap at that middle and `c = `[`REGULARISATION`]. The regularised
//! problem is strictly convex, so `r_i` is C1 (Danskin) and its minimiser moves continuously from one end,
//! through the middle at exact alignment, to the other. `chi` goes smoothly from 1 below
//! [`SIN2_FULL`] to 0 at [`SIN2_NONE`] in `1 - (n_i.n_j)^2`, so beyond about 6 degrees the distance is the
//! exact one. The change of the distance is at most `c delta_c / 4` (5 % of the overlap, in the end regime
//! near alignment). The same is done from j's side and the two are averaged, so the result does not depend
//! on which rod is called i.
//!
//! The ends of the overlap, `max` and `min` of the two rods' ends along i's axis, are smoothed
//! (`smooth_min`, over [`END_SMOOTHING`] `d_ij`) where an end of j passes an end of i: with a plain
//! `max` and `min`, `s_c` and `L` have a kink there and the force jumps (FIRE came to rest on such a kink
//! in the quasistatic parity test: docs/model-notes.md).
//!
//! Known kink: `kappa` is proportional to `max(delta_c, 0)`, so the force has a small kink (at most
//! `c/4` of it) where the middle of the overlap starts to touch.

use crate::vec3::{Real, Vec3};

/// `c`: strength of the regularisation relative to the overlap.
pub const REGULARISATION: Real = 0.2;
/// The ends of the overlap along i's axis (`max` and `min` of the two rods' ends) are smoothed over this
/// times `d_ij` where the two ends come that close (see `smooth_min`).
pub const END_SMOOTHING: Real = 0.1;
/// Full regularisation for `1 - (n_i.n_j)^2` below this (about 2.9 degrees) ...
pub const SIN2_FULL: Real = 0.0025;
/// ... none at or above this (about 5.7 degrees).
pub const SIN2_NONE: Real = 0.01;

/// Derivatives of a distance with respect to the separation `D = R_i - R_j` and to rotations of the axes
/// (`d r = grad.d . dD + grad.phi_i . dphi_i + grad.phi_j . dphi_j` for `dn = dphi x n`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DistanceGradient {
    pub d: Vec3,
    pub phi_i: Vec3,
    pub phi_j: Vec3,
}

impl DistanceGradient {
    /// Gradient of `|D + s n_i - t n_j|` with the points `s`, `t` held (optimal or clamped) and unit `e`.
    pub fn of_point(n_i: Vec3, s: Real, n_j: Vec3, t: Real, e: Vec3) -> Self {
        DistanceGradient { d: e, phi_i: (n_i * s).cross(e), phi_j: -(n_j * t).cross(e) }
    }
    fn scaled(self, k: Real) -> Self {
        DistanceGradient { d: self.d * k, phi_i: self.phi_i * k, phi_j: self.phi_j * k }
    }
    fn plus(self, o: Self) -> Self {
        DistanceGradient { d: self.d + o.d, phi_i: self.phi_i + o.phi_i, phi_j: self.phi_j + o.phi_j }
    }
    /// The same gradient seen with the roles of i and j exchanged (`D -> -D`).
    fn swapped(self) -> Self {
        DistanceGradient { d: -self.d, phi_i: self.phi_j, phi_j: self.phi_i }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmoothDistance {
    pub distance: Real,
    /// Contact point parameters on i and j, and the unit normal from j towards i there.
    pub s_i: Real,
    pub s_j: Real,
    pub normal: Vec3,
    pub gradient: DistanceGradient,
}

/// The regularised distance of two nearly parallel backbones, or `None` where it is the exact one
/// (axes more than about 6 degrees apart, no overlap along the axes, or no overlap at its middle).
pub fn near_parallel_distance(d: Vec3, n_i: Vec3, h_i: Real, n_j: Vec3, h_j: Real, d_ij: Real) -> Option<SmoothDistance> {
    let b = n_i.dot(n_j);
    if 1.0 - b * b >= SIN2_NONE {
        return None;
    }
    let from_i = one_side(d, n_i, h_i, n_j, h_j, d_ij);
    let from_j = one_side(-d, n_j, h_j, n_i, h_i, d_ij);
    if from_i.is_none() && from_j.is_none() {
        return None;
    }
    let exact_i = || exact_side(d, n_i, h_i, n_j, h_j);
    let a = from_i.unwrap_or_else(exact_i);
    let bj = from_j.unwrap_or_else(|| exact_side(-d, n_j, h_j, n_i, h_i));
    let normal = (a.normal - bj.normal).normalized();
    Some(SmoothDistance {
        distance: 0.5 * (a.distance + bj.distance),
        s_i: 0.5 * (a.s_i + bj.s_j),
        s_j: 0.5 * (a.s_j + bj.s_i),
        normal,
        gradient: a.gradient.scaled(0.5).plus(bj.gradient.swapped().scaled(0.5)),
    })
}

/// `f(s)`: distance from the point `s` of i's backbone to segment j, with the closest parameter on j,
/// the unit separation, and the first and second derivatives along s.
struct PointToSegment {
    f: Real,
    t: Real,
    e: Vec3,
    df: Real,
    d2f: Real,
}

fn point_to_segment(d: Vec3, n_i: Vec3, s: Real, n_j: Vec3, h_j: Real) -> PointToSegment {
    let p = d + n_i * s;
    let t_free = n_j.dot(p);
    let t = t_free.clamp(-h_j, h_j);
    let sep = p - n_j * t;
    let f = sep.norm();
    let e = if f > 0.0 { sep / f } else { Vec3::ZERO };
    let df = e.dot(n_i);
    let b = n_i.dot(n_j);
    let curvature = if t_free.abs() < h_j { 1.0 - b * b } else { 1.0 };
    let d2f = if f > 0.0 { (curvature - df * df).max(0.0) / f } else { 0.0 };
    PointToSegment { f, t, e, df, d2f }
}

/// The exact minimum over i's segment of `f(s)` (used for a side whose regularisation is off).
fn exact_side(d: Vec3, n_i: Vec3, h_i: Real, n_j: Vec3, h_j: Real) -> SmoothDistance {
    let cp = super::closest_points_segment_segment(d, n_i, h_i, n_j, h_j);
    SmoothDistance {
        distance: cp.distance,
        s_i: cp.s_i,
        s_j: cp.s_j,
        normal: cp.normal,
        gradient: DistanceGradient::of_point(n_i, cp.s_i, n_j, cp.s_j, cp.normal),
    }
}

/// `3u^2 - 2u^3` on `[0, 1]` and its derivative in `u`.
fn smoothstep(u: Real) -> (Real, Real) {
    if u <= 0.0 {
        (0.0, 0.0)
    } else if u >= 1.0 {
        (1.0, 0.0)
    } else {
        (u * u * (3.0 - 2.0 * u), 6.0 * u * (1.0 - u))
    }
}

/// `min(a, b)`, smoothed where `|a - b| < w` to `(a + b)/2 - (w^2 + (a - b)^2) / (4 w)` (C1, at most `w/4`
/// below the minimum), and its derivative in `a` (that in `b` is one minus it).
fn smooth_min(a: Real, b: Real, w: Real) -> (Real, Real) {
    let u = a - b;
    if u <= -w {
        (a, 1.0)
    } else if u >= w {
        (b, 0.0)
    } else {
        (0.5 * (a + b) - (w * w + u * u) / (4.0 * w), 0.5 - u / (2.0 * w))
    }
}

/// The root of an increasing `g` (`gh(s) = (g(s), g'(s))`, `g' > 0`) in `[a, z]`, where `g(a) < 0 < g(z)`, from `s`, to
/// `tol`: Newton's step where it lands inside the bracket and is at most half the step before last,
/// otherwise bisection (the rule of Numerical Recipes' `rtsafe`). Plain Newton kept inside the bracket
/// can fall into a two-cycle where `f` passes from the side to the end regime (curvature `sin^2/f`
/// against `1/f`): the bracket then shrinks by an ulp per iteration, the iterations run out on either
/// point of the cycle, and the distance jumps (issue 22: FIRE cycled between the two). With this rule
/// the bracket shrinks at least as fast as by bisection.
fn root_in_bracket(gh: impl Fn(Real) -> (Real, Real), mut s: Real, mut a: Real, mut z: Real, tol: Real) -> Real {
    let mut step_before = z - a;
    let mut step = step_before;
    for _ in 0..200 {
        let (gs, hs) = gh(s);
        if gs == 0.0 {
            break;
        }
        if gs > 0.0 {
            z = s;
        } else {
            a = s;
        }
        let newton = s - gs / hs;
        let next = if newton > a && newton < z && 2.0 * (gs / hs).abs() <= step_before.abs() { newton } else { 0.5 * (a + z) };
        step_before = step;
        step = next - s;
        s = next;
        if step.abs() <= tol || z - a <= tol {
            break;
        }
    }
    s
}

/// The regularised minimisation along i's axis.
fn one_side(d: Vec3, n_i: Vec3, h_i: Real, n_j: Vec3, h_j: Real, d_ij: Real) -> Option<SmoothDistance> {
    let b = n_i.dot(n_j);
    let sin2 = 1.0 - b * b;
    // chi(theta) and its gradient (b depends on the axes only: db/dphi_i = n_i x n_j = -db/dphi_j)
    let (step, dstep) = smoothstep((sin2 - SIN2_FULL) / (SIN2_NONE - SIN2_FULL));
    let chi = 1.0 - step;
    let dchi_db = dstep / (SIN2_NONE - SIN2_FULL) * 2.0 * b;
    let grad_chi = DistanceGradient { d: Vec3::ZERO, phi_i: n_i.cross(n_j) * dchi_db, phi_j: n_j.cross(n_i) * dchi_db };

    // the overlap along i's axis: j's ends project to s = b t - di, t = -+h_j
    let di = n_i.dot(d);
    let end_of_j = |t: Real| {
        let s = b * t - di;
        let grad = DistanceGradient { d: -n_i, phi_i: n_i.cross(n_j * t - d), phi_j: n_j.cross(n_i * t) };
        (s, grad)
    };
    let (pa, pb) = (end_of_j(-h_j), end_of_j(h_j));
    let (j_lo, j_hi) = if pa.0 <= pb.0 { (pa, pb) } else { (pb, pa) };
    // lo = max(j_lo, -h_i), hi = min(j_hi, h_i), each smoothed where the two ends are within END_SMOOTHING
    // d_ij of each other (a plain max and min put a kink into s_c and L, and so a jump into the force)
    let w = END_SMOOTHING * d_ij;
    let (minus_lo, weight_lo) = smooth_min(-j_lo.0, h_i, w);
    let (lo, grad_lo) = (-minus_lo, j_lo.1.scaled(weight_lo));
    let (hi, weight_hi) = smooth_min(j_hi.0, h_i, w);
    let grad_hi = j_hi.1.scaled(weight_hi);
    let len = hi - lo;
    if !(len > 1e-9 * d_ij) || chi == 0.0 {
        return None;
    }
    let s_c = 0.5 * (lo + hi);
    let grad_len = grad_hi.plus(grad_lo.scaled(-1.0));
    let grad_sc = grad_hi.plus(grad_lo).scaled(0.5);

    // overlap at the middle, and kappa
    let mid = point_to_segment(d, n_i, s_c, n_j, h_j);
    let delta_c = d_ij - mid.f;
    if !(delta_c > 0.0) || mid.f == 0.0 {
        return None;
    }
    let grad_delta_c = DistanceGradient::of_point(n_i, s_c, n_j, mid.t, mid.e).plus(grad_sc.scaled(mid.df)).scaled(-1.0);
    let base = 2.0 * REGULARISATION / (len * len);
    let kappa = chi * base * delta_c;
    let grad_kappa = grad_chi.scaled(base * delta_c).plus(grad_delta_c.scaled(chi * base)).plus(grad_len.scaled(-2.0 * kappa / len));

    // strictly convex 1-D minimisation: safeguarded Newton on phi'(s) = f'(s) + kappa (s - s_c)
    let dphi = |s: Real| {
        let p = point_to_segment(d, n_i, s, n_j, h_j);
        (p.df + kappa * (s - s_c), p.d2f + kappa)
    };
    let (a, z) = (-h_i, h_i);
    let s_star = if dphi(a).0 >= 0.0 {
        a
    } else if dphi(z).0 <= 0.0 {
        z
    } else {
        root_in_bracket(dphi, s_c.clamp(a, z), a, z, 1e-15 * (1.0 + h_i))
    };
    let p = point_to_segment(d, n_i, s_star, n_j, h_j);
    if p.f == 0.0 {
        return None;
    }
    let offset = s_star - s_c;
    let distance = p.f + 0.5 * kappa * offset * offset;
    // Danskin: the minimiser is held; kappa and s_c move with the configuration
    let gradient = DistanceGradient::of_point(n_i, s_star, n_j, p.t, p.e)
        .plus(grad_kappa.scaled(0.5 * offset * offset))
        .plus(grad_sc.scaled(-kappa * offset));
    Some(SmoothDistance { distance, s_i: s_star, s_j: p.t, normal: p.e, gradient })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(x: Real, y: Real, z: Real) -> Vec3 {
        Vec3::new(x, y, z).normalized()
    }

    /// Central differences of the distance against its gradient, in D and in rotations of both axes.
    fn check_gradient(d: Vec3, n_i: Vec3, h_i: Real, n_j: Vec3, h_j: Real, d_ij: Real) {
        let r = |d: Vec3, n_i: Vec3, n_j: Vec3| near_parallel_distance(d, n_i, h_i, n_j, h_j, d_ij).map(|x| x.distance);
        let g = near_parallel_distance(d, n_i, h_i, n_j, h_j, d_ij).expect("regularised").gradient;
        let h = 1e-7;
        for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
            let fd = (r(d + axis * h, n_i, n_j).unwrap() - r(d - axis * h, n_i, n_j).unwrap()) / (2.0 * h);
            assert!((fd - g.d.dot(axis)).abs() < 1e-6, "dD {axis:?}: {fd} vs {}", g.d.dot(axis));
            let fi = (r(d, n_i.rotated(axis, h), n_j).unwrap() - r(d, n_i.rotated(axis, -h), n_j).unwrap()) / (2.0 * h);
            assert!((fi - g.phi_i.dot(axis)).abs() < 1e-6, "dphi_i {axis:?}: {fi} vs {}", g.phi_i.dot(axis));
            let fj = (r(d, n_i, n_j.rotated(axis, h)).unwrap() - r(d, n_i, n_j.rotated(axis, -h)).unwrap()) / (2.0 * h);
            assert!((fj - g.phi_j.dot(axis)).abs() < 1e-6, "dphi_j {axis:?}: {fj} vs {}", g.phi_j.dot(axis));
        }
    }

    #[test]
    fn the_gradient_is_exact_in_every_regime() {
        // exactly parallel, tilted inside the full zone, in the fading zone, partial overlap, crossing in projection
        check_gradient(Vec3::new(0.3, 0.95, 0.0), Vec3::X, 2.0, Vec3::X, 2.0, 1.0);
        check_gradient(Vec3::new(0.3, 0.95, 0.01), unit(1.0, 0.01, 0.02), 2.0, Vec3::X, 2.8, 1.2);
        check_gradient(Vec3::new(0.3, 0.95, 0.01), unit(1.0, 0.07, 0.0), 2.0, Vec3::X, 2.0, 1.0);
        check_gradient(Vec3::new(3.1, 0.97, 0.0), unit(1.0, 0.02, 0.0), 2.0, Vec3::X, 2.0, 1.0);
        check_gradient(Vec3::new(0.0, 0.0, 0.9), unit(1.0, 0.03, 0.0), 2.0, unit(1.0, -0.03, 0.0), 2.0, 1.0);
    }

    /// The pair of the alpha-10 packing (N 2300, phi 0.44, seed 7) that FIRE cycled on (issue 22), at two
    /// configurations 1e-14 apart: from j's side the Newton iteration of the regularised minimisation fell
    /// into a two-cycle between the side and the end regime and ended on either point, so the distance
    /// jumped by 0.018 (the energy by 7e-4) and its gradient was not the gradient of anything.
    #[test]
    fn the_pair_fire_cycled_on_has_a_continuous_distance_and_its_gradient() {
        let (h_i, h_j, d_ij) = (7.0, 5.0, 1.2);
        let bx = crate::boundary::LeesEdwardsBox::cubic(43.44100556114225);
        // centres and axes of the two rods (i: d 1.4, j: d 1.0), as FIRE held them at iterations 10004 and 10005
        let configurations = [
            (
                Vec3::new(27.04621596106825, 0.5945785868144428, 41.92218130013622),
                Vec3::new(-0.7269537542569853, 0.6817222876785881, -0.0824194252221361),
                Vec3::new(31.273993526487573, 38.59781995948936, 42.06379113254558),
                Vec3::new(-0.7540952304338437, 0.6566711074793529, -0.01111035727456421),
            ),
            (
                Vec3::new(27.046215961068263, 0.5945785868144577, 41.922181300136224),
                Vec3::new(-0.726953754256986, 0.6817222876785872, -0.08241942522213667),
                Vec3::new(31.273993526487565, 38.59781995948935, 42.063791132545575),
                Vec3::new(-0.7540952304338434, 0.6566711074793533, -0.011110357274564152),
            ),
        ]
        .map(|(r_i, n_i, r_j, n_j)| (bx.minimum_image(r_i - r_j), n_i, n_j));
        let r: Vec<SmoothDistance> =
            configurations.iter().map(|&(d, n_i, n_j)| near_parallel_distance(d, n_i, h_i, n_j, h_j, d_ij).expect("regularised")).collect();
        assert!((r[0].distance - r[1].distance).abs() < 1e-12, "{} vs {}", r[0].distance, r[1].distance);
        assert!((r[0].s_j - r[1].s_j).abs() < 1e-9, "the contact point moved from {} to {}", r[0].s_j, r[1].s_j);
        for &(d, n_i, n_j) in &configurations {
            check_gradient(d, n_i, h_i, n_j, h_j, d_ij);
        }
    }

    /// The pair of the quasistatic parity packing (150 rods, alpha 1, phi 0.76, seed 3, third strain step)
    /// whose FIRE stopped on 2000 uphill steps at a residual of 2.6e-6: rods 83 and 77, nearly antiparallel
    /// (`sin^2 = 8.2e-3`, the fading zone), side by side, with j's end projecting onto i's end to 2e-16.
    /// With a plain `min` of the two ends the middle and the length of the overlap have a kink there, the
    /// gradient jumped by 1.3e-4 between configurations 1e-14 apart, and FIRE sat on the kink.
    #[test]
    fn the_gradient_is_continuous_where_an_end_of_one_rod_passes_the_end_of_the_other() {
        let (h_i, h_j, d_ij) = (0.7, 0.7, 1.4);
        let d = Vec3::new(1.288388067806013, 0.21425528410957906, -0.05724870675337579);
        let n_i = Vec3::new(0.08086510196231776, -0.6914509712703267, -0.7178832701866968);
        let n_j = Vec3::new(-0.06540720093599434, 0.6253182210525199, 0.7776239582763833);
        let g = |d: Vec3| near_parallel_distance(d, n_i, h_i, n_j, h_j, d_ij).expect("regularised").gradient;
        let g0 = g(d);
        for h in [1e-14, 1e-12, 1e-10] {
            for axis in [Vec3::X, Vec3::Y, Vec3::Z, n_i] {
                for sign in [-1.0, 1.0] {
                    let gh = g(d + axis * (sign * h));
                    let jump = (gh.d - g0.d).norm().max((gh.phi_i - g0.phi_i).norm()).max((gh.phi_j - g0.phi_j).norm());
                    assert!(jump < 1e-8, "the gradient moved by {jump:e} under a displacement of {h:e} along {axis:?}");
                }
            }
        }
        check_gradient(d, n_i, h_i, n_j, h_j, d_ij);
        // and through the crossing: j slid along i's axis so that its end passes i's end
        for k in -20..=20 {
            check_gradient(d + n_i * (0.01 * k as Real), n_i, h_i, n_j, h_j, d_ij);
        }
    }

    #[test]
    fn the_smoothed_minimum_is_the_minimum_away_from_the_crossing_and_c1_across_it() {
        let w = 0.1;
        assert_eq!(smooth_min(1.0, 2.0, w), (1.0, 1.0));
        assert_eq!(smooth_min(2.0, 1.0, w), (1.0, 0.0));
        for k in -120..=120 {
            let a = 1.0 + 1e-3 * k as Real;
            let (v, da) = smooth_min(a, 1.0, w);
            assert!(v <= a.min(1.0) && v >= a.min(1.0) - w / 4.0);
            let fd = (smooth_min(a + 1e-7, 1.0, w).0 - smooth_min(a - 1e-7, 1.0, w).0) / 2e-7;
            assert!((fd - da).abs() < 1e-6, "{a}: {fd} vs {da}");
            let db = (smooth_min(a, 1.0 + 1e-7, w).0 - smooth_min(a, 1.0 - 1e-7, w).0) / 2e-7;
            assert!((db - (1.0 - da)).abs() < 1e-6, "{a}: {db} vs {}", 1.0 - da);
        }
    }

    #[test]
    fn exactly_parallel_rods_touch_at_the_middle_of_their_overlap() {
        let r = near_parallel_distance(Vec3::new(1.0, 0.9, 0.0), Vec3::X, 3.0, Vec3::X, 3.0, 1.0).unwrap();
        assert!((r.distance - 0.9).abs() < 1e-14);
        assert!((r.s_i + 0.5).abs() < 1e-12 && (r.s_j - 0.5).abs() < 1e-12);
        assert!((r.gradient.d - Vec3::Y).max_abs() < 1e-12);
    }

    #[test]
    fn the_distance_is_exact_beyond_six_degrees_and_close_to_it_below() {
        let d = Vec3::new(0.2, 0.9, 0.0);
        assert!(near_parallel_distance(d, unit(1.0, 0.11, 0.0), 3.0, Vec3::X, 3.0, 1.0).is_none());
        let n_i = unit(1.0, 0.02, 0.0);
        let smooth = near_parallel_distance(d, n_i, 3.0, Vec3::X, 3.0, 1.0).unwrap().distance;
        let exact = super::super::closest_points_segment_segment(d, n_i, 3.0, Vec3::X, 3.0).distance;
        assert!(smooth >= exact - 1e-15 && smooth - exact <= REGULARISATION / 4.0 * (1.0 - exact) + 1e-12, "{smooth} vs {exact}");
    }

    #[test]
    fn the_result_does_not_depend_on_which_rod_is_called_i() {
        let (d, n_i, n_j) = (Vec3::new(0.4, 0.9, 0.05), unit(1.0, 0.02, 0.01), unit(1.0, -0.01, 0.0));
        let a = near_parallel_distance(d, n_i, 2.0, n_j, 2.8, 1.2).unwrap();
        let b = near_parallel_distance(-d, n_j, 2.8, n_i, 2.0, 1.2).unwrap();
        assert!((a.distance - b.distance).abs() < 1e-15);
        assert!((a.gradient.d + b.gradient.d).max_abs() < 1e-14);
        assert!((a.gradient.phi_i - b.gradient.phi_j).max_abs() < 1e-14);
    }
}
