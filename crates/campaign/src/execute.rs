//! Running jobs on the chosen backend: a packing prepared from its start (random or compressed) or relaxed from an imported file, a quasistatic run from its
//! packing, and ramps and oscillations started from their packing or resumed from their checkpoints
//! (writing checkpoints as they go), several of one packing at once as one [`Batch`] of systems where the
//! runner groups them (`--batch`). Whether a job runs at all (done, waiting, claimed) is the scheduler's
//! business ([`crate::run`]).

pub use crate::error::JobError;
use crate::import;
use crate::job_spec::{JobSpec, PackingJob};
use crate::jobs::Job;
use crate::kept::Kept;
use crate::records;
use crate::store::{JobRecord, Snapshot, Store, StoreError};
use rodpack_engine::backend::Backend;
use rodpack_engine::batch::{batch_capacity, Batch};
use rodpack_engine::boundary::BoxRule;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::cpu::{CpuBackend, CpuOptions};
use rodpack_engine::select::{backend_from_state, BackendChoice};
use rodpack_engine::state::SystemState;
use rodpack_protocols::frictional_prepare::{dilute_start, FrictionalPreparation};
use rodpack_protocols::oscillate::OscillateRun;
use rodpack_protocols::prepare::PROGRESS_SECONDS;
use rodpack_protocols::prepare::{prepare_packing_kept, prepare_with, MinimisedStart, PrepareResult, SearchCheckpoint, SearchKeeping};
use rodpack_protocols::quasistatic::{QuasistaticRun, QuasistaticSpec};
use rodpack_protocols::ramp::RampRun;
use rodpack_protocols::record::{Progress, ProtocolError};
use rodpack_protocols::sampled::SampledRun;
use rodpack_protocols::stints::StintRun;
use std::cell::{Cell, RefCell};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// How a job's run ended (a failure is an `Err` with its diagnosis).
pub enum Outcome {
    Done(Box<JobRecord>),
    /// Stopped (Ctrl-C, or the sample budget of a test): at a sample after writing a checkpoint, or (a
    /// packing) where FIRE was. `checkpoint_kept`: the job's file holds a checkpoint the next run goes on
    /// from (a shear job's last sample, a pressure search's last converged minimisation); without one the
    /// job starts over.
    Stopped {
        checkpoint_kept: bool,
    },
}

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
    /// How many shear jobs of one packing share a batch of systems.
    pub batch: BatchSize,
    /// A line about a job, to the runner's log and the job's log file.
    pub say: &'a (dyn Fn(&Job, &str) + Sync),
    pub progress: &'a (dyn Fn(&Job, &Progress) + Sync),
    /// A checkpoint of another build's format: the job starts again (`false`: it is left, an error).
    pub restart_unreadable: bool,
}

/// How many shear jobs of one packing run together as one batch of systems (`campaign run --batch`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BatchSize {
    /// As many as the adapter's limits allow for the packing's size (see `GpuBatch::systems_that_fit`).
    Auto,
    /// At most this many (1: every job alone).
    Fixed(usize),
}

impl Default for BatchSize {
    fn default() -> Self {
        BatchSize::Fixed(1)
    }
}

impl BatchSize {
    /// The most jobs in one batch (the executor may make fewer, to fit the device).
    pub fn limit(self) -> usize {
        match self {
            BatchSize::Auto => usize::MAX,
            BatchSize::Fixed(k) => k.max(1),
        }
    }
}

/// As `campaign run --batch` takes it: `auto` or the number.
impl std::fmt::Display for BatchSize {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            BatchSize::Auto => write!(f, "auto"),
            BatchSize::Fixed(k) => write!(f, "{k}"),
        }
    }
}

impl std::str::FromStr for BatchSize {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match (s, s.parse::<usize>()) {
            ("auto", _) => Ok(BatchSize::Auto),
            (_, Ok(k)) if k >= 1 => Ok(BatchSize::Fixed(k)),
            _ => Err(format!("`{s}` is not a batch size: give auto or a whole number of jobs, 1 or more (1: every job alone)")),
        }
    }
}

/// How a run of stints ([`Executor::stints`]) ended: finished, on its backend, or stopped.
enum Ran<R> {
    Finished(Box<dyn Backend>, R),
    Stopped(Outcome),
}

/// A job the runner has claimed: its packing's box rule (its own, for a packing) and its checkpoint.
pub struct Ready<'j> {
    pub job: &'j Job,
    pub box_rule: BoxRule,
    pub checkpoint: Option<Vec<u8>>,
}

/// What the runner does as each job ends: write its record, log it, update the index.
pub type Ended<'a> = dyn Fn(&Job, Result<Outcome, JobError>) -> Result<(), StoreError> + 'a;

/// A ramp or an oscillation in progress, with what its job file holds at a checkpoint and at its end.
trait Shear {
    fn run(&mut self) -> &mut dyn SampledRun;
    /// After each sample: keep a snapshot of the state if the sample is one asked for.
    fn sampled(&mut self, backend: &dyn Backend);
    fn checkpoint(&self, state: &SystemState) -> JobRecord;
    fn finish(self: Box<Self>, backend: &dyn Backend) -> JobRecord;
}

/// Which snapshot, by its requested strain, the run's last sample stands on (`None`: none).
type Due<R> = Box<dyn Fn(&R, &dyn Backend) -> Option<f64>>;

/// A [`Shear`] of one protocol: its run, the record its result makes, and the snapshots it keeps.
struct Typed<R> {
    run: R,
    record: fn(R, &dyn Backend) -> JobRecord,
    due: Due<R>,
    kept: Vec<Snapshot>,
}

impl<R: SampledRun + Kept> Shear for Typed<R> {
    fn run(&mut self) -> &mut dyn SampledRun {
        &mut self.run
    }

    fn sampled(&mut self, backend: &dyn Backend) {
        if let Some(strain) = (self.due)(&self.run, backend) {
            self.kept.push(records::snapshot(&backend.export_state(), strain));
        }
    }

    fn checkpoint(&self, state: &SystemState) -> JobRecord {
        records::checkpoint(state, &self.run, self.run.samples(), &self.kept)
    }

    fn finish(self: Box<Self>, backend: &dyn Backend) -> JobRecord {
        let mut rec = (self.record)(self.run, backend);
        rec.snapshots = self.kept;
        rec
    }
}

type StartShear = Box<dyn FnOnce(&mut dyn Backend) -> Result<Box<dyn Shear>, JobError>>;

/// A shear job before its batch is made: the state it continues from (its packing's, or its
/// checkpoint's) and its run, or how it starts.
struct Member<'j> {
    job: &'j Job,
    box_rule: BoxRule,
    state: SystemState,
    run: Result<Box<dyn Shear>, StartShear>,
}

/// A shear job running as system `k` of its batch.
struct Live<'j> {
    job: &'j Job,
    k: usize,
    run: Box<dyn Shear>,
}

impl Executor<'_> {
    /// A backend continuing from `state`, its box checked by `box_rule`.
    fn open(&self, state: &SystemState, box_rule: BoxRule) -> Result<Box<dyn Backend>, JobError> {
        Ok(backend_from_state(self.backend, state, self.options(box_rule))?)
    }

    fn options(&self, box_rule: BoxRule) -> CpuOptions {
        CpuOptions { numerics: rodpack_engine::numerics::NumericsOptions { box_rule, ..self.cpu.numerics }, ..self.cpu }
    }

    /// Run these jobs to their ends (or to a stop), calling `ended` as each ends. The ramps and
    /// oscillations among them (the runner groups only those of one packing) share batches of systems, as
    /// many per batch as `batch` and the device allow; the others run alone.
    pub fn execute(&self, ready: &[Ready], ended: &Ended) -> Result<(), StoreError> {
        let mut members = Vec::new();
        for r in ready {
            match self.member(r) {
                Ok(Some(m)) => members.push(m),
                // a stop asked for while earlier jobs of the group ran: this one starts on the next run
                Ok(None) => {
                    let stopped = Outcome::Stopped { checkpoint_kept: r.checkpoint.is_some() };
                    ended(r.job, if self.stopping() { Ok(stopped) } else { self.alone(r) })?
                }
                Err(e) => ended(r.job, Err(e))?,
            }
        }
        let Some(first) = members.first() else { return Ok(()) };
        let fit = if members.len() > 1 && self.batch.limit() > 1 {
            // an error here is the batch's too, and is reported when the batch is made
            batch_capacity(self.backend, &first.state, self.options(first.box_rule)).unwrap_or(1)
        } else {
            1
        };
        let size = fit.min(self.batch.limit()).max(1);
        let mut rest = members.into_iter().peekable();
        while rest.peek().is_some() {
            if !self.batch_run(rest.by_ref().take(size).collect(), ended)? {
                break; // stopped: the jobs not started are left for the next run
            }
        }
        Ok(())
    }

    /// A packing or a quasistatic run, alone.
    fn alone(&self, r: &Ready) -> Result<Outcome, JobError> {
        let (job, box_rule) = (r.job, r.box_rule);
        match &job.spec {
            JobSpec::Packing(packing) if packing.friction.is_some() => self.frictional_packing(r, packing),
            JobSpec::Packing(packing) => {
                let spec = packing.prepare_spec();
                let mut progress = |p: &Progress| (self.progress)(job, p);
                // a pressure search's checkpoint in the job's file, read or written by this run
                let mut checkpoint_kept = false;
                let (packing, reproduce) = match packing.source_sha256() {
                    None => {
                        // the start is made on the CPU, then handed to the chosen backend
                        let start = CpuBackend::new(spec.initial_configuration()?, ContactParameters::elastic(), self.options(box_rule))?
                            .export_state();
                        let mut b = self.open(&start, box_rule)?;
                        // the search's checkpoint, read once: one of another build's format leaves the job (as a
                        // shear job's does), a damaged one is said and the search starts again
                        let checkpoint = match self.resumable::<SearchCheckpoint>(r) {
                            Err(e) if !e.is_left() => {
                                (self.say)(job, &format!("warning: the pressure search's checkpoint does not read ({e}): it starts again"));
                                None
                            }
                            read => read?,
                        };
                        let keeping = job.shared_start().map(|key| StoreKeeping {
                            store: self.store,
                            job,
                            key,
                            checkpoint: RefCell::new(checkpoint),
                            say: self.say,
                            checkpoint_kept: Cell::new(false),
                            every: self.checkpoint_seconds,
                            last_kept: Cell::new(Instant::now()),
                        });
                        let as_dyn = keeping.as_ref().map(|k| k as &dyn SearchKeeping);
                        let packing = prepare_packing_kept(&mut *b, &spec, &mut progress, self.stop, as_dyn)?;
                        checkpoint_kept = keeping.is_some_and(|k| k.checkpoint_kept.get());
                        (packing, spec.bench_command())
                    }
                    Some(sha256) => {
                        // FIRE from the file's configuration, at rest, as from a random start
                        let path = job.source.as_deref().ok_or(JobError::ImportWithoutFile)?;
                        let start = import::start_state(path, sha256, spec.alpha, self.options(box_rule))?;
                        let mut b = self.open(&start, box_rule)?;
                        let packing = prepare_with(&mut *b, &spec.fire, &mut progress, self.stop)?;
                        (packing, format!("rodpack campaign run <the campaign file> --jobs {}", job.id))
                    }
                };
                if let Some(search) = &packing.pressure_search {
                    let line = if packing.fire.interrupted() {
                        // not a result: no pressure to report
                        format!(
                            "pressure search for {:e} interrupted after {} rescales (phi {})",
                            search.target,
                            search.rescales(),
                            search.path()
                        )
                    } else {
                        format!("{} (phi {})", search.summary(packing.pressure, packing.volume_fraction()), search.path())
                    };
                    (self.say)(job, &line);
                }
                packing_outcome(&packing, reproduce, checkpoint_kept)
            }
            JobSpec::Quasistatic(q) => self.quasistatic(r, q.quasistatic_spec()),
            JobSpec::Ramp(_) | JobSpec::Oscillate(_) => unreachable!("ramps and oscillations run in batches"),
        }
    }

    /// A packing jammed with friction, from random sequential addition at [`FRICTIONAL_START_FRACTION`] of
    /// its `phi`, or from its checkpoint; always on the CPU backend, whose box can shrink (the GPU backend
    /// keeps its box: `Backend::scale_box`). The shear jobs on it run on the chosen backend.
    fn frictional_packing(&self, r: &Ready, packing: &PackingJob) -> Result<Outcome, JobError> {
        let job = r.job;
        if self.backend != BackendChoice::Cpu && r.checkpoint.is_none() {
            (self.say)(job, "prepared on the CPU backend: the GPU backend keeps its box, and a compression changes it");
        }
        let start = || -> Result<_, JobError> {
            let spec = packing.frictional_spec().expect("a packing with a law");
            let start = dilute_start(&packing.prepare_spec(), FRICTIONAL_START_FRACTION)?;
            let mut b: Box<dyn Backend> = Box::new(CpuBackend::new(start, spec.law, self.options(r.box_rule))?);
            let run = FrictionalPreparation::start(&mut *b, spec)?;
            Ok(Some((b, run)))
        };
        let (mut b, run) = match self.stints(r, BackendChoice::Cpu, start)? {
            Ran::Finished(b, run) => (b, run),
            Ran::Stopped(outcome) => return Ok(outcome),
        };
        let result = run.finish(&mut *b)?;
        (self.say)(
            job,
            &format!(
                "jammed with friction (mu {}): phi {:.6}, pressure {:.4e}, z {:.3} (isostatic {}), {:.3} of the contacts at the Coulomb cap, \
                 stable {}, after {} rescales, {} MD steps and {} relaxations",
                result.law.mu,
                result.phi,
                result.pressure,
                result.contact_number,
                result.isostatic_contact_number,
                result.at_cap_fraction,
                result.stable,
                result.rescales,
                result.md_steps,
                result.relaxations.len()
            ),
        );
        let mut outcome = packing_outcome(&result.packing(), format!("rodpack campaign run <the campaign file> --jobs {}", job.id), false)?;
        if let Outcome::Done(rec) = &mut outcome {
            rec.results.extend(result.frictional_results().into_iter().map(|(k, v)| (k.to_string(), v)));
            rec.warnings.extend(result.stop.warning(result.pressure, result.phi));
        }
        Ok(outcome)
    }

    /// A quasistatic run alone, from its checkpoint or its packing.
    fn quasistatic(&self, r: &Ready, spec: QuasistaticSpec) -> Result<Outcome, JobError> {
        let start = || -> Result<_, JobError> {
            let mut b = self.open(&self.packing_of(r.job)?, r.box_rule)?;
            let mut progress = |p: &Progress| (self.progress)(r.job, p);
            Ok(QuasistaticRun::start_unless(&mut *b, spec, self.stop, &mut progress)?.map(|run| (b, run)))
        };
        Ok(match self.stints(r, self.backend, start)? {
            Ran::Finished(b, run) => Outcome::Done(with_final_state(records::quasistatic(&run.finish(&*b)), &*b)),
            Ran::Stopped(outcome) => outcome,
        })
    }

    /// A run of stints ([`StintRun`]) alone on backend `on`, from the job's checkpoint or by `start` (`None`:
    /// stopped in the start itself, which keeps nothing), to its end or to a stop: a checkpoint after a stint every `checkpoint_seconds`, before a long stint
    /// ([`StintRun::checkpoint_before_next`]), and when a stop is asked for between stints. A stop during a
    /// stint's relaxation ends the run at once without a checkpoint: the stints since the last one are made
    /// again on the next run, exactly. Each stint counts as a sample against the run's sample budget;
    /// progress is reported after the first stint, then at most every [`PROGRESS_SECONDS`] and after the
    /// last, and from inside a long stint's minimisation.
    fn stints<R: StintRun + Kept>(
        &self,
        r: &Ready,
        on: BackendChoice,
        start: impl FnOnce() -> Result<Option<(Box<dyn Backend>, R)>, JobError>,
    ) -> Result<Ran<R>, JobError> {
        let job = r.job;
        let (mut b, mut run) = match self.resumable::<R>(r)? {
            Some((state, run)) => (backend_from_state(on, &state, self.options(r.box_rule))?, run),
            None => match start()? {
                Some(started) => started,
                // stopped in the start's own relaxation: nothing to keep, the next run starts it again
                None => return Ok(Ran::Stopped(Outcome::Stopped { checkpoint_kept: false })),
            },
        };
        let checkpoint =
            |run: &R, b: &dyn Backend| self.store.write_job(&job.entry(), &records::checkpoint(&b.export_state(), run, run.samples(), &[]));
        let mut last_checkpoint = Instant::now();
        let mut last_progress: Option<Instant> = None;
        let mut checkpoint_kept = r.checkpoint.is_some();
        while !run.is_done() {
            if run.checkpoint_before_next() {
                checkpoint(&run, &*b)?;
                checkpoint_kept = true;
                last_checkpoint = Instant::now();
            }
            if !run.advance(&mut *b, self.stop, &mut |p| (self.progress)(job, p))? {
                return Ok(Ran::Stopped(Outcome::Stopped { checkpoint_kept }));
            }
            if run.is_done() || last_progress.is_none_or(|t| t.elapsed().as_secs_f64() >= PROGRESS_SECONDS) {
                last_progress = Some(Instant::now());
                (self.progress)(job, &run.progress());
            }
            if (self.spend_a_sample() || self.stopping()) && !run.is_done() {
                checkpoint(&run, &*b)?;
                return Ok(Ran::Stopped(Outcome::Stopped { checkpoint_kept: true }));
            }
            if last_checkpoint.elapsed().as_secs_f64() >= self.checkpoint_seconds && !run.is_done() {
                checkpoint(&run, &*b)?;
                checkpoint_kept = true;
                last_checkpoint = Instant::now();
            }
        }
        Ok(Ran::Finished(b, run))
    }

    /// A ramp or an oscillation as a member of a batch (`None`: another kind, which runs alone).
    fn member<'j>(&self, r: &Ready<'j>) -> Result<Option<Member<'j>>, JobError> {
        Ok(Some(match &r.job.spec {
            JobSpec::Ramp(ramp) => {
                // the snapshot whose step the last sample stands on (each is a sample: see start_sampling_also_at)
                let snapshots = ramp.snapshot_strains();
                let strains = snapshots.clone();
                let due: Due<RampRun> = Box::new(move |run, b| {
                    let per_step = run.spec.strain_rate * b.time_step();
                    strains.iter().copied().find(|&g| rodpack_protocols::sampling::step_of(g, per_step) == run.steps_done())
                });
                let (spec, rule) = (ramp.ramp_spec(), ramp.time_step);
                // the step is settled on this packing's contact network, measured once
                let start = move |b: &mut dyn Backend| Ok(RampRun::start_by_rule(b, spec, rule, &snapshots)?);
                self.shear(r, start, |run, b| records::ramp(&run.finish(b)), due)?
            }
            JobSpec::Oscillate(o) => {
                let spec = o.oscillate_spec();
                let start = move |b: &mut dyn Backend| Ok(OscillateRun::start(b, spec)?);
                self.shear(r, start, |run, b| records::oscillation(&run.finish(b)), Box::new(|_, _| None))?
            }
            JobSpec::Packing(_) | JobSpec::Quasistatic(_) => return Ok(None),
        }))
    }

    /// A member continuing from the job's checkpoint (with the snapshots its file keeps), or starting by
    /// `start` from its packing; it keeps a snapshot at each sample `due` names.
    fn shear<'j, R: SampledRun + Kept + 'static>(
        &self,
        r: &Ready<'j>,
        start: impl FnOnce(&mut dyn Backend) -> Result<R, JobError> + 'static,
        record: fn(R, &dyn Backend) -> JobRecord,
        due: Due<R>,
    ) -> Result<Member<'j>, JobError> {
        let (state, run) = match self.resumable::<R>(r)? {
            Some((state, run)) => {
                let kept = records::kept_snapshots(self.store, &r.job.id)?;
                (state, Ok(Box::new(Typed { run, record, due, kept }) as Box<dyn Shear>))
            }
            None => {
                let start: StartShear =
                    Box::new(move |b| Ok(Box::new(Typed { run: start(b)?, record, due, kept: Vec::new() }) as Box<dyn Shear>));
                (self.packing_of(r.job)?, Err(start))
            }
        };
        Ok(Member { job: r.job, box_rule: r.box_rule, state, run })
    }

    /// The job's checkpoint, read (`None`: it has none, and starts). One of another build's format is an
    /// error that leaves the job's file as it is ([`JobError::OtherBuild`]), or with `restart_unreadable` is
    /// set aside, said, and the job starts again (until its first checkpoint replaces it, a stop leaves
    /// it in the file, and the next run needs the flag again).
    fn resumable<R: Kept>(&self, r: &Ready) -> Result<Option<(SystemState, R)>, JobError> {
        let Some(bytes) = &r.checkpoint else { return Ok(None) };
        match records::resume::<R>(bytes) {
            Err(JobError::OtherBuild { error }) if self.restart_unreadable => {
                (self.say)(r.job, &format!("warning: its checkpoint is not read ({error}); it starts again, as --restart-unreadable asks"));
                Ok(None)
            }
            other => other.map(Some),
        }
    }

    /// The state a shear job starts from: its packing's.
    fn packing_of(&self, job: &Job) -> Result<SystemState, JobError> {
        records::packing_state(self.store, job.depends_on.as_deref().unwrap_or_default())
    }

    /// Count a sample against the run's sample budget (`RunOptions::stop_after_samples`): whether it ran out.
    fn spend_a_sample(&self) -> bool {
        self.samples_left.lock().unwrap().as_mut().is_some_and(|n| {
            *n = n.saturating_sub(1);
            *n == 0
        })
    }

    /// Whether a stop was asked for (Ctrl-C).
    pub fn stopping(&self) -> bool {
        self.stop.is_some_and(|s| s.load(Ordering::Relaxed))
    }

    /// Run these members as one batch of systems to their ends, advancing all that are left by one sample
    /// per call; write a checkpoint of each every `checkpoint_seconds`, and when asked to stop (then each
    /// ends `Stopped`, and this returns `false`). A member that fails or finishes leaves the batch; the
    /// others go on. A batch of one is a job run alone. A checkpoint the store cannot write (a full disk)
    /// stops the run: the job files keep what they had.
    fn batch_run(&self, members: Vec<Member>, ended: &Ended) -> Result<bool, StoreError> {
        let systems = members.len();
        let states: Vec<SystemState> = members.iter().map(|m| m.state.clone()).collect();
        let mut batch = match Batch::from_states(self.backend, &states, self.options(members[0].box_rule)) {
            Ok(b) => b,
            Err(e) => {
                for m in &members {
                    ended(m.job, Err(JobError::Engine(e.clone())))?;
                }
                return Ok(true);
            }
        };
        drop(states);
        if members.len() > 1 {
            let packing = members[0].job.depends_on.as_deref().unwrap_or_default();
            for m in &members {
                (self.say)(m.job, &format!("in a batch of {} jobs on packing {packing}", members.len()));
            }
        }
        let mut live = Vec::with_capacity(members.len());
        for (k, m) in members.into_iter().enumerate() {
            match m.run.or_else(|start| start(batch.system(k))) {
                Ok(run) => live.push(Live { job: m.job, k, run }),
                Err(e) => ended(m.job, Err(e))?,
            }
        }
        let mut last_checkpoint = Instant::now();
        let mut stop = false;
        loop {
            for m in live.extract_if(.., |m| m.run.run().is_done()).collect::<Vec<_>>() {
                let b = batch.system(m.k);
                let mut rec = m.run.finish(&*b);
                rec.cost.insert("batch_systems".into(), systems as f64);
                ended(m.job, Ok(Outcome::Done(with_final_state(rec, &*b))))?;
            }
            if live.is_empty() {
                return Ok(true);
            }
            if stop {
                for m in &live {
                    self.store.write_job(&m.job.entry(), &m.run.checkpoint(&batch.system(m.k).export_state()))?;
                    ended(m.job, Ok(Outcome::Stopped { checkpoint_kept: true }))?;
                }
                return Ok(false);
            }
            let (mut failed, budget_spent) = self.advance_one_sample(&mut batch, &mut live);
            stop = budget_spent || self.stopping();
            if !stop && last_checkpoint.elapsed().as_secs_f64() >= self.checkpoint_seconds {
                for (a, m) in live.iter_mut().enumerate() {
                    if failed.iter().any(|f| f.0 == a) || m.run.run().is_done() {
                        continue;
                    }
                    self.store.write_job(&m.job.entry(), &m.run.checkpoint(&batch.system(m.k).export_state()))?;
                }
                last_checkpoint = Instant::now();
            }
            failed.sort_by_key(|f| f.0);
            for (a, diagnosis) in failed.into_iter().rev() {
                ended(live.remove(a).job, Err(diagnosis))?;
            }
        }
    }

    /// Advance every live member to its next sample in one call and record the sample: the members that
    /// failed (by index, with the diagnosis), and whether the sample budget ran out.
    fn advance_one_sample(&self, batch: &mut Batch, live: &mut [Live]) -> (Vec<(usize, JobError)>, bool) {
        let mut failed = Vec::new();
        let mut listed = Vec::with_capacity(live.len());
        for (a, m) in live.iter_mut().enumerate() {
            match m.run.run().steps_to_next_sample() {
                Ok(n) => listed.push((a, (m.k, n))),
                Err(e) => failed.push((a, e.into())),
            }
        }
        let steps: Vec<(usize, u64)> = listed.iter().map(|l| l.1).collect();
        let before: Vec<u64> = steps.iter().map(|&(k, _)| batch.system(k).counters().steps).collect();
        let t0 = Instant::now();
        let results = batch.advance_each(&steps);
        let wall = t0.elapsed().as_secs_f64();
        let mut budget_spent = false;
        for ((&(a, (k, _)), result), steps0) in listed.iter().zip(results).zip(before) {
            let m = &mut live[a];
            let b = batch.system(k);
            m.run.run().meter().add(wall, b.counters().steps - steps0);
            match result.map_err(ProtocolError::from).and_then(|()| m.run.run().record_sample(b).map(drop)) {
                Err(e) => failed.push((a, e.into())),
                Ok(()) => {
                    m.run.sampled(&*b);
                    (self.progress)(m.job, &m.run.run().progress());
                    budget_spent |= self.spend_a_sample();
                }
            }
        }
        (failed, budget_spent)
    }
}

/// What a preparation's end makes of its job: stopped when interrupted (FIRE's state is not kept: the
/// packing starts over on the next run, or a pressure search from its checkpoint where it has one, see
/// docs/model-notes.md), failed with the diagnosis and the command that reproduces it when FIRE stalled,
/// done otherwise (converged or not).
fn packing_outcome(packing: &PrepareResult, reproduce: String, checkpoint_kept: bool) -> Result<Outcome, JobError> {
    if packing.fire.interrupted() {
        return Ok(Outcome::Stopped { checkpoint_kept });
    }
    if let Some(stall) = packing.fire.stalled() {
        return Err(JobError::FireStalled { stall: *stall, reproduce });
    }
    Ok(Outcome::Done(Box::new(records::packing(packing))))
}

/// Where a frictional packing's compression starts: random sequential addition at this fraction of its
/// `phi` (the frictionless compression start's, `prepare::Compression::default`).
pub const FRICTIONAL_START_FRACTION: f64 = 0.25;

/// A finished shear job keeps its final state (as a packing keeps its own) for `rodpack export`.
fn with_final_state(mut rec: JobRecord, b: &dyn Backend) -> Box<JobRecord> {
    rec.checkpoint = Some(crate::kept::encode(&b.export_state(), &()));
    Box::new(rec)
}

/// A campaign's [`SearchKeeping`]: the start in `starts/<key>.h5` of its store ([`Store::start_path`],
/// `key` the packing's [`Job::shared_start`]), the search's checkpoint in the job's own file (as a running
/// job's), read back from the checkpoint the runner found there.
struct StoreKeeping<'s> {
    store: &'s Store,
    job: &'s Job,
    key: String,
    /// The search's checkpoint the job's file held, read (taken by the search when it starts).
    checkpoint: RefCell<Option<(SystemState, SearchCheckpoint)>>,
    /// The job's log, which hears of every rescale kept (a search near jamming is hours of them).
    say: &'s (dyn Fn(&Job, &str) + Sync),
    /// The job's file holds a checkpoint of this search: the one it resumed from, or one it wrote.
    checkpoint_kept: Cell<bool>,
    /// A minimisation under way is kept every this many seconds (the runner's `checkpoint_seconds`)...
    every: f64,
    /// ...counted from the last checkpoint kept.
    last_kept: Cell<Instant>,
}

impl SearchKeeping for StoreKeeping<'_> {
    fn start(&self) -> Option<MinimisedStart> {
        let bytes = self.store.read_start(&self.key)?;
        crate::kept::decode_start(&bytes)
            .inspect_err(|e| {
                let path = self.store.start_path(&self.key);
                (self.say)(self.job, &format!("warning: the start kept in {} does not read ({e}): it is made again", path.display()))
            })
            .ok()
    }

    fn keep_start(&self, start: &MinimisedStart) {
        // a start not kept is computed again by the next search of it: said, not fatal
        let kept = self.store.write_start(&self.key, &crate::kept::encode_start(start)).map_err(|e| e.to_string());
        if let Err(e) = kept {
            let path = self.store.start_path(&self.key);
            (self.say)(
                self.job,
                &format!("warning: the start could not be kept in {} ({e}): the other targets' searches make it again", path.display()),
            );
        }
    }

    fn checkpoint(&self) -> Option<(SystemState, SearchCheckpoint)> {
        self.checkpoint.take().inspect(|_| self.checkpoint_kept.set(true))
    }

    fn keep_checkpoint(&self, state: &SystemState, checkpoint: &SearchCheckpoint) {
        // as for the start: a checkpoint not written costs the FIRE iterations since the last one
        let kept = self.store.write_job(&self.job.entry(), &records::checkpoint(state, checkpoint, &[], &[]));
        self.checkpoint_kept.set(self.checkpoint_kept.get() || kept.is_ok());
        self.last_kept.set(Instant::now());
        let kept_words = if kept.is_ok() { ", kept as its checkpoint" } else { "; its checkpoint could not be written" };
        let target = checkpoint.search.target;
        let phi = state.configuration.volume_fraction();
        let line = match (&checkpoint.minimising, checkpoint.minimisation(phi)) {
            (Some(run), Some(what)) => format!(
                "pressure search for {target:e}: {what} at FIRE iteration {} ({} in all){kept_words}",
                run.report.iterations,
                checkpoint.iterations + run.report.iterations
            ),
            _ => format!(
                "pressure search for {target:e}: rescale {} minimised at phi {:.6} in {} FIRE iterations ({} in all){kept_words}",
                checkpoint.search.points.len(),
                phi,
                checkpoint.report.iterations,
                checkpoint.iterations,
            ),
        };
        (self.say)(self.job, &line);
    }

    fn minimisation_due(&self) -> bool {
        self.last_kept.get().elapsed().as_secs_f64() >= self.every
    }
}
