//! What every protocol reports beside its physics: cost, error indicators, progress, errors.

use rodpack_engine::backend::Backend;
use rodpack_engine::error::{EngineError, LikelyCause};
use rodpack_engine::fire::FireProgress;
use rodpack_engine::observables::EnergyBudget;
use rodpack_engine::time_step::default_time_step;
use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};
use std::time::Instant;
use thiserror::Error;

/// What a protocol cost and on what.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Cost {
    pub wall_seconds: Real,
    pub steps: u64,
    pub particle_steps_per_second: Real,
    pub backend: String,
    pub device: String,
    pub precision: String,
    pub threads: usize,
    /// The dynamics time step (`NaN` for a minimisation: FIRE adapts its own).
    pub time_step: Real,
}

/// How far the numbers can be trusted.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ErrorIndicators {
    /// Energy-balance residual over the work (`NaN` when no work was done).
    pub energy_balance_relative: Real,
    /// The budget from the first sample to the last, term by term, and its residual over all its flows
    /// (`EnergyBudget::residual_over_flows`); FIRE's damping is not booked, so a quasistatic run's residual
    /// is what its relaxations removed. `None` for a packing.
    #[serde(default)]
    pub energy_budget: Option<EnergyBudget>,
    /// Largest `delta / d_ij` seen at a sample.
    pub max_overlap_ratio: Real,
    /// The time step over the stability limit measured on the contact network (a ramp's at its start, an
    /// oscillation's at its end), whichever rule chose the step; stored as the indicator
    /// `time_step_over_network_limit` (`rodpack_store::indicators`). Not the campaign key
    /// `time_step_over_limit` ([`TimeStepRule::OverLimit`](crate::time_step_rule::TimeStepRule::OverLimit)),
    /// which asks for a step as a fraction of that limit.
    #[serde(alias = "time_step_over_limit")]
    pub time_step_over_network_limit: Real,
    /// Largest residual force of the last minimisation (prepare, quasistatic).
    pub fire_residual: Option<Real>,
    /// Largest `|sum m u| / N` seen at a sample (zero up to round-off: pairs act with equal and opposite forces).
    pub momentum_per_particle: Real,
}

/// Bounds of a healthy run (docs/accuracy.md says how they were chosen); a job beyond one is still done,
/// with a warning in its log and in the store.
pub const WARN_ENERGY_BALANCE: Real = 1e-2;
/// Round-off of `sum F = 0` over 10^6 steps of a small system stays many decades below this.
pub const WARN_MOMENTUM_PER_PARTICLE: Real = 1e-9;
/// An overlap of a tenth of the contact diameter: far from the small-overlap regime the contact law is meant for.
pub const WARN_OVERLAP_RATIO: Real = 0.1;

impl ErrorIndicators {
    /// The bounds this run crossed, in words (empty for a healthy run).
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.energy_balance_relative.abs() > WARN_ENERGY_BALANCE {
            out.push(format!(
                "energy balance residual {:.3e} of the work is above {WARN_ENERGY_BALANCE:e}: time step or strain rate too large",
                self.energy_balance_relative
            ));
        }
        if self.momentum_per_particle > WARN_MOMENTUM_PER_PARTICLE {
            out.push(format!(
                "total momentum per particle {:.3e} is above {WARN_MOMENTUM_PER_PARTICLE:e}: forces are not pairwise balanced",
                self.momentum_per_particle
            ));
        }
        if self.time_step_over_network_limit > 1.0 {
            out.push(format!(
                "the time step is {:.3} times the stability limit of the contact network at the start",
                self.time_step_over_network_limit
            ));
        }
        if self.max_overlap_ratio > WARN_OVERLAP_RATIO {
            out.push(format!(
                "largest overlap {:.3} of the contact diameter is above {WARN_OVERLAP_RATIO}: the packing is compressed far past contact, \
                 or the drive is too fast for the contact stiffness",
                self.max_overlap_ratio
            ));
        }
        out
    }
}

/// Largest `|sum m u| / N` over these samples.
pub fn momentum_per_particle<'a>(samples: impl IntoIterator<Item = &'a rodpack_engine::observables::Observables>, n: usize) -> Real {
    samples.into_iter().map(|o| o.momentum.norm() / n.max(1) as Real).fold(0.0, Real::max)
}

/// Reported to the caller's callback after every sample, and during a minimisation (the protocols print
/// nothing themselves).
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    pub protocol: &'static str,
    /// Samples of a shear protocol; for prepare, FIRE iterations out of the most allowed; for the
    /// frictional preparation, the rescales of its box (their total 0: not known ahead).
    pub samples_done: usize,
    pub samples_total: usize,
    /// The shear strain; for the frictional preparation, the linear strain of its compression so far.
    pub strain: Real,
    /// Dynamics steps or FIRE iterations per wall second.
    pub steps_per_second: Real,
    /// Where the minimisation stands (prepare; `None` for the shear protocols).
    pub minimisation: Option<FireProgress>,
}

impl Progress {
    /// A relaxation inside a run that stands at `self`, as a packing's FIRE reports: its iterations out of
    /// the `max_iterations` allowed, and where it stands (`p`).
    pub fn relaxing(&self, max_iterations: u64, p: &FireProgress) -> Progress {
        Progress { samples_done: p.iteration as usize, samples_total: max_iterations as usize, minimisation: Some(*p), ..self.clone() }
    }
}

#[derive(Debug, Error, Clone, PartialEq)]
pub enum ProtocolError {
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error("invalid {protocol} request: {message}")]
    Invalid { protocol: &'static str, message: String },
}

/// Energy the budget may miss, as a fraction of the work plus the energy at the reference point, before a
/// run counts as blown up (a healthy run misses about `1e-4` of its work).
pub const BUDGET_BLOW_UP: Real = 0.5;

/// Stop a run whose energy budget no longer closes (a kinetic-energy jump: the step is too large for the
/// stiffness, or the drive too fast), naming the step, the fastest particle and the likely cause.
pub fn check_energy_budget(
    backend: &dyn Backend,
    o: &rodpack_engine::observables::Observables,
    reference_energy: Real,
) -> Result<(), ProtocolError> {
    let e = &o.energies;
    let scale = e.work.abs() + reference_energy.abs() + 1e-12 * backend.particle_count() as Real;
    if e.balance_residual.abs() <= BUDGET_BLOW_UP * scale {
        return Ok(());
    }
    let state = backend.export_state();
    let particle = state.velocities.iter().enumerate().max_by(|a, b| a.1.norm2().total_cmp(&b.1.norm2())).map(|(i, _)| i).unwrap_or(0);
    let cause = LikelyCause {
        dt: backend.time_step(),
        limit: backend.stability_limit(),
        default_dt: default_time_step(&backend.law(), &state.configuration.shapes),
        strain_rate: o.strain_rate,
    };
    Err(ProtocolError::Engine(EngineError::unstable(
        o.step,
        particle,
        format!(
            "kinetic energy jump: the energy budget misses {:.3e} against work {:.3e} and initial energy {:.3e}",
            e.balance_residual, e.work, reference_energy
        ),
        cause,
    )))
}

pub fn invalid(protocol: &'static str, message: impl Into<String>) -> ProtocolError {
    ProtocolError::Invalid { protocol, message: message.into() }
}

/// Wall time and steps spent on a backend, accumulated over the pieces of a protocol.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Meter {
    pub wall_seconds: Real,
    pub steps: u64,
}

impl Meter {
    /// Run `f` and add its wall time and the steps the backend counted.
    pub fn run<T>(&mut self, backend: &mut dyn Backend, f: impl FnOnce(&mut dyn Backend) -> T) -> T {
        let steps0 = backend.counters().steps;
        let t0 = Instant::now();
        let out = f(backend);
        self.add(t0.elapsed().as_secs_f64(), backend.counters().steps - steps0);
        out
    }

    /// Add wall time and steps spent elsewhere (a batch's call: each of its systems is charged the call's
    /// whole wall time, so the batch's throughput is the sum of its jobs').
    pub fn add(&mut self, wall_seconds: Real, steps: u64) {
        self.wall_seconds += wall_seconds;
        self.steps += steps;
    }

    pub fn cost(&self, backend: &dyn Backend) -> Cost {
        let info = backend.info();
        let n = backend.particle_count() as Real;
        Cost {
            wall_seconds: self.wall_seconds,
            steps: self.steps,
            particle_steps_per_second: if self.wall_seconds > 0.0 { n * self.steps as Real / self.wall_seconds } else { 0.0 },
            backend: info.name,
            device: info.device,
            precision: info.precision,
            threads: info.threads,
            time_step: backend.time_step(),
        }
    }

    pub fn steps_per_second(&self) -> Real {
        if self.wall_seconds > 0.0 {
            self.steps as Real / self.wall_seconds
        } else {
            0.0
        }
    }
}
