//! What every backend shares of its numerics: the options (the neighbour-list skin, the rebuild policy, the
//! time-step check, the box rule), the bound on a healthy run's motion per step, and the checks a state
//! passes before any backend loads it. The CPU backend adds its threads ([`crate::cpu::CpuOptions`]), the
//! GPU backend its adapter and submit sizes (`gpu::GpuOptions`); both hold these as `numerics`.

use crate::boundary::{check_box, BoxRule};
use crate::contact::LawKind;
use crate::error::EngineError;
use crate::neighbour::DEFAULT_SKIN;
use crate::state::{Configuration, SystemState};
use crate::vec3::{Real, Vec3};

/// Largest motion per step, in radii (or radians), of a healthy run: a backend stops a run in which some
/// rod moves more than this fraction of its radius, or turns more than this many radians, in one step (no
/// healthy run comes near it; an unstable one crosses it a few steps after the instability starts).
pub const MAX_STEP_MOTION: Real = 0.5;

/// The numerical settings of every backend.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NumericsOptions {
    /// Neighbour-list skin, in diameters of the small rods ([`DEFAULT_SKIN`]); a backend continuing from a
    /// state takes the state's.
    pub skin: Real,
    /// Rebuild the neighbour list at every step (tests; the results are the same either way).
    pub rebuild_every_step: bool,
    /// Debug switch: accept a fixed time step above the stability limit instead of refusing it (to show that
    /// an unstable run is caught and diagnosed; never for results).
    pub unchecked_time_step: bool,
    /// The box rule a configuration is checked against (a packing made under the small-rods rule needs it
    /// for every backend that continues from it).
    pub box_rule: BoxRule,
}

impl Default for NumericsOptions {
    fn default() -> Self {
        NumericsOptions { skin: DEFAULT_SKIN, rebuild_every_step: false, unchecked_time_step: false, box_rule: BoxRule::LongestRods }
    }
}

/// Check that a state can be loaded (every backend's import): its arrays match, its skin and
/// configuration are usable; the law's variant.
pub(crate) fn check_state(s: &SystemState, rule: BoxRule) -> Result<LawKind, EngineError> {
    let c = &s.configuration;
    let n = c.len();
    if c.positions.len() != n || c.axes.len() != n {
        return Err(EngineError::InvalidInput(format!("{} shapes but {} positions and {} axes", n, c.positions.len(), c.axes.len())));
    }
    for (what, len) in [("velocities", s.velocities.len()), ("angular momenta", s.angular_momenta.len()), ("y images", s.y_images.len())] {
        if len != n {
            return Err(EngineError::StateMismatch(format!("{n} particles but {len} {what}")));
        }
    }
    if !s.reference_y.is_empty() && s.reference_y.len() != n {
        return Err(EngineError::StateMismatch(format!("{n} particles but {} reference heights", s.reference_y.len())));
    }
    if !(s.skin > 0.0 && s.skin.is_finite()) {
        return Err(EngineError::InvalidInput(format!("skin {} must be positive", s.skin)));
    }
    check_configuration(c, s.skin, rule)?;
    s.law.kind().map_err(EngineError::InvalidLaw)
}

/// The box against the rule, and every rod's position, axis and shape usable.
fn check_configuration(c: &Configuration, skin: Real, rule: BoxRule) -> Result<(), EngineError> {
    check_box(&c.bx, &c.shapes, skin, rule)?;
    for (i, (p, n)) in c.positions.iter().zip(&c.axes).enumerate() {
        if !p.is_finite() || !n.is_finite() || n.norm2() == 0.0 {
            return Err(EngineError::InvalidInput(format!("particle {i}: position {p:?} or axis {n:?} is not usable")));
        }
    }
    for (i, s) in c.shapes.iter().enumerate() {
        if !(s.diameter > 0.0 && s.length >= 0.0 && s.mass > 0.0) {
            return Err(EngineError::InvalidInput(format!("particle {i}: shape {s:?} needs d > 0, l >= 0, m > 0")));
        }
    }
    Ok(())
}

/// A saved axis as a backend takes it: axes from a checkpoint are unit to round-off already, and keep
/// their bits; others are normalised.
pub(crate) fn unit_axis(axis: Vec3) -> Vec3 {
    if (axis.norm2() - 1.0).abs() > 1e-12 {
        axis.normalized()
    } else {
        axis
    }
}
