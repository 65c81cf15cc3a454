//! The periodic box with Lees-Edwards boundaries: the one place where separations are computed.
//!
//! x is the flow direction, y the gradient, z the vorticity. Under a shear strain `gamma` the images
//! of the box across a y face are displaced along x by the offset `Delta = (gamma Ly) mod Lx`.
//! Every separation in the engine goes through [`LeesEdwardsBox::minimum_image`], and every position
//! update through [`LeesEdwardsBox::wrap`].

use crate::error::EngineError;
use crate::particle::Shape;
use crate::vec3::{Real, Vec3};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LeesEdwardsBox {
    /// Edge lengths `Lx, Ly, Lz`.
    pub lengths: Vec3,
    /// Accumulated shear strain `gamma` (not wrapped: it is the physical strain).
    pub strain: Real,
}

/// Result of wrapping a position into the primary box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wrapped {
    pub position: Vec3,
    /// Number of times the position crossed the y faces (+1 for leaving through the top).
    pub y_images: i64,
}

impl LeesEdwardsBox {
    pub fn cubic(edge: Real) -> Self {
        LeesEdwardsBox { lengths: Vec3::new(edge, edge, edge), strain: 0.0 }
    }

    pub fn volume(&self) -> Real {
        self.lengths.x * self.lengths.y * self.lengths.z
    }

    /// `Delta = (gamma Ly) mod Lx`, in `[0, Lx)`.
    #[inline]
    pub fn lees_edwards_offset(&self) -> Real {
        (self.strain * self.lengths.y).rem_euclid(self.lengths.x)
    }

    /// Minimum image of `D = A - B`: first across y (shifting x by the offset), then x and z.
    #[inline]
    pub fn minimum_image(&self, mut d: Vec3) -> Vec3 {
        self.minimum_image_with_offset(&mut d, self.lees_edwards_offset());
        d
    }

    /// The same with the offset computed once by the caller (hot loops).
    ///
    /// A component already under half the edge is kept without the division (the common case in the hot
    /// loops): that is `round(D/L) = 0` except within a rounding error of `|D| = L/2`, where both images are
    /// half a box apart, far beyond any contact or listed pair (`check_box`).
    #[inline]
    pub fn minimum_image_with_offset(&self, d: &mut Vec3, offset: Real) {
        let l = self.lengths;
        let k = image_shift(d.y, l.y);
        d.y -= k * l.y;
        d.x -= k * offset;
        d.x -= image_shift(d.x, l.x) * l.x;
        d.z -= image_shift(d.z, l.z) * l.z;
    }

    /// Bring a position into `[0, L)` in each direction; crossing a y face shifts x by `-+Delta`.
    #[inline]
    pub fn wrap(&self, p: Vec3) -> Wrapped {
        let l = self.lengths;
        let ky = floor_inside(p.y / l.y);
        let mut q = p;
        q.y -= ky * l.y;
        // ky = +-0 times any offset is the zero it is: the offset (a remainder) only where needed
        q.x -= ky * if ky == 0.0 { 0.0 } else { self.lees_edwards_offset() };
        q.x -= floor_inside(q.x / l.x) * l.x;
        q.z -= floor_inside(q.z / l.z) * l.z;
        // floor can leave exactly L after rounding of a tiny negative number
        if q.x >= l.x {
            q.x -= l.x;
        }
        if q.y >= l.y {
            q.y -= l.y;
        }
        if q.z >= l.z {
            q.z -= l.z;
        }
        Wrapped { position: q, y_images: ky as i64 }
    }
}

/// `q.floor()`, bit for bit, without the library call in the common case `0 <= q < 1` (a rod that stays
/// inside the box), where it is a zero with the sign of `q`.
#[inline(always)]
fn floor_inside(q: Real) -> Real {
    if (0.0..1.0).contains(&q) {
        (0.0 as Real).copysign(q)
    } else {
        q.floor()
    }
}

/// The number of edges `l` to take off a separation component `x`: `round(x / l)`, a zero with the sign of
/// `x` (as `round` gives) without division or library call when `|x| < l/2`.
#[inline(always)]
pub(crate) fn image_shift(x: Real, l: Real) -> Real {
    if x.abs() < 0.5 * l {
        (0.0 as Real).copysign(x)
    } else {
        (x / l).round()
    }
}

/// Which rods the box edge is measured against (MODEL.md: at least three rod lengths).
///
/// The default reads the rule with the longest rods, `3 l_max = 3 alpha d_large`. The paper's own systems
/// read it with the small rods: its 6144 rods at alpha 40, phi 0.1 have a box of about 154, three lengths of
/// the small rods (120) but not of the large ones (168). Either way the box also holds the bound of
/// unambiguous minimum images, `2 (l_max + d_max + skin)`, which the engine needs for its own correctness.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoxRule {
    /// Every edge at least three lengths of the longest rods.
    #[default]
    LongestRods,
    /// Every edge at least three lengths of the small rods (the paper's reading).
    SmallRods,
}

impl BoxRule {
    /// Every rule, in the order the messages list them.
    pub const ALL: [BoxRule; 2] = [BoxRule::LongestRods, BoxRule::SmallRods];

    /// The name in campaign files.
    pub fn as_str(self) -> &'static str {
        match self {
            BoxRule::LongestRods => "longest_rods",
            BoxRule::SmallRods => "small_rods",
        }
    }

    /// The rod length the rule measures the edge against, and how the refusal words it.
    fn length(self, shapes: &[Shape]) -> (Real, &'static str) {
        let lengths = shapes.iter().map(|s| s.length);
        match self {
            BoxRule::LongestRods => (lengths.fold(0.0, Real::max), "three rod lengths"),
            BoxRule::SmallRods => (lengths.fold(Real::INFINITY, Real::min), "three lengths of the small rods"),
        }
    }
}

impl std::str::FromStr for BoxRule {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        BoxRule::ALL
            .into_iter()
            .find(|r| r.as_str() == s)
            .ok_or_else(|| format!("`{s}` is not a box rule: accepted are longest_rods and small_rods"))
    }
}

/// Check that the box can hold these rods: every edge at least three rod lengths (MODEL.md; of the
/// longest or of the small rods, as `rule` says), and at least `2 (l_max + d_max + skin)` so that the
/// minimum image of two centres is the image that the contact and the neighbour list see (this second
/// bound matters only for short rods, `alpha < ~3`, or for the small-rods rule).
pub fn check_box(bx: &LeesEdwardsBox, shapes: &[Shape], skin: Real, rule: BoxRule) -> Result<(), EngineError> {
    let l_max = shapes.iter().map(|s| s.length).fold(0.0, Real::max);
    let d_max = shapes.iter().map(|s| s.diameter).fold(0.0, Real::max);
    let (l_rule, by_length_reason) = rule.length(shapes);
    let by_length = if shapes.is_empty() { 0.0 } else { 3.0 * l_rule };
    let by_image = 2.0 * (l_max + d_max + skin);
    let (required, reason) = if by_length >= by_image {
        (by_length, by_length_reason)
    } else {
        (by_image, "twice the reach of a pair, 2 (l + d + skin), for unambiguous minimum images")
    };
    let edge = bx.lengths.x.min(bx.lengths.y).min(bx.lengths.z);
    if edge < required {
        let particles_needed = (shapes.len() as Real * (required / edge).powi(3)).ceil() as usize;
        return Err(EngineError::BoxTooSmall { edge, required, reason, particles_needed });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fast_paths_of_image_shift_and_floor_are_bit_identical_to_the_library() {
        let tiny = Real::MIN_POSITIVE;
        let half_below = 0.5 - Real::EPSILON / 4.0;
        let one_below = 1.0 - Real::EPSILON / 2.0;
        for q in [
            0.0,
            -0.0,
            tiny,
            -tiny,
            0.3,
            -0.3,
            half_below,
            -half_below,
            0.5,
            -0.5,
            one_below,
            1.0,
            -1.0,
            1.5,
            -2.5,
            7.25,
            Real::NAN,
            Real::INFINITY,
            -Real::INFINITY,
        ] {
            if !(q.abs() > 0.5 - Real::EPSILON && q.abs() < 0.5 + Real::EPSILON) {
                // (at exactly half a box either image is as far; see minimum_image_with_offset)
                assert_eq!(image_shift(q * 3.0, 3.0).to_bits(), (q * 3.0 / 3.0).round().to_bits(), "image shift {q}");
            }
            assert_eq!(floor_inside(q).to_bits(), q.floor().to_bits(), "floor {q}");
        }
    }

    #[test]
    fn minimum_image_without_strain_is_componentwise() {
        let b = LeesEdwardsBox::cubic(10.0);
        let d = b.minimum_image(Vec3::new(9.0, -6.0, 4.0));
        assert_eq!(d, Vec3::new(-1.0, 4.0, 4.0));
    }

    #[test]
    fn crossing_the_y_face_shifts_x_by_the_offset() {
        let mut b = LeesEdwardsBox::cubic(10.0);
        b.strain = 0.25; // Delta = 2.5
                         // A near the top, B near the bottom: B's image above the box sits at x + 2.5.
        let a = Vec3::new(5.0, 9.5, 5.0);
        let bpos = Vec3::new(3.0, 0.5, 5.0);
        let d = b.minimum_image(a - bpos);
        assert!((d.y - (-1.0)).abs() < 1e-12);
        assert!((d.x - (2.0 - 2.5)).abs() < 1e-12);
        // wrapping a point that leaves through the top moves it by -Delta along x
        let w = b.wrap(Vec3::new(5.0, 10.5, 5.0));
        assert_eq!(w.y_images, 1);
        assert!((w.position.x - 2.5).abs() < 1e-12 && (w.position.y - 0.5).abs() < 1e-12);
    }

    #[test]
    fn wrapping_preserves_every_minimum_image_separation() {
        let mut b = LeesEdwardsBox { lengths: Vec3::new(7.0, 9.0, 8.0), strain: 3.37 };
        let pts = [Vec3::new(1.0, 8.7, 2.0), Vec3::new(6.5, 0.2, 7.9), Vec3::new(-3.0, 20.0, -1.0)];
        for _ in 0..3 {
            for p in pts {
                for q in pts {
                    let d0 = b.minimum_image(p - q);
                    let d1 = b.minimum_image(b.wrap(p).position - b.wrap(q).position);
                    assert!((d0 - d1).max_abs() < 1e-9, "{d0:?} {d1:?}");
                }
            }
            b.strain += 11.9; // offsets wrapping many times
        }
    }
}
