//! `rodpack bench step`: particle-steps per second under steady frictional shear, CPU and GPU, from one
//! relaxed packing, and the simulated time per second (`time/s`: strain per second over the strain rate,
//! what a study's cost per unit strain goes with) at the default step or at a step per stiffest period.

use crate::other_load::OtherLoad;
use crate::{state_hash, Emit};
use anyhow::{bail, Result};
use clap::Args;
use rodpack_engine::network_modes::{network_modes_of_state, NetworkModes};
use rodpack_engine::packing::smallest_fitting_n;
use rodpack_engine::prelude::*;
use rodpack_engine::select::backend_from_state;
use rodpack_engine::time_step::default_time_step;
use rodpack_protocols::time_step_rule::TimeStepRule;
use std::time::Instant;

#[derive(Args, Debug, Clone)]
pub struct StepArgs {
    /// Cases to run, by aspect ratio: 10 (N = 2048 at phi 0.40) and 40 (phi 0.10, the smallest N the box admits).
    #[arg(long, value_delimiter = ',', default_value = "10,40")]
    pub alpha: Vec<f64>,
    /// Volume fractions, one per `--alpha` in its order, in place of the cases' own (0.40 at alpha 10,
    /// 0.10 at alpha 40): denser packings have more contacts per rod (`z` is printed with every row).
    #[arg(long, value_delimiter = ',')]
    pub phi: Vec<f64>,
    /// Thread counts to time (CPU backend).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
    /// Backends to time, in the same run: cpu, gpu.
    #[arg(long, value_delimiter = ',', default_value = "cpu")]
    pub backend: Vec<BackendChoice>,
    /// Numbers of rods (for alpha 40, the smallest N the box admits is used when one is too small).
    #[arg(long, value_delimiter = ',', default_value = "2048")]
    pub n: Vec<usize>,
    /// Timed steps per thread count.
    #[arg(long, default_value_t = 2000)]
    pub steps: u64,
    /// Untimed steps under shear before the timed ones.
    #[arg(long, default_value_t = 200)]
    pub warmup: u64,
    /// FIRE iteration limit of the preparation.
    #[arg(long, default_value_t = 20000)]
    pub max_iterations: u64,
    /// Systems per batch on the GPU backend (a mu sweep on the packing, advanced in lock step; 1: the
    /// backend alone). The CPU backend runs 1 only.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub batch: Vec<usize>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Time the steps at this many steps per period of the packing's stiffest mode (the campaign rule
    /// `time_step_per_period`) instead of the law's default step.
    #[arg(long)]
    pub time_step_per_period: Option<f64>,
    /// The CPU pair pass's kernel: lanes or scalar (the same bits; to time one against the other).
    #[arg(long, default_value = "lanes")]
    pub kernel: crate::KernelChoice,
    /// Also append every row to this tab-separated file (a header where the file is new): one row per
    /// backend and thread count, with the case, the step and `z`, for tables beside other codes
    /// (`scripts/side-by-side`).
    #[arg(long)]
    pub tsv: Option<std::path::PathBuf>,
}

/// What the step benchmark finds, in order: the start; per case, the case, its relaxation, the step it is
/// timed at, its rows and its end.
#[derive(Clone, Debug, PartialEq)]
pub enum StepLine {
    /// The flags are accepted; nothing is timed yet.
    Start,
    /// The cases are chosen; every row is timed under these.
    Conditions {
        skin: f64,
        seed: u64,
        law: ContactParameters,
        rate: f64,
        warmup: u64,
        steps: u64,
    },
    Case {
        case: StepCase,
        box_edge: f64,
    },
    /// The case's random packing relaxed by FIRE (elastic law, CPU backend).
    Relaxed(Relaxation),
    /// The step every row of the case is timed at, and the modes of the packing's network it came from.
    Timing(TimedStep),
    /// A backend alone at a thread count.
    Row(StepRow),
    /// `--batch K` on the GPU: `K` systems of the packing in lock step.
    BatchRow(BatchRow),
    CaseEnd {
        /// Whether the CPU's end states agreed to the bit across thread counts (where several were timed).
        cpu_bit_identical: Option<bool>,
    },
}

/// One case of the step benchmark.
#[derive(Clone, Debug, PartialEq)]
pub struct StepCase {
    pub alpha: f64,
    pub phi: f64,
    pub n: usize,
    /// How `n` was chosen, where the box rule had a say.
    pub note: Option<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Relaxation {
    pub fire: FireOptions,
    pub threads: usize,
    pub report: FireReport,
    pub neighbour_builds: u64,
    pub seconds: f64,
    /// [`state_hash`] of the relaxed state.
    pub state_hash: u64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimedStep {
    pub modes: NetworkModes,
    /// The law's default step on the packing's shapes.
    pub default: f64,
    /// The step the rows are timed at.
    pub dt: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRow {
    pub backend: BackendChoice,
    pub threads: usize,
    /// Systems advanced together (1: the backend alone).
    pub batch: usize,
    pub seconds: f64,
    /// Of all systems together.
    pub particle_steps_per_second: f64,
    /// Simulated time per wall second.
    pub time_per_second: f64,
    /// Neighbour builds during the timed steps (of system 0 in a batch).
    pub builds: u64,
    /// At the end (of system 0 in a batch).
    pub contacts_per_rod: f64,
    pub shear_stress: f64,
    /// Host time per step, microseconds (`None`: the backend does not tell it apart).
    pub host_us_per_step: Option<f64>,
    /// Cores kept busy by other processes during the timed steps (`None`: no `/proc`).
    pub other_load: Option<f64>,
    /// Against the case's first row (`None` on that row).
    pub against_first: Option<AgainstFirst>,
    /// [`state_hash`] of the end state (of system 0 in a batch): two binaries or thread counts that
    /// compute the same bits print the same hash.
    pub end_hash: u64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgainstFirst {
    /// Particle-steps per second over the first row's.
    pub speed: f64,
    /// `|(shear stress - the first row's) / the first row's|`.
    pub relative_stress_difference: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatchRow {
    pub row: StepRow,
    /// Particle-steps per second over the case's first row's.
    pub speed: f64,
    /// Bytes of the batch's buffers on the device.
    pub device_bytes: u64,
    /// System 0's friction (the others' are a sweep about it).
    pub mu: f64,
    /// System 0's end sample is the GPU row alone's, to the bit.
    pub same_as_alone: bool,
}

/// What every row of a case is timed under.
#[derive(Clone, Copy)]
struct Timing {
    law: ContactParameters,
    dt: f64,
    rate: f64,
    skin: f64,
}

/// The flags' combinations the benchmark refuses.
fn check(a: &StepArgs) -> Result<()> {
    if a.threads.is_empty() || a.threads.contains(&0) {
        bail!("--threads needs positive thread counts");
    }
    if a.batch.is_empty() || a.batch.contains(&0) {
        bail!("--batch needs positive numbers of systems");
    }
    if a.batch.iter().any(|&k| k > 1) && !a.backend.contains(&BackendChoice::Gpu) {
        bail!("--batch above 1 batches GPU systems: add gpu to --backend");
    }
    if a.backend.contains(&BackendChoice::Auto) {
        bail!("--backend auto: accepted are cpu and gpu");
    }
    Ok(())
}

/// Time every case of `a` on every backend and thread count of it, each line to `emit` as it comes.
pub fn run(a: &StepArgs, emit: Emit<StepLine>) -> Result<()> {
    check(a)?;
    // the engine's default, in every benchmark
    let skin = DEFAULT_SKIN;
    let law = ContactParameters::standard(0.5);
    let rate = 1e-5;
    emit(StepLine::Start)?;
    let cases = cases(&a.alpha, &a.phi, &a.n, a.seed, skin)?;
    emit(StepLine::Conditions { skin, seed: a.seed, law, rate, warmup: a.warmup, steps: a.steps })?;
    for case in cases {
        run_case(a, case, (law, rate, skin), emit)?;
    }
    Ok(())
}

/// One case under `(law, rate, skin)`: its packing relaxed, the step chosen on it, and its rows.
fn run_case(a: &StepArgs, case: StepCase, (law, rate, skin): (ContactParameters, f64, f64), emit: Emit<StepLine>) -> Result<()> {
    let configuration = random_configuration(case.n, case.alpha, case.phi, a.seed, skin)?;
    emit(StepLine::Case { box_edge: configuration.bx.lengths.x, case: case.clone() })?;
    let (state, relaxation) = relaxed_packing(a.max_iterations, &case, configuration, skin)?;
    emit(StepLine::Relaxed(relaxation))?;
    let step = timed_step(a, &state, &law);
    emit(StepLine::Timing(step))?;
    let cpu_bit_identical = time_rows(a, &case, &state, Timing { law, dt: step.dt, rate, skin }, emit)?;
    emit(StepLine::CaseEnd { cpu_bit_identical })
}

/// The cases of `--alpha`, `--phi` and `--n`: alpha 10 at phi 0.40, alpha 40 at phi 0.10 unless `--phi` says otherwise (at the smallest N the box
/// admits where the one asked for is too small).
pub(crate) fn cases(alphas: &[f64], phis: &[f64], ns: &[usize], seed: u64, skin: f64) -> Result<Vec<StepCase>> {
    if !phis.is_empty() && phis.len() != alphas.len() {
        bail!("--phi needs one volume fraction per --alpha ({} given for {} aspect ratios)", phis.len(), alphas.len());
    }
    let mut cases = Vec::new();
    for (k, &alpha) in alphas.iter().enumerate() {
        let own = if alpha == 10.0 {
            0.40
        } else if alpha == 40.0 {
            0.10
        } else {
            bail!("bench step has cases for alpha 10 and 40, not {alpha}");
        };
        let phi = phis.get(k).copied().unwrap_or(own);
        for &n in ns {
            if alpha == 10.0 {
                cases.push(StepCase { alpha, phi, n, note: None });
            } else {
                let (fitting, refusal) = smallest_fitting_n(alpha, phi, seed, skin, n)?;
                let note = match refusal {
                    Some(e) => format!("N = {n} refused ({e}); using the smallest multiple of 64 that fits: N = {fitting}"),
                    None => format!("N = {fitting} fits"),
                };
                cases.push(StepCase { alpha, phi, n: fitting, note: Some(note) });
            }
        }
    }
    Ok(cases)
}

/// The case's configuration relaxed by FIRE (to 1e-6 or the iteration limit) on the CPU, and how.
pub(crate) fn relaxed_packing(
    max_iterations: u64,
    case: &StepCase,
    configuration: Configuration,
    skin: f64,
) -> Result<(SystemState, Relaxation)> {
    let fire = FireOptions { force_tolerance: 1e-6, max_iterations, ..Default::default() };
    let prep_options = CpuOptions { threads: 0, numerics: NumericsOptions { skin, ..Default::default() }, ..Default::default() };
    let mut prep = CpuBackend::new(configuration, ContactParameters::elastic(), prep_options)?;
    tracing::info!(alpha = case.alpha, n = case.n, threads = prep.threads(), "FIRE preparation");
    let t0 = Instant::now();
    let report = prep.minimise(&fire)?;
    let seconds = t0.elapsed().as_secs_f64();
    let state = prep.export_state();
    let relaxation = Relaxation {
        fire,
        threads: prep.threads(),
        report,
        neighbour_builds: prep.counters().neighbour_builds,
        seconds,
        state_hash: state_hash(&state),
    };
    Ok((state, relaxation))
}

/// The step the rows are timed at: the law's default, or `--time-step-per-period` on the packing's network.
fn timed_step(a: &StepArgs, state: &SystemState, law: &ContactParameters) -> TimedStep {
    let modes = network_modes_of_state(state, law);
    let default = default_time_step(law, &state.configuration.shapes);
    let dt = match a.time_step_per_period {
        Some(p) => TimeStepRule::PerPeriod(p).step(default, modes.stability_limit(), modes.stiffest_period()),
        None => default,
    };
    TimedStep { modes, default, dt }
}

/// The backends and thread counts of the rows, in order: every `--threads` on the CPU, one row on the GPU.
fn runs(a: &StepArgs) -> Vec<(BackendChoice, usize)> {
    let mut runs = Vec::new();
    for &b in &a.backend {
        if b == BackendChoice::Cpu {
            runs.extend(a.threads.iter().map(|&t| (b, t)));
        } else {
            runs.push((b, 1));
        }
    }
    runs
}

/// One row per backend and thread count (and per `--batch` on the GPU), each from `state`, with its speed
/// against the first row; returns whether the CPU's end states agree to the bit across thread counts
/// (where several were timed).
fn time_rows(a: &StepArgs, case: &StepCase, state: &SystemState, t: Timing, emit: Emit<StepLine>) -> Result<Option<bool>> {
    let mut cpu_ends = SameEnds::default();
    let mut first: Option<StepRow> = None;
    for (kind, threads) in runs(a) {
        let (mut row, backend, end) = time_alone(a, case, state, t, kind, threads)?;
        match first {
            None => first = Some(row),
            Some(f) => row.against_first = Some(against(&f, &row)),
        }
        emit(StepLine::Row(row))?;
        if kind == BackendChoice::Gpu {
            for &k in a.batch.iter().filter(|&&k| k > 1) {
                let (row, device_bytes, same_as_alone) = batched::time(state, t, k, a, case.n, &end)?;
                let speed = row.particle_steps_per_second / first.expect("the first row").particle_steps_per_second;
                emit(StepLine::BatchRow(BatchRow { row, speed, device_bytes, mu: t.law.mu, same_as_alone }))?;
            }
        } else {
            cpu_ends.add(&backend.export_state());
        }
    }
    let several_cpu_rows = a.threads.len() > 1 && a.backend.contains(&BackendChoice::Cpu);
    Ok(several_cpu_rows.then(|| cpu_ends.all_same()))
}

/// `row` against the case's first row.
fn against(first: &StepRow, row: &StepRow) -> AgainstFirst {
    AgainstFirst {
        speed: row.particle_steps_per_second / first.particle_steps_per_second,
        relative_stress_difference: ((row.shear_stress - first.shear_stress) / first.shear_stress).abs(),
    }
}

/// `kind` alone at `threads`: warm-up steps, then the timed ones; the row, the backend and its sample at
/// the end.
fn time_alone(
    a: &StepArgs,
    case: &StepCase,
    state: &SystemState,
    t: Timing,
    kind: BackendChoice,
    threads: usize,
) -> Result<(StepRow, Box<dyn Backend>, Observables)> {
    let options = CpuOptions { threads, numerics: NumericsOptions { skin: t.skin, ..Default::default() }, pair_kernel: a.kernel.into() };
    let mut backend = backend_from_state(kind, state, options)?;
    backend.set_law(t.law)?;
    if a.time_step_per_period.is_some() {
        backend.set_time_step(t.dt)?;
    }
    backend.set_drive(Drive::Steady { rate: t.rate });
    backend.advance(a.warmup)?;
    let before = backend.counters();
    let host_before = backend.host_seconds();
    let load = OtherLoad::start();
    let t0 = Instant::now();
    backend.advance(a.steps)?;
    let seconds = t0.elapsed().as_secs_f64();
    let obs = backend.observe();
    let row = StepRow {
        backend: kind,
        threads,
        batch: 1,
        seconds,
        particle_steps_per_second: (case.n as f64 * a.steps as f64) / seconds,
        time_per_second: t.dt * a.steps as f64 / seconds,
        builds: backend.counters().neighbour_builds - before.neighbour_builds,
        contacts_per_rod: obs.contact_number,
        shear_stress: obs.shear_stress,
        host_us_per_step: backend.host_seconds().map(|h| (h - host_before.unwrap_or(0.0)) / a.steps as f64 * 1e6),
        other_load: load.as_ref().and_then(OtherLoad::cores),
        against_first: None,
        end_hash: state_hash(&backend.export_state()),
    };
    Ok((row, backend, obs))
}

/// Whether end states agree to the bit (the engine promises thread-count independence on the CPU).
#[derive(Default)]
struct SameEnds {
    first: Option<String>,
    differ: bool,
}

impl SameEnds {
    fn add(&mut self, end: &SystemState) {
        let fingerprint = format!("{:?}{:?}{:?}", end.configuration.positions, end.velocities, end.angular_momenta);
        match &self.first {
            None => self.first = Some(fingerprint),
            Some(f) => self.differ |= *f != fingerprint,
        }
    }

    fn all_same(&self) -> bool {
        !self.differ
    }
}

/// The GPU rows of `--batch K`: `K` systems of the packing, system 0 under the benchmark's law and the
/// others a sweep of `mu` about it, advanced in lock step by one set of dispatches.
#[cfg(feature = "gpu")]
mod batched {
    use super::{StepArgs, StepRow, Timing};
    use crate::other_load::OtherLoad;
    use anyhow::Result;
    use rodpack_engine::gpu::{GpuBatch, GpuOptions};
    use rodpack_engine::prelude::*;
    use std::time::Instant;

    /// The batch's row, the bytes of its buffers on the device, and whether system 0's sample at the end
    /// is `alone` to the bit.
    pub fn time(state: &SystemState, t: Timing, k: usize, a: &StepArgs, n: usize, alone: &Observables) -> Result<(StepRow, u64, bool)> {
        let numerics = NumericsOptions { skin: t.skin, ..Default::default() };
        let batch = GpuBatch::from_states(&vec![state.clone(); k], GpuOptions { numerics, ..Default::default() })?;
        let mut systems: Vec<GpuBackend> = (0..k).map(|s| batch.system(s)).collect();
        for (s, b) in systems.iter_mut().enumerate() {
            b.set_law(ContactParameters { mu: t.law.mu * (1.0 + 0.1 * s as f64), ..t.law })?;
            if a.time_step_per_period.is_some() {
                b.set_time_step(t.dt)?;
            }
            b.set_drive(Drive::Steady { rate: t.rate });
        }
        let all = |n: u64| (0..k).map(|s| (s, n)).collect::<Vec<_>>();
        batch.advance_each(&all(a.warmup)).into_iter().collect::<Result<Vec<()>, _>>()?;
        let before = systems[0].counters().neighbour_builds;
        let host_before = systems[0].host_seconds().unwrap_or(0.0);
        let load = OtherLoad::start();
        let t0 = Instant::now();
        batch.advance_each(&all(a.steps)).into_iter().collect::<Result<Vec<()>, _>>()?;
        let seconds = t0.elapsed().as_secs_f64();
        let first = systems[0].observe();
        let row = StepRow {
            backend: BackendChoice::Gpu,
            threads: 1,
            batch: k,
            seconds,
            particle_steps_per_second: (k * n) as f64 * a.steps as f64 / seconds,
            time_per_second: t.dt * a.steps as f64 / seconds,
            builds: systems[0].counters().neighbour_builds - before,
            contacts_per_rod: first.contact_number,
            shear_stress: first.shear_stress,
            host_us_per_step: Some((systems[0].host_seconds().unwrap_or(0.0) - host_before) / a.steps as f64 * 1e6),
            other_load: load.as_ref().and_then(OtherLoad::cores),
            against_first: None,
            end_hash: crate::state_hash(&systems[0].export_state()),
        };
        // two samples alike to the bit
        let same_as_alone = format!("{first:?}") == format!("{alone:?}");
        Ok((row, batch.device_bytes(), same_as_alone))
    }
}

#[cfg(not(feature = "gpu"))]
mod batched {
    use super::{StepArgs, StepRow, Timing};
    use rodpack_engine::prelude::*;

    /// Never reached: a GPU row is refused first in a build without the GPU backend.
    pub fn time(_: &SystemState, _: Timing, _: usize, _: &StepArgs, _: usize, _: &Observables) -> anyhow::Result<(StepRow, u64, bool)> {
        Err(EngineError::NoGpuBackend.into())
    }
}
