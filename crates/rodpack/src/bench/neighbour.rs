//! `rodpack bench neighbour`: the neighbour-list build against N, dilute and dense, on the CPU backend or
//! on the GPU's device (the same sub-segment build; the device's rows are the CPU's).

use super::other_load::{fmt_other_load, OtherLoad};
use super::{fmt_phi, median};
use crate::machine::{gpu_adapter_line, print_machine};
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
    /// Worker threads of the CPU backend (0: rayon's default, all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Backends to time, in the same run: cpu, gpu (the device's build; the host waits for it).
    #[arg(long, value_delimiter = ',', default_value = "cpu")]
    backend: Vec<BackendChoice>,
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
    if a.backend.is_empty() || a.backend.contains(&BackendChoice::Auto) {
        bail!("--backend: accepted are cpu and gpu");
    }
    print_machine();
    if a.backend.contains(&BackendChoice::Gpu) {
        println!("{}", gpu_adapter_line(true)?);
    }
    let threads = if a.threads == 0 { rayon::current_num_threads() } else { a.threads };
    println!(
        "bench neighbour: CPU backend {threads} thread(s), GPU: the device's build; skin {skin}, seed {}, median of {} builds",
        a.seed, a.repeats
    );
    println!("dilute phi: the largest phi (2 significant digits) at which N = 500 satisfies the box rule (edge >= 3 rod lengths)");
    println!();
    println!(
        "{:>7} {:>6} {:>8} {:>7} {:>9} {:>11} {:>13} {:>14}",
        "backend", "alpha", "phi", "N", "edge", "median_ms", "us/particle", "pairs/particle"
    );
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
                        println!("{:>7} {alpha:>6} {phi_s:>8} {n:>7}   refused: {e}", "");
                        continue;
                    }
                };
                let edge = configuration.bx.lengths.x;
                for &backend in &a.backend {
                    let (times, pairs) = match backend {
                        BackendChoice::Gpu => match device_builds(&configuration, skin, a.repeats) {
                            Ok(t) => t,
                            Err(e) => {
                                println!("{backend:>7} {alpha:>6} {phi_s:>8} {n:>7} {edge:>9.2}   refused: {e}");
                                continue;
                            }
                        },
                        _ => {
                            let options = CpuOptions { threads: a.threads, numerics: NumericsOptions { skin, ..Default::default() } };
                            let mut b = CpuBackend::new(configuration.clone(), ContactParameters::elastic(), options)
                                .with_context(|| format!("alpha {alpha}, phi {phi}, N {n}"))?;
                            let times = timed(a.repeats, || {
                                b.rebuild_neighbour_list();
                                Ok(())
                            })?;
                            (times, b.neighbour_list().pair_count())
                        }
                    };
                    let ms = median(times) * 1e3;
                    let pairs = pairs as f64 / n as f64;
                    println!(
                        "{backend:>7} {alpha:>6} {phi_s:>8} {n:>7} {edge:>9.2} {ms:>11.3} {:>13.3} {pairs:>14.2}",
                        ms * 1e3 / n as f64
                    );
                }
            }
        }
    }
    println!("other processes kept {} cores busy on average during this run (0.00: the machine was quiet)", fmt_other_load(&load));
    Ok(())
}

/// Wall seconds of each of `repeats` calls of `build`.
fn timed(repeats: usize, mut build: impl FnMut() -> Result<()>) -> Result<Vec<f64>> {
    (0..repeats)
        .map(|_| {
            let t0 = Instant::now();
            build()?;
            Ok(t0.elapsed().as_secs_f64())
        })
        .collect()
}

/// Timed builds of the device's list (each waits for the device), and the pairs it lists.
#[cfg(feature = "gpu")]
fn device_builds(configuration: &Configuration, skin: f64, repeats: usize) -> Result<(Vec<f64>, usize)> {
    use rodpack_engine::gpu::{GpuBackend, GpuOptions};
    let options = GpuOptions { numerics: NumericsOptions { skin, ..Default::default() }, ..Default::default() };
    let mut b = GpuBackend::new(configuration.clone(), ContactParameters::elastic(), options)?;
    // the first build compiles nothing (the pipelines are made with the backend) but touches the buffers
    b.rebuild_neighbour_list()?;
    let times = timed(repeats, || Ok(b.rebuild_neighbour_list()?))?;
    let rows = b.device_neighbour_rows();
    Ok((times, rows.iter().map(Vec::len).sum::<usize>() / 2))
}

#[cfg(not(feature = "gpu"))]
fn device_builds(_: &Configuration, _: f64, _: usize) -> Result<(Vec<f64>, usize)> {
    Err(rodpack_engine::error::EngineError::NoGpuBackend.into())
}
