//! Observables at a sample point, reduced on the device (the CPU twin: `cpu/observe.rs`; the kernels:
//! `shaders/observe.wgsl`): each rod's share from the recorded slots of the last evaluation, then per
//! system fixed-order sums into its scalars, which are all a sample reads back (`scalar::LEN` f64). The
//! reference point (`mark_reference`) is set there too.

use super::layout::{obs, scalar, Buffer};
use super::{Params, Systems};
use crate::observables::{Energies, Observables, Tensor};
use crate::vec3::{Real, Vec3};

impl Systems {
    /// Reduce system `k`'s observables on the device (and, with `mark`, start its energy budget and take
    /// the reference overlaps and heights there); its scalars afterwards.
    fn reduce_observables(&mut self, k: usize, mark: bool) -> Vec<f64> {
        let skin = self.hosts[k].numerics.skin;
        let grid = self.grid(skin).expect("the grid of a system's own skin");
        let params = Params { mark: mark as u32, ..self.base_params(k, skin, &grid) };
        self.write_params(&self.blocks_for(&[(k, params)]));
        self.submit(|pass, e| {
            e.bind(pass, 0);
            e.per_particle(pass, &e.p.observe_rows);
            e.per_system(pass, &e.p.observe_totals);
            if mark {
                e.per_particle(pass, &e.p.mark_rows);
            }
        });
        self.buffers.read(&self.gpu, Buffer::Scalars, k, 0, scalar::LEN)
    }

    /// System `k`'s scalars with its current observables (reduced once per state).
    fn observed(&mut self, k: usize) -> Vec<f64> {
        if let Some(s) = &self.hosts[k].observed {
            return s.clone();
        }
        let s = self.reduce_observables(k, false);
        self.hosts[k].observed = Some(s.clone());
        s
    }

    /// The most contacts one rod of system `k` has at the last evaluation.
    pub(super) fn mark_reference(&mut self, k: usize) {
        self.hosts[k].has_reference = true;
        self.hosts[k].has_reference_y = true;
        self.reduce_observables(k, true);
        self.hosts[k].touched();
    }

    pub(super) fn observe(&mut self, k: usize) -> Observables {
        let s = self.observed(k);
        let o = |f: usize| s[scalar::OBSERVED + f];
        let tensor = |first: usize| -> Tensor { std::array::from_fn(|a| std::array::from_fn(|b| o(first + 3 * a + b))) };
        let count = |f: usize| o(f) as usize;
        let (h, n) = (&self.hosts[k], self.n());
        let contacts = count(obs::CONTACTS);
        let nc = contacts.max(1) as Real;
        let remaining = count(obs::REFERENCE_REMAINING);
        let contact_stress = tensor(obs::STRESS);
        let shear_stress = -contact_stress[0][1];
        let shear_stress_tangential = -o(obs::TANGENTIAL_XY);
        let mut e = Energies {
            normal: o(obs::NORMAL_ENERGY),
            tangential: o(obs::TANGENTIAL_ENERGY),
            kinetic_translational: o(obs::KINETIC_TRANSLATIONAL),
            kinetic_rotational: o(obs::KINETIC_ROTATIONAL),
            work: s[scalar::WORK],
            viscous_dissipation: s[scalar::VISCOUS],
            coulomb_dissipation: s[scalar::COULOMB],
            balance_residual: 0.0,
        };
        e.balance_residual = e.work
            - (e.potential() - s[scalar::REFERENCE_POTENTIAL])
            - (e.kinetic() - s[scalar::REFERENCE_KINETIC])
            - e.viscous_dissipation
            - e.coulomb_dissipation;
        Observables {
            step: h.step,
            time: h.time,
            strain: h.strain,
            strain_rate: h.drive.rate_at(h.time),
            contact_stress,
            kinetic_stress: tensor(obs::KINETIC_STRESS),
            pressure: (contact_stress[0][0] + contact_stress[1][1] + contact_stress[2][2]) / 3.0,
            shear_stress,
            shear_stress_normal: shear_stress - shear_stress_tangential,
            shear_stress_tangential,
            shear_stress_side: -o(obs::SIDE_XY),
            shear_stress_end: -o(obs::END_XY),
            contacts,
            contact_number: 2.0 * contacts as Real / n.max(1) as Real,
            end_contact_fraction: o(obs::ENDS) / nc,
            end_contact_rod_fraction: o(obs::END_RODS) / n.max(1) as Real,
            sliding_contacts: count(obs::SLIDING),
            spring_mean_square: o(obs::SPRING2) / nc,
            overlap_mean_square: o(obs::OVERLAP2) / nc,
            mean_normal_force: o(obs::NORMAL_FORCE) / nc,
            reference_overlap_change_mean_square: o(obs::REFERENCE_CHANGE2) / remaining.max(1) as Real,
            reference_contacts_remaining: remaining,
            nonaffine_y_mean_square: if h.has_reference_y { o(obs::NONAFFINE_Y2) / n as Real } else { 0.0 },
            max_overlap_ratio: o(obs::RATIO),
            momentum: Vec3::new(o(obs::MOMENTUM), o(obs::MOMENTUM + 1), o(obs::MOMENTUM + 2)),
            energies: e,
        }
    }
}
