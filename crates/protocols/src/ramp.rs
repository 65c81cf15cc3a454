//! ramp: from a packing at rest, switch on the frictional law and shear at a constant rate.
//!
//! The run is a small state machine ([`RampRun`]) that advances the backend from one sample to the next;
//! it and the backend's exported state are all that is needed to continue exactly where it stopped.

use crate::analysis::{crossover_strain, default_window, linear_modulus, secant_moduli, ModulusFit};
use crate::record::{check_energy_budget, invalid, momentum_per_particle, Cost, ErrorIndicators, Meter, Progress, ProtocolError};
use crate::sampled::SampledRun;
use crate::sampling::{sample_steps, strain_schedule, StrainSampling};
use rodpack_engine::backend::Backend;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::drive::Drive;
use rodpack_engine::observables::Observables;
use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RampSpec {
    pub law: ContactParameters,
    /// `gammadot` (the paper's default is `1e-7`).
    pub strain_rate: Real,
    pub final_strain: Real,
    pub sampling: StrainSampling,
    /// `None`: the default step of the law.
    pub time_step: Option<Real>,
    /// Window of the linear-modulus fit; `None`: the smallest decade with at least 4 samples.
    pub modulus_window: Option<(Real, Real)>,
}

impl RampSpec {
    pub fn new(law: ContactParameters, strain_rate: Real, final_strain: Real) -> Self {
        RampSpec { law, strain_rate, final_strain, sampling: StrainSampling::default(), time_step: None, modulus_window: None }
    }
}

/// A ramp in progress: the schedule, the samples so far and the cost so far.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RampRun {
    pub spec: RampSpec,
    /// Sample steps, counted from the start of the ramp.
    pub sample_steps: Vec<u64>,
    pub samples: Vec<Observables>,
    /// Strain and stress at the start.
    pub initial: Observables,
    pub meter: Meter,
    pub time_step_over_limit: Real,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RampResult {
    pub spec: RampSpec,
    pub initial: Observables,
    pub samples: Vec<Observables>,
    /// Strain relative to the start and `sigma - sigma(0)` at each sample.
    pub strain: Vec<Real>,
    pub stress_change: Vec<Real>,
    pub secant_moduli: Vec<Real>,
    pub modulus: Option<ModulusFit>,
    /// For finite `mu`: where the secant modulus has fallen halfway (in log) from the linear modulus to its
    /// value at the final strain.
    pub crossover_strain: Option<Real>,
    pub cost: Cost,
    pub indicators: ErrorIndicators,
}

impl RampRun {
    /// Switch on the law, mark the reference point and impose the rate. The backend should hold a packing at rest.
    pub fn start(backend: &mut dyn Backend, spec: RampSpec) -> Result<Self, ProtocolError> {
        if !(spec.strain_rate > 0.0 && spec.strain_rate.is_finite()) {
            return Err(invalid("ramp", format!("strain_rate = {} must be positive", spec.strain_rate)));
        }
        if !(spec.final_strain > 0.0 && spec.final_strain.is_finite()) {
            return Err(invalid("ramp", format!("final_strain = {} must be positive", spec.final_strain)));
        }
        backend.set_law(spec.law)?;
        match spec.time_step {
            Some(dt) => backend.set_time_step(dt)?,
            None => backend.use_default_time_step(),
        }
        backend.mark_reference();
        backend.set_drive(Drive::Steady { rate: spec.strain_rate });
        let per_step = spec.strain_rate * backend.time_step();
        let strains = strain_schedule(spec.final_strain, &spec.sampling);
        Ok(RampRun {
            sample_steps: sample_steps(&strains, per_step),
            samples: Vec::new(),
            initial: backend.observe(),
            meter: Meter::default(),
            time_step_over_limit: backend.time_step() / backend.stability_limit(),
            spec,
        })
    }

    /// Advance to the end, reporting progress after every sample.
    pub fn run(mut self, backend: &mut dyn Backend, progress: &mut dyn FnMut(&Progress)) -> Result<RampResult, ProtocolError> {
        self.run_to_end(backend, progress)?;
        Ok(self.finish(backend))
    }

    pub fn finish(self, backend: &dyn Backend) -> RampResult {
        let strain: Vec<Real> = self.samples.iter().map(|o| o.strain - self.initial.strain).collect();
        let stress_change: Vec<Real> = self.samples.iter().map(|o| o.shear_stress - self.initial.shear_stress).collect();
        let secant = secant_moduli(&strain, &stress_change);
        let window = self.spec.modulus_window.or_else(|| default_window(&strain, 4));
        let modulus = window.and_then(|w| linear_modulus(&strain, &stress_change, w));
        let crossover = match (modulus, secant.last()) {
            (Some(m), Some(&last)) if self.spec.law.mu.is_finite() && self.spec.law.mu > 0.0 => {
                crossover_strain(&strain, &secant, m.modulus, last)
            }
            _ => None,
        };
        let last = self.samples.last().cloned().unwrap_or_default();
        RampResult {
            indicators: ErrorIndicators {
                energy_balance_relative: last.energies.relative_balance_residual(),
                max_overlap_ratio: self.samples.iter().map(|o| o.max_overlap_ratio).fold(0.0, Real::max),
                time_step_over_limit: self.time_step_over_limit,
                fire_residual: None,
                momentum_per_particle: momentum_per_particle(&self.samples, backend.particle_count()),
            },
            cost: self.meter.cost(backend),
            spec: self.spec,
            initial: self.initial,
            samples: self.samples,
            strain,
            stress_change,
            secant_moduli: secant,
            modulus,
            crossover_strain: crossover,
        }
    }
}

impl SampledRun for RampRun {
    fn is_done(&self) -> bool {
        self.samples.len() == self.sample_steps.len()
    }

    fn advance(&mut self, backend: &mut dyn Backend) -> Result<&Observables, ProtocolError> {
        let k = self.samples.len();
        let target = *self.sample_steps.get(k).ok_or_else(|| invalid("ramp", "the ramp is already complete"))?;
        let done = self.samples.last().map(|o| o.step - self.initial.step).unwrap_or(0);
        self.meter.run(backend, |b| b.advance(target - done))?;
        let o = backend.observe();
        let e0 = &self.initial.energies;
        check_energy_budget(backend, &o, e0.potential() + e0.kinetic())?;
        self.samples.push(o);
        Ok(self.samples.last().unwrap())
    }

    fn samples(&self) -> &[Observables] {
        &self.samples
    }

    fn progress(&self) -> Progress {
        Progress {
            protocol: "ramp",
            samples_done: self.samples.len(),
            samples_total: self.sample_steps.len(),
            strain: self.samples.last().map(|o| o.strain - self.initial.strain).unwrap_or(0.0),
            steps_per_second: self.meter.steps_per_second(),
        }
    }
}
