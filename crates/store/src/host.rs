//! Who and when: this host's name, whether a process runs on it, and the clock in epoch seconds; what
//! claims, temporary generations and logs are stamped with.

use std::time::{SystemTime, UNIX_EPOCH};

/// This host's name (`/etc/hostname`, else `$HOSTNAME`).
pub fn host_name() -> String {
    std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown-host".into())
}

/// Seconds since the Unix epoch (0 on a clock before it).
pub fn now() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0)
}

/// Start time of a process (clock ticks since boot, field 22 of `/proc/<pid>/stat`), `None` if there is
/// no such process.
pub fn process_start(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // the command name is in parentheses and may hold spaces: count fields after the last ')'
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(19)?.parse().ok()
}

/// Whether a process with this pid runs on this host.
pub fn process_alive(pid: u32) -> bool {
    process_start(pid).is_some()
}
