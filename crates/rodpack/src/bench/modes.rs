//! `rodpack bench modes`: the stiffest modes of the packings in a store (`network_modes`) and where they put
//! the stability limit against the default step, for the standard law and a dashpot-dominated one: what
//! docs/model-notes.md ("Time step") reads off the workstation study's packings.

use super::fmt_phi;
use anyhow::{anyhow, Result};
use clap::Args;
use rodpack_campaign::export::{job_state, jobs_at};
use rodpack_engine::drive::Drive;
use rodpack_engine::network_modes::network_modes_of_state;
use rodpack_engine::prelude::*;
use rodpack_engine::time_step::default_time_step;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ModesArgs {
    /// Store folders (or job files); every packing in them is measured.
    #[arg(required = true)]
    stores: Vec<PathBuf>,
}

pub fn run(a: &ModesArgs) -> Result<()> {
    let laws = [
        ("standard, mu 10", ContactParameters::standard(10.0)),
        ("viscous, c_t 2", ContactParameters { c_t: 2.0, mu: 0.0, ..ContactParameters::standard(0.0) }),
    ];
    println!("bench modes: omega_max^2, gamma_max and the stability limit of each packing's contact network");
    println!(
        "{:<16} {:>5} {:>6} {:>6} {:>6} {:<16} {:>9} {:>9} {:>9} {:>9} {:>13} {:>16}",
        "packing", "alpha", "phi", "N", "z", "law", "omega^2", "gamma", "limit", "default", "limit/default", "steps/T(default)"
    );
    for path in &a.stores {
        let (store, ids) = jobs_at(path).map_err(|e| anyhow!(e))?;
        for id in ids {
            // a packing's state: relaxed at rest, unstrained (shear jobs keep strained final states)
            let Ok(state) = job_state(&store, &id) else { continue };
            let c = &state.configuration;
            if state.drive != Drive::Rest || c.bx.strain != 0.0 || state.step != 0 {
                continue;
            }
            let alpha = c.shapes[0].length / c.shapes[0].diameter;
            for (name, law) in &laws {
                let modes = network_modes_of_state(&state, law);
                let default = default_time_step(law, &c.shapes);
                println!(
                    "{id:<16} {alpha:>5} {:>6} {:>6} {:>6.2} {name:<16} {:>9.3} {:>9.3} {:>9.4} {:>9.4} {:>13.2} {:>16.1}",
                    fmt_phi(c.volume_fraction()),
                    c.len(),
                    2.0 * modes.contacts as f64 / c.len() as f64,
                    modes.stiffness,
                    modes.damping,
                    modes.stability_limit(),
                    default,
                    modes.stability_limit() / default,
                    modes.steps_per_period(default)
                );
            }
        }
    }
    Ok(())
}
