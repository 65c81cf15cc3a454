//! Claims: a runner takes a job by creating `jobs/<id>.claim` exclusively, holding its host, pid and the
//! time. A claim whose process is gone (same host, no such pid) or that is older than
//! [`STALE_AFTER_SECONDS`] is stale: it is taken over, and the log says so.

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

/// Who holds a claim.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Holder {
    pub host: String,
    pub pid: u32,
    pub since: u64,
}

impl Holder {
    fn parse(text: &str) -> Option<Holder> {
        let mut it = text.split_whitespace();
        Some(Holder { host: it.next()?.to_string(), pid: it.next()?.parse().ok()?, since: it.next()?.parse().ok()? })
    }

    /// Dead process on this host, or too old.
    pub fn is_stale(&self) -> bool {
        let dead_here = self.host == host_name() && !Path::new(&format!("/proc/{}", self.pid)).exists();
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
                writeln!(f, "{} {} {}", host_name(), std::process::id(), now())?;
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
        return Ok(Attempt::Busy(Holder { host: "?".into(), pid: 0, since: now() }));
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

impl Drop for Claim {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}
