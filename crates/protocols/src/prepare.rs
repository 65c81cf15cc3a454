//! prepare: a random packing relaxed by FIRE with the elastic law.

use crate::record::{Cost, ErrorIndicators, Meter, Progress};
use rodpack_engine::backend::Backend;
use rodpack_engine::error::EngineError;
use rodpack_engine::fire::{FireOptions, FireProgress, FireReport};
use rodpack_engine::neighbour::DEFAULT_SKIN;
use rodpack_engine::packing::random_configuration;
use rodpack_engine::state::{Configuration, SystemState};
use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// `(N, alpha, phi, seed)` and the minimiser's settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrepareSpec {
    pub n: usize,
    pub alpha: Real,
    pub phi: Real,
    pub seed: u64,
    pub skin: Real,
    pub fire: FireOptions,
}

impl PrepareSpec {
    pub fn new(n: usize, alpha: Real, phi: Real, seed: u64) -> Self {
        PrepareSpec { n, alpha, phi, seed, skin: DEFAULT_SKIN, fire: FireOptions::default() }
    }

    /// The random starting configuration (refused when the box would be under three rod lengths, with the
    /// number of rods that would fit).
    pub fn initial_configuration(&self) -> Result<Configuration, EngineError> {
        random_configuration(self.n, self.alpha, self.phi, self.seed, self.skin)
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
    /// Fraction of the rods with at least one end contact (the paper's `f`).
    pub end_contact_rod_fraction: Real,
    /// Rods with fewer contacts than their degrees of freedom plus one (6 for rods, 4 for spheres).
    pub rattlers: usize,
    /// Contact number without the rattlers and their contacts.
    pub contact_number_without_rattlers: Real,
    /// The packing carries load ([`carries_load`]).
    pub jammed: bool,
    pub fire: FireReport,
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

impl PrepareResult {
    /// Why the packing counts as below jamming (`None` when jammed), for the shear jobs that skip it.
    pub fn below_jamming(&self) -> Option<String> {
        below_jamming(self.pressure, self.state.law.k_n, self.fire_tolerance, self.rattlers, self.state.configuration.len())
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

/// Relax the configuration the backend holds (it should have been built from
/// [`PrepareSpec::initial_configuration`]).
pub fn prepare(backend: &mut dyn Backend, fire: &FireOptions) -> PrepareResult {
    prepare_with_progress(backend, fire, &mut |_| {})
}

/// [`prepare`], reporting where FIRE stands (iteration, largest force and torque against the tolerance,
/// energy) in `Progress::minimisation`: the first report, then at most one every [`PROGRESS_SECONDS`]
/// (FIRE reports every `fire.progress_every` iterations), and the final state.
pub fn prepare_with_progress(backend: &mut dyn Backend, fire: &FireOptions, progress: &mut dyn FnMut(&Progress)) -> PrepareResult {
    let mut meter = Meter::default();
    let started = Instant::now();
    let mut throttle = Throttle::new(PROGRESS_SECONDS);
    let mut report_progress = |p: &FireProgress| {
        let seconds = started.elapsed().as_secs_f64();
        progress(&Progress {
            protocol: "prepare",
            samples_done: p.iteration as usize,
            samples_total: fire.max_iterations as usize,
            strain: 0.0,
            steps_per_second: if seconds > 0.0 { p.iteration as Real / seconds } else { 0.0 },
            minimisation: Some(*p),
        })
    };
    let report = meter.run(backend, |b| {
        b.minimise_with_progress(fire, &mut |p| {
            if throttle.due(Instant::now()) {
                report_progress(p)
            }
        })
    });
    report_progress(&FireProgress {
        iteration: report.iterations,
        max_force: report.max_force,
        max_torque_over_half_length: report.max_torque_over_half_length,
        force_tolerance: fire.force_tolerance,
        energy: report.energy,
    });
    let o = backend.observe();
    let state = backend.export_state();
    let n = backend.particle_count();
    let mut per_particle = vec![0usize; n];
    for c in state.contacts.iter().filter(|c| c.in_contact) {
        per_particle[c.i as usize] += 1;
        per_particle[c.j as usize] += 1;
    }
    let needed = |i: usize| if state.configuration.shapes[i].length > 0.0 { 6 } else { 4 };
    let rattler: Vec<bool> = (0..n).map(|i| per_particle[i] < needed(i)).collect();
    let kept_contacts = state.contacts.iter().filter(|c| c.in_contact && !rattler[c.i as usize] && !rattler[c.j as usize]).count();
    let kept = rattler.iter().filter(|r| !**r).count();
    PrepareResult {
        energy: report.energy,
        energy_per_particle: report.energy / n as Real,
        pressure: o.pressure,
        contact_number: o.contact_number,
        end_contact_fraction: o.end_contact_fraction,
        end_contact_rod_fraction: o.end_contact_rod_fraction,
        rattlers: n - kept,
        contact_number_without_rattlers: if kept > 0 { 2.0 * kept_contacts as Real / kept as Real } else { 0.0 },
        jammed: carries_load(o.pressure, state.law.k_n, fire.force_tolerance, n - kept, n),
        fire_tolerance: fire.force_tolerance,
        cost: Cost { time_step: Real::NAN, ..meter.cost(backend) },
        indicators: ErrorIndicators {
            energy_balance_relative: Real::NAN,
            max_overlap_ratio: o.max_overlap_ratio,
            time_step_over_limit: Real::NAN,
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
