//! The pair pass in lanes: a row's partners four at a time, each pair to the bits of
//! [`evaluate_pair`] alone.
//!
//! The lanes run the common path of [`crate::contact::contact_geometry`] and [`evaluate_pair`] operation for operation
//! (see `lanes`): the minimum image, the clamped closest points of skew backbones, the contact point
//! and its lever arms, the dashpots, the spring's rotation and stretch, and the Coulomb cap as a blend of
//! both outcomes. A lane whose pair leaves that path is evaluated alone by [`evaluate_pair`] itself, in
//! its turn:
//! - nearly parallel axes (`1 - (n_i.n_j)^2` at or below `PARALLEL_TOLERANCE`), whose closest points
//!   take the middle of the overlap;
//! - backbones that cross (the normal then comes from `n_i x n_j`);
//! - an overlap of axes within about 6 degrees, which takes the regularised distance.
//!
//! These are rare (well below one pair in a hundred in the study's packings), so the lanes decide them
//! with a mask and branch only when one occurs. The results, springs and row sums are written and added
//! in the row's slot order, as the scalar pass does, so nothing in a state depends on which pass ran;
//! `tests/pair_kernels.rs` compares the two passes to the bit (every law, at rest and sheared, on
//! isotropic, aligned and crossing packings).

use super::forces::{PairPass, RowOut};
use super::lanes::{F, LANES, M, V};
use super::{ContactParts, RowSums};
use crate::boundary::image_shift;
use crate::contact::{evaluate_pair, pair_apart, Body, ContactLaw, PairResult};
use crate::geometry::{CROSSING_TOLERANCE, PARALLEL_TOLERANCE, SIN2_NONE};
use crate::vec3::{Real, Vec3};

/// What the lanes made of one pair.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum Outcome {
    /// Apart: no contact.
    #[default]
    Apart,
    /// In contact, evaluated in its lane.
    Contact,
    /// Off the lanes' path: evaluated alone by [`evaluate_pair`].
    Alone,
}

/// Four pairs' results, lane by lane (meaningful where the outcome is `Contact`).
#[derive(Default)]
struct PairLanes {
    outcome: [Outcome; LANES],
    force: V,
    tangential_force: V,
    torque_i: V,
    torque_j: V,
    separation: V,
    overlap: F,
    viscous_power: F,
    coulomb_loss: F,
    is_end: M,
    sliding: M,
    /// The springs after the evaluation (with a spring law).
    spring: V,
}

impl PairLanes {
    #[inline(always)]
    fn parts(&self, k: usize) -> ContactParts {
        ContactParts {
            force: self.force.lane(k),
            torque_i: self.torque_i.lane(k),
            separation_y: self.separation.y.0[k],
            overlap: self.overlap.0[k],
            viscous_power: self.viscous_power.0[k],
            coulomb_loss: self.coulomb_loss.0[k],
        }
    }
    #[inline(always)]
    fn result(&self, k: usize) -> PairResult {
        PairResult {
            force: self.force.lane(k),
            tangential_force: self.tangential_force.lane(k),
            torque_i: self.torque_i.lane(k),
            torque_j: self.torque_j.lane(k),
            separation: self.separation.lane(k),
            overlap: self.overlap.0[k],
            viscous_power: self.viscous_power.0[k],
            coulomb_loss: self.coulomb_loss.0[k],
            in_contact: true,
            is_end: self.is_end.0[k],
            sliding: self.sliding.0[k],
        }
    }
}

/// [`image_shift`] in lanes: the signed zero where every lane is inside half an edge (nearly always).
#[inline(always)]
fn image_shifts(x: F, l: Real) -> F {
    if x.abs().lt(F::splat(0.5 * l)).0.iter().all(|&inside| inside) {
        F(x.0.map(|a| (0.0 as Real).copysign(a)))
    } else {
        F(x.0.map(|a| image_shift(a, l)))
    }
}

impl PairPass<'_> {
    /// Row i, the p-th in memory, in lanes (see the module page): what `row_scalar` computes, to the bit.
    #[inline(always)]
    pub(super) fn row_in_lanes<L: ContactLaw, const SHEAR: bool>(&self, p: usize, i: usize, mut out: RowOut<'_>) {
        let bi = &self.bodies[p];
        let row = self.list.row(i);
        let mut sums = RowSums::default();
        for (c, chunk) in row.chunks(LANES).enumerate() {
            let k0 = c * LANES;
            let n = chunk.len();
            // lanes past the row's end repeat its last partner; their outcome is never read
            let bj: [&Body; LANES] = std::array::from_fn(|k| &self.bodies[self.list.rank[chunk[k.min(n - 1)] as usize] as usize]);
            let spring = if L::SPRING { V::gather(|k| out.springs[k0 + k.min(n - 1)]) } else { V::default() };
            let lanes = self.evaluate_lanes::<L, SHEAR>(bi, &bj, spring);
            for (k, bj) in bj.iter().enumerate().take(n) {
                let slot = k0 + k;
                let r = match lanes.outcome[k] {
                    Outcome::Contact => {
                        // the slot and the sums straight from the lanes (a result assembled on the stack and
                        // read back as a whole stalled the loads that followed its stores)
                        if L::SPRING {
                            out.springs[slot] = lanes.spring.lane(k);
                        }
                        out.results[slot] = lanes.result(k);
                        sums.add_parts(lanes.parts(k), self.law.k_n, 0.5 * (bi.diameter + bj.diameter));
                        continue;
                    }
                    Outcome::Apart => {
                        let mut none = Vec3::ZERO;
                        pair_apart::<L>(self.law, if L::SPRING { &mut out.springs[slot] } else { &mut none })
                    }
                    Outcome::Alone => self.evaluate_alone::<L, SHEAR>(bi, bj, &mut out, slot),
                };
                self.record(r, bi, bj, slot, &mut out, &mut sums);
            }
        }
        *out.sums = sums;
    }

    /// Four pairs `(bi, bj[k])` at once: `contact_geometry`, then [`evaluate_pair`]'s law.
    #[inline(always)]
    fn evaluate_lanes<L: ContactLaw, const SHEAR: bool>(&self, bi: &Body, bj: &[&Body; LANES], mut spring: V) -> PairLanes {
        let mut out = PairLanes::default();
        // contact_geometry: the minimum image, first across y (shifting x by the offset), then x and z
        let l = self.bx.lengths;
        let mut d = V::splat(bi.position) - V::gather(|k| bj[k].position);
        let ky = image_shifts(d.y, l.y);
        d.y = d.y - ky * F::splat(l.y);
        d.x = d.x - ky * F::splat(self.offset);
        d.x = d.x - image_shifts(d.x, l.x) * F::splat(l.x);
        d.z = d.z - image_shifts(d.z, l.z) * F::splat(l.z);
        let dj = F(std::array::from_fn(|k| bj[k].diameter));
        let d_ij = F::splat(0.5) * (F::splat(bi.diameter) + dj);

        // closest_parameters, skew axes
        let (n_i, n_j) = (V::splat(bi.axis), V::gather(|k| bj[k].axis));
        let h_i = F::splat(bi.half_length);
        let h_j = F(std::array::from_fn(|k| bj[k].half_length));
        let b = n_i.dot(n_j);
        let (di, dj_) = (n_i.dot(d), n_j.dot(d));
        let denom = F::splat(1.0) - b * b;
        let parallel = denom.gt(F::splat(PARALLEL_TOLERANCE)).not();
        let s = ((b * dj_ - di) / denom).clamp(-h_i, h_i);
        let t = dj_ + b * s;
        let past_j = t.lt(-h_j).or(t.gt(h_j));
        let t_clamped = t.clamp(-h_j, h_j);
        let s_i = past_j.select((b * t_clamped - di).clamp(-h_i, h_i), s);
        let s_j = past_j.select(t_clamped, t);
        let r_ij = d + n_i * s_i - n_j * s_j;
        let r2 = r_ij.norm2();
        let near = r2.gt(d_ij * d_ij * F::splat(1.0 + 1e-12)).not();
        out.outcome = std::array::from_fn(|k| if parallel.0[k] { Outcome::Alone } else { Outcome::Apart });
        if !near.and(parallel.not()).any() {
            return out;
        }

        // finish_closest_points; crossing backbones go alone
        let distance = r2.sqrt();
        let crossing = distance.gt(F::splat(CROSSING_TOLERANCE * 2.0) * (distance + h_i + h_j + F::splat(1.0))).not();
        let e = r_ij / distance;
        let is_end = s_i.abs().ge(h_i).or(s_j.abs().ge(h_j));
        // the regularised distance of nearly parallel axes goes alone
        let smooth = distance.lt(d_ij).and((F::splat(1.0) - b * b).lt(F::splat(SIN2_NONE)));
        let overlap = d_ij - distance;
        let touching = overlap.gt(F::splat(0.0));
        for k in 0..LANES {
            if near.0[k] && !parallel.0[k] {
                out.outcome[k] = if crossing.0[k] || smooth.0[k] {
                    Outcome::Alone
                } else if touching.0[k] {
                    Outcome::Contact
                } else {
                    Outcome::Apart
                };
            }
        }
        if !out.outcome.contains(&Outcome::Contact) {
            return out;
        }

        // the contact point (DistanceGradient::of_point, the lever arms)
        let moment_i = (n_i * s_i).cross(e);
        let moment_j = -(n_j * s_j).cross(e);
        let lever_i = n_i * s_i - e * (F::splat(0.5) * (F::splat(bi.diameter) - overlap));
        let lever_j = n_j * s_j + e * (F::splat(0.5) * (dj - overlap));

        // evaluate_pair
        let law = self.law;
        let elastic = F::splat(law.k_n) * overlap;
        let mut force = e * elastic;
        let mut tangential_force = V::default();
        let mut viscous_power = F::default();
        let mut coulomb_loss = F::default();
        let mut sliding = M::default();
        let mut contact_force = V::default();
        if L::DAMPED {
            let (c_n, c_t) = (F::splat(law.c_n), F::splat(law.c_t));
            let w_i = V::splat(bi.angular_velocity);
            let (v_j, w_j) = (V::gather(|k| bj[k].velocity), V::gather(|k| bj[k].angular_velocity));
            let mut v_c = (V::splat(bi.velocity) + w_i.cross(lever_i)) - (v_j + w_j.cross(lever_j));
            if SHEAR {
                v_c.x = v_c.x + F::splat(self.rate) * d.y;
            }
            let v_n = e * v_c.dot(e);
            let v_t = v_c - v_n;
            let f_n = force - v_n * c_n;
            viscous_power = c_n * v_n.norm2() + c_t * v_t.norm2();
            let mut f_t = v_t * F::splat(-law.c_t);
            if L::SPRING {
                let (k_t, dt) = (F::splat(law.k_t), F::splat(self.spring_dt));
                let len2 = spring.norm2();
                let stored_before = F::splat(0.5 * law.k_t) * len2;
                let projected = spring - e * spring.dot(e);
                let pl2 = projected.norm2();
                let zero = V::default();
                let turned = pl2.gt(F::splat(0.0)).select_v(projected * (len2 / pl2).sqrt(), zero);
                spring = len2.gt(F::splat(0.0)).select_v(turned, spring);
                spring = spring + v_t * dt;
                f_t = f_t - spring * k_t;
                if L::CAP {
                    let cap = F::splat(law.mu) * f_n.norm2().sqrt();
                    let ft2 = f_t.norm2();
                    sliding = ft2.gt(cap * cap);
                    if sliding.any() {
                        let f_s = f_t * (cap / ft2.sqrt());
                        let spring_s = -(f_s + v_t * c_t) / k_t;
                        let viscous_s = c_n * v_n.norm2();
                        let loss_s = -f_s.dot(v_t) * dt - (F::splat(0.5 * law.k_t) * spring_s.norm2() - stored_before);
                        f_t = sliding.select_v(f_s, f_t);
                        spring = sliding.select_v(spring_s, spring);
                        viscous_power = sliding.select(viscous_s, viscous_power);
                        coulomb_loss = sliding.select(loss_s, coulomb_loss);
                    }
                }
            }
            contact_force = f_t - v_n * c_n;
            force = f_n + f_t;
            tangential_force = f_t;
        }
        out.torque_i = moment_i * elastic + lever_i.cross(contact_force);
        out.torque_j = moment_j * elastic - lever_j.cross(contact_force);
        (out.force, out.tangential_force, out.separation, out.overlap) = (force, tangential_force, d, overlap);
        (out.viscous_power, out.coulomb_loss, out.is_end, out.sliding, out.spring) = (viscous_power, coulomb_loss, is_end, sliding, spring);
        out
    }

    /// A pair off the lanes' path, by [`evaluate_pair`] itself.
    #[inline(never)]
    fn evaluate_alone<L: ContactLaw, const SHEAR: bool>(&self, bi: &Body, bj: &Body, out: &mut RowOut<'_>, slot: usize) -> PairResult {
        let mut none = Vec3::ZERO;
        let spring = if L::SPRING { &mut out.springs[slot] } else { &mut none };
        evaluate_pair::<L, SHEAR>(self.law, self.bx, self.offset, bi, bj, self.rate, self.spring_dt, spring)
    }
}
