//! Analysis of stress-strain data: the linear modulus, the secant modulus, the crossover strain, and the
//! first harmonic and loop area of an oscillation. Plain functions of plain numbers.

use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};

/// A least-squares slope of `sigma - sigma(0)` against strain, through the origin, over a window.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModulusFit {
    pub modulus: Real,
    pub window: (Real, Real),
    pub points: usize,
    /// Root-mean-square deviation of the points from the fitted line, over the modulus times the window's end.
    pub relative_rms: Real,
}

/// `g` from the points with strain in `window` (inclusive). `None` with fewer than two points.
pub fn linear_modulus(strain: &[Real], stress_change: &[Real], window: (Real, Real)) -> Option<ModulusFit> {
    let pts: Vec<(Real, Real)> =
        strain.iter().zip(stress_change).filter(|(g, _)| **g >= window.0 && **g <= window.1).map(|(g, s)| (*g, *s)).collect();
    if pts.len() < 2 {
        return None;
    }
    let sxx: Real = pts.iter().map(|(g, _)| g * g).sum();
    let sxy: Real = pts.iter().map(|(g, s)| g * s).sum();
    let modulus = sxy / sxx;
    let rms = (pts.iter().map(|(g, s)| (s - modulus * g).powi(2)).sum::<Real>() / pts.len() as Real).sqrt();
    Some(ModulusFit { modulus, window, points: pts.len(), relative_rms: rms / (modulus.abs() * window.1) })
}

/// The default window: the smallest decade of strain (from the first positive strain) with at least
/// `min_points` samples.
pub fn default_window(strain: &[Real], min_points: usize) -> Option<(Real, Real)> {
    let positive: Vec<Real> = strain.iter().copied().filter(|g| *g > 0.0).collect();
    positive.iter().find_map(|&lo| {
        let hi = 10.0 * lo;
        (positive.iter().filter(|g| **g >= lo && **g <= hi * (1.0 + 1e-12)).count() >= min_points).then_some((lo, hi * (1.0 + 1e-12)))
    })
}

/// `(sigma - sigma(0)) / gamma` at every sample with positive strain (`NaN` at zero strain).
pub fn secant_moduli(strain: &[Real], stress_change: &[Real]) -> Vec<Real> {
    strain.iter().zip(stress_change).map(|(g, s)| if *g > 0.0 { s / g } else { Real::NAN }).collect()
}

/// The strain where the secant modulus has fallen halfway, in log, from `small` to `large`
/// (log-linear interpolation between samples). `None` if it never gets there or the values are not positive.
pub fn crossover_strain(strain: &[Real], secant: &[Real], small: Real, large: Real) -> Option<Real> {
    if !(small > 0.0 && large > 0.0 && large < small) {
        return None;
    }
    let target = (small * large).sqrt();
    let pts: Vec<(Real, Real)> = strain.iter().zip(secant).filter(|(g, s)| **g > 0.0 && **s > 0.0).map(|(g, s)| (*g, *s)).collect();
    pts.windows(2).find_map(|w| {
        let ((g0, s0), (g1, s1)) = (w[0], w[1]);
        (s0 >= target && s1 < target).then(|| {
            let f = (target.ln() - s0.ln()) / (s1.ln() - s0.ln());
            (g0.ln() + f * (g1.ln() - g0.ln())).exp()
        })
    })
}

/// First-harmonic storage and loss moduli of one cycle sampled at equally spaced phases
/// `phi_k = 2 pi k / n`, `k = 0..n`, of `gamma = gamma_0 sin(phi)`:
/// `G' = (2/n) sum sigma_k sin(phi_k) / gamma_0`, `G'' = (2/n) sum sigma_k cos(phi_k) / gamma_0`
/// (the rectangle rule, exact for the first harmonic of periodic data).
pub fn first_harmonic(stress: &[Real], amplitude: Real) -> (Real, Real) {
    let n = stress.len() as Real;
    let (mut s, mut c) = (0.0, 0.0);
    for (k, sigma) in stress.iter().enumerate() {
        let phi = std::f64::consts::TAU * k as Real / n;
        s += sigma * phi.sin();
        c += sigma * phi.cos();
    }
    (2.0 * s / (n * amplitude), 2.0 * c / (n * amplitude))
}

/// `oint sigma d gamma` over a closed loop of samples (trapezoid, closing back to the first sample).
pub fn loop_area(strain: &[Real], stress: &[Real]) -> Real {
    let n = strain.len();
    (0..n)
        .map(|k| {
            let m = (k + 1) % n;
            0.5 * (stress[k] + stress[m]) * (strain[m] - strain[k])
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_modulus_of_a_line_is_its_slope() {
        let g: Vec<Real> = (1..=10).map(|k| k as Real * 1e-4).collect();
        let s: Vec<Real> = g.iter().map(|x| 3.0 * x).collect();
        let fit = linear_modulus(&g, &s, (0.0, 1.0)).unwrap();
        assert!((fit.modulus - 3.0).abs() < 1e-12 && fit.points == 10 && fit.relative_rms < 1e-12);
        assert_eq!(default_window(&g, 3), Some((1e-4, 1e-3 * (1.0 + 1e-12))));
    }

    #[test]
    fn crossover_of_a_step_down_in_modulus() {
        // secant falls from 4 to 1 between strains 1e-3 and 1e-1; halfway in log is 2
        let g: Vec<Real> = (0..=40).map(|k| 1e-4 * (10.0 as Real).powf(k as Real / 10.0)).collect();
        let sec: Vec<Real> = g.iter().map(|x| 1.0 + 3.0 / (1.0 + x / 1e-2)).collect();
        let c = crossover_strain(&g, &sec, 4.0, 1.0).unwrap();
        // 1 + 3/(1 + x/1e-2) = 2  =>  x = 2e-2
        assert!((c / 2e-2 - 1.0).abs() < 0.05, "{c}");
    }

    #[test]
    fn harmonics_and_loop_area_of_a_viscoelastic_loop() {
        let (g0, gp, gpp, n) = (0.01, 2.0, 0.5, 64);
        let phis: Vec<Real> = (0..n).map(|k| std::f64::consts::TAU * k as Real / n as Real).collect();
        let strain: Vec<Real> = phis.iter().map(|p| g0 * p.sin()).collect();
        let stress: Vec<Real> = phis.iter().map(|p| g0 * (gp * p.sin() + gpp * p.cos())).collect();
        let (a, b) = first_harmonic(&stress, g0);
        assert!((a - gp).abs() < 1e-12 && (b - gpp).abs() < 1e-12);
        // loop area pi G'' gamma_0^2, traversed with the loss part leading: positive
        let area = loop_area(&strain, &stress);
        assert!((area / (std::f64::consts::PI * gpp * g0 * g0) - 1.0).abs() < 2e-3, "{area}");
    }
}
