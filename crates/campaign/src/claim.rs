//! Claims: a runner takes a job by creating `jobs/<id>.claim` exclusively, holding its host, pid, the
//! time and the process's start time, and in a Slurm job that job's ids ([`SlurmTask`]: job, array job
//! and task, restart count, node). A claim is stale, and is taken over with a line in the log, when its
//! process is gone (same host, and no process with that pid and that start time: pids, and thread ids,
//! which share their numbers, are reused), when its Slurm job runs no more (another host's claim:
//! `squeue` no longer lists it running, or lists it requeued), or when it is older than
//! [`STALE_AFTER_SECONDS`].

use crate::slurm_task::{Liveness, SlurmTask};
pub use rodpack_store::host::{host_name, now, process_alive, process_start};
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A claim older than this is stale whatever its host (a crashed node never removes its claims).
pub const STALE_AFTER_SECONDS: u64 = 7 * 24 * 3600;

/// Whether job `id` of the store whose jobs are in `jobs_dir` is claimed from another host (whose processes
/// this host cannot see): what [`rodpack_store::Store::remove_leftover_temporaries`] asks.
pub fn claimed_elsewhere(jobs_dir: &Path) -> impl Fn(&str) -> bool + '_ {
    move |id| holder(jobs_dir, id).is_some_and(|h| h.host != host_name())
}

/// Who holds a claim.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Holder {
    pub host: String,
    pub pid: u32,
    pub since: u64,
    /// The holder's process start time (0 if unknown).
    pub start: u64,
    /// The Slurm task it ran in, if any.
    pub slurm: Option<SlurmTask>,
}

impl Holder {
    /// This process, as a claim records it.
    fn me() -> Holder {
        let pid = std::process::id();
        Holder { host: host_name(), pid, since: now(), start: process_start(pid).unwrap_or(0), slurm: SlurmTask::from_env() }
    }

    /// The claim file's line: `host pid since start [slurm_job=.. restarts=.. array_job=.. array_task=.. node=..]`.
    fn line(&self) -> String {
        let mut line = format!("{} {} {} {}", self.host, self.pid, self.since, self.start);
        if let Some(task) = &self.slurm {
            line += &format!(" {}", task.words());
        }
        line
    }

    fn parse(text: &str) -> Option<Holder> {
        let mut it = text.split_whitespace();
        let (host, pid, since) = (it.next()?.to_string(), it.next()?.parse().ok()?, it.next()?.parse().ok()?);
        let start = it.next().and_then(|s| s.parse().ok()).unwrap_or(0);
        Some(Holder { host, pid, since, start, slurm: SlurmTask::from_words(it) })
    }

    /// Dead process on this host (no process with its pid and start time); on another host, a Slurm job
    /// that runs no more; or too old.
    pub fn is_stale(&self) -> bool {
        // here the process table answers for sure, even while squeue says otherwise
        let gone = if self.host == host_name() {
            process_start(self.pid).is_none_or(|s| self.start != 0 && s != self.start)
        } else {
            self.slurm.as_ref().is_some_and(|task| task.liveness() == Liveness::Ended)
        };
        gone || now().saturating_sub(self.since) > STALE_AFTER_SECONDS
    }
}

impl fmt::Display for Holder {
    /// `host pid 123`, or `Slurm job 45 (array task 42_3) on node n1, pid 123`.
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match &self.slurm {
            Some(task) if task.node.as_deref() == Some(&self.host) => write!(f, "{task}, pid {}", self.pid),
            Some(task) => write!(f, "{task}, host {} pid {}", self.host, self.pid),
            None => write!(f, "{} pid {}", self.host, self.pid),
        }
    }
}

/// A held claim; dropping it releases the job.
pub struct Claim {
    path: PathBuf,
}

pub enum Attempt {
    Taken(Claim),
    /// Taken over from a stale holder.
    TakenOver(Claim, Holder),
    /// Another live runner holds it.
    Busy(Holder),
}

pub fn claim_path(jobs_dir: &Path, id: &str) -> PathBuf {
    jobs_dir.join(format!("{id}.claim"))
}

/// The holder of a job's claim, if any.
pub fn holder(jobs_dir: &Path, id: &str) -> Option<Holder> {
    Holder::parse(&std::fs::read_to_string(claim_path(jobs_dir, id)).ok()?)
}

pub fn try_claim(jobs_dir: &Path, id: &str) -> std::io::Result<Attempt> {
    let path = claim_path(jobs_dir, id);
    let create = || -> std::io::Result<bool> {
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
            Ok(mut f) => {
                writeln!(f, "{}", Holder::me().line())?;
                f.sync_all()?;
                Ok(true)
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
            Err(e) => Err(e),
        }
    };
    if create()? {
        return Ok(Attempt::Taken(Claim { path }));
    }
    let Some(h) = holder(jobs_dir, id) else {
        // unreadable (being written, or damaged): treat as busy this time
        return Ok(Attempt::Busy(Holder { host: "?".into(), pid: 0, since: now(), start: 0, slurm: None }));
    };
    if h.is_stale() {
        std::fs::remove_file(&path)?;
        if create()? {
            return Ok(Attempt::TakenOver(Claim { path }, h));
        }
        return Ok(Attempt::Busy(holder(jobs_dir, id).unwrap_or(h)));
    }
    Ok(Attempt::Busy(h))
}

/// Remove the claim of a finished job if its holder is gone (a runner killed after writing the job's
/// results and before releasing it); returns that holder.
pub fn remove_if_stale(jobs_dir: &Path, id: &str) -> Option<Holder> {
    let h = holder(jobs_dir, id).filter(Holder::is_stale)?;
    std::fs::remove_file(claim_path(jobs_dir, id)).ok()?;
    Some(h)
}

impl Drop for Claim {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_claim_is_live_only_for_its_own_process() {
        let me = std::process::id();
        let start = process_start(me).expect("this process has a start time");
        let live = Holder { host: host_name(), pid: me, since: now(), start, slurm: None };
        assert!(!live.is_stale());
        // the same pid with another start time is a reused number: the holder is gone
        assert!(Holder { start: start + 1, ..live.clone() }.is_stale());
        assert!(Holder { pid: 4_000_000_000, ..live.clone() }.is_stale());
        assert!(Holder { since: 0, host: "elsewhere".into(), ..live.clone() }.is_stale());
        // another host's claim without Slurm ids: only its age tells
        assert!(!Holder { host: "elsewhere".into(), pid: 4_000_000_000, ..live }.is_stale());
    }

    #[test]
    fn a_claim_line_keeps_the_slurm_task_and_reads_without_one() {
        let task = SlurmTask { job: 45, array_job: Some(42), array_task: Some(3), restarts: 1, node: Some("n1".into()) };
        let h = Holder { host: "n1".into(), pid: 77, since: 1000, start: 5, slurm: Some(task) };
        assert_eq!(Holder::parse(&h.line()), Some(h.clone()));
        assert_eq!(h.to_string(), "Slurm job 45 (array task 42_3, restart 1) on node n1, pid 77");
        let old = Holder::parse("n1 77 1000 5\n").unwrap();
        assert_eq!(old, Holder { slurm: None, ..h });
        assert_eq!(old.to_string(), "n1 pid 77");
    }
}
