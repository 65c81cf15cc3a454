//! One force evaluation: every listed pair once, into its slot; then a fixed-order gather per particle.
//!
//! The pair pass reads one packed [`Body`] per rod (filled by [`CpuBackend::fill_bodies`]), writes a slot only for a pair in contact (a slot out of contact keeps only
//! its `in_contact = false`: every reader checks it first) and sums each row's own forces as it goes; the
//! gather then adds the slots where the particle is the partner. The pair pass visits the rows in their
//! memory order (the neighbour list's spatial layout, so that consecutive rows share partners in cache),
//! and the row sums are kept in that order; the sums themselves are those of the module page of `cpu`, in
//! the same order, whatever the layout.

use super::{CpuBackend, PairKernel, RowSums};
use crate::boundary::LeesEdwardsBox;
use crate::contact::{
    evaluate_pair, Body, CappedSpring, ContactLaw, ContactParameters, Elastic, LawKind, PairResult, UncappedSpring, ViscousTangential,
};
use crate::neighbour::NeighbourList;
use crate::vec3::{Real, Vec3};
use rayon::iter::Either;
use rayon::prelude::*;

/// Listed pairs, and those in contact (`CpuBackend::pair_counts`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PairCounts {
    pub listed: u64,
    pub in_contact: u64,
}

/// Read-only inputs of a pair pass.
pub(super) struct PairPass<'a> {
    pub(super) law: &'a ContactParameters,
    pub(super) bx: &'a LeesEdwardsBox,
    pub(super) offset: Real,
    pub(super) rate: Real,
    pub(super) spring_dt: Real,
    pub(super) list: &'a NeighbourList,
    pub(super) bodies: &'a [Body],
    kernel: Kernel,
}

/// How the pass evaluates a row's pairs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kernel {
    /// One at a time, by [`evaluate_pair`].
    Scalar,
    /// In lanes (`pair_lanes`), compiled for the SIMD the machine has.
    Lanes,
    #[cfg(target_arch = "x86_64")]
    LanesAvx2,
}

impl Kernel {
    fn of(kernel: PairKernel) -> Kernel {
        match kernel {
            PairKernel::Scalar => Kernel::Scalar,
            #[cfg(target_arch = "x86_64")]
            PairKernel::Lanes if std::arch::is_x86_feature_detected!("avx2") => Kernel::LanesAvx2,
            PairKernel::Lanes => Kernel::Lanes,
        }
    }
}

/// What one row of the pair pass writes.
pub(super) struct RowOut<'a> {
    pub(super) results: &'a mut [PairResult],
    /// The row's springs (empty without a spring law).
    pub(super) springs: &'a mut [Vec3],
    /// The row's reference overlaps (empty unless a reference is kept).
    reference: &'a mut [Real],
    /// The row's sums, its own forces and torques on i included.
    pub(super) sums: &'a mut RowSums,
}

impl PairPass<'_> {
    /// Row i, the p-th in memory: its partners j > i in ascending order.
    #[inline]
    fn row<L: ContactLaw, const SHEAR: bool>(&self, p: usize, i: usize, out: RowOut<'_>) {
        match self.kernel {
            Kernel::Scalar => self.row_scalar::<L, SHEAR>(p, i, out),
            Kernel::Lanes => self.row_in_lanes::<L, SHEAR>(p, i, out),
            // SAFETY: `Kernel::of` chose this kernel only where the CPU has AVX2
            #[cfg(target_arch = "x86_64")]
            Kernel::LanesAvx2 => unsafe { self.row_in_lanes_avx2::<L, SHEAR>(p, i, out) },
        }
    }

    /// [`Self::row_in_lanes`] compiled for AVX2 (four doubles per register).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn row_in_lanes_avx2<L: ContactLaw, const SHEAR: bool>(&self, p: usize, i: usize, out: RowOut<'_>) {
        self.row_in_lanes::<L, SHEAR>(p, i, out)
    }

    /// Row i one pair at a time, by [`evaluate_pair`]: the reference the lanes are checked against.
    fn row_scalar<L: ContactLaw, const SHEAR: bool>(&self, p: usize, i: usize, mut out: RowOut<'_>) {
        let bi = &self.bodies[p];
        let mut sums = RowSums::default();
        let mut no_spring = Vec3::ZERO;
        for (k, &j) in self.list.row(i).iter().enumerate() {
            let bj = &self.bodies[self.list.rank[j as usize] as usize];
            let spring = if L::SPRING { &mut out.springs[k] } else { &mut no_spring };
            let r = evaluate_pair::<L, SHEAR>(self.law, self.bx, self.offset, bi, bj, self.rate, self.spring_dt, spring);
            self.record(r, bi, bj, k, &mut out, &mut sums);
        }
        *out.sums = sums;
    }

    /// Write the result of the row's k-th pair into its slot and add it to the row's sums.
    #[inline(always)]
    pub(super) fn record(&self, r: PairResult, bi: &Body, bj: &Body, k: usize, out: &mut RowOut<'_>, sums: &mut RowSums) {
        if r.in_contact {
            sums.add(&r, self.law.k_n, 0.5 * (bi.diameter + bj.diameter));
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
    /// The packed rods of the pair pass from the current state, in the rows' memory order (so that a row's
    /// partners, near in space, are near in memory).
    pub(super) fn fill_bodies<L: ContactLaw>(&mut self) {
        let n = self.rods.len();
        self.bodies.resize(n, Body::default());
        let (bodies, rods, props, order) = (&mut self.bodies, &self.rods, &self.props, &self.list.order);
        self.pool.install(|| {
            bodies.par_iter_mut().zip(order.par_iter()).for_each(|(b, &i)| {
                let (r, p) = (&rods[i as usize], &props[i as usize]);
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

    /// An evaluation whose springs advance by the relative displacement of the contact points that an affine
    /// shift by `d_gamma` made (the rods at rest: the shift's flow is the only motion), as the dynamics'
    /// springs advance under a shear rate over a step.
    pub(super) fn advance_springs_affinely<L: ContactLaw>(&mut self, d_gamma: Real) {
        self.fill_bodies::<L>();
        for b in &mut self.bodies {
            (b.velocity, b.angular_velocity) = (Vec3::ZERO, Vec3::ZERO);
        }
        self.pair_pass_at::<L, true>(1.0, d_gamma);
        self.gather();
        self.energy.coulomb_dissipation += self.totals.coulomb_loss;
    }

    /// The pair pass alone, `times` times over, at the current state and law, with the springs not
    /// stretched (`spring_dt = 0`) and the forces not gathered: what `rodpack bench pairs` times, per
    /// listed pair. Returns the listed pairs and those found in contact by the last pass.
    pub fn repeat_pair_pass(&mut self, times: u64) -> PairCounts {
        let shear = !self.drive.is_rest();
        dispatch_law!(self.kind, L => {
            self.fill_bodies::<L>();
            for _ in 0..times {
                if shear { self.pair_pass::<L, true>(0.0) } else { self.pair_pass::<L, false>(0.0) }
            }
        });
        self.pair_counts()
    }

    /// The listed pairs, and those in contact at the last force evaluation.
    pub fn pair_counts(&self) -> PairCounts {
        let list = &self.list;
        let listed = list.count.iter().map(|&c| c as u64).sum();
        let in_contact = (0..self.rods.len())
            .map(|i| (0..list.count[i] as usize).filter(|&k| self.results[list.slot(i, k)].in_contact).count() as u64)
            .sum();
        PairCounts { listed, in_contact }
    }

    /// The pair pass on the packed rods (see the module page): slots, row sums and each row's own forces.
    pub(super) fn pair_pass<L: ContactLaw, const SHEAR: bool>(&mut self, spring_dt: Real) {
        let rate = if SHEAR { self.drive.rate_at(self.time) } else { 0.0 };
        self.pair_pass_at::<L, SHEAR>(spring_dt, rate)
    }

    /// [`Self::pair_pass`] at the shear rate `rate`.
    fn pair_pass_at<L: ContactLaw, const SHEAR: bool>(&mut self, spring_dt: Real, rate: Real) {
        let n = self.rods.len();
        let cap = self.list.capacity;
        self.force.resize(n, Vec3::ZERO);
        self.torque.resize(n, Vec3::ZERO);
        let pass = PairPass {
            law: &self.law,
            bx: &self.bx,
            offset: self.bx.lees_edwards_offset(),
            rate,
            spring_dt,
            list: &self.list,
            bodies: &self.bodies,
            kernel: Kernel::of(self.options.pair_kernel),
        };
        let springs = if L::SPRING { &mut self.history.springs[..] } else { &mut [][..] };
        let (results, row_sums, order) = (&mut self.results, &mut self.row_sums, &self.list.order);
        let reference = &mut self.history.reference_overlap;
        self.pool.install(|| {
            results
                .par_chunks_mut(cap)
                .zip(rows_of(springs, cap, n))
                .zip(rows_of(reference, cap, n))
                .zip(row_sums.par_iter_mut().zip(order.par_iter()))
                .enumerate()
                .for_each(|(p, (((results, springs), reference), (sums, &i)))| {
                    pass.row::<L, SHEAR>(p, i as usize, RowOut { results, springs, reference, sums })
                });
        });
    }

    /// Add to each particle's own-row sums the slots where it is the partner; then the totals, in a fixed
    /// order.
    pub(super) fn gather(&mut self) {
        let n = self.rods.len();
        self.force.resize(n, Vec3::ZERO);
        self.torque.resize(n, Vec3::ZERO);
        self.add_partner_slots();
        let (force, torque, list, rows) = (&mut self.force, &mut self.torque, &self.list, &self.row_sums);
        self.pool.install(|| {
            force.par_iter_mut().zip(torque.par_iter_mut()).zip(list.rank.par_iter()).for_each(|((f, t), &p)| {
                let s = &rows[p as usize];
                (*f, *t) = (s.force, s.torque);
            })
        });
        self.sum_rows();
    }

    /// Continue every row's own force and torque with the slots where its particle is the partner, in
    /// ascending order, in the rows' memory order (the partner slots of rods near in space are near in
    /// memory): each row then holds its particle's total.
    fn add_partner_slots(&mut self) {
        let (rows, results, list) = (&mut self.row_sums, &self.results, &self.list);
        self.pool.install(|| {
            rows.par_iter_mut().zip(list.order.par_iter()).for_each(|(s, &i)| {
                let i = i as usize;
                let (mut fs, mut ts) = (s.force, s.torque);
                for &slot in &list.reverse_slots[list.reverse_offsets[i] as usize..list.reverse_offsets[i + 1] as usize] {
                    let r = &results[slot as usize];
                    if r.in_contact {
                        fs -= r.force;
                        ts += r.torque_j;
                    }
                }
                (s.force, s.torque) = (fs, ts);
            })
        });
    }

    /// [`Self::gather`] and the second half kick of a step (`half` = dt/2), in one pass.
    pub(super) fn gather_and_kick(&mut self, half: Real) {
        self.add_partner_slots();
        let (force, torque, list, rows) = (&mut self.force, &mut self.torque, &self.list, &self.row_sums);
        let (rods, props) = (&mut self.rods, &self.props);
        self.pool.install(|| {
            force
                .par_iter_mut()
                .zip(torque.par_iter_mut())
                .zip(rods.par_iter_mut().zip(props.par_iter()))
                .zip(list.rank.par_iter())
                .for_each(|(((f, t), (r, p)), &q)| {
                    let s = &rows[q as usize];
                    (*f, *t) = (s.force, s.torque);
                    r.velocity += *f * (half / p.shape.mass);
                    r.angular_momentum += *t * half;
                })
        });
        self.sum_rows();
    }

    /// Every row's sums from its slots, as the pair pass forms them (a state import, whose slots hold the
    /// saved results).
    pub(super) fn restore_rows(&mut self) {
        let (list, results, props, k_n) = (&self.list, &self.results, &self.props, self.law.k_n);
        for (s, &i) in self.row_sums.iter_mut().zip(&list.order) {
            let i = i as usize;
            let mut sums = RowSums::default();
            for (k, &j) in list.row(i).iter().enumerate() {
                let r = &results[list.slot(i, k)];
                if r.in_contact {
                    sums.add(r, k_n, 0.5 * (props[i].shape.diameter + props[j as usize].shape.diameter));
                }
            }
            *s = sums;
        }
    }

    /// The totals of the last evaluation: the row sums added in particle order.
    fn sum_rows(&mut self) {
        let mut totals = RowSums::default();
        for &p in &self.list.rank {
            let s = &self.row_sums[p as usize];
            totals.virial_xy += s.virial_xy;
            totals.viscous_power += s.viscous_power;
            totals.coulomb_loss += s.coulomb_loss;
            totals.elastic_energy += s.elastic_energy;
            totals.max_overlap_ratio = totals.max_overlap_ratio.max(s.max_overlap_ratio);
        }
        self.totals = totals;
    }
}
