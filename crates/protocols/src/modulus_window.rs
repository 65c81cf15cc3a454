//! The default strain window of the small-strain modulus fit: below the crossover, past the start-up
//! transient (docs/model-notes.md says why each bound is where it is).
//!
//! - End: `hi = min(BELOW_CROSSOVER * gamma_c_estimate, LINEAR_STRAIN_CAP, last sample)`: ten times below
//!   the crossover the packing's own forces predict ([`SlidingScale`]: a contact slides when `k_t delta_t`
//!   reaches `mu f_n`, so `gamma_c ~ mu <f_n> / (k_t delta_t/gamma)`), or below the paper's
//!   `gamma_c = 0.05 mu` (Fig. 6, one packing) where the start has no contacts to read. Without a Coulomb
//!   crossover (`mu = 0`, `mu = inf`) and for large `mu` it ends at `1e-3`, where the paper reads its
//!   moduli (about `1e-4`) and where the frictionless line is still straight.
//! - Start: `lo = max(TRANSIENT_CROSSINGS * gammadot * L / c, first sample)`: the ramp starts from rest,
//!   and the stress relaxes to the quasistatic line after a few crossings of the box by a shear wave,
//!   `c = sqrt(g / rho)` with `rho` the mass density, `L` the longest box edge and `g` the slope over the
//!   window's top decade (the part least touched by the transient).
//! - At least [`MIN_WINDOW_POINTS`] samples in it and `hi / lo >= MIN_WINDOW_SPAN`; otherwise there is no
//!   window at this rate and sampling, and the reason says what to change.

use crate::analysis::{linear_modulus, Measured, MIN_WINDOW_POINTS};
use rodpack_engine::contact_forces::ContactForces;
use rodpack_engine::state::Configuration;
use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};

/// The paper's crossover strain per unit friction (Fig. 6, alpha 40, phi 0.11): the estimate where the
/// start has no contact forces to read.
pub const CROSSOVER_PER_MU: Real = 0.05;
/// The window ends this fraction of the crossover estimate up (a safety factor of 10).
pub const BELOW_CROSSOVER: Real = 0.1;
/// The window never ends above this strain.
pub const LINEAR_STRAIN_CAP: Real = 1e-3;
/// The start-up transient lasts this many shear-wave crossings of the box.
pub const TRANSIENT_CROSSINGS: Real = 3.0;
/// The window spans at least this factor in strain.
pub const MIN_WINDOW_SPAN: Real = 2.0;

/// What the default window is derived from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindowInputs {
    pub mu: Real,
    /// `gammadot`; `0` for quasistatic steps (no transient).
    pub strain_rate: Real,
    /// Longest box edge.
    pub box_length: Real,
    /// Mass per volume, `sum m_i / V`.
    pub mass_density: Real,
    /// `gammadot dt`: sample strains are whole steps, so a given window is widened by half of it at each
    /// end to hold the samples scheduled inside it (`0` for quasistatic steps).
    pub strain_per_step: Real,
    /// The start's own scale of the crossover; `None` without contacts (then `CROSSOVER_PER_MU`).
    pub sliding: Option<SlidingScale>,
}

/// The crossover a packing's forces predict: a contact slides when its spring `k_t delta_t` reaches
/// `mu f_n`, so `gamma_c = mu <f_n> / (k_t delta_t/gamma)`. Before a run `delta_t/gamma` is not known; the
/// affine tangential displacement of the contact's centres per strain stands for it. The rods relax
/// against the strain, so the springs grow more slowly than that: the estimate is low, and a window
/// ended a tenth below it ends below the crossover (docs/observables.md, "The default modulus window").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlidingScale {
    /// `<|F_n|>` at the start.
    pub mean_normal_force: Real,
    pub k_t: Real,
    /// [`ContactForces::affine_tangential_per_strain`] at the start.
    pub affine_tangential_per_strain: Real,
}

impl SlidingScale {
    /// The scale of a start's contact forces under a law with tangential stiffness `k_t`; `None` without
    /// contacts, springs or affine tangential motion.
    pub fn of(forces: &ContactForces, k_t: Real) -> Option<Self> {
        let scale = SlidingScale {
            mean_normal_force: forces.mean_normal_force,
            k_t,
            affine_tangential_per_strain: forces.affine_tangential_per_strain,
        };
        let per_mu = scale.crossover_per_mu();
        (per_mu > 0.0 && per_mu.is_finite()).then_some(scale)
    }

    /// `<f_n> / (k_t (delta_t/gamma)_affine)`.
    pub fn crossover_per_mu(&self) -> Real {
        self.mean_normal_force / (self.k_t * self.affine_tangential_per_strain)
    }

    /// The paper's scaled crossover `gamma_c k_t (delta_t/gamma) / (mu <f_n>)` of a measured `gamma_c` and
    /// `delta_t/gamma`: 1 where the estimate holds with the measured spring growth.
    pub fn scaled_crossover(&self, mu: Real, crossover_strain: Real, tangential_per_strain: Real) -> Real {
        crossover_strain * self.k_t * tangential_per_strain / (mu * self.mean_normal_force)
    }
}

impl WindowInputs {
    /// The inputs of a run on `configuration` whose start had `forces`, under friction `mu` and tangential
    /// stiffness `k_t`.
    pub fn of(configuration: &Configuration, forces: &ContactForces, mu: Real, k_t: Real, strain_rate: Real, time_step: Real) -> Self {
        let l = configuration.bx.lengths;
        WindowInputs {
            mu,
            sliding: SlidingScale::of(forces, k_t),
            strain_rate,
            strain_per_step: strain_rate * time_step,
            box_length: l.x.max(l.y).max(l.z),
            mass_density: configuration.shapes.iter().map(|s| s.mass).sum::<Real>() / configuration.bx.volume(),
        }
    }

    /// `mu` times the start's [`SlidingScale::crossover_per_mu`] (or `CROSSOVER_PER_MU`) for finite
    /// positive `mu`; infinite without a Coulomb crossover.
    pub fn crossover_estimate(&self) -> Real {
        if self.mu > 0.0 && self.mu.is_finite() {
            self.sliding.map_or(CROSSOVER_PER_MU, |s| s.crossover_per_mu()) * self.mu
        } else {
            Real::INFINITY
        }
    }
}

/// The window of a modulus fit and how it was chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModulusWindow {
    pub window: (Real, Real),
    /// Set by the caller (the rest is then `NaN`), or derived by [`default_modulus_window`].
    pub given: bool,
    /// [`WindowInputs::crossover_estimate`] (infinite without friction or with infinite friction).
    pub crossover_estimate: Real,
    /// `L / c`, `c = sqrt(g / rho)` with the slope `g` over the window's top decade (`NaN` without a rate).
    pub shear_wave_crossing_time: Real,
    /// `TRANSIENT_CROSSINGS gammadot L / c`.
    pub transient_strain: Real,
}

impl ModulusWindow {
    /// A window the caller set, widened by half a step at each end (see `WindowInputs::strain_per_step`).
    pub fn given(window: (Real, Real), inputs: &WindowInputs) -> Self {
        let half = 0.5 * inputs.strain_per_step;
        ModulusWindow {
            window: (window.0 - half, window.1 + half),
            given: true,
            crossover_estimate: Real::NAN,
            shear_wave_crossing_time: Real::NAN,
            transient_strain: Real::NAN,
        }
    }
}

/// The default window for `sigma - sigma(0)` sampled at `strain` (see the module's page).
pub fn default_modulus_window(strain: &[Real], stress_change: &[Real], inputs: &WindowInputs) -> Measured<ModulusWindow> {
    let mut positive: Vec<Real> = strain.iter().copied().filter(|g| *g > 0.0 && g.is_finite()).collect();
    positive.sort_by(Real::total_cmp);
    let (Some(&first), Some(&last)) = (positive.first(), positive.last()) else {
        return Err("no samples at positive strain".into());
    };
    let crossover_estimate = inputs.crossover_estimate();
    let hi = (BELOW_CROSSOVER * crossover_estimate).min(LINEAR_STRAIN_CAP).min(last);
    let below: Vec<Real> = positive.iter().copied().filter(|g| *g <= hi * (1.0 + 1e-9)).collect();
    if below.len() < MIN_WINDOW_POINTS {
        return Err(format!(
            "only {} samples at strains up to {hi:.3e} (a tenth of the crossover estimate {crossover_estimate:.3e}, at most \
             {LINEAR_STRAIN_CAP:e}), at least {MIN_WINDOW_POINTS} needed: start the samples lower \
             (sampling.smallest_strain at most {:.1e}) or set modulus_window",
            below.len(),
            hi / 10.0
        ));
    }
    let (mut crossing, mut transient) = (Real::NAN, 0.0);
    if inputs.strain_rate > 0.0 {
        // the slope over the top decade (or the top MIN_WINDOW_POINTS samples), where the transient is least
        let top = (hi / 10.0).min(below[below.len() - MIN_WINDOW_POINTS]);
        let g = linear_modulus(strain, stress_change, (top, hi))?.modulus;
        if g.is_nan() || g <= 0.0 {
            return Err(format!(
                "the stress does not rise with strain over [{top:.3e}, {hi:.3e}] (slope {g:.3e}): at rate {:.1e} the start-up \
                 transient is not over there (ramp slower) or the packing carries no load",
                inputs.strain_rate
            ));
        }
        crossing = inputs.box_length / (g / inputs.mass_density).sqrt();
        transient = TRANSIENT_CROSSINGS * inputs.strain_rate * crossing;
    }
    let lo = transient.max(first);
    if hi < MIN_WINDOW_SPAN * lo {
        return Err(if transient >= first {
            format!(
                "the start-up transient ({TRANSIENT_CROSSINGS} shear-wave crossings of the box, {crossing:.3e} each, at rate \
                 {:.1e}: to strain {transient:.3e}) reaches the end of the window below the crossover, {hi:.3e}: ramp at most at \
                 {:.1e} or set modulus_window",
                inputs.strain_rate,
                inputs.strain_rate * hi / (MIN_WINDOW_SPAN * transient)
            )
        } else {
            format!("the samples start at {first:.3e}, too close to the window's end {hi:.3e}: start them lower or set modulus_window")
        });
    }
    let inside = positive.iter().filter(|g| **g >= lo * (1.0 - 1e-9) && **g <= hi * (1.0 + 1e-9)).count();
    if inside < MIN_WINDOW_POINTS {
        return Err(format!(
            "only {inside} samples in the window [{lo:.3e}, {hi:.3e}], at least {MIN_WINDOW_POINTS} needed: raise sampling.per_decade \
             or set modulus_window"
        ));
    }
    Ok(ModulusWindow {
        window: (lo, hi),
        given: false,
        crossover_estimate,
        shear_wave_crossing_time: crossing,
        transient_strain: transient,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::{strain_schedule, StrainSampling};

    fn inputs(mu: Real, rate: Real) -> WindowInputs {
        WindowInputs { mu, strain_rate: rate, box_length: 20.0, mass_density: 0.1, strain_per_step: 0.0, sliding: None }
    }

    #[test]
    fn the_window_ends_a_tenth_of_the_crossover_down_and_starts_past_the_transient() {
        let strains = strain_schedule(0.1, &StrainSampling { smallest_strain: 1e-8, per_decade: 10, linear: 20 });
        let g = 0.01;
        let stress: Vec<Real> = strains.iter().map(|x| g * x).collect();
        // mu = 1e-3: crossover estimate 5e-5, window end 5e-6; at rate 1e-9 the transient is
        // 3 * 1e-9 * 20 / sqrt(0.01 / 0.1) = 1.9e-7
        let w = default_modulus_window(&strains, &stress, &inputs(1e-3, 1e-9)).unwrap();
        assert!((w.window.1 / 5e-6 - 1.0).abs() < 1e-12, "{w:?}");
        assert!((w.transient_strain / (3.0 * 1e-9 * 20.0 / (g / 0.1 as Real).sqrt()) - 1.0).abs() < 1e-9, "{w:?}");
        assert_eq!(w.window.0, w.transient_strain);
        // mu = 0 and mu = inf have no Coulomb crossover: the cap
        for mu in [0.0, Real::INFINITY, 10.0] {
            let w = default_modulus_window(&strains, &stress, &inputs(mu, 0.0)).unwrap();
            assert_eq!(w.window, (1e-8, LINEAR_STRAIN_CAP), "mu {mu}");
        }
    }

    #[test]
    fn a_given_window_holds_the_samples_scheduled_at_its_ends() {
        // scheduled at 1e-5 and 1e-4, reached at the nearest whole steps of 7e-7: 14 and 143 steps
        let strains = [14.0 * 7e-7, 2e-5, 4e-5, 6e-5, 143.0 * 7e-7];
        let stress: Vec<Real> = strains.iter().map(|x| 0.01 * x).collect();
        let w = ModulusWindow::given((1e-5, 1e-4), &WindowInputs { strain_per_step: 7e-7, ..inputs(1.0, 1e-4) });
        assert_eq!(linear_modulus(&strains, &stress, w.window).unwrap().points, 5);
        assert_eq!(
            linear_modulus(&strains, &stress, (1e-5, 1e-4)).unwrap_err(),
            "only 3 samples at strains in [1.000e-5, 1.000e-4], at least 4 needed"
        );
    }

    #[test]
    fn a_ramp_too_fast_or_sampled_too_late_has_no_window_and_says_why() {
        let strains = strain_schedule(0.1, &StrainSampling { smallest_strain: 1e-6, per_decade: 10, linear: 20 });
        let stress: Vec<Real> = strains.iter().map(|x| 0.01 * x).collect();
        let e = default_modulus_window(&strains, &stress, &inputs(1e-4, 0.0)).unwrap_err();
        assert!(e.contains("sampling.smallest_strain at most 5.0e-8"), "{e}");
        // transient 3 * 1e-5 * 63 = 1.9e-3 past the cap 1e-3
        let e = default_modulus_window(&strains, &stress, &inputs(1.0, 1e-5)).unwrap_err();
        assert!(e.contains("start-up transient") && e.contains("ramp at most at"), "{e}");
        let w = default_modulus_window(&strains, &stress, &inputs(1.0, 2.6e-6)).unwrap();
        assert!(w.window.1 >= MIN_WINDOW_SPAN * w.window.0, "the advised rate works: {w:?}");
    }
}
