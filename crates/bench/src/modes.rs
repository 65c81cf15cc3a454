//! `rodpack bench modes`: the stiffest modes of a packing's contact network (`network_modes`) and where
//! they put the stability limit against the default step, for the standard law and a dashpot-dominated
//! one: what docs/model-notes.md ("Time step") reads off the workstation study's packings. The packings
//! come from stores, which the caller reads (`rodpack-campaign`).

use rodpack_engine::drive::Drive;
use rodpack_engine::network_modes::{network_modes_of_state, NetworkModes};
use rodpack_engine::prelude::*;
use rodpack_engine::time_step::default_time_step;

/// The laws every packing is measured under, with their names in the table.
pub fn laws() -> [(&'static str, ContactParameters); 2] {
    [
        ("standard, mu 10", ContactParameters::standard(10.0)),
        ("viscous, c_t 2", ContactParameters { c_t: 2.0, mu: 0.0, ..ContactParameters::standard(0.0) }),
    ]
}

/// A packing and its network's modes under one law.
#[derive(Clone, Debug, PartialEq)]
pub struct ModesRow {
    pub alpha: f64,
    pub phi: f64,
    pub n: usize,
    /// Contacts per rod.
    pub z: f64,
    pub law: &'static str,
    pub modes: NetworkModes,
    /// The law's default step on the packing's shapes.
    pub default: f64,
}

/// The rows of `state` under each of [`laws`], if it is a packing's state: relaxed at rest and unstrained
/// (shear jobs keep strained final states); `None` otherwise.
pub fn of_packing(state: &SystemState) -> Option<Vec<ModesRow>> {
    let c = &state.configuration;
    if state.drive != Drive::Rest || c.bx.strain != 0.0 || state.step != 0 {
        return None;
    }
    let alpha = c.shapes[0].length / c.shapes[0].diameter;
    let rows = laws().map(|(name, law)| {
        let modes = network_modes_of_state(state, &law);
        ModesRow {
            alpha,
            phi: c.volume_fraction(),
            n: c.len(),
            z: 2.0 * modes.contacts as f64 / c.len() as f64,
            law: name,
            modes,
            default: default_time_step(&law, &c.shapes),
        }
    });
    Some(rows.to_vec())
}
