//! Sample schedules: logarithmic in strain merged with linear, so a stress-strain curve looks right on
//! log and on linear axes.

use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StrainSampling {
    /// First logarithmic sample.
    pub smallest_strain: Real,
    /// Logarithmic samples per decade of strain.
    pub per_decade: u32,
    /// Equally spaced samples up to the final strain.
    pub linear: u32,
}

impl Default for StrainSampling {
    fn default() -> Self {
        StrainSampling { smallest_strain: 1e-6, per_decade: 10, linear: 20 }
    }
}

/// Sample strains in `(0, final_strain]`, ascending, without duplicates.
pub fn strain_schedule(final_strain: Real, s: &StrainSampling) -> Vec<Real> {
    let mut out = Vec::new();
    if s.per_decade > 0 && s.smallest_strain > 0.0 && s.smallest_strain < final_strain {
        let decades = (final_strain / s.smallest_strain).log10();
        let n = (decades * s.per_decade as Real).floor() as u32;
        out.extend((0..=n).map(|k| s.smallest_strain * (10.0 as Real).powf(k as Real / s.per_decade as Real)));
    }
    out.extend((1..=s.linear.max(1)).map(|k| final_strain * k as Real / s.linear.max(1) as Real));
    out.sort_by(|a, b| a.total_cmp(b));
    out.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs());
    out
}

/// The step (since the start, at least 1) nearest `strain`, `strain_per_step` the rate times the time step.
pub fn step_of(strain: Real, strain_per_step: Real) -> u64 {
    ((strain / strain_per_step).round() as u64).max(1)
}

/// The step counts (from the start of the protocol) at which strains are reached with `strain_per_step`,
/// rounded to the nearest step, at least 1, strictly increasing.
pub fn sample_steps(strains: &[Real], strain_per_step: Real) -> Vec<u64> {
    let mut out: Vec<u64> = Vec::with_capacity(strains.len());
    for &g in strains {
        let k = step_of(g, strain_per_step);
        if out.last().is_none_or(|&last| k > last) {
            out.push(k);
        }
    }
    out
}

/// `per_decade` strains in every decade, on the decades (`1e-4, 1e-3, ...` for one a decade), from
/// `smallest` to `largest` inclusive: where snapshots are kept with `snapshots_per_decade`.
pub fn strains_per_decade(smallest: Real, largest: Real, per_decade: u32) -> Vec<Real> {
    if per_decade == 0 || !(smallest > 0.0 && largest >= smallest) {
        return Vec::new();
    }
    let k = per_decade as Real;
    // a hair inside each end, so that an end on a decade (1e-3 from log10 = -2.9999999999999996) is kept
    let (first, last) = ((k * smallest.log10() - 1e-9).ceil() as i64, (k * largest.log10() + 1e-9).floor() as i64);
    (first..=last).map(|j| (10.0 as Real).powf(j as Real / k)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_and_linear_samples_are_merged_in_order() {
        let s = strain_schedule(1e-2, &StrainSampling { smallest_strain: 1e-5, per_decade: 2, linear: 4 });
        assert!(s.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(s.len(), 7 + 4 - 1, "{s:?}"); // 1e-2 appears in both
        assert!((s[0] - 1e-5).abs() < 1e-18 && (s.last().unwrap() - 1e-2).abs() < 1e-15);
        let steps = sample_steps(&s, 1e-5);
        assert_eq!(steps[0], 1);
        assert!(steps.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn strains_per_decade_stand_on_the_decades_and_keep_both_ends() {
        assert_eq!(strains_per_decade(1e-5, 1e-2, 1), vec![1e-5, 1e-4, 1e-3, 1e-2]);
        let two = strains_per_decade(2e-4, 0.05, 2);
        assert_eq!(two.len(), 5, "{two:?}"); // 10^-3.5, 1e-3, 10^-2.5, 1e-2, 10^-1.5
        assert!((two[0] / 10f64.powf(-3.5) - 1.0).abs() < 1e-12 && two[1] == 1e-3);
        assert!(strains_per_decade(1e-3, 1e-4, 3).is_empty() && strains_per_decade(1e-5, 1e-3, 0).is_empty());
    }
}
