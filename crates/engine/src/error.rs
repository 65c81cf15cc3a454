//! Errors a user can act on, and the one wording of each instability a backend or protocol detects.

use crate::vec3::Real;
use std::fmt;
use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum EngineError {
    #[error(
        "time step {requested} is above the stability limit {limit:.6} of this contact law, these rods and their contacts (default step {default:.6})"
    )]
    TimeStepAboveLimit { requested: Real, limit: Real, default: Real },

    #[error("box edge {edge:.3} is smaller than {required:.3} ({reason}); at this volume fraction at least {particles_needed} particles are needed")]
    BoxTooSmall { edge: Real, required: Real, reason: &'static str, particles_needed: usize },

    #[error("invalid contact law: {0}")]
    InvalidLaw(String),

    #[error("invalid input: {0}")]
    InvalidInput(String),

    /// Built by the constructors below ([`EngineError::moved_too_far`], ...), so that every backend words
    /// the same instability the same way.
    #[error("the run became unstable at step {step}: {what} (particle {particle}); likely cause: {cause}")]
    Unstable { step: u64, particle: usize, what: String, cause: String },

    #[error("no usable GPU adapter: {0}")]
    NoAdapter(String),

    #[error("the GPU adapter cannot hold this system: {0}")]
    DeviceMemory(String),

    #[error("this build has no GPU backend: rebuild with --features gpu")]
    NoGpuBackend,

    #[error("state does not match this system: {0}")]
    StateMismatch(String),

    /// What this backend does not do (yet), with what does.
    #[error("{0}")]
    NotOnThisBackend(&'static str),
}

/// Where the time step stood when a run became unstable: the likely cause an instability names.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LikelyCause {
    /// The step the run used.
    pub dt: Real,
    /// The stability limit of the law and the contact network.
    pub limit: Real,
    /// The default step of the law.
    pub default_dt: Real,
    /// The strain rate of the drive.
    pub strain_rate: Real,
}

impl fmt::Display for LikelyCause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let LikelyCause { dt, limit, default_dt, strain_rate } = *self;
        if dt > limit {
            write!(
                f,
                "the time step {dt:.4e} is {:.3} times the stability limit {limit:.4e} of this law and contact network (accepted only \
                 through the debug switch unchecked_time_step); use at most the limit, or the default step {default_dt:.4e}",
                dt / limit
            )
        } else {
            write!(
                f,
                "time step {dt:.4e} is {:.3} of the stability limit {limit:.4e}; if that is small, the strain rate {strain_rate:.3e} or the initial overlaps are too large",
                dt / limit
            )
        }
    }
}

impl EngineError {
    /// An instability: `what` happened to `particle` at `step`.
    pub fn unstable(step: u64, particle: usize, what: impl Into<String>, cause: LikelyCause) -> Self {
        EngineError::Unstable { step, particle, what: what.into(), cause: cause.to_string() }
    }

    /// A rod moved `motion` of its radius (or turned `motion` radians) in one step, above the bound of a
    /// healthy run (`numerics::MAX_STEP_MOTION`).
    pub fn moved_too_far(step: u64, particle: usize, motion: Real, cause: LikelyCause) -> Self {
        Self::unstable(step, particle, format!("a rod moved {motion:.3e} of its radius (or radians) in one step"), cause)
    }

    /// An overlap of `overlap_ratio` of the contact diameter (above 1: backbones crossing), or a
    /// non-finite stress.
    pub fn backbones_crossing(step: u64, particle: usize, overlap_ratio: Real, cause: LikelyCause) -> Self {
        Self::unstable(
            step,
            particle,
            format!("overlap {overlap_ratio:.3} of the contact diameter (backbones crossing) or a non-finite stress"),
            cause,
        )
    }

    /// A particle whose position or velocity is not finite.
    pub fn non_finite_state(step: u64, particle: usize, cause: LikelyCause) -> Self {
        Self::unstable(step, particle, "non-finite position or velocity", cause)
    }
}
