//! The Cundall-Strack contact law and the canonical evaluation of one pair.
//!
//! Each pair `(i, j)`, `i < j`, is evaluated exactly once per force evaluation; the result is the force on
//! `i` and the two torques, which the caller mirrors onto `j` (force `-F`), so both sides see bit-identical
//! numbers and Newton's third law holds to round-off.
//!
//! The law has four variants, chosen at compile time through the [`ContactLaw`] trait so that the inner loop
//! of each carries only what it needs:
//!
//! | variant            | normal                 | tangential                                  | history |
//! |--------------------|------------------------|---------------------------------------------|---------|
//! | [`Elastic`]        | `k_n delta e`          | none                                        | none    |
//! | [`ViscousTangential`] (`mu = 0`) | `k_n delta e - c_n v_n` | `-c_t v_t`                     | none    |
//! | [`CappedSpring`] (finite `mu`)   | same           | `-k_t xi - c_t v_t`, capped at `mu |F_n|`     | `xi`    |
//! | [`UncappedSpring`] (`mu = inf`)  | same           | `-k_t xi - c_t v_t`                           | `xi`    |

use crate::boundary::LeesEdwardsBox;
use crate::geometry::{closest_points_segment_segment, near_parallel_ends, OverlapEnd, PARALLEL_TOLERANCE};
use crate::vec3::{Real, Vec3};
use serde::{Deserialize, Serialize};

/// Contact-law parameters (MODEL.md). Units: stiffness in `k_n`, damping in `sqrt(m k_n)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactParameters {
    pub k_n: Real,
    pub k_t: Real,
    pub c_n: Real,
    pub c_t: Real,
    /// Friction coefficient; `0` is frictionless (viscous tangential only), `INFINITY` never slides.
    pub mu: Real,
}

impl ContactParameters {
    /// The standard frictional law of MODEL.md with friction `mu`:
    /// `k_n = 1, k_t = 2/7 k_n, c_n = 0.5, c_t = 0.1 c_n`.
    pub fn standard(mu: Real) -> Self {
        ContactParameters { k_n: 1.0, k_t: 2.0 / 7.0, c_n: 0.5, c_t: 0.05, mu }
    }

    /// The purely elastic normal law used for energy minimisation: `k_t = c_t = c_n = 0`.
    pub fn elastic() -> Self {
        ContactParameters { k_n: 1.0, k_t: 0.0, c_n: 0.0, c_t: 0.0, mu: 0.0 }
    }

    /// Which variant of the law these parameters select, or why they cannot be used.
    pub fn kind(&self) -> Result<LawKind, String> {
        let finite_nonneg = |v: Real| v.is_finite() && v >= 0.0;
        if !(finite_nonneg(self.k_n) && self.k_n > 0.0) {
            return Err(format!("k_n = {} must be positive and finite", self.k_n));
        }
        for (name, v) in [("k_t", self.k_t), ("c_n", self.c_n), ("c_t", self.c_t)] {
            if !finite_nonneg(v) {
                return Err(format!("{name} = {v} must be non-negative and finite"));
            }
        }
        if self.mu.is_nan() || self.mu < 0.0 {
            return Err(format!("mu = {} must be non-negative (inf is accepted)", self.mu));
        }
        Ok(if self.k_t == 0.0 && self.c_n == 0.0 && self.c_t == 0.0 {
            LawKind::Elastic
        } else if self.mu == 0.0 {
            LawKind::ViscousTangential
        } else if self.k_t == 0.0 {
            return Err(format!(
                "mu = {} with k_t = 0 has no tangential spring to cap; use mu = 0 for a purely viscous tangential force",
                self.mu
            ));
        } else if self.mu.is_infinite() {
            LawKind::UncappedSpring
        } else {
            LawKind::CappedSpring
        })
    }
}

/// The run-time name of a compile-time law variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LawKind {
    Elastic,
    ViscousTangential,
    CappedSpring,
    UncappedSpring,
}

impl LawKind {
    /// Whether the variant keeps a tangential spring per contact (the contact history).
    pub fn has_spring(self) -> bool {
        matches!(self, LawKind::CappedSpring | LawKind::UncappedSpring)
    }
}

/// Compile-time selection of the law's terms; see the module table.
pub trait ContactLaw: Send + Sync + 'static {
    const KIND: LawKind;
    /// Normal and tangential dashpots.
    const DAMPED: bool;
    /// Tangential spring with history.
    const SPRING: bool;
    /// Coulomb cap on the tangential force.
    const CAP: bool;
}

pub struct Elastic;
pub struct ViscousTangential;
pub struct CappedSpring;
pub struct UncappedSpring;

impl ContactLaw for Elastic {
    const KIND: LawKind = LawKind::Elastic;
    const DAMPED: bool = false;
    const SPRING: bool = false;
    const CAP: bool = false;
}
impl ContactLaw for ViscousTangential {
    const KIND: LawKind = LawKind::ViscousTangential;
    const DAMPED: bool = true;
    const SPRING: bool = false;
    const CAP: bool = false;
}
impl ContactLaw for CappedSpring {
    const KIND: LawKind = LawKind::CappedSpring;
    const DAMPED: bool = true;
    const SPRING: bool = true;
    const CAP: bool = true;
}
impl ContactLaw for UncappedSpring {
    const KIND: LawKind = LawKind::UncappedSpring;
    const DAMPED: bool = true;
    const SPRING: bool = true;
    const CAP: bool = false;
}

/// What a pair evaluation needs to know about one rod.
#[derive(Clone, Copy, Debug)]
pub struct Body {
    pub position: Vec3,
    pub axis: Vec3,
    pub half_length: Real,
    pub diameter: Real,
    /// Peculiar velocity `u`.
    pub velocity: Vec3,
    pub angular_velocity: Vec3,
}

/// The outcome of one pair evaluation; all zero when the rods do not touch.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairResult {
    /// Total contact force on i (`-force` acts on j).
    pub force: Vec3,
    /// Its tangential part.
    pub tangential_force: Vec3,
    /// `y_ij x F`.
    pub torque_i: Vec3,
    /// `-y_ji x F`.
    pub torque_j: Vec3,
    /// Minimum-image centre separation `D = R_i - R_j`.
    pub separation: Vec3,
    /// `delta = d_ij - r`.
    pub overlap: Real,
    /// `c_n v_n^2 + c_t v_t^2`: the dashpots' dissipation rate.
    pub viscous_power: Real,
    /// Spring energy removed by the Coulomb cap in this evaluation.
    pub coulomb_loss: Real,
    pub in_contact: bool,
    pub is_end: bool,
    pub sliding: bool,
}

/// Width of the near-parallel blending zone relative to the overlap (see [`contact_geometry`]).
pub const PARALLEL_BLEND: Real = 0.2;

/// Geometry of a pair: overlap, the elastic force direction and moments, and the contact point that the
/// dashpots and the tangential spring act at. Shared by every variant of the law.
#[derive(Clone, Copy, Debug)]
pub struct ContactGeometry {
    /// Minimum-image centre separation `D = R_i - R_j`.
    pub separation: Vec3,
    /// Unit normal `e` at the contact point, from j towards i.
    pub normal: Vec3,
    /// `delta = d_ij - r`.
    pub overlap: Real,
    /// Lever arms `y_ij`, `y_ji` from the centres to the contact point.
    pub lever_i: Vec3,
    pub lever_j: Vec3,
    /// The elastic force on i is `k_n delta elastic_direction`, its torques `k_n delta elastic_moment_{i,j}`.
    /// For a single contact point these are `e`, `y_ij x e` and `-y_ji x e`.
    pub elastic_direction: Vec3,
    pub elastic_moment_i: Vec3,
    pub elastic_moment_j: Vec3,
    pub is_end: bool,
}

/// Closest points of the backbones of i and j and, when they overlap, the contact point with the lever
/// arms `y_ij = s_i n_i - (d_i - delta)/2 e`, `y_ji = s_j n_j + (d_j - delta)/2 e`. `None` when apart.
///
/// Near-parallel blend (MODEL.md is silent here; this is our choice, see docs/model-notes.md): for nearly
/// parallel rods the exact distance is `min(r_a, r_b)` over the two ends of their overlap, whose V-shaped
/// cusp at parallel alignment leaves a torque that never vanishes and a minimiser that never converges.
/// Where the two ends are within `w = PARALLEL_BLEND (d_ij - m) L/(L + d_ij)` of each other (`m = (r_a + r_b)/2`,
/// `sigma = r_b - r_a`), the distance is replaced by the C1 soft minimum
/// `r = m - (w^2 + sigma^2) / (4 w)`, which equals `min(r_a, r_b)` at `|sigma| = w` and exceeds the
/// overlap by at most `w/4` (5 % of it) at exact alignment. The elastic force is its exact gradient, a
/// two-point force at the overlap ends; the dashpots and the spring act at the weighted mean point,
/// which moves continuously from one end through the middle (exact alignment) to the other.
#[inline]
pub fn contact_geometry(bx: &LeesEdwardsBox, offset: Real, i: &Body, j: &Body) -> Option<ContactGeometry> {
    let mut d = i.position - j.position;
    bx.minimum_image_with_offset(&mut d, offset);
    let cp = closest_points_segment_segment(d, i.axis, i.half_length, j.axis, j.half_length);
    let d_ij = 0.5 * (i.diameter + j.diameter);
    let parallel = 1.0 - i.axis.dot(j.axis).powi(2) <= PARALLEL_TOLERANCE;
    if cp.is_end || parallel {
        if let Some(g) = blended_geometry(d, d_ij, i, j) {
            return g;
        }
    }
    let overlap = d_ij - cp.distance;
    if overlap <= 0.0 {
        return None;
    }
    let e = cp.normal;
    let lever_i = i.axis * cp.s_i - e * (0.5 * (i.diameter - overlap));
    let lever_j = j.axis * cp.s_j + e * (0.5 * (j.diameter - overlap));
    Some(ContactGeometry {
        separation: d,
        normal: e,
        overlap,
        lever_i,
        lever_j,
        elastic_direction: e,
        elastic_moment_i: lever_i.cross(e),
        elastic_moment_j: -lever_j.cross(e),
        is_end: cp.is_end,
    })
}

/// The blended two-point geometry, `Some(None)` when the blend applies and the rods are apart, `None` when
/// it does not apply (the exact single point is used).
///
/// `r = m - (w^2 + sigma^2)/(4w)` with `w = PARALLEL_BLEND (d_ij - m) L/(L + d_ij)`, `L` the distance of
/// the two rod end points that bound the overlap (so the blend fades out as the overlap shrinks to a point and nothing jumps).
/// The elastic force and torques are the exact gradient of `r` (through `r_a`, `r_b` and `L`).
#[inline]
fn blended_geometry(d: Vec3, d_ij: Real, i: &Body, j: &Body) -> Option<Option<ContactGeometry>> {
    let [a, b] = near_parallel_ends(d, i.axis, i.half_length, j.axis, j.half_length)?;
    let m = 0.5 * (a.distance + b.distance);
    // the overlap's length: distance of the two rod end points that bound it (independent of labels)
    let end_point = |e: &OverlapEnd| if e.from_j { j.axis * e.s_j } else { d + i.axis * e.s_i };
    let span = end_point(&b) - end_point(&a);
    let len = span.norm();
    let g = len / (len + d_ij);
    let w = PARALLEL_BLEND * (d_ij - m) * g;
    let sigma = b.distance - a.distance;
    if !(w > 0.0 && sigma.abs() < w) || a.distance == 0.0 || b.distance == 0.0 {
        return None;
    }
    let r = m - (w * w + sigma * sigma) / (4.0 * w);
    let overlap = d_ij - r;
    if overlap <= 0.0 {
        return Some(None);
    }
    let (n_i, n_j) = (i.axis, j.axis);
    let r_w = (sigma * sigma - w * w) / (4.0 * w * w);
    let r_m = 1.0 - r_w * PARALLEL_BLEND * g;
    let r_sigma = -sigma / (2.0 * w);
    let r_len = r_w * PARALLEL_BLEND * (d_ij - m) * d_ij / ((len + d_ij) * (len + d_ij));
    let (wa, wb) = (0.5 * r_m - r_sigma, 0.5 * r_m + r_sigma);
    let (ea, eb) = (a.separation / a.distance, b.separation / b.distance);
    // gradient of the length through the two end points (each moves with its rod)
    let u = span / len;
    let (mut len_r_i, mut len_phi_i, mut len_phi_j) = (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO);
    for (end, sign) in [(&a, -1.0), (&b, 1.0)] {
        if end.from_j {
            len_phi_j += (n_j * end.s_j).cross(u * sign);
        } else {
            len_r_i += u * sign;
            len_phi_i += (n_i * end.s_i).cross(u * sign);
        }
    }
    let direction = ea * wa + eb * wb + len_r_i * r_len;
    let moment_i = (n_i * a.s_i).cross(ea) * wa + (n_i * b.s_i).cross(eb) * wb + len_phi_i * r_len;
    let moment_j = -((n_j * a.s_j).cross(ea) * wa + (n_j * b.s_j).cross(eb) * wb) + len_phi_j * r_len;
    // the point the dashpots and the spring act at
    let (fa, fb) = (wa / (wa + wb), wb / (wa + wb));
    let e = (ea * wa + eb * wb).normalized();
    let (s_i, s_j) = (a.s_i * fa + b.s_i * fb, a.s_j * fa + b.s_j * fb);
    let is_end = s_i.abs() >= i.half_length || s_j.abs() >= j.half_length;
    Some(Some(ContactGeometry {
        separation: d,
        normal: e,
        overlap,
        lever_i: n_i * s_i - e * (0.5 * (i.diameter - overlap)),
        lever_j: n_j * s_j + e * (0.5 * (j.diameter - overlap)),
        elastic_direction: direction,
        elastic_moment_i: moment_i,
        elastic_moment_j: moment_j,
        is_end,
    }))
}

/// Evaluate the law for pair `(i, j)`. `spring` is the pair's tangential spring `xi`, updated in place
/// (ignored by variants without one); it is reset to zero when the contact has ended.
/// `shear_rate` enters through the streaming term `gammadot D_y x`.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn evaluate_pair<L: ContactLaw, const SHEAR: bool>(
    p: &ContactParameters,
    bx: &LeesEdwardsBox,
    offset: Real,
    i: &Body,
    j: &Body,
    shear_rate: Real,
    dt: Real,
    spring: &mut Vec3,
) -> PairResult {
    let Some(g) = contact_geometry(bx, offset, i, j) else {
        if L::SPRING {
            *spring = Vec3::ZERO;
        }
        return PairResult::default();
    };
    let e = g.normal;
    let elastic = p.k_n * g.overlap;
    let mut force = g.elastic_direction * elastic;
    let mut tangential_force = Vec3::ZERO;
    let mut viscous_power = 0.0;
    let mut coulomb_loss = 0.0;
    let mut sliding = false;
    // dashpots and spring act at the contact point
    let mut contact_force = Vec3::ZERO;

    if L::DAMPED {
        let mut v_c = (i.velocity + i.angular_velocity.cross(g.lever_i)) - (j.velocity + j.angular_velocity.cross(g.lever_j));
        if SHEAR {
            v_c.x += shear_rate * g.separation.y;
        }
        let v_n = e * v_c.dot(e);
        let v_t = v_c - v_n;
        let f_n = force - v_n * p.c_n;
        viscous_power = p.c_n * v_n.norm2() + p.c_t * v_t.norm2();
        let mut f_t = v_t * -p.c_t;
        if L::SPRING {
            // rotate the spring into the current tangent plane, keeping its length, then stretch it
            let len2 = spring.norm2();
            if len2 > 0.0 {
                let projected = *spring - e * spring.dot(e);
                let pl2 = projected.norm2();
                *spring = if pl2 > 0.0 { projected * (len2 / pl2).sqrt() } else { Vec3::ZERO };
            }
            *spring += v_t * dt;
            f_t -= *spring * p.k_t;
            if L::CAP {
                let cap = p.mu * f_n.norm();
                let ft2 = f_t.norm2();
                if ft2 > cap * cap {
                    let before = spring.norm2();
                    f_t *= cap / ft2.sqrt();
                    *spring = -(f_t + v_t * p.c_t) / p.k_t;
                    coulomb_loss = 0.5 * p.k_t * (before - spring.norm2());
                    sliding = true;
                }
            }
        }
        contact_force = f_t - v_n * p.c_n;
        force = f_n + f_t;
        tangential_force = f_t;
    }

    PairResult {
        force,
        tangential_force,
        torque_i: g.elastic_moment_i * elastic + g.lever_i.cross(contact_force),
        torque_j: g.elastic_moment_j * elastic - g.lever_j.cross(contact_force),
        separation: g.separation,
        overlap: g.overlap,
        viscous_power,
        coulomb_loss,
        in_contact: true,
        is_end: g.is_end,
        sliding,
    }
}
