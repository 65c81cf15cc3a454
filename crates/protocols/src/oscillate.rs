//! oscillate: `gamma(t) = gamma_0 sin(omega t)` from a packing at rest; per cycle the first-harmonic
//! storage and loss moduli, the loop area and the dissipation the engine accumulated.

use crate::analysis::{first_harmonic, loop_area};
use crate::record::{check_energy_budget, invalid, momentum_per_particle, Cost, ErrorIndicators, Meter, Progress, ProtocolError};
use crate::sample::Sample;
use crate::sampled::SampledRun;
use crate::time_step_rule::{choose_time_step, ChosenStep};
use rodpack_engine::backend::Backend;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::drive::Drive;
use rodpack_engine::observables::{EnergyBudget, Observables};
use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OscillateSpec {
    pub law: ContactParameters,
    /// `gamma_0`.
    pub amplitude: Real,
    /// The peak strain rate `gamma_0 omega`; sets `omega = strain_rate / gamma_0` unless `omega` is given.
    pub strain_rate: Real,
    pub omega: Option<Real>,
    pub cycles: u32,
    pub samples_per_cycle: u32,
    /// Upper bound on the step; the step used divides the period into a whole number of steps per sample.
    pub time_step: Option<Real>,
}

impl OscillateSpec {
    /// `omega`: the given one, else `strain_rate / amplitude` (the peak rate `gamma_0 omega` is the strain
    /// rate; MODEL.md, oscillate). The one home of that default: the run, the campaign's cost estimate and
    /// the store's `omega` result all take it from here.
    pub fn angular_frequency(&self) -> Real {
        self.omega.unwrap_or(self.strain_rate / self.amplitude)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CycleResult {
    pub storage_modulus: Real,
    pub loss_modulus: Real,
    /// `V oint sigma d gamma` from the samples.
    pub loop_work: Real,
    /// Viscous plus Coulomb dissipation the engine accumulated over the cycle.
    pub dissipated: Real,
    /// Change of potential plus kinetic energy over the cycle.
    pub stored: Real,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OscillateResult {
    pub spec: OscillateSpec,
    pub omega: Real,
    pub initial: Observables,
    pub samples: Vec<Sample>,
    pub cycles: Vec<CycleResult>,
    pub cost: Cost,
    pub indicators: ErrorIndicators,
}

/// An oscillation in progress; with the backend's exported state it continues exactly (like `RampRun`).
/// `OscillateRun<Sample<()>>` is the run as its checkpoints of format 1 kept it ([`OscillateRun::before_forces`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OscillateRun<S = Sample> {
    pub spec: OscillateSpec,
    pub omega: Real,
    pub steps_per_sample: u64,
    pub total: usize,
    pub initial: Observables,
    pub samples: Vec<S>,
    pub meter: Meter,
}

impl<S> OscillateRun<S> {
    /// The run with each sample carried by `f` (between the formats of its samples).
    pub fn map_samples<T>(self, f: impl FnMut(S) -> T) -> OscillateRun<T> {
        OscillateRun {
            spec: self.spec,
            omega: self.omega,
            steps_per_sample: self.steps_per_sample,
            total: self.total,
            initial: self.initial,
            samples: self.samples.into_iter().map(f).collect(),
            meter: self.meter,
        }
    }
}

impl OscillateRun<Sample<()>> {
    /// A run kept before its samples held their contact forces (format 1), carried on with them unknown.
    pub fn before_forces(self) -> OscillateRun {
        self.map_samples(Sample::before_forces)
    }
}

impl OscillateRun {
    /// Switch on the law, choose a step that divides the sample interval, mark the reference point and
    /// start the drive.
    pub fn start(backend: &mut dyn Backend, spec: OscillateSpec) -> Result<Self, ProtocolError> {
        if !(spec.amplitude > 0.0 && spec.cycles > 0 && spec.samples_per_cycle >= 4) {
            return Err(invalid("oscillate", "needs amplitude > 0, cycles > 0 and samples_per_cycle >= 4"));
        }
        let omega = spec.angular_frequency();
        if !(omega > 0.0 && omega.is_finite()) {
            return Err(invalid("oscillate", format!("omega = {omega} must be positive")));
        }
        backend.set_law(spec.law)?;
        // the default step, or the limit of this contact network where that is lower (rods with many
        // contacts: the default runs unchecked, a fixed step is checked against the network's limit)
        let ChosenStep { time_step, stability_limit } = choose_time_step(backend, None)?;
        let bound = spec.time_step.unwrap_or(time_step.min(stability_limit));
        let sample_time = std::f64::consts::TAU / omega / spec.samples_per_cycle as Real;
        let steps_per_sample = (sample_time / bound).ceil().max(1.0) as u64;
        backend.set_time_step_under(sample_time / steps_per_sample as Real, stability_limit)?;
        backend.mark_reference();
        let initial = backend.observe();
        backend.set_drive(Drive::Oscillatory { amplitude: spec.amplitude, omega, start_time: initial.time, base_strain: initial.strain });
        let total = (spec.cycles * spec.samples_per_cycle) as usize;
        Ok(OscillateRun { spec, omega, steps_per_sample, total, initial, samples: Vec::with_capacity(total), meter: Meter::default() })
    }

    /// Per-cycle moduli and energies.
    pub fn finish(self, backend: &dyn Backend) -> OscillateResult {
        let (spec, initial, samples) = (self.spec, self.initial, self.samples);
        let volume = backend.export_state().configuration.bx.volume();
        let spc = spec.samples_per_cycle as usize;
        let cycles = (0..spec.cycles as usize)
            .map(|c| {
                // phases 0 .. 2pi (1 - 1/n): the sample that starts the cycle and the n - 1 after it
                let start = if c == 0 { &initial } else { &samples[c * spc - 1].observed };
                let cycle: Vec<&Observables> =
                    std::iter::once(start).chain(samples[c * spc..(c + 1) * spc - 1].iter().map(|s| &s.observed)).collect();
                let strain: Vec<Real> = cycle.iter().map(|o| o.strain - initial.strain).collect();
                let stress: Vec<Real> = cycle.iter().map(|o| o.shear_stress).collect();
                let (storage_modulus, loss_modulus) = first_harmonic(&stress, spec.amplitude);
                let end = &samples[(c + 1) * spc - 1].observed;
                let e = |o: &Observables| o.energies.viscous_dissipation + o.energies.coulomb_dissipation;
                let stored = |o: &Observables| o.energies.potential() + o.energies.kinetic();
                CycleResult {
                    storage_modulus,
                    loss_modulus,
                    loop_work: volume * loop_area(&strain, &stress),
                    dissipated: e(end) - e(start),
                    stored: stored(end) - stored(start),
                }
            })
            .collect();
        let last = samples.last().cloned().unwrap_or_default();
        OscillateResult {
            indicators: ErrorIndicators {
                energy_balance_relative: last.energies.balance_residual
                    / samples.iter().map(|o| o.energies.viscous_dissipation + o.energies.coulomb_dissipation).fold(0.0, Real::max),
                energy_budget: Some(EnergyBudget::between(&initial.energies, &last.energies)),
                max_overlap_ratio: samples.iter().map(|o| o.max_overlap_ratio).fold(0.0, Real::max),
                time_step_over_network_limit: backend.time_step() / backend.stability_limit(),
                fire_residual: None,
                momentum_per_particle: momentum_per_particle(samples.iter().map(|s| &s.observed), backend.particle_count()),
            },
            cost: self.meter.cost(backend),
            spec,
            omega: self.omega,
            initial,
            samples,
            cycles,
        }
    }
}

impl SampledRun for OscillateRun {
    fn is_done(&self) -> bool {
        self.samples.len() >= self.total
    }

    fn steps_to_next_sample(&self) -> Result<u64, ProtocolError> {
        if self.is_done() {
            return Err(invalid("oscillate", "the oscillation is already complete"));
        }
        Ok(self.steps_per_sample)
    }

    fn record_sample(&mut self, backend: &mut dyn Backend) -> Result<&Sample, ProtocolError> {
        let sample = Sample::of(backend);
        check_energy_budget(backend, &sample, self.initial.energies.potential() + self.initial.energies.kinetic())?;
        self.samples.push(sample);
        Ok(self.samples.last().unwrap())
    }

    fn meter(&mut self) -> &mut Meter {
        &mut self.meter
    }

    fn progress(&self) -> Progress {
        Progress {
            protocol: "oscillate",
            samples_done: self.samples.len(),
            samples_total: self.total,
            strain: self.samples.last().map(|o| o.strain - self.initial.strain).unwrap_or(0.0),
            steps_per_second: self.meter.steps_per_second(),
            minimisation: None,
        }
    }

    fn samples(&self) -> &[Sample] {
        &self.samples
    }
}

/// Run a whole oscillation, reporting progress after every sample.
pub fn oscillate(
    backend: &mut dyn Backend,
    spec: OscillateSpec,
    progress: &mut dyn FnMut(&Progress),
) -> Result<OscillateResult, ProtocolError> {
    let mut run = OscillateRun::start(backend, spec)?;
    run.run_to_end(backend, progress)?;
    Ok(run.finish(backend))
}
