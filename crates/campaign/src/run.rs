//! Running a campaign: every job that is not done, packings first (while one is being made, free workers
//! take the shear jobs of made ones: [`WorkQueue`]), shared out between workers, on the
//! chosen backend. For each job the scheduler here decides whether it runs (done already, waiting for its
//! packing, claimed by another runner), runs it ([`crate::execute`]), writes what it left and updates the
//! index. On the GPU, with `batch` above 1, the ramps and oscillations of one packing are taken in groups
//! ([`groups`]) and run as batches of systems; each job still ends, checkpoints and resumes on its own. Ramps and oscillations checkpoint between samples (every `checkpoint_seconds` of wall time, and
//! on Ctrl-C) and resume from their last checkpoint. A job that fails is marked failed with its diagnosis
//! and the others go on. Every line about a job goes to the runner's log and to the job's log file.

use crate::claim::{try_claim, Attempt, Claim};
pub use crate::execute::BatchSize;
use crate::execute::{Executor, JobError, Outcome, Ready};
use crate::jobs::{Job, JobKind};
use crate::load::Campaign;
use crate::store::{IndexRow, IndexTable, JobRecord, Status, Store, StoreError};
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::cpu::CpuOptions;
use rodpack_engine::fire::FireProgress;
use rodpack_engine::numerics::NumericsOptions;
use rodpack_engine::select::BackendChoice;
use rodpack_protocols::prepare::below_jamming;
use rodpack_protocols::record::Progress;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

/// What the runner reports while a job runs (after every sample, and once when it ends): the protocol's
/// own progress, with the job it is of. (What a checkpoint tells of a job no runner reports on is
/// [`crate::status::CheckpointProgress`].)
#[derive(Clone, Debug, PartialEq)]
pub struct JobProgress {
    pub id: String,
    pub kind: JobKind,
    /// Where the job stands: samples, strain and speed, or FIRE while a packing is relaxed (`samples_done`
    /// counts its iterations then); `None` once it has ended.
    pub now: Option<Progress>,
}

impl JobProgress {
    fn running(job: &Job, p: &Progress) -> Self {
        JobProgress { id: job.id.clone(), kind: job.kind(), now: Some(p.clone()) }
    }

    fn finished(job: &Job) -> Self {
        JobProgress { id: job.id.clone(), kind: job.kind(), now: None }
    }
}

pub type ProgressSink = Arc<dyn Fn(&JobProgress) + Send + Sync>;

#[derive(Clone)]
pub struct RunOptions {
    pub threads: usize,
    pub checkpoint_seconds: f64,
    /// Run only these job ids (empty: all), and the packings of their shear jobs.
    pub only: Vec<String>,
    /// Stop after this many samples of ramps in total (tests of resume; `None`: never).
    pub stop_after_samples: Option<usize>,
    /// `(k, n)`: run only the k-th (from 0) of n shards; a packing and its jobs share a shard.
    pub shard: Option<(usize, usize)>,
    /// Jobs run at the same time (the threads are shared out between them).
    pub workers: usize,
    /// Where progress goes (bars on a terminal, log lines elsewhere); `None`: nowhere.
    pub progress: Option<ProgressSink>,
    /// Set (by Ctrl-C) to stop: a running ramp writes a checkpoint at its next sample and the run ends.
    pub stop: Option<Arc<AtomicBool>>,
    /// The backend every job runs on (`Auto`: a hardware GPU with f64 where there is one).
    pub backend: BackendChoice,
    /// Debug switch: let fixed time steps above the stability limit through (to see such a run caught).
    pub unchecked_time_step: bool,
    /// Ramps and oscillations of one packing run as one batch of systems on the GPU, this many at most
    /// (`Fixed(1)`, the default: every job alone; the CPU runs every job alone whatever this says).
    pub batch: BatchSize,
    /// Start again the jobs whose checkpoint is of another build's format (`false`: leave them, failed
    /// in the summary, their files as they are: `crate::kept`).
    pub restart_unreadable: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            threads: 0,
            checkpoint_seconds: 120.0,
            only: Vec::new(),
            stop_after_samples: None,
            shard: None,
            workers: 1,
            progress: None,
            stop: None,
            backend: BackendChoice::Auto,
            unchecked_time_step: false,
            batch: BatchSize::default(),
            restart_unreadable: false,
        }
    }
}

/// What one run did, job by job (`campaign run --json` prints it; README, "Commands"). A job is in at most
/// one list; jobs of other shards, or not asked for with `--jobs`, are in none.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Jobs this run finished.
    pub done: Vec<String>,
    /// Jobs found done already.
    pub already_done: Vec<String>,
    /// Jobs that failed, each with its diagnosis (as its file and `campaign status` keep it).
    pub failed: Vec<JobNote>,
    /// Shear jobs not run: their packing is below jamming (marked `skipped`, with the reason).
    pub skipped: Vec<JobNote>,
    /// Jobs another live runner holds, or whose packing another runner is still making: left to it.
    pub busy: Vec<String>,
    /// A job stopped at a checkpoint (a signal, or `stop_after_samples`): the jobs not yet started were left.
    pub interrupted: bool,
}

/// A job and why it ended as it did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JobNote {
    pub id: String,
    pub reason: String,
}

/// The shard (from 0) of every job: packings are dealt round-robin in plan order, those that share a start
/// ([`Job::shared_start`]) together, so that the start is made once; every shear job goes with its packing.
pub fn shards(jobs: &[Job], n: usize) -> Vec<usize> {
    let mut of_start = HashMap::new();
    let mut of_packing = HashMap::new();
    for j in jobs.iter().filter(|j| j.kind() == JobKind::Packing) {
        let start = j.shared_start().unwrap_or_else(|| j.id.clone());
        let dealt = of_start.len();
        let k = *of_start.entry(start).or_insert(dealt % n.max(1));
        of_packing.insert(j.id.clone(), k);
    }
    jobs.iter().map(|j| of_packing[j.depends_on.as_ref().unwrap_or(&j.id)]).collect()
}

/// How much a line of the runner's log matters: a failed job is an error, a bound crossed a warning, the
/// rest information (`RUST_LOG=warn` then shows every failure and warning, and nothing else).
pub use tracing::Level;

/// Where the runner's lines go: each with its level.
pub type RunnerLog<'a> = &'a (dyn Fn(Level, &str) + Sync);

/// Lines about a job: to the runner's log and appended, time-stamped, to the job's own log file.
struct JobLog<'a> {
    runner: RunnerLog<'a>,
    store: &'a Store,
}

impl JobLog<'_> {
    fn say(&self, job: &Job, what: &str) {
        self.say_at(Level::INFO, job, what);
    }

    fn say_at(&self, level: Level, job: &Job, what: &str) {
        (self.runner)(level, &self.line(job, what));
        self.note(job, what);
    }

    /// A line in the job's log file only (progress, which the runner shows its own way), after the time
    /// it was written (ISO 8601, UTC).
    fn note(&self, job: &Job, what: &str) {
        if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(self.store.log_path(&job.id)) {
            use std::io::Write;
            let _ = writeln!(f, "{} {}", rodpack_store::host::iso_time(crate::claim::now()), self.line(job, what));
        }
    }

    fn line(&self, job: &Job, what: &str) -> String {
        format!("{} {}: {what}", job.kind(), job.id)
    }
}

/// `done`, and for a packing where FIRE ended and whether it carries load.
fn done_line(rec: &JobRecord) -> String {
    let r = |k: &str| rec.results.get(k).copied().unwrap_or(f64::NAN);
    if !rec.results.contains_key("fire_iterations") {
        return "done".into();
    }
    format!(
        "done: FIRE {} after {} iterations, residual {:.3e}, energy {:.6e}; pressure {:.3e}, {} rattlers, {}",
        if r("fire_converged") == 1.0 { "converged" } else { "stopped unconverged" },
        r("fire_iterations"),
        rec.indicators.get("fire_residual").copied().unwrap_or(f64::NAN),
        r("energy"),
        r("pressure"),
        r("rattlers"),
        if r("jammed") == 1.0 { "jammed" } else { "below jamming" }
    )
}

/// Seconds between the FIRE lines of a packing's log file (the first is always written).
pub const FIRE_LOG_SECONDS: f64 = 30.0;

/// A FIRE progress line: iteration, largest force and torque against the tolerance, energy.
pub fn fire_line(p: &FireProgress) -> String {
    format!(
        "FIRE iteration {}: largest force {:.3e}, torque/(l/2) {:.3e} (tolerance {:.1e}), energy {:.6e}",
        p.iteration, p.max_force, p.max_torque_over_half_length, p.force_tolerance, p.energy
    )
}

/// One run over a campaign's jobs; its workers share it.
struct Runner<'a> {
    campaign: &'a Campaign,
    store: &'a Store,
    /// The campaign's jobs by id (a shear job's packing).
    jobs: HashMap<&'a str, &'a Job>,
    log: JobLog<'a>,
    executor: Executor<'a>,
    progress: Option<&'a ProgressSink>,
    /// What `campaign.h5` says, updated as jobs end (one writer at a time).
    index: Mutex<IndexTable>,
    summary: Mutex<RunSummary>,
    /// A job stopped at a checkpoint: the jobs not yet started are left.
    interrupted: AtomicBool,
}

impl Runner<'_> {
    fn count(&self, f: impl FnOnce(&mut RunSummary)) {
        f(&mut self.summary.lock().unwrap());
    }

    /// Write job `job`'s new `row` into the index.
    fn index(&self, job: &Job, row: IndexRow) -> Result<(), StoreError> {
        let mut index = self.index.lock().unwrap();
        index.update(&job.id, row);
        self.store.write_index(&self.campaign.spec.name, &self.campaign.text, &index)
    }

    /// Write the record a job ended with, naming this runner (`crate::records::stamp_runner`).
    fn write_record(&self, job: &Job, record: &mut JobRecord) -> Result<(), StoreError> {
        crate::records::stamp_runner(record);
        self.store.write_job(&job.entry(), record)
    }

    /// Mark a job failed with why, in its file, the log and the index.
    fn fail(&self, job: &Job, diagnosis: String) -> Result<(), StoreError> {
        self.write_record(job, &mut crate::records::failed(diagnosis.clone()))?;
        self.count(|s| s.failed.push(JobNote { id: job.id.clone(), reason: diagnosis.clone() }));
        self.log.say_at(Level::ERROR, job, &format!("failed: {diagnosis}"));
        self.index(job, IndexRow { status: Status::Failed, ..Default::default() })
    }

    /// Mark a shear job skipped with why, unless it says so already.
    fn skip(&self, job: &Job, reason: String) -> Result<(), StoreError> {
        self.count(|s| s.skipped.push(JobNote { id: job.id.clone(), reason: reason.clone() }));
        self.report_finished(job);
        if self.store.read_status(&job.id)? == (Status::Skipped, reason.clone()) {
            return Ok(());
        }
        self.write_record(job, &mut crate::records::skipped(reason.clone()))?;
        self.log.say(job, &format!("skipped: {reason}"));
        self.index(job, IndexRow { status: Status::Skipped, ..Default::default() })
    }

    /// Why the shear jobs of finished packing `packing` do not run (`None`: they do): the jamming rule of
    /// `rodpack_protocols::prepare` applied to what its file holds (so a packing stored by an older
    /// version is judged by the same rule).
    fn below_jamming(&self, packing: &Job) -> Option<String> {
        let results = self.store.read_results(&packing.id);
        let (Some(&pressure), Some(&rattlers)) = (results.get("pressure"), results.get("rattlers")) else { return None };
        let spec = packing.spec.packing()?;
        below_jamming(pressure, ContactParameters::elastic().k_n, spec.fire_tolerance, rattlers as usize, spec.n)
    }

    fn report_finished(&self, job: &Job) {
        if let Some(sink) = self.progress {
            sink(&JobProgress::finished(job));
        }
    }

    /// A job's status; an unreadable file, or another job's (see `Store::read_status`), is moved to `jobs/corrupt/` (and the log says so), and the job is
    /// pending again, so one bad file stops no other job.
    fn status_of(&self, job: &Job, id: &str) -> Result<Status, StoreError> {
        match self.store.read_status(id) {
            Err(StoreError::Corrupt { path, message }) => {
                let to = self.store.set_aside(id, &message)?;
                self.log.say_at(
                    Level::WARN,
                    job,
                    &format!("{path} could not be used ({message}): moved to {}, computing job {id} again", to.display()),
                );
                Ok(Status::Pending)
            }
            other => other.map(|(s, _)| s),
        }
    }

    /// Run the jobs of `group` that are this runner's to run (see `admit`): a shear job of a batch, or any
    /// job alone.
    fn take_turn(&self, group: &[&Job]) -> Result<(), StoreError> {
        let mut claims = Vec::with_capacity(group.len());
        let mut ready = Vec::with_capacity(group.len());
        for job in group {
            if let Some((claim, r)) = self.admit(job)? {
                claims.push(claim);
                ready.push(r);
            }
        }
        // the claims are held until every job of the group has ended
        self.executor.execute(&ready, &|job, outcome| self.settle(job, outcome))
    }

    /// `job`, claimed, if it is this runner's to run: not done, its packing done, and its claim taken.
    fn admit<'j>(&self, job: &'j Job) -> Result<Option<(Claim, Ready<'j>)>, StoreError> {
        if self.executor.stopping() || self.interrupted.load(Ordering::Relaxed) {
            self.count(|s| s.interrupted = true);
            return Ok(None);
        }
        let jobs_dir = self.store.jobs_dir();
        if self.status_of(job, &job.id)? == Status::Done {
            if let Some(h) = crate::claim::remove_if_stale(&jobs_dir, &job.id) {
                self.log.say(job, &format!("done; removed the stale claim of {h}"));
            }
            self.count(|s| s.already_done.push(job.id.clone()));
            return Ok(None);
        }
        // a shear job waits for its packing: another runner may still be preparing it
        let packing_job = job.depends_on.as_deref().and_then(|id| self.jobs.get(id).copied());
        if let Some(packing) = &job.depends_on {
            match self.status_of(job, packing)? {
                Status::Done => {
                    if let Some(reason) = packing_job.and_then(|p| self.below_jamming(p)) {
                        return self.skip(job, reason).map(|()| None);
                    }
                }
                Status::Failed => return self.fail(job, format!("its packing {packing} failed")).map(|()| None),
                other => {
                    self.log.say(job, &format!("waiting, its packing {packing} is {}", other.as_str()));
                    self.count(|s| s.busy.push(job.id.clone()));
                    return Ok(None);
                }
            }
        }
        let attempt = try_claim(&jobs_dir, &job.id).map_err(|source| StoreError::Io { path: jobs_dir.display().to_string(), source })?;
        let claim = match attempt {
            Attempt::Taken(c) => c,
            Attempt::TakenOver(c, h) => {
                self.log.say(job, &format!("taking over the stale claim of {h}"));
                c
            }
            Attempt::Busy(h) => {
                self.log.say(job, &format!("held by {h}, left to it"));
                self.count(|s| s.busy.push(job.id.clone()));
                return Ok(None);
            }
        };
        // read again under the claim: another runner may have finished it meanwhile
        let (status, checkpoint) = self.store.read(&job.id)?;
        if status == Status::Done {
            self.count(|s| s.already_done.push(job.id.clone()));
            return Ok(None);
        }
        // the rule its packing's box was made by (the default for a shear job whose packing is not here)
        let box_rule = packing_job.unwrap_or(job).spec.packing().map(|p| p.box_rule).unwrap_or_default();
        self.log.say(job, if checkpoint.is_some() { "starting from its checkpoint" } else { "starting" });
        Ok(Some((claim, Ready { job, box_rule, checkpoint })))
    }

    /// What a job's end leaves: its record, the log's lines and its row of the index.
    fn settle(&self, job: &Job, outcome: Result<Outcome, JobError>) -> Result<(), StoreError> {
        match outcome {
            Ok(Outcome::Done(mut rec)) => {
                self.write_record(job, &mut rec)?;
                self.count(|s| s.done.push(job.id.clone()));
                for w in &rec.warnings {
                    self.log.say_at(Level::WARN, job, &format!("warning: {w}"));
                }
                self.log.say(job, &done_line(&rec));
                self.report_finished(job);
                self.index(job, IndexRow { status: Status::Done, results: rec.results, warnings: rec.warnings.join("\n") })
            }
            Ok(Outcome::Stopped { checkpoint_kept }) => {
                self.count(|s| s.interrupted = true);
                self.interrupted.store(true, Ordering::Relaxed);
                // a packing at a volume fraction keeps nothing (docs/model-notes.md, "Interrupts"), a pressure
                // search where its minimisation stood (on the CPU; on a device its last converged minimisation),
                // a frictional preparation its last stint
                let frictional = job.spec.packing().is_some_and(|p| p.friction.is_some());
                let line = match (job.kind(), checkpoint_kept) {
                    (crate::jobs::JobKind::Packing, true) if frictional => {
                        "stopped; the preparation goes on from its checkpoint on the next run"
                    }
                    (crate::jobs::JobKind::Packing, true) => "stopped; the pressure search goes on from its checkpoint on the next run",
                    (crate::jobs::JobKind::Packing, false) => "stopped; the packing starts over on the next run",
                    (_, true) => "stopped after a checkpoint",
                    (_, false) => "stopped before its first checkpoint; the job starts over on the next run",
                };
                self.log.say(job, line);
                self.report_finished(job);
                self.index(job, IndexRow { status: Status::Running, ..Default::default() })
            }
            Err(error) => {
                let diagnosis = error.to_string();
                if error.is_left() {
                    // counted as failed (the run's exit says so) but its file, checkpoint and all, is kept
                    self.count(|s| s.failed.push(JobNote { id: job.id.clone(), reason: diagnosis.clone() }));
                    self.log.say_at(Level::ERROR, job, &format!("left as it is: {diagnosis}"));
                } else {
                    // the job's diagnosis, as its file and the index keep it
                    self.fail(job, diagnosis)?;
                }
                self.report_finished(job);
                Ok(())
            }
        }
    }
}

/// The groups of jobs the workers take in turn: with `batch` above 1 on the GPU, the ramps and
/// oscillations of one packing in groups of up to `batch` (all of them for `auto`: the executor sizes
/// the batches by the device), in plan order; every other job alone. The CPU runs every job alone.
pub fn groups<'j>(jobs: &[&'j Job], batch: BatchSize, backend: BackendChoice) -> Vec<Vec<&'j Job>> {
    let batched = |j: &Job| matches!(j.kind(), JobKind::Ramp | JobKind::Oscillate) && j.depends_on.is_some();
    let limit = if backend == BackendChoice::Gpu { batch.limit() } else { 1 };
    let mut out: Vec<Vec<&Job>> = Vec::new();
    // the open group of each packing, by index into `out`
    let mut open: HashMap<&str, usize> = HashMap::new();
    for &j in jobs {
        if limit == 1 || !batched(j) {
            out.push(vec![j]);
            continue;
        }
        let packing = j.depends_on.as_deref().unwrap_or_default();
        match open.get(packing) {
            Some(&g) if out[g].len() < limit => out[g].push(j),
            _ => {
                open.insert(packing, out.len());
                out.push(vec![j]);
            }
        }
    }
    out
}

/// The groups the workers take: packings first, and a group of shear jobs only once none of its packings
/// is still queued or running in this run (a packing made elsewhere, or already done, does not hold it).
/// While a packing is being made, a free worker takes the shear jobs of made packings before another
/// packing: one worker (at least) keeps the packings going, and the others turn finished packings into
/// results, instead of every worker spending a day on packings near jamming before the first curve. A
/// lone worker is never on a packing when it chooses, so it takes packings first, as before.
/// A packing whose start ([`Job::shared_start`]) another running packing is making, and which is not
/// kept yet, waits behind the packings of other starts, so that it finds the start kept instead of making
/// it again beside the other. The first store error ends the run: the workers stop taking groups.
struct WorkQueue<'j> {
    state: Mutex<QueueState<'j>>,
    changed: Condvar,
    /// Whether a start is kept (in the store: [`Store::start_path`]); a kept start is being made by no one.
    start_kept: &'j (dyn Fn(&str) -> bool + Sync),
}

struct QueueState<'j> {
    groups: Vec<Vec<&'j Job>>,
    /// Packings of this run not yet ended.
    unmade: HashSet<&'j str>,
    /// The shared start of each packing with one, by job id.
    starts: HashMap<&'j str, String>,
    /// The shared starts of the packings running now.
    starting: HashSet<String>,
    /// Packings taken and not ended.
    packings_running: usize,
    error: Option<StoreError>,
}

impl<'j> WorkQueue<'j> {
    fn new(packings: Vec<Vec<&'j Job>>, shear: Vec<Vec<&'j Job>>, start_kept: &'j (dyn Fn(&str) -> bool + Sync)) -> Self {
        let unmade = packings.iter().flatten().map(|j| j.id.as_str()).collect();
        let starts = packings.iter().flatten().filter_map(|j| Some((j.id.as_str(), j.shared_start()?))).collect();
        let groups = packings.into_iter().chain(shear).collect();
        let state = QueueState { groups, unmade, starts, starting: HashSet::new(), packings_running: 0, error: None };
        WorkQueue { state: Mutex::new(state), changed: Condvar::new(), start_kept }
    }

    /// The next group whose packings are made, waiting while only held ones are left (`None`: nothing left,
    /// or the run ended on an error).
    fn next(&self) -> Option<Vec<&'j Job>> {
        let mut s = self.state.lock().unwrap();
        loop {
            if s.error.is_some() || s.groups.is_empty() {
                return None;
            }
            let held = |j: &&Job| j.depends_on.as_deref().is_some_and(|p| s.unmade.contains(p));
            let being_started = |j: &&Job| s.starts.get(j.id.as_str()).is_some_and(|k| s.starting.contains(k) && !(self.start_kept)(k));
            let ready = |g: &&Vec<&Job>| !g.iter().any(held);
            let is_packing = |j: &&Job| j.kind() == JobKind::Packing;
            // a packing is being made: the shear jobs of made ones before the next packing
            let shear = (s.packings_running > 0).then(|| s.groups.iter().position(|g| ready(&g) && !g.iter().any(is_packing))).flatten();
            let first = s.groups.iter().position(|g| ready(&g) && !g.iter().any(being_started));
            if let Some(k) = shear.or(first).or_else(|| s.groups.iter().position(|g| ready(&g))) {
                let group = s.groups.remove(k);
                let keys: Vec<String> = group.iter().filter_map(|j| s.starts.get(j.id.as_str()).cloned()).collect();
                s.starting.extend(keys);
                s.packings_running += group.iter().filter(|j| j.kind() == JobKind::Packing).count();
                return Some(group);
            }
            s = self.changed.wait(s).unwrap();
        }
    }

    /// A group has ended (with the store error that ends the run, if any): its packings are no longer awaited.
    fn finished(&self, group: &[&'j Job], error: Option<StoreError>) {
        let mut s = self.state.lock().unwrap();
        s.packings_running -= group.iter().filter(|j| j.kind() == JobKind::Packing).count();
        for j in group {
            s.unmade.remove(j.id.as_str());
            if let Some(k) = s.starts.get(j.id.as_str()).cloned() {
                s.starting.remove(&k);
            }
        }
        if s.error.is_none() {
            s.error = error;
        }
        self.changed.notify_all();
    }

    fn into_error(self) -> Option<StoreError> {
        self.state.into_inner().unwrap().error
    }
}

/// The ids `only` names and the packings their shear jobs start from: a packing is part of its jobs, so
/// one not done runs first (one done counts as already done).
fn with_their_packings<'j>(only: &'j [String], jobs: &'j [Job]) -> HashSet<&'j str> {
    let packing_of: HashMap<&str, &str> = jobs.iter().filter_map(|j| Some((j.id.as_str(), j.depends_on.as_deref()?))).collect();
    only.iter().flat_map(|id| std::iter::once(id.as_str()).chain(packing_of.get(id.as_str()).copied())).collect()
}

/// Run every job that is not done (of `opts.only` where given, with their packings). Returns what happened; store errors end the run.
pub fn run(campaign: &Campaign, opts: &RunOptions, log: RunnerLog) -> Result<RunSummary, StoreError> {
    let store = Store::open(&campaign.store())?;
    let _ = std::fs::create_dir_all(store.root.join("logs"));
    for path in store.remove_leftover_temporaries(&crate::claim::claimed_elsewhere(&store.jobs_dir())) {
        log(Level::INFO, &format!("removed {}, a generation an earlier run left unfinished", path.display()));
    }
    let jobs = crate::jobs::expand(&campaign.spec);
    // said before anything is written: what else the store holds, which stays
    // (a warning the first time this file runs on the store, a note after that)
    if let Some(note) = crate::status::sharing_note(campaign) {
        let first = !store.campaigns().iter().any(|c| c.spec_hash == crate::jobs::short_hash(&campaign.text));
        log(if first { Level::WARN } else { Level::INFO }, &note);
    }
    store.record_campaign(&campaign.spec.name, &campaign.text, &jobs.iter().map(|j| j.id.clone()).collect::<Vec<_>>())?;
    let workers = opts.workers.max(1);
    // the cores are shared out between the workers
    let threads = if opts.threads == 0 { std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) } else { opts.threads };
    let cpu = CpuOptions {
        threads: (threads / workers).max(1),
        numerics: NumericsOptions { unchecked_time_step: opts.unchecked_time_step, ..Default::default() },
        ..Default::default()
    };
    let samples_left = Mutex::new(opts.stop_after_samples);
    let job_log = JobLog { runner: log, store: &store };
    // FIRE lines in a packing's log: the first, then one every FIRE_LOG_SECONDS (the end is in the `done` line)
    let fire_logged: Mutex<HashMap<String, Instant>> = Mutex::new(HashMap::new());
    let progress = |job: &Job, p: &Progress| {
        if let Some(sink) = &opts.progress {
            sink(&JobProgress::running(job, p));
        }
        if let Some(m) = &p.minimisation {
            let mut last = fire_logged.lock().unwrap();
            if last.get(&job.id).is_none_or(|t| t.elapsed().as_secs_f64() >= FIRE_LOG_SECONDS) {
                last.insert(job.id.clone(), Instant::now());
                job_log.note(job, &fire_line(m));
            }
        }
    };
    let runner = Runner {
        campaign,
        store: &store,
        jobs: jobs.iter().map(|j| (j.id.as_str(), j)).collect(),
        log: JobLog { runner: log, store: &store },
        executor: Executor {
            store: &store,
            cpu,
            // resolved once: `auto` probes the adapters
            backend: opts.backend.resolve(),
            checkpoint_seconds: opts.checkpoint_seconds,
            stop: opts.stop.as_deref(),
            samples_left: &samples_left,
            batch: opts.batch,
            say: &|job, what| job_log.say(job, what),
            progress: &progress,
            restart_unreadable: opts.restart_unreadable,
        },
        progress: opts.progress.as_ref(),
        index: Mutex::new(IndexTable::read(&store, &jobs.iter().map(Job::entry).collect::<Vec<_>>())),
        summary: Mutex::new(RunSummary::default()),
        interrupted: AtomicBool::new(false),
    };
    let shard_of = shards(&jobs, opts.shard.map(|s| s.1).unwrap_or(1));
    if opts.batch.limit() > 1 && runner.executor.backend != BackendChoice::Gpu {
        log(Level::INFO, "--batch: the CPU backend runs every job alone (a batch of systems is a GPU dispatch)");
    }
    // one queue, packings first: a worker takes the first group none of whose packings is still to be made
    // in this run, and while a packing is being made the shear jobs of made ones before another packing
    // (`WorkQueue`), so finished packings give results while the others are relaxed
    let wanted = with_their_packings(&opts.only, &jobs);
    let mine: Vec<&Job> = jobs
        .iter()
        .zip(&shard_of)
        .filter(|(j, &k)| (wanted.is_empty() || wanted.contains(j.id.as_str())) && opts.shard.is_none_or(|(mine, _)| mine == k))
        .map(|(j, _)| j)
        .collect();
    let (packings, shear): (Vec<&Job>, Vec<&Job>) = mine.into_iter().partition(|j| j.kind() == JobKind::Packing);
    let start_kept = |key: &str| store.start_path(key).exists();
    let queue = WorkQueue::new(
        groups(&packings, opts.batch, runner.executor.backend),
        groups(&shear, opts.batch, runner.executor.backend),
        &start_kept,
    );
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                while let Some(group) = queue.next() {
                    let turn = runner.take_turn(&group);
                    queue.finished(&group, turn.err());
                }
            });
        }
    });
    if let Some(e) = queue.into_error() {
        return Err(e);
    }
    // once more from the job files: other runners on this store may have finished jobs meanwhile
    store.rewrite_index(&campaign.spec.name, &campaign.text, &jobs.iter().map(Job::entry).collect::<Vec<_>>())?;
    Ok(runner.summary.into_inner().unwrap())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A job of `kind` with the id `id` (the queue reads only ids, kinds and packings).
    fn job(id: &str, kind: JobKind, packing: Option<&str>) -> Job {
        use crate::job_spec::*;
        let packing_job = PackingJob {
            n: 2,
            alpha: 1.0,
            phi: 0.5,
            origin: PackingOrigin::Seeded { seed: 1, start: Default::default() },
            fire_tolerance: 1e-10,
            box_rule: Default::default(),
            precision: Default::default(),
            pressure: None,
            friction: None,
        };
        let spec = match kind {
            JobKind::Packing => JobSpec::Packing(packing_job),
            _ => JobSpec::Quasistatic(QuasistaticJob {
                packing: packing.unwrap_or_default().into(),
                precision: Default::default(),
                law: None,
                strain_step: 1e-3,
                final_strain: 1e-2,
                fire_tolerance: 1e-10,
                first_strain: None,
                strain_steps_per_decade: None,
                cycles: None,
                relative_tolerance: None,
            }),
        };
        Job { id: id.into(), ..Job::new(spec) }
    }

    fn ids(group: &[&Job]) -> Vec<String> {
        group.iter().map(|j| j.id.clone()).collect()
    }

    /// The shear jobs of a made packing are taken while another packing is still being made; those of the
    /// unmade one wait for it; a packing made before this run holds nothing.
    #[test]
    fn shear_jobs_wait_only_for_their_own_packing() {
        let (p1, p2) = (job("p1", JobKind::Packing, None), job("p2", JobKind::Packing, None));
        let (s2, s1, s0) =
            (job("s2", JobKind::Ramp, Some("p2")), job("s1", JobKind::Ramp, Some("p1")), job("s0", JobKind::Ramp, Some("made")));
        let queue = WorkQueue::new(vec![vec![&p1], vec![&p2]], vec![vec![&s2], vec![&s1], vec![&s0]], &|_| false);
        assert_eq!(ids(&queue.next().unwrap()), ["p1"]);
        // p1 is being made: the job on the packing made before goes before p2
        assert_eq!(ids(&queue.next().unwrap()), ["s0"]);
        // nothing else is free: the next packing
        assert_eq!(ids(&queue.next().unwrap()), ["p2"]);
        std::thread::scope(|scope| {
            let waiting = scope.spawn(|| queue.next().map(|g| ids(&g)));
            std::thread::sleep(std::time::Duration::from_millis(50));
            assert!(!waiting.is_finished(), "s1 and s2 must wait while p1 and p2 are being made");
            queue.finished(&[&p1], None);
            assert_eq!(waiting.join().unwrap().unwrap(), ["s1"], "p1 is made, p2 is not");
        });
        queue.finished(&[&p2], None);
        assert_eq!(ids(&queue.next().unwrap()), ["s2"]);
        assert!(queue.next().is_none());
    }

    /// Free workers turn made packings into results while one packing is being made, and go back to the
    /// packings once no packing is: a lone worker (nothing running when it chooses) takes packings first.
    #[test]
    fn a_free_worker_takes_the_jobs_of_made_packings_before_another_packing() {
        let (p1, p2, p3) = (job("p1", JobKind::Packing, None), job("p2", JobKind::Packing, None), job("p3", JobKind::Packing, None));
        let (a, b) = (job("a", JobKind::Quasistatic, Some("p1")), job("b", JobKind::Quasistatic, Some("p1")));
        let queue = WorkQueue::new(vec![vec![&p1], vec![&p2], vec![&p3]], vec![vec![&a], vec![&b]], &|_| false);
        // one worker alone: nothing is running when it chooses, so packing after packing
        let first = queue.next().unwrap();
        queue.finished(&first, None);
        assert_eq!(ids(&first), ["p1"]);
        let second = queue.next().unwrap();
        assert_eq!(ids(&second), ["p2"], "no packing is being made: the packings first");
        // a second worker, while p2 is being made: p1's jobs before p3
        assert_eq!(ids(&queue.next().unwrap()), ["a"]);
        assert_eq!(ids(&queue.next().unwrap()), ["b"]);
        assert_eq!(ids(&queue.next().unwrap()), ["p3"], "no shear job left: the next packing");
        queue.finished(&second, None);
        assert!(queue.next().is_none());
    }

    /// A packing of seed `seed` at a target pressure: its shared start is its seed's.
    fn target(id: &str, seed: u64, pressure: f64) -> Job {
        use crate::job_spec::*;
        let mut j = job(id, JobKind::Packing, None);
        if let JobSpec::Packing(p) = &mut j.spec {
            p.origin = PackingOrigin::Seeded { seed, start: Default::default() };
            p.pressure = Some(PackingPressure { pressure, relative_tolerance: 0.05 });
        }
        j
    }

    /// A packing whose start another running packing is making goes after the packings of other starts
    /// (it would make the start again beside the other), and is taken when nothing else is left; once the
    /// packing making it has ended, its start is free.
    #[test]
    fn a_packing_whose_start_is_being_made_goes_after_those_of_other_starts() {
        let (a1, a2, a3, b1) = (target("a1", 1, 1e-5), target("a2", 1, 1e-4), target("a3", 1, 1e-3), target("b1", 2, 1e-5));
        assert!(a1.shared_start().is_some() && a1.shared_start() == a3.shared_start() && a1.shared_start() != b1.shared_start());
        let queue = WorkQueue::new(vec![vec![&a1], vec![&a2], vec![&a3], vec![&b1]], vec![], &|_| false);
        assert_eq!(ids(&queue.next().unwrap()), ["a1"]);
        assert_eq!(ids(&queue.next().unwrap()), ["b1"], "a2's start is being made by a1");
        queue.finished(&[&a1], None);
        assert_eq!(ids(&queue.next().unwrap()), ["a2"], "a1 has ended: its start is kept");
        assert_eq!(ids(&queue.next().unwrap()), ["a3"], "only packings of a2's start are left");
        assert!(queue.next().is_none());
    }

    /// Once the start is kept (a1 has made it and goes on with its rescales), the packings of that start
    /// are taken in plan order again: they read the start instead of making it.
    #[test]
    fn a_kept_start_is_being_made_by_no_one() {
        let (a1, a2, b1) = (target("a1", 1, 1e-5), target("a2", 1, 1e-4), target("b1", 2, 1e-5));
        let kept = std::sync::atomic::AtomicBool::new(false);
        let start_kept = |_: &str| kept.load(std::sync::atomic::Ordering::Relaxed);
        let queue = WorkQueue::new(vec![vec![&a1], vec![&a2], vec![&b1]], vec![], &start_kept);
        assert_eq!(ids(&queue.next().unwrap()), ["a1"]);
        kept.store(true, std::sync::atomic::Ordering::Relaxed);
        assert_eq!(ids(&queue.next().unwrap()), ["a2"], "a1's start is kept: a2 reads it");
        assert_eq!(ids(&queue.next().unwrap()), ["b1"]);
    }

    /// A store error ends the run: the workers take nothing more, and the run returns the first error.
    #[test]
    fn a_store_error_stops_the_queue() {
        let (p1, s1) = (job("p1", JobKind::Packing, None), job("s1", JobKind::Ramp, Some("p1")));
        let queue = WorkQueue::new(vec![vec![&p1]], vec![vec![&s1]], &|_| false);
        let p = queue.next().unwrap();
        queue.finished(&p, Some(StoreError::Io { path: "jobs".into(), source: std::io::Error::other("disk") }));
        assert!(queue.next().is_none());
        assert!(queue.into_error().is_some());
    }
}
