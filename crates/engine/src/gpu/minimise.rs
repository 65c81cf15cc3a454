//! FIRE 2.0 on the device (the CPU twin: `cpu/minimise.rs`; the control: `crate::fire`, ported in
//! `shaders/minimise.wgsl`). As on the CPU: the list is rebuilt with the minimisation's skin, the rods start
//! at rest, FIRE runs with the elastic law (or, frictional, with the law's springs and cap, its dashpots
//! off: see below), and at the end the rods are at rest again, the list is rebuilt with the system's own
//! skin and the current law evaluated.
//!
//! A frictional FIRE (`FireOptions::friction` under a spring law; the CPU's `fire_with_current_skin` with
//! a spring law) advances every spring by the relative displacement of its contact points at each
//! iteration and each back-step. FIRE's step lives on the device (`SCALAR_FIRE_DT`): the blocks carry
//! `fire_friction`, and each kernel's entry takes the springs' time from that scalar. A back-step is a move
//! of its own, encoded in every iteration between the control and the kick in the [`BACKSTEP`] block,
//! whose kernels are no-ops unless the control asked for one: half a step back, the velocities reversed
//! and halved, the rebuild rule and an evaluation over the step (so the springs undo what the rods undid),
//! after which the kick zeroes the velocities. Each evaluation's Coulomb losses are booked
//! (`TOTALS_FIRE`). docs/gpu.md, "Frictional FIRE". Iterations are submitted in chunks that grow
//! to `fire_iterations_per_submit`; the stop flag is read back after each, and every kernel is a no-op once
//! it is set, so the count of iterations is exact. The host's own stops (the time limit, an interrupt)
//! come between chunks.
//!
//! The steps, in order: [`Systems::start_minimisation`], [`Systems::iterate_until_stopped`] (chunks of
//! [`Systems::submit_iterations`]), [`Systems::fire_report`], [`Systems::finish_minimisation`].

use super::layout::{fire_stop, scalar, status, totals_mode, Buffer};
use super::Encoder;
use super::{Params, Systems};
use crate::error::EngineError;
use crate::fire::{
    FireHooks, FireOptions, FireProgress, FireReport, FireStall, FireStopped, STALL_ENERGY_DECREASE, STALL_RESIDUAL_DECREASE,
};
use crate::time_step::fire_stability_limit;

/// The uniform blocks of a minimisation: its first build (forced), its iterations, its last build and
/// evaluation (the system's own skin and law); and, for a frictional one, the back-step's (a no-op unless
/// the control asks for a back-step) and the redo of an iteration's build after a row overflow (forced).
const FIRST: usize = 0;
const ITERATE: usize = 1;
const LAST: usize = 2;
const BACKSTEP: usize = 3;
const REDO: usize = 4;
/// Sets of uniform blocks a minimisation writes.
pub(super) const BLOCKS: usize = 5;

/// One minimisation of system `k`: its options, step unit and skin, and whether it carries the springs
/// (`FireOptions::friction` under a spring law).
struct Run<'o> {
    k: usize,
    o: &'o FireOptions,
    dt_unit: f64,
    skin: f64,
    friction: bool,
}

/// How the iterations ended: the status words of the last read-back, and a stop the host made itself.
struct Ended {
    words: Vec<[u32; status::LEN]>,
    host_stop: Option<FireStopped>,
}

impl Systems {
    /// FIRE on system `k`; `hooks.progress` is called at the end of the first chunk past each multiple of
    /// `o.progress_every`, and `hooks.interrupt` is read after each chunk.
    pub(super) fn minimise(&mut self, k: usize, o: &FireOptions, mut hooks: FireHooks) -> Result<FireReport, EngineError> {
        // its control lives on the device: a minimisation is neither kept (`hooks.keep` is never called) nor
        // resumed here (`Backend::resumes_minimisations`)
        if hooks.resume.is_some() {
            return Err(EngineError::NotOnThisBackend("resuming a kept minimisation (FIRE's control lives on the device)"));
        }
        let run = Run {
            k,
            o,
            dt_unit: fire_stability_limit(&self.shapes, o.rotational_inertia),
            skin: o.skin_for(self.hosts[k].numerics.skin),
            friction: o.friction && self.hosts[k].kind.has_spring(),
        };
        self.start_minimisation(&run)?;
        let ended = self.iterate_until_stopped(&run, &mut hooks)?;
        let report = self.fire_report(&run, &ended);
        self.finish_minimisation(&run)?;
        Ok(report)
    }

    /// Room for the energy trace, the grid of the minimisation's skin, the uniform blocks, fresh status
    /// words and the control's starting step and mixing.
    fn start_minimisation(&mut self, run: &Run) -> Result<(), EngineError> {
        let o = run.o;
        let trace_entries = o.max_iterations.checked_div(o.trace_every).map_or(0, |m| (m + 2) as usize);
        if trace_entries > self.buffers.sizes.trace {
            self.resize(super::buffers::Sizes { trace: trace_entries, ..self.buffers.sizes })?;
        }
        self.fit_grid(&self.grid(run.skin)?)?;
        self.write_params(&self.fire_blocks(run)?);
        self.reset_status(run.k);
        // the control's starting step and mixing (adjacent scalars)
        debug_assert_eq!(scalar::FIRE_ALPHA, scalar::FIRE_DT + 1);
        self.buffers.write(&self.gpu, Buffer::Scalars, run.k, scalar::FIRE_DT, &[o.dt_start * run.dt_unit, o.alpha_start]);
        Ok(())
    }

    /// The blocks [`FIRST`], [`ITERATE`], [`LAST`], [`BACKSTEP`] and [`REDO`]: the elastic law on the current
    /// stiffness (or, frictional, the law's springs and cap without its dashpots, the springs advancing
    /// over FIRE's step from the device's control), without streaming, with FIRE's control; the last with
    /// the system's own skin and law.
    fn fire_blocks(&self, run: &Run) -> Result<Vec<Params>, EngineError> {
        let (o, u) = (run.o, run.dt_unit);
        let grid = self.grid(run.skin)?;
        let base = self.base_params(run.k, run.skin, &grid);
        let law = if run.friction {
            // the law's terms (base_params), its dashpots off (the CPU's `without_dashpots`)
            Params { c_n: 0.0, c_t: 0.0, fire_friction: 1, mode: totals_mode::FIRE, ..base }
        } else {
            Params { damped: 0, spring: 0, cap: 0, ..base }
        };
        let fire = Params {
            shear: 0,
            fire_tol: o.force_tolerance,
            fire_dt_max: o.dt_max * u,
            fire_dt_min: o.dt_min * u,
            fire_f_inc: o.f_inc,
            fire_f_dec: o.f_dec,
            fire_alpha_start: o.alpha_start,
            fire_f_alpha: o.f_alpha,
            fire_rotational_inertia: o.rotational_inertia,
            fire_stall_energy: STALL_ENERGY_DECREASE,
            fire_stall_residual: STALL_RESIDUAL_DECREASE,
            n_delay: o.n_delay,
            n_negative_max: o.n_negative_max,
            trace_every: o.trace_every.min(u32::MAX as u64) as u32,
            max_iterations: o.max_iterations.min(u32::MAX as u64 - 1) as u32,
            stall_iterations: o.stall_iterations.min(u32::MAX as u64) as u32,
            ..law
        };
        let last = Params { rebuild_always: 1, ..self.refresh_params(run.k)? };
        // the first evaluation at rest stretches nothing (the CPU's at spring_dt 0)
        let first = Params { rebuild_always: 1, fire_friction: 0, spring_dt: 0.0, ..fire };
        let backstep = Params { fire_backstep: 1, ..fire };
        let redo = Params { rebuild_always: 1, ..fire };
        let blocks = [first, fire, last, backstep, redo];
        debug_assert_eq!(blocks.len(), BLOCKS);
        Ok(blocks.map(|p| self.blocks_for(&[(run.k, p)])).concat())
    }

    /// Submit `iterations` FIRE iterations (after the first build and evaluation at rest when `first`).
    /// Frictional, every iteration also encodes the back-step (its move, the rebuild rule, an evaluation
    /// and its Coulomb losses: no-ops unless the control asks for it) between the control and the kick, and
    /// each evaluation's totals (the Coulomb losses).
    fn submit_iterations(&self, iterations: u32, first: bool, friction: bool) {
        self.submit(|pass, e| {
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
                if friction {
                    e.bind(pass, BACKSTEP);
                    e.per_particle(pass, &e.p.fire_backstep);
                    e.rebuild(pass);
                    e.evaluate(pass);
                    e.bind(pass, ITERATE);
                }
                e.fire_step(pass, friction);
            }
        })
    }

    /// Submit chunks of iterations until the device stops the minimisation or the host does (the time
    /// limit, an interrupt); a row overflow gets room and the build it stopped is redone.
    fn iterate_until_stopped(&mut self, run: &Run, hooks: &mut FireHooks) -> Result<Ended, EngineError> {
        let (k, o) = (run.k, run.o);
        let mut first = true;
        let mut chunk = self.options.fire_iterations_per_submit.max(1) / 4 + 1;
        let mut next_progress = 0u64;
        let started = std::time::Instant::now();
        loop {
            self.submit_iterations(chunk, first, run.friction);
            first = false;
            let words = self.read_status();
            if words[k][status::OVERFLOW_STEP] != 0 {
                self.redo_overflowed_build(run, &words)?;
                continue;
            }
            let host_stop = if words[k][status::FIRE_DONE] != 0 {
                None
            } else if hooks.interrupted() {
                Some(FireStopped::Interrupted)
            } else if o.past_time_limit(started) {
                Some(FireStopped::time_limit(o))
            } else {
                next_progress = self.report_progress(run, &words[k], next_progress, hooks);
                chunk = (chunk * 2).min(self.options.fire_iterations_per_submit.max(1));
                continue;
            };
            return Ok(Ended { words, host_stop });
        }
    }

    /// The build of an iteration (or the first) outgrew the rows: make room, clear the stop and redo that
    /// build and evaluation (the move is done). Frictional, the evaluation is the iteration's (over FIRE's
    /// step, its losses counted), and after a back-step's build the rest of the iteration follows.
    fn redo_overflowed_build(&mut self, run: &Run, words: &[[u32; status::LEN]]) -> Result<(), EngineError> {
        self.grow_rows_if_needed(words, true)?;
        self.buffers.write(&self.gpu, Buffer::Status, run.k, status::OVERFLOW_STEP, &[0u32]);
        self.write_params(&self.fire_blocks(run)?);
        let (friction, in_backstep) = (run.friction, words[run.k][status::FIRE_BACKSTEP] != 0);
        // the first build (before any iteration) is redone as it was: at rest, nothing counted
        let first = words[run.k][status::FIRE_ITERATION] == 0;
        self.submit(|pass, e| {
            if friction && !first {
                e.bind(pass, REDO);
                e.rebuild_alone(pass);
                e.evaluate(pass);
                if in_backstep {
                    e.bind(pass, ITERATE);
                    e.fire_step(pass, true);
                }
            } else {
                e.bind(pass, FIRST);
                e.rebuild_alone(pass);
                e.per_particle(pass, &e.p.forces);
            }
        });
        Ok(())
    }

    /// Report progress once past `next_progress` iterations (the residuals of the last convergence check,
    /// one iteration behind the state); the next iteration to report at.
    fn report_progress(&self, run: &Run, words: &[u32; status::LEN], next_progress: u64, hooks: &mut FireHooks) -> u64 {
        let o = run.o;
        let iteration = words[status::FIRE_ITERATION] as u64;
        if o.progress_every == 0 || iteration < next_progress {
            return next_progress;
        }
        let scalars: Vec<f64> = self.buffers.read(&self.gpu, Buffer::Scalars, run.k, 0, scalar::LEN);
        (hooks.progress)(&FireProgress {
            iteration,
            max_force: scalars[scalar::MAX_FORCE],
            max_torque_over_half_length: scalars[scalar::MAX_TORQUE],
            force_tolerance: o.force_tolerance,
            energy: scalars[scalar::ENERGY],
        });
        (iteration / o.progress_every + 1) * o.progress_every
    }

    /// The report of the iterations (their count, the energy trace, why they stopped).
    fn fire_report(&mut self, run: &Run, ended: &Ended) -> FireReport {
        let (k, o) = (run.k, run.o);
        self.count_builds(&ended.words);
        let w = ended.words[k];
        let scalars: Vec<f64> = self.buffers.read(&self.gpu, Buffer::Scalars, k, 0, scalar::LEN);
        let trace: Vec<f64> = self.buffers.read(&self.gpu, Buffer::Trace, k, 0, 2 * w[status::TRACE_LEN] as usize);
        let iterations = w[status::FIRE_ITERATION] as u64;
        self.hosts[k].counters.steps += iterations;
        let (energy, residual) = (scalars[scalar::ENERGY], scalars[scalar::MAX_FORCE].max(scalars[scalar::MAX_TORQUE]));
        let uphill_steps = w[status::FIRE_UPHILL] as u64;
        let stop = match (w[status::FIRE_DONE], &ended.host_stop) {
            (fire_stop::MAX_ITERATIONS, _) => Some(FireStopped::max_iterations(o)),
            (fire_stop::NONFINITE, _) => Some(FireStopped::NonFiniteForce),
            (fire_stop::UPHILL, _) => Some(FireStopped::too_many_uphill_steps(o)),
            (fire_stop::STALLED, _) => Some(FireStopped::Stalled(FireStall {
                window: o.stall_iterations,
                iteration: iterations,
                energy,
                residual,
                best_energy: scalars[scalar::STALL_ENERGY],
                best_residual: scalars[scalar::STALL_RESIDUAL],
                uphill_steps,
            })),
            (fire_stop::CONVERGED, _) => None,
            (_, host_stop) => host_stop.clone(),
        };
        let mut report = FireReport {
            converged: w[status::FIRE_DONE] == fire_stop::CONVERGED,
            iterations,
            energy,
            max_force: scalars[scalar::MAX_FORCE],
            max_torque_over_half_length: scalars[scalar::MAX_TORQUE],
            energy_trace: trace.chunks(2).map(|c| (c[0] as u64, c[1])).collect(),
            uphill_steps,
            final_dt: scalars[scalar::FIRE_DT] / run.dt_unit,
            stop,
        };
        report.finish_trace();
        report
    }

    /// At rest, listed with the system's own skin, the current law evaluated (recorded).
    fn finish_minimisation(&mut self, run: &Run) -> Result<(), EngineError> {
        let k = run.k;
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
                self.write_params(&self.fire_blocks(run)?);
                continue;
            }
            self.count_builds(&words);
            break;
        }
        self.hosts[k].touched();
        Ok(())
    }
}

impl Encoder<'_> {
    /// The part of a FIRE iteration after the control (and a frictional back-step): the kick, the mixing,
    /// the move, the rebuild rule and the evaluation (with its totals, frictional).
    fn fire_step(&self, pass: &mut wgpu::ComputePass<'_>, friction: bool) {
        self.per_particle(pass, &self.p.fire_kick);
        self.per_system(pass, &self.p.fire_mix);
        self.per_particle(pass, &self.p.fire_move);
        self.rebuild(pass);
        if friction {
            self.evaluate(pass);
        } else {
            self.per_particle(pass, &self.p.forces);
        }
    }
}
