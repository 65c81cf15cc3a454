//! `rodpack bench modulus`: the frictionless shear modulus `g_0` of every frictionless packing of the
//! stores given, by linear response (`rodpack_protocols::linear_response`: no strain step, no FIRE
//! tolerance in the way), a row per packing beside its pressure and `z`.

use super::fmt_phi;
use anyhow::{anyhow, Result};
use clap::Args;
use rodpack_campaign::export::{job_state, jobs_at};
use rodpack_engine::backend::Backend;
use rodpack_engine::boundary::BoxRule;
use rodpack_engine::cpu::{CpuBackend, CpuOptions};
use rodpack_engine::numerics::NumericsOptions;
use rodpack_protocols::linear_response::{linear_response_modulus, LinearResponseOptions};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ModulusArgs {
    /// Store folders (or job files); every frictionless packing in them is measured.
    #[arg(required = true)]
    stores: Vec<PathBuf>,
    /// Only these job ids (or unique beginnings of them).
    #[arg(long, value_delimiter = ',')]
    jobs: Vec<String>,
    /// The finite-difference step (coordinates and shear strain); well below the packing's overlaps.
    #[arg(long, default_value_t = LinearResponseOptions::default().step)]
    step: f64,
    /// Conjugate gradients stop at this residual relative to the affine forces.
    #[arg(long, default_value_t = LinearResponseOptions::default().relative_residual)]
    residual: f64,
    #[arg(long, default_value_t = 1)]
    threads: usize,
}

pub fn run(a: &ModulusArgs) -> Result<()> {
    println!("bench modulus: the frictionless g_0 of each packing by linear response (g_affine less the non-affine relaxation)");
    println!(
        "{:<16} {:>5} {:>7} {:>6} {:>10} {:>6} {:>10} {:>11} {:>11} {:>6} {:>9} {:>7}",
        "packing", "alpha", "phi", "N", "pressure", "z", "delta/d", "g_affine", "g_0", "CG", "residual", "seconds"
    );
    let options = LinearResponseOptions { step: a.step, relative_residual: a.residual, ..Default::default() };
    for path in &a.stores {
        let (store, mut ids) = jobs_at(path).map_err(|e| anyhow!(e))?;
        if !a.jobs.is_empty() {
            ids = rodpack_campaign::ids::resolve(&a.jobs, ids.iter().map(String::as_str)).map_err(|why| anyhow!("--jobs {why}"))?;
        }
        for id in ids {
            let results = store.read_results(&id);
            // a packing (its own results), frictionless (no springs to hold it: a frictional packing is
            // not at balance under the elastic law)
            if !results.contains_key("phi_reached") {
                continue;
            }
            let state = match job_state(&store, &id) {
                Ok(state) => state,
                // said, not dropped: a state of another build's format among them
                Err(e) => {
                    println!("{id:<16} skipped: {e}");
                    continue;
                }
            };
            if state.has_springs {
                println!("{id:<16} skipped: jammed with friction, not at balance without its springs");
                continue;
            }
            // the box was checked by the rule the packing was made under; the least strict one here (the
            // minimum-image bound stays)
            let numerics = NumericsOptions { box_rule: BoxRule::SmallRods, ..Default::default() };
            let mut b = CpuBackend::from_state(&state, CpuOptions { threads: a.threads, numerics, ..Default::default() })?;
            let o = b.observe();
            let started = std::time::Instant::now();
            let r = linear_response_modulus(&mut b, &options)?;
            let c = &state.configuration;
            // the small rods' l/d, as the campaigns give it
            let small = c.shapes.iter().min_by(|a, b| a.diameter.total_cmp(&b.diameter)).expect("a packing has rods");
            let alpha = small.length / small.diameter;
            println!(
                "{id:<16} {:>5} {:>7} {:>6} {:>10.4e} {:>6.3} {:>10.3e} {:>11.5e} {:>11.5e} {:>6} {:>9.1e} {:>7.1}{}",
                format!("{alpha:.0}"),
                fmt_phi(c.volume_fraction()),
                c.len(),
                o.pressure,
                o.contact_number,
                o.max_overlap_ratio,
                r.affine_modulus,
                r.modulus,
                r.iterations,
                r.relative_residual,
                started.elapsed().as_secs_f64(),
                if r.converged { "" } else { "  (not converged)" }
            );
        }
    }
    Ok(())
}
