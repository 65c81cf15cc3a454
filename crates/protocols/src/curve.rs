//! The analysis of a start-up stress-strain curve: one code for the ramp (finite rate) and the
//! quasistatic run (zero rate). From the samples and the state they start from: the small-strain modulus
//! over its window, the crossover and the large-strain line, the side-contact modulus and the growth of the
//! tangential, normal and non-affine displacements with strain; each result that is missing with why, and
//! doubts about the fits that were made. The formulas are [`crate::analysis`]'s, the window
//! [`crate::modulus_window`]'s; what differs between a ramp and a quasistatic run is only what
//! [`WindowInputs`] says (a quasistatic run has no rate, hence no start-up transient).

use crate::analysis::{crossover, growth_per_strain, linear_modulus, missing, secant_moduli, ModulusFit};
use crate::modulus_window::{default_modulus_window, ModulusWindow, WindowInputs, BELOW_CROSSOVER};
use rodpack_engine::observables::Observables;
use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};
use std::ops::Deref;

/// A start-up curve and what is read from it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    /// Strain relative to the start and `sigma - sigma(0)` at each sample.
    pub strain: Vec<Real>,
    pub stress_change: Vec<Real>,
    pub secant_moduli: Vec<Real>,
    /// The window of the small-strain fits and how it was chosen (given, or derived from `mu`, the rate and
    /// the box: [`crate::modulus_window`]). Each `None` here and below is explained in `analysis_warnings`.
    pub modulus_window: Option<ModulusWindow>,
    /// The paper's `g`: the least-squares line (with intercept) of `sigma - sigma(0)` over the window.
    pub modulus: Option<ModulusFit>,
    /// `sigma_y + g_0 gamma` over the last half of the curve; measured with the crossover only.
    pub large_strain_line: Option<ModulusFit>,
    /// Where `g gamma` meets the large-strain line, `sigma_y / (g - g_0)`; finite, non-zero `mu` only.
    pub crossover_strain: Option<Real>,
    /// `gamma_c k_t (delta_t/gamma) / (mu <f_n>)` with the start's `<f_n>`
    /// ([`crate::modulus_window::SlidingScale`]): 1 where a
    /// contact slides when its spring reaches `mu <f_n>`; with a crossover and `delta_t/gamma` only.
    pub scaled_crossover_strain: Option<Real>,
    /// The crossover the start's forces predict ([`WindowInputs::crossover_estimate`]; infinite without a
    /// Coulomb crossover), whether or not a default window could be made of it (a curve stored before it
    /// was kept reads back without one: infinite).
    #[serde(default = "no_estimate")]
    pub crossover_estimate: Real,
    /// `g_s`: the same fit to the side-contact part of the stress.
    pub side_contact_modulus: Option<ModulusFit>,
    /// `delta_t / gamma`, `delta_n / gamma`, `delta_y / gamma`: slopes of `sqrt(<xi.xi>)`,
    /// `sqrt(<(delta - delta_0)^2>)` and `sqrt((1/N) sum (Y - Y(0))^2)` against strain over the window.
    pub tangential_displacement_per_strain: Option<Real>,
    pub normal_overlap_change_per_strain: Option<Real>,
    pub nonaffine_y_per_strain: Option<Real>,
    /// Why a headline result is missing (each reason once, after the results it stands for), and doubts
    /// about the fits that were made; one line each.
    pub analysis_warnings: Vec<String>,
}

impl Curve {
    /// The analysis of `samples` from `initial` under friction `mu`; `given` is the caller's window (widened
    /// by half a step at each end: [`ModulusWindow::given`]), `None` the default one derived from `inputs`.
    pub fn analyse<S: Deref<Target = Observables>>(
        initial: &Observables,
        samples: &[S],
        mu: Real,
        given: Option<(Real, Real)>,
        inputs: &WindowInputs,
    ) -> Self {
        let strain: Vec<Real> = samples.iter().map(|o| o.strain - initial.strain).collect();
        let change = |f: fn(&Observables) -> Real| -> Vec<Real> { samples.iter().map(|o| f(o) - f(initial)).collect() };
        let stress_change = change(|o| o.shear_stress);
        let modulus_window = match given {
            Some(w) => Ok(ModulusWindow::given(w, inputs)),
            None => default_modulus_window(&strain, &stress_change, inputs),
        };
        let window = modulus_window.as_ref().map(|w| w.window).map_err(Clone::clone);
        // a fit that does not rise is no modulus, whoever chose the window (the default refuses such a window)
        let modulus = window.clone().and_then(|w| linear_modulus(&strain, &stress_change, w)).and_then(|g| {
            if g.modulus > 0.0 {
                Ok(g)
            } else {
                Err(format!(
                    "the fit over [{:.3e}, {:.3e}] falls or is flat (slope {:.3e}): not a modulus; set modulus_window where the stress rises",
                    g.window.0, g.window.1, g.modulus
                ))
            }
        });
        let crossover = if mu == 0.0 {
            Err("frictionless (mu = 0): no crossover".to_string())
        } else if mu.is_infinite() {
            Err("infinite friction: no crossover".to_string())
        } else {
            modulus.clone().and_then(|g| crossover(&strain, &stress_change, &g, inputs.crossover_estimate()))
        };
        let over_window = |f: fn(&Observables) -> Real| {
            let values: Vec<Real> = samples.iter().map(|o| f(o)).collect();
            window.clone().and_then(|w| growth_per_strain(&strain, &values, w))
        };
        let side_change = change(|o| o.shear_stress_side);
        let side_contact_modulus = window.clone().and_then(|w| linear_modulus(&strain, &side_change, w));
        let tangential =
            if mu == 0.0 { Err("frictionless (mu = 0): no tangential springs".to_string()) } else { over_window(|o| o.spring_mean_square) };
        let normal = over_window(|o| o.reference_overlap_change_mean_square);
        let nonaffine = over_window(|o| o.nonaffine_y_mean_square);
        let mut analysis_warnings = missing(&[
            ("modulus", modulus.as_ref().err()),
            ("crossover_strain", crossover.as_ref().err()),
            ("side_contact_modulus", side_contact_modulus.as_ref().err()),
            ("tangential_displacement_per_strain", tangential.as_ref().err()),
            ("normal_overlap_change_per_strain", normal.as_ref().err()),
            ("nonaffine_y_per_strain", nonaffine.as_ref().err()),
        ]);
        if let Ok(g) = &modulus {
            analysis_warnings.extend(nonlinearity(&strain, &stress_change, g));
            if let Ok(c) = &crossover {
                // the default puts the end a tenth of the estimate down; twice that of the measured value is too close
                if g.window.1 > 2.0 * BELOW_CROSSOVER * c.strain {
                    analysis_warnings.push(format!(
                        "modulus: the window ends at {:.3e}, above {} of the measured crossover {:.3e}: set modulus_window lower",
                        g.window.1,
                        2.0 * BELOW_CROSSOVER,
                        c.strain
                    ));
                }
            }
        }
        let scaled_crossover_strain = match (&crossover, &tangential, inputs.sliding) {
            (Ok(c), Ok(t), Some(s)) => Some(s.scaled_crossover(mu, c.strain, *t)),
            _ => None,
        };
        Curve {
            scaled_crossover_strain,
            crossover_estimate: inputs.crossover_estimate(),
            secant_moduli: secant_moduli(&strain, &stress_change),
            modulus_window: modulus_window.ok(),
            modulus: modulus.ok(),
            large_strain_line: crossover.as_ref().ok().map(|c| c.large_strain),
            crossover_strain: crossover.ok().map(|c| c.strain),
            side_contact_modulus: side_contact_modulus.ok(),
            tangential_displacement_per_strain: tangential.ok(),
            normal_overlap_change_per_strain: normal.ok(),
            nonaffine_y_per_strain: nonaffine.ok(),
            analysis_warnings,
            strain,
            stress_change,
        }
    }

    /// The headline numbers by their store names, `NaN` where not measured (`analysis_warnings` says why).
    pub fn headline(&self) -> Vec<(&'static str, Real)> {
        let fit = |m: Option<ModulusFit>, f: fn(&ModulusFit) -> Real| m.as_ref().map(f).unwrap_or(Real::NAN);
        let value = |m: Option<Real>| m.unwrap_or(Real::NAN);
        let window = self.modulus_window.map(|w| w.window).unwrap_or((Real::NAN, Real::NAN));
        vec![
            ("modulus", fit(self.modulus, |f| f.modulus)),
            ("modulus_window_lo", window.0),
            ("modulus_window_hi", window.1),
            ("crossover_strain", value(self.crossover_strain)),
            ("crossover_strain_scaled", value(self.scaled_crossover_strain)),
            ("crossover_estimate", if self.crossover_estimate.is_finite() { self.crossover_estimate } else { Real::NAN }),
            ("plateau_stress", fit(self.large_strain_line, |f| f.intercept)),
            ("large_strain_modulus", fit(self.large_strain_line, |f| f.modulus)),
            ("side_contact_modulus", fit(self.side_contact_modulus, |f| f.modulus)),
            ("tangential_displacement_per_strain", value(self.tangential_displacement_per_strain)),
            ("normal_overlap_change_per_strain", value(self.normal_overlap_change_per_strain)),
            ("nonaffine_y_per_strain", value(self.nonaffine_y_per_strain)),
        ]
    }
}

fn no_estimate() -> Real {
    Real::INFINITY
}

/// Slopes over the lower and upper halves (in log strain) of a fit's window that differ by more than a
/// fifth: the stress is not linear there.
fn nonlinearity(strain: &[Real], stress_change: &[Real], g: &ModulusFit) -> Option<String> {
    let (lo, hi) = g.window;
    let mid = (lo * hi).sqrt();
    let (a, b) = (linear_modulus(strain, stress_change, (lo, mid)).ok()?, linear_modulus(strain, stress_change, (mid, hi)).ok()?);
    ((a.modulus / b.modulus - 1.0).abs() > 0.2).then(|| {
        format!(
            "modulus: the stress is not linear over the window: slope {:.3e} over [{lo:.3e}, {mid:.3e}], {:.3e} over [{mid:.3e}, {hi:.3e}]",
            a.modulus, b.modulus
        )
    })
}
