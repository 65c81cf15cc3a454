//! The status of every job, as `rodpack campaign status` shows it: what its file says, the claim of a live
//! runner over a job not done, progress and an estimate of the time left from a running job's last
//! checkpoint, the warnings of a finished job, and the jobs whose files cannot be read.
//!
//! A job's [`Status`] is `pending` (no file), `running` (a live runner holds its claim), `interrupted` (stopped at a
//! checkpoint, nobody holds it: the next run resumes it), `done`, `failed` (with its diagnosis) or
//! `corrupt` (its file cannot be read: the note says which file and what to do; the other jobs go on).

use crate::claim::Holder;
use crate::error::JobError;
use crate::job_spec::JobSpec;
use crate::jobs::{expand, Job, JobKind, Value};
use crate::kept::Kept;
use crate::load::Campaign;
use crate::store::{Status, Store, StoreError};
use rodpack_engine::state::SystemState;
use rodpack_protocols::frictional_prepare::FrictionalPreparation;
use rodpack_protocols::oscillate::OscillateRun;
use rodpack_protocols::prepare::SearchCheckpoint;
use rodpack_protocols::quasistatic::QuasistaticRun;
use rodpack_protocols::ramp::RampRun;
use rodpack_protocols::record::Progress;
use rodpack_protocols::sampled::SampledRun;
use rodpack_protocols::stints::StintRun;
use rodpack_store::host::iso_time;
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::{SystemTime, UNIX_EPOCH};

/// How far a sampled run is, as its last checkpoint says (what a live runner reports after every sample is
/// [`crate::run::JobProgress`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckpointProgress {
    pub samples_done: usize,
    pub samples_total: usize,
    pub strain: f64,
    /// Done fraction: strain over the final strain for a ramp, samples over all samples otherwise.
    pub fraction: f64,
    /// When the last checkpoint was written (ISO 8601, UTC).
    pub checkpoint_at: String,
    /// Seconds left at the pace since the runner claimed it (`None` before a checkpoint shows progress).
    pub eta_seconds: Option<f64>,
}

/// One job's line of the status.
#[derive(Clone, Debug, Serialize)]
pub struct JobStatus {
    pub id: String,
    pub kind: String,
    pub state: Status,
    /// The job's parameters, typed (numbers as numbers), as `plan --json` and the index give them.
    pub parameters: BTreeMap<String, Value>,
    /// A shear job's packing (its id), and that packing's parameters.
    pub depends_on: Option<String>,
    pub packing_parameters: BTreeMap<String, Value>,
    /// The campaign's varying parameters of the job or its packing, as `name=value` text, in the order of
    /// the plan's columns: what the table shows.
    #[serde(skip)]
    pub columns: Vec<(String, String)>,
    /// The claim's holder and since when (ISO 8601), for a running job.
    pub holder: Option<String>,
    pub progress: Option<CheckpointProgress>,
    /// A done job's warnings (the bounds of a healthy run it crossed).
    pub warnings: Vec<String>,
    /// The diagnosis of a failed job (its first line), why a job is corrupt and what to do, or a stale claim.
    pub note: String,
}

fn epoch(t: SystemTime) -> u64 {
    t.duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0)
}

/// What a checkpoint tells of its job, read once: the run's progress, and a line for the note (where a
/// pressure search stands, or why this build does not read the checkpoint).
#[derive(Default)]
struct CheckpointSays {
    progress: Option<Progress>,
    note: Option<String>,
}

/// Decode `checkpoint` as `R` and let `tell` read it; one of another build's format says so in the
/// runner's words (a damaged one is the runner's to report).
fn read_checkpoint<R: Kept>(checkpoint: &[u8], tell: impl FnOnce(&SystemState, &R) -> CheckpointSays) -> CheckpointSays {
    match crate::records::resume::<R>(checkpoint) {
        Ok((state, run)) => tell(&state, &run),
        Err(e @ JobError::OtherBuild { .. }) => CheckpointSays { progress: None, note: Some(e.to_string()) },
        Err(_) => CheckpointSays::default(),
    }
}

fn checkpoint_says(job: &Job, checkpoint: &[u8]) -> CheckpointSays {
    let shown = |p: Progress| CheckpointSays { progress: Some(p), note: None };
    match job.kind() {
        JobKind::Ramp => read_checkpoint(checkpoint, |_, r: &RampRun| shown(r.progress())),
        JobKind::Oscillate => read_checkpoint(checkpoint, |_, r: &OscillateRun| shown(r.progress())),
        JobKind::Quasistatic => read_checkpoint(checkpoint, |_, r: &QuasistaticRun| shown(StintRun::progress(r))),
        // a frictional preparation's rescales have no total known ahead
        JobKind::Packing if job.spec.packing().is_some_and(|p| p.friction.is_some()) => {
            read_checkpoint(checkpoint, |_, _: &FrictionalPreparation| CheckpointSays::default())
        }
        JobKind::Packing => {
            read_checkpoint(checkpoint, |state, c: &SearchCheckpoint| CheckpointSays { progress: None, note: search_line(state, c) })
        }
    }
}

/// Progress of a running or interrupted job from its checkpoint's run (`p`); `since` is when its runner
/// claimed it.
fn progress(store: &Store, job: &Job, p: Progress, since: Option<u64>) -> Option<CheckpointProgress> {
    let fraction = match &job.spec {
        JobSpec::Ramp(r) if r.final_strain > 0.0 => p.strain / r.final_strain,
        _ => p.samples_done as f64 / p.samples_total.max(1) as f64,
    }
    .clamp(0.0, 1.0);
    let written = std::fs::metadata(store.job_path(&job.id)).and_then(|m| m.modified()).map(epoch).ok()?;
    let eta_seconds = since.filter(|&s| written > s && fraction > 0.0).map(|s| (written - s) as f64 * (1.0 - fraction) / fraction);
    Some(CheckpointProgress {
        samples_done: p.samples_done,
        samples_total: p.samples_total,
        strain: p.strain,
        fraction,
        checkpoint_at: iso_time(written),
        eta_seconds,
    })
}

/// Where a pressure search stands at its checkpoint (`state`, `c`), in words: the rescale it holds
/// (minimised, its pressure not yet measured) or the minimisation it was kept in the middle of, the packing
/// before it against the target where there is one, and the FIRE iterations so far (a search near jamming
/// is hours of them). `None`: a checkpoint of neither (none is kept so).
fn search_line(state: &SystemState, c: &SearchCheckpoint) -> Option<String> {
    let phi = state.configuration.volume_fraction();
    let before = c.search.points.last();
    let (what, at) = match (&c.minimising, c.minimisation(phi)) {
        (Some(run), Some(what)) => (format!("{what} at FIRE iteration {}", run.report.iterations), run.report.iterations),
        // kept after a minimisation: there is a point before it
        _ => {
            before?;
            (format!("rescale {} minimised at phi {phi:.6}", c.search.points.len()), 0)
        }
    };
    let before = before.map_or(String::new(), |b| format!(", the one before at phi {:.6} with pressure {:.3e}", b.phi, b.pressure));
    Some(format!("pressure search for {:e}: {what}{before}; {} FIRE iterations so far", c.search.target, c.iterations + at))
}

/// `claimed by host pid 123 since 2026-...Z`, with the Slurm job and array task of a runner in one.
fn holder_text(h: &Holder) -> String {
    format!("claimed by {h} since {}", iso_time(h.since))
}

/// One job's status; an unreadable file makes it `corrupt`, never an error.
pub fn job_status(store: &Store, job: &Job, packing: Option<&Job>, varying: &[String]) -> JobStatus {
    let (parameters, packing_parameters) = (job.parameters(), packing.map(Job::parameters).unwrap_or_default());
    let columns = varying
        .iter()
        .filter_map(|k| parameters.get(k).or(packing_parameters.get(k)).map(|v| (k.clone(), crate::jobs::column_text(v, k, false))))
        .collect::<Vec<_>>();
    let mut out = JobStatus {
        id: job.id.clone(),
        kind: job.kind().to_string(),
        state: Status::Pending,
        parameters,
        depends_on: job.depends_on.clone(),
        packing_parameters,
        columns,
        holder: None,
        progress: None,
        warnings: Vec::new(),
        note: String::new(),
    };
    // status and diagnosis only: the checkpoint (a whole engine state) is read for a running job alone
    let (status, diagnosis) = match store.read_status(&job.id) {
        Ok(r) => r,
        Err(e) => {
            out.state = Status::Corrupt;
            out.note = e.to_string();
            return out;
        }
    };
    let claim = crate::claim::holder(&store.jobs_dir(), &job.id).filter(|_| status != Status::Done);
    let live = claim.as_ref().filter(|h| !h.is_stale());
    out.state = match (status, live) {
        (Status::Running | Status::Pending, Some(_)) => Status::Running,
        (Status::Running, None) => Status::Interrupted,
        (stored, _) => stored,
    };
    if let Some(h) = live {
        out.holder = Some(holder_text(h));
    } else if let Some(h) = &claim {
        out.note = format!("stale claim of {h} (the next run takes it over)");
    }
    if matches!(out.state, Status::Running | Status::Interrupted) {
        if let Ok((_, Some(bytes))) = store.read(&job.id) {
            let says = checkpoint_says(job, &bytes);
            out.progress = says.progress.and_then(|p| progress(store, job, p, live.map(|h| h.since)));
            if let Some(line) = says.note {
                out.note = if out.note.is_empty() { line } else { format!("{}; {line}", out.note) };
            }
        }
    }
    match out.state {
        Status::Done => {
            out.warnings = store
                .read_job_data(&job.id)
                .map(|(_, _, d)| d.warnings.lines().map(str::to_string).filter(|l| !l.is_empty()).collect())
                .unwrap_or_default()
        }
        Status::Failed | Status::Skipped => out.note = diagnosis.lines().next().unwrap_or("").to_string(),
        _ => {}
    }
    out
}

/// Every job in plan order with its status. Only a store that cannot be opened is an error.
pub fn statuses(campaign: &Campaign) -> Result<Vec<JobStatus>, StoreError> {
    let store = Store::to_read(&campaign.store());
    let expansion = crate::jobs::expansion(&campaign.spec);
    let varying: Vec<String> = crate::plan::plan(&expansion, 1.0, &Default::default()).varying.into_keys().collect();
    let by_id: std::collections::HashMap<&str, &Job> = expansion.jobs.iter().map(|j| (j.id.as_str(), j)).collect();
    let packing_of = |j: &Job| j.depends_on.as_deref().and_then(|id| by_id.get(id).copied());
    Ok(expansion.jobs.iter().map(|j| job_status(&store, j, packing_of(j), &varying)).collect())
}

/// A job file of the store that the campaign file does not ask for: of an earlier version of the file (one
/// `mu` dropped) or of another campaign file run on the store. It stays, and the index lists it.
#[derive(Clone, Debug, Serialize)]
pub struct OtherJob {
    pub id: String,
    pub kind: String,
    pub state: Status,
    pub parameters: BTreeMap<String, Value>,
    pub depends_on: Option<String>,
    /// The campaign files that asked for it (their `spec_hash`es, oldest first); empty where no record says
    /// (a job file from before the store kept them).
    pub campaigns: Vec<String>,
}

/// The store's job files that `campaign` does not ask for, in id order (a file that cannot be read is left
/// out: a run of its own campaign sets it aside).
pub fn not_asked(campaign: &Campaign) -> Vec<OtherJob> {
    let store = Store::to_read(&campaign.store());
    let asked: std::collections::HashSet<String> = expand(&campaign.spec).into_iter().map(|j| j.id).collect();
    let records = store.campaigns();
    store
        .job_file_ids()
        .into_iter()
        .filter(|id| !asked.contains(id))
        .filter_map(|id| {
            let entry = store.read_entry(&id).ok()??;
            let (state, _) = store.read_status(&id).ok()?;
            let campaigns = records.iter().filter(|c| c.jobs.contains(&id)).map(|c| c.spec_hash.clone()).collect();
            Some(OtherJob { id, kind: entry.kind, state, parameters: entry.parameters, depends_on: entry.depends_on, campaigns })
        })
        .collect()
}

/// What a store shared with other campaign files holds beyond what `campaign` asks for, said before a run
/// writes to it: `None` when it holds nothing else.
pub fn sharing_note(campaign: &Campaign) -> Option<String> {
    let others = not_asked(campaign);
    if others.is_empty() {
        return None;
    }
    let done = others.iter().filter(|o| o.state == Status::Done).count();
    let mut from: Vec<&str> = others.iter().flat_map(|o| o.campaigns.iter().map(String::as_str)).collect();
    from.sort();
    from.dedup();
    let whose = if from.is_empty() { String::new() } else { format!(" (asked for by the campaign files {})", from.join(", ")) };
    Some(format!(
        "{}: the store holds {} job files ({done} done) that this campaign file (spec_hash {}) does not ask for{whose}; \
         they stay, untouched, and the index lists them with the campaign files that asked for each (its `campaigns` column; \
         `campaign status` names them)",
        campaign.store().display(),
        others.len(),
        crate::jobs::short_hash(&campaign.text),
    ))
}

/// Every job in plan order with its store status (`running` for an interrupted job too; `pending` for a
/// corrupt one, whose note says why) and its note.
pub fn status(campaign: &Campaign) -> Result<Vec<(Job, Status, String)>, StoreError> {
    let jobs = expand(&campaign.spec);
    Ok(jobs.into_iter().zip(statuses(campaign)?).map(|(j, s)| (j, s.state.stored(), s.holder.unwrap_or(s.note))).collect())
}

/// Each job's store status and its note (see [`status`]) by id, where the store exists; none otherwise
/// (nothing is created).
pub fn by_id_where_stored(campaign: &Campaign) -> Result<BTreeMap<String, (Status, String)>, StoreError> {
    if !campaign.store().join("jobs").exists() {
        return Ok(Default::default());
    }
    Ok(status(campaign)?.into_iter().map(|(j, s, why)| (j.id, (s, why))).collect())
}

/// The counts: `3 done, 1 running, 0 interrupted, 0 failed, 2 pending, 0 skipped`, then `, N corrupt` when
/// there are such jobs and `; K done with warnings` when there are.
pub fn summary(rows: &[JobStatus]) -> String {
    let count = |state: Status| rows.iter().filter(|r| r.state == state).count();
    let warned = rows.iter().filter(|r| r.state == Status::Done && !r.warnings.is_empty()).count();
    let mut line = format!("{} done", count(Status::Done));
    for state in [Status::Running, Status::Interrupted, Status::Failed, Status::Pending, Status::Skipped] {
        line.push_str(&format!(", {} {}", count(state), state.as_str()));
    }
    if count(Status::Corrupt) > 0 {
        line.push_str(&format!(", {} corrupt", count(Status::Corrupt)));
    }
    // last, so that the counts before it read the same with or without warnings
    if warned > 0 {
        line.push_str(&format!("; {warned} done with warnings"));
    }
    line
}
