//! What a backend reports at a sample point (MODEL.md, "Stress and observables").
//!
//! Stresses are in `k_n / d`, energies in `k_n d^2`. `P_ab = (1/V) sum_contacts F^a D^b` with `F` the force
//! on i and `D = R_i - R_j`; `shear_stress = -P_xy` of the contact part (positive when the packing resists
//! a positive strain). The kinetic part `(1/V) sum m u^a u^b` is reported separately and does not enter
//! `shear_stress` or the work: the equations of motion carry no SLLOD term (see `crate::cpu`).

use crate::vec3::{Real, Vec3};
use serde::{Deserialize, Serialize};

pub type Tensor = [[Real; 3]; 3];

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Energies {
    /// `E_n = sum 1/2 k_n delta^2`.
    pub normal: Real,
    /// `E_t = sum 1/2 k_t |xi|^2`.
    pub tangential: Real,
    /// `sum 1/2 m u^2` (peculiar velocities).
    pub kinetic_translational: Real,
    /// `sum 1/2 L.w`.
    pub kinetic_rotational: Real,
    /// Work of the imposed strain since the reference point, `V int sigma dgamma`.
    pub work: Real,
    /// `int sum (c_n v_n^2 + c_t v_t^2) dt` since the reference point.
    pub viscous_dissipation: Real,
    /// Spring energy removed by the Coulomb cap since the reference point.
    pub coulomb_dissipation: Real,
    /// `W - dE_pot - dE_kin - D_visc - D_coulomb` since the reference point.
    pub balance_residual: Real,
}

impl Energies {
    pub fn potential(&self) -> Real {
        self.normal + self.tangential
    }
    pub fn kinetic(&self) -> Real {
        self.kinetic_translational + self.kinetic_rotational
    }
    /// The balance residual relative to the work (`NaN` when no work was done).
    pub fn relative_balance_residual(&self) -> Real {
        self.balance_residual / self.work.abs()
    }
}

/// The energy budget between two samples of one run, term by term: `W = dE_n + dE_t + dK + D_visc +
/// D_coulomb + residual`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyBudget {
    pub work: Real,
    pub normal_change: Real,
    pub tangential_change: Real,
    pub kinetic_change: Real,
    pub viscous_dissipation: Real,
    pub coulomb_dissipation: Real,
    pub residual: Real,
}

impl EnergyBudget {
    /// From `start` to `end` (samples of the same run: the accumulators count from its reference point).
    pub fn between(start: &Energies, end: &Energies) -> Self {
        EnergyBudget {
            work: end.work - start.work,
            normal_change: end.normal - start.normal,
            tangential_change: end.tangential - start.tangential,
            kinetic_change: end.kinetic() - start.kinetic(),
            viscous_dissipation: end.viscous_dissipation - start.viscous_dissipation,
            coulomb_dissipation: end.coulomb_dissipation - start.coulomb_dissipation,
            residual: end.balance_residual - start.balance_residual,
        }
    }

    /// The residual over every flow of the budget, `|W| + |dE_n| + |dE_t| + |dK| + D_visc + D_coulomb`: a
    /// fraction of what moved, where the residual over `W` alone grows without bound when the work nearly
    /// cancels against a large change of the stored energy (`NaN` when nothing moved).
    pub fn residual_over_flows(&self) -> Real {
        let flows = self.work.abs()
            + self.normal_change.abs()
            + self.tangential_change.abs()
            + self.kinetic_change.abs()
            + self.viscous_dissipation.abs()
            + self.coulomb_dissipation.abs();
        self.residual / flows
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Observables {
    pub step: u64,
    pub time: Real,
    pub strain: Real,
    pub strain_rate: Real,
    /// Contact (virial) part of the pressure tensor.
    pub contact_stress: Tensor,
    /// Kinetic part of the pressure tensor.
    pub kinetic_stress: Tensor,
    /// `tr(P_contact)/3`.
    pub pressure: Real,
    /// `-P_xy` of the contact part.
    pub shear_stress: Real,
    /// `shear_stress` from the normal and the tangential parts of the contact forces.
    pub shear_stress_normal: Real,
    pub shear_stress_tangential: Real,
    /// `shear_stress` from side contacts and from end contacts.
    pub shear_stress_side: Real,
    pub shear_stress_end: Real,
    pub contacts: usize,
    /// `z = 2 N_c / N`.
    pub contact_number: Real,
    /// Fraction of contacts that are end contacts.
    pub end_contact_fraction: Real,
    /// Fraction of rods that take part in at least one end contact (the paper's `f`; both rods of an
    /// end contact count).
    pub end_contact_rod_fraction: Real,
    pub sliding_contacts: usize,
    /// `<xi.xi>` over contacts.
    pub spring_mean_square: Real,
    /// `<delta^2>` over contacts.
    pub overlap_mean_square: Real,
    /// `<|F_n|>` over contacts, `F_n = F - F_t` (the median and the rest: [`crate::contact_forces`]).
    pub mean_normal_force: Real,
    /// `<(delta - delta_0)^2>` over the contacts present at the reference point that still exist.
    pub reference_overlap_change_mean_square: Real,
    /// How many of the reference contacts still exist.
    pub reference_contacts_remaining: usize,
    /// `(1/N) sum (Y_i - Y_i(0))^2` from unwrapped coordinates, since the reference point.
    pub nonaffine_y_mean_square: Real,
    /// Largest `delta / d_ij`.
    pub max_overlap_ratio: Real,
    /// `sum m u` (should stay zero).
    pub momentum: Vec3,
    pub energies: Energies,
}

impl Observables {
    /// `-K_xy` of the kinetic part `K = (1/V) sum m u u` (peculiar velocities), the kinetic counterpart
    /// of `shear_stress`.
    pub fn kinetic_shear_stress(&self) -> Real {
        -self.kinetic_stress[0][1]
    }

    /// `tr(K)/3` of the kinetic part.
    pub fn kinetic_pressure(&self) -> Real {
        (self.kinetic_stress[0][0] + self.kinetic_stress[1][1] + self.kinetic_stress[2][2]) / 3.0
    }
}
