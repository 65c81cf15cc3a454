//! # rodpack-bench
//!
//! The benchmarks of `rodpack bench`, as code anyone can rerun: the neighbour-list build against N
//! ([`neighbour`]), particle-steps per second under steady frictional shear ([`step`]), the preparation
//! of a converged frictionless packing ([`prepare`]), and the stiffest modes of stored packings against
//! the default time step ([`modes`]); with each timing, how busy other processes kept the machine
//! ([`other_load`]).
//!
//! Each benchmark is a settings struct (its `rodpack bench` flags: clap's `Args`, so that the binary
//! flattens them and there is one list of them) and a `run` that measures and hands each result, as it
//! comes, to a callback as a typed line (an enum of rows and headings). What a benchmark prints, and how,
//! is the binary's (`crates/rodpack/src/bench`); here nothing is printed.
//!
//! ```
//! use rodpack_bench::neighbour::{self, NeighbourArgs, NeighbourLine};
//! use clap::Parser;
//!
//! #[derive(Parser)]
//! struct Cli {
//!     #[command(flatten)]
//!     args: NeighbourArgs,
//! }
//! let args = Cli::parse_from(["bench", "--alpha", "10", "--n", "500", "--dense-phi", "0.1", "--repeats", "1"]).args;
//! let mut timed = 0;
//! neighbour::run(&args, &mut |line| {
//!     if let NeighbourLine::Row(row) = line {
//!         assert!(matches!(row.measured, neighbour::Measured::Builds { builds: Ok(_), .. }), "{row:?}");
//!         timed += 1;
//!     }
//!     Ok(())
//! })
//! .unwrap();
//! assert_eq!(timed, 2, "a dilute and a dense row");
//! ```
//!
//! What it does not do: keep results (docs/benchmarks.md quotes the tables, with the machine they came
//! from), or read stores (`modes` measures packing states the caller reads, by `rodpack-campaign`).

pub mod modes;
pub mod neighbour;
pub mod other_load;
pub mod pairs;
pub mod prepare;
pub mod step;

use rodpack_engine::prelude::{SystemState, Vec3};

/// The CPU pair pass's kernel, as a flag (`--kernel`): the lanes (the default) or the scalar reference.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum KernelChoice {
    #[default]
    Lanes,
    Scalar,
}

impl KernelChoice {
    /// The flag's spelling (`lanes`, `scalar`), for tables.
    pub fn as_str(self) -> &'static str {
        match self {
            KernelChoice::Lanes => "lanes",
            KernelChoice::Scalar => "scalar",
        }
    }
}

impl From<KernelChoice> for rodpack_engine::cpu::PairKernel {
    fn from(k: KernelChoice) -> Self {
        match k {
            KernelChoice::Lanes => Self::Lanes,
            KernelChoice::Scalar => Self::Scalar,
        }
    }
}

/// Where a benchmark's lines go, in the order they come; an error from it ends the benchmark.
pub type Emit<'a, L> = &'a mut dyn FnMut(L) -> anyhow::Result<()>;

/// A 64-bit FNV-1a hash of the bits of a state's dynamics: positions, axes, velocities, angular momenta,
/// image counts, time and step, every contact's pair, spring, reference overlap, forces and torques, and
/// the energy accumulators. Two runs that print the same hash computed the same bits (up to a collision).
pub fn state_hash(s: &SystemState) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut word = |w: u64| {
        for b in w.to_le_bytes() {
            h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
    };
    let vec = |v: &Vec3, word: &mut dyn FnMut(u64)| {
        word(v.x.to_bits());
        word(v.y.to_bits());
        word(v.z.to_bits());
    };
    let c = &s.configuration;
    for v in c.positions.iter().chain(&c.axes).chain(&s.velocities).chain(&s.angular_momenta) {
        vec(v, &mut word);
    }
    for &k in &s.y_images {
        word(k as u64);
    }
    word(s.time.to_bits());
    word(s.step);
    for e in &s.contacts {
        word(((e.i as u64) << 32) | e.j as u64);
        for v in [&e.spring, &e.force, &e.tangential_force, &e.torque_i, &e.torque_j] {
            vec(v, &mut word);
        }
        word(e.reference_overlap.to_bits());
        word(e.sliding as u64 | (e.in_contact as u64) << 1);
    }
    let en = &s.energy;
    for x in [en.work, en.viscous_dissipation, en.coulomb_dissipation, en.reference_potential, en.reference_kinetic] {
        word(x.to_bits());
    }
    h
}

/// The median of `v` (the mean of the middle two for an even count).
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

/// Worker threads of the CPU backend for a `--threads` flag (0: rayon's default, all cores).
pub fn cpu_threads(threads: usize) -> usize {
    if threads == 0 {
        rayon::current_num_threads()
    } else {
        threads
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_of_odd_and_even_counts() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), 2.5);
    }
}
