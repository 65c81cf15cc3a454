//! One force evaluation: every listed pair once, into its slot; then a fixed-order gather per particle.

use super::{CpuBackend, RodProps, RodState, RowSums};
use crate::boundary::LeesEdwardsBox;
use crate::contact::{evaluate_pair, Body, ContactLaw, ContactParameters, PairResult};
use crate::neighbour::NeighbourList;
use crate::vec3::{Real, Vec3};
use rayon::prelude::*;

/// Read-only inputs of a pair pass.
struct PairPass<'a> {
    law: &'a ContactParameters,
    bx: &'a LeesEdwardsBox,
    offset: Real,
    rate: Real,
    spring_dt: Real,
    list: &'a NeighbourList,
    rods: &'a [RodState],
    props: &'a [RodProps],
    omega: &'a [Vec3],
}

impl PairPass<'_> {
    #[inline]
    fn body<L: ContactLaw>(&self, i: usize) -> Body {
        let (r, p) = (&self.rods[i], &self.props[i]);
        Body {
            position: r.position,
            axis: r.axis,
            half_length: p.half_length,
            diameter: p.shape.diameter,
            velocity: r.velocity,
            angular_velocity: if L::DAMPED { self.omega[i] } else { Vec3::ZERO },
        }
    }

    /// Row i: its partners j > i in ascending order.
    #[inline]
    fn row<L: ContactLaw, const SHEAR: bool>(&self, i: usize, out: &mut [PairResult], springs: &mut [Vec3]) -> RowSums {
        let bi = self.body::<L>(i);
        let mut sums = RowSums::default();
        let mut no_spring = Vec3::ZERO;
        for (k, &j) in self.list.row(i).iter().enumerate() {
            let j = j as usize;
            let spring = if L::SPRING { &mut springs[k] } else { &mut no_spring };
            let r = evaluate_pair::<L, SHEAR>(self.law, self.bx, self.offset, &bi, &self.body::<L>(j), self.rate, self.spring_dt, spring);
            if r.in_contact {
                sums.add(&r, self.law.k_n, 0.5 * (bi.diameter + self.props[j].shape.diameter));
            } else {
                // a spring dropped with its contact
                sums.coulomb_loss += r.coulomb_loss;
            }
            out[k] = r;
        }
        sums
    }
}

impl CpuBackend {
    /// Evaluate all contacts with law `L` and gather forces and torques. `spring_dt` is the time over
    /// which the springs are stretched (`dt` in a step, `0` for a re-evaluation at fixed state).
    pub(super) fn evaluate_forces<L: ContactLaw, const SHEAR: bool>(&mut self, spring_dt: Real) {
        let n = self.rods.len();
        let cap = self.list.capacity;
        if L::DAMPED {
            self.omega.resize(n, Vec3::ZERO);
            let (omega, rods, props) = (&mut self.omega, &self.rods, &self.props);
            self.pool.install(|| {
                omega.par_iter_mut().zip(rods.par_iter().zip(props.par_iter())).for_each(|(w, (r, p))| {
                    *w = p.inertia.angular_velocity(r.angular_momentum, r.axis);
                })
            });
        }
        let pass = PairPass {
            law: &self.law,
            bx: &self.bx,
            offset: self.bx.lees_edwards_offset(),
            rate: if SHEAR { self.drive.rate_at(self.time) } else { 0.0 },
            spring_dt,
            list: &self.list,
            rods: &self.rods,
            props: &self.props,
            omega: &self.omega,
        };
        let (results, row_sums, springs) = (&mut self.results, &mut self.row_sums, &mut self.history.springs);
        self.pool.install(|| {
            let rows = results.par_chunks_mut(cap).zip(row_sums.par_iter_mut()).enumerate();
            if L::SPRING {
                rows.zip(springs.par_chunks_mut(cap)).for_each(|((i, (out, sums)), xi)| *sums = pass.row::<L, SHEAR>(i, out, xi));
            } else {
                rows.for_each(|(i, (out, sums))| *sums = pass.row::<L, SHEAR>(i, out, &mut []));
            }
        });
        if self.history.has_reference() {
            // a reference contact that has ended no longer counts, even if it forms again
            let (refs, results, list) = (&mut self.history.reference_overlap, &self.results, &self.list);
            self.pool.install(|| {
                refs.par_chunks_mut(cap).zip(results.par_chunks(cap)).enumerate().for_each(|(i, (d0, res))| {
                    for k in 0..list.count[i] as usize {
                        if !res[k].in_contact {
                            d0[k] = Real::NAN;
                        }
                    }
                })
            });
        }
        self.gather();
    }

    /// Forces and torques from the slots, and the totals, in a fixed order.
    pub(super) fn gather(&mut self) {
        let n = self.rods.len();
        self.force.resize(n, Vec3::ZERO);
        self.torque.resize(n, Vec3::ZERO);
        let (force, torque, results, list) = (&mut self.force, &mut self.torque, &self.results, &self.list);
        let cap = list.capacity;
        self.pool.install(|| {
            force.par_iter_mut().zip(torque.par_iter_mut()).enumerate().for_each(|(i, (f, t))| {
                let (mut fs, mut ts) = (Vec3::ZERO, Vec3::ZERO);
                for r in &results[i * cap..i * cap + list.count[i] as usize] {
                    if r.in_contact {
                        fs += r.force;
                        ts += r.torque_i;
                    }
                }
                let rev = &list.reverse_slots[list.reverse_offsets[i] as usize..list.reverse_offsets[i + 1] as usize];
                for &slot in rev {
                    let r = &results[slot as usize];
                    if r.in_contact {
                        fs -= r.force;
                        ts += r.torque_j;
                    }
                }
                *f = fs;
                *t = ts;
            })
        });
        let mut totals = RowSums::default();
        for s in &self.row_sums {
            totals.virial_xy += s.virial_xy;
            totals.viscous_power += s.viscous_power;
            totals.coulomb_loss += s.coulomb_loss;
            totals.elastic_energy += s.elastic_energy;
            totals.max_overlap_ratio = totals.max_overlap_ratio.max(s.max_overlap_ratio);
        }
        self.totals = totals;
    }
}
