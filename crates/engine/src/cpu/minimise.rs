//! FIRE 2.0 on translations and rotations with the elastic law (see `crate::fire`).

use super::{rotate_axis, CpuBackend};
use crate::contact::Elastic;
use crate::fire::{FireAction, FireControl, FireHooks, FireOptions, FireProgress, FireReport, FireStop, StallWatch};
use crate::time_step::fire_stability_limit;
use crate::vec3::{Real, Vec3};
use rayon::prelude::*;

impl CpuBackend {
    pub(super) fn fire(&mut self, o: &FireOptions, hooks: FireHooks) -> FireReport {
        let skin = self.options.numerics.skin;
        self.options.numerics.skin = o.skin_for(skin);
        self.rebuild();
        let report = self.fire_with_current_skin(o, hooks);
        self.options.numerics.skin = skin;
        self.rebuild();
        // forces of the current law (they do not depend on the list)
        self.refresh_forces();
        report
    }

    fn fire_with_current_skin(&mut self, o: &FireOptions, hooks: FireHooks) -> FireReport {
        let dt_unit = fire_stability_limit(&self.shapes(), o.rotational_inertia);
        let mut control = FireControl::new(o, dt_unit);
        let mut stall = StallWatch::new(o);
        for r in &mut self.rods {
            r.velocity = Vec3::ZERO;
            r.angular_momentum = Vec3::ZERO;
        }
        self.evaluate_forces::<Elastic, false>(0.0);
        let mut report = FireReport::default();
        let mut iteration = 0u64;
        let started = std::time::Instant::now();
        loop {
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
                report.stop_reason = Some(FireStop::MaxIterations.reason(o));
                break;
            }
            if !(max_force.is_finite() && max_torque.is_finite()) {
                report.stop_reason = Some(FireStop::NonFiniteForce.reason(o));
                break;
            }
            if stall.stalled(iteration, energy, max_force.max(max_torque)) {
                report.stop_reason = Some(stall.diagnosis(iteration, energy, max_force.max(max_torque), report.uphill_steps));
                report.stalled = true;
                break;
            }
            if hooks.interrupted() {
                report.stop_reason = Some(FireStop::Interrupted.reason(o));
                report.interrupted = true;
                break;
            }
            if o.past_time_limit(started) {
                report.stop_reason = Some(FireStop::TimeLimit.reason(o));
                break;
            }
            iteration += 1;
            let power = self.fire_power();
            match control.on_power(power) {
                FireAction::Stop => {
                    report.stop_reason = Some(FireStop::TooManyUphillSteps.reason(o));
                    break;
                }
                FireAction::Backtrack => {
                    report.uphill_steps += 1;
                    self.fire_backtrack(control.dt)
                }
                FireAction::Continue { .. } => {}
            }
            self.fire_euler_step(control.dt, control.alpha, o.rotational_inertia);
            self.counters.steps += 1;
            self.rebuild_if_needed();
            self.evaluate_forces::<Elastic, false>(0.0);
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

    fn fire_backtrack(&mut self, dt: Real) {
        let bx = self.bx;
        for (r, p) in self.rods.iter_mut().zip(&self.props) {
            let back = r.velocity * (-0.5 * dt);
            r.drift += back;
            let w = bx.wrap(r.position + back);
            r.position = w.position;
            r.y_images += w.y_images;
            rotate_axis(r, p, -0.5 * dt);
            r.velocity = Vec3::ZERO;
            r.angular_momentum = Vec3::ZERO;
        }
    }

    /// Semi-implicit Euler with FIRE mixing, translational and rotational parts mixed separately.
    /// The angular momentum is that of FIRE's inertia, the rods' own times `rotational_inertia`, divided by
    /// it (so that the rods' own inertia turns them): the torque kick is divided instead.
    fn fire_euler_step(&mut self, dt: Real, alpha: Real, rotational_inertia: Real) {
        let (mut v2, mut f2, mut l2, mut t2) = (0.0, 0.0, 0.0, 0.0);
        for ((r, p), (f, t)) in self.rods.iter_mut().zip(&self.props).zip(self.force.iter().zip(&self.torque)) {
            r.velocity += *f * (dt / p.shape.mass);
            // spin about the axis moves nothing and only inflates |L| in the mixing: keep L perpendicular
            let l = r.angular_momentum + *t * (dt / rotational_inertia);
            r.angular_momentum = l - r.axis * l.dot(r.axis);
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
