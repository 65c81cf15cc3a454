//! quasistatic: shear at zero rate. Strain steps, each an affine shift of the centres followed by FIRE to
//! force and torque balance; the stress-strain line and its modulus.
//!
//! Without a law (`law: None`) it is the frictionless reference: the elastic law, `g_0`. With a frictional
//! law (`mu > 0`, a tangential spring) it is the zero-rate limit of the ramp: the tangential springs advance
//! by the relative displacement of the contact points, through each affine shift and along each relaxation
//! (FIRE's back-steps included), rotated and capped as in the dynamics ([`FireOptions::friction`]); the
//! dashpots play no role at zero rate and are off (docs/model-notes.md, "Frictional quasistatic shear").
//! A law without a spring (`mu = 0`) relaxes as the frictionless reference does. CPU backend only for now.

use crate::analysis::{linear_modulus, missing, ModulusFit};
use crate::modulus_window::{default_modulus_window, WindowInputs};
use crate::record::{invalid, momentum_per_particle, Cost, ErrorIndicators, Meter, Progress, ProtocolError};
use rodpack_engine::backend::Backend;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::fire::FireOptions;
use rodpack_engine::observables::Observables;
use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuasistaticSpec {
    pub strain_step: Real,
    pub final_strain: Real,
    pub fire: FireOptions,
    pub modulus_window: Option<(Real, Real)>,
    /// The contact law (`None`: the elastic law, the frictionless reference).
    #[serde(default)]
    pub law: Option<ContactParameters>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuasistaticResult {
    pub spec: QuasistaticSpec,
    pub initial: Observables,
    pub samples: Vec<Observables>,
    pub strain: Vec<Real>,
    pub stress_change: Vec<Real>,
    /// `g_0`: the least-squares line (with intercept) of `sigma - sigma(0)` over the window, as a ramp's
    /// modulus; the default window is a ramp's without friction and without a transient (from the first
    /// step to `1e-3`).
    pub modulus: Option<ModulusFit>,
    /// Why the modulus is missing, when it is.
    pub analysis_warnings: Vec<String>,
    /// Whether every minimisation converged.
    pub all_converged: bool,
    pub cost: Cost,
    pub indicators: ErrorIndicators,
}

pub fn quasistatic(
    backend: &mut dyn Backend,
    spec: QuasistaticSpec,
    progress: &mut dyn FnMut(&Progress),
) -> Result<QuasistaticResult, ProtocolError> {
    if !(spec.strain_step > 0.0 && spec.final_strain >= spec.strain_step) {
        return Err(invalid("quasistatic", "needs 0 < strain_step <= final_strain"));
    }
    let law = spec.law.unwrap_or_else(ContactParameters::elastic);
    let friction = law.kind().is_ok_and(|k| k.has_spring());
    if friction && backend.info().name != "cpu" {
        return Err(invalid("quasistatic", "a frictional law (mu > 0) runs on the CPU backend only for now; use backend: cpu"));
    }
    backend.set_law(law)?;
    let fire = FireOptions { friction, ..spec.fire };
    let mut meter = Meter::default();
    let first = meter.run(backend, |b| b.minimise(&fire));
    let initial = backend.observe();
    let steps = (spec.final_strain / spec.strain_step).round() as usize;
    let (mut samples, mut all_converged, mut residual) = (Vec::with_capacity(steps), first.converged, 0.0 as Real);
    for k in 0..steps {
        let report = meter.run(backend, |b| {
            b.apply_affine_strain(spec.strain_step);
            b.minimise(&fire)
        });
        all_converged &= report.converged;
        residual = residual.max(report.max_force.max(report.max_torque_over_half_length));
        let o = backend.observe();
        progress(&Progress {
            protocol: "quasistatic",
            samples_done: k + 1,
            samples_total: steps,
            strain: o.strain - initial.strain,
            steps_per_second: meter.steps_per_second(),
            minimisation: None,
        });
        samples.push(o);
    }
    let strain: Vec<Real> = samples.iter().map(|o| o.strain - initial.strain).collect();
    let stress_change: Vec<Real> = samples.iter().map(|o| o.shear_stress - initial.shear_stress).collect();
    let window = match spec.modulus_window {
        Some(w) => Ok(w),
        None => {
            let inputs = WindowInputs::of(&backend.export_state().configuration, 0.0, 0.0, 0.0);
            default_modulus_window(&strain, &stress_change, &inputs).map(|w| w.window)
        }
    };
    let modulus = window.and_then(|w| linear_modulus(&strain, &stress_change, w));
    Ok(QuasistaticResult {
        analysis_warnings: missing(&[("modulus", modulus.as_ref().err())]),
        modulus: modulus.ok(),
        indicators: ErrorIndicators {
            energy_balance_relative: Real::NAN,
            max_overlap_ratio: samples.iter().map(|o| o.max_overlap_ratio).fold(0.0, Real::max),
            time_step_over_limit: Real::NAN,
            fire_residual: Some(residual),
            momentum_per_particle: momentum_per_particle(&samples, backend.particle_count()),
        },
        cost: meter.cost(backend),
        spec,
        initial,
        samples,
        strain,
        stress_change,
        all_converged,
    })
}
