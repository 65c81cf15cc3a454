//! The table of `rodpack bench pairs` (`rodpack_bench::pairs`): per case and scene, the pair pass in
//! nanoseconds per listed pair, the listed pairs and contacts per rod, and the hash of the slots.

use super::{fmt_other_load, fmt_phi, print_machine_and_adapter};
use anyhow::Result;
use rodpack_bench::pairs::{PairsArgs, PairsLine, Scene};

pub fn print(a: &PairsArgs, line: PairsLine) -> Result<()> {
    match line {
        PairsLine::Start => {
            print_machine_and_adapter(false)?;
            println!(
                "bench pairs: {} timed pair passes per row at fixed state (springs not stretched, no gather); step scene after {} steps of steady shear",
                a.repeats, a.warmup
            );
        }
        PairsLine::Case { case, fire_energy, fire_iterations, relaxed_hash } => {
            println!();
            println!("case alpha {} phi {} N {}", case.alpha, fmt_phi(case.phi), case.n);
            println!("  FIRE: {fire_iterations} iterations, energy {fire_energy:.6e}, relaxed state hash {relaxed_hash:016x}");
            println!(
                "  {:>5} {:>5} {:>7} {:>6} {:>12} {:>10} {:>10} {:>8} {:>12} {:>8} {:>10} {:>16}",
                "scene",
                "skin",
                "threads",
                "kernel",
                "listed/rod",
                "z",
                "apart",
                "ns/pair",
                "cpu ns/pair",
                "seconds",
                "other_load",
                "slots hash"
            );
        }
        PairsLine::Row(r) => {
            let scene = match r.scene {
                Scene::Step => "step",
                Scene::Fire => "fire",
            };
            let kernel = r.kernel.as_str();
            println!(
                "  {scene:>5} {:>5} {:>7} {kernel:>6} {:>12.3} {:>10.3} {:>10.3} {:>8.2} {:>12} {:>8.3} {:>10} {:>16x}",
                r.skin,
                r.threads,
                r.listed_per_rod(),
                r.z(),
                r.apart(),
                r.ns_per_pair,
                r.cpu_ns_per_pair.map(|c| format!("{c:.2}")).unwrap_or_else(|| "n/a".into()),
                r.seconds,
                fmt_other_load(r.other_load),
                r.slots_hash
            );
        }
    }
    Ok(())
}
