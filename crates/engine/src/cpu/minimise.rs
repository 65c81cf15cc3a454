//! FIRE 2.0 on translations and rotations with the elastic law, or with the current law's springs and
//! Coulomb cap and the contact history carried (`FireOptions::friction`; see `crate::fire`).

use super::{rotate_axis, CpuBackend};
use crate::contact::{CappedSpring, ContactLaw, ContactParameters, Elastic, LawKind, UncappedSpring};
use crate::error::EngineError;
use crate::fire::{FireAction, FireControl, FireHooks, FireOptions, FireProgress, FireReport, FireRun, FireStopped, StallWatch};
use crate::time_step::fire_stability_limit;
use crate::vec3::{Real, Vec3};
use rayon::prelude::*;

impl CpuBackend {
    pub(super) fn fire(&mut self, o: &FireOptions, hooks: FireHooks) -> Result<FireReport, EngineError> {
        if o.friction && self.kind.has_spring() && hooks.resume.is_some() {
            return Err(EngineError::NotOnThisBackend("resuming a minimisation with friction (its springs are not kept mid-way)"));
        }
        let skin = self.options.numerics.skin;
        self.options.numerics.skin = o.skin_for(skin);
        self.rebuild();
        let report = match self.kind {
            LawKind::CappedSpring if o.friction => self.without_dashpots(|b| b.fire_with_current_skin::<CappedSpring>(o, hooks, skin)),
            LawKind::UncappedSpring if o.friction => self.without_dashpots(|b| b.fire_with_current_skin::<UncappedSpring>(o, hooks, skin)),
            _ => self.fire_with_current_skin::<Elastic>(o, hooks, skin),
        };
        self.options.numerics.skin = skin;
        self.rebuild();
        // forces of the current law (they do not depend on the list)
        self.refresh_forces();
        Ok(report)
    }

    /// `f` under the current law with its dashpots off (the law's variant unchanged).
    pub(super) fn without_dashpots<T>(&mut self, f: impl FnOnce(&mut Self) -> T) -> T {
        let law = self.law;
        self.law = ContactParameters { c_n: 0.0, c_t: 0.0, ..law };
        let out = f(self);
        self.law = law;
        out
    }

    /// FIRE with law `L`: `Elastic` (springs untouched), or a spring law without dashpots whose springs are
    /// stretched by each iteration's displacement (`spring_dt` = FIRE's step and the velocities it moved by).
    /// `own_skin`: the backend's skin outside the minimisation (a kept state's). A minimisation is kept
    /// (`hooks.keep`) at the top of an iteration, before anything of it is recorded, so that one resumed
    /// there (`hooks.resume`, the state imported) runs that iteration as the one kept would have.
    fn fire_with_current_skin<L: ContactLaw>(&mut self, o: &FireOptions, mut hooks: FireHooks, own_skin: Real) -> FireReport {
        let dt_unit = fire_stability_limit(&self.shapes(), o.rotational_inertia);
        let (mut control, mut stall, mut report) = match hooks.resume.take() {
            // the velocities are the imported state's
            Some(FireRun { control, stall, report }) => (control, stall, report),
            None => {
                for r in &mut self.rods {
                    r.velocity = Vec3::ZERO;
                    r.angular_momentum = Vec3::ZERO;
                }
                (FireControl::new(o, dt_unit), StallWatch::new(o), FireReport::default())
            }
        };
        // a minimisation with springs cannot be kept (nor resumed: `fire`)
        let mut keep = hooks.keep.take().filter(|_| !L::SPRING);
        self.evaluate_forces::<L, false>(0.0);
        let mut iteration = report.iterations;
        let resumed_at = iteration;
        let started = std::time::Instant::now();
        loop {
            let interrupted = hooks.interrupted();
            if let Some(k) = keep.as_deref_mut() {
                let due = o.progress_every > 0 && iteration.is_multiple_of(o.progress_every) && iteration > resumed_at;
                if interrupted || (due && k.due()) {
                    let mut state = self.state();
                    state.skin = own_skin;
                    k.keep(state, FireRun { control, stall, report: FireReport { iterations: iteration, ..report.clone() } });
                }
            }
            if interrupted {
                report.stop = Some(FireStopped::Interrupted);
                break;
            }
            let (max_force, max_torque) = self.residuals();
            let energy = self.totals.elastic_energy;
            if o.trace_every > 0 && iteration.is_multiple_of(o.trace_every) {
                report.energy_trace.push((iteration, energy));
            }
            if o.progress_every > 0 && iteration.is_multiple_of(o.progress_every) {
                (hooks.progress)(&FireProgress {
                    iteration,
                    max_force,
                    max_torque_over_half_length: max_torque,
                    force_tolerance: o.force_tolerance,
                    energy,
                });
            }
            if max_force < o.force_tolerance && max_torque < o.force_tolerance {
                report.converged = true;
                break;
            }
            if iteration >= o.max_iterations {
                report.stop = Some(FireStopped::max_iterations(o));
                break;
            }
            if !(max_force.is_finite() && max_torque.is_finite()) {
                report.stop = Some(FireStopped::NonFiniteForce);
                break;
            }
            if stall.stalled(iteration, energy, max_force.max(max_torque)) {
                report.stop = Some(FireStopped::Stalled(stall.stall(iteration, energy, max_force.max(max_torque), report.uphill_steps)));
                break;
            }
            if o.past_time_limit(started) {
                report.stop = Some(FireStopped::time_limit(o));
                break;
            }
            iteration += 1;
            let power = self.fire_power();
            match control.on_power(power) {
                FireAction::Stop => {
                    report.stop = Some(FireStopped::too_many_uphill_steps(o));
                    break;
                }
                FireAction::Backtrack => {
                    report.uphill_steps += 1;
                    self.fire_backtrack::<L>(control.dt)
                }
                FireAction::Continue { .. } => {}
            }
            self.fire_euler_step(control.dt, control.alpha, o.rotational_inertia, L::SPRING);
            self.counters.steps += 1;
            self.rebuild_if_needed();
            self.evaluate_forces::<L, false>(control.dt);
            // what Coulomb slip removed along the path (nothing without springs)
            self.energy.coulomb_dissipation += self.totals.coulomb_loss;
        }
        let (max_force, max_torque) = self.residuals();
        report.iterations = iteration;
        report.final_dt = control.dt / dt_unit;
        report.energy = self.totals.elastic_energy;
        report.max_force = max_force;
        report.max_torque_over_half_length = max_torque;
        report.finish_trace();
        for r in &mut self.rods {
            r.velocity = Vec3::ZERO;
            r.angular_momentum = Vec3::ZERO;
        }
        report
    }

    /// `max |F_i|` and `max |tau_i| / (l_i/2)` (torques of rods with no length are zero).
    pub(super) fn residuals(&self) -> (Real, Real) {
        let mut mf: Real = 0.0;
        let mut mt: Real = 0.0;
        for ((f, t), p) in self.force.iter().zip(&self.torque).zip(&self.props) {
            mf = mf.max(f.norm());
            if p.half_length > 0.0 {
                mt = mt.max(t.norm() / p.half_length);
            }
        }
        (mf, mt)
    }

    fn fire_power(&self) -> Real {
        let mut p = 0.0;
        for ((r, pr), (f, t)) in self.rods.iter().zip(&self.props).zip(self.force.iter().zip(&self.torque)) {
            p += f.dot(r.velocity) + t.dot(pr.inertia.angular_velocity(r.angular_momentum, r.axis));
        }
        p
    }

    /// Half a step back along the velocities, which are then zeroed. With springs, the back-step is a move
    /// of the contact points like any other: the springs advance by it (an evaluation at the velocities
    /// reversed and halved, over `dt`) before the velocities are zeroed.
    fn fire_backtrack<L: ContactLaw>(&mut self, dt: Real) {
        let bx = self.bx;
        for (r, p) in self.rods.iter_mut().zip(&self.props) {
            let back = r.velocity * (-0.5 * dt);
            r.drift += back;
            let w = bx.wrap(r.position + back);
            r.position = w.position;
            r.y_images += w.y_images;
            rotate_axis(r, p, -0.5 * dt);
            if L::SPRING {
                r.velocity *= -0.5;
                r.angular_momentum *= -0.5;
            } else {
                r.velocity = Vec3::ZERO;
                r.angular_momentum = Vec3::ZERO;
            }
        }
        if L::SPRING {
            self.rebuild_if_needed();
            self.evaluate_forces::<L, false>(dt);
            self.energy.coulomb_dissipation += self.totals.coulomb_loss;
            for r in &mut self.rods {
                r.velocity = Vec3::ZERO;
                r.angular_momentum = Vec3::ZERO;
            }
        }
    }

    /// Semi-implicit Euler with FIRE mixing, translational and rotational parts mixed separately.
    /// The angular momentum is that of FIRE's inertia, the rods' own times `rotational_inertia`, divided by
    /// it (so that the rods' own inertia turns them): the torque kick is divided instead. `spin`: keep the
    /// part about the axis, which turns no axis but moves the contact points on the surface, so that with
    /// tangential springs an axial torque relaxes too; without springs it is dropped.
    fn fire_euler_step(&mut self, dt: Real, alpha: Real, rotational_inertia: Real, spin: bool) {
        let (mut v2, mut f2, mut l2, mut t2) = (0.0, 0.0, 0.0, 0.0);
        for ((r, p), (f, t)) in self.rods.iter_mut().zip(&self.props).zip(self.force.iter().zip(&self.torque)) {
            r.velocity += *f * (dt / p.shape.mass);
            // spin about the axis moves nothing and only inflates |L| in the mixing: keep L perpendicular
            let l = r.angular_momentum + *t * (dt / rotational_inertia);
            r.angular_momentum = if spin { l } else { l - r.axis * l.dot(r.axis) };
            v2 += r.velocity.norm2();
            f2 += f.norm2();
            l2 += r.angular_momentum.norm2();
            t2 += t.norm2();
        }
        let mix_v = if f2 > 0.0 { alpha * (v2 / f2).sqrt() } else { 0.0 };
        let mix_l = if t2 > 0.0 { alpha * (l2 / t2).sqrt() } else { 0.0 };
        let bx = self.bx;
        let (rods, props, force, torque) = (&mut self.rods, &self.props, &self.force, &self.torque);
        self.pool.install(|| {
            rods.par_iter_mut().zip(props.par_iter()).zip(force.par_iter().zip(torque.par_iter())).for_each(|((r, p), (f, t))| {
                r.velocity = r.velocity * (1.0 - alpha) + *f * mix_v;
                r.angular_momentum = r.angular_momentum * (1.0 - alpha) + *t * mix_l;
                let step = r.velocity * dt;
                r.drift += step;
                let w = bx.wrap(r.position + step);
                r.position = w.position;
                r.y_images += w.y_images;
                rotate_axis(r, p, dt);
            })
        });
    }
}
