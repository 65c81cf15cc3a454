//! The frictional preparation: a packing jammed with the frictional law on, its tangential springs part
//! of the packing (MODEL.md, "frictional preparation"; issue 25).
//!
//! From the packing the backend holds (a random dilute start, [`dilute_start`], or any given state) the
//! box is compressed isotropically with MD under the spec's law, dashpots on, the contact history carried:
//! every `M` steps the box edge shrinks by `exp(-rate M dt)`, `M` the most steps whose strain stays within
//! [`FrictionalPrepareSpec::rescale_strain`] (an affine step that loads the springs by the relative
//! displacement it makes, [`Backend::scale_box`]), until the target is reached (the volume fraction exactly; a pressure when the
//! contact pressure of the dynamics reaches it). Then the packing is relaxed with the springs kept: FIRE
//! with the history carried along the path and the Coulomb cap on, the dashpots off (the frictional
//! `quasistatic`'s relaxation, [`FireOptions::friction`]). A relaxed packing whose pressure falls below a
//! pressure target is compressed again from where it stands, up to [`FrictionalPrepareSpec::max_relaxations`].
//!
//! The stability check ([`frictional_balance`]): every force and every torque over half the rod length
//! under the tolerance with the springs as they are (re-evaluated, not stretched), and no spring over the
//! Coulomb cap; the contacts at the cap are counted ([`AT_CAP_SLACK`]). The frictional isostatic count
//! it is compared with is [`FRICTIONAL_ISOSTATIC_CONTACT_NUMBER`] (docs/model-notes.md, "Frictional
//! preparation", for its derivation and for the choice of the rate).
//!
//! A run is a sequence of [`StintRun::advance`] calls, each one compression stint or one
//! relaxation (which an interrupt stops at once); the run and the backend's exported state between two calls are a checkpoint, and a run
//! resumed from one gives the packing of an uninterrupted run to the bit (on the same backend).

use crate::prepare::{carries_load, rods_with_fewer_contacts, Compression, PrepareResult, PrepareSpec, Start};
use crate::record::{Cost, ErrorIndicators, Meter, Progress, ProtocolError};
use crate::sample::Sample;
use crate::stints::StintRun;
use rodpack_engine::backend::Backend;
use rodpack_engine::boundary::{check_box, BoxRule};
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::contact_forces::{contact_forces, ContactForces};
use rodpack_engine::drive::Drive;
use rodpack_engine::error::EngineError;
use rodpack_engine::fire::{FireHooks, FireOptions, FireProgress, FireReport};
use rodpack_engine::particle::Shape;
use rodpack_engine::state::{Configuration, ContactEntry, SystemState};
use rodpack_engine::vec3::{Real, Vec3};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// The frictional isostatic contact number of rods, `z_iso = 4`: a frictional contact carries three
/// unknown force components and a rod has six equations of balance (three of force, three of torque: the
/// torque about its own axis is not zero once the contact forces have tangential parts), so a packing of
/// `N` rods with `N_c` contacts is statically determinate at `3 N_c = 6 N`, `z = 2 N_c / N = 4`, as for
/// frictional spheres (`d + 1`). Frictionless rods count one unknown per contact against five equations
/// (the torque about the axis vanishes identically): `z = 10`, which the paper's packings (`z > 8`) stay
/// under. docs/model-notes.md, "Frictional preparation", gives the sources and the other count in use.
pub const FRICTIONAL_ISOSTATIC_CONTACT_NUMBER: Real = 4.0;

/// A contact counts as at the Coulomb cap when its tangential force is within this fraction of
/// `mu |F_n|`; over the cap when its spring's force exceeds `mu |F_n|` by more than this fraction.
pub const AT_CAP_SLACK: Real = 1e-6;

/// Rods touching fewer rods than this carry no load (one force cannot be balanced; two can, equal and
/// opposite along one line): the frictional packing's rattlers.
pub const FRICTIONAL_RATTLER_CONTACTS: usize = 2;

/// Where the compression stops.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JammingTarget {
    /// Compress to this volume fraction exactly, then relax.
    VolumeFraction(Real),
    /// Compress until the contact pressure of the dynamics reaches `pressure` (in `k_n / d`), then relax;
    /// a relaxed packing under `pressure (1 - relative_tolerance)` is compressed again.
    Pressure { pressure: Real, relative_tolerance: Real },
}

/// The law, the target, the compression rate and the relaxation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrictionalPrepareSpec {
    /// The law of the compression and of the packing. Its dashpots act during the compression; the
    /// relaxation has them off and keeps its springs and cap (a law without a spring, `mu = 0`, relaxes
    /// with the elastic law as the frictionless preparation does).
    pub law: ContactParameters,
    pub target: JammingTarget,
    /// The linear compression rate `-(1/3) d ln V / dt`, in `1 / sqrt(m / k_n)`.
    pub compression_rate: Real,
    /// The largest linear strain of one affine rescale of the box: the rescales are `M` MD steps apart,
    /// `M = max(1, floor(rescale_strain / (rate dt)))`. It must stay well below the overlaps of the target
    /// (`delta / d ~ p / k_n`), or each rescale is a jump in pressure that the dynamics then relaxes.
    pub rescale_strain: Real,
    /// The relaxation (its `friction` is set from the law) and the force tolerance of the stability check.
    pub fire: FireOptions,
    /// Relaxations at most (only a pressure target asks for more than one).
    pub max_relaxations: u32,
    /// The rule the shrinking box is checked against at every rescale.
    #[serde(default)]
    pub box_rule: BoxRule,
}

/// The default compression rate (docs/model-notes.md, "Frictional preparation").
pub const DEFAULT_COMPRESSION_RATE: Real = 1e-4;
/// The default largest strain of one rescale (docs/model-notes.md, "Frictional preparation").
pub const DEFAULT_RESCALE_STRAIN: Real = 1e-5;

impl FrictionalPrepareSpec {
    /// `law` to `target` at the default rate, relaxed by `fire` (at most 20 relaxations).
    pub fn new(law: ContactParameters, target: JammingTarget, fire: FireOptions) -> Self {
        FrictionalPrepareSpec {
            law,
            target,
            compression_rate: DEFAULT_COMPRESSION_RATE,
            rescale_strain: DEFAULT_RESCALE_STRAIN,
            fire,
            max_relaxations: 20,
            box_rule: BoxRule::default(),
        }
    }

    /// MD steps between two rescales at the time step `dt`.
    pub fn steps_per_rescale(&self, dt: Real) -> u64 {
        ((self.rescale_strain / (self.compression_rate * dt)).floor() as u64).max(1)
    }

    /// The relaxation: the spec's FIRE, with the springs carried under a spring law.
    pub fn relaxation(&self) -> FireOptions {
        FireOptions { friction: self.law.kind().is_ok_and(|k| k.has_spring()), ..self.fire }
    }

    fn check(&self) -> Result<(), EngineError> {
        let bad = |what: String| Err(EngineError::InvalidInput(format!("frictional preparation: {what}")));
        self.law.kind().map_err(EngineError::InvalidLaw)?;
        if !(self.compression_rate > 0.0 && self.compression_rate.is_finite()) {
            return bad(format!("compression_rate = {} must be positive", self.compression_rate));
        }
        if !(self.rescale_strain > 0.0 && self.rescale_strain.is_finite()) || self.max_relaxations == 0 {
            return bad(format!("rescale_strain = {} must be positive, max_relaxations at least 1", self.rescale_strain));
        }
        match self.target {
            JammingTarget::VolumeFraction(phi) if !(phi > 0.0 && phi < 1.0) => bad(format!("target phi = {phi} must lie in (0, 1)")),
            JammingTarget::Pressure { pressure, relative_tolerance }
                if !(pressure > 0.0 && pressure.is_finite() && (0.0..1.0).contains(&relative_tolerance)) =>
            {
                bad(format!("target pressure {pressure:e} must be positive, its relative tolerance {relative_tolerance} in [0, 1)"))
            }
            _ => Ok(()),
        }
    }
}

/// The random dilute start of a frictional preparation of `spec`'s rods: random sequential addition (no
/// overlap, isotropic axes) at `start_fraction` of `spec.phi`, in the box `spec`'s random start would have
/// scaled by `(1 / start_fraction)^(1/3)`; the box rule is checked at `spec.phi`.
pub fn dilute_start(spec: &PrepareSpec, start_fraction: Real) -> Result<Configuration, EngineError> {
    let compression = Compression { start_fraction, ..Default::default() };
    PrepareSpec { start: Start::Compress(compression), ..*spec }.start_configuration()
}

/// The balance of a packing at rest under its law, with the springs as they are.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrictionalBalance {
    /// The largest net force on a rod, in `k_n d`.
    pub max_force: Real,
    /// The largest net torque over half the rod's length (rods of length zero left out).
    pub max_torque_over_half_length: Real,
    pub tolerance: Real,
    pub contacts: usize,
    /// Contacts whose tangential force is within [`AT_CAP_SLACK`] of `mu |F_n|`.
    pub at_cap: usize,
    /// Contacts whose spring, as the state holds it, pulls with more than `mu |F_n|` (the evaluation caps
    /// them; a relaxed packing has none).
    pub over_cap: usize,
}

impl FrictionalBalance {
    /// Force and torque balance to the tolerance.
    pub fn balanced(&self) -> bool {
        self.max_force <= self.tolerance && self.max_torque_over_half_length <= self.tolerance
    }

    /// Balanced, and no spring over the cap.
    pub fn stable(&self) -> bool {
        self.balanced() && self.over_cap == 0
    }

    /// The fraction of the contacts at the cap (0 without contacts).
    pub fn at_cap_fraction(&self) -> Real {
        if self.contacts == 0 {
            0.0
        } else {
            self.at_cap as Real / self.contacts as Real
        }
    }
}

/// The balance of the packing `backend` holds, under its current law: the springs over the cap counted as
/// the state holds them, then the rods put at rest and the forces re-evaluated from the springs (not
/// stretched: the evaluation only projects and caps them), and the largest force and torque read. Leaves
/// the backend at rest with those forces.
pub fn frictional_balance(backend: &mut dyn Backend, tolerance: Real) -> Result<FrictionalBalance, EngineError> {
    let law = backend.law();
    let mut state = backend.export_state();
    // a law without a spring has no cap either
    let frictional = state.has_springs && law.mu > 0.0;
    let normal = |e: &ContactEntry| (e.force - e.tangential_force).norm();
    let over_cap = if frictional {
        state.contacts.iter().filter(|e| e.in_contact && law.k_t * e.spring.norm() > law.mu * normal(e) * (1.0 + AT_CAP_SLACK)).count()
    } else {
        0
    };
    state.velocities.iter_mut().chain(state.angular_momenta.iter_mut()).for_each(|v| *v = Vec3::ZERO);
    backend.import_state(&state)?;
    backend.set_law(law)?;
    let state = backend.export_state();
    let forces = backend.forces();
    let max_force = forces.forces.iter().map(|f| f.norm()).fold(0.0, Real::max);
    let max_torque_over_half_length = forces
        .torques
        .iter()
        .zip(&state.configuration.shapes)
        .filter(|(_, s)| s.length > 0.0)
        .map(|(t, s)| t.norm() / (0.5 * s.length))
        .fold(0.0, Real::max);
    let touching: Vec<_> = state.contacts.iter().filter(|e| e.in_contact).collect();
    let at_cap = if frictional {
        touching.iter().filter(|e| e.tangential_force.norm() >= law.mu * normal(e) * (1.0 - AT_CAP_SLACK)).count()
    } else {
        0
    };
    Ok(FrictionalBalance { max_force, max_torque_over_half_length, tolerance, contacts: touching.len(), at_cap, over_cap })
}

/// Why a preparation stopped short of its target, or how it ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrictionalStop {
    /// The target is met (for a pressure: the relaxed packing's pressure at least the target's lower bound).
    Reached,
    /// A pressure target still not met after this many relaxations.
    MaxRelaxations { relaxations: u32 },
    /// The next rescale would break the box rule (the target lies beyond what these rods can reach).
    BoxRule { phi: Real, reason: String },
}

impl FrictionalStop {
    /// Why a packing that stopped here is not the one its target asked for, in words that name the fix
    /// (`None` where the target was met); `pressure` is the packing's, `phi` its volume fraction.
    pub fn warning(&self, pressure: Real, phi: Real) -> Option<String> {
        match self {
            FrictionalStop::Reached => None,
            FrictionalStop::MaxRelaxations { relaxations } => Some(format!(
                "target not reached: the relaxed pressure is {pressure:.4e} at phi {phi:.6} after {relaxations} relaxations, \
                 the most allowed: each relaxation lost the pressure its compression had reached; a wider pressure_tolerance, \
                 or a slower compression_rate"
            )),
            FrictionalStop::BoxRule { phi: next, reason } => Some(format!(
                "target not reached: pressure {pressure:.4e} at phi {phi:.6}; the next compression, to phi {next:.4}, breaks the \
                 box rule ({reason}): give more rods"
            )),
        }
    }
}

/// What the run is doing next (public for the layout of its checkpoint: `rodpack_campaign::kept`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Stage {
    Compressing,
    Relaxing,
    Done,
}

/// A frictional preparation in progress (see the module page). With the backend's exported state between
/// two [`StintRun::advance`] calls it is a checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrictionalPreparation {
    pub spec: FrictionalPrepareSpec,
    stage: Stage,
    /// Affine rescales done.
    pub rescales: u64,
    /// MD steps of the compression.
    pub md_steps: u64,
    /// The linear strain of the compression so far, `ln(L_start / L)`.
    pub compression_strain: Real,
    /// Every relaxation's report, in order.
    pub relaxations: Vec<FireReport>,
    pub stop: Option<FrictionalStop>,
    pub meter: Meter,
}

impl StintRun for FrictionalPreparation {
    fn is_done(&self) -> bool {
        self.stage == Stage::Done
    }

    /// One compression stint (a rescale and its MD steps, which no interrupt stops: they are a few steps)
    /// or one relaxation, which `interrupt` stops at once (`false`: nothing recorded).
    fn advance(
        &mut self,
        backend: &mut dyn Backend,
        interrupt: Option<&AtomicBool>,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<bool, ProtocolError> {
        let mut meter = std::mem::take(&mut self.meter);
        let out = meter.run(backend, |b| match self.stage {
            Stage::Compressing => self.compress(b).map(|()| true),
            Stage::Relaxing => self.relax(b, interrupt, progress),
            Stage::Done => Ok(true),
        });
        self.meter = meter;
        Ok(out?)
    }

    /// The rescales done in `samples_done` (no total: a pressure target's is not known ahead), the linear
    /// compression strain, the MD steps and FIRE iterations per second.
    fn progress(&self) -> Progress {
        Progress {
            protocol: "frictional preparation",
            samples_done: self.rescales as usize,
            samples_total: 0,
            strain: self.compression_strain,
            steps_per_second: self.meter.steps_per_second(),
            minimisation: None,
        }
    }

    /// None: the preparation's path is in its counts and reports.
    fn samples(&self) -> &[Sample] {
        &[]
    }

    /// Before each relaxation: the compression before it is hundreds of thousands of steps.
    fn checkpoint_before_next(&self) -> bool {
        self.stage == Stage::Relaxing
    }
}

impl FrictionalPreparation {
    /// Check the spec and switch on its law and the default time step, at rest (no drive), on the packing
    /// `backend` holds.
    pub fn start(backend: &mut dyn Backend, spec: FrictionalPrepareSpec) -> Result<Self, EngineError> {
        spec.check()?;
        backend.set_drive(Drive::Rest);
        backend.use_default_time_step();
        backend.set_law(spec.law)?;
        backend.mark_reference();
        Ok(FrictionalPreparation {
            spec,
            stage: Stage::Compressing,
            rescales: 0,
            md_steps: 0,
            compression_strain: 0.0,
            relaxations: Vec::new(),
            stop: None,
            meter: Meter::default(),
        })
    }

    fn compress(&mut self, backend: &mut dyn Backend) -> Result<(), EngineError> {
        let state = backend.export_state();
        let c = &state.configuration;
        let volume: Real = c.shapes.iter().map(Shape::volume).sum();
        let edge = c.bx.lengths.x;
        let steps = self.spec.steps_per_rescale(backend.time_step());
        let mut next = edge * (-self.spec.compression_rate * steps as Real * backend.time_step()).exp();
        let mut reached = false;
        if let JammingTarget::VolumeFraction(phi) = self.spec.target {
            let last = (volume / phi).cbrt();
            if next <= last {
                (next, reached) = (last, true);
            }
        }
        let mut bx = c.bx;
        bx.lengths = Vec3::new(next, next, next);
        if let Err(e) = check_box(&bx, &c.shapes, state.skin, self.spec.box_rule) {
            self.stop = Some(FrictionalStop::BoxRule { phi: volume / bx.volume(), reason: e.to_string() });
            self.stage = Stage::Relaxing;
            return Ok(());
        }
        // the springs loaded by the strain, the forces at the strained geometry (springs capped)
        backend.scale_box(next)?;
        backend.advance(steps)?;
        self.compression_strain += (edge / next).ln();
        self.rescales += 1;
        self.md_steps += steps;
        if let JammingTarget::Pressure { pressure, .. } = self.spec.target {
            reached = backend.observe().pressure >= pressure;
        }
        if reached {
            self.stage = Stage::Relaxing;
        }
        Ok(())
    }

    /// The relaxation; `false` (nothing recorded, the stage unchanged) once `interrupt` stops it.
    fn relax(
        &mut self,
        backend: &mut dyn Backend,
        interrupt: Option<&AtomicBool>,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<bool, EngineError> {
        // as a packing's FIRE reports: its iterations out of the most allowed
        let (base, fire) = (self.progress(), self.spec.relaxation());
        let mut report_fire = |p: &FireProgress| progress(&base.relaxing(fire.max_iterations, p));
        let report = backend.minimise_with(&fire, FireHooks::new(&mut report_fire, interrupt))?;
        if report.interrupted() {
            return Ok(false);
        }
        self.relaxations.push(report);
        self.stage = Stage::Done;
        if self.stop.is_some() {
            return Ok(true);
        }
        self.stop = Some(match self.spec.target {
            JammingTarget::Pressure { pressure, relative_tolerance }
                if backend.observe().pressure < pressure * (1.0 - relative_tolerance) =>
            {
                if self.relaxations.len() as u32 >= self.spec.max_relaxations {
                    FrictionalStop::MaxRelaxations { relaxations: self.spec.max_relaxations }
                } else {
                    self.stage = Stage::Compressing;
                    return Ok(true);
                }
            }
            _ => FrictionalStop::Reached,
        });
        Ok(true)
    }

    /// The packing: its balance checked, its contacts counted.
    pub fn finish(self, backend: &mut dyn Backend) -> Result<FrictionalPrepareResult, EngineError> {
        let tolerance = self.spec.fire.force_tolerance;
        let balance = frictional_balance(backend, tolerance)?;
        let o = backend.observe();
        let state = backend.export_state();
        let n = state.configuration.len();
        let rattler = rods_with_fewer_contacts(&state, |_| FRICTIONAL_RATTLER_CONTACTS);
        let kept = rattler.iter().filter(|r| !**r).count();
        let kept_contacts = state.contacts.iter().filter(|c| c.in_contact && !rattler[c.i as usize] && !rattler[c.j as usize]).count();
        let cost = self.meter.cost(backend);
        Ok(FrictionalPrepareResult {
            law: self.spec.law,
            phi: state.configuration.volume_fraction(),
            pressure: o.pressure,
            contact_number: o.contact_number,
            contact_number_without_rattlers: if kept > 0 { 2.0 * kept_contacts as Real / kept as Real } else { 0.0 },
            rattlers: n - kept,
            isostatic_contact_number: FRICTIONAL_ISOSTATIC_CONTACT_NUMBER,
            end_contact_fraction: o.end_contact_fraction,
            end_contact_rod_fraction: o.end_contact_rod_fraction,
            max_overlap_ratio: o.max_overlap_ratio,
            momentum_per_particle: o.momentum.norm() / n.max(1) as Real,
            at_cap_fraction: balance.at_cap_fraction(),
            stable: balance.stable(),
            jammed: balance.stable() && carries_load(o.pressure, state.law.k_n, tolerance, n - kept, n),
            balance,
            forces: contact_forces(&state),
            tangential_energy: o.energies.tangential,
            normal_energy: o.energies.normal,
            rescales: self.rescales,
            md_steps: self.md_steps,
            relaxations: self.relaxations,
            stop: self.stop.unwrap_or(FrictionalStop::Reached),
            cost,
            state,
        })
    }
}

/// A frictional packing and what it is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrictionalPrepareResult {
    /// The packing at rest under `law`, its springs and their forces included.
    pub state: SystemState,
    /// The preparation law.
    pub law: ContactParameters,
    pub phi: Real,
    /// Contact pressure, `k_n / d`.
    pub pressure: Real,
    pub contact_number: Real,
    /// Without the rods with fewer than [`FRICTIONAL_RATTLER_CONTACTS`] contacts and their contacts.
    pub contact_number_without_rattlers: Real,
    pub rattlers: usize,
    /// [`FRICTIONAL_ISOSTATIC_CONTACT_NUMBER`], the count it is compared with.
    pub isostatic_contact_number: Real,
    pub end_contact_fraction: Real,
    /// Fraction of the rods with at least one end contact.
    pub end_contact_rod_fraction: Real,
    /// The largest `delta / d_ij`.
    pub max_overlap_ratio: Real,
    pub momentum_per_particle: Real,
    /// The fraction of contacts at the Coulomb cap ([`FrictionalBalance::at_cap_fraction`]).
    pub at_cap_fraction: Real,
    /// Balanced with its springs and none over the cap ([`FrictionalBalance::stable`]).
    pub stable: bool,
    /// Stable and carrying load ([`carries_load`], with the frictional rattlers).
    pub jammed: bool,
    pub balance: FrictionalBalance,
    pub forces: ContactForces,
    /// `E_t = sum 1/2 k_t xi^2` and `E_n = sum 1/2 k_n delta^2`.
    pub tangential_energy: Real,
    pub normal_energy: Real,
    pub rescales: u64,
    pub md_steps: u64,
    pub relaxations: Vec<FireReport>,
    pub stop: FrictionalStop,
    pub cost: Cost,
}

impl FrictionalPrepareResult {
    /// The packing in the frictionless preparation's terms, what a campaign stores of every packing
    /// (energy `E_n + E_t`; rattlers, `jammed` and `z` without rattlers the frictional ones; `fire` the
    /// last relaxation, with the iterations of all of them; `compression_steps` the rescales); the
    /// frictional results beside it are [`FrictionalPrepareResult::frictional_results`].
    pub fn packing(&self) -> PrepareResult {
        let n = self.state.configuration.len();
        let energy = self.normal_energy + self.tangential_energy;
        let mut fire = self.relaxations.last().cloned().unwrap_or_default();
        fire.iterations = self.relaxations.iter().map(|r| r.iterations).sum();
        fire.converged = self.relaxations.last().is_some_and(|r| r.converged);
        PrepareResult {
            state: self.state.clone(),
            energy,
            energy_per_particle: energy / n.max(1) as Real,
            pressure: self.pressure,
            contact_number: self.contact_number,
            end_contact_fraction: self.end_contact_fraction,
            end_contact_rod_fraction: self.end_contact_rod_fraction,
            forces: self.forces,
            rattlers: self.rattlers,
            contact_number_without_rattlers: self.contact_number_without_rattlers,
            jammed: self.jammed,
            fire,
            compression_steps: self.rescales as usize,
            pressure_search: None,
            fire_tolerance: self.balance.tolerance,
            cost: self.cost.clone(),
            indicators: ErrorIndicators {
                energy_balance_relative: Real::NAN,
                energy_budget: None,
                max_overlap_ratio: self.max_overlap_ratio,
                time_step_over_network_limit: Real::NAN,
                fire_residual: Some(self.balance.max_force.max(self.balance.max_torque_over_half_length)),
                momentum_per_particle: self.momentum_per_particle,
            },
        }
    }

    /// The results a frictional packing has beside [`FrictionalPrepareResult::packing`]'s, by name.
    pub fn frictional_results(&self) -> Vec<(&'static str, Real)> {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        vec![
            ("at_cap_fraction", self.at_cap_fraction),
            ("isostatic_contact_number", self.isostatic_contact_number),
            ("tangential_energy", self.tangential_energy),
            ("stable", flag(self.stable)),
            ("balance_max_force", self.balance.max_force),
            ("balance_max_torque_over_half_length", self.balance.max_torque_over_half_length),
            ("rescales", self.rescales as Real),
            ("md_steps", self.md_steps as Real),
            ("relaxations", self.relaxations.len() as Real),
            ("pressure_target_reached", flag(self.stop == FrictionalStop::Reached)),
        ]
    }
}

/// Run `spec` to its end on `backend` (which holds the start): [`FrictionalPreparation`] from start to finish.
pub fn prepare_with_friction(backend: &mut dyn Backend, spec: FrictionalPrepareSpec) -> Result<FrictionalPrepareResult, ProtocolError> {
    let mut run = FrictionalPreparation::start(backend, spec)?;
    while !run.is_done() {
        run.advance(backend, None, &mut |_| {})?;
    }
    Ok(run.finish(backend)?)
}
