//! The tables of `rodpack bench step` (`rodpack_bench::step`): per case, its packing's relaxation, the
//! step it is timed at, and a row per backend, thread count and batch.

use super::{fmt_other_load, fmt_phi, print_machine_and_adapter};
use anyhow::{Context, Result};
use rodpack_bench::step::{Relaxation, StepArgs, StepCase, StepLine, StepRow, TimedStep};
use rodpack_engine::select::BackendChoice;
use std::io::Write;
use std::path::Path;

/// `--tsv`: every row appended to a tab-separated file, with its case and step, as the row is timed.
pub struct Tsv {
    file: std::fs::File,
    case: Option<StepCase>,
    dt: f64,
}

impl Tsv {
    /// The columns, in order: `batch` systems advanced together (1: the backend alone), `time_per_s`
    /// simulated time per wall second, `rod_time_per_s` that times the rods of all systems (the figure to
    /// compare between codes at different `n`), `z` contacts per rod (of system 0).
    pub const HEADER: &'static str = "code\tn\talpha\tphi\tbackend\tthreads\tbatch\tkernel\tdt\tsteps\tseconds\tsteps_per_s\ttime_per_s\trod_time_per_s\tz\tother_load\tend_hash";

    pub fn open(path: &Path) -> Result<Self> {
        let new = std::fs::metadata(path).map(|m| m.len() == 0).unwrap_or(true);
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .with_context(|| format!("--tsv {}: cannot open it for appending", path.display()))?;
        if new {
            writeln!(file, "{}", Self::HEADER)?;
        }
        Ok(Self { file, case: None, dt: f64::NAN })
    }

    pub fn see(&mut self, a: &StepArgs, line: &StepLine) -> Result<()> {
        match line {
            StepLine::Case { case, .. } => self.case = Some(case.clone()),
            StepLine::Timing(t) => self.dt = t.dt,
            StepLine::Row(r) => self.row(a, r)?,
            StepLine::BatchRow(b) => self.row(a, &b.row)?,
            _ => {}
        }
        Ok(())
    }

    fn row(&mut self, a: &StepArgs, r: &StepRow) -> Result<()> {
        let case = self.case.as_ref().context("bench step: a row before its case")?;
        writeln!(
            self.file,
            "rodpack\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{:.6}\t{}\t{:.4}\t{:.2}\t{:.4}\t{:.5e}\t{:.3}\t{}\t{:x}",
            case.n,
            case.alpha,
            case.phi,
            r.backend,
            r.threads,
            r.batch,
            if r.backend == BackendChoice::Cpu { a.kernel.as_str() } else { "-" },
            self.dt,
            a.steps,
            r.seconds,
            a.steps as f64 / r.seconds,
            r.time_per_second,
            r.time_per_second * (case.n * r.batch) as f64,
            r.contacts_per_rod,
            fmt_other_load(r.other_load),
            r.end_hash
        )?;
        Ok(())
    }
}

pub fn print(a: &StepArgs, line: StepLine) -> Result<()> {
    match line {
        StepLine::Start => print_machine_and_adapter(a.backend.contains(&BackendChoice::Gpu))?,
        StepLine::Conditions { skin, seed, law, rate, warmup, steps } => {
            println!(
                "bench step: skin {skin}, seed {seed}, law standard(mu = 0.5) {law:?}, drive steady rate {rate:e}, {warmup} warm-up + {steps} timed steps"
            );
        }
        StepLine::Case { case, box_edge } => {
            println!();
            println!("case alpha {} phi {} N {}", case.alpha, fmt_phi(case.phi), case.n);
            if let Some(note) = &case.note {
                println!("  {note}");
            }
            println!("  box edge {box_edge:.3}");
        }
        StepLine::Relaxed(r) => print_relaxation(&r),
        StepLine::Timing(t) => {
            print_timed_step(&t);
            print_header();
        }
        StepLine::Row(row) => {
            print_row(&row);
            if let Some(f) = row.against_first {
                println!(
                    "  {:>7} speed {:.2}x the first row; shear stress differs from it by {:.1e} (relative)",
                    "", f.speed, f.relative_stress_difference
                );
            }
        }
        StepLine::BatchRow(b) => {
            print_row(&b.row);
            println!(
                "  {:>7} speed {:.2}x the first row, {:.1} MiB of buffers; system 0 (mu = {}) bit-identical to the gpu row alone: {}",
                "",
                b.speed,
                b.device_bytes as f64 / (1u64 << 20) as f64,
                b.mu,
                yes_no(b.same_as_alone)
            );
        }
        StepLine::CaseEnd { cpu_bit_identical } => {
            if let Some(same) = cpu_bit_identical {
                println!("  CPU end states bit-identical across thread counts: {}", yes_no(same));
            }
            println!("  (other_load: cores kept busy by other processes during the timed steps; 0.00: the machine was quiet)");
        }
    }
    Ok(())
}

fn yes_no(yes: bool) -> &'static str {
    if yes {
        "yes"
    } else {
        "NO"
    }
}

fn print_relaxation(r: &Relaxation) {
    let f = &r.report;
    println!(
        "  FIRE (tolerance {:e}, max {} iterations, {} threads): {} iterations ({} neighbour builds) in {:.1} s, energy {:.6e}, max force {:.3e}, max torque/(l/2) {:.3e}: {}",
        r.fire.force_tolerance,
        r.fire.max_iterations,
        r.threads,
        f.iterations,
        r.neighbour_builds,
        r.seconds,
        f.energy,
        f.max_force,
        f.max_torque_over_half_length,
        if f.converged {
            "converged".to_string()
        } else {
            format!("partially relaxed (not converged: {})", f.stop_reason().as_deref().unwrap_or("iteration limit"))
        }
    );
    println!("  relaxed state hash {:016x}", r.state_hash);
}

fn print_timed_step(t: &TimedStep) {
    let (modes, default, dt) = (&t.modes, t.default, t.dt);
    println!(
        "  contact network: omega_max^2 {:.4}, gamma_max {:.4}, stability limit {:.5}; default step {default:.5}; timed step {dt:.5} ({:.1} steps per stiffest period, {:.3} of the limit)",
        modes.stiffness,
        modes.damping,
        modes.stability_limit(),
        modes.steps_per_period(dt),
        dt / modes.stability_limit()
    );
}

fn print_header() {
    println!(
        "  {:>7} {:>7} {:>5} {:>12} {:>16} {:>12} {:>15} {:>13} {:>13} {:>14} {:>10} {:>16}",
        "backend",
        "threads",
        "batch",
        "seconds",
        "particle-steps/s",
        "time/s",
        "builds(timed)",
        "contacts/rod",
        "shear_stress",
        "host us/step",
        "other_load",
        "end hash"
    );
}

fn print_row(r: &StepRow) {
    let host = r.host_us_per_step.map(|h| format!("{h:.1}")).unwrap_or_else(|| "-".into());
    println!(
        "  {:>7} {:>7} {:>5} {:>12.3} {:>16.4e} {:>12.4e} {:>15} {:>13.3} {:>13.5e} {host:>14} {:>10} {:>16x}",
        r.backend,
        r.threads,
        r.batch,
        r.seconds,
        r.particle_steps_per_second,
        r.time_per_second,
        r.builds,
        r.contacts_per_rod,
        r.shear_stress,
        fmt_other_load(r.other_load),
        r.end_hash
    );
}
