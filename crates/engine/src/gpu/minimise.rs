//! FIRE 2.0 on the device (the CPU twin: `cpu/minimise.rs`; the control: `crate::fire`, ported in
//! `shaders/minimise.wgsl`). As on the CPU: the list is rebuilt with the minimisation's skin, the rods start
//! at rest, FIRE runs with the elastic law, and at the end the rods are at rest again, the list is rebuilt
//! with the system's own skin and the current law evaluated. Iterations are submitted in chunks that grow
//! to `fire_iterations_per_submit`; the stop flag is read back after each, and every kernel is a no-op once
//! it is set, so the count of iterations is exact.

use super::layout::{fire_stop, scalar, status};
use super::{Params, Systems};
use crate::error::EngineError;
use crate::fire::{FireOptions, FireProgress, FireReport, FireStop};
use crate::time_step::fire_stability_limit;

/// The uniform blocks of a minimisation: its first build (forced), its iterations, its last build and
/// evaluation (the system's own skin and law).
const FIRST: usize = 0;
const ITERATE: usize = 1;
const LAST: usize = 2;

impl Systems {
    /// FIRE on system `k`; `progress` is called at the end of the first chunk past each multiple of
    /// `o.progress_every`.
    pub(super) fn minimise(
        &mut self,
        k: usize,
        o: &FireOptions,
        progress: &mut dyn FnMut(&FireProgress),
    ) -> Result<FireReport, EngineError> {
        let dt_unit = fire_stability_limit(&self.shapes, o.rotational_inertia);
        let trace_entries = o.max_iterations.checked_div(o.trace_every).map_or(0, |m| (m + 2) as usize);
        if trace_entries > self.buffers.sizes.trace {
            self.resize(super::buffers::Sizes { trace: trace_entries, ..self.buffers.sizes })?;
        }
        let own_skin = self.hosts[k].numerics.skin;
        let skin = o.skin_for(own_skin);
        self.fit_grid(&self.grid(skin)?)?;
        // the elastic law on the current stiffness, at rest, without streaming
        let blocks = |s: &Systems| -> Result<Vec<Params>, EngineError> {
            let grid = s.grid(skin)?;
            let fire = Params {
                damped: 0,
                spring: 0,
                cap: 0,
                shear: 0,
                fire_tol: o.force_tolerance,
                fire_dt_max: o.dt_max * dt_unit,
                fire_dt_min: o.dt_min * dt_unit,
                fire_f_inc: o.f_inc,
                fire_f_dec: o.f_dec,
                fire_alpha_start: o.alpha_start,
                fire_f_alpha: o.f_alpha,
                fire_rotational_inertia: o.rotational_inertia,
                n_delay: o.n_delay,
                n_negative_max: o.n_negative_max,
                trace_every: o.trace_every.min(u32::MAX as u64) as u32,
                max_iterations: o.max_iterations.min(u32::MAX as u64 - 1) as u32,
                ..s.base_params(k, skin, &grid)
            };
            let last = Params { rebuild_always: 1, ..s.refresh_params(k)? };
            Ok([Params { rebuild_always: 1, ..fire }, fire, last].map(|p| s.blocks_for(&[(k, p)])).concat())
        };
        self.write_params(&blocks(self)?);
        self.reset_status(k);
        // the control's starting step and mixing (adjacent scalars)
        debug_assert_eq!(scalar::FIRE_ALPHA, scalar::FIRE_DT + 1);
        self.buffers.write(&self.gpu, "scalars", k, scalar::FIRE_DT, &[o.dt_start * dt_unit, o.alpha_start]);
        let encode = |s: &Systems, iterations: u32, first: bool| {
            s.submit(|pass, e| {
                e.bind(pass, FIRST);
                if first {
                    e.per_particle(pass, &e.p.to_rest);
                    e.rebuild(pass);
                    e.per_particle(pass, &e.p.forces);
                }
                e.bind(pass, ITERATE);
                for _ in 0..iterations {
                    e.per_system(pass, &e.p.fire_check);
                    e.per_particle(pass, &e.p.fire_power);
                    e.per_system(pass, &e.p.fire_control);
                    e.per_particle(pass, &e.p.fire_kick);
                    e.per_system(pass, &e.p.fire_mix);
                    e.per_particle(pass, &e.p.fire_move);
                    e.rebuild(pass);
                    e.per_particle(pass, &e.p.forces);
                }
            })
        };
        let mut first = true;
        let mut chunk = self.options.fire_iterations_per_submit.max(1) / 4 + 1;
        let mut next_progress = 0u64;
        let started = std::time::Instant::now();
        let mut timed_out = false;
        let words = loop {
            encode(self, chunk, first);
            first = false;
            let words = self.read_status();
            if words[k][status::OVERFLOW_STEP] != 0 {
                // the build of an iteration (or the first) outgrew the rows: make room, clear the stop and
                // redo that build and evaluation (the move is done), then go on
                self.grow_rows_if_needed(&words, true)?;
                self.buffers.write(&self.gpu, "status", k, status::OVERFLOW_STEP, &[0u32]);
                self.write_params(&blocks(self)?);
                self.submit(|pass, e| {
                    e.bind(pass, FIRST);
                    e.rebuild_alone(pass);
                    e.per_particle(pass, &e.p.forces);
                });
                continue;
            }
            if words[k][status::FIRE_DONE] != 0 {
                break words;
            }
            if o.past_time_limit(started) {
                timed_out = true;
                break words;
            }
            let iteration = words[k][status::FIRE_ITERATION] as u64;
            if o.progress_every > 0 && iteration >= next_progress {
                // the residuals of the last convergence check, one iteration behind the state
                let scalars: Vec<f64> = self.buffers.read(&self.gpu, "scalars", k, 0, scalar::LEN);
                progress(&FireProgress {
                    iteration,
                    max_force: scalars[scalar::MAX_FORCE],
                    max_torque_over_half_length: scalars[scalar::MAX_TORQUE],
                    force_tolerance: o.force_tolerance,
                    energy: scalars[scalar::ENERGY],
                });
                next_progress = (iteration / o.progress_every + 1) * o.progress_every;
            }
            chunk = (chunk * 2).min(self.options.fire_iterations_per_submit.max(1));
        };
        self.count_builds(&words);
        let w = words[k];
        let scalars: Vec<f64> = self.buffers.read(&self.gpu, "scalars", k, 0, scalar::LEN);
        let trace: Vec<f64> = self.buffers.read(&self.gpu, "trace", k, 0, 2 * w[status::TRACE_LEN] as usize);
        let iterations = w[status::FIRE_ITERATION] as u64;
        self.hosts[k].counters.steps += iterations;
        let mut report = FireReport {
            converged: w[status::FIRE_DONE] == fire_stop::CONVERGED,
            iterations,
            energy: scalars[scalar::ENERGY],
            max_force: scalars[scalar::MAX_FORCE],
            max_torque_over_half_length: scalars[scalar::MAX_TORQUE],
            energy_trace: trace.chunks(2).map(|c| (c[0] as u64, c[1])).collect(),
            uphill_steps: w[status::FIRE_UPHILL] as u64,
            final_dt: scalars[scalar::FIRE_DT] / dt_unit,
            stop_reason: match w[status::FIRE_DONE] {
                fire_stop::MAX_ITERATIONS => Some(FireStop::MaxIterations.reason(o)),
                fire_stop::NONFINITE => Some(FireStop::NonFiniteForce.reason(o)),
                fire_stop::UPHILL => Some(FireStop::TooManyUphillSteps.reason(o)),
                _ if timed_out => Some(FireStop::TimeLimit.reason(o)),
                _ => None,
            },
        };
        report.finish_trace();
        // at rest, listed with the system's own skin, the current law evaluated (recorded)
        loop {
            self.reset_status(k);
            self.submit(|pass, e| {
                e.bind(pass, LAST);
                e.per_particle(pass, &e.p.to_rest);
                e.rebuild(pass);
                e.evaluate(pass);
            });
            let words = self.read_status();
            if self.grow_rows_if_needed(&words, true)? {
                self.write_params(&blocks(self)?);
                continue;
            }
            self.count_builds(&words);
            break;
        }
        self.hosts[k].touched();
        Ok(report)
    }
}
