//! The imposed shear: at rest, constant strain rate, or an oscillation.

use crate::vec3::Real;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Drive {
    /// No imposed strain; no streaming term is computed.
    Rest,
    /// `gamma(t) = gamma(t_0) + rate (t - t_0)`.
    Steady { rate: Real },
    /// `gamma(t) = base_strain + amplitude sin(omega (t - start_time))`.
    Oscillatory { amplitude: Real, omega: Real, start_time: Real, base_strain: Real },
}

impl Drive {
    pub fn is_rest(&self) -> bool {
        matches!(self, Drive::Rest)
    }

    /// Strain at time `t + dt` given the strain at time `t` (exact for both drives).
    #[inline]
    pub fn strain_after(&self, strain: Real, t: Real, dt: Real) -> Real {
        match *self {
            Drive::Rest => strain,
            Drive::Steady { rate } => strain + rate * dt,
            Drive::Oscillatory { amplitude, omega, start_time, base_strain } => {
                base_strain + amplitude * (omega * (t + dt - start_time)).sin()
            }
        }
    }

    /// Strain rate at time `t`.
    #[inline]
    pub fn rate_at(&self, t: Real) -> Real {
        match *self {
            Drive::Rest => 0.0,
            Drive::Steady { rate } => rate,
            Drive::Oscillatory { amplitude, omega, start_time, .. } => amplitude * omega * (omega * (t - start_time)).cos(),
        }
    }
}
