//! Errors a user can act on.

use crate::vec3::Real;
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

    #[error("the run became unstable at step {step}: {what} (particle {particle}); likely cause: {cause}")]
    Unstable { step: u64, particle: usize, what: String, cause: String },

    #[error("no usable GPU adapter: {0}")]
    NoAdapter(String),

    #[error("this build has no GPU backend: rebuild with --features gpu")]
    NoGpuBackend,

    #[error("state does not match this system: {0}")]
    StateMismatch(String),
}
