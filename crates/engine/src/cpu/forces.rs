//! One force evaluation: every listed pair once, into its slot; then a fixed-order gather per particle.
//!
//! The pair pass reads one packed [`Body`] per rod (filled by the drift of a step, or by
//! [`CpuBackend::fill_bodies`]), writes a slot only for a pair in contact (a slot out of contact keeps only
//! its `in_contact = false`: every reader checks it first) and sums each row's own forces as it goes; the
//! gather then adds the slots where the particle is the partner. The sums are those of the module page of
//! `cpu`, in the same order.

use super::{CpuBackend, RowSums};
use crate::boundary::LeesEdwardsBox;
use crate::contact::{evaluate_pair, Body, ContactLaw, ContactParameters, PairResult};
use crate::neighbour::NeighbourList;
use crate::vec3::{Real, Vec3};
use rayon::iter::Either;
use rayon::prelude::*;

/// Read-only inputs of a pair pass.
struct PairPass<'a> {
    law: &'a ContactParameters,
    bx: &'a LeesEdwardsBox,
    offset: Real,
    rate: Real,
    spring_dt: Real,
    list: &'a NeighbourList,
    bodies: &'a [Body],
}

/// What one row of the pair pass writes.
struct RowOut<'a> {
    results: &'a mut [PairResult],
    /// The row's springs (empty without a spring law).
    springs: &'a mut [Vec3],
    /// The row's reference overlaps (empty unless a reference is kept).
    reference: &'a mut [Real],
    sums: &'a mut RowSums,
    /// The sums of the row's own forces and torques on i, in slot order.
    force: &'a mut Vec3,
    torque: &'a mut Vec3,
}

impl PairPass<'_> {
    /// Row i: its partners j > i in ascending order.
    #[inline]
    fn row<L: ContactLaw, const SHEAR: bool>(&self, i: usize, out: RowOut<'_>) {
        let bi = &self.bodies[i];
        let mut sums = RowSums::default();
        let (mut fs, mut ts) = (Vec3::ZERO, Vec3::ZERO);
        let mut no_spring = Vec3::ZERO;
        for (k, &j) in self.list.row(i).iter().enumerate() {
            let bj = &self.bodies[j as usize];
            let spring = if L::SPRING { &mut out.springs[k] } else { &mut no_spring };
            let r = evaluate_pair::<L, SHEAR>(self.law, self.bx, self.offset, bi, bj, self.rate, self.spring_dt, spring);
            if r.in_contact {
                sums.add(&r, self.law.k_n, 0.5 * (bi.diameter + bj.diameter));
                fs += r.force;
                ts += r.torque_i;
                out.results[k] = r;
            } else {
                // a spring dropped with its contact
                sums.coulomb_loss += r.coulomb_loss;
                out.results[k].in_contact = false;
                if let Some(d0) = out.reference.get_mut(k) {
                    // a reference contact that has ended no longer counts, even if it forms again
                    *d0 = Real::NAN;
                }
            }
        }
        *out.sums = sums;
        *out.force = fs;
        *out.torque = ts;
    }
}

/// The rows of a per-slot buffer, or empty rows where the buffer is not kept.
fn rows_of<T: Send>(buffer: &mut [T], capacity: usize, rows: usize) -> impl IndexedParallelIterator<Item = &mut [T]> {
    if buffer.is_empty() {
        Either::Right((0..rows).into_par_iter().map(|_| <&mut [T]>::default()))
    } else {
        Either::Left(buffer.par_chunks_mut(capacity))
    }
}

impl CpuBackend {
    /// The packed rods of the pair pass from the current state (outside a step, whose drift fills them).
    pub(super) fn fill_bodies<L: ContactLaw>(&mut self) {
        let n = self.rods.len();
        self.bodies.resize(n, Body::default());
        let (bodies, rods, props) = (&mut self.bodies, &self.rods, &self.props);
        self.pool.install(|| {
            bodies.par_iter_mut().zip(rods.par_iter().zip(props.par_iter())).for_each(|(b, (r, p))| {
                *b = Body {
                    position: r.position,
                    axis: r.axis,
                    half_length: p.half_length,
                    diameter: p.shape.diameter,
                    velocity: r.velocity,
                    angular_velocity: if L::DAMPED { p.inertia.angular_velocity(r.angular_momentum, r.axis) } else { Vec3::ZERO },
                }
            })
        });
    }

    /// Evaluate all contacts with law `L` and gather forces and torques. `spring_dt` is the time over
    /// which the springs are stretched (`dt` in a step, `0` for a re-evaluation at fixed state).
    pub(super) fn evaluate_forces<L: ContactLaw, const SHEAR: bool>(&mut self, spring_dt: Real) {
        self.fill_bodies::<L>();
        self.pair_pass::<L, SHEAR>(spring_dt);
        self.gather();
    }

    /// The pair pass on the packed rods (see the module page): slots, row sums and each row's own forces.
    pub(super) fn pair_pass<L: ContactLaw, const SHEAR: bool>(&mut self, spring_dt: Real) {
        let n = self.rods.len();
        let cap = self.list.capacity;
        self.force.resize(n, Vec3::ZERO);
        self.torque.resize(n, Vec3::ZERO);
        let pass = PairPass {
            law: &self.law,
            bx: &self.bx,
            offset: self.bx.lees_edwards_offset(),
            rate: if SHEAR { self.drive.rate_at(self.time) } else { 0.0 },
            spring_dt,
            list: &self.list,
            bodies: &self.bodies,
        };
        let springs = if L::SPRING { &mut self.history.springs[..] } else { &mut [][..] };
        let (results, row_sums) = (&mut self.results, &mut self.row_sums);
        let (reference, force, torque) = (&mut self.history.reference_overlap, &mut self.force, &mut self.torque);
        self.pool.install(|| {
            results
                .par_chunks_mut(cap)
                .zip(rows_of(springs, cap, n))
                .zip(rows_of(reference, cap, n))
                .zip(row_sums.par_iter_mut().zip(force.par_iter_mut().zip(torque.par_iter_mut())))
                .enumerate()
                .for_each(|(i, (((results, springs), reference), (sums, (force, torque))))| {
                    pass.row::<L, SHEAR>(i, RowOut { results, springs, reference, sums, force, torque })
                });
        });
    }

    /// Add to each particle's own-row sums the slots where it is the partner; then the totals, in a fixed
    /// order.
    pub(super) fn gather(&mut self) {
        let (force, torque, results, list) = (&mut self.force, &mut self.torque, &self.results, &self.list);
        self.pool.install(|| {
            force.par_iter_mut().zip(torque.par_iter_mut()).enumerate().for_each(|(i, (f, t))| add_partner_slots(list, results, i, f, t))
        });
        self.sum_rows();
    }

    /// [`Self::gather`] and the second half kick of a step (`half` = dt/2), in one pass.
    pub(super) fn gather_and_kick(&mut self, half: Real) {
        let (force, torque, results, list) = (&mut self.force, &mut self.torque, &self.results, &self.list);
        let (rods, props) = (&mut self.rods, &self.props);
        self.pool.install(|| {
            force.par_iter_mut().zip(torque.par_iter_mut()).zip(rods.par_iter_mut().zip(props.par_iter())).enumerate().for_each(
                |(i, ((f, t), (r, p)))| {
                    add_partner_slots(list, results, i, f, t);
                    r.velocity += *f * (half / p.shape.mass);
                    r.angular_momentum += *t * half;
                },
            )
        });
        self.sum_rows();
    }

    /// The sums of row i's own slots in contact, as the pair pass forms them (a state import).
    pub(super) fn own_row_sums(&self, i: usize) -> (Vec3, Vec3) {
        let cap = self.list.capacity;
        let (mut fs, mut ts) = (Vec3::ZERO, Vec3::ZERO);
        for r in &self.results[i * cap..i * cap + self.list.count[i] as usize] {
            if r.in_contact {
                fs += r.force;
                ts += r.torque_i;
            }
        }
        (fs, ts)
    }

    /// The totals of the last evaluation: the row sums added in particle order.
    fn sum_rows(&mut self) {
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

/// Continue particle i's sums (its own row's) with the slots where it is the partner, in ascending order.
#[inline]
fn add_partner_slots(list: &NeighbourList, results: &[PairResult], i: usize, f: &mut Vec3, t: &mut Vec3) {
    let (mut fs, mut ts) = (*f, *t);
    for &slot in &list.reverse_slots[list.reverse_offsets[i] as usize..list.reverse_offsets[i + 1] as usize] {
        let r = &results[slot as usize];
        if r.in_contact {
            fs -= r.force;
            ts += r.torque_j;
        }
    }
    *f = fs;
    *t = ts;
}
