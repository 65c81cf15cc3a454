//! `rodpack bench neighbour`: the neighbour-list build against N, dilute and dense, on the CPU backend or
//! on the GPU's device (the same sub-segment build; the device's rows are the CPU's).

use crate::other_load::OtherLoad;
use crate::{median, Emit};
use anyhow::{bail, Context, Result};
use clap::Args;
use rodpack_engine::packing::largest_accepted_phi;
use rodpack_engine::prelude::*;
use std::time::Instant;

#[derive(Args, Debug, Clone)]
pub struct NeighbourArgs {
    /// Aspect ratios.
    #[arg(long, value_delimiter = ',', default_value = "10,40")]
    pub alpha: Vec<f64>,
    /// Numbers of rods.
    #[arg(long, value_delimiter = ',', default_value = "500,1000,2000,4000,8000,16000")]
    pub n: Vec<usize>,
    /// Dense volume fraction for each alpha, in the same order (default: 0.3 for alpha 10, 0.1 for alpha 40).
    #[arg(long, value_delimiter = ',')]
    pub dense_phi: Vec<f64>,
    /// Worker threads of the CPU backend (0: rayon's default, all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Backends to time, in the same run: cpu, gpu (the device's build; the host waits for it).
    #[arg(long, value_delimiter = ',', default_value = "cpu")]
    pub backend: Vec<BackendChoice>,
    /// Timed builds per case; the median is reported.
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// What the neighbour benchmark finds, in order: the start, a row per case and backend, the end.
#[derive(Clone, Debug, PartialEq)]
pub enum NeighbourLine {
    /// The settings are accepted; nothing is timed yet.
    Start {
        /// Worker threads of the CPU backend.
        threads: usize,
        skin: f64,
    },
    Row(NeighbourRow),
    End {
        /// Cores kept busy by other processes on average during the run (`None`: no `/proc`).
        other_load: Option<f64>,
    },
}

/// One case (`alpha`, `phi`, `n`), and what one backend measured on it.
#[derive(Clone, Debug, PartialEq)]
pub struct NeighbourRow {
    pub alpha: f64,
    pub phi: f64,
    pub n: usize,
    pub measured: Measured,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Measured {
    /// No configuration: the box rule refused the case (why); no backend timed it.
    Refused(String),
    /// One backend's builds in the box of edge `edge`, or why the backend refused them.
    Builds { backend: BackendChoice, edge: f64, builds: Result<Builds, String> },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Builds {
    /// The median wall time of a build, milliseconds.
    pub median_ms: f64,
    /// Pairs within the list's cut-off per rod.
    pub pairs_per_particle: f64,
}

/// The dense volume fraction of an aspect ratio when `--dense-phi` gives none.
fn default_dense_phi(alpha: f64) -> Option<f64> {
    if alpha == 10.0 {
        Some(0.3)
    } else if alpha == 40.0 {
        Some(0.1)
    } else {
        None
    }
}

fn check(a: &NeighbourArgs) -> Result<()> {
    if a.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    if !a.dense_phi.is_empty() && a.dense_phi.len() != a.alpha.len() {
        bail!("--dense-phi has {} values for {} values of --alpha", a.dense_phi.len(), a.alpha.len());
    }
    if a.backend.is_empty() || a.backend.contains(&BackendChoice::Auto) {
        bail!("--backend: accepted are cpu and gpu");
    }
    Ok(())
}

/// Time the builds of every case of `a` on every backend of it, each row to `emit` as it is measured.
pub fn run(a: &NeighbourArgs, emit: Emit<NeighbourLine>) -> Result<()> {
    check(a)?;
    // the engine's default, in every benchmark
    let skin = DEFAULT_SKIN;
    emit(NeighbourLine::Start { threads: crate::cpu_threads(a.threads), skin })?;
    let load = OtherLoad::start();
    for (k, &alpha) in a.alpha.iter().enumerate() {
        let dilute = largest_accepted_phi(500, alpha, a.seed, skin)?;
        let dense = match a.dense_phi.get(k).copied().or_else(|| default_dense_phi(alpha)) {
            Some(p) => p,
            None => bail!("no default dense volume fraction for alpha = {alpha}; give --dense-phi"),
        };
        for phi in [dilute, dense] {
            for &n in &a.n {
                let row = |measured| NeighbourLine::Row(NeighbourRow { alpha, phi, n, measured });
                let configuration = match random_configuration(n, alpha, phi, a.seed, skin) {
                    Ok(c) => c,
                    Err(e) => {
                        emit(row(Measured::Refused(e.to_string())))?;
                        continue;
                    }
                };
                for &backend in &a.backend {
                    let builds = match backend {
                        BackendChoice::Gpu => device_builds(&configuration, skin, a.repeats).map_err(|e| e.to_string()),
                        _ => Ok(cpu_builds(&configuration, a, skin).with_context(|| format!("alpha {alpha}, phi {phi}, N {n}"))?),
                    };
                    emit(row(Measured::Builds { backend, edge: configuration.bx.lengths.x, builds }))?;
                }
            }
        }
    }
    emit(NeighbourLine::End { other_load: load.as_ref().and_then(OtherLoad::cores) })
}

/// The median of `repeats` builds on the CPU backend, and the pairs they list.
fn cpu_builds(configuration: &Configuration, a: &NeighbourArgs, skin: f64) -> Result<Builds> {
    let options = CpuOptions { threads: a.threads, numerics: NumericsOptions { skin, ..Default::default() }, ..Default::default() };
    let mut b = CpuBackend::new(configuration.clone(), ContactParameters::elastic(), options)?;
    let times = timed(a.repeats, || {
        b.rebuild_neighbour_list();
        Ok(())
    })?;
    Ok(builds(times, b.neighbour_list().pair_count(), configuration.len()))
}

fn builds(times: Vec<f64>, pairs: usize, n: usize) -> Builds {
    Builds { median_ms: median(times) * 1e3, pairs_per_particle: pairs as f64 / n as f64 }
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
fn device_builds(configuration: &Configuration, skin: f64, repeats: usize) -> Result<Builds> {
    use rodpack_engine::gpu::{GpuBackend, GpuOptions};
    let options = GpuOptions { numerics: NumericsOptions { skin, ..Default::default() }, ..Default::default() };
    let mut b = GpuBackend::new(configuration.clone(), ContactParameters::elastic(), options)?;
    // the first build compiles nothing (the pipelines are made with the backend) but touches the buffers
    b.rebuild_neighbour_list()?;
    let times = timed(repeats, || Ok(b.rebuild_neighbour_list()?))?;
    let rows = b.device_neighbour_rows();
    Ok(builds(times, rows.iter().map(Vec::len).sum::<usize>() / 2, configuration.len()))
}

#[cfg(not(feature = "gpu"))]
fn device_builds(_: &Configuration, _: f64, _: usize) -> Result<Builds> {
    Err(rodpack_engine::error::EngineError::NoGpuBackend.into())
}
