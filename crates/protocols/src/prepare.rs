//! prepare: a frictionless packing, a FIRE minimum of the elastic energy `sum 1/2 k_n delta^2` at the
//! requested volume fraction, from one of two starts ([`Start`]): uniformly random rods at the final
//! volume fraction (an overlap soup), or random sequential addition at a lower one, compressed in small
//! affine steps with FIRE between them. With a pressure target ([`PrepareSpec::pressure`]) the packing
//! is then rescaled affinely and minimised again until its pressure is the target's
//! ([`crate::pressure_search`]): `phi` is the search's start.

use crate::pressure_search::{jump, next_phi, PressureSearch, PressureTarget, SearchPoint, SearchStopped};
use crate::record::{Cost, ErrorIndicators, Meter, Progress};
use rodpack_engine::backend::Backend;
use rodpack_engine::boundary::{check_box, BoxRule, LeesEdwardsBox};
use rodpack_engine::contact_forces::{contact_forces, ContactForces};
use rodpack_engine::contact_network::contact_network;
use rodpack_engine::error::EngineError;
use rodpack_engine::fire::{FireHooks, FireKeeping, FireOptions, FireProgress, FireReport, FireRun, FireStopped};
use rodpack_engine::isotropic_strain::scale_to_cubic_box;
use rodpack_engine::neighbour::DEFAULT_SKIN;
use rodpack_engine::packing::{random_configuration_under, random_sequential_addition};
use rodpack_engine::particle::Shape;
use rodpack_engine::state::{Configuration, SystemState};
use rodpack_engine::vec3::{Real, Vec3};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// `(N, alpha, phi, seed)`, the start and the minimiser's settings (`fire`: the final minimisation's).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrepareSpec {
    pub n: usize,
    pub alpha: Real,
    pub phi: Real,
    pub seed: u64,
    pub skin: Real,
    pub fire: FireOptions,
    #[serde(default)]
    pub start: Start,
    /// The rods the box edge is checked against.
    #[serde(default)]
    pub box_rule: BoxRule,
    /// A target pressure: after the start protocol at `phi`, the packing is rescaled affinely and
    /// minimised again until its pressure is within the target's tolerance ([`crate::pressure_search`]);
    /// `None`: the packing at `phi`.
    #[serde(default)]
    pub pressure: Option<PressureTarget>,
}

/// Where the minimisation starts. The default is the random start: what every preparation did before
/// starts could be chosen, so that a spec without a start (and a campaign job without one) prepares the
/// packing it always did, to the bit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// Uniformly random centres and isotropic axes at the final volume fraction, then FIRE (the start of
    /// O'Hern et al.'s protocol: an infinitely fast quench from random).
    #[default]
    Random,
    /// Random sequential addition (no overlap, isotropic axes) at `start_fraction` of the final volume
    /// fraction, then compression: the centres and the box are scaled affinely so that `phi` grows by a
    /// factor `1 + phi_step` per step (the last step ends at the final `phi`), with FIRE to
    /// `step_tolerance` after each step and to the spec's tolerance at the end.
    Compress(Compression),
}

/// The compression schedule of [`Start::Compress`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Compression {
    pub start_fraction: Real,
    pub phi_step: Real,
    pub step_tolerance: Real,
}

impl Default for Compression {
    fn default() -> Self {
        Compression { start_fraction: 0.25, phi_step: 0.05, step_tolerance: 1e-4 }
    }
}

impl Start {
    /// [`Start::Compress`] with the default schedule ([`Compression::default`]).
    pub fn default_compression() -> Self {
        Start::Compress(Compression::default())
    }

    /// One line for logs and benchmark headers.
    pub fn describe(&self) -> String {
        match self {
            Start::Random => "uniformly random rods at the final phi, then FIRE".into(),
            Start::Compress(c) => format!(
                "random sequential addition at {} of the final phi, then steps of phi x {} with FIRE to {:e} between them",
                c.start_fraction,
                1.0 + c.phi_step,
                c.step_tolerance
            ),
        }
    }
}

impl PrepareSpec {
    pub fn new(n: usize, alpha: Real, phi: Real, seed: u64) -> Self {
        PrepareSpec {
            n,
            alpha,
            phi,
            seed,
            skin: DEFAULT_SKIN,
            fire: FireOptions::preparation(),
            start: Start::default(),
            box_rule: BoxRule::default(),
            pressure: None,
        }
    }

    /// The `rodpack bench prepare` command that prepares this packing alone, with FIRE's progress printed
    /// (what a failed packing job names to reproduce it; a compression other than the default schedule
    /// is named after it, since the command has no flags for one).
    pub fn bench_command(&self) -> String {
        let start = match self.start {
            Start::Random => "random".to_string(),
            Start::Compress(c) if c == Compression::default() => "compress".to_string(),
            Start::Compress(_) => format!("compress (the spec's schedule: {})", self.start.describe()),
        };
        // the command has no flag for a target pressure: it prepares the search's start
        let start = match self.pressure {
            Some(t) => format!("{start} (the start of the search for pressure {:e}, which the command does not make)", t.pressure),
            None => start,
        };
        let inertia = if self.fire.rotational_inertia == FireOptions::preparation().rotational_inertia {
            String::new()
        } else {
            format!(" --fire rotational_inertia={}", self.fire.rotational_inertia)
        };
        format!(
            "rodpack bench prepare --case {}:{} --n {} --seed {} --tolerance {:e} --box-rule {} --threads 1 --trace-seconds 10{inertia} --start {start}",
            self.alpha,
            self.phi,
            self.n,
            self.seed,
            self.fire.force_tolerance,
            self.box_rule.as_str()
        )
    }

    /// Uniformly random rods at `phi`: the random start, and the configuration to build the backend of
    /// [`prepare_packing`] with (refused when the box breaks the spec's box rule, with the number of
    /// rods that would fit).
    pub fn initial_configuration(&self) -> Result<Configuration, EngineError> {
        random_configuration_under(self.n, self.alpha, self.phi, self.seed, self.skin, self.box_rule)
    }

    /// Where the start protocol begins: [`PrepareSpec::initial_configuration`], or the random sequential
    /// addition at the start of the compression (refused like it when the final box breaks the box rule,
    /// since a compression ends there).
    pub fn start_configuration(&self) -> Result<Configuration, EngineError> {
        let random = self.initial_configuration()?;
        match self.start {
            Start::Random => Ok(random),
            Start::Compress(c) => {
                c.check()?;
                random_sequential_addition(&random, self.phi * c.start_fraction, self.seed)
            }
        }
    }
}

impl Compression {
    fn check(&self) -> Result<(), EngineError> {
        let bad = |what: &str| Err(EngineError::InvalidInput(format!("compression: {what}")));
        if !(self.start_fraction > 0.0 && self.start_fraction <= 1.0) {
            return bad(&format!("start_fraction = {} must lie in (0, 1]", self.start_fraction));
        }
        if !(self.phi_step > 0.0 && self.phi_step.is_finite()) {
            return bad(&format!("phi_step = {} must be positive", self.phi_step));
        }
        if !(self.step_tolerance > 0.0) {
            return bad(&format!("step_tolerance = {} must be positive", self.step_tolerance));
        }
        Ok(())
    }
}

/// The jamming rule ([`carries_load`]): a relaxed packing is jammed when its pressure is at least this, in
/// `k_n / d` (FIRE leaves an unjammed packing overlaps of the order of the tolerance, a pressure decades
/// lower: `1e-10` at tolerance `1e-8` for alpha 1, phi 0.6) ...
pub const JAMMED_MIN_PRESSURE: Real = 1e-6;
/// ... and at least this many times the force tolerance (over `d^2`): a packing just below jamming that
/// FIRE has not finished deflating keeps a pressure that follows the tolerance (alpha 1, phi 0.7: `1e-4`
/// at tolerance `1e-5`, `1.5e-10` at `1e-10`) ...
pub const JAMMED_PRESSURE_OVER_TOLERANCE: Real = 100.0;
/// ... and fewer than this fraction of its rods are rattlers (below jamming all of them are).
pub const JAMMED_MAX_RATTLER_FRACTION: Real = 0.5;
/// Wall seconds between progress reports of a minimisation (the first and the last are always reported).
pub const PROGRESS_SECONDS: Real = 1.0;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrepareResult {
    /// The packing at rest (positions, axes, shapes, box), with the elastic law.
    pub state: SystemState,
    pub energy: Real,
    pub energy_per_particle: Real,
    pub pressure: Real,
    pub contact_number: Real,
    /// Fraction of the contacts that are end contacts.
    pub end_contact_fraction: Real,
    /// Fraction of the rods with at least one end contact (both rods of an end contact count).
    pub end_contact_rod_fraction: Real,
    /// The normal forces and the rods touching with their own caps (the paper's `f` and its both-ends
    /// fraction): [`contact_forces`].
    #[serde(default)]
    pub forces: ContactForces,
    /// Rods with fewer contacts than their degrees of freedom plus one (6 for rods, 4 for spheres).
    pub rattlers: usize,
    /// Contact number without the rattlers and their contacts.
    pub contact_number_without_rattlers: Real,
    /// The packing carries load ([`carries_load`]).
    pub jammed: bool,
    /// The final minimisation (of a compression: the one at the final volume fraction; the cost counts
    /// all of them).
    pub fire: FireReport,
    /// Compression steps taken before the final minimisation (0 for the random start).
    #[serde(default)]
    pub compression_steps: usize,
    /// The search for a target pressure (`None` without one): every packing it minimised, and whether the
    /// last meets the target.
    #[serde(default)]
    pub pressure_search: Option<PressureSearch>,
    /// The force tolerance FIRE was asked for.
    pub fire_tolerance: Real,
    pub cost: Cost,
    pub indicators: ErrorIndicators,
}

/// Whether a packing of `n` rods relaxed to `force_tolerance` (in `k_n d`) carries load: its pressure (in
/// `k_n / d`) at least [`JAMMED_MIN_PRESSURE`] `k_n` and [`JAMMED_PRESSURE_OVER_TOLERANCE`] times the
/// tolerance, and fewer than [`JAMMED_MAX_RATTLER_FRACTION`] of the rods rattlers.
pub fn carries_load(pressure: Real, k_n: Real, force_tolerance: Real, rattlers: usize, n: usize) -> bool {
    pressure >= pressure_floor(k_n, force_tolerance) && (rattlers as Real) < JAMMED_MAX_RATTLER_FRACTION * n as Real
}

/// The least pressure of a jammed packing, `max(JAMMED_MIN_PRESSURE k_n, JAMMED_PRESSURE_OVER_TOLERANCE tol)`.
pub fn pressure_floor(k_n: Real, force_tolerance: Real) -> Real {
    (JAMMED_MIN_PRESSURE * k_n).max(JAMMED_PRESSURE_OVER_TOLERANCE * force_tolerance)
}

/// A relaxed packing whose largest `delta / d_ij` is above this has unphysical overlaps: a fifth of the
/// contact diameter, twice the bound every run is warned at ([`crate::record::WARN_OVERLAP_RATIO`]). The contact law is a
/// small-overlap law, and the paper's packings sit just above contact (docs/paper.md: alpha 20 at phi 0.23
/// has 0.028, at 0.24 to 0.29 0.38 to 0.89).
pub const UNPHYSICAL_OVERLAP_RATIO: Real = 0.2;

impl PrepareResult {
    /// Why the packing counts as below jamming (`None` when jammed), for the shear jobs that skip it.
    pub fn below_jamming(&self) -> Option<String> {
        below_jamming(self.pressure, self.state.law.k_n, self.fire_tolerance, self.rattlers, self.state.configuration.len())
    }

    /// The volume fraction of the packing (with a pressure target, the one the search reached).
    pub fn volume_fraction(&self) -> Real {
        self.state.configuration.volume_fraction()
    }

    /// Its largest `delta / d_ij` is above [`UNPHYSICAL_OVERLAP_RATIO`].
    pub fn unphysical_overlap(&self) -> bool {
        self.indicators.max_overlap_ratio > UNPHYSICAL_OVERLAP_RATIO
    }

    /// The bounds of a healthy packing it crossed, in words: the indicators' ([`ErrorIndicators::warnings`]),
    /// the overlap's said as [`UNPHYSICAL_OVERLAP_RATIO`] asks when above it, and a pressure target missed.
    pub fn warnings(&self) -> Vec<String> {
        let mut out = self.indicators.warnings();
        if self.unphysical_overlap() {
            // in place of the indicators' milder line
            out.retain(|w| !w.starts_with("largest overlap"));
            out.push(format!(
                "unphysical overlaps: the largest delta/d_ij is {:.3}, above {UNPHYSICAL_OVERLAP_RATIO} (pressure {:.3e} at phi {:.4}): the \
                 packing is compressed far above jamming, out of the small-overlap regime the contact law is meant for; give the packing \
                 a lower phi, or a target pressure (`pressure:`, e.g. 1e-4) to match packings by their distance to jamming",
                self.indicators.max_overlap_ratio,
                self.pressure,
                self.volume_fraction()
            ));
        }
        if let Some(search) = self.pressure_search.as_ref().filter(|s| !s.converged) {
            out.push(search.summary(self.pressure, self.volume_fraction()));
        }
        out
    }
}

/// Why a packing of `n` rods relaxed to `force_tolerance` with `rattlers` rattlers and this pressure
/// counts as below jamming ([`carries_load`]; `None` when it carries load): also for a packing read back
/// from a store, whose numbers are all that is left of it.
pub fn below_jamming(pressure: Real, k_n: Real, force_tolerance: Real, rattlers: usize, n: usize) -> Option<String> {
    let floor = pressure_floor(k_n, force_tolerance);
    (!carries_load(pressure, k_n, force_tolerance, rattlers, n)).then(|| {
        format!(
            "packing below jamming: {rattlers}/{n} rattlers, pressure {pressure:.3e} (jammed: pressure at least {floor:.1e} and fewer \
             than {JAMMED_MAX_RATTLER_FRACTION} of the rods rattlers)"
        )
    })
}

/// Relax the configuration the backend holds by FIRE: the random start when it holds
/// [`PrepareSpec::initial_configuration`] (see [`prepare_packing`] for the spec's own start).
pub fn prepare(backend: &mut dyn Backend, fire: &FireOptions) -> Result<PrepareResult, EngineError> {
    prepare_with_progress(backend, fire, &mut |_| {})
}

/// [`prepare`], reporting where FIRE stands (iteration, largest force and torque against the tolerance,
/// energy) in `Progress::minimisation`: the first report, then at most one every [`PROGRESS_SECONDS`]
/// (FIRE reports every `fire.progress_every` iterations), and the final state.
pub fn prepare_with_progress(
    backend: &mut dyn Backend,
    fire: &FireOptions,
    progress: &mut dyn FnMut(&Progress),
) -> Result<PrepareResult, EngineError> {
    prepare_with(backend, fire, progress, None)
}

/// [`prepare_with_progress`] that stops once `interrupt` is set (at FIRE's next iteration; see
/// [`FireHooks::interrupt`]): the result is then not a packing, and says so in `fire.stop` ([`FireReport::interrupted`]).
pub fn prepare_with(
    backend: &mut dyn Backend,
    fire: &FireOptions,
    progress: &mut dyn FnMut(&Progress),
    interrupt: Option<&AtomicBool>,
) -> Result<PrepareResult, EngineError> {
    minimise_packing(backend, fire, Minimisations::new(fire, interrupt), progress)
}

/// Prepare the packing of `spec` by its start protocol, on a backend holding
/// [`PrepareSpec::initial_configuration`] (any configuration of the spec's rods will do: a compression
/// replaces it by its own start). Progress as [`prepare_with_progress`], the iterations counted over all
/// minimisations; the cost and the time limit (`fire.max_seconds`) cover them all. With a target pressure
/// (`spec.pressure`) the packing at `phi` is then rescaled and minimised again until its pressure meets the
/// target ([`crate::pressure_search`]; the result's `pressure_search` says how it went, and a search that
/// stops short leaves the last packing, with the reason). Refused for an invalid compression schedule, a
/// random sequential addition that finds no room, or a target outside [`PressureTarget::check`].
pub fn prepare_packing(
    backend: &mut dyn Backend,
    spec: &PrepareSpec,
    progress: &mut dyn FnMut(&Progress),
) -> Result<PrepareResult, EngineError> {
    prepare_packing_with(backend, spec, progress, None)
}

/// [`prepare_packing`] that stops once `interrupt` is set, as [`prepare_with`] does (a compression
/// takes no further step).
pub fn prepare_packing_with(
    backend: &mut dyn Backend,
    spec: &PrepareSpec,
    progress: &mut dyn FnMut(&Progress),
    interrupt: Option<&AtomicBool>,
) -> Result<PrepareResult, EngineError> {
    prepare_packing_kept(backend, spec, progress, interrupt, None)
}

/// A pressure search's start, minimised at the spec's `phi`: the same for every target of one start (its
/// rods, seed, `phi`, start protocol and tolerance), so the searches for the others can take it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MinimisedStart {
    pub state: SystemState,
    pub fire: FireReport,
}

/// A pressure search after one of its minimisations, with the packing the backend then holds (kept
/// beside it), or in the middle of one ([`SearchCheckpoint::minimising`]): what a search stopped there goes
/// on from, to the same bits as one never stopped.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SearchCheckpoint {
    /// The points of the minimisations before the last (the last one's is made again on resuming, from
    /// the packing).
    pub search: PressureSearch,
    /// The loosest jammed packing above the target so far.
    pub above: Option<Above>,
    /// The last minimisation, of the packing kept with the checkpoint.
    pub report: FireReport,
    /// FIRE iterations of every minimisation so far (the progress counts on from them).
    pub iterations: u64,
    pub compression_steps: usize,
    /// Kept in the middle of a minimisation, this one: the state kept beside it is that minimisation's, in
    /// motion, and `iterations` counts those before it. The start's minimisation where the search has no
    /// point yet, else the one after its last point (its rescale made). `None`: kept after a minimisation,
    /// `report`'s.
    pub minimising: Option<FireRun>,
}

impl SearchCheckpoint {
    /// The minimisation it was kept in the middle of, in words, the search's packing at `phi`: its start's,
    /// or the rescale's after its last point (`None`: kept after a minimisation).
    pub fn minimisation(&self, phi: Real) -> Option<String> {
        self.minimising.as_ref().map(|_| match self.search.points.len() {
            0 => "the start's minimisation".to_string(),
            n => format!("rescale {n} minimising at phi {phi:.6}"),
        })
    }
}

/// [`SearchCheckpoint`] of format 1, before a search could be kept in the middle of a minimisation: read
/// and carried on (as kept after its last minimisation).
pub mod search_format_1 {
    use super::*;

    #[derive(Clone, Debug, Serialize, Deserialize)]
    pub struct SearchCheckpoint {
        pub search: PressureSearch,
        pub above: Option<Above>,
        pub report: FireReport,
        pub iterations: u64,
        pub compression_steps: usize,
    }

    impl SearchCheckpoint {
        pub fn upgrade(self) -> super::SearchCheckpoint {
            let SearchCheckpoint { search, above, report, iterations, compression_steps } = self;
            super::SearchCheckpoint { search, above, report, iterations, compression_steps, minimising: None }
        }
    }
}

/// The loosest jammed packing above a search's target so far: every decompression starts from it, and it is
/// the packing when the target is not reached (a packing that unjammed on the way down would jam again at
/// another `phi` on the way up, a jump the secant cannot follow: docs/model-notes.md).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Above {
    pub state: SystemState,
    /// Its minimisation.
    pub report: FireReport,
    /// Its point, the `index`-th of the search's.
    pub point: SearchPoint,
    pub index: usize,
}

/// What a pressure search keeps as it goes, and finds again (a campaign: its store, [`prepare_packing_kept`]).
/// A failure to keep costs only the work redone.
pub trait SearchKeeping {
    /// The start, if a search of it (for any target) has kept one.
    fn start(&self) -> Option<MinimisedStart>;
    /// Keep a converged start for the searches of the other targets.
    fn keep_start(&self, start: &MinimisedStart);
    /// This search's own last checkpoint, if it was stopped after one.
    fn checkpoint(&self) -> Option<(SystemState, SearchCheckpoint)>;
    /// Keep the search after a converged minimisation, with the packing the backend holds, or in the
    /// middle of one ([`SearchCheckpoint::minimising`]), with the state it is in.
    fn keep_checkpoint(&self, state: &SystemState, checkpoint: &SearchCheckpoint);
    /// Whether to keep the minimisation under way now, asked every [`FireOptions::progress_every`] FIRE
    /// iterations where the backend can resume one ([`Backend::resumes_minimisations`]); it is also kept
    /// where it is interrupted. `false` (the default): a minimisation is kept only when interrupted.
    fn minimisation_due(&self) -> bool {
        false
    }
}

/// A search's minimisation as its [`SearchKeeping`] keeps it: the search so far, with the run.
struct KeptMidway<'k> {
    keeping: &'k dyn SearchKeeping,
    search: &'k PressureSearch,
    above: &'k Option<Above>,
    iterations: u64,
    compression_steps: usize,
}

impl FireKeeping for KeptMidway<'_> {
    fn due(&mut self) -> bool {
        self.keeping.minimisation_due()
    }

    fn keep(&mut self, state: SystemState, run: FireRun) {
        let c = SearchCheckpoint {
            search: self.search.clone(),
            above: self.above.clone(),
            report: run.report.clone(),
            iterations: self.iterations,
            compression_steps: self.compression_steps,
            minimising: Some(run),
        };
        self.keeping.keep_checkpoint(&state, &c);
    }
}

/// The state the backend holds, read back into it: every minimisation of a search ends so, so that a
/// search resumed from a kept packing (or a start taken from another search) goes on exactly as one that
/// held it all along: nothing the backend built on the way (a neighbour list's order) can tell them apart.
fn settle(backend: &mut dyn Backend) -> Result<SystemState, EngineError> {
    let state = backend.export_state();
    backend.import_state(&state)?;
    Ok(state)
}

/// [`prepare_packing_with`] whose pressure search keeps what it does in `keeping` and finds it there
/// again: it resumes from its own last checkpoint where it has one (stopped after a minimisation), else
/// takes its start's minimisation where a search of the same start has kept it, else minimises the start
/// and keeps it; after every converged minimisation it keeps a checkpoint. The packing is the same to the
/// bit whichever way it came (each minimisation ends with [`settle`]; `tests/pressure_target.rs` of the
/// protocols and of the campaign). Without a target pressure `keeping` is unused.
pub fn prepare_packing_kept(
    backend: &mut dyn Backend,
    spec: &PrepareSpec,
    progress: &mut dyn FnMut(&Progress),
    interrupt: Option<&AtomicBool>,
    keeping: Option<&dyn SearchKeeping>,
) -> Result<PrepareResult, EngineError> {
    let mut run = Minimisations::new(&spec.fire, interrupt);
    let Some(target) = spec.pressure else {
        compress(backend, spec, &mut run, progress)?;
        return minimise_packing(backend, &spec.fire, run, progress);
    };
    target.check(pressure_floor(backend.law().k_n, spec.fire.force_tolerance)).map_err(EngineError::InvalidInput)?;
    let fresh = PressureSearch { target: target.pressure, relative_tolerance: target.relative_tolerance, ..Default::default() };
    let (mut search, mut above, mut report) = if let Some((state, c)) = keeping.and_then(SearchKeeping::checkpoint) {
        backend.import_state(&state)?;
        run.iterations_before = c.iterations;
        run.compression_steps = c.compression_steps;
        let report = match c.minimising {
            None => c.report,
            // the minimisation it was kept in goes on, and is kept as it would have been
            Some(fire) => minimise_kept(backend, spec, &mut run, progress, keeping, (&c.search, &c.above), Some(fire))?,
        };
        (c.search, c.above, report)
    } else if let Some(start) = keeping.and_then(SearchKeeping::start) {
        backend.import_state(&start.state)?;
        run.iterations_before = start.fire.iterations;
        (PressureSearch { shared_start: true, ..fresh }, None, start.fire)
    } else {
        compress(backend, spec, &mut run, progress)?;
        let report = minimise_kept(backend, spec, &mut run, progress, keeping, (&fresh, &None), None)?;
        (fresh, None, report)
    };
    while !report.interrupted() {
        let point = search_point(backend, &spec.fire, report.iterations);
        search.points.push(point);
        if target.reached(&point) {
            search.converged = true;
            break;
        }
        let index = search.points.len() - 1;
        if report.converged
            && point.carries_load
            && point.pressure > target.pressure
            && above.as_ref().is_none_or(|a| point.phi < a.point.phi)
        {
            above = Some(Above { state: backend.export_state(), report: report.clone(), point, index });
        }
        let stop = if !report.converged {
            Some(SearchStopped::FireNotConverged { phi: point.phi, stop: report.stop.clone() })
        } else if search.rescales() >= target.max_rescales {
            Some(SearchStopped::MaxRescales { rescales: target.max_rescales })
        } else {
            jump(target.pressure, target.relative_tolerance, &search.points).map(|(below, above)| SearchStopped::Jump { below, above })
        };
        if stop.is_some() {
            search.stop = stop;
            break;
        }
        let phi = next_phi(target.pressure, &search.points);
        // a decompression from the loosest jammed packing above the target, unless it is the one just minimised
        if let Some(a) = above.as_ref().filter(|a| phi < a.point.phi && a.index != index) {
            backend.import_state(&a.state)?;
            search.restarts_from.push(a.point.phi);
        }
        let state = backend.export_state();
        let volume: Real = state.configuration.shapes.iter().map(Shape::volume).sum();
        let edge = (volume / phi).cbrt();
        if let Err(e) = check_box(&LeesEdwardsBox::cubic(edge), &state.configuration.shapes, state.skin, spec.box_rule) {
            search.stop = Some(SearchStopped::BoxRule { phi, n: state.configuration.len(), reason: e.to_string() });
            break;
        }
        rescale_at_rest(backend, edge)?;
        report = minimise_kept(backend, spec, &mut run, progress, keeping, (&search, &above), None)?;
    }
    // a target not reached: the jammed packing nearest it in log p, the loosest above it unless the last
    // packing is jammed and nearer
    if let (false, Some(Above { state, report: kept, point, .. })) = (search.converged || report.interrupted(), above) {
        let off = |q: &SearchPoint| (q.pressure / target.pressure).ln().abs();
        if search.points.last().is_some_and(|l| !l.carries_load || off(l) > off(&point)) {
            backend.import_state(&state)?;
            search.kept = Some(point);
            report = kept;
        }
    }
    let mut result = packing_result(backend, &spec.fire, run, report, progress);
    result.pressure_search = Some(search);
    Ok(result)
}

/// One minimisation of a pressure search (of its start where `search` has no point yet, else the one after
/// its last point), kept in `keeping` as it goes and where it is interrupted, or gone on with from `resume`;
/// then settled ([`settle`]) and, converged, kept: as the start (unless the search took a kept one) or as
/// the search's checkpoint.
fn minimise_kept(
    backend: &mut dyn Backend,
    spec: &PrepareSpec,
    run: &mut Minimisations<'_>,
    progress: &mut dyn FnMut(&Progress),
    keeping: Option<&dyn SearchKeeping>,
    (search, above): (&PressureSearch, &Option<Above>),
    resume: Option<FireRun>,
) -> Result<FireReport, EngineError> {
    let mut midway = keeping.map(|keeping| KeptMidway {
        keeping,
        search,
        above,
        iterations: run.iterations_before,
        compression_steps: run.compression_steps,
    });
    let report = run.minimise_with(backend, &spec.fire, progress, midway.as_mut().map(|m| m as &mut dyn FireKeeping), resume)?;
    let state = settle(backend)?;
    if let Some(k) = keeping.filter(|_| report.converged) {
        if search.points.is_empty() {
            k.keep_start(&MinimisedStart { state, fire: report.clone() });
        } else {
            let c = SearchCheckpoint {
                search: search.clone(),
                above: above.clone(),
                report: report.clone(),
                iterations: run.iterations_before,
                compression_steps: run.compression_steps,
                minimising: None,
            };
            k.keep_checkpoint(&state, &c);
        }
    }
    Ok(report)
}

/// A compression start's steps up to the spec's `phi`, each minimised to the compression's looser
/// tolerance (nothing for the random start, which is made at `phi`).
fn compress(
    backend: &mut dyn Backend,
    spec: &PrepareSpec,
    run: &mut Minimisations<'_>,
    progress: &mut dyn FnMut(&Progress),
) -> Result<(), EngineError> {
    let Start::Compress(c) = spec.start else { return Ok(()) };
    let start = spec.start_configuration()?;
    let volume: Real = start.shapes.iter().map(Shape::volume).sum();
    let mut phi = start.volume_fraction();
    let mut state = backend.export_state();
    state.configuration = start;
    backend.import_state(&at_rest(state))?;
    while phi < spec.phi && !run.interrupted() {
        // the last step lands on the final phi (at once past the time limit), and the final box is the
        // random start's to the bit
        let next = phi * (1.0 + c.phi_step);
        phi = if next >= spec.phi || run.past_time_limit() { spec.phi } else { next };
        rescale_at_rest(backend, (volume / phi).cbrt())?;
        run.compression_steps += 1;
        if phi < spec.phi {
            run.minimise(backend, &FireOptions { force_tolerance: c.step_tolerance, ..spec.fire }, progress)?;
        }
    }
    Ok(())
}

/// The packing the backend holds, minimised (in `fire_iterations`), as a point of a pressure search.
fn search_point(backend: &dyn Backend, fire: &FireOptions, fire_iterations: u64) -> SearchPoint {
    let o = backend.observe();
    let state = backend.export_state();
    let n = state.configuration.len();
    let rattlers = rattlers(&state).iter().filter(|r| **r).count();
    let network = contact_network(&state);
    let shapes = &state.configuration.shapes;
    let ratio_sum: Real = network.iter().map(|c| c.overlap / (0.5 * (shapes[c.i as usize].diameter + shapes[c.j as usize].diameter))).sum();
    SearchPoint {
        phi: state.configuration.volume_fraction(),
        pressure: o.pressure,
        carries_load: carries_load(o.pressure, state.law.k_n, fire.force_tolerance, rattlers, n),
        mean_overlap_ratio: if network.is_empty() { 0.0 } else { ratio_sum / network.len() as Real },
        fire_iterations,
    }
}

/// Which rods are rattlers: fewer contacts than their degrees of freedom plus one (6 for rods, 4 for spheres).
fn rattlers(state: &SystemState) -> Vec<bool> {
    let needed = |shape: &Shape| if shape.length > 0.0 { 6 } else { 4 };
    rods_with_fewer_contacts(state, needed)
}

/// Which rods of `state` touch fewer rods than `needed` says for their shape (at its last evaluation).
pub(crate) fn rods_with_fewer_contacts(state: &SystemState, needed: impl Fn(&Shape) -> usize) -> Vec<bool> {
    let n = state.configuration.len();
    let mut per_particle = vec![0usize; n];
    for c in state.contacts.iter().filter(|c| c.in_contact) {
        per_particle[c.i as usize] += 1;
        per_particle[c.j as usize] += 1;
    }
    (0..n).map(|i| per_particle[i] < needed(&state.configuration.shapes[i])).collect()
}

/// A state at rest, before a minimisation: velocities, contacts and image counts dropped.
fn at_rest(mut state: SystemState) -> SystemState {
    state.velocities.iter_mut().chain(state.angular_momenta.iter_mut()).for_each(|v| *v = Vec3::ZERO);
    state.y_images.iter_mut().for_each(|k| *k = 0);
    state.contacts.clear();
    state
}

/// Scale the centres and the box affinely to a cubic box of edge `edge`, at rest.
fn rescale_at_rest(backend: &mut dyn Backend, edge: Real) -> Result<(), EngineError> {
    let mut state = at_rest(backend.export_state());
    scale_to_cubic_box(&mut state, edge)?;
    backend.import_state(&state)
}

/// The minimisations of one preparation: their cost, the time limit over all of them, the throttled
/// progress reports (iterations counted over all of them) and the caller's interrupt.
struct Minimisations<'i> {
    interrupt: Option<&'i AtomicBool>,
    meter: Meter,
    started: Instant,
    throttle: Throttle,
    iterations_before: u64,
    max_seconds: Option<Real>,
    max_iterations: u64,
    compression_steps: usize,
}

impl<'i> Minimisations<'i> {
    fn new(fire: &FireOptions, interrupt: Option<&'i AtomicBool>) -> Self {
        Minimisations {
            interrupt,
            meter: Meter::default(),
            started: Instant::now(),
            throttle: Throttle::new(PROGRESS_SECONDS),
            iterations_before: 0,
            max_seconds: fire.max_seconds,
            max_iterations: fire.max_iterations,
            compression_steps: 0,
        }
    }

    fn interrupted(&self) -> bool {
        self.interrupt.is_some_and(|f| f.load(Ordering::Relaxed))
    }

    fn past_time_limit(&self) -> bool {
        self.max_seconds.is_some_and(|s| self.started.elapsed().as_secs_f64() >= s)
    }

    /// Report `p`, whose iterations count from `base` (the total: at most `max_iterations` more, those
    /// the minimisation under way may take, so a search's count never reads as past its limit).
    fn report(&self, base: u64, p: &FireProgress, progress: &mut dyn FnMut(&Progress)) {
        let seconds = self.started.elapsed().as_secs_f64();
        let iteration = base + p.iteration;
        progress(&Progress {
            protocol: "prepare",
            samples_done: iteration as usize,
            samples_total: (base + self.max_iterations) as usize,
            strain: 0.0,
            steps_per_second: if seconds > 0.0 { iteration as Real / seconds } else { 0.0 },
            minimisation: Some(FireProgress { iteration, ..*p }),
        })
    }

    /// One minimisation, within what is left of the time limit.
    fn minimise(
        &mut self,
        backend: &mut dyn Backend,
        fire: &FireOptions,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<FireReport, EngineError> {
        self.minimise_with(backend, fire, progress, None, None)
    }

    /// [`Minimisations::minimise`], kept in `keep` as it goes, or going on with `resume` (the backend then
    /// holds the state it was kept with). A backend that does not resume minimisations starts one afresh
    /// from that state, at rest (the same minimum is sought; not the same bits).
    fn minimise_with(
        &mut self,
        backend: &mut dyn Backend,
        fire: &FireOptions,
        progress: &mut dyn FnMut(&Progress),
        keep: Option<&mut dyn FireKeeping>,
        mut resume: Option<FireRun>,
    ) -> Result<FireReport, EngineError> {
        if resume.is_some() && !backend.resumes_minimisations() {
            let kept = resume.take().map_or(0, |r| r.report.iterations);
            self.iterations_before += kept;
            backend.import_state(&at_rest(backend.export_state()))?;
        }
        if self.interrupted() {
            // not even started (a compression stopped between its steps, short of the final phi)
            return Ok(FireReport { stop: Some(FireStopped::Interrupted), ..Default::default() });
        }
        let left = self.max_seconds.map(|s| (s - self.started.elapsed().as_secs_f64()).max(0.0));
        let o = FireOptions { max_seconds: left, ..*fire };
        let mut meter = std::mem::take(&mut self.meter);
        let mut throttle = std::mem::replace(&mut self.throttle, Throttle::new(PROGRESS_SECONDS));
        let base = self.iterations_before;
        let interrupt = self.interrupt;
        let report = meter.run(backend, |b| {
            let mut report_progress = |p: &FireProgress| {
                if throttle.due(Instant::now()) {
                    self.report(base, p, progress)
                }
            };
            let keep = keep.map(|k| k as &mut dyn FireKeeping);
            b.minimise_with(&o, FireHooks::new(&mut report_progress, interrupt).keeping(keep).resuming(resume))
        });
        self.meter = meter;
        let mut report = report?;
        self.throttle = throttle;
        self.iterations_before += report.iterations;
        if matches!(report.stop, Some(FireStopped::TimeLimit { .. })) {
            // name the limit of the whole preparation, not what was left of it (another stop, such as an
            // interrupt or a stall, is kept as it is)
            report.stop = Some(FireStopped::time_limit(&FireOptions { max_seconds: self.max_seconds, ..*fire }));
        }
        Ok(report)
    }
}

/// FIRE from the configuration the backend holds, and the packing it reaches: the random start's
/// minimisation and the last one of a compression.
fn minimise_packing(
    backend: &mut dyn Backend,
    fire: &FireOptions,
    mut run: Minimisations<'_>,
    progress: &mut dyn FnMut(&Progress),
) -> Result<PrepareResult, EngineError> {
    let report = run.minimise(backend, fire, progress)?;
    Ok(packing_result(backend, fire, run, report, progress))
}

/// The packing the backend holds after the minimisation `report` (the last of `run`), with the final
/// progress report.
fn packing_result(
    backend: &mut dyn Backend,
    fire: &FireOptions,
    run: Minimisations<'_>,
    report: FireReport,
    progress: &mut dyn FnMut(&Progress),
) -> PrepareResult {
    run.report(
        run.iterations_before,
        &FireProgress {
            iteration: 0,
            max_force: report.max_force,
            max_torque_over_half_length: report.max_torque_over_half_length,
            force_tolerance: fire.force_tolerance,
            energy: report.energy,
        },
        progress,
    );
    let o = backend.observe();
    let state = backend.export_state();
    let n = backend.particle_count();
    let rattler = rattlers(&state);
    let kept_contacts = state.contacts.iter().filter(|c| c.in_contact && !rattler[c.i as usize] && !rattler[c.j as usize]).count();
    let kept = rattler.iter().filter(|r| !**r).count();
    PrepareResult {
        energy: report.energy,
        energy_per_particle: report.energy / n as Real,
        pressure: o.pressure,
        contact_number: o.contact_number,
        end_contact_fraction: o.end_contact_fraction,
        end_contact_rod_fraction: o.end_contact_rod_fraction,
        forces: contact_forces(&state),
        rattlers: n - kept,
        contact_number_without_rattlers: if kept > 0 { 2.0 * kept_contacts as Real / kept as Real } else { 0.0 },
        jammed: carries_load(o.pressure, state.law.k_n, fire.force_tolerance, n - kept, n),
        fire_tolerance: fire.force_tolerance,
        compression_steps: run.compression_steps,
        pressure_search: None,
        cost: Cost { time_step: Real::NAN, ..run.meter.cost(backend) },
        indicators: ErrorIndicators {
            energy_balance_relative: Real::NAN,
            energy_budget: None,
            max_overlap_ratio: o.max_overlap_ratio,
            time_step_over_network_limit: Real::NAN,
            fire_residual: Some(report.max_force.max(report.max_torque_over_half_length)),
            momentum_per_particle: o.momentum.norm() / n as Real,
        },
        fire: report,
        state,
    }
}

/// Lets a report through when `every` seconds have passed since the last one let through (the first
/// always passes).
struct Throttle {
    every: Real,
    last: Option<Instant>,
}

impl Throttle {
    fn new(every: Real) -> Self {
        Throttle { every, last: None }
    }

    fn due(&mut self, now: Instant) -> bool {
        let due = self.last.is_none_or(|t| now.duration_since(t).as_secs_f64() >= self.every);
        if due {
            self.last = Some(now);
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn the_throttle_lets_the_first_report_through_then_one_per_interval() {
        let mut t = Throttle::new(1.0);
        let t0 = Instant::now();
        let at = |s: f64| t0 + Duration::from_secs_f64(s);
        let passed: Vec<bool> = [0.0, 0.5, 0.99, 1.0, 1.5, 2.2, 2.3].iter().map(|s| t.due(at(*s))).collect();
        assert_eq!(passed, [true, false, false, true, false, true, false]);
    }

    #[test]
    fn the_load_rule() {
        assert!(carries_load(1e-4, 1.0, 1e-10, 10, 100));
        assert!(!carries_load(1e-7, 1.0, 1e-10, 10, 100), "pressure under the floor");
        assert!(!carries_load(1e-4, 1.0, 1e-10, 50, 100), "half the rods rattlers");
        assert!(!carries_load(1e-4, 1e3, 1e-10, 10, 100), "the floor scales with k_n");
        assert!(!carries_load(1e-4, 1.0, 1e-5, 10, 100), "the floor follows a loose tolerance");
    }
}
