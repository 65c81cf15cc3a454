//! FIRE 2.0 on the device (the CPU twin: `cpu/minimise.rs`; the control: `crate::fire`, ported in
//! `shaders/minimise.wgsl`). Iterations are submitted in chunks that grow to `fire_iterations_per_submit`;
//! the stop flag is read back after each, and every kernel is a no-op once it is set, so the count of
//! iterations is exact.

use super::kernels::{per_particle, single, Variant};
use super::layout::{fire_stop, scalar, status, Params};
use super::neighbour::encode_rebuild;
use super::GpuBackend;
use crate::contact::{ContactParameters, LawKind};
use crate::error::EngineError;
use crate::fire::{FireOptions, FireProgress, FireReport, FireStop};
use crate::time_step::stability_limit;

impl GpuBackend {
    /// FIRE on the device from the mirror's state; `Ok(None)` on a row overflow.
    /// `progress` is called at the end of the first chunk past each multiple of `o.progress_every`.
    pub(super) fn run_fire(&mut self, o: &FireOptions, progress: &mut dyn FnMut(&FireProgress)) -> Result<Option<FireReport>, EngineError> {
        let settings = self.mirror.get_mut().mirror_settings();
        let dt_unit = stability_limit(&ContactParameters::elastic(), &self.shapes);
        let trace_entries = o.max_iterations.checked_div(o.trace_every).map_or(0, |k| (k + 2) as usize);
        self.upload(o.skin_for(settings.skin), true, trace_entries)?;
        let d = self.uploaded();
        let variant = Variant { law: LawKind::Elastic, shear: false, springs: settings.has_springs, reference: d.reference };
        let n = d.n as u32;
        self.pipelines(variant);
        let base = Params {
            fire_tol: o.force_tolerance,
            fire_dt_max: o.dt_max * dt_unit,
            fire_dt_min: o.dt_min * dt_unit,
            fire_f_inc: o.f_inc,
            fire_f_dec: o.f_dec,
            fire_alpha_start: o.alpha_start,
            fire_f_alpha: o.f_alpha,
            n_delay: o.n_delay,
            n_negative_max: o.n_negative_max,
            trace_every: o.trace_every.min(u32::MAX as u64) as u32,
            max_iterations: o.max_iterations.min(u32::MAX as u64 - 1) as u32,
            ..self.base_params(&settings.law)
        };
        self.write_params(&[base, Params { record: 1, ..base }]);
        {
            // the control's starting step and mixing (adjacent scalars)
            debug_assert_eq!(scalar::FIRE_ALPHA, scalar::FIRE_DT + 1);
            let start = [o.dt_start * dt_unit, o.alpha_start];
            self.gpu.queue.write_buffer(self.uploaded().buffer("scalars"), (scalar::FIRE_DT * 8) as u64, bytemuck::cast_slice(&start));
        }
        let stride = self.params_stride as u32;
        let encode = |backend: &GpuBackend, iterations: u32, first: bool| {
            let p = &backend.pipelines[&variant];
            let d = backend.uploaded();
            let mut encoder = backend.gpu.device.create_command_encoder(&Default::default());
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                pass.set_bind_group(0, &d.bind_group, &[0]);
                if first {
                    per_particle(&mut pass, &p.forces, n);
                }
                for _ in 0..iterations {
                    single(&mut pass, &p.fire_check);
                    per_particle(&mut pass, &p.fire_power, n);
                    single(&mut pass, &p.fire_control);
                    per_particle(&mut pass, &p.fire_kick, n);
                    single(&mut pass, &p.fire_mix);
                    per_particle(&mut pass, &p.fire_move, n);
                    encode_rebuild(&mut pass, p, d);
                    per_particle(&mut pass, &p.forces, n);
                }
                if iterations == 0 {
                    // the final evaluation, recorded for the download
                    pass.set_bind_group(0, &d.bind_group, &[stride]);
                    per_particle(&mut pass, &p.forces, n);
                }
            }
            backend.gpu.queue.submit([encoder.finish()]);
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
            if words[status::FIRE_DONE] != 0 || words[status::MAX_ROW] as usize > self.uploaded().row_capacity {
                break words;
            }
            if o.past_time_limit(started) {
                timed_out = true;
                break words;
            }
            let iteration = words[status::FIRE_ITERATION] as u64;
            if o.progress_every > 0 && iteration >= next_progress {
                // the residuals of the last convergence check, one iteration behind the state
                let scalars: Vec<f64> = self.gpu.read(self.uploaded().buffer("scalars"), scalar::LEN);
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
        if self.overflowed(&words) {
            return Ok(None);
        }
        self.count_builds(&words);
        // clear the stop flag so that the recorded evaluation runs
        self.gpu.queue.write_buffer(self.uploaded().buffer("status"), (status::FIRE_DONE * 4) as u64, bytemuck::bytes_of(&0u32));
        encode(self, 0, false);
        let d = self.uploaded();
        let scalars: Vec<f64> = self.gpu.read(d.buffer("scalars"), scalar::LEN);
        let trace: Vec<f64> = self.gpu.read(d.buffer("trace"), 2 * words[status::TRACE_LEN] as usize);
        let iterations = words[status::FIRE_ITERATION] as u64;
        self.counters.steps += iterations;
        let mut report = FireReport {
            converged: words[status::FIRE_DONE] == fire_stop::CONVERGED,
            iterations,
            energy: scalars[scalar::ENERGY],
            max_force: scalars[scalar::MAX_FORCE],
            max_torque_over_half_length: scalars[scalar::MAX_TORQUE],
            energy_trace: trace.chunks(2).map(|c| (c[0] as u64, c[1])).collect(),
            uphill_steps: words[status::FIRE_UPHILL] as u64,
            final_dt: scalars[scalar::FIRE_DT] / dt_unit,
            stop_reason: match words[status::FIRE_DONE] {
                fire_stop::MAX_ITERATIONS => Some(FireStop::MaxIterations.reason(o)),
                fire_stop::NONFINITE => Some(FireStop::NonFiniteForce.reason(o)),
                fire_stop::UPHILL => Some(FireStop::TooManyUphillSteps.reason(o)),
                _ if timed_out => Some(FireStop::TimeLimit.reason(o)),
                _ => None,
            },
        };
        report.finish_trace();
        self.download(true)?;
        // forces of the current law (they do not depend on the list), as the CPU's minimisation ends
        self.mirror.get_mut().refresh_forces();
        self.host_valid.set(true);
        self.device_valid = false;
        Ok(Some(report))
    }
}
