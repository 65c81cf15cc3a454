//! `rodpack bench modes`: every packing of the stores given, read here, measured by
//! `rodpack_bench::modes`, a row per packing and law.

use super::fmt_phi;
use anyhow::{anyhow, Result};
use clap::Args;
use rodpack_campaign::export::{job_state, jobs_at};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ModesArgs {
    /// Store folders (or job files); every packing in them is measured.
    #[arg(required = true)]
    stores: Vec<PathBuf>,
}

pub fn run(a: &ModesArgs) -> Result<()> {
    println!("bench modes: omega_max^2, gamma_max and the stability limit of each packing's contact network");
    println!(
        "{:<16} {:>5} {:>6} {:>6} {:>6} {:<16} {:>9} {:>9} {:>9} {:>9} {:>13} {:>16}",
        "packing", "alpha", "phi", "N", "z", "law", "omega^2", "gamma", "limit", "default", "limit/default", "steps/T(default)"
    );
    for path in &a.stores {
        let (store, ids) = jobs_at(path).map_err(|e| anyhow!(e))?;
        for id in ids {
            let state = match job_state(&store, &id) {
                Ok(state) => state,
                // said, not dropped: a state of another build's format among them
                Err(e) => {
                    println!("{id:<16} skipped: {e}");
                    continue;
                }
            };
            for r in rodpack_bench::modes::of_packing(&state).unwrap_or_default() {
                let limit = r.modes.stability_limit();
                println!(
                    "{id:<16} {:>5} {:>6} {:>6} {:>6.2} {:<16} {:>9.3} {:>9.3} {:>9.4} {:>9.4} {:>13.2} {:>16.1}",
                    r.alpha,
                    fmt_phi(r.phi),
                    r.n,
                    r.z,
                    r.law,
                    r.modes.stiffness,
                    r.modes.damping,
                    limit,
                    r.default,
                    limit / r.default,
                    r.modes.steps_per_period(r.default)
                );
            }
        }
    }
    Ok(())
}
