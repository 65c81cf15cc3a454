//! `rodpack stability`: the stability suite (crates/protocols/src/stability.rs, docs/stability.md) at any
//! size, on either backend, as a table.

use crate::machine::{gpu_adapter_line, print_machine};
use anyhow::{bail, Result};
use rodpack_engine::prelude::*;
use rodpack_engine::select::new_backend;
use rodpack_protocols::stability::{run_case, Outcome, BUDGET_BOUND, CASES};
use std::time::Instant;

pub fn run(scale: usize, backend: BackendChoice) -> Result<()> {
    match backend {
        BackendChoice::Cpu => {}
        BackendChoice::Gpu => println!("{}", gpu_adapter_line(false)?),
        BackendChoice::Auto => bail!("--backend auto: accepted are cpu and gpu"),
    }
    print_machine();
    println!("stability suite at scale {scale} on the {backend} backend: a case passes when it finishes with |budget residual| <= {BUDGET_BOUND:e}");
    println!("(without a non-finite number) or is refused before its first step, as the case expects\n");
    println!(
        "{:<24} {:>7} {:>8} {:>8} {:>10} {:>9} {:>9} {:>8} {:>6}  what",
        "case", "expects", "outcome", "seconds", "residual", "overlap", "dt/limit", "strain", "pass"
    );
    let make = |c: Configuration| new_backend(backend, c, ContactParameters::elastic(), CpuOptions::default());
    let mut failed = 0;
    for case in CASES {
        let t0 = Instant::now();
        let outcome = run_case(case, scale, &make);
        let seconds = t0.elapsed().as_secs_f64();
        let pass = outcome.passes(case.expect);
        failed += usize::from(!pass);
        let expects = format!("{:?}", case.expect).to_lowercase();
        match &outcome {
            Outcome::Finished { budget_residual, max_overlap_ratio, time_step_over_network_limit, final_strain, .. } => println!(
                "{:<24} {expects:>7} {:>8} {seconds:>8.2} {budget_residual:>10.2e} {max_overlap_ratio:>9.3} {time_step_over_network_limit:>9.3} {final_strain:>8.4} {:>6}  {}",
                case.name, "finished", if pass { "yes" } else { "NO" }, case.what
            ),
            Outcome::Refused(why) | Outcome::Failed(why) => {
                let word = if matches!(outcome, Outcome::Refused(_)) { "refused" } else { "failed" };
                println!("{:<24} {expects:>7} {word:>8} {seconds:>8.2} {:>10} {:>9} {:>9} {:>8} {:>6}  {}", case.name, "-", "-", "-", "-", if pass { "yes" } else { "NO" }, case.what);
                println!("{:<24}   why: {why}", "");
            }
        }
    }
    if failed > 0 {
        bail!("{failed} case(s) did not pass");
    }
    println!("\nall {} cases passed", CASES.len());
    Ok(())
}
