//! Velocity-Verlet steps on the device (`Backend::advance`; the CPU's step is `verlet_step` in
//! `cpu/mod.rs`), for any systems of a batch at once, each for its own number of steps: the host writes
//! one uniform block per system per step (a system past its steps sits the rest out), encodes the steps in
//! submits of `steps_per_submit`, and reads back the status words once, at the end of the call.
//!
//! A system whose build outgrows the rows stops at that step; after the call the host makes room and
//! resumes it there (its drift was done: the step redoes the build, forces and totals), so the results do
//! not depend on the capacity. A system that becomes unstable stops and reports it; the others go on.

use super::layout::{scalar, status, totals_mode, Buffer};
use super::{Params, Systems};
use crate::boundary::LeesEdwardsBox;
use crate::drive::Drive;
use crate::error::EngineError;
use crate::vec3::Real;
use std::time::Instant;

/// The clock of a system's steps: time and strain after each, as the CPU's step advances them.
#[derive(Clone, Copy, Debug)]
struct Clock {
    drive: Drive,
    dt: Real,
    time: Real,
    strain: Real,
}

impl Clock {
    fn tick(&mut self) -> (Real, Real) {
        let shear = !self.drive.is_rest();
        let g1 = if shear { self.drive.strain_after(self.strain, self.time, self.dt) } else { self.strain };
        let before = self.strain;
        self.time += self.dt;
        self.strain = g1;
        (g1 - before, if shear { self.drive.rate_at(self.time) } else { 0.0 })
    }

    fn after(mut self, steps: u64) -> Self {
        for _ in 0..steps {
            self.tick();
        }
        self
    }
}

/// One system's part of a call.
struct Run {
    k: usize,
    steps: u64,
    /// Steps completed, and the clock there.
    done: u64,
    clock: Clock,
    /// The next step redoes one that a row overflow stopped.
    resume: bool,
    result: Option<Result<(), EngineError>>,
}

impl Systems {
    /// Advance each listed system `(k, steps)` by its steps, in one set of dispatches; a result per system.
    pub(super) fn advance(&mut self, asked: &[(usize, u64)]) -> Vec<Result<(), EngineError>> {
        let mut runs: Vec<Run> = asked
            .iter()
            .map(|&(k, steps)| {
                let h = &self.hosts[k];
                let clock = Clock { drive: h.drive, dt: h.dt, time: h.time, strain: h.strain };
                Run { k, steps, done: 0, clock, resume: false, result: (steps == 0).then_some(Ok(())) }
            })
            .collect();
        for r in runs.iter().filter(|r| r.result.is_none()) {
            self.reset_status(r.k);
        }
        while runs.iter().any(|r| r.result.is_none()) {
            if let Err(e) = self.segment(&mut runs) {
                for r in runs.iter_mut().filter(|r| r.result.is_none()) {
                    r.result = Some(Err(e.clone()));
                }
            }
        }
        runs.into_iter().map(|r| r.result.expect("every run finished")).collect()
    }

    /// Run every unfinished run from its `done` to its end (one read-back), then settle each: finished,
    /// failed, or stopped by an overflow (room made, to resume in the next segment).
    fn segment(&mut self, runs: &mut [Run]) -> Result<(), EngineError> {
        let live: Vec<usize> = (0..runs.len()).filter(|&r| runs[r].result.is_none()).collect();
        let start: Vec<Clock> = runs.iter().map(|r| r.clock).collect();
        let base: Vec<Params> = live.iter().map(|&r| self.step_params(runs[r].k)).collect::<Result<_, _>>()?;
        let length = live.iter().map(|&r| runs[r].steps - runs[r].done).max().unwrap_or(0);
        let per_submit = self.buffers.params_entries as u64;
        let mut clocks: Vec<Clock> = live.iter().map(|&r| runs[r].clock).collect();
        let mut q = 0u64;
        let mut host = 0.0;
        while q < length {
            let t0 = Instant::now();
            let chunk = (length - q).min(per_submit);
            let mut blocks = Vec::with_capacity(chunk as usize * self.systems());
            for j in q..q + chunk {
                let mut listed = Vec::with_capacity(live.len());
                for (a, &r) in live.iter().enumerate() {
                    let run = &runs[r];
                    if j >= run.steps - run.done {
                        continue;
                    }
                    let c = &mut clocks[a];
                    let (dg, rate) = c.tick();
                    let resume = (run.resume && j == 0) as u32;
                    let bx = LeesEdwardsBox { lengths: self.lengths, strain: c.strain };
                    listed.push((
                        run.k,
                        Params {
                            offset: bx.lees_edwards_offset(),
                            dg,
                            rate,
                            strain: c.strain,
                            record: (run.done + j + 1 == run.steps) as u32,
                            step: j as u32,
                            resume,
                            rebuild_always: base[a].rebuild_always | resume,
                            ..base[a]
                        },
                    ));
                }
                blocks.extend(self.blocks_for(&listed));
            }
            self.write_params(&blocks);
            let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                let e = super::Encoder { p: &self.pipelines, b: &self.buffers };
                for set in 0..chunk as usize {
                    e.bind(&mut pass, set);
                    e.step(&mut pass);
                }
            }
            let commands = encoder.finish();
            // the host's own cost: the uniform blocks and the encoding (a software adapter such as lavapipe
            // runs the work inside submit, which is device time)
            host += t0.elapsed().as_secs_f64();
            self.gpu.queue.submit([commands]);
            q += chunk;
        }
        let words = self.read_status();
        self.count_builds(&words);
        let mut overflowed = false;
        for (a, &r) in live.iter().enumerate() {
            let run = &mut runs[r];
            let w = &words[run.k];
            let h = &mut self.hosts[run.k];
            h.host_seconds += host;
            h.touched();
            let segment_steps = run.steps - run.done;
            let (completed, outcome) = if w[status::OVERFLOW_STEP] != 0 {
                overflowed = true;
                (w[status::OVERFLOW_STEP] as u64 - 1, None)
            } else if w[status::UNSTABLE_STEP] != 0 || w[status::NONFINITE_PARTICLE] != u32::MAX {
                let failed = w[status::UNSTABLE_STEP] as u64;
                (if failed != 0 { failed } else { segment_steps }, Some(false))
            } else {
                (segment_steps, Some(true))
            };
            run.clock = if completed == segment_steps { clocks[a] } else { start[r].after(completed) };
            run.done += completed;
            h.time = run.clock.time;
            h.strain = run.clock.strain;
            h.step += completed;
            h.counters.steps += completed;
            run.resume = outcome.is_none();
            match outcome {
                Some(true) => run.result = Some(Ok(())),
                Some(false) => run.result = Some(Err(self.instability(run.k, w))),
                None => {}
            }
        }
        if overflowed {
            self.grow_rows_if_needed(&words, true)?;
            for run in runs.iter().filter(|r| r.resume && r.result.is_none()) {
                self.reset_status(run.k);
            }
        }
        Ok(())
    }

    /// System `k`'s uniform block for its dynamics steps (the per-step fields are the caller's).
    fn step_params(&self, k: usize) -> Result<Params, EngineError> {
        let h = &self.hosts[k];
        let grid = self.grid(h.numerics.skin)?;
        let dt = h.dt;
        Ok(Params { dt, half_dt: 0.5 * dt, spring_dt: dt, kick: 1, mode: totals_mode::STEP, ..self.base_params(k, h.numerics.skin, &grid) })
    }

    /// The instability the status words of a failed run report, worded as the CPU words it, with the
    /// time step against its limit as the likely cause.
    fn instability(&mut self, k: usize, w: &[u32; status::LEN]) -> EngineError {
        let cause = self.likely_cause(k);
        let step = self.hosts[k].step;
        if w[status::UNSTABLE_STEP] == 0 {
            return EngineError::non_finite_state(step, w[status::NONFINITE_PARTICLE] as usize, cause);
        }
        let scalars: Vec<f64> = self.buffers.read(&self.gpu, Buffer::Scalars, k, 0, scalar::LEN);
        if w[status::MOTION_PARTICLE] != u32::MAX {
            return EngineError::moved_too_far(step, w[status::MOTION_PARTICLE] as usize, scalars[scalar::MOTION], cause);
        }
        let particle = w[status::BAD_PARTICLE].min(self.n().saturating_sub(1) as u32) as usize;
        EngineError::backbones_crossing(step, particle, scalars[scalar::UNSTABLE_RATIO], cause)
    }
}
