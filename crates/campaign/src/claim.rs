//! Claims: a runner takes a job by creating `jobs/<id>.claim` exclusively, holding its host, pid, the
//! time and the process's start time. A claim whose process is gone (same host, and no process with that
//! pid and that start time: pids, and thread ids, which share their numbers, are reused) or that is older
//! than [`STALE_AFTER_SECONDS`] is stale: it is taken over, and the log says so.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// A claim older than this is stale whatever its host (a crashed node never removes its claims).
pub const STALE_AFTER_SECONDS: u64 = 7 * 24 * 3600;

pub fn host_name() -> String {
    std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown-host".into())
}

fn now() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0)
}

/// Start time of a process (clock ticks since boot, field 22 of `/proc/<pid>/stat`), `None` if there is
/// no such process.
fn process_start(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // the command name is in parentheses and may hold spaces: count fields after the last ')'
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(19)?.parse().ok()
}

/// Who holds a claim.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Holder {
    pub host: String,
    pub pid: u32,
    pub since: u64,
    /// The holder's process start time (0 if unknown).
    pub start: u64,
}

impl Holder {
    fn parse(text: &str) -> Option<Holder> {
        let mut it = text.split_whitespace();
        let (host, pid, since) = (it.next()?.to_string(), it.next()?.parse().ok()?, it.next()?.parse().ok()?);
        Some(Holder { host, pid, since, start: it.next().and_then(|s| s.parse().ok()).unwrap_or(0) })
    }

    /// Dead process on this host (no process with its pid and start time), or too old.
    pub fn is_stale(&self) -> bool {
        let dead_here = self.host == host_name() && process_start(self.pid).is_none_or(|s| self.start != 0 && s != self.start);
        dead_here || now().saturating_sub(self.since) > STALE_AFTER_SECONDS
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
                let pid = std::process::id();
                writeln!(f, "{} {} {} {}", host_name(), pid, now(), process_start(pid).unwrap_or(0))?;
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
        return Ok(Attempt::Busy(Holder { host: "?".into(), pid: 0, since: now(), start: 0 }));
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
        let live = Holder { host: host_name(), pid: me, since: now(), start };
        assert!(!live.is_stale());
        // the same pid with another start time is a reused number: the holder is gone
        assert!(Holder { start: start + 1, ..live.clone() }.is_stale());
        assert!(Holder { pid: 4_000_000_000, ..live.clone() }.is_stale());
        assert!(Holder { since: 0, host: "elsewhere".into(), ..live }.is_stale());
    }
}
