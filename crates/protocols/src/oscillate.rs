//! oscillate: `gamma(t) = gamma_0 sin(omega t)` from a packing at rest; per cycle the first-harmonic
//! storage and loss moduli, the loop area and the dissipation the engine accumulated.

use crate::analysis::{first_harmonic, loop_area};
use crate::record::{check_energy_budget, invalid, Cost, ErrorIndicators, Meter, Progress, ProtocolError};
use rodpack_engine::backend::Backend;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::drive::Drive;
use rodpack_engine::observables::Observables;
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
    pub samples: Vec<Observables>,
    pub cycles: Vec<CycleResult>,
    pub cost: Cost,
    pub indicators: ErrorIndicators,
}

pub fn oscillate(
    backend: &mut dyn Backend,
    spec: OscillateSpec,
    progress: &mut dyn FnMut(&Progress),
) -> Result<OscillateResult, ProtocolError> {
    if !(spec.amplitude > 0.0 && spec.cycles > 0 && spec.samples_per_cycle >= 4) {
        return Err(invalid("oscillate", "needs amplitude > 0, cycles > 0 and samples_per_cycle >= 4"));
    }
    let omega = spec.omega.unwrap_or(spec.strain_rate / spec.amplitude);
    if !(omega > 0.0 && omega.is_finite()) {
        return Err(invalid("oscillate", format!("omega = {omega} must be positive")));
    }
    backend.set_law(spec.law)?;
    backend.use_default_time_step();
    let bound = spec.time_step.unwrap_or(backend.time_step());
    let sample_time = std::f64::consts::TAU / omega / spec.samples_per_cycle as Real;
    let steps_per_sample = (sample_time / bound).ceil().max(1.0) as u64;
    backend.set_time_step(sample_time / steps_per_sample as Real)?;
    backend.mark_reference();
    let initial = backend.observe();
    backend.set_drive(Drive::Oscillatory { amplitude: spec.amplitude, omega, start_time: initial.time, base_strain: initial.strain });
    let mut meter = Meter::default();
    let total = (spec.cycles * spec.samples_per_cycle) as usize;
    let mut samples = Vec::with_capacity(total);
    for k in 0..total {
        meter.run(backend, |b| b.advance(steps_per_sample))?;
        let o = backend.observe();
        check_energy_budget(backend, &o, initial.energies.potential() + initial.energies.kinetic())?;
        progress(&Progress {
            protocol: "oscillate",
            samples_done: k + 1,
            samples_total: total,
            strain: o.strain - initial.strain,
            steps_per_second: meter.steps_per_second(),
        });
        samples.push(o);
    }
    let volume = backend.export_state().configuration.bx.volume();
    let spc = spec.samples_per_cycle as usize;
    let cycles = (0..spec.cycles as usize)
        .map(|c| {
            // phases 0 .. 2pi (1 - 1/n): the sample that starts the cycle and the n - 1 after it
            let start = if c == 0 { &initial } else { &samples[c * spc - 1] };
            let cycle: Vec<&Observables> = std::iter::once(start).chain(samples[c * spc..(c + 1) * spc - 1].iter()).collect();
            let strain: Vec<Real> = cycle.iter().map(|o| o.strain - initial.strain).collect();
            let stress: Vec<Real> = cycle.iter().map(|o| o.shear_stress).collect();
            let (storage_modulus, loss_modulus) = first_harmonic(&stress, spec.amplitude);
            let end = &samples[(c + 1) * spc - 1];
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
    Ok(OscillateResult {
        indicators: ErrorIndicators {
            energy_balance_relative: last.energies.balance_residual
                / samples.iter().map(|o| o.energies.viscous_dissipation + o.energies.coulomb_dissipation).fold(0.0, Real::max),
            max_overlap_ratio: samples.iter().map(|o| o.max_overlap_ratio).fold(0.0, Real::max),
            time_step_over_limit: backend.time_step() / backend.stability_limit(),
            fire_residual: None,
        },
        cost: meter.cost(backend),
        spec,
        omega,
        initial,
        samples,
        cycles,
    })
}
