//! `rodpack bench neighbour`: the CPU neighbour-list build against N, dilute and dense.

use super::other_load::{fmt_other_load, OtherLoad};
use super::{fmt_phi, median};
use crate::machine::print_machine;
use anyhow::{bail, Context, Result};
use clap::Args;
use rodpack_engine::packing::largest_accepted_phi;
use rodpack_engine::prelude::*;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct NeighbourArgs {
    /// Aspect ratios.
    #[arg(long, value_delimiter = ',', default_value = "10,40")]
    alpha: Vec<f64>,
    /// Numbers of rods.
    #[arg(long, value_delimiter = ',', default_value = "500,1000,2000,4000,8000,16000")]
    n: Vec<usize>,
    /// Dense volume fraction for each alpha, in the same order (default: 0.3 for alpha 10, 0.1 for alpha 40).
    #[arg(long, value_delimiter = ',')]
    dense_phi: Vec<f64>,
    /// Worker threads (0: rayon's default, all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Timed builds per case; the median is reported.
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn default_dense_phi(alpha: f64) -> Option<f64> {
    if alpha == 10.0 {
        Some(0.3)
    } else if alpha == 40.0 {
        Some(0.1)
    } else {
        None
    }
}

pub fn run(a: &NeighbourArgs) -> Result<()> {
    if a.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    if !a.dense_phi.is_empty() && a.dense_phi.len() != a.alpha.len() {
        bail!("--dense-phi has {} values for {} values of --alpha", a.dense_phi.len(), a.alpha.len());
    }
    // the engine's default, in every benchmark
    let skin = DEFAULT_SKIN;
    print_machine();
    let threads = if a.threads == 0 { rayon::current_num_threads() } else { a.threads };
    println!("bench neighbour: CPU backend, {threads} thread(s), skin {skin}, seed {}, median of {} builds", a.seed, a.repeats);
    println!("dilute phi: the largest phi (2 significant digits) at which N = 500 satisfies the box rule (edge >= 3 rod lengths)");
    println!();
    println!("{:>6} {:>8} {:>7} {:>9} {:>11} {:>13} {:>14}", "alpha", "phi", "N", "edge", "median_ms", "us/particle", "pairs/particle");
    let load = OtherLoad::start();
    for (k, &alpha) in a.alpha.iter().enumerate() {
        let dilute = largest_accepted_phi(500, alpha, a.seed, skin)?;
        let dense = match a.dense_phi.get(k).copied().or_else(|| default_dense_phi(alpha)) {
            Some(p) => p,
            None => bail!("no default dense volume fraction for alpha = {alpha}; give --dense-phi"),
        };
        for phi in [dilute, dense] {
            let phi_s = fmt_phi(phi);
            for &n in &a.n {
                let configuration = match random_configuration(n, alpha, phi, a.seed, skin) {
                    Ok(c) => c,
                    Err(e) => {
                        println!("{alpha:>6} {phi_s:>8} {n:>7}   refused: {e}");
                        continue;
                    }
                };
                let edge = configuration.bx.lengths.x;
                let options = CpuOptions { threads: a.threads, skin, ..Default::default() };
                let mut backend = CpuBackend::new(configuration, ContactParameters::elastic(), options)
                    .with_context(|| format!("alpha {alpha}, phi {phi}, N {n}"))?;
                let mut times = Vec::with_capacity(a.repeats);
                for _ in 0..a.repeats {
                    let t0 = Instant::now();
                    backend.rebuild_neighbour_list();
                    times.push(t0.elapsed().as_secs_f64());
                }
                let ms = median(times) * 1e3;
                let pairs = backend.neighbour_list().pair_count() as f64 / n as f64;
                println!("{alpha:>6} {phi_s:>8} {n:>7} {edge:>9.2} {ms:>11.3} {:>13.3} {pairs:>14.2}", ms * 1e3 / n as f64);
            }
        }
    }
    println!("other processes kept {} cores busy on average during this run (0.00: the machine was quiet)", fmt_other_load(&load));
    Ok(())
}
