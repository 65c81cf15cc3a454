//! `rodpack bench`: benchmarks in the repository that anyone can rerun. The measuring is in
//! `rodpack-bench`, which hands each result over as a typed line; here each is printed as a table row.
//! Each prints the machine it ran on and how busy other processes kept it, beside its table. One file per
//! benchmark; a new one is a variant of [`Bench`], a module of `rodpack-bench` and its printer here.

mod modes;
mod modulus;
mod neighbour;
mod pairs;
mod prepare;
mod step;

use anyhow::Result;
use clap::Subcommand;

#[derive(Subcommand, Debug)]
pub enum Bench {
    /// Neighbour-list build time against N, at a dilute and a dense volume fraction per aspect ratio.
    Neighbour(rodpack_bench::neighbour::NeighbourArgs),
    /// Particle-steps per second of a relaxed packing under steady frictional shear.
    Step(rodpack_bench::step::StepArgs),
    /// The CPU pair pass alone: nanoseconds per listed pair, and how many listed pairs are in contact.
    Pairs(rodpack_bench::pairs::PairsArgs),
    /// Wall time, iterations and neighbour builds to a converged frictionless packing, and its z, pressure
    /// and rattlers.
    Prepare(rodpack_bench::prepare::PrepareArgs),
    /// The stiffest modes of the packings in a store, and the stability limit against the default step.
    Modes(modes::ModesArgs),
    /// The frictionless shear modulus g_0 of the packings in a store by linear response (no strain step).
    Modulus(modulus::ModulusArgs),
}

pub fn run(bench: &Bench) -> Result<()> {
    match bench {
        Bench::Neighbour(a) => rodpack_bench::neighbour::run(a, &mut |line| neighbour::print(a, line)),
        Bench::Step(a) => {
            let mut tsv = a.tsv.as_deref().map(step::Tsv::open).transpose()?;
            rodpack_bench::step::run(a, &mut |line| {
                if let Some(t) = tsv.as_mut() {
                    t.see(a, &line)?;
                }
                step::print(a, line)
            })
        }
        Bench::Pairs(a) => rodpack_bench::pairs::run(a, &mut |line| pairs::print(a, line)),
        Bench::Prepare(a) => rodpack_bench::prepare::run(a, &mut |line| prepare::print(a, line)),
        Bench::Modes(a) => modes::run(a),
        Bench::Modulus(a) => modulus::run(a),
    }
}

/// A volume fraction with at least two significant digits shown (`0.10`, `0.0063`).
fn fmt_phi(phi: f64) -> String {
    let decimals = (1 - phi.log10().floor() as i32).max(2) as usize;
    format!("{phi:.decimals$}")
}

/// Cores kept busy by other processes, for a table (`n/a` where `/proc` is missing).
fn fmt_other_load(cores: Option<f64>) -> String {
    match cores {
        Some(c) => format!("{c:.2}"),
        None => "n/a".into(),
    }
}

/// The machine line, and the GPU adapter's where `gpu` (opened now, so that a command is refused at once).
fn print_machine_and_adapter(gpu: bool) -> Result<()> {
    crate::machine::print_machine();
    if gpu {
        println!("{}", crate::machine::gpu_adapter_line(true)?);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn volume_fractions_show_two_significant_digits_at_least() {
        assert_eq!(fmt_phi(0.1), "0.10");
        assert_eq!(fmt_phi(0.0063), "0.0063");
        assert_eq!(fmt_phi(0.45), "0.45");
    }
}
