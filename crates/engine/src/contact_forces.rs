//! The normal forces of a state's contacts, and the rods that touch with their own caps, read off a
//! [`SystemState`] (so every backend gives the same numbers): the scale of the Coulomb crossover (a contact
//! slides when `k_t delta_t` reaches `mu f_n`), the virial check of the mean force against the pressure,
//! and the paper's end-contact fraction `f` (docs/observables.md, "Contact forces of a state").

use crate::contact_network::touching;
use crate::state::SystemState;
use crate::vec3::{Real, Vec3};
use serde::{Deserialize, Serialize};

/// What [`contact_forces`] reads off a state; every mean is over the contacts, every fraction over the rods
/// (zero without contacts).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactForces {
    pub contacts: usize,
    /// `<|F_n|>`, `F_n = F - F_t` the normal part of the force on i (its dashpot included).
    pub mean_normal_force: Real,
    /// The median of `|F_n|` (the mean of the two middle ones for an even count).
    pub median_normal_force: Real,
    /// `<|D.e|>`: the centre-to-centre branch `D = R_i - R_j` along the normal `e`.
    pub mean_branch_length: Real,
    /// The contact pressure `(1/3V) sum F.D` (what the observables call `pressure`).
    pub pressure: Real,
    /// `N_c <|F_n|> <|D.e|> / (3V)`: the pressure if force and branch were uncorrelated and the forces
    /// normal; `pressure / pressure_from_mean_force` is the virial check.
    pub pressure_from_mean_force: Real,
    /// `sqrt(<|D_y (x - (x.e) e)|^2>)`: the tangential part of the affine displacement of i's centre
    /// relative to j's per unit strain (`u = gamma y x`), the rate at which a spring would grow if the rods
    /// followed the strain affinely and did not turn.
    pub affine_tangential_per_strain: Real,
    /// Rods with at least one of their own caps in a contact (the contact point at `|s_i| = l_i/2`), and
    /// rods with both caps in contacts: the paper's `f` and its "both ends need to be constrained".
    pub one_cap_rod_fraction: Real,
    pub both_caps_rod_fraction: Real,
}

impl ContactForces {
    /// Forces not known (a sample kept before they were recorded): every number NaN, no contacts counted.
    pub fn unknown() -> Self {
        let nan = Real::NAN;
        ContactForces {
            contacts: 0,
            mean_normal_force: nan,
            median_normal_force: nan,
            mean_branch_length: nan,
            pressure: nan,
            pressure_from_mean_force: nan,
            affine_tangential_per_strain: nan,
            one_cap_rod_fraction: nan,
            both_caps_rod_fraction: nan,
        }
    }
}

/// The normal forces and cap contacts of `state`'s last force evaluation.
pub fn contact_forces(state: &SystemState) -> ContactForces {
    let c = &state.configuration;
    let n = c.len();
    let mut caps = vec![[false; 2]; n];
    let (mut forces, mut branch, mut virial, mut affine2) = (Vec::new(), 0.0, 0.0, 0.0);
    for (e, g) in touching(state) {
        let (i, j) = (e.i as usize, e.j as usize);
        forces.push((e.force - e.tangential_force).norm());
        branch += g.separation.dot(g.normal).abs();
        virial += e.force.dot(g.separation);
        let x_t = Vec3::X - g.normal * g.normal.x;
        affine2 += (x_t * g.separation.y).norm2();
        for (rod, s) in [(i, g.s_i), (j, g.s_j)] {
            if s.abs() >= 0.5 * c.shapes[rod].length {
                caps[rod][(s > 0.0) as usize] = true;
            }
        }
    }
    let m = forces.len();
    if m == 0 {
        return ContactForces::default();
    }
    let v = c.bx.volume();
    let mean = forces.iter().sum::<Real>() / m as Real;
    forces.sort_by(Real::total_cmp);
    let median = if m % 2 == 1 { forces[m / 2] } else { 0.5 * (forces[m / 2 - 1] + forces[m / 2]) };
    let mean_branch = branch / m as Real;
    let rods = |f: fn(&[bool; 2]) -> bool| caps.iter().filter(|c| f(c)).count() as Real / n as Real;
    ContactForces {
        contacts: m,
        mean_normal_force: mean,
        median_normal_force: median,
        mean_branch_length: mean_branch,
        pressure: virial / (3.0 * v),
        pressure_from_mean_force: m as Real * mean * mean_branch / (3.0 * v),
        affine_tangential_per_strain: (affine2 / m as Real).sqrt(),
        one_cap_rod_fraction: rods(|c| c[0] || c[1]),
        both_caps_rod_fraction: rods(|c| c[0] && c[1]),
    }
}
