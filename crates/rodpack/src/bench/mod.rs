//! `rodpack bench`: benchmarks in the repository that anyone can rerun. Each prints the machine it ran on
//! and how busy other processes kept it, beside its table. One file per benchmark; a new one is a variant
//! of [`Bench`] and a file here.

mod modes;
mod neighbour;
mod other_load;
mod prepare;
mod step;

use anyhow::Result;
use clap::Subcommand;

#[derive(Subcommand, Debug)]
pub enum Bench {
    /// Neighbour-list build time against N, at a dilute and a dense volume fraction per aspect ratio.
    Neighbour(neighbour::NeighbourArgs),
    /// Particle-steps per second of a relaxed packing under steady frictional shear.
    Step(step::StepArgs),
    /// Wall time, iterations and neighbour builds to a converged frictionless packing, and its z, pressure
    /// and rattlers.
    Prepare(prepare::PrepareArgs),
    /// The stiffest modes of the packings in a store, and the stability limit against the default step.
    Modes(modes::ModesArgs),
}

pub fn run(bench: &Bench) -> Result<()> {
    match bench {
        Bench::Neighbour(a) => neighbour::run(a),
        Bench::Step(a) => step::run(a),
        Bench::Prepare(a) => prepare::run(a),
        Bench::Modes(a) => modes::run(a),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

/// A volume fraction with at least two significant digits shown (`0.10`, `0.0063`).
fn fmt_phi(phi: f64) -> String {
    let decimals = (1 - phi.log10().floor() as i32).max(2) as usize;
    format!("{phi:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_of_odd_and_even_counts() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), 2.5);
    }

    #[test]
    fn volume_fractions_show_two_significant_digits_at_least() {
        assert_eq!(fmt_phi(0.1), "0.10");
        assert_eq!(fmt_phi(0.0063), "0.0063");
        assert_eq!(fmt_phi(0.45), "0.45");
    }
}
