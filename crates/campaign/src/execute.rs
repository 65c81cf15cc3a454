//! Running one job on the chosen backend: a packing prepared from its random start, a ramp or an
//! oscillation started from its packing or resumed from its checkpoint (writing checkpoints as it goes), a
//! quasistatic run from its packing. Whether a job runs at all (done, waiting, claimed) is the scheduler's
//! business ([`crate::run`]).

use crate::job_spec::JobSpec;
use crate::jobs::Job;
use crate::records;
use crate::store::{JobRecord, Snapshot, Store, StoreError};
use rodpack_engine::backend::Backend;
use rodpack_engine::boundary::BoxRule;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::cpu::{CpuBackend, CpuOptions};
use rodpack_engine::packing::random_configuration_under;
use rodpack_engine::select::{backend_from_state, BackendChoice};
use rodpack_engine::state::SystemState;
use rodpack_protocols::oscillate::OscillateRun;
use rodpack_protocols::prepare::prepare_with_progress;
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

/// Why a job's run did not end.
#[derive(Debug)]
pub enum Failure {
    /// The job failed: its diagnosis, for its file.
    Job(String),
    /// A checkpoint could not be written (a full disk): the run stops, the job file keeps what it had.
    Store(StoreError),
}

impl From<String> for Failure {
    fn from(diagnosis: String) -> Self {
        Failure::Job(diagnosis)
    }
}

/// A sampled run at its end, with the backend it ran on and the snapshots it kept.
type Finished<R> = (Box<dyn Backend>, R, Vec<Snapshot>);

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
    pub fn execute(&self, job: &Job, box_rule: BoxRule, checkpoint: Option<&[u8]>) -> Result<Outcome, Failure> {
        match JobSpec::of(job).map_err(|e| e.to_string())? {
            JobSpec::Packing { spec, .. } => {
                // the random start is made on the CPU, then handed to the chosen backend
                let configuration =
                    random_configuration_under(spec.n, spec.alpha, spec.phi, spec.seed, spec.skin, box_rule).map_err(|e| e.to_string())?;
                let start = CpuBackend::new(configuration, ContactParameters::elastic(), CpuOptions { box_rule, ..self.cpu })
                    .map_err(|e| e.to_string())?
                    .export_state();
                let mut b = self.open(&start, box_rule)?;
                let r = prepare_with_progress(&mut *b, &spec.fire, &mut |p| (self.progress)(job, p));
                Ok(Outcome::Done(Box::new(records::packing(&r))))
            }
            JobSpec::Ramp { spec, time_step, snapshots } => {
                let start = |b: &mut dyn Backend| {
                    // the default step and the limit of this law on this packing (the limit depends on its contacts)
                    b.set_law(spec.law).map_err(|e| e.to_string())?;
                    b.use_default_time_step();
                    let time_step = time_step.map(|rule| rule.step(b.time_step(), b.stability_limit()));
                    RampRun::start_sampling_also_at(b, RampSpec { time_step, ..spec }, &snapshots).map_err(|e| e.to_string())
                };
                // the snapshot whose step the last sample stands on (each is a sample: see start_sampling_also_at)
                let due = |run: &RampRun, b: &dyn Backend| {
                    let per_step = run.spec.strain_rate * b.time_step();
                    snapshots.iter().copied().find(|&g| RampRun::step_of(g, per_step) == run.steps_done())
                };
                Ok(match self.sampled(job, box_rule, checkpoint, start, due)? {
                    Some((b, run, kept)) => Outcome::Done(with_final_state(records::ramp(&run.finish(&*b)), &*b, kept)),
                    None => Outcome::Stopped,
                })
            }
            JobSpec::Oscillate(spec) => {
                let start = |b: &mut dyn Backend| OscillateRun::start(b, spec).map_err(|e| e.to_string());
                Ok(match self.sampled(job, box_rule, checkpoint, start, |_, _| None)? {
                    Some((b, run, kept)) => Outcome::Done(with_final_state(records::oscillation(&run.finish(&*b)), &*b, kept)),
                    None => Outcome::Stopped,
                })
            }
            JobSpec::Quasistatic(spec) => {
                let mut b = self.open(&self.packing_of(job)?, box_rule)?;
                let r = quasistatic(&mut *b, spec, &mut |p| (self.progress)(job, p)).map_err(|e| e.to_string())?;
                Ok(Outcome::Done(with_final_state(records::quasistatic(&r), &*b, Vec::new())))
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

    /// Start a sampled run from the job's packing, or continue it from the job's checkpoint (with the
    /// snapshots its file keeps); advance it to the end, keeping a snapshot at each sample `due` names (by
    /// its requested strain), writing a checkpoint every `checkpoint_seconds` and when asked to stop (then
    /// `None`).
    fn sampled<R: SampledRun>(
        &self,
        job: &Job,
        box_rule: BoxRule,
        checkpoint: Option<&[u8]>,
        start: impl FnOnce(&mut dyn Backend) -> Result<R, String>,
        due: impl Fn(&R, &dyn Backend) -> Option<f64>,
    ) -> Result<Option<Finished<R>>, Failure> {
        let (mut b, mut run, mut kept) = match checkpoint {
            Some(bytes) => {
                let (state, run) = records::resume::<R>(bytes)?;
                (self.open(&state, box_rule)?, run, records::kept_snapshots(self.store, &job.id)?)
            }
            None => {
                let mut b = self.open(&self.packing_of(job)?, box_rule)?;
                let run = start(&mut *b)?;
                (b, run, Vec::new())
            }
        };
        let mut last_checkpoint = Instant::now();
        while !run.is_done() {
            run.advance(&mut *b).map_err(|e| e.to_string())?;
            if let Some(strain) = due(&run, &*b) {
                kept.push(records::snapshot(&b.export_state(), strain));
            }
            (self.progress)(job, &run.progress());
            let budget_spent = self.samples_left.lock().unwrap().as_mut().is_some_and(|n| {
                *n = n.saturating_sub(1);
                *n == 0
            });
            let stop = budget_spent || self.stopping();
            if stop || last_checkpoint.elapsed().as_secs_f64() >= self.checkpoint_seconds {
                let rec = records::checkpoint(&b.export_state(), &run, run.samples(), &kept);
                self.store.write_job(job, &rec).map_err(Failure::Store)?;
                last_checkpoint = Instant::now();
                if stop {
                    return Ok(None);
                }
            }
        }
        Ok(Some((b, run, kept)))
    }
}

/// A finished shear job keeps its final state (as a packing keeps its own) and its snapshots for
/// `rodpack export`.
fn with_final_state(mut rec: JobRecord, b: &dyn Backend, snapshots: Vec<Snapshot>) -> Box<JobRecord> {
    rec.checkpoint = Some(bincode::serialize(&(b.export_state(), ())).expect("a state serialises"));
    rec.snapshots = snapshots;
    Box::new(rec)
}
