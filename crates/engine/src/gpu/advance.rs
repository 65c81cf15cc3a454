//! Velocity-Verlet steps on the device (`Backend::advance`; the CPU's step is `verlet_step` in
//! `cpu/mod.rs`): the host computes one uniform block per step, encodes the steps' dispatches in
//! submits of `steps_per_submit`, and reads back the status words once, at the end of the call.

use super::kernels::{per_particle, single, Variant};
use super::layout::{scalar, status, Params};
use super::neighbour::encode_rebuild;
use super::GpuBackend;
use crate::boundary::LeesEdwardsBox;
use crate::error::EngineError;
use crate::vec3::Real;

impl GpuBackend {
    /// One dynamics call on the device, from the mirror's state; `Ok(false)` on a row overflow.
    pub(super) fn run_steps(&mut self, steps: u64) -> Result<bool, EngineError> {
        let settings = self.mirror.get_mut().mirror_settings();
        let (law, drive, dt) = (settings.law, settings.drive, settings.dt);
        if !self.device_valid {
            self.upload(settings.skin, false, 0)?;
        }
        let shear = !drive.is_rest();
        let d = self.uploaded();
        let variant = Variant { law: settings.kind, shear, springs: d.springs, reference: settings.has_reference };
        let (n, per_submit) = (d.n as u32, d.params_entries as u64);
        self.pipelines(variant);
        let base = self.base_params(&law);
        let lengths = settings.bx.lengths;
        let (start_time, start_step, start_strain) = (self.time, self.step, self.strain);
        let (mut t, mut g0) = (self.time, self.strain);
        let mut done = 0u64;
        let mut history: Vec<(Real, Real)> = Vec::new();
        while done < steps {
            let host_start = std::time::Instant::now();
            let chunk = (steps - done).min(per_submit);
            let mut params = Vec::with_capacity(chunk as usize);
            for k in 0..chunk {
                let g1 = if shear { drive.strain_after(g0, t, dt) } else { g0 };
                let t1 = t + dt;
                params.push(Params {
                    offset: LeesEdwardsBox { lengths, strain: g1 }.lees_edwards_offset(),
                    dt,
                    half_dt: 0.5 * dt,
                    dg: g1 - g0,
                    rate: if shear { drive.rate_at(t1) } else { 0.0 },
                    spring_dt: dt,
                    strain: g1,
                    record: (done + k + 1 == steps) as u32,
                    step: (done + k) as u32,
                    ..base
                });
                history.push((t1, g1));
                (t, g0) = (t1, g1);
            }
            self.write_params(&params);
            let p = &self.pipelines[&variant];
            let d = self.uploaded();
            let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                for k in 0..chunk {
                    pass.set_bind_group(0, &d.bind_group, &[(k * self.params_stride) as u32]);
                    per_particle(&mut pass, &p.kick_drift, n);
                    encode_rebuild(&mut pass, p, d);
                    per_particle(&mut pass, &p.forces, n);
                    single(&mut pass, &p.totals);
                    per_particle(&mut pass, &p.kick, n);
                }
            }
            let commands = encoder.finish();
            // the host's own cost: the uniform blocks and the encoding (a software adapter such as
            // lavapipe runs the work inside submit, which is device time)
            self.host_seconds += host_start.elapsed().as_secs_f64();
            self.gpu.queue.submit([commands]);
            done += chunk;
        }
        let words = self.read_status();
        if self.overflowed(&words) {
            (self.time, self.step, self.strain) = (start_time, start_step, start_strain);
            return Ok(false);
        }
        self.count_builds(&words);
        self.host_valid.set(false);
        let failed = words[status::UNSTABLE_STEP];
        let last = if failed != 0 { failed as u64 } else { steps };
        (self.time, self.strain) = history[last as usize - 1];
        self.step = start_step + last;
        self.counters.steps += last;
        if failed != 0 || words[status::NONFINITE_PARTICLE] != u32::MAX {
            return Err(self.instability(&words, n));
        }
        Ok(true)
    }

    /// The instability the status words of a failed call report, worded as the CPU words it, with the
    /// mirror's time step against its limit as the likely cause.
    fn instability(&self, words: &[u32], n: u32) -> EngineError {
        let cause = self.mirror.borrow().likely_cause();
        if words[status::UNSTABLE_STEP] == 0 {
            return EngineError::non_finite_state(self.step, words[status::NONFINITE_PARTICLE] as usize, cause);
        }
        let scalars: Vec<f64> = self.gpu.read(self.uploaded().buffer("scalars"), scalar::LEN);
        if words[status::MOTION_PARTICLE] != u32::MAX {
            return EngineError::moved_too_far(self.step, words[status::MOTION_PARTICLE] as usize, scalars[scalar::MOTION], cause);
        }
        let particle = words[status::BAD_PARTICLE].min(n.saturating_sub(1)) as usize;
        EngineError::backbones_crossing(self.step, particle, scalars[scalar::UNSTABLE_RATIO], cause)
    }
}
