//! prepare: a random packing relaxed by FIRE with the elastic law.

use crate::record::{Cost, ErrorIndicators, Meter};
use rodpack_engine::backend::Backend;
use rodpack_engine::error::EngineError;
use rodpack_engine::fire::{FireOptions, FireReport};
use rodpack_engine::neighbour::DEFAULT_SKIN;
use rodpack_engine::packing::random_configuration;
use rodpack_engine::state::{Configuration, SystemState};
use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};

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

/// Energy per rod below which a relaxed packing counts as unjammed.
pub const UNJAMMED_ENERGY_PER_PARTICLE: Real = 1e-20;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrepareResult {
    /// The packing at rest (positions, axes, shapes, box), with the elastic law.
    pub state: SystemState,
    pub energy: Real,
    pub energy_per_particle: Real,
    pub pressure: Real,
    pub contact_number: Real,
    pub end_contact_fraction: Real,
    /// Rods with fewer contacts than their degrees of freedom plus one (6 for rods, 4 for spheres).
    pub rattlers: usize,
    /// Contact number without the rattlers and their contacts.
    pub contact_number_without_rattlers: Real,
    /// `false` when the energy per rod is below [`UNJAMMED_ENERGY_PER_PARTICLE`] (below jamming).
    pub jammed: bool,
    pub fire: FireReport,
    pub cost: Cost,
    pub indicators: ErrorIndicators,
}

/// Relax the configuration the backend holds (it should have been built from
/// [`PrepareSpec::initial_configuration`]).
pub fn prepare(backend: &mut dyn Backend, fire: &FireOptions) -> PrepareResult {
    let mut meter = Meter::default();
    let report = meter.run(backend, |b| b.minimise(fire));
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
    let energy_per_particle = report.energy / n as Real;
    PrepareResult {
        energy: report.energy,
        energy_per_particle,
        pressure: o.pressure,
        contact_number: o.contact_number,
        end_contact_fraction: o.end_contact_fraction,
        rattlers: n - kept,
        contact_number_without_rattlers: if kept > 0 { 2.0 * kept_contacts as Real / kept as Real } else { 0.0 },
        jammed: energy_per_particle >= UNJAMMED_ENERGY_PER_PARTICLE,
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
