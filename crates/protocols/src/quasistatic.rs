//! quasistatic: shear at zero rate. Strain steps, each an affine shift of the centres followed by FIRE to
//! force and torque balance; the stress-strain line and its modulus.
//!
//! Without a law (`law: None`) it is the frictionless reference: the elastic law, `g_0`. With a frictional
//! law (`mu > 0`, a tangential spring) it is the zero-rate limit of the ramp: the tangential springs advance
//! by the relative displacement of the contact points, through each affine shift and along each relaxation
//! (FIRE's back-steps included), rotated and capped as in the dynamics ([`FireOptions::friction`]); the
//! dashpots play no role at zero rate and are off (docs/model-notes.md, "Frictional quasistatic shear").
//! A law without a spring (`mu = 0`) relaxes as the frictionless reference does. Both backends run both.
//!
//! Strain path: `final_strain / strain_step` equal increments, or ([`LogSteps`]) the ramp's log + linear
//! schedule: logarithmic targets from a first strain and equal ones every `strain_step`, so one curve
//! resolves both its small-strain modulus and its crossover. With `cycles`, the start-up to `final_strain`
//! is followed by that many strain cycles between `+final_strain` and `-final_strain` (the amplitude): each
//! leg from a reversal takes the same schedule again, measured from the reversal, so the reloading after
//! each reversal (which spans `gamma_c`) is resolved as the start-up is. Per cycle: the loop's work, its
//! storage and loss moduli ([`cycle_of_loop`]) and the energies the engine booked over it. The curve is read by the ramp's analysis
//! ([`Curve`]) without a start-up transient: the default window starts at the first increment.

use crate::analysis::loop_area;
use crate::curve::Curve;
use crate::modulus_window::WindowInputs;
use crate::oscillate::CycleResult;
use crate::record::{invalid, momentum_per_particle, Cost, ErrorIndicators, Meter, Progress, ProtocolError};
use crate::sample::Sample;
use crate::sampling::{strain_schedule, StrainSampling};
use crate::stints::StintRun;
use rodpack_engine::backend::Backend;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::contact_forces::{contact_forces, ContactForces};
use rodpack_engine::fire::{FireHooks, FireOptions, FireProgress};
use rodpack_engine::observables::{EnergyBudget, Observables};
use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};
use std::ops::Deref;
use std::sync::atomic::AtomicBool;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuasistaticSpec {
    pub strain_step: Real,
    pub final_strain: Real,
    pub fire: FireOptions,
    pub modulus_window: Option<(Real, Real)>,
    /// The contact law (`None`: the elastic law, the frictionless reference).
    #[serde(default)]
    pub law: Option<ContactParameters>,
    /// Logarithmic targets beside the equal ones (`None`: equal increments only).
    #[serde(default)]
    pub log_steps: Option<LogSteps>,
    /// Strain cycles of amplitude `final_strain` after the start-up (`None`: the start-up only).
    #[serde(default)]
    pub cycles: Option<u32>,
    /// Each increment's relaxation stops no later than at this fraction of the force its affine shift can
    /// add to a contact ([`QuasistaticSpec::tolerance_of`]), or the next increment's where that is tighter,
    /// where that is below `fire`'s tolerance; the start is relaxed to the first increment's. `None`:
    /// `fire`'s tolerance alone, whatever the step.
    #[serde(default)]
    pub relative_tolerance: Option<Real>,
}

/// Strain targets `first_strain * 10^(k / per_decade)` up to the final strain and every `strain_step` to
/// it, ascending, each once: [`strain_schedule`] with `first_strain`, `per_decade` and
/// `final_strain / strain_step` linear samples. Each increment is the distance to the next target.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogSteps {
    pub first_strain: Real,
    pub per_decade: u32,
}

impl QuasistaticSpec {
    /// Equal increments of `strain_step` to `final_strain`, relaxed by `fire`, frictionless, the default
    /// window; the other keys as struct update (`..QuasistaticSpec::new(..)`).
    pub fn new(strain_step: Real, final_strain: Real, fire: FireOptions) -> Self {
        QuasistaticSpec {
            strain_step,
            final_strain,
            fire,
            modulus_window: None,
            law: None,
            log_steps: None,
            cycles: None,
            relative_tolerance: None,
        }
    }

    /// The law the run shears with: its own, or the elastic law of the frictionless reference.
    pub fn law(&self) -> ContactParameters {
        self.law.unwrap_or_else(ContactParameters::elastic)
    }

    /// The relaxation of every increment: the spec's FIRE, with the springs carried under a spring law.
    pub fn relaxation(&self) -> FireOptions {
        FireOptions { friction: self.law().kind().is_ok_and(|k| k.has_spring()), ..self.fire }
    }

    /// The largest force the affine shift of an increment of `increment` adds to one contact of rods whose
    /// touching centres lie at most `reach` apart (the longest `l + d`): `k_n |increment| reach` (its
    /// centres' relative shift is `|increment|` times their separation across the flow).
    pub fn load_of(&self, increment: Real, reach: Real) -> Real {
        self.law().k_n * increment.abs() * reach
    }

    /// The force and torque tolerance of an increment of `increment`: `fire`'s, or with
    /// `relative_tolerance` `r` at most `r` of its [`QuasistaticSpec::load_of`]. Without it, an increment
    /// whose shift loads the contacts by less than the tolerance is not relaxed at all: FIRE stops at its
    /// first iteration and the stress follows the affine modulus (docs/model-notes.md).
    pub fn tolerance_of(&self, increment: Real, reach: Real) -> Real {
        let fixed = self.fire.force_tolerance;
        match self.relative_tolerance {
            Some(r) => fixed.min(r * self.load_of(increment, reach)),
            None => fixed,
        }
    }

    /// The strain increments of the start-up, in order.
    pub fn increments(&self) -> Vec<Real> {
        self.leg_increments(self.final_strain)
    }

    /// The signed increments of every leg: the start-up to `+final_strain`, then per cycle the leg to
    /// `-final_strain` and the one back.
    pub fn legs(&self) -> Vec<Vec<Real>> {
        let (start, reversal) = (self.increments(), self.leg_increments(2.0 * self.final_strain));
        let back: Vec<Real> = reversal.iter().map(|d| -d).collect();
        let cycles = self.cycles.unwrap_or(0) as usize;
        std::iter::once(start).chain((0..cycles).flat_map(|_| [back.clone(), reversal.clone()])).collect()
    }

    /// The increments over a leg of `length` from its start (a reversal, or the packing).
    pub fn leg_increments(&self, length: Real) -> Vec<Real> {
        let equal = (length / self.strain_step).round().max(1.0);
        match self.log_steps {
            // each `strain_step` exactly (as the frictionless runs always stepped)
            None => vec![self.strain_step; equal as usize],
            Some(l) => {
                let targets = strain_schedule(
                    length,
                    &StrainSampling { smallest_strain: l.first_strain, per_decade: l.per_decade, linear: equal as u32 },
                );
                let before = std::iter::once(0.0).chain(targets.iter().copied());
                targets.iter().zip(before).map(|(t, b)| t - b).collect()
            }
        }
    }
}

/// One closed loop of a quasistatic cycle, from `+gamma_0` through `-gamma_0` back to `+gamma_0`
/// (`samples`, its first at the start of the loop and its last at the end): `loop_work = V oint sigma
/// dgamma` (the trapezoid over the samples), `storage_modulus` the secant between the loop's extremes,
/// `(sigma(+gamma_0) - sigma(-gamma_0)) / (2 gamma_0)` at the reversals, `loss_modulus` the loop's work over
/// `pi gamma_0^2 V`; for an elliptic (linear viscoelastic) loop these are the first-harmonic `G'` and `G''`.
/// `dissipated` is the Coulomb loss the engine booked over the loop and `stored` the change of potential
/// energy; what FIRE's damping removed is the rest of the work. `at_minus` is the sample at `-gamma_0`.
pub fn cycle_of_loop<S: Deref<Target = Observables>>(samples: &[S], at_minus: usize, amplitude: Real, volume: Real) -> CycleResult {
    let (first, last) = (&samples[0], &samples[samples.len() - 1]);
    let strain: Vec<Real> = samples[..samples.len() - 1].iter().map(|o| o.strain).collect();
    let stress: Vec<Real> = samples[..samples.len() - 1].iter().map(|o| o.shear_stress).collect();
    let loop_work = volume * loop_area(&strain, &stress);
    let storage_modulus = 0.5 * (last.shear_stress - samples[at_minus].shear_stress) / amplitude;
    CycleResult {
        storage_modulus,
        loss_modulus: loop_work / (std::f64::consts::PI * amplitude * amplitude * volume),
        loop_work,
        dissipated: last.energies.coulomb_dissipation - first.energies.coulomb_dissipation,
        stored: last.energies.potential() - first.energies.potential(),
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuasistaticResult {
    pub spec: QuasistaticSpec,
    pub initial: Observables,
    /// The start's normal forces (the crossover's scale: [`crate::modulus_window::SlidingScale`]).
    pub start_forces: ContactForces,
    pub samples: Vec<Sample>,
    /// The curve and what is read from it, as a ramp's ([`Curve`]): `g_0` without friction, `g_inf` at
    /// large `mu`, the crossover and the large-strain line at finite `mu`. The default window is a ramp's
    /// for the law's `mu` without a transient (from the first increment).
    pub curve: Curve,
    /// One per strain cycle (none without `cycles`): [`cycle_of_loop`].
    #[serde(default)]
    pub cycles: Vec<CycleResult>,
    /// Whether every minimisation converged.
    pub all_converged: bool,
    pub cost: Cost,
    pub indicators: ErrorIndicators,
}

/// Run `spec` to its end on `backend` (which holds the packing at rest): [`QuasistaticRun`] from start to
/// finish, with `progress` after every increment.
pub fn quasistatic(
    backend: &mut dyn Backend,
    spec: QuasistaticSpec,
    progress: &mut dyn FnMut(&Progress),
) -> Result<QuasistaticResult, ProtocolError> {
    let mut run = QuasistaticRun::start(backend, spec)?;
    while !run.is_done() {
        run.advance(backend, None, &mut |_| {})?;
        progress(&run.progress());
    }
    Ok(run.finish(backend))
}

/// A quasistatic run in progress: the increments done, their samples and the cost so far. With the
/// backend's exported state after an increment it is all a run needs to continue exactly (a checkpoint).
/// `QuasistaticRun<Sample<()>>` is the run as its checkpoints of format 2 kept it, before the samples held
/// their contact forces ([`QuasistaticRun::before_forces`]; format 1: [`format_1`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuasistaticRun<S = Sample> {
    pub spec: QuasistaticSpec,
    /// Every leg's increments, flattened ([`QuasistaticSpec::legs`]).
    increments: Vec<Real>,
    pub initial: Observables,
    pub start_forces: ContactForces,
    pub samples: Vec<S>,
    pub meter: Meter,
    all_converged: bool,
    /// The largest force or torque residual any relaxation stopped at.
    residual: Real,
    /// The longest `l + d` of the rods: the increments' tolerances scale with it ([`QuasistaticSpec::tolerance_of`]).
    reach: Real,
}

impl StintRun for QuasistaticRun {
    fn is_done(&self) -> bool {
        self.samples.len() == self.increments.len()
    }

    /// The next increment: the affine shift, then the relaxation, then its sample. Once `interrupt` is set
    /// the relaxation stops where it is and this returns `false` with nothing recorded: the backend is then
    /// mid-increment, and the run continues from its last checkpoint, not from here. (The relaxations of
    /// one increment are short: `progress` hears nothing from inside them.)
    fn advance(
        &mut self,
        backend: &mut dyn Backend,
        interrupt: Option<&AtomicBool>,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<bool, ProtocolError> {
        let k = self.samples.len();
        let fire = FireOptions { force_tolerance: self.tolerance_at(k), ..self.spec.relaxation() };
        let increment = self.increments[k];
        let base = self.progress();
        let mut report_fire = |p: &FireProgress| progress(&base.relaxing(fire.max_iterations, p));
        let report = self.meter.run(backend, |b| {
            b.apply_affine_strain(increment);
            b.minimise_with(&fire, FireHooks::new(&mut report_fire, interrupt))
        })?;
        if report.interrupted() {
            return Ok(false);
        }
        self.all_converged &= report.converged;
        self.residual = self.residual.max(report.max_force.max(report.max_torque_over_half_length));
        self.samples.push(Sample::of(backend));
        Ok(true)
    }

    fn progress(&self) -> Progress {
        Progress {
            protocol: "quasistatic",
            samples_done: self.samples.len(),
            samples_total: self.increments.len(),
            strain: self.samples.last().map(|o| o.strain - self.initial.strain).unwrap_or(0.0),
            steps_per_second: self.meter.steps_per_second(),
            minimisation: None,
        }
    }

    fn samples(&self) -> &[Sample] {
        &self.samples
    }
}

impl<S> QuasistaticRun<S> {
    /// The run with each sample carried by `f` (between the formats of its samples).
    pub fn map_samples<T>(self, f: impl FnMut(S) -> T) -> QuasistaticRun<T> {
        QuasistaticRun {
            spec: self.spec,
            increments: self.increments,
            initial: self.initial,
            start_forces: self.start_forces,
            samples: self.samples.into_iter().map(f).collect(),
            meter: self.meter,
            all_converged: self.all_converged,
            residual: self.residual,
            reach: self.reach,
        }
    }
}

impl QuasistaticRun<Sample<()>> {
    /// A run kept before its samples held their contact forces (format 2), carried on with them unknown.
    pub fn before_forces(self) -> QuasistaticRun {
        self.map_samples(Sample::before_forces)
    }
}

/// Why `r` is no `relative_tolerance` (`None`: it is one, a fraction between 0 and 1).
pub fn relative_tolerance_refused(r: Real) -> Option<String> {
    (!(r > 0.0 && r < 1.0)).then(|| format!("{r} is not a fraction between 0 and 1 of an increment's load (e.g. 0.01)"))
}

impl QuasistaticRun {
    /// The tolerance increment `k` is relaxed to: its own ([`QuasistaticSpec::tolerance_of`]), or the next
    /// one's where that is tighter, since the residual an increment leaves relaxes into the next one's
    /// stress (after a reversal, or where the log and linear targets meet, a small increment follows a
    /// large one).
    fn tolerance_at(&self, k: usize) -> Real {
        let of = |d: Real| self.spec.tolerance_of(d, self.reach);
        let own = of(self.increments[k]);
        self.increments.get(k + 1).map_or(own, |&next| own.min(of(next)))
    }
}

/// The longest `l + d` of the rods: the farthest two touching centres can be apart.
fn reach(configuration: &rodpack_engine::state::Configuration) -> Real {
    rodpack_engine::particle::Shape::longest_reach(&configuration.shapes)
}

impl QuasistaticRun {
    /// Check the spec, switch on the law and relax the packing under it (the reference of the energies
    /// and of the displacement observables is that relaxed start, as a ramp's start is).
    pub fn start(backend: &mut dyn Backend, spec: QuasistaticSpec) -> Result<Self, ProtocolError> {
        Ok(Self::start_unless(backend, spec, None, &mut |_| {})?.expect("no interrupt"))
    }

    /// [`QuasistaticRun::start`], whose relaxation reports to `progress` and stops once `interrupt` is set
    /// (`None`: stopped before the run began; a start relaxed near jamming, or to a
    /// `relative_tolerance`, can take minutes).
    pub fn start_unless(
        backend: &mut dyn Backend,
        spec: QuasistaticSpec,
        interrupt: Option<&AtomicBool>,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<Option<Self>, ProtocolError> {
        if !(spec.strain_step > 0.0 && spec.final_strain >= spec.strain_step) {
            return Err(invalid("quasistatic", "needs 0 < strain_step <= final_strain"));
        }
        if let Some(l) = spec.log_steps.filter(|l| !(l.first_strain > 0.0 && l.first_strain < spec.strain_step && l.per_decade > 0)) {
            return Err(invalid(
                "quasistatic",
                format!(
                    "needs 0 < first_strain < strain_step and strain_steps_per_decade > 0 (first_strain {:e}, {} per decade)",
                    l.first_strain, l.per_decade
                ),
            ));
        }
        if spec.cycles == Some(0) {
            return Err(invalid("quasistatic", "cycles: needs at least 1 cycle (leave it out for the start-up alone)"));
        }
        if let Some(why) = spec.relative_tolerance.and_then(relative_tolerance_refused) {
            return Err(invalid("quasistatic", format!("relative_tolerance: {why}")));
        }
        let increments: Vec<Real> = spec.legs().into_iter().flatten().collect();
        let packing = backend.export_state();
        let reach = reach(&packing.configuration);
        // the start, the reference its stresses are read against, as tight as its first increment needs;
        // a frictionless packing tightened to a relative tolerance is tightened without springs: carried
        // along that relaxation they would load to their caps before any strain where `mu f_n` is small
        // (alpha 10 at 1e-5, mu 1e-4: 226 contacts sliding at the first sample), and the shear is to start
        // from zero springs at balance, as from the packing
        let tightened = spec.relative_tolerance.is_some() && !packing.has_springs;
        let relaxation = FireOptions { friction: spec.relaxation().friction && !tightened, ..spec.relaxation() };
        let fire = FireOptions { force_tolerance: spec.tolerance_of(increments[0], reach), ..relaxation };
        backend.set_law(spec.law())?;
        let mut meter = Meter::default();
        let base = Progress {
            protocol: "quasistatic",
            samples_done: 0,
            samples_total: increments.len(),
            strain: 0.0,
            steps_per_second: 0.0,
            minimisation: None,
        };
        let mut report_fire = |p: &FireProgress| progress(&base.relaxing(fire.max_iterations, p));
        let first = meter.run(backend, |b| b.minimise_with(&fire, FireHooks::new(&mut report_fire, interrupt)))?;
        if first.interrupted() {
            return Ok(None);
        }
        backend.mark_reference();
        let initial = backend.observe();
        let start_forces = contact_forces(&backend.export_state());
        let samples = Vec::with_capacity(increments.len());
        Ok(Some(QuasistaticRun {
            spec,
            increments,
            initial,
            start_forces,
            samples,
            meter,
            all_converged: first.converged,
            residual: 0.0,
            reach,
        }))
    }

    /// The result: the start-up's curve, each cycle's loop, the indicators and the cost.
    pub fn finish(self, backend: &dyn Backend) -> QuasistaticResult {
        let QuasistaticRun { spec, initial, start_forces, samples, meter, all_converged, residual, .. } = self;
        let law = spec.law();
        let legs = spec.legs();
        // no rate: no start-up transient, the default window starts at the first increment
        let configuration = backend.export_state().configuration;
        let inputs = WindowInputs::of(&configuration, &start_forces, law.mu, law.k_t, 0.0, 0.0);
        let start_up = legs[0].len();
        let curve = Curve::analyse(&initial, &samples[..start_up], law.mu, spec.modulus_window, &inputs);
        // each cycle: from the end of the leg before it (at +gamma_0) over its two legs
        let mut cycles = Vec::new();
        let mut at = start_up - 1;
        for pair in legs[1..].chunks(2) {
            let (down, up) = (pair[0].len(), pair[1].len());
            cycles.push(cycle_of_loop(&samples[at..=at + down + up], down, spec.final_strain, configuration.bx.volume()));
            at += down + up;
        }
        QuasistaticResult {
            curve,
            cycles,
            indicators: ErrorIndicators {
                // the ledger as a ramp's: the affine steps book the work (trapezoidal in the virial), the
                // relaxations the Coulomb losses, so the residual is what FIRE's damping removed (never negative)
                energy_balance_relative: Real::NAN,
                energy_budget: samples.last().map(|last| EnergyBudget::between(&initial.energies, &last.energies)),
                max_overlap_ratio: samples.iter().map(|o| o.max_overlap_ratio).fold(0.0, Real::max),
                time_step_over_network_limit: Real::NAN,
                fire_residual: Some(residual),
                momentum_per_particle: momentum_per_particle(samples.iter().map(|s| &s.observed), backend.particle_count()),
            },
            cost: meter.cost(backend),
            spec,
            initial,
            start_forces,
            samples,
            all_converged,
        }
    }
}

/// The layouts of earlier checkpoint formats, read to carry a run on (`rodpack_campaign::kept`): format 1,
/// before `relative_tolerance` and `reach`. Each type is the old one field for field, under the old name.
pub mod format_1 {
    use super::*;

    #[derive(Clone, Debug, Serialize, Deserialize)]
    #[serde(rename = "QuasistaticSpec")]
    pub struct Spec {
        strain_step: Real,
        final_strain: Real,
        fire: FireOptions,
        modulus_window: Option<(Real, Real)>,
        #[serde(default)]
        law: Option<ContactParameters>,
        #[serde(default)]
        log_steps: Option<LogSteps>,
        #[serde(default)]
        cycles: Option<u32>,
    }

    #[derive(Clone, Debug, Serialize, Deserialize)]
    #[serde(rename = "QuasistaticRun")]
    pub struct Run {
        spec: Spec,
        increments: Vec<Real>,
        initial: Observables,
        start_forces: ContactForces,
        samples: Vec<Observables>,
        meter: Meter,
        all_converged: bool,
        residual: Real,
    }

    impl Run {
        /// `run` as format 1 kept it (the same fields less the new ones): what the readers of old
        /// checkpoints are tested on.
        #[doc(hidden)]
        pub fn of(run: &QuasistaticRun) -> Self {
            let q = run.clone();
            let s = q.spec;
            Run {
                spec: Spec {
                    strain_step: s.strain_step,
                    final_strain: s.final_strain,
                    fire: s.fire,
                    modulus_window: s.modulus_window,
                    law: s.law,
                    log_steps: s.log_steps,
                    cycles: s.cycles,
                },
                increments: q.increments,
                initial: q.initial,
                start_forces: q.start_forces,
                samples: q.samples.into_iter().map(|s| s.observed).collect(),
                meter: q.meter,
                all_converged: q.all_converged,
                residual: q.residual,
            }
        }

        /// The run as this build keeps it: no `relative_tolerance` (format 1 had none, so its increments
        /// go on as they began), `reach` from the rods of `configuration`, the samples' contact forces
        /// unknown.
        pub fn upgrade(self, configuration: &rodpack_engine::state::Configuration) -> QuasistaticRun {
            let Spec { strain_step, final_strain, fire, modulus_window, law, log_steps, cycles } = self.spec;
            QuasistaticRun {
                spec: QuasistaticSpec { strain_step, final_strain, fire, modulus_window, law, log_steps, cycles, relative_tolerance: None },
                increments: self.increments,
                initial: self.initial,
                start_forces: self.start_forces,
                samples: self.samples.into_iter().map(Sample::without_forces).collect(),
                meter: self.meter,
                all_converged: self.all_converged,
                residual: self.residual,
                reach: super::reach(configuration),
            }
        }
    }

    #[cfg(test)]
    mod tests {
        use super::*;
        use crate::prepare::{prepare, PrepareSpec};
        use rodpack_engine::cpu::{CpuBackend, CpuOptions};

        /// A format-1 run (the run as that build kept it: the same fields less the new ones) carries on as
        /// the run it was, with no relative tolerance and the reach of its rods.
        #[test]
        fn a_format_1_run_upgrades_to_the_run_it_was() {
            let spec = PrepareSpec::new(100, 1.0, 0.76, 2);
            let mut b =
                CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
            prepare(&mut b, &FireOptions { force_tolerance: 1e-8, ..Default::default() }).unwrap();
            let mut run = QuasistaticRun::start(&mut b, QuasistaticSpec::new(1e-4, 3e-4, FireOptions::default())).unwrap();
            run.advance(&mut b, None, &mut |_| {}).unwrap();
            let old = Run::of(&run);
            let state = b.export_state();
            let bytes = bincode::serialize(&(&state, &old)).unwrap();
            let (back_state, back): (rodpack_engine::state::SystemState, Run) = bincode::deserialize(&bytes).unwrap();
            // the run with its samples' forces unknown (NaN, so compared by their bytes)
            let unknown = run.clone().map_samples(|s| Sample::without_forces(s.observed));
            let upgraded = back.upgrade(&back_state.configuration);
            assert!(
                bincode::serialize(&upgraded).unwrap() == bincode::serialize(&unknown).unwrap(),
                "the upgraded run differs from the run"
            );
            assert!(run.reach > 2.0 && run.reach < 3.0, "bidisperse rods of aspect ratio 1: {}", run.reach);
        }
    }
}
