//! `rodpack campaign slurm` from start to end: the resources checked against what the cluster's
//! partition can give (where `sinfo` answers) and against the plan's estimates, the script written, asked
//! of the controller (`sbatch --test-only`), and submitted (all tasks, or only the shards with work left).
//! What happened comes back as a value ([`Array`]); the binary prints it.

use super::{partition, shards_to_submit, submit, test_only, too_long_for, write, Resources, TimeLimit, Written};
use crate::execute::BatchSize;
use crate::load::Campaign;
use crate::store::StoreError;
use std::path::PathBuf;

/// What `campaign slurm` is asked for.
#[derive(Clone, Debug, PartialEq)]
pub struct ArrayRequest {
    /// Array tasks (default: one per packing, and never more than packings).
    pub tasks: Option<usize>,
    pub resources: Resources,
    /// Wall seconds between the checkpoints of a ramp, an oscillation or a quasistatic run (the tasks' `--checkpoint-seconds`).
    pub checkpoint_seconds: f64,
    /// The tasks' `campaign run --batch`.
    pub batch: BatchSize,
    /// The `rodpack` executable the tasks run.
    pub exe: PathBuf,
    pub submit: Submit,
}

/// Whether the script is submitted once written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Submit {
    /// Written only.
    No,
    /// Every task.
    All,
    /// Only the tasks whose shards have jobs not done and no live runner (after a time limit, a cancel, a
    /// failure).
    Missing,
}

/// What [`make`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    /// The partition the resources were checked against; `None`: `sinfo` gave no answer here, and nothing
    /// was checked against the cluster (nor asked of its controller).
    pub partition: Option<String>,
    pub written: Written,
    pub submitted: Submitted,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Submitted {
    /// Not asked for.
    No,
    /// Submitted as Slurm job `job`: every task, or only the tasks `only`.
    Job { job: u64, only: Option<Vec<usize>> },
    /// A resubmission found every job done or held by a live runner: nothing was submitted.
    NothingMissing,
}

/// Why `campaign slurm` refused, before anything was submitted.
#[derive(Debug, thiserror::Error)]
pub enum ArrayError {
    #[error("--cpus-per-task 0: a task needs at least one CPU")]
    NoCpus,
    #[error("--checkpoint-seconds {0}: give the seconds between checkpoints, 0 or more")]
    CheckpointSeconds(f64),
    /// What the partition cannot give, or what `sbatch` refused (its words).
    #[error("{0}")]
    Cluster(String),
    /// A task could not finish job `job` within its limit: it would start it over each time.
    #[error(
        "--time {time}: shorter than the estimate of job {job} ({seconds} s on this machine's CPU, `rodpack campaign plan {file}`); \
         a task that cannot finish a packing or a quasistatic run within its limit starts it over each time. Ask for \
         --time {enough} or more"
    )]
    TooShort { time: TimeLimit, job: String, seconds: f64, file: String, enough: TimeLimit },
    /// The machine's speed, which the estimates need.
    #[error("{0}")]
    Calibration(String),
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// Check, write and (as asked) submit the array script of `campaign`.
pub fn make(campaign: &Campaign, request: &ArrayRequest) -> Result<Array, ArrayError> {
    let resources = &request.resources;
    if resources.cpus_per_task == 0 {
        return Err(ArrayError::NoCpus);
    }
    if request.checkpoint_seconds.is_nan() || request.checkpoint_seconds < 0.0 {
        return Err(ArrayError::CheckpointSeconds(request.checkpoint_seconds));
    }
    // what the cluster cannot give is refused now, not left pending for ever
    let partitions = partition::query();
    let partition = match &partitions {
        Some(partitions) => Some(partition::check(partitions, resources).map_err(ArrayError::Cluster)?.name.clone()),
        None => None,
    };
    refuse_what_a_task_cannot_finish(campaign, resources.time)?;
    let written = write(campaign, request.tasks, resources, request.checkpoint_seconds, request.batch, &request.exe)?;
    if partitions.is_some() {
        if let Err(why) = test_only(&written.script) {
            let _ = std::fs::remove_file(&written.script);
            return Err(ArrayError::Cluster(why));
        }
    }
    let only = match request.submit {
        Submit::No => return Ok(Array { partition, written, submitted: Submitted::No }),
        Submit::All => None,
        Submit::Missing => match shards_to_submit(campaign, written.tasks)? {
            shards if shards.is_empty() => return Ok(Array { partition, written, submitted: Submitted::NothingMissing }),
            shards => Some(shards),
        },
    };
    let job = submit(&written.script, only.as_deref()).map_err(ArrayError::Cluster)?;
    Ok(Array { partition, written, submitted: Submitted::Job { job, only } })
}

/// A limit shorter than the plan's estimate of a job not done (at this machine's calibration) is refused.
fn refuse_what_a_task_cannot_finish(campaign: &Campaign, time: TimeLimit) -> Result<(), ArrayError> {
    let statuses = crate::status::by_id_where_stored(campaign)?;
    let expansion = crate::jobs::expansion(&campaign.spec);
    let rate = crate::calibration::calibration().map_err(ArrayError::Calibration)?.particle_steps_per_second;
    let plan = crate::plan::plan(&expansion, rate, &statuses);
    match too_long_for(time, &plan) {
        Some(job) => Err(ArrayError::TooShort {
            time,
            job: job.id.clone(),
            seconds: job.estimated_seconds.round(),
            file: campaign.path.display().to_string(),
            enough: TimeLimit::Minutes((job.estimated_seconds / 60.0).ceil() as u64),
        }),
        None => Ok(()),
    }
}
