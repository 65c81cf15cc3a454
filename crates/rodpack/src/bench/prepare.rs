//! The table of `rodpack bench prepare` (`rodpack_bench::prepare`): a row per preparation, with FIRE's
//! progress between them where `--trace-seconds` asks for it.

use super::{fmt_other_load, fmt_phi, print_machine_and_adapter};
use anyhow::Result;
use rodpack_bench::prepare::{PrepareArgs, PrepareLine, PrepareRow};
use rodpack_engine::select::BackendChoice;

pub fn print(a: &PrepareArgs, line: PrepareLine) -> Result<()> {
    match line {
        PrepareLine::Start { threads, skin } => {
            print_machine_and_adapter(a.backend == BackendChoice::Gpu)?;
            print_legend(a, threads, skin);
        }
        PrepareLine::Trace(t) => println!(
            "    {:>8.1} s  {} iteration {:>8}  max force {:.3e}  max torque/(l/2) {:.3e}  energy {:.6e}",
            t.seconds, t.protocol, t.fire.iteration, t.fire.max_force, t.fire.max_torque_over_half_length, t.fire.energy
        ),
        PrepareLine::Row(r) => print_row(&r),
    }
    Ok(())
}

fn print_legend(a: &PrepareArgs, threads: usize, skin: f64) {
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
    if !a.pressure.is_empty() {
        println!("  --pressure: a search from the case's phi to each target (phi: the start's; the result names the phi reached)");
    }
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
}

fn print_row(row: &PrepareRow) {
    let (r, seconds) = (&row.result, row.seconds);
    let result = if r.fire.converged {
        format!("converged{}", if r.jammed { ", jammed" } else { ", below jamming" })
    } else {
        format!("not converged after {seconds:.0} s ({})", r.fire.stop_reason().as_deref().unwrap_or("?"))
    };
    let search = r.pressure_search.as_ref().map_or_else(String::new, |s| {
        let how = match (&s.stop, s.converged) {
            (_, true) => "reached".to_string(),
            (Some(why), false) => format!("not reached ({why})"),
            (None, false) => "not reached".to_string(),
        };
        format!("; pressure target {:e} {how} after {} rescales, at phi {:.6}", s.target, s.rescales(), r.volume_fraction())
    });
    println!(
        "{:>5} {:>6} {:>6} {:>5.2} {:>8} {:>4} {:>8.0e} {seconds:>8.1} {:>10} {:>6} {:>7} {:>10.2e} {:>6.3} {:>6.3} {:>10.3e} {:>8.4} {:>6}  {result}{search}{}",
        row.alpha,
        fmt_phi(row.phi),
        row.n,
        row.phi * row.alpha,
        format!("{:?}", row.start).to_lowercase(),
        row.seed,
        row.tolerance,
        r.cost.steps,
        r.fire.iterations,
        row.neighbour_builds,
        row.residual(),
        r.contact_number,
        r.contact_number_without_rattlers,
        r.pressure,
        r.rattlers as f64 / row.n as f64,
        fmt_other_load(row.other_load),
        row.cpu_seconds.map(|c| format!("; cpu {c:.1} s")).unwrap_or_default()
    );
}
