//! Running a campaign: every job that is not done, packings first, shared out between workers, on the
//! chosen backend. For each job the scheduler here decides whether it runs (done already, waiting for its
//! packing, claimed by another runner), runs it ([`crate::execute`]), writes what it left and updates the
//! index. Ramps and oscillations checkpoint between samples (every `checkpoint_seconds` of wall time, and
//! on Ctrl-C) and resume from their last checkpoint. A job that fails is marked failed with its diagnosis
//! and the others go on. Every line about a job goes to the runner's log and to the job's log file.

use crate::claim::{try_claim, Attempt};
use crate::execute::{Executor, Outcome};
use crate::jobs::{Job, JobKind};
use crate::load::Campaign;
use crate::store::{IndexRow, IndexTable, Status, Store, StoreError};
use rodpack_engine::cpu::CpuOptions;
use rodpack_engine::select::BackendChoice;
use rodpack_protocols::record::Progress;
use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// What the runner reports while a job runs (after every sample, and once when it ends).
#[derive(Clone, Debug, PartialEq)]
pub struct JobProgress {
    pub id: String,
    pub kind: JobKind,
    pub samples_done: usize,
    pub samples_total: usize,
    pub strain: f64,
    pub steps_per_second: f64,
    pub finished: bool,
}

impl JobProgress {
    fn running(job: &Job, p: &Progress) -> Self {
        JobProgress {
            id: job.id.clone(),
            kind: job.kind,
            samples_done: p.samples_done,
            samples_total: p.samples_total,
            strain: p.strain,
            steps_per_second: p.steps_per_second,
            finished: false,
        }
    }

    fn finished(job: &Job) -> Self {
        JobProgress {
            id: job.id.clone(),
            kind: job.kind,
            samples_done: 0,
            samples_total: 0,
            strain: 0.0,
            steps_per_second: 0.0,
            finished: true,
        }
    }
}

pub type ProgressSink = Arc<dyn Fn(&JobProgress) + Send + Sync>;

#[derive(Clone)]
pub struct RunOptions {
    pub threads: usize,
    pub checkpoint_seconds: f64,
    /// Run only these job ids (empty: all).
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
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSummary {
    pub done: usize,
    pub skipped: usize,
    pub failed: usize,
    /// Jobs another live runner holds.
    pub busy: usize,
    pub interrupted: bool,
}

/// The shard (from 0) of every job: packings are dealt round-robin in plan order, and every shear job
/// goes with its packing.
pub fn shards(jobs: &[Job], n: usize) -> Vec<usize> {
    let mut of_packing = HashMap::new();
    for j in jobs.iter().filter(|j| j.kind == JobKind::Packing) {
        let k = of_packing.len() % n.max(1);
        of_packing.insert(j.id.clone(), k);
    }
    jobs.iter().map(|j| of_packing[j.depends_on.as_ref().unwrap_or(&j.id)]).collect()
}

/// Lines about a job: to the runner's log and appended to the job's own log file.
struct JobLog<'a> {
    runner: &'a (dyn Fn(&str) + Sync),
    store: &'a Store,
}

impl JobLog<'_> {
    fn say(&self, job: &Job, what: &str) {
        let line = format!("{} {}: {what}", job.kind, job.id);
        (self.runner)(&line);
        if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(self.store.log_path(&job.id)) {
            use std::io::Write;
            let _ = writeln!(f, "{line}");
        }
    }
}

/// One run over a campaign's jobs; its workers share it.
struct Runner<'a> {
    campaign: &'a Campaign,
    store: &'a Store,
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

    /// Mark a job failed with why, in its file, the log and the index.
    fn fail(&self, job: &Job, diagnosis: String) -> Result<(), StoreError> {
        self.store.write_job(job, &crate::records::failed(diagnosis.clone()))?;
        self.count(|s| s.failed += 1);
        self.log.say(job, &format!("failed: {diagnosis}"));
        self.index(job, IndexRow { status: Status::Failed, ..Default::default() })
    }

    fn report_finished(&self, job: &Job) {
        if let Some(sink) = self.progress {
            sink(&JobProgress::finished(job));
        }
    }

    /// A job's status; an unreadable file is moved to `jobs/corrupt/` (and the log says so), and the job is
    /// pending again, so one bad file stops no other job.
    fn status_of(&self, job: &Job, id: &str) -> Result<Status, StoreError> {
        match self.store.read_status(id) {
            Err(StoreError::Corrupt { path, message }) => {
                let to = self.store.set_aside(id, &message)?;
                self.log.say(job, &format!("{path} was unreadable ({message}): moved to {}, computing job {id} again", to.display()));
                Ok(Status::Pending)
            }
            other => other.map(|(s, _)| s),
        }
    }

    /// Run `job` if it is this runner's to run: not done, its packing done, and its claim taken.
    fn take_turn(&self, job: &Job) -> Result<(), StoreError> {
        if self.executor.stopping() || self.interrupted.load(Ordering::Relaxed) {
            self.count(|s| s.interrupted = true);
            return Ok(());
        }
        let jobs_dir = self.store.jobs_dir();
        if self.status_of(job, &job.id)? == Status::Done {
            if let Some(h) = crate::claim::remove_if_stale(&jobs_dir, &job.id) {
                self.log.say(job, &format!("done; removed the stale claim of {} pid {}", h.host, h.pid));
            }
            self.count(|s| s.skipped += 1);
            return Ok(());
        }
        // a shear job waits for its packing: another runner may still be preparing it
        if let Some(packing) = &job.depends_on {
            match self.status_of(job, packing)? {
                Status::Done => {}
                Status::Failed => return self.fail(job, format!("its packing {packing} failed")),
                other => {
                    self.log.say(job, &format!("waiting, its packing {packing} is {}", other.as_str()));
                    self.count(|s| s.busy += 1);
                    return Ok(());
                }
            }
        }
        let attempt = try_claim(&jobs_dir, &job.id).map_err(|source| StoreError::Io { path: jobs_dir.display().to_string(), source })?;
        let _claim = match attempt {
            Attempt::Taken(c) => c,
            Attempt::TakenOver(c, h) => {
                self.log.say(job, &format!("taking over the stale claim of {} pid {}", h.host, h.pid));
                c
            }
            Attempt::Busy(h) => {
                self.log.say(job, &format!("held by {} pid {}, left to it", h.host, h.pid));
                self.count(|s| s.busy += 1);
                return Ok(());
            }
        };
        // read again under the claim: another runner may have finished it meanwhile
        let (status, checkpoint) = self.store.read(&job.id)?;
        if status == Status::Done {
            self.count(|s| s.skipped += 1);
            return Ok(());
        }
        self.log.say(job, if checkpoint.is_some() { "starting from its checkpoint" } else { "starting" });
        match self.executor.execute(job, checkpoint.as_deref()) {
            Ok(Outcome::Done(rec)) => {
                self.store.write_job(job, &rec)?;
                self.count(|s| s.done += 1);
                for w in &rec.warnings {
                    self.log.say(job, &format!("warning: {w}"));
                }
                self.log.say(job, "done");
                self.report_finished(job);
                self.index(job, IndexRow { status: Status::Done, results: rec.results, warnings: rec.warnings.join("\n") })
            }
            Ok(Outcome::Stopped) => {
                self.count(|s| s.interrupted = true);
                self.interrupted.store(true, Ordering::Relaxed);
                self.log.say(job, "stopped after a checkpoint");
                self.report_finished(job);
                self.index(job, IndexRow { status: Status::Running, ..Default::default() })
            }
            Err(diagnosis) => {
                self.fail(job, diagnosis)?;
                self.report_finished(job);
                Ok(())
            }
        }
    }
}

/// Run every job that is not done. Returns what happened; store errors end the run.
pub fn run(campaign: &Campaign, opts: &RunOptions, log: &(dyn Fn(&str) + Sync)) -> Result<RunSummary, StoreError> {
    let store = Store::open(&campaign.store())?;
    let _ = std::fs::create_dir_all(store.root.join("logs"));
    let jobs = crate::jobs::expand(&campaign.spec);
    let workers = opts.workers.max(1);
    // the cores are shared out between the workers
    let threads = if opts.threads == 0 { std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) } else { opts.threads };
    let cpu = CpuOptions { threads: (threads / workers).max(1), unchecked_time_step: opts.unchecked_time_step, ..Default::default() };
    let samples_left = Mutex::new(opts.stop_after_samples);
    let progress = |job: &Job, p: &Progress| {
        if let Some(sink) = &opts.progress {
            sink(&JobProgress::running(job, p));
        }
    };
    let runner = Runner {
        campaign,
        store: &store,
        log: JobLog { runner: log, store: &store },
        executor: Executor {
            store: &store,
            cpu,
            // resolved once: `auto` probes the adapters
            backend: opts.backend.resolve(),
            checkpoint_seconds: opts.checkpoint_seconds,
            stop: opts.stop.as_deref(),
            samples_left: &samples_left,
            progress: &progress,
        },
        progress: opts.progress.as_ref(),
        index: Mutex::new(IndexTable::read(&store, &jobs)),
        summary: Mutex::new(RunSummary::default()),
        interrupted: AtomicBool::new(false),
    };
    let shard_of = shards(&jobs, opts.shard.map(|s| s.1).unwrap_or(1));
    // packings first, then the jobs that start from them; each phase shared by the workers
    for packings in [true, false] {
        let queue: Mutex<VecDeque<&Job>> = Mutex::new(
            jobs.iter()
                .zip(&shard_of)
                .filter(|(j, &k)| {
                    (j.kind == JobKind::Packing) == packings
                        && (opts.only.is_empty() || opts.only.contains(&j.id))
                        && opts.shard.is_none_or(|(mine, _)| mine == k)
                })
                .map(|(j, _)| j)
                .collect(),
        );
        let errors = Mutex::new(Vec::new());
        std::thread::scope(|scope| {
            for _ in 0..workers {
                scope.spawn(|| loop {
                    let Some(job) = queue.lock().unwrap().pop_front() else { break };
                    if let Err(e) = runner.take_turn(job) {
                        errors.lock().unwrap().push(e);
                        break;
                    }
                });
            }
        });
        if let Some(e) = errors.into_inner().unwrap().into_iter().next() {
            return Err(e);
        }
    }
    // once more from the job files: other runners on this store may have finished jobs meanwhile
    store.rewrite_index(&campaign.spec.name, &campaign.text, &jobs)?;
    Ok(runner.summary.into_inner().unwrap())
}
