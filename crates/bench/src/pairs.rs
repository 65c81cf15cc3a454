//! `rodpack bench pairs`: the CPU pair pass alone, in nanoseconds per listed pair, and how many listed
//! pairs are in contact: what a cheaper rejection of pairs found apart can buy.
//!
//! Per case (the packings of `bench step`: alpha 10 at N 2048 and phi 0.40, alpha 40 at phi 0.10, relaxed
//! by FIRE to the iteration limit), two scenes: the step's (standard law, `mu = 0.5`, the default skin,
//! steady shear, after `--warmup` steps) and FIRE's (elastic law at FIRE's skin, 1, at rest on the relaxed
//! packing). Each is timed as `--repeats` pair passes at fixed state (springs not stretched, forces not
//! gathered), per thread count, so the time is the contact geometry and the law of every listed pair, and
//! the writes of the slots of those in contact. The row's `slots hash` hashes the bits of the slots after
//! the passes: two binaries that compute the same pair pass print the same hash.

use crate::other_load::OtherLoad;
use crate::step::{cases, relaxed_packing, StepCase};
use crate::{state_hash, Emit};
use anyhow::{bail, Result};
use clap::Args;
use rodpack_engine::cpu::PairCounts;
use rodpack_engine::prelude::*;
use std::time::Instant;

#[derive(Args, Debug, Clone)]
pub struct PairsArgs {
    /// Cases, by aspect ratio (those of `bench step`: 10 and 40).
    #[arg(long, value_delimiter = ',', default_value = "10,40")]
    pub alpha: Vec<f64>,
    #[arg(long, value_delimiter = ',', default_value = "2048")]
    pub n: Vec<usize>,
    /// Thread counts to time.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub threads: Vec<usize>,
    /// Timed pair passes per row.
    #[arg(long, default_value_t = 200)]
    pub repeats: u64,
    /// Steps under shear before the step scene is timed (so that it has velocities and springs).
    #[arg(long, default_value_t = 200)]
    pub warmup: u64,
    /// FIRE iteration limit of the preparation.
    #[arg(long, default_value_t = 2000)]
    pub max_iterations: u64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Kernels of the pair pass to time, alternated row by row: lanes, scalar (the same bits).
    #[arg(long, value_delimiter = ',', default_value = "lanes,scalar")]
    pub kernel: Vec<crate::KernelChoice>,
}

/// What the pair benchmark finds, in order.
#[derive(Clone, Debug, PartialEq)]
pub enum PairsLine {
    Start,
    Case { case: StepCase, fire_energy: f64, fire_iterations: u64, relaxed_hash: u64 },
    Row(PairsRow),
}

/// The scene a row times.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scene {
    /// `bench step`'s: standard law (`mu = 0.5`), the default skin, steady shear.
    Step,
    /// FIRE's: elastic law, FIRE's skin, at rest.
    Fire,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairsRow {
    pub scene: Scene,
    pub skin: f64,
    pub threads: usize,
    pub kernel: crate::KernelChoice,
    pub counts: PairCounts,
    pub n: usize,
    /// Wall nanoseconds per listed pair and pass.
    pub ns_per_pair: f64,
    /// CPU nanoseconds of the process (all its threads) per listed pair and pass: on a shared machine
    /// less disturbed than the wall time by the time other processes hold the cores (`None`: no `/proc`).
    pub cpu_ns_per_pair: Option<f64>,
    pub seconds: f64,
    pub other_load: Option<f64>,
    /// [`state_hash`] of the state after the passes (the slots' forces and springs included).
    pub slots_hash: u64,
}

impl PairsRow {
    /// Listed pairs per rod.
    pub fn listed_per_rod(&self) -> f64 {
        self.counts.listed as f64 / self.n as f64
    }
    /// Contacts per rod, `z = 2 contacts / N`.
    pub fn z(&self) -> f64 {
        2.0 * self.counts.in_contact as f64 / self.n as f64
    }
    /// The fraction of listed pairs found apart.
    pub fn apart(&self) -> f64 {
        1.0 - self.counts.in_contact as f64 / self.counts.listed as f64
    }
}

pub fn run(a: &PairsArgs, emit: Emit<PairsLine>) -> Result<()> {
    if a.threads.is_empty() || a.threads.contains(&0) || a.repeats == 0 || a.kernel.is_empty() {
        bail!("--threads needs positive thread counts, --repeats a positive number and --kernel a kernel");
    }
    emit(PairsLine::Start)?;
    for case in cases(&a.alpha, &[], &a.n, a.seed, DEFAULT_SKIN)? {
        let configuration = random_configuration(case.n, case.alpha, case.phi, a.seed, DEFAULT_SKIN)?;
        let (state, relaxation) = relaxed_packing(a.max_iterations, &case, configuration, DEFAULT_SKIN)?;
        emit(PairsLine::Case {
            case: case.clone(),
            fire_energy: relaxation.report.energy,
            fire_iterations: relaxation.report.iterations,
            relaxed_hash: relaxation.state_hash,
        })?;
        let fire_skin = FireOptions::default().skin_for(DEFAULT_SKIN);
        for (scene, skin) in [(Scene::Step, DEFAULT_SKIN), (Scene::Fire, fire_skin)] {
            for (&threads, &kernel) in a.threads.iter().flat_map(|t| a.kernel.iter().map(move |k| (t, k))) {
                let options = CpuOptions { threads, numerics: NumericsOptions { skin, ..Default::default() }, pair_kernel: kernel.into() };
                // a backend lists pairs at its state's skin
                let mut b = CpuBackend::from_state(&SystemState { skin, ..state.clone() }, options)?;
                if scene == Scene::Step {
                    b.set_law(ContactParameters::standard(0.5))?;
                    b.set_drive(Drive::Steady { rate: 1e-5 });
                    b.advance(a.warmup)?;
                }
                // one untimed pass: the slots and caches as the timed ones find them
                b.repeat_pair_pass(1);
                let load = OtherLoad::start();
                let t0 = Instant::now();
                let counts = b.repeat_pair_pass(a.repeats);
                let seconds = t0.elapsed().as_secs_f64();
                let per_pair = 1e9 / (a.repeats as f64 * counts.listed as f64);
                emit(PairsLine::Row(PairsRow {
                    scene,
                    skin,
                    threads,
                    kernel,
                    counts,
                    n: case.n,
                    ns_per_pair: seconds * per_pair,
                    cpu_ns_per_pair: load.as_ref().and_then(OtherLoad::own_seconds).map(|c| c * per_pair),
                    seconds,
                    other_load: load.as_ref().and_then(OtherLoad::cores),
                    slots_hash: state_hash(&b.export_state()),
                }))?;
            }
        }
    }
    Ok(())
}
