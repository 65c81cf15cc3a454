//! The table of `rodpack bench neighbour` (`rodpack_bench::neighbour`).

use super::{fmt_other_load, fmt_phi, print_machine_and_adapter};
use anyhow::Result;
use rodpack_bench::neighbour::{Measured, NeighbourArgs, NeighbourLine};
use rodpack_engine::select::BackendChoice;

pub fn print(a: &NeighbourArgs, line: NeighbourLine) -> Result<()> {
    match line {
        NeighbourLine::Start { threads, skin } => {
            print_machine_and_adapter(a.backend.contains(&BackendChoice::Gpu))?;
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
        }
        NeighbourLine::Row(r) => {
            let (alpha, phi_s, n) = (r.alpha, fmt_phi(r.phi), r.n);
            match r.measured {
                Measured::Refused(e) => println!("{:>7} {alpha:>6} {phi_s:>8} {n:>7}   refused: {e}", ""),
                Measured::Builds { backend, edge, builds: Err(e) } => {
                    println!("{backend:>7} {alpha:>6} {phi_s:>8} {n:>7} {edge:>9.2}   refused: {e}")
                }
                Measured::Builds { backend, edge, builds: Ok(b) } => println!(
                    "{backend:>7} {alpha:>6} {phi_s:>8} {n:>7} {edge:>9.2} {:>11.3} {:>13.3} {:>14.2}",
                    b.median_ms,
                    b.median_ms * 1e3 / n as f64,
                    b.pairs_per_particle
                ),
            }
        }
        NeighbourLine::End { other_load } => {
            println!(
                "other processes kept {} cores busy on average during this run (0.00: the machine was quiet)",
                fmt_other_load(other_load)
            )
        }
    }
    Ok(())
}
