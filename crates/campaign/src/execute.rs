//! Running one job on the chosen backend: a packing prepared from its start (random or compressed), a ramp or an
//! oscillation started from its packing or resumed from its checkpoint (writing checkpoints as it goes), a
//! quasistatic run from its packing. Whether a job runs at all (done, waiting, claimed) is the scheduler's
//! business ([`crate::run`]).

use crate::job_spec::JobSpec;
use crate::jobs::Job;
use crate::records;
use crate::store::{JobRecord, Store};
use rodpack_engine::backend::Backend;
use rodpack_engine::boundary::BoxRule;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::cpu::{CpuBackend, CpuOptions};
use rodpack_engine::select::{backend_from_state, BackendChoice};
use rodpack_engine::state::SystemState;
use rodpack_protocols::oscillate::OscillateRun;
use rodpack_protocols::prepare::prepare_packing;
use rodpack_protocols::quasistatic::quasistatic;
use rodpack_protocols::ramp::{RampRun, RampSpec};
use rodpack_protocols::record::Progress;
use rodpack_protocols::sampled::SampledRun;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// How a job's run ended (a failure is an `Err` with its diagnosis).
pub enum Outcome {
    Done(Box<JobRecord>),
    /// Stopped at a sample after writing a checkpoint (Ctrl-C, or the sample budget of a test).
    Stopped,
}

/// A sampled run at its end, with the backend it ran on.
type Finished<R> = (Box<dyn Backend>, R);

/// What running a job needs from the runner; shared by its workers.
pub struct Executor<'a> {
    pub store: &'a Store,
    pub cpu: CpuOptions,
    /// Resolved (`auto` probes the adapters once per run).
    pub backend: BackendChoice,
    pub checkpoint_seconds: f64,
    /// Set to stop at the next sample.
    pub stop: Option<&'a AtomicBool>,
    /// Samples left before every sampled run stops (`None`: no limit).
    pub samples_left: &'a Mutex<Option<usize>>,
    pub progress: &'a (dyn Fn(&Job, &Progress) + Sync),
}

impl Executor<'_> {
    /// A backend continuing from `state`, its box checked by `box_rule`.
    fn open(&self, state: &SystemState, box_rule: BoxRule) -> Result<Box<dyn Backend>, String> {
        backend_from_state(self.backend, state, CpuOptions { box_rule, ..self.cpu }).map_err(|e| e.to_string())
    }

    /// Run `job` to its end (or to a stop), continuing from `checkpoint` where it has one. `box_rule` is
    /// that of the job's packing (of the job itself, for a packing).
    pub fn execute(&self, job: &Job, box_rule: BoxRule, checkpoint: Option<&[u8]>) -> Result<Outcome, String> {
        match JobSpec::of(job).map_err(|e| e.to_string())? {
            JobSpec::Packing { spec, .. } => {
                // the random start is made on the CPU, then handed to the chosen backend
                let start = CpuBackend::new(
                    spec.initial_configuration().map_err(|e| e.to_string())?,
                    ContactParameters::elastic(),
                    CpuOptions { box_rule, ..self.cpu },
                )
                .map_err(|e| e.to_string())?
                .export_state();
                let mut b = self.open(&start, box_rule)?;
                let packing = prepare_packing(&mut *b, &spec, &mut |p| (self.progress)(job, p)).map_err(|e| e.to_string())?;
                Ok(Outcome::Done(Box::new(records::packing(&packing))))
            }
            JobSpec::Ramp { spec, time_step } => {
                let start = |b: &mut dyn Backend| {
                    // the default step and the limit of this law on this packing (the limit depends on its contacts)
                    b.set_law(spec.law).map_err(|e| e.to_string())?;
                    b.use_default_time_step();
                    let time_step = time_step.map(|rule| rule.step(b.time_step(), b.stability_limit()));
                    RampRun::start(b, RampSpec { time_step, ..spec }).map_err(|e| e.to_string())
                };
                Ok(match self.sampled(job, box_rule, checkpoint, start)? {
                    Some((b, run)) => Outcome::Done(Box::new(records::ramp(&run.finish(&*b)))),
                    None => Outcome::Stopped,
                })
            }
            JobSpec::Oscillate(spec) => {
                let start = |b: &mut dyn Backend| OscillateRun::start(b, spec).map_err(|e| e.to_string());
                Ok(match self.sampled(job, box_rule, checkpoint, start)? {
                    Some((b, run)) => Outcome::Done(Box::new(records::oscillation(&run.finish(&*b)))),
                    None => Outcome::Stopped,
                })
            }
            JobSpec::Quasistatic(spec) => {
                let mut b = self.open(&self.packing_of(job)?, box_rule)?;
                let r = quasistatic(&mut *b, spec, &mut |p| (self.progress)(job, p)).map_err(|e| e.to_string())?;
                Ok(Outcome::Done(Box::new(records::quasistatic(&r))))
            }
        }
    }

    /// The state a shear job starts from: its packing's.
    fn packing_of(&self, job: &Job) -> Result<SystemState, String> {
        records::packing_state(self.store, job.depends_on.as_deref().unwrap_or_default())
    }

    /// Whether a stop was asked for (Ctrl-C).
    pub fn stopping(&self) -> bool {
        self.stop.is_some_and(|s| s.load(Ordering::Relaxed))
    }

    /// Start a sampled run from the job's packing, or continue it from the job's checkpoint; advance it to
    /// the end, writing a checkpoint every `checkpoint_seconds` and when asked to stop (then `None`).
    fn sampled<R: SampledRun>(
        &self,
        job: &Job,
        box_rule: BoxRule,
        checkpoint: Option<&[u8]>,
        start: impl FnOnce(&mut dyn Backend) -> Result<R, String>,
    ) -> Result<Option<Finished<R>>, String> {
        let (mut b, mut run) = match checkpoint {
            Some(bytes) => {
                let (state, run) = records::resume::<R>(bytes)?;
                (self.open(&state, box_rule)?, run)
            }
            None => {
                let mut b = self.open(&self.packing_of(job)?, box_rule)?;
                let run = start(&mut *b)?;
                (b, run)
            }
        };
        let mut last_checkpoint = Instant::now();
        while !run.is_done() {
            run.advance(&mut *b).map_err(|e| e.to_string())?;
            (self.progress)(job, &run.progress());
            let budget_spent = self.samples_left.lock().unwrap().as_mut().is_some_and(|n| {
                *n = n.saturating_sub(1);
                *n == 0
            });
            let stop = budget_spent || self.stopping();
            if stop || last_checkpoint.elapsed().as_secs_f64() >= self.checkpoint_seconds {
                let rec = records::checkpoint(&b.export_state(), &run, run.samples());
                self.store.write_job(job, &rec).map_err(|e| e.to_string())?;
                last_checkpoint = Instant::now();
                if stop {
                    return Ok(None);
                }
            }
        }
        Ok(Some((b, run)))
    }
}
