//! `rodpack bench prepare`: wall time, CPU time, FIRE iterations and neighbour builds to a converged
//! frictionless packing, and the packing reached (`z`, pressure, rattlers), by the preparation protocol
//! the campaigns run (`rodpack_protocols::prepare::prepare_packing`).

use super::fmt_phi;
use super::other_load::{fmt_other_load, OtherLoad};
use crate::machine::{gpu_adapter_line, print_machine};
use anyhow::{bail, Context, Result};
use clap::Args;
use rodpack_engine::boundary::BoxRule;
use rodpack_engine::packing::smallest_admitted_even_n;
use rodpack_engine::prelude::*;
use rodpack_engine::select::backend_from_state;
use rodpack_protocols::prepare::{prepare_packing, PrepareSpec, Start};
use std::time::Instant;

#[derive(Args, Debug)]
pub struct PrepareArgs {
    /// Cases as ALPHA:PHI (N: `--n` for alpha up to 10, else the smallest N the box rule admits).
    #[arg(long, value_delimiter = ',', default_value = "10:0.44,10:0.48,40:0.11,40:0.14")]
    case: Vec<String>,
    /// Number of rods where the box admits it; otherwise the smallest even N the box rule admits (what a
    /// campaign's `n: auto` takes).
    #[arg(long, default_value_t = 2300)]
    n: usize,
    /// The rods the box edge is checked against: longest_rods (the default) or small_rods.
    #[arg(long, default_value = "longest_rods")]
    box_rule: BoxRule,
    /// FIRE force tolerances (each a separate preparation).
    #[arg(long, value_delimiter = ',', default_value = "1e-6,1e-9")]
    tolerance: Vec<f64>,
    /// Start protocols: random (FIRE from uniformly random rods at the final phi: the campaigns' default),
    /// compress (random sequential addition at a low phi, then compression in steps with FIRE between them).
    #[arg(long, value_delimiter = ',', default_value = "random")]
    start: Vec<StartChoice>,
    /// Seeds (each a separate preparation).
    #[arg(long, value_delimiter = ',', default_value = "1")]
    seed: Vec<u64>,
    /// Wall seconds allowed per preparation; a case past it is reported as not converged, with its residual.
    #[arg(long, default_value_t = 1500.0)]
    time_limit: f64,
    /// Worker threads of the CPU backend (0: rayon's default, all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Backend: cpu or gpu.
    #[arg(long, default_value = "cpu")]
    backend: BackendChoice,
    /// FIRE settings other than the defaults, as KEY=VALUE (dt_start, dt_max, n_delay, f_inc, f_dec,
    /// alpha_start, f_alpha, skin, max_iterations, rotational_inertia, stall_iterations), to compare them.
    #[arg(long, value_delimiter = ',')]
    fire: Vec<String>,
    /// Print FIRE's progress (at most one line every this many seconds; 0: never).
    #[arg(long, default_value_t = 0.0)]
    trace_seconds: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum StartChoice {
    Random,
    Compress,
}

impl StartChoice {
    fn start(self) -> Start {
        match self {
            StartChoice::Random => Start::Random,
            StartChoice::Compress => Start::default_compression(),
        }
    }
}

/// The default FIRE options with the `--fire` settings.
fn fire_options(settings: &[String]) -> Result<FireOptions> {
    let mut o = FireOptions::preparation();
    for s in settings {
        let (k, v) = s.split_once('=').with_context(|| format!("--fire {s}: expected KEY=VALUE, e.g. dt_max=1.0"))?;
        let x: f64 = v.trim().parse().with_context(|| format!("--fire {s}: {v:?} is not a number"))?;
        match k.trim() {
            "dt_start" => o.dt_start = x,
            "dt_max" => o.dt_max = x,
            "n_delay" => o.n_delay = x as u32,
            "f_inc" => o.f_inc = x,
            "f_dec" => o.f_dec = x,
            "alpha_start" => o.alpha_start = x,
            "f_alpha" => o.f_alpha = x,
            "skin" => o.skin = Some(x),
            "max_iterations" => o.max_iterations = x as u64,
            "rotational_inertia" => o.rotational_inertia = x,
            "stall_iterations" => o.stall_iterations = x as u64,
            other => bail!("--fire {s}: `{other}` is not a setting (dt_start, dt_max, n_delay, f_inc, f_dec, alpha_start, f_alpha, skin, max_iterations, rotational_inertia, stall_iterations)"),
        }
    }
    Ok(o)
}

fn parse_case(s: &str) -> Result<(f64, f64)> {
    let (a, p) = s.split_once(':').with_context(|| format!("--case {s}: expected ALPHA:PHI, e.g. 10:0.44"))?;
    let alpha = a.trim().parse().with_context(|| format!("--case {s}: alpha {a:?} is not a number"))?;
    let phi = p.trim().parse().with_context(|| format!("--case {s}: phi {p:?} is not a number"))?;
    Ok((alpha, phi))
}

pub fn run(a: &PrepareArgs) -> Result<()> {
    if a.tolerance.is_empty() || a.tolerance.iter().any(|t| !(*t > 0.0)) {
        bail!("--tolerance needs positive values");
    }
    if !(a.time_limit > 0.0) {
        bail!("--time-limit must be positive seconds");
    }
    if a.backend == BackendChoice::Auto {
        bail!("--backend auto: accepted are cpu and gpu");
    }
    let skin = DEFAULT_SKIN;
    let fire_base = fire_options(&a.fire)?;
    print_machine();
    if a.backend == BackendChoice::Gpu {
        println!("{}", gpu_adapter_line(true)?);
    }
    let cpu = CpuOptions { threads: a.threads, numerics: NumericsOptions { skin, box_rule: a.box_rule, ..Default::default() } };
    let threads = if a.threads == 0 { rayon::current_num_threads() } else { a.threads };
    println!(
        "bench prepare: backend {}, {threads} thread(s), skin {skin}, box rule {}, time limit {} s per preparation",
        a.backend.as_str(),
        a.box_rule.as_str(),
        a.time_limit
    );
    if !a.fire.is_empty() {
        println!("  FIRE settings: {}", a.fire.join(", "));
    }
    for s in &a.start {
        println!("  start {:?}: {}", s, s.start().describe());
    }
    println!("  z: contacts per rod; z_nr: without rattlers; rattlers: fraction of rods with fewer than 6 contacts");
    println!("  iterations: FIRE iterations of all minimisations; final: of the last one (at the final phi)");
    println!("  seconds: wall; cpu: CPU seconds of this process; other: cores kept busy by other processes");
    println!();
    println!(
        "{:>5} {:>6} {:>6} {:>5} {:>8} {:>4} {:>8} {:>8} {:>10} {:>6} {:>7} {:>10} {:>6} {:>6} {:>10} {:>8} {:>6}  result",
        "alpha",
        "phi",
        "N",
        "phiA",
        "start",
        "seed",
        "tol",
        "seconds",
        "iterations",
        "final",
        "builds",
        "residual",
        "z",
        "z_nr",
        "pressure",
        "rattlers",
        "other"
    );
    for case in &a.case {
        let (alpha, phi) = parse_case(case)?;
        let n = smallest_admitted_even_n(alpha, phi, skin, a.box_rule, a.n)?;
        for &seed in &a.seed {
            for &start_choice in &a.start {
                for &tol in &a.tolerance {
                    let fire = FireOptions { force_tolerance: tol, max_seconds: Some(a.time_limit), ..fire_base };
                    let spec =
                        PrepareSpec { fire, start: start_choice.start(), box_rule: a.box_rule, ..PrepareSpec::new(n, alpha, phi, seed) };
                    let initial = spec.initial_configuration()?;
                    let load = OtherLoad::start();
                    let t0 = Instant::now();
                    let start_state = CpuBackend::new(initial, ContactParameters::elastic(), cpu)?.export_state();
                    let mut b = backend_from_state(a.backend, &start_state, cpu)?;
                    let builds0 = b.counters().neighbour_builds;
                    let mut last_trace = None::<Instant>;
                    let trace = a.trace_seconds;
                    let r = prepare_packing(&mut *b, &spec, &mut |p| {
                        let Some(m) = p.minimisation else { return };
                        if trace > 0.0 && last_trace.is_none_or(|t| t.elapsed().as_secs_f64() >= trace) {
                            last_trace = Some(Instant::now());
                            println!(
                                "    {:>8.1} s  {} iteration {:>8}  max force {:.3e}  max torque/(l/2) {:.3e}  energy {:.6e}",
                                t0.elapsed().as_secs_f64(),
                                p.protocol,
                                m.iteration,
                                m.max_force,
                                m.max_torque_over_half_length,
                                m.energy
                            );
                        }
                    })?;
                    let seconds = t0.elapsed().as_secs_f64();
                    let cpu_s = load.as_ref().and_then(OtherLoad::own_seconds);
                    let builds = b.counters().neighbour_builds - builds0;
                    let residual = r.fire.max_force.max(r.fire.max_torque_over_half_length);
                    let result = if r.fire.converged {
                        format!("converged{}", if r.jammed { ", jammed" } else { ", below jamming" })
                    } else {
                        format!("not converged after {seconds:.0} s ({})", r.fire.stop_reason.as_deref().unwrap_or("?"))
                    };
                    println!(
                        "{alpha:>5} {:>6} {n:>6} {:>5.2} {:>8} {seed:>4} {tol:>8.0e} {seconds:>8.1} {:>10} {:>6} {builds:>7} {residual:>10.2e} {:>6.3} {:>6.3} {:>10.3e} {:>8.4} {:>6}  {result}{}",
                        fmt_phi(phi),
                        phi * alpha,
                        format!("{start_choice:?}").to_lowercase(),
                        r.cost.steps,
                        r.fire.iterations,
                        r.contact_number,
                        r.contact_number_without_rattlers,
                        r.pressure,
                        r.rattlers as f64 / n as f64,
                        fmt_other_load(&load),
                        cpu_s.map(|c| format!("; cpu {c:.1} s")).unwrap_or_default()
                    );
                }
            }
        }
    }
    Ok(())
}
