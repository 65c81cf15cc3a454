//! Analysis of stress-strain data: straight lines fitted over strain windows (the small-strain modulus
//! `g`, the side-contact modulus `g_s`, the large-strain line `sigma_y + g_0 gamma`), the crossover strain
//! where the small- and large-strain lines meet, the growth of a displacement with strain, the secant
//! modulus, and the first harmonic and loop area of an oscillation. Plain functions of plain numbers;
//! docs/observables.md gives the formulas. Where the small-strain window comes from: [`crate::modulus_window`].

use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};

/// A value, or why it could not be measured (the reason says what to change).
pub type Measured<T> = Result<T, String>;

/// Fewest samples a fitted line may rest on.
pub const MIN_WINDOW_POINTS: usize = 4;

/// The large-strain line is fitted over the last part of the ramp, strains from this fraction of the
/// final strain on.
pub const LARGE_STRAIN_FROM: Real = 0.5;
/// The large-strain fit must start at least this many crossover strains out, or the ramp has not reached
/// the large-strain regime (the curve still bends inside the fit).
pub const PAST_CROSSOVER: Real = 3.0;
/// A curve whose large-strain slope is above this fraction of the small-strain modulus has not bent:
/// there is no crossover within the ramp.
pub const BENT: Real = 0.5;

/// A least-squares line `y = modulus x + intercept` over the samples with `x` in `window` (inclusive).
/// Fitted to `sigma - sigma(0)` against strain, `modulus` is a modulus and `intercept` what the start-up
/// transient left (zero for a line through the start); fitted to the large-strain part, `intercept` is the
/// plateau stress `sigma_y` and `modulus` is `g_0`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModulusFit {
    pub modulus: Real,
    pub intercept: Real,
    pub window: (Real, Real),
    pub points: usize,
    /// Root-mean-square deviation of the points from the line, over `|modulus|` times the window's end.
    pub relative_rms: Real,
}

/// Whether `x` lies in `window`, ends included up to round-off of the sample strains.
fn in_window(x: Real, window: (Real, Real)) -> bool {
    x >= window.0 * (1.0 - 1e-9) && x <= window.1 * (1.0 + 1e-9)
}

/// The least-squares line (with intercept) through the points with `x` in `window`; at least
/// [`MIN_WINDOW_POINTS`] of them.
pub fn linear_modulus(x: &[Real], y: &[Real], window: (Real, Real)) -> Measured<ModulusFit> {
    let pts: Vec<(Real, Real)> = x.iter().zip(y).filter(|(g, s)| in_window(**g, window) && s.is_finite()).map(|(g, s)| (*g, *s)).collect();
    if pts.len() < MIN_WINDOW_POINTS {
        return Err(format!(
            "only {} samples at strains in [{:.3e}, {:.3e}], at least {MIN_WINDOW_POINTS} needed",
            pts.len(),
            window.0,
            window.1
        ));
    }
    let n = pts.len() as Real;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<Real>() / n, pts.iter().map(|p| p.1).sum::<Real>() / n);
    let sxx: Real = pts.iter().map(|(g, _)| (g - mx) * (g - mx)).sum();
    let sxy: Real = pts.iter().map(|(g, s)| (g - mx) * (s - my)).sum();
    if sxx.is_nan() || sxx <= 0.0 {
        return Err(format!("the samples in [{:.3e}, {:.3e}] all sit at one strain", window.0, window.1));
    }
    let modulus = sxy / sxx;
    let intercept = my - modulus * mx;
    let rms = (pts.iter().map(|(g, s)| (s - intercept - modulus * g).powi(2)).sum::<Real>() / n).sqrt();
    Ok(ModulusFit { modulus, intercept, window, points: pts.len(), relative_rms: rms / (modulus.abs() * window.1) })
}

/// `d sqrt(<u^2>) / d gamma`: the least-squares slope (with intercept) of the root of a mean-square
/// displacement against strain over `window`. For `<u^2> = (a gamma + b)^2` it is `a`: an offset the
/// start-up transient left does not enter, as with the modulus.
pub fn growth_per_strain(strain: &[Real], mean_square: &[Real], window: (Real, Real)) -> Measured<Real> {
    let root: Vec<Real> = mean_square.iter().map(|m| m.max(0.0).sqrt()).collect();
    linear_modulus(strain, &root, window).map(|f| f.modulus)
}

/// The small-strain line `g gamma` (through the start: `sigma(0)` is taken out) meets the large-strain
/// line `sigma_y + g_0 gamma` at the crossover strain `sigma_y / (g - g_0)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Crossover {
    pub strain: Real,
    /// `sigma_y` (intercept) and `g_0` (modulus), fitted over the last part of the ramp.
    pub large_strain: ModulusFit,
}

/// The crossover of `sigma - sigma(0)` against strain, given the small-strain fit; `estimate` (e.g.
/// `0.05 mu`) only makes the advice in the reasons concrete. Not measured when the last part of the ramp
/// has too few samples, when the curve has not bent (`g_0 > BENT g`), or when the large-strain fit does not
/// start well past the crossover (`PAST_CROSSOVER` crossover strains).
pub fn crossover(strain: &[Real], stress_change: &[Real], small: &ModulusFit, estimate: Real) -> Measured<Crossover> {
    let last = strain.iter().copied().filter(|g| g.is_finite()).fold(0.0, Real::max);
    let advice = |at_least: Real| {
        let at_least = if estimate.is_finite() { at_least.max(2.0 * PAST_CROSSOVER * estimate) } else { at_least };
        format!("shear to a final strain of at least {at_least:.2e}")
    };
    let window = (LARGE_STRAIN_FROM * last, last);
    let large = linear_modulus(strain, stress_change, window)
        .map_err(|e| format!("the large-strain line over the last half of the ramp: {e}; add linear samples (sampling.linear)"))?;
    let (g, g_0, sigma_y) = (small.modulus, large.modulus, large.intercept);
    if !(g > 0.0 && g_0 < BENT * g) {
        return Err(format!(
            "the stress-strain curve has not bent by the end of the ramp at {last:.3e}: the slope over its last half, {g_0:.3e}, \
             is {:.2} of the small-strain modulus {g:.3e}; {}",
            g_0 / g,
            advice(10.0 * last)
        ));
    }
    let gamma_c = sigma_y / (g - g_0);
    if gamma_c.is_nan() || gamma_c <= 0.0 {
        return Err(format!(
            "the large-strain line ({sigma_y:.3e} + {g_0:.3e} gamma) meets g gamma at strain {gamma_c:.3e}, not above zero; {}",
            advice(10.0 * last)
        ));
    }
    if window.0 < PAST_CROSSOVER * gamma_c {
        return Err(format!(
            "the ramp ends at strain {last:.3e}, inside the crossover region (the lines meet near {gamma_c:.3e}, the large-strain \
             fit starts at {:.3e}, not {PAST_CROSSOVER} crossover strains out); {}",
            window.0,
            advice(2.0 * PAST_CROSSOVER * gamma_c)
        ));
    }
    Ok(Crossover { strain: gamma_c, large_strain: large })
}

/// `names: reason` for the results that were not measured, each reason once after all the names it
/// stands for (a missing window stands for every small-strain result).
pub fn missing(results: &[(&str, Option<&String>)]) -> Vec<String> {
    let mut out: Vec<(Vec<&str>, &String)> = Vec::new();
    for &(name, reason) in results {
        let Some(reason) = reason else { continue };
        match out.iter_mut().find(|(_, r)| *r == reason) {
            Some((names, _)) => names.push(name),
            None => out.push((vec![name], reason)),
        }
    }
    out.into_iter().map(|(names, reason)| format!("{}: {reason}", names.join(", "))).collect()
}

/// `(sigma - sigma(0)) / gamma` at every sample with positive strain (`NaN` at zero strain).
pub fn secant_moduli(strain: &[Real], stress_change: &[Real]) -> Vec<Real> {
    strain.iter().zip(stress_change).map(|(g, s)| if *g > 0.0 { s / g } else { Real::NAN }).collect()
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
    use crate::sampling::{strain_schedule, StrainSampling};

    #[test]
    fn the_modulus_of_a_line_is_its_slope_whatever_its_offset() {
        let g: Vec<Real> = (1..=10).map(|k| k as Real * 1e-4).collect();
        let s: Vec<Real> = g.iter().map(|x| 3.0 * x + 2e-5).collect();
        let fit = linear_modulus(&g, &s, (0.0, 1.0)).unwrap();
        assert!((fit.modulus - 3.0).abs() < 1e-9 && (fit.intercept - 2e-5).abs() < 1e-15, "{fit:?}");
        assert!(fit.points == 10 && fit.relative_rms < 1e-9);
        // a fit through the origin would give 3 + 2e-5 sum(g) / sum(g^2) = 3.029 here
        let through_origin = g.iter().zip(&s).map(|(a, b)| a * b).sum::<Real>() / g.iter().map(|a| a * a).sum::<Real>();
        assert!(through_origin > 3.02);
        let few = linear_modulus(&g, &s, (1e-4, 3e-4)).unwrap_err();
        assert!(few.contains("only 3 samples"), "{few}");
    }

    #[test]
    fn growth_of_a_displacement_is_the_slope_of_its_root_mean_square() {
        let g: Vec<Real> = (1..=20).map(|k| k as Real * 1e-4).collect();
        // delta = 0.7 gamma + 1e-6: an offset the transient left
        let ms: Vec<Real> = g.iter().map(|x| (0.7 * x + 1e-6).powi(2)).collect();
        assert!((growth_per_strain(&g, &ms, (1e-4, 2e-3)).unwrap() - 0.7).abs() < 1e-9);
        let pure: Vec<Real> = g.iter().map(|x| (0.25 * x).powi(2)).collect();
        assert!((growth_per_strain(&g, &pure, (1e-4, 2e-3)).unwrap() - 0.25).abs() < 1e-12);
    }

    /// The paper's model curve: `g_inf gamma` up to `gamma_c`, then `sigma_y + g_0 gamma`, continuous.
    fn piecewise(gamma: Real, gamma_c: Real, g_inf: Real, g_0: Real) -> Real {
        if gamma <= gamma_c {
            g_inf * gamma
        } else {
            (g_inf - g_0) * gamma_c + g_0 * gamma
        }
    }

    /// The same asymptotes, joined smoothly: `g_0 gamma + (g_inf - g_0) gamma_c tanh(gamma / gamma_c)`.
    fn smooth(gamma: Real, gamma_c: Real, g_inf: Real, g_0: Real) -> Real {
        g_0 * gamma + (g_inf - g_0) * gamma_c * (gamma / gamma_c).tanh()
    }

    fn measure(curve: &dyn Fn(Real) -> Real, strains: &[Real], gamma_c: Real) -> Measured<Crossover> {
        let stress: Vec<Real> = strains.iter().map(|g| curve(*g)).collect();
        // the small-strain window a tenth of the crossover down, as the default rule puts it
        let small = linear_modulus(strains, &stress, (strains[0], 0.1 * gamma_c))?;
        crossover(strains, &stress, &small, gamma_c)
    }

    #[test]
    fn the_crossover_of_the_papers_model_curve_is_its_gamma_c() {
        let sampling = StrainSampling { smallest_strain: 1e-9, per_decade: 10, linear: 20 };
        let strains = strain_schedule(0.1, &sampling);
        let mut worst: (Real, Real) = (0.0, 0.0);
        for gamma_c in [1e-6, 1e-5, 1e-4, 1e-3, 1e-2] {
            for ratio in [10.0, 100.0, 1000.0] {
                let (g_inf, g_0) = (0.1, 0.1 / ratio);
                let exact = measure(&|g| piecewise(g, gamma_c, g_inf, g_0), &strains, gamma_c).unwrap();
                let rounded = measure(&|g| smooth(g, gamma_c, g_inf, g_0), &strains, gamma_c).unwrap();
                worst.0 = worst.0.max((exact.strain / gamma_c - 1.0).abs());
                worst.1 = worst.1.max((rounded.strain / gamma_c - 1.0).abs());
                assert!((exact.large_strain.modulus / g_0 - 1.0).abs() < 1e-6, "{exact:?}");
                assert!((exact.large_strain.intercept / ((g_inf - g_0) * gamma_c) - 1.0).abs() < 1e-6, "{exact:?}");
            }
        }
        eprintln!("crossover recovered to {:.1e} (piecewise), {:.1e} (smooth)", worst.0, worst.1);
        assert!(worst.0 < 1e-6 && worst.1 < 0.1, "{worst:?}");
    }

    #[test]
    fn the_crossover_scales_with_mu_when_the_curve_does() {
        // sigma(gamma; mu) = mu F(gamma / mu): strains and stresses scale together
        let base = strain_schedule(0.1, &StrainSampling { smallest_strain: 1e-8, per_decade: 10, linear: 20 });
        let at = |scale: Real| {
            let strains: Vec<Real> = base.iter().map(|g| g * scale).collect();
            let gamma_c = 1e-3 * scale;
            measure(&|g| smooth(g, gamma_c, 0.05, 5e-4), &strains, gamma_c).unwrap().strain
        };
        let one = at(1.0);
        for scale in [1e-3, 0.1, 7.0] {
            assert!((at(scale) / (one * scale) - 1.0).abs() < 1e-9, "scale {scale}: {} vs {}", at(scale), one * scale);
        }
    }

    #[test]
    fn a_ramp_that_stops_in_the_crossover_gives_no_crossover_and_says_how_far_to_go() {
        let gamma_c = 1e-3;
        for last in [2e-3, 4e-3] {
            let strains = strain_schedule(last, &StrainSampling { smallest_strain: 1e-7, per_decade: 10, linear: 20 });
            let err = measure(&|g| smooth(g, gamma_c, 0.1, 1e-3), &strains, gamma_c).unwrap_err();
            assert!(err.contains("shear to a final strain of at least"), "{err}");
        }
        // a straight line has not bent
        let strains = strain_schedule(1e-2, &StrainSampling { smallest_strain: 1e-7, per_decade: 10, linear: 20 });
        let err = measure(&|g| 0.1 * g, &strains, gamma_c).unwrap_err();
        assert!(err.contains("has not bent"), "{err}");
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
