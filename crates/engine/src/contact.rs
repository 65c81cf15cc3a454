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
//!
//! The distance `r` is the exact closest-point distance of the backbones, except for nearly parallel rods,
//! where it is the regularised distance of `crate::geometry::near_parallel_distance` and the elastic force
//! is its exact gradient (so energy is conserved and minimisers converge; docs/model-notes.md).

use crate::boundary::LeesEdwardsBox;
use crate::geometry::{closest_parameters, finish_closest_points, near_parallel_distance, DistanceGradient, SIN2_NONE};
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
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
#[derive(Clone, Copy, Debug, Default)]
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
    /// The elastic force on i is `k_n delta elastic_direction`, its torques `k_n delta elastic_moment_{i,j}`
    /// (the gradient of the distance). For a single contact point these are `e`, `y_ij x e`, `-y_ji x e`.
    pub elastic_direction: Vec3,
    pub elastic_moment_i: Vec3,
    pub elastic_moment_j: Vec3,
    pub is_end: bool,
    /// The contact point's places along the backbones, `-l_i/2 <= s_i <= l_i/2`: at `|s_i| = l_i/2` it lies
    /// on one of i's own caps (which, by the sign).
    pub s_i: Real,
    pub s_j: Real,
}

/// Closest points of the backbones of i and j and, when they overlap, the contact point with the lever
/// arms `y_ij = s_i n_i - (d_i - delta)/2 e`, `y_ji = s_j n_j + (d_j - delta)/2 e`. `None` when apart.
/// Nearly parallel rods use the regularised distance of [`near_parallel_distance`] (docs/model-notes.md).
#[inline]
pub fn contact_geometry(bx: &LeesEdwardsBox, offset: Real, i: &Body, j: &Body) -> Option<ContactGeometry> {
    let mut d = i.position - j.position;
    bx.minimum_image_with_offset(&mut d, offset);
    let d_ij = 0.5 * (i.diameter + j.diameter);
    let (s_i, s_j, r_ij) = closest_parameters(d, i.axis, i.half_length, j.axis, j.half_length);
    let r2 = r_ij.norm2();
    // clearly apart (the regularised distance is never shorter than the exact one): most listed pairs
    if r2 > d_ij * d_ij * (1.0 + 1e-12) {
        return None;
    }
    let cp = finish_closest_points(d, i.axis, i.half_length, j.axis, j.half_length, s_i, s_j, r_ij, r2);
    // the regularised distance exceeds the exact one by at most a quarter of REGULARISATION times the overlap
    let b = i.axis.dot(j.axis);
    let smooth = if cp.distance < d_ij && 1.0 - b * b < SIN2_NONE {
        near_parallel_distance(d, i.axis, i.half_length, j.axis, j.half_length, d_ij)
    } else {
        None
    };
    let (distance, s_i, s_j, e, gradient, is_end) = match smooth {
        Some(r) => (r.distance, r.s_i, r.s_j, r.normal, r.gradient, r.s_i.abs() >= i.half_length || r.s_j.abs() >= j.half_length),
        None => (cp.distance, cp.s_i, cp.s_j, cp.normal, DistanceGradient::of_point(i.axis, cp.s_i, j.axis, cp.s_j, cp.normal), cp.is_end),
    };
    let overlap = d_ij - distance;
    if overlap <= 0.0 {
        return None;
    }
    Some(ContactGeometry {
        separation: d,
        normal: e,
        overlap,
        lever_i: i.axis * s_i - e * (0.5 * (i.diameter - overlap)),
        lever_j: j.axis * s_j + e * (0.5 * (j.diameter - overlap)),
        elastic_direction: gradient.d,
        elastic_moment_i: gradient.phi_i,
        elastic_moment_j: gradient.phi_j,
        is_end,
        s_i,
        s_j,
    })
}

/// The result of a pair found apart: the spring ends with the contact, and the energy it held is lost
/// (counted with the Coulomb losses so that the energy budget closes: with `mu = inf` a spring can open
/// loaded).
#[inline]
pub fn pair_apart<L: ContactLaw>(p: &ContactParameters, spring: &mut Vec3) -> PairResult {
    let mut r = PairResult::default();
    if L::SPRING {
        r.coulomb_loss = 0.5 * p.k_t * spring.norm2();
        *spring = Vec3::ZERO;
    }
    r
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
        return pair_apart::<L>(p, spring);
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
            let stored_before = 0.5 * p.k_t * len2;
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
                    f_t *= cap / ft2.sqrt();
                    *spring = -(f_t + v_t * p.c_t) / p.k_t;
                    // the capped force, dashpot included, does -F_t.v_t dt of work on the sliding contact; what the
                    // spring does not keep of it is lost (exact bookkeeping; counting the uncapped dashpot and the
                    // spring's reset instead missed the budget by an error of first order in dt)
                    viscous_power = p.c_n * v_n.norm2();
                    coulomb_loss = -f_t.dot(v_t) * dt - (0.5 * p.k_t * spring.norm2() - stored_before);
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
