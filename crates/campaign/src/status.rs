//! The status of every job: what its file says, and the claim of a live runner over a job not done.

use crate::jobs::{expand, Job};
use crate::load::Campaign;
use crate::store::{Status, Store, StoreError};

/// Every job in plan order with its status and a note: the diagnosis of a failed job, who holds its claim
/// (with the Slurm job and array task of a runner in one), or that a job interrupted at a checkpoint has no
/// runner. A claim counts only while its holder lives, and never over a finished job: a runner killed
/// between writing a job's results and removing its claim leaves the claim behind.
pub fn status(campaign: &Campaign) -> Result<Vec<(Job, Status, String)>, StoreError> {
    let store = Store::open(&campaign.store())?;
    expand(&campaign.spec)
        .into_iter()
        .map(|j| {
            let (s, diagnosis) = store.read_status(&j.id)?;
            if let Some(h) = crate::claim::holder(&store.jobs_dir(), &j.id).filter(|_| s != Status::Done) {
                if !h.is_stale() {
                    return Ok((j, Status::Running, format!("claimed by {h} since {}", h.since)));
                }
                return Ok((j, s, format!("stale claim of {h} (the next run takes it over)")));
            }
            if s == Status::Running {
                return Ok((j, s, "interrupted at a checkpoint, no runner (the next run goes on from it)".into()));
            }
            Ok((j, s, diagnosis))
        })
        .collect()
}
