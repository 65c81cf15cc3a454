//! FIRE 2.0 (Guenole et al., Comput. Mater. Sci. 175, 109584, 2020): the scalar control shared by
//! every backend, and the options and report of a minimisation.
//!
//! The dynamics is semi-implicit Euler on translations (`u`, force `F`) and rotations (angular momentum
//! `L`, torque `tau`); the power is `P = sum F.u + tau.w`. Mixing is done separately for the translational
//! and the rotational parts (`u <- (1 - a) u + a |u| F/|F|`, the same for `L` with `tau`, norms over all
//! particles), so that the two kinds of coordinate need no common unit. On `P <= 0` the configuration is
//! moved back by half a step and the velocities are zeroed. Convergence: the largest force and the largest
//! torque over half length both fall under the tolerance.

use crate::state::SystemState;
use crate::vec3::Real;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FireOptions {
    /// Tolerance on `max |F_i|` and `max |tau_i| / (l_i/2)`, in `k_n d`.
    pub force_tolerance: Real,
    pub max_iterations: u64,
    /// Initial step, as a fraction of the step unit ([`crate::time_step::fire_stability_limit`]; the
    /// elastic law's stability limit at `rotational_inertia` 1); so are `dt_max` and `dt_min`.
    pub dt_start: Real,
    pub dt_max: Real,
    pub dt_min: Real,
    pub n_delay: u32,
    pub f_inc: Real,
    pub f_dec: Real,
    pub alpha_start: Real,
    pub f_alpha: Real,
    /// Give up after this many consecutive uphill steps.
    pub n_negative_max: u32,
    /// Record the energy every this many iterations in the report.
    pub trace_every: u64,
    /// Report progress every this many iterations to `Backend::minimise_with_progress`'s callback (`0`:
    /// never). It changes nothing in the minimisation.
    #[serde(default = "default_progress_every")]
    pub progress_every: u64,
    /// Neighbour-list skin during the minimisation (the results do not depend on it; a larger one means
    /// fewer rebuilds while rods turn fast). `None`: the larger of the backend's skin and 1 (see
    /// [`FireOptions::skin_for`]).
    pub skin: Option<Real>,
    /// Stop after this many wall seconds (`None`: no limit), checked every iteration (on a GPU, between
    /// submits). Benchmarks use it to report a case that does not converge in reasonable time; it changes
    /// nothing before it triggers.
    #[serde(default)]
    pub max_seconds: Option<Real>,
    /// FIRE's rotational inertia, as a multiple of the rods' own. Any positive value has the same minima
    /// (only the path to one changes); above 1 the rotations, light against the translations for long rods,
    /// are slowed and the step unit ([`crate::time_step::fire_stability_limit`]) grows with it.
    #[serde(default = "one")]
    pub rotational_inertia: Real,
    /// Stop as stalled after this many iterations in which neither the energy fell below its best by a
    /// relative [`STALL_ENERGY_DECREASE`] nor the residual below its best by a relative
    /// [`STALL_RESIDUAL_DECREASE`] (`0`: never): a minimisation caught in a cycle or on a plateau says so
    /// instead of running to `max_iterations` (issue 22; docs/model-notes.md). It changes nothing before
    /// it triggers.
    #[serde(default = "default_stall_iterations")]
    pub stall_iterations: u64,
    /// Relax with the current law's tangential springs and Coulomb cap, its dashpots off (they play no role
    /// at zero rate), the contact history carried along the path: at every iteration each spring advances by
    /// the relative tangential displacement of its contact points, FIRE's back-steps included (so a spring
    /// never keeps a displacement the rods undid), rotated and capped as in the dynamics; the springs of
    /// opened contacts are dropped, new contacts start at zero (the frictional `quasistatic`,
    /// docs/model-notes.md). `false` (and for a law without springs): the elastic law, springs untouched.
    /// Both backends: the GPU's springs advance over the step its device-side control keeps
    /// (`gpu/minimise.rs`).
    #[serde(default)]
    pub friction: bool,
}

/// The relative decrease of the best energy that counts as progress for [`FireOptions::stall_iterations`]
/// (well above round-off: a cycle's revisits differ from each other by a few ulps).
pub const STALL_ENERGY_DECREASE: Real = 1e-12;
/// The relative decrease of the best residual that counts as progress.
pub const STALL_RESIDUAL_DECREASE: Real = 1e-3;

/// FIRE's rotational inertia in the preparation of packings ([`FireOptions::preparation`]), as a multiple
/// of the rods' own: measured to converge fastest among 1, 3, 5, 10 and 20 (docs/benchmarks.md,
/// "Preparation"; docs/model-notes.md).
pub const PREPARATION_ROTATIONAL_INERTIA: Real = 5.0;

impl FireOptions {
    /// The settings of a preparation: the defaults with FIRE's rotational inertia at
    /// [`PREPARATION_ROTATIONAL_INERTIA`] (the other minimisations, the quasistatic protocol's, keep the
    /// rods' own inertia and so their results to the bit).
    pub fn preparation() -> Self {
        FireOptions { rotational_inertia: PREPARATION_ROTATIONAL_INERTIA, ..Default::default() }
    }

    /// The skin a minimisation lists pairs with, on a backend whose own skin is `backend_skin`.
    pub fn skin_for(&self, backend_skin: Real) -> Real {
        self.skin.unwrap_or(backend_skin.max(1.0))
    }

    /// Whether a minimisation that started at `started` has run past `max_seconds`.
    pub fn past_time_limit(&self, started: std::time::Instant) -> bool {
        self.max_seconds.is_some_and(|s| started.elapsed().as_secs_f64() >= s)
    }
}

impl Default for FireOptions {
    fn default() -> Self {
        FireOptions {
            force_tolerance: 1e-10,
            max_iterations: 1_000_000,
            dt_start: 0.1,
            dt_max: 0.5,
            dt_min: 1e-6,
            n_delay: 20,
            f_inc: 1.1,
            f_dec: 0.5,
            alpha_start: 0.25,
            f_alpha: 0.99,
            n_negative_max: 2000,
            trace_every: 100,
            progress_every: default_progress_every(),
            skin: None,
            max_seconds: None,
            rotational_inertia: 1.0,
            stall_iterations: default_stall_iterations(),
            friction: false,
        }
    }
}

fn one() -> Real {
    1.0
}

fn default_progress_every() -> u64 {
    1000
}

fn default_stall_iterations() -> u64 {
    20_000
}

/// What a running minimisation tells its caller, and hears from it.
pub struct FireHooks<'a> {
    /// Called every [`FireOptions::progress_every`] iterations (see [`crate::backend::Backend::minimise_with`]).
    pub progress: &'a mut dyn FnMut(&FireProgress),
    /// Once set (by a signal handler, say), the minimisation stops at its next iteration (on a device,
    /// after the submit in flight) and its report says [`FireStopped::Interrupted`].
    pub interrupt: Option<&'a AtomicBool>,
    /// Keeps the minimisation under way where it asks to, and where it is interrupted, so that it can be
    /// resumed ([`FireHooks::resume`]); only where the backend resumes minimisations
    /// ([`crate::backend::Backend::resumes_minimisations`]) and without friction: elsewhere it is never
    /// called.
    pub keep: Option<&'a mut dyn FireKeeping>,
    /// Go on with this minimisation instead of starting one: the backend holds the state it was kept with
    /// (imported, velocities included), and the run goes on from there to the same bits as one never
    /// stopped. With the options it was started with; those of the call matter only for the time limit
    /// and the progress reports. Refused where the backend does not resume minimisations, and with friction.
    pub resume: Option<FireRun>,
}

impl<'a> FireHooks<'a> {
    pub fn new(progress: &'a mut dyn FnMut(&FireProgress), interrupt: Option<&'a AtomicBool>) -> Self {
        FireHooks { progress, interrupt, keep: None, resume: None }
    }

    /// These hooks, keeping the minimisation in `keep`.
    pub fn keeping(self, keep: Option<&'a mut dyn FireKeeping>) -> Self {
        FireHooks { keep, ..self }
    }

    /// These hooks, going on with `run` (see [`FireHooks::resume`]).
    pub fn resuming(self, resume: Option<FireRun>) -> Self {
        FireHooks { resume, ..self }
    }

    /// Whether the caller asked the minimisation to stop.
    pub fn interrupted(&self) -> bool {
        self.interrupt.is_some_and(|f| f.load(Ordering::Relaxed))
    }
}

/// Where a minimisation is kept from ([`FireHooks::keep`]): a campaign's job file, say.
pub trait FireKeeping {
    /// Whether to keep the minimisation now: asked every [`FireOptions::progress_every`] iterations.
    fn due(&mut self) -> bool;
    /// Keep it: the backend's state at this iteration (velocities included; its own skin, not FIRE's) and
    /// the run. Called where [`FireKeeping::due`] said so, and once more where the minimisation is
    /// interrupted.
    fn keep(&mut self, state: SystemState, run: FireRun);
}

/// A minimisation under way, as it is kept: FIRE's control, its stall watch, and the report so far (its
/// `iterations` the iteration it stands at). With the backend's state at that iteration, it is all a
/// minimisation needs to go on ([`FireHooks::resume`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FireRun {
    pub control: FireControl,
    pub stall: StallWatch,
    pub report: FireReport,
}

/// The test of [`FireOptions::stall_iterations`]: the best energy and residual, and the iteration of the
/// last progress on either. The device runs the same rule (`shaders/minimise.wgsl`, `fire_check`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StallWatch {
    best_energy: Real,
    best_residual: Real,
    last_progress: u64,
    window: u64,
}

impl StallWatch {
    pub fn new(o: &FireOptions) -> Self {
        StallWatch { best_energy: Real::INFINITY, best_residual: Real::INFINITY, last_progress: 0, window: o.stall_iterations }
    }

    /// Take the energy and the residual (`max(max |F|, max |tau|/(l/2))`) at `iteration`; whether the
    /// minimisation has made no progress in the last `stall_iterations`.
    pub fn stalled(&mut self, iteration: u64, energy: Real, residual: Real) -> bool {
        let energy_fell = energy < self.best_energy - STALL_ENERGY_DECREASE * self.best_energy.abs();
        let residual_fell = residual < self.best_residual * (1.0 - STALL_RESIDUAL_DECREASE);
        if energy_fell || residual_fell || self.best_energy == Real::INFINITY {
            self.last_progress = iteration;
        }
        if energy_fell || self.best_energy == Real::INFINITY {
            self.best_energy = energy;
        }
        if residual_fell || self.best_residual == Real::INFINITY {
            self.best_residual = residual;
        }
        self.window > 0 && iteration - self.last_progress >= self.window
    }

    /// The stall at `iteration` with this energy and residual (its [`Display`](std::fmt::Display) is the
    /// diagnosis).
    pub fn stall(&self, iteration: u64, energy: Real, residual: Real, uphill_steps: u64) -> FireStall {
        FireStall {
            window: self.window,
            iteration,
            energy,
            residual,
            best_energy: self.best_energy,
            best_residual: self.best_residual,
            uphill_steps,
        }
    }
}

/// A stall ([`FireOptions::stall_iterations`]), as both backends find it: its window, the iteration it was
/// found at, the energy and residual then and their best, and the uphill steps in all. Its `Display` is the
/// diagnosis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FireStall {
    pub window: u64,
    pub iteration: u64,
    pub energy: Real,
    pub residual: Real,
    pub best_energy: Real,
    pub best_residual: Real,
    pub uphill_steps: u64,
}

impl std::fmt::Display for FireStall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let FireStall { window, iteration, energy, residual, best_energy, best_residual, uphill_steps } = *self;
        write!(
            f,
            "stalled: in the last {window} iterations (to {iteration}) neither the energy fell below its best {best_energy:.9e} nor the \
             residual below its best {best_residual:.3e} (now {energy:.9e} and {residual:.3e}; {uphill_steps} uphill steps in all): \
             a cycle or a plateau, not a minimum"
        )
    }
}

/// Where a minimisation stands, reported while it runs (every `FireOptions::progress_every` iterations).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FireProgress {
    pub iteration: u64,
    /// `max |F_i|` and `max |tau_i| / (l_i/2)`, against `force_tolerance`.
    pub max_force: Real,
    pub max_torque_over_half_length: Real,
    pub force_tolerance: Real,
    /// Elastic energy `sum 1/2 k_n delta^2`.
    pub energy: Real,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FireReport {
    pub converged: bool,
    pub iterations: u64,
    /// Elastic energy at the end, `sum 1/2 k_n delta^2`.
    pub energy: Real,
    pub max_force: Real,
    pub max_torque_over_half_length: Real,
    /// `(iteration, energy)` every `trace_every` iterations, and at the end.
    pub energy_trace: Vec<(u64, Real)>,
    /// Iterations with `P <= 0` (each moves back half a step and zeroes the velocities).
    pub uphill_steps: u64,
    /// The step at the end, as a fraction of the elastic stability limit.
    pub final_dt: Real,
    /// Why it stopped when it did not converge (`None` when it converged).
    #[serde(default)]
    pub stop: Option<FireStopped>,
}

impl FireReport {
    /// End the energy trace with the final energy, unless it ends there already.
    pub fn finish_trace(&mut self) {
        if self.energy_trace.last().map(|e| e.0) != Some(self.iterations) {
            self.energy_trace.push((self.iterations, self.energy));
        }
    }

    /// It stopped on a stall ([`FireOptions::stall_iterations`]).
    pub fn stalled(&self) -> Option<&FireStall> {
        match &self.stop {
            Some(FireStopped::Stalled(s)) => Some(s),
            _ => None,
        }
    }

    /// It stopped because its caller asked ([`FireHooks::interrupt`]): not a result.
    pub fn interrupted(&self) -> bool {
        self.stop == Some(FireStopped::Interrupted)
    }

    /// Why it stopped, in words (`None` when it converged).
    pub fn stop_reason(&self) -> Option<String> {
        self.stop.as_ref().map(FireStopped::reason)
    }
}

/// Why a minimisation stopped without converging, with what the stop is about. Its `Display` is the
/// report's reason in words, as logs and diagnoses give it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FireStopped {
    /// It ran [`FireOptions::max_iterations`] (this many).
    MaxIterations { iterations: u64 },
    /// A force or a torque is not finite.
    NonFiniteForce,
    /// More than [`FireOptions::n_negative_max`] (this many) consecutive uphill steps.
    TooManyUphillSteps { limit: u32 },
    /// It ran past [`FireOptions::max_seconds`] (this many).
    TimeLimit { seconds: Real },
    /// No progress for [`FireOptions::stall_iterations`]: see [`StallWatch`].
    Stalled(FireStall),
    /// The caller asked it to stop ([`FireHooks::interrupt`]).
    Interrupted,
}

impl FireStopped {
    /// The stop at [`FireOptions::max_iterations`] of `o`.
    pub fn max_iterations(o: &FireOptions) -> Self {
        FireStopped::MaxIterations { iterations: o.max_iterations }
    }

    /// The stop past [`FireOptions::n_negative_max`] of `o`.
    pub fn too_many_uphill_steps(o: &FireOptions) -> Self {
        FireStopped::TooManyUphillSteps { limit: o.n_negative_max }
    }

    /// The stop at the time limit of `o` ([`FireOptions::max_seconds`]; infinite when it has none).
    pub fn time_limit(o: &FireOptions) -> Self {
        FireStopped::TimeLimit { seconds: o.max_seconds.unwrap_or(Real::INFINITY) }
    }

    /// The reason in words (its `Display`).
    pub fn reason(&self) -> String {
        self.to_string()
    }
}

impl std::fmt::Display for FireStopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FireStopped::MaxIterations { iterations } => write!(f, "reached {iterations} iterations"),
            FireStopped::NonFiniteForce => f.write_str("non-finite force"),
            FireStopped::TooManyUphillSteps { limit } => write!(f, "more than {limit} consecutive uphill steps"),
            FireStopped::TimeLimit { seconds } => write!(f, "reached the time limit of {seconds} s"),
            FireStopped::Stalled(stall) => stall.fmt(f),
            FireStopped::Interrupted => f.write_str(INTERRUPTED),
        }
    }
}

/// The reason in words of an interrupted minimisation.
pub const INTERRUPTED: &str = "interrupted";

/// What the control asks the backend to do before the next Euler step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FireAction {
    /// Continue; mix with this `alpha`.
    Continue { alpha: Real },
    /// Move back by `-0.5 dt v` (with the new `dt`), zero the velocities, then continue.
    Backtrack,
    /// Too many uphill steps: stop.
    Stop,
}

/// The scalar state of FIRE 2.0. `dt` is in absolute time units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FireControl {
    pub dt: Real,
    pub alpha: Real,
    dt_max: Real,
    dt_min: Real,
    n_positive: u32,
    n_negative: u32,
    iteration: u64,
    o: FireOptions,
}

impl FireControl {
    /// `dt_unit` is the elastic law's stability limit; the options' steps are fractions of it.
    pub fn new(o: &FireOptions, dt_unit: Real) -> Self {
        FireControl {
            dt: o.dt_start * dt_unit,
            alpha: o.alpha_start,
            dt_max: o.dt_max * dt_unit,
            dt_min: o.dt_min * dt_unit,
            n_positive: 0,
            n_negative: 0,
            iteration: 0,
            o: *o,
        }
    }

    /// Update the control from the power `P` of the current velocities.
    pub fn on_power(&mut self, power: Real) -> FireAction {
        let i = self.iteration;
        self.iteration += 1;
        if power > 0.0 {
            self.n_positive += 1;
            self.n_negative = 0;
            if self.n_positive > self.o.n_delay {
                self.dt = (self.dt * self.o.f_inc).min(self.dt_max);
                self.alpha *= self.o.f_alpha;
            }
            FireAction::Continue { alpha: self.alpha }
        } else {
            self.n_positive = 0;
            self.n_negative += 1;
            if self.n_negative > self.o.n_negative_max {
                return FireAction::Stop;
            }
            // initial delay: no step decrease during the first n_delay iterations; after it the mixing is
            // reset even where the step is at dt_min (FIRE 2.0, Algorithm 2)
            if i >= self.o.n_delay as u64 {
                if self.dt * self.o.f_dec >= self.dt_min {
                    self.dt *= self.o.f_dec;
                }
                self.alpha = self.o.alpha_start;
            }
            FireAction::Backtrack
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn watch(window: u64) -> StallWatch {
        StallWatch::new(&FireOptions { stall_iterations: window, ..Default::default() })
    }

    #[test]
    fn a_two_state_cycle_stalls_after_the_window() {
        let mut w = watch(100);
        // the cycle of issue 22: two states alternating, neither improving on the other
        let states = [(5.306085103585, 1.702e-2), (5.306797904904, 7.383e-3)];
        let stalled_at = (0..1000u64).find(|&i| {
            let (e, r) = states[(i % 2) as usize];
            w.stalled(i, e, r)
        });
        assert_eq!(stalled_at, Some(101), "the last progress is the second state's residual at iteration 1");
    }

    #[test]
    fn a_steady_descent_never_stalls_and_a_window_of_zero_never_does() {
        let mut w = watch(10);
        assert!((0..10_000u64).all(|i| !w.stalled(i, 1.0 + 1.0 / (1.0 + i as Real), 1.0)));
        let mut w = watch(10);
        assert!((0..10_000u64).all(|i| !w.stalled(i, 1.0, 1e-3 * (0.99 as Real).powi(i as i32))));
        let mut never = watch(0);
        assert!((0..10_000u64).all(|i| !never.stalled(i, 1.0, 1.0)));
    }

    /// The stops read in words as they did when they were strings (logs and stored diagnoses keep them).
    #[test]
    fn a_stop_reads_as_its_reason_did() {
        let o = FireOptions { max_iterations: 500, n_negative_max: 30, max_seconds: Some(2.5), ..Default::default() };
        let reasons: Vec<String> = [
            FireStopped::max_iterations(&o),
            FireStopped::NonFiniteForce,
            FireStopped::too_many_uphill_steps(&o),
            FireStopped::time_limit(&o),
            FireStopped::time_limit(&FireOptions::default()),
            FireStopped::Interrupted,
        ]
        .iter()
        .map(FireStopped::reason)
        .collect();
        assert_eq!(
            reasons,
            [
                "reached 500 iterations",
                "non-finite force",
                "more than 30 consecutive uphill steps",
                "reached the time limit of 2.5 s",
                "reached the time limit of inf s",
                "interrupted",
            ]
        );
        let mut w = watch(2);
        let stalled = (0..10u64).find(|&i| w.stalled(i, 5.25, 1.5e-2)).unwrap();
        let stop = FireStopped::Stalled(w.stall(stalled, 5.25, 1.5e-2, 7));
        assert_eq!(
            stop.to_string(),
            "stalled: in the last 2 iterations (to 2) neither the energy fell below its best 5.250000000e0 nor the residual below its \
             best 1.500e-2 (now 5.250000000e0 and 1.500e-2; 7 uphill steps in all): a cycle or a plateau, not a minimum"
        );
    }

    /// A report's stop round-trips through JSON, and a report without the field reads as stopped for no
    /// reason (converged).
    #[test]
    fn a_report_with_its_stop_serialises_and_reads_back() {
        let stall =
            FireStall { window: 3, iteration: 9, energy: 1.0, residual: 2.0, best_energy: 0.5, best_residual: 1.5, uphill_steps: 4 };
        for stop in [None, Some(FireStopped::Stalled(stall)), Some(FireStopped::TimeLimit { seconds: 1.0 }), Some(FireStopped::Interrupted)]
        {
            let r = FireReport { iterations: 9, stop, ..Default::default() };
            assert_eq!(serde_json::from_str::<FireReport>(&serde_json::to_string(&r).unwrap()).unwrap(), r);
        }
        let old = r#"{"converged":true,"iterations":3,"energy":0.0,"max_force":0.0,"max_torque_over_half_length":0.0,
            "energy_trace":[],"uphill_steps":0,"final_dt":0.1}"#;
        assert_eq!(serde_json::from_str::<FireReport>(old).unwrap().stop, None);
    }

    #[test]
    fn changes_below_the_thresholds_are_no_progress() {
        let mut w = watch(50);
        let stalled = (0..1000u64).find(|&i| w.stalled(i, 2.0 * (1.0 - 1e-14 * i as Real), 1e-2 * (1.0 - 1e-6 * i as Real)));
        assert_eq!(stalled, Some(50));
    }
}
