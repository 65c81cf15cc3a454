//! Observables at a sample point, from the slots of the last force evaluation (sequential, fixed order).

use super::CpuBackend;
use crate::observables::{Energies, Observables, Tensor};
use crate::vec3::{Real, Vec3};

fn add_outer(t: &mut Tensor, a: Vec3, b: Vec3, scale: Real) {
    let o = a.outer(b);
    for r in 0..3 {
        for c in 0..3 {
            t[r][c] += scale * o[r][c];
        }
    }
}

impl CpuBackend {
    pub(super) fn kinetic_energies(&self) -> (Real, Real) {
        let (mut et, mut er) = (0.0, 0.0);
        for (r, p) in self.rods.iter().zip(&self.props) {
            et += 0.5 * p.shape.mass * r.velocity.norm2();
            er += p.inertia.rotational_energy(r.angular_momentum, r.axis);
        }
        (et, er)
    }

    pub(super) fn spring_energy(&self) -> Real {
        let k_t = self.law.k_t;
        let mut e = 0.0;
        if self.history.has_springs() {
            for i in 0..self.rods.len() {
                for k in 0..self.list.count[i] as usize {
                    e += 0.5 * k_t * self.history.springs[self.list.slot(i, k)].norm2();
                }
            }
        }
        e
    }

    /// Unwrapped `Y` of particle i.
    pub(super) fn unwrapped_y(&self, i: usize) -> Real {
        let r = &self.rods[i];
        r.position.y + r.y_images as Real * self.bx.lengths.y
    }

    pub(super) fn set_reference(&mut self) {
        let (et, er) = self.kinetic_energies();
        self.energy = crate::state::EnergyAccumulators {
            reference_potential: self.totals.elastic_energy + self.spring_energy(),
            reference_kinetic: et + er,
            ..Default::default()
        };
        self.reference_y = (0..self.rods.len()).map(|i| self.unwrapped_y(i)).collect();
        let mut d0 = vec![Real::NAN; self.list.slots()];
        for i in 0..self.rods.len() {
            for k in 0..self.list.count[i] as usize {
                let slot = self.list.slot(i, k);
                let r = &self.results[slot];
                if r.in_contact {
                    d0[slot] = r.overlap;
                }
            }
        }
        self.history.reference_overlap = d0;
    }

    pub(super) fn observables(&self) -> Observables {
        let n = self.rods.len();
        let v = self.bx.volume();
        let mut o = Observables {
            step: self.step,
            time: self.time,
            strain: self.bx.strain,
            strain_rate: self.drive.rate_at(self.time),
            ..Default::default()
        };
        let (mut tangential, mut side, mut end) = ([[0.0; 3]; 3], [[0.0; 3]; 3], [[0.0; 3]; 3]);
        let (mut ends, mut xi2, mut d2, mut dd0, mut e_n, mut e_t, mut f_n) = (0usize, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut in_end_contact = vec![false; n];
        for i in 0..n {
            for (k, &j) in self.list.row(i).iter().enumerate() {
                let slot = self.list.slot(i, k);
                let r = &self.results[slot];
                if !r.in_contact {
                    continue;
                }
                o.contacts += 1;
                add_outer(&mut o.contact_stress, r.force, r.separation, 1.0 / v);
                add_outer(&mut tangential, r.tangential_force, r.separation, 1.0 / v);
                add_outer(if r.is_end { &mut end } else { &mut side }, r.force, r.separation, 1.0 / v);
                ends += r.is_end as usize;
                if r.is_end {
                    in_end_contact[i] = true;
                    in_end_contact[j as usize] = true;
                }
                o.sliding_contacts += r.sliding as usize;
                d2 += r.overlap * r.overlap;
                f_n += (r.force - r.tangential_force).norm();
                e_n += 0.5 * self.law.k_n * r.overlap * r.overlap;
                let d_ij = 0.5 * (self.props[i].shape.diameter + self.props[j as usize].shape.diameter);
                o.max_overlap_ratio = o.max_overlap_ratio.max(r.overlap / d_ij);
                if let Some(xi) = self.history.springs.get(slot) {
                    xi2 += xi.norm2();
                    e_t += 0.5 * self.law.k_t * xi.norm2();
                }
                if let Some(&d0) = self.history.reference_overlap.get(slot) {
                    if !d0.is_nan() {
                        o.reference_contacts_remaining += 1;
                        dd0 += (r.overlap - d0) * (r.overlap - d0);
                    }
                }
            }
        }
        let nc = o.contacts.max(1) as Real;
        o.contact_number = 2.0 * o.contacts as Real / n.max(1) as Real;
        o.end_contact_fraction = ends as Real / nc;
        o.end_contact_rod_fraction = in_end_contact.iter().filter(|e| **e).count() as Real / n.max(1) as Real;
        o.spring_mean_square = xi2 / nc;
        o.overlap_mean_square = d2 / nc;
        o.mean_normal_force = f_n / nc;
        o.reference_overlap_change_mean_square = dd0 / o.reference_contacts_remaining.max(1) as Real;
        o.pressure = (o.contact_stress[0][0] + o.contact_stress[1][1] + o.contact_stress[2][2]) / 3.0;
        o.shear_stress = -o.contact_stress[0][1];
        o.shear_stress_tangential = -tangential[0][1];
        o.shear_stress_normal = o.shear_stress - o.shear_stress_tangential;
        o.shear_stress_side = -side[0][1];
        o.shear_stress_end = -end[0][1];
        for (r, p) in self.rods.iter().zip(&self.props) {
            add_outer(&mut o.kinetic_stress, r.velocity, r.velocity, p.shape.mass / v);
            o.momentum += r.velocity * p.shape.mass;
        }
        if self.reference_y.len() == n {
            o.nonaffine_y_mean_square = (0..n).map(|i| (self.unwrapped_y(i) - self.reference_y[i]).powi(2)).sum::<Real>() / n as Real;
        }
        let (et, er) = self.kinetic_energies();
        let a = &self.energy;
        let mut e = Energies {
            normal: e_n,
            tangential: e_t,
            kinetic_translational: et,
            kinetic_rotational: er,
            work: a.work,
            viscous_dissipation: a.viscous_dissipation,
            coulomb_dissipation: a.coulomb_dissipation,
            balance_residual: 0.0,
        };
        e.balance_residual = a.work
            - (e.potential() - a.reference_potential)
            - (e.kinetic() - a.reference_kinetic)
            - a.viscous_dissipation
            - a.coulomb_dissipation;
        o.energies = e;
        o
    }
}
