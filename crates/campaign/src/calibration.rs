//! The speed `plan` estimates with, measured once per machine and binary and then reused, so that the
//! estimates for one file are the same from call to call (a fresh measurement each time varied tenfold with
//! the load of a shared machine).
//!
//! Kept in the user's cache (`$XDG_CACHE_HOME/rodpack/calibration`, else `~/.cache/rodpack/calibration`),
//! not in the store: `plan` creates nothing in a store, and one machine's speed serves all its campaigns.
//! One line per key `host threads binary`, where the binary is the version with the executable's size and
//! modification time (a rebuilt binary measures again). The measurement is the best of three short runs
//! ([`crate::plan::calibrate`]): the one least slowed by other work. Delete the file to measure again.

use std::path::{Path, PathBuf};

/// A calibration and where it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// CPU particle-steps per second.
    pub particle_steps_per_second: f64,
    /// `measured now` or `measured <ISO time>, cached in <file>`.
    pub source: String,
}

/// The cache file's folder (`None` without a home or cache folder).
pub fn cache_dir() -> Option<PathBuf> {
    std::env::var_os("XDG_CACHE_HOME")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .map(|d| d.join("rodpack"))
}

/// This machine and binary.
fn key() -> String {
    let exe = std::env::current_exe().ok().and_then(|p| std::fs::metadata(p).ok());
    let (size, modified) = exe
        .map(|m| (m.len(), m.modified().ok().and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok()).map_or(0, |d| d.as_secs())))
        .unwrap_or((0, 0));
    let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    format!("{} {threads} rodpack-{}-{size}-{modified}", rodpack_store::host::host_name(), env!("CARGO_PKG_VERSION"))
}

/// The calibration for this machine and binary from the cache in `dir`, measuring (with `measure`) and
/// keeping it there when there is none. A cache that cannot be written only costs a measurement per call.
pub fn calibration_in(dir: Option<&Path>, measure: impl Fn() -> f64) -> Calibration {
    let key = key();
    let file = dir.map(|d| d.join("calibration"));
    let text = file.as_ref().and_then(|f| std::fs::read_to_string(f).ok()).unwrap_or_default();
    for line in text.lines() {
        // `<key> <rate> <when>`; the key has three words
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.len() == 5 && words[..3].join(" ") == key {
            if let Ok(rate) = words[3].parse::<f64>() {
                let where_ = file.as_ref().map(|f| f.display().to_string()).unwrap_or_default();
                return Calibration { particle_steps_per_second: rate, source: format!("measured {}, cached in {where_}", words[4]) };
            }
        }
    }
    let rate = (0..3).map(|_| measure()).fold(0.0, f64::max);
    let now = rodpack_store::host::now();
    let kept = file.as_ref().is_some_and(|f| {
        let mut lines: Vec<&str> = text.lines().filter(|l| !l.starts_with(&key)).collect();
        let line = format!("{key} {rate:e} {}", crate::status::iso_time(now));
        lines.push(&line);
        f.parent().is_some_and(|d| std::fs::create_dir_all(d).is_ok()) && std::fs::write(f, lines.join("\n") + "\n").is_ok()
    });
    let source = match (&file, kept) {
        (Some(f), true) => format!("measured now (best of 3), kept in {}", f.display()),
        _ => "measured now (best of 3; no cache folder to keep it in)".to_string(),
    };
    Calibration { particle_steps_per_second: rate, source }
}

/// The calibration of this machine and binary (the user's cache, see the module page).
pub fn calibration() -> Calibration {
    calibration_in(cache_dir().as_deref(), crate::plan::calibrate)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn a_calibration_is_measured_once_then_reused() {
        let dir = std::env::temp_dir().join(format!("rodpack-calibration-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let calls = AtomicUsize::new(0);
        // three measurements under changing load: the best is kept
        let measure = || [100.0, 250.0, 40.0][calls.fetch_add(1, Ordering::Relaxed) % 3];
        let first = calibration_in(Some(&dir), measure);
        assert_eq!(first.particle_steps_per_second, 250.0);
        assert!(first.source.contains("measured now"), "{}", first.source);
        let again = calibration_in(Some(&dir), || panic!("measured again"));
        assert_eq!(again.particle_steps_per_second, 250.0);
        assert!(again.source.contains("cached in"), "{}", again.source);
        // without a cache folder it measures every time
        assert!(calibration_in(None, || 7.0).source.contains("no cache folder"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
