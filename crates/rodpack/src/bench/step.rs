//! `rodpack bench step`: particle-steps per second under steady frictional shear, CPU and GPU, from one
//! relaxed packing, and the simulated time per second (`time/s`: strain per second over the strain rate,
//! what a study's cost per unit strain goes with) at the default step or at a step per stiffest period.

use super::fmt_phi;
use super::other_load::{fmt_other_load, OtherLoad};
use crate::machine::{gpu_adapter_line, print_machine};
use anyhow::{bail, Result};
use clap::Args;
use rodpack_engine::network_modes::network_modes_of_state;
use rodpack_engine::packing::smallest_fitting_n;
use rodpack_engine::prelude::*;
use rodpack_engine::select::backend_from_state;
use rodpack_engine::time_step::default_time_step;
use rodpack_protocols::time_step_rule::TimeStepRule;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct StepArgs {
    /// Cases to run, by aspect ratio: 10 (N = 2048 at phi 0.40) and 40 (phi 0.10, the smallest N the box admits).
    #[arg(long, value_delimiter = ',', default_value = "10,40")]
    alpha: Vec<f64>,
    /// Thread counts to time (CPU backend).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
    /// Backends to time, in the same run: cpu, gpu.
    #[arg(long, value_delimiter = ',', default_value = "cpu")]
    backend: Vec<BackendChoice>,
    /// Numbers of rods (for alpha 40, the smallest N the box admits is used when one is too small).
    #[arg(long, value_delimiter = ',', default_value = "2048")]
    n: Vec<usize>,
    /// Timed steps per thread count.
    #[arg(long, default_value_t = 2000)]
    steps: u64,
    /// Untimed steps under shear before the timed ones.
    #[arg(long, default_value_t = 200)]
    warmup: u64,
    /// FIRE iteration limit of the preparation.
    #[arg(long, default_value_t = 20000)]
    max_iterations: u64,
    /// Systems per batch on the GPU backend (a mu sweep on the packing, advanced in lock step; 1: the
    /// backend alone). The CPU backend runs 1 only.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    batch: Vec<usize>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Time the steps at this many steps per period of the packing's stiffest mode (the campaign rule
    /// `time_step_per_period`) instead of the law's default step.
    #[arg(long)]
    time_step_per_period: Option<f64>,
}

/// One case of the step benchmark.
struct StepCase {
    alpha: f64,
    phi: f64,
    n: usize,
    note: Option<String>,
}

pub fn run(a: &StepArgs) -> Result<()> {
    check(a)?;
    // the engine's default, in every benchmark
    let skin = DEFAULT_SKIN;
    print_machine();
    if a.backend.contains(&BackendChoice::Gpu) {
        println!("{}", gpu_adapter_line(true)?);
    }
    let cases = cases(a, skin)?;
    let law = ContactParameters::standard(0.5);
    let rate = 1e-5;
    println!(
        "bench step: skin {skin}, seed {}, law standard(mu = 0.5) {:?}, drive steady rate {rate:e}, {} warm-up + {} timed steps",
        a.seed, law, a.warmup, a.steps
    );
    for case in &cases {
        println!();
        println!("case alpha {} phi {} N {}", case.alpha, fmt_phi(case.phi), case.n);
        if let Some(note) = &case.note {
            println!("  {note}");
        }
        let state = relaxed_packing(a, case, skin)?;
        let dt = timed_step(a, &state, &law);
        time_rows(a, case, &state, Timing { law, dt, rate, skin })?;
        println!("  (other_load: cores kept busy by other processes during the timed steps; 0.00: the machine was quiet)");
    }
    Ok(())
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

/// The cases of `--alpha` and `--n`: alpha 10 at phi 0.40, alpha 40 at phi 0.10 (at the smallest N the box
/// admits where the one asked for is too small).
fn cases(a: &StepArgs, skin: f64) -> Result<Vec<StepCase>> {
    let mut cases = Vec::new();
    for &alpha in &a.alpha {
        for &n in &a.n {
            if alpha == 10.0 {
                cases.push(StepCase { alpha, phi: 0.40, n, note: None });
            } else if alpha == 40.0 {
                let (fitting, refusal) = smallest_fitting_n(alpha, 0.10, a.seed, skin, n)?;
                let note = match refusal {
                    Some(e) => format!("N = {n} refused ({e}); using the smallest multiple of 64 that fits: N = {fitting}"),
                    None => format!("N = {fitting} fits"),
                };
                cases.push(StepCase { alpha, phi: 0.10, n: fitting, note: Some(note) });
            } else {
                bail!("bench step has cases for alpha 10 and 40, not {alpha}");
            }
        }
    }
    Ok(cases)
}

/// The case's random packing relaxed by FIRE (to 1e-6 or the iteration limit), with the line that says how.
fn relaxed_packing(a: &StepArgs, case: &StepCase, skin: f64) -> Result<SystemState> {
    let fire = FireOptions { force_tolerance: 1e-6, max_iterations: a.max_iterations, ..Default::default() };
    let configuration = random_configuration(case.n, case.alpha, case.phi, a.seed, skin)?;
    println!("  box edge {:.3}", configuration.bx.lengths.x);
    let prep_options = CpuOptions { threads: 0, numerics: NumericsOptions { skin, ..Default::default() } };
    let mut prep = CpuBackend::new(configuration.clone(), ContactParameters::elastic(), prep_options)?;
    tracing::info!(alpha = case.alpha, n = case.n, threads = prep.threads(), "FIRE preparation");
    let t0 = Instant::now();
    let report = prep.minimise(&fire);
    let fire_s = t0.elapsed().as_secs_f64();
    println!(
        "  FIRE (tolerance {:e}, max {} iterations, {} threads): {} iterations ({} neighbour builds) in {:.1} s, energy {:.6e}, max force {:.3e}, max torque/(l/2) {:.3e}: {}",
        fire.force_tolerance,
        fire.max_iterations,
        prep.threads(),
        report.iterations,
        prep.counters().neighbour_builds,
        fire_s,
        report.energy,
        report.max_force,
        report.max_torque_over_half_length,
        if report.converged {
            "converged".to_string()
        } else {
            format!("partially relaxed (not converged: {})", report.stop_reason.as_deref().unwrap_or("iteration limit"))
        }
    );
    let state = prep.export_state();
    drop(prep);
    Ok(state)
}

/// The step the rows are timed at (the law's default, or `--time-step-per-period` on the packing's
/// network), with the line of the network's modes.
fn timed_step(a: &StepArgs, state: &SystemState, law: &ContactParameters) -> f64 {
    let modes = network_modes_of_state(state, law);
    let default = default_time_step(law, &state.configuration.shapes);
    let dt = match a.time_step_per_period {
        Some(p) => TimeStepRule::PerPeriod(p).step(default, modes.stability_limit(), modes.stiffest_period()),
        None => default,
    };
    println!(
        "  contact network: omega_max^2 {:.4}, gamma_max {:.4}, stability limit {:.5}; default step {default:.5}; timed step {dt:.5} ({:.1} steps per stiffest period, {:.3} of the limit)",
        modes.stiffness,
        modes.damping,
        modes.stability_limit(),
        modes.steps_per_period(dt),
        dt / modes.stability_limit()
    );
    dt
}

/// What every row of a case is timed under.
#[derive(Clone, Copy)]
struct Timing {
    law: ContactParameters,
    dt: f64,
    rate: f64,
    skin: f64,
}

/// One row per backend and thread count (and per `--batch` on the GPU), each from `state`, with its speed
/// against the first row, and whether the CPU's end states agree to the bit across thread counts.
fn time_rows(a: &StepArgs, case: &StepCase, state: &SystemState, t: Timing) -> Result<()> {
    let Timing { law, dt, rate, skin } = t;
    println!(
        "  {:>7} {:>7} {:>5} {:>12} {:>16} {:>12} {:>15} {:>13} {:>13} {:>14}",
        "backend",
        "threads",
        "batch",
        "seconds",
        "particle-steps/s",
        "time/s",
        "builds(timed)",
        "contacts/rod",
        "shear_stress",
        "host us/step"
    );
    let mut first_fingerprint: Option<String> = None;
    let mut identical = true;
    let mut runs: Vec<(BackendChoice, usize)> = Vec::new();
    for &b in &a.backend {
        if b == BackendChoice::Cpu {
            runs.extend(a.threads.iter().map(|&t| (b, t)));
        } else {
            runs.push((b, 1));
        }
    }
    let mut reference: Option<(f64, f64)> = None;
    for &(kind, threads) in &runs {
        let options = CpuOptions { threads, numerics: NumericsOptions { skin, ..Default::default() } };
        let mut backend = backend_from_state(kind, state, options)?;
        backend.set_law(law)?;
        if a.time_step_per_period.is_some() {
            backend.set_time_step(dt)?;
        }
        backend.set_drive(Drive::Steady { rate });
        backend.advance(a.warmup)?;
        let before = backend.counters();
        let host_before = backend.host_seconds();
        let load = OtherLoad::start();
        let t0 = Instant::now();
        backend.advance(a.steps)?;
        let seconds = t0.elapsed().as_secs_f64();
        let builds = backend.counters().neighbour_builds - before.neighbour_builds;
        let obs = backend.observe();
        let rate_ps = (case.n as f64 * a.steps as f64) / seconds;
        let host = backend
            .host_seconds()
            .map(|h| format!("{:.1}", (h - host_before.unwrap_or(0.0)) / a.steps as f64 * 1e6))
            .unwrap_or_else(|| "-".into());
        println!(
            "  {kind:>7} {threads:>7} {:>5} {seconds:>12.3} {rate_ps:>16.4e} {:>12.4e} {builds:>15} {:>13.3} {:>13.5e} {host:>14} {:>10}",
            1,
            dt * a.steps as f64 / seconds,
            obs.contact_number,
            obs.shear_stress,
            fmt_other_load(&load)
        );
        match reference {
            None => reference = Some((rate_ps, obs.shear_stress)),
            Some((r0, s0)) => println!(
                "  {:>7} speed {:.2}x the first row; shear stress differs from it by {:.1e} (relative)",
                "",
                rate_ps / r0,
                ((obs.shear_stress - s0) / s0).abs()
            ),
        }
        if kind == BackendChoice::Gpu {
            #[cfg(feature = "gpu")]
            for &k in a.batch.iter().filter(|&&k| k > 1) {
                let options = NumericsOptions { skin, ..Default::default() };
                let row = batched::run(state, options, k, law, a.time_step_per_period.map(|_| dt), rate, a.warmup, a.steps)?;
                let rate_ps = (k * case.n) as f64 * a.steps as f64 / row.seconds;
                println!(
                    "  {kind:>7} {threads:>7} {k:>5} {:>12.3} {rate_ps:>16.4e} {:>12.4e} {:>15} {:>13.3} {:>13.5e} {:>14.1} {:>10}",
                    row.seconds,
                    dt * a.steps as f64 / row.seconds,
                    row.builds,
                    row.first.contact_number,
                    row.first.shear_stress,
                    row.host_seconds / a.steps as f64 * 1e6,
                    fmt_other_load(&row.load)
                );
                let (r0, _) = reference.expect("the first row");
                println!(
                    "  {:>7} speed {:.2}x the first row, {:.1} MiB of buffers; system 0 (mu = {}) bit-identical to the gpu row alone: {}",
                    "",
                    rate_ps / r0,
                    row.device_bytes as f64 / (1u64 << 20) as f64,
                    law.mu,
                    if batched::same(&row.first, &obs) { "yes" } else { "NO" }
                );
            }
            continue;
        }
        // Bit-level fingerprint of the end state: the engine promises thread-count independence.
        let end = backend.export_state();
        let fingerprint = format!("{:?}{:?}{:?}", end.configuration.positions, end.velocities, end.angular_momenta);
        match &first_fingerprint {
            None => first_fingerprint = Some(fingerprint),
            Some(f) => identical &= *f == fingerprint,
        }
    }
    if a.threads.len() > 1 && a.backend.contains(&BackendChoice::Cpu) {
        println!("  CPU end states bit-identical across thread counts: {}", if identical { "yes" } else { "NO" });
    }
    Ok(())
}

/// The GPU rows of `--batch K`: `K` systems of the packing, system 0 under the benchmark's law and the
/// others a sweep of `mu` about it, advanced in lock step by one set of dispatches.
#[cfg(feature = "gpu")]
mod batched {
    use super::OtherLoad;
    use anyhow::Result;
    use rodpack_engine::gpu::{GpuBatch, GpuOptions};
    use rodpack_engine::prelude::*;
    use std::time::Instant;

    pub struct Row {
        pub seconds: f64,
        pub builds: u64,
        pub host_seconds: f64,
        /// Bytes of the batch's buffers on the device.
        pub device_bytes: u64,
        /// System 0's sample at the end.
        pub first: Observables,
        pub load: Option<OtherLoad>,
    }

    #[allow(clippy::too_many_arguments)]
    pub fn run(
        state: &SystemState,
        numerics: NumericsOptions,
        k: usize,
        law: ContactParameters,
        time_step: Option<f64>,
        rate: f64,
        warmup: u64,
        steps: u64,
    ) -> Result<Row> {
        let batch = GpuBatch::from_states(&vec![state.clone(); k], GpuOptions { numerics, ..Default::default() })?;
        let mut systems: Vec<GpuBackend> = (0..k).map(|s| batch.system(s)).collect();
        for (s, b) in systems.iter_mut().enumerate() {
            b.set_law(ContactParameters { mu: law.mu * (1.0 + 0.1 * s as f64), ..law })?;
            if let Some(dt) = time_step {
                b.set_time_step(dt)?;
            }
            b.set_drive(Drive::Steady { rate });
        }
        let all = |n: u64| (0..k).map(|s| (s, n)).collect::<Vec<_>>();
        batch.advance_each(&all(warmup)).into_iter().collect::<Result<Vec<()>, _>>()?;
        let before = systems[0].counters().neighbour_builds;
        let host_before = systems[0].host_seconds().unwrap_or(0.0);
        let load = OtherLoad::start();
        let t0 = Instant::now();
        batch.advance_each(&all(steps)).into_iter().collect::<Result<Vec<()>, _>>()?;
        let seconds = t0.elapsed().as_secs_f64();
        let builds = systems[0].counters().neighbour_builds - before;
        let host_seconds = systems[0].host_seconds().unwrap_or(0.0) - host_before;
        Ok(Row { seconds, builds, host_seconds, device_bytes: batch.device_bytes(), first: systems[0].observe(), load })
    }

    /// Two samples alike to the bit.
    pub fn same(a: &Observables, b: &Observables) -> bool {
        format!("{a:?}") == format!("{b:?}")
    }
}
