//! The time step: its stability limit from the stiffest two-body mode, and the default.
//!
//! A contact couples two rods through springs (`k_n`, `k_t`) and dashpots (`c_n`, `c_t`) acting at a
//! point of their surfaces. The largest inverse effective mass a contact force can see on one rod is
//! `1/m + a^2/I_par + ((l/2)^2 + a^2)/I_perp` ([`Shape::max_inverse_mass`]); for a pair it is at most twice
//! the largest over the species present (the smallest rods included). With `kappa` that pair value,
//! `k = max(k_n, k_t)` and `c = max(c_n, c_t)`, the damped oscillator `x'' = -k kappa x - c kappa x'`
//! integrated by velocity Verlet (dashpots on the half-step velocity) is stable for
//!
//! `dt < dt_limit = 2 / (sqrt(k kappa + (c kappa / 2)^2) + c kappa / 2)`,
//!
//! which is `2/omega` undamped and `2/(c kappa)` for a pure dashpot.
//!
//! Nearly parallel rods add one stiffer mode: the regularised distance
//! (`crate::geometry::near_parallel_distance`) resists a relative tilt with a stiffness up to
//! `k_n L^2 / (2 c)` (`L` the overlap, at most the shorter rod), against the inverse inertia
//! `1/I_perp,i + 1/I_perp,j`, so `omega_tilt^2 <= k_n / c max_s (l_s^2 / I_perp,s)`. The limit uses the larger
//! of `k kappa` and `omega_tilt^2`.
//!
//! In a packing, the stiffnesses and dashpots of a rod's contacts add up. The limit of a packing is measured
//! on its contact network ([`crate::network_modes`]); [`check_requested_step`] is the check every backend
//! makes of a requested step against it.
//!
//! The default step is `1/16` of the two-body limit (50 steps per period of the stiffest contact mode),
//! and never more than `1/12` of the full limit (over 37 steps per period of the tilt mode).

use crate::contact::ContactParameters;
use crate::error::EngineError;
use crate::geometry::REGULARISATION;
use crate::particle::Shape;
use crate::state::SystemState;
use crate::vec3::Real;

/// Default step as a fraction of the stability limit.
pub const DEFAULT_FRACTION_OF_LIMIT: Real = 1.0 / 16.0;

/// Stability limit of velocity Verlet for this law and these shapes, for a pair of rods.
pub fn stability_limit(law: &ContactParameters, shapes: &[Shape]) -> Real {
    limit(law, shapes, omega_tilt2(law, shapes, 1.0), 1.0)
}

/// `2 pi / omega`, the period of the stiffest two-body mode (the tilt mode included), undamped.
pub fn stiffest_two_body_period(law: &ContactParameters, shapes: &[Shape]) -> Real {
    let kappa = pair_inverse_mass(shapes, 1.0);
    std::f64::consts::TAU / (law.k_n.max(law.k_t) * kappa).max(omega_tilt2(law, shapes, 1.0)).sqrt()
}

/// Above this step every contact network of rods of these shapes under this law is unstable, whatever its
/// geometry, if it holds a contact (a shear job's packing does: one below jamming is skipped), so a plan can
/// refuse such a step before any packing is made. The stiffest mode of a network is at least as stiff as one
/// normal spring pushing two centres apart, `k_n (1/m_i + 1/m_j) >= 2 k_n / m_max` (the Rayleigh quotient of
/// that displacement; the spring's own geometric terms are of the order of the overlap over the length, and
/// the margin of 10 % covers them), and the dashpots only lower the limit: `1.1 * 2 / sqrt(2 k_n / m_max)`.
pub fn largest_network_limit(law: &ContactParameters, shapes: &[Shape]) -> Real {
    let heaviest = shapes.iter().map(|s| s.mass).fold(0.0, Real::max);
    1.1 * 2.0 / (2.0 * law.k_n / heaviest).sqrt()
}

/// Whether a requested step may run: positive and finite, and at most the larger of the default step
/// (a step the engine takes by itself is never refused) and `network_limit`, the limit of the contact
/// network, called only for a step above the default. `unchecked` (a debug switch) skips the limit.
pub fn check_requested_step(
    dt: Real,
    law: &ContactParameters,
    shapes: &[Shape],
    network_limit: impl FnOnce() -> Real,
    unchecked: bool,
) -> Result<(), EngineError> {
    let default = default_time_step(law, shapes);
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(EngineError::TimeStepAboveLimit { requested: dt, limit: network_limit(), default });
    }
    if dt <= default || unchecked {
        return Ok(());
    }
    let limit = network_limit();
    if dt > limit {
        return Err(EngineError::TimeStepAboveLimit { requested: dt, limit, default });
    }
    Ok(())
}

/// [`check_requested_step`] for the fixed step `dt` of an imported state (a checkpoint), against the larger
/// of the two-body limit and `network_limit`, that of the state's network (the backend measures it, with
/// [`crate::network_modes`], only when the step is above the default): the step was checked when it was
/// chosen, and a network that has stiffened since does not refuse a resumption the uninterrupted run would
/// have continued.
pub fn check_imported_step(
    dt: Real,
    state: &SystemState,
    network_limit: impl FnOnce() -> Real,
    unchecked: bool,
) -> Result<(), EngineError> {
    let shapes = &state.configuration.shapes;
    let limit = || stability_limit(&state.law, shapes).max(network_limit());
    check_requested_step(dt, &state.law, shapes, limit, unchecked)
}

/// The step unit of FIRE: the two-body limit of the elastic law for rods whose rotational inertia is
/// `rotational_inertia` times their own (FIRE's own dynamics, `FireOptions::rotational_inertia`; at 1, the
/// [`stability_limit`] of the elastic law). A heavier rotation softens the tilt mode and the rotational
/// part of `kappa`, so the translations take longer steps.
pub fn fire_stability_limit(shapes: &[Shape], rotational_inertia: Real) -> Real {
    let law = ContactParameters::elastic();
    limit(&law, shapes, omega_tilt2(&law, shapes, rotational_inertia), rotational_inertia)
}

/// `omega_tilt^2` of the near-parallel regularisation with the rotational inertia times `factor`.
fn omega_tilt2(law: &ContactParameters, shapes: &[Shape], factor: Real) -> Real {
    law.k_n / REGULARISATION * shapes.iter().map(|s| s.length * s.length / (factor * s.inertia().perpendicular)).fold(0.0, Real::max)
}

/// The default time step (see the module page).
pub fn default_time_step(law: &ContactParameters, shapes: &[Shape]) -> Real {
    (limit(law, shapes, 0.0, 1.0) * DEFAULT_FRACTION_OF_LIMIT).min(stability_limit(law, shapes) / 12.0)
}

/// `2 / (sqrt(max(k kappa, omega_tilt^2) + (c kappa / 2)^2) + c kappa / 2)`, `kappa` of rods whose
/// rotational inertia is `rotational_inertia` times their own.
fn limit(law: &ContactParameters, shapes: &[Shape], omega_tilt2: Real, rotational_inertia: Real) -> Real {
    let kappa = pair_inverse_mass(shapes, rotational_inertia);
    damped_limit((law.k_n.max(law.k_t) * kappa).max(omega_tilt2), law.c_n.max(law.c_t) * kappa)
}

/// `kappa`: twice the largest inverse mass a contact can see on one rod, for rods whose rotational inertia is
/// `rotational_inertia` times their own.
fn pair_inverse_mass(shapes: &[Shape], rotational_inertia: Real) -> Real {
    2.0 * shapes.iter().map(|s| s.max_inverse_mass_with_rotational_inertia(rotational_inertia)).fold(0.0, Real::max)
}

/// Velocity Verlet with the dashpots on the half-step velocity is stable below this step for a mode of
/// squared frequency `omega2` and damping rate `gamma`: `2 / (sqrt(omega2 + (gamma/2)^2) + gamma/2)`.
pub fn damped_limit(omega2: Real, gamma: Real) -> Real {
    let half = 0.5 * gamma;
    let denom = (omega2.max(0.0) + half * half).sqrt() + half;
    if denom > 0.0 {
        2.0 / denom
    } else {
        Real::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mixture(alpha: Real) -> Vec<Shape> {
        vec![Shape::with_aspect_ratio(1.0, alpha), Shape::with_aspect_ratio(1.4, alpha)]
    }

    /// A step at or below the default is never refused, whatever the network's limit (which is then not even
    /// measured); above the default the limit decides.
    #[test]
    fn a_requested_step_is_refused_only_above_both_the_default_and_the_limit() {
        let (law, shapes) = (ContactParameters::standard(0.5), mixture(10.0));
        let default = default_time_step(&law, &shapes);
        let unmeasured = || -> Real { panic!("the limit is not needed at or below the default") };
        assert!(check_requested_step(default, &law, &shapes, unmeasured, false).is_ok());
        assert!(check_requested_step(0.5 * default, &law, &shapes, unmeasured, false).is_ok());
        assert!(check_requested_step(2.0 * default, &law, &shapes, || 3.0 * default, false).is_ok());
        let refused = check_requested_step(2.0 * default, &law, &shapes, || 1.5 * default, false);
        assert!(matches!(refused, Err(EngineError::TimeStepAboveLimit { limit, .. }) if limit == 1.5 * default), "{refused:?}");
        assert!(check_requested_step(2.0 * default, &law, &shapes, || 1.5 * default, true).is_ok(), "the debug switch");
        for bad in [0.0, -default, Real::NAN, Real::INFINITY] {
            assert!(check_requested_step(bad, &law, &shapes, || 3.0 * default, false).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_fire_step_unit_is_the_elastic_limit_at_the_rods_own_inertia_and_grows_with_more() {
        for alpha in [0.0, 2.0, 10.0, 40.0] {
            let shapes = mixture(alpha);
            // to the bit: FIRE with the rods' own inertia steps as it always did
            assert_eq!(fire_stability_limit(&shapes, 1.0), stability_limit(&ContactParameters::elastic(), &shapes));
            assert!(fire_stability_limit(&shapes, 5.0) > fire_stability_limit(&shapes, 1.0));
        }
        // alpha 10: the tilt mode (about 56 k_n/m) against the translational contact mode (about 12): five
        // times the inertia brings the tilt down to it, and the limit goes with 1/sqrt of the stiffest
        let shapes = mixture(10.0);
        let gain = fire_stability_limit(&shapes, 5.0) / fire_stability_limit(&shapes, 1.0);
        assert!((gain - 5.0_f64.sqrt()).abs() < 0.1, "{gain}");
        // an infinite inertia leaves the translation alone: 2 / sqrt(2 k_n / m)
        let translation = fire_stability_limit(&shapes, 1e12);
        assert!((translation - 2.0 / 2.0_f64.sqrt()).abs() < 1e-6, "{translation}");
    }
}
