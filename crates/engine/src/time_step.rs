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
//! In a packing, the stiffnesses of a rod's contacts add up: [`stability_limit_with_contacts`] is the limit
//! for a contact network, the one a backend checks a requested step against.
//!
//! The default step is `1/16` of the two-body limit (50 steps per period of the stiffest contact mode),
//! and never more than `1/12` of the full limit (over 37 steps per period of the tilt mode).

use crate::contact::ContactParameters;
use crate::geometry::REGULARISATION;
use crate::particle::Shape;
use crate::vec3::Real;

/// Default step as a fraction of the stability limit.
pub const DEFAULT_FRACTION_OF_LIMIT: Real = 1.0 / 16.0;

/// Stability limit of velocity Verlet for this law and these shapes, for a pair of rods.
pub fn stability_limit(law: &ContactParameters, shapes: &[Shape]) -> Real {
    stability_limit_with_contacts(law, shapes, 1)
}

/// The stability limit in a contact network where no rod has more than `contacts_per_rod` contacts.
///
/// The dashpots of a rod's contacts all act on its one velocity, so their rates add: by Gershgorin's theorem
/// on the mass-weighted damping matrix (one row per contact; two contacts couple through a rod they share),
/// its largest eigenvalue is at most `c kappa z`, `z` the most contacts of one rod, and the limit is the
/// two-body formula with the damping `c` times `z`. The springs are left at their two-body value: `kappa` is
/// the largest inverse mass a single contact can see on either rod, a bound loose enough to hold the sum
/// over a rod's contacts as measured (docs/stability.md: at 0.9 of the two-body limit, short rods at
/// `phi = 0.8`, up to 14 contacts on a rod, ran with `c_t = 0` and `k_t = k_n`, and blew up within 25 steps
/// with `c_t >= c_n` unless the contacts slid).
pub fn stability_limit_with_contacts(law: &ContactParameters, shapes: &[Shape], contacts_per_rod: usize) -> Real {
    let z = contacts_per_rod.max(1) as Real;
    limit(&ContactParameters { c_n: law.c_n * z, c_t: law.c_t * z, ..*law }, shapes, omega_tilt2(law, shapes, 1.0), 1.0)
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
    let kappa = 2.0 * shapes.iter().map(|s| s.max_inverse_mass_with_rotational_inertia(rotational_inertia)).fold(0.0, Real::max);
    let k = law.k_n.max(law.k_t);
    let c = law.c_n.max(law.c_t);
    let half_damping = 0.5 * c * kappa;
    let denom = ((k * kappa).max(omega_tilt2) + half_damping * half_damping).sqrt() + half_damping;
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
