//! The speed `plan` estimates with, measured once per machine and binary and then reused, so that the
//! estimates for one file are the same from call to call (a fresh measurement each time varied tenfold with
//! the load of a shared machine).
//!
//! Kept in the user's cache (`$XDG_CACHE_HOME/rodpack/calibration`, else `~/.cache/rodpack/calibration`),
//! not in the store: `plan` creates nothing in a store, and one machine's speed serves all its campaigns.
//! One line per key `host threads binary`, where the binary is the version with the executable's size and
//! modification time (a rebuilt binary measures again). The measurement is the best of three short runs
//! ([`calibrate`]): the one least slowed by other work. Delete the file to measure again.
//!
//! A cached number must not outlive what it measured (a calibration taken on a busy machine would make
//! every later estimate of that machine too long): each use checks it against one quick run now, and
//! measures again (best of three, replacing the cached line) when the two differ by more than
//! [`AGREEMENT_FACTOR`]. The source says which happened. `RODPACK_CALIBRATION` (particle-steps per second)
//! gives the number outright, measuring nothing: tests set it, so that what they check does not depend
//! on the machine's speed or load.

use rodpack_engine::backend::Backend;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::cpu::{CpuBackend, CpuOptions};
use rodpack_engine::drive::Drive;
use rodpack_engine::packing::random_configuration;
use std::path::{Path, PathBuf};
use std::time::Instant;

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

/// The environment variable that gives the calibration (CPU particle-steps per second) over the cache.
pub const CALIBRATION_VAR: &str = "RODPACK_CALIBRATION";

/// A cached calibration stands while a quick measurement now is within this factor of it, either way.
pub const AGREEMENT_FACTOR: f64 = 2.0;

/// The calibration for this machine and binary from the cache in `dir`, checked against one measurement
/// now (with `measure`): kept when they agree within [`AGREEMENT_FACTOR`], else measured again and kept
/// there, as when there is none. A cache that cannot be written only costs a measurement per call.
pub fn calibration_in(dir: Option<&Path>, measure: impl Fn() -> f64) -> Calibration {
    let key = key();
    let file = dir.map(|d| d.join("calibration"));
    let text = file.as_ref().and_then(|f| std::fs::read_to_string(f).ok()).unwrap_or_default();
    let where_ = file.as_ref().map(|f| f.display().to_string()).unwrap_or_default();
    let cached = text.lines().find_map(|line| {
        // `<key> <rate> <when>`; the key has three words
        let words: Vec<&str> = line.split_whitespace().collect();
        (words.len() == 5 && words[..3].join(" ") == key).then(|| words[3].parse::<f64>().ok().map(|r| (r, words[4].to_string())))?
    });
    let (now, why) = match cached {
        Some((rate, when)) => {
            let quick = measure();
            if rate / quick <= AGREEMENT_FACTOR && quick / rate <= AGREEMENT_FACTOR {
                let source =
                    format!("measured {when}, cached in {where_}; a measurement now ({quick:.3e}) agrees within {AGREEMENT_FACTOR}x");
                return Calibration { particle_steps_per_second: rate, source };
            }
            // the quick run is one of the three
            let rate_now = (0..2).map(|_| measure()).fold(quick, f64::max);
            let why =
                format!("the cached {rate:.3e} of {when} and a measurement now ({quick:.3e}) differ by more than {AGREEMENT_FACTOR}x: ");
            (rate_now, why)
        }
        None => ((0..3).map(|_| measure()).fold(0.0, f64::max), String::new()),
    };
    let kept = file.as_ref().is_some_and(|f| {
        let mut lines: Vec<&str> = text.lines().filter(|l| !l.starts_with(&key)).collect();
        let line = format!("{key} {now:e} {}", rodpack_store::host::iso_time(crate::claim::now()));
        lines.push(&line);
        f.parent().is_some_and(|d| std::fs::create_dir_all(d).is_ok()) && std::fs::write(f, lines.join("\n") + "\n").is_ok()
    });
    let source = match (&file, kept) {
        (Some(f), true) => format!("{why}measured now (best of 3), kept in {}", f.display()),
        _ => format!("{why}measured now (best of 3; no cache folder to keep it in)"),
    };
    Calibration { particle_steps_per_second: now, source }
}

/// The calibration of this machine and binary: `RODPACK_CALIBRATION` where set, else the user's cache
/// (see the module page). An unusable `RODPACK_CALIBRATION` is an error naming it.
pub fn calibration() -> Result<Calibration, String> {
    match std::env::var(CALIBRATION_VAR) {
        Ok(given) => match given.trim().parse::<f64>() {
            Ok(rate) if rate.is_finite() && rate > 0.0 => {
                Ok(Calibration { particle_steps_per_second: rate, source: format!("given by {CALIBRATION_VAR}") })
            }
            _ => Err(format!(
                "{CALIBRATION_VAR}={given}: give CPU particle-steps per second, a positive number such as 8e5 (or unset it to measure)"
            )),
        },
        Err(_) => Ok(calibration_in(cache_dir().as_deref(), calibrate)),
    }
}

/// Particle-steps per second of the CPU backend here (a fraction of a second).
pub fn calibrate() -> f64 {
    let c = random_configuration(200, 1.0, 0.6, 1, 0.3).expect("the calibration packing fits");
    let mut b = CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default()).expect("the calibration backend");
    b.set_law(ContactParameters::standard(0.5)).expect("standard law");
    b.set_drive(Drive::Steady { rate: 1e-4 });
    b.advance(20).expect("warm-up");
    let t = Instant::now();
    b.advance(200).expect("calibration steps");
    200.0 * 200.0 / t.elapsed().as_secs_f64()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn a_calibration_is_measured_once_then_reused_while_a_measurement_now_agrees() {
        let dir = std::env::temp_dir().join(format!("rodpack-calibration-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let calls = AtomicUsize::new(0);
        // three measurements under changing load: the best is kept
        let measure = || [100.0, 250.0, 40.0][calls.fetch_add(1, Ordering::Relaxed) % 3];
        let first = calibration_in(Some(&dir), measure);
        assert_eq!(first.particle_steps_per_second, 250.0);
        assert!(first.source.contains("measured now"), "{}", first.source);
        // a quick run within the factor: the cached number stands, measured once more only
        let quick = AtomicUsize::new(0);
        let again = calibration_in(Some(&dir), || {
            quick.fetch_add(1, Ordering::Relaxed);
            250.0 / AGREEMENT_FACTOR
        });
        assert_eq!((again.particle_steps_per_second, quick.load(Ordering::Relaxed)), (250.0, 1));
        assert!(again.source.contains("cached in") && again.source.contains("agrees"), "{}", again.source);
        // without a cache folder it measures every time
        assert!(calibration_in(None, || 7.0).source.contains("no cache folder"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The case: cached while the machine was busy, the machine quiet now (or the other way round):
    /// the cached number is measured again, said so, and the new one kept.
    #[test]
    fn a_cached_calibration_that_a_measurement_now_contradicts_is_measured_again() {
        let dir = std::env::temp_dir().join(format!("rodpack-calibration-stale-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let busy = calibration_in(Some(&dir), || 2.96e5);
        assert_eq!(busy.particle_steps_per_second, 2.96e5);
        let quiet = calibration_in(Some(&dir), || 8.1e5);
        assert_eq!(quiet.particle_steps_per_second, 8.1e5);
        assert!(quiet.source.contains("differ by more than") && quiet.source.contains("measured now"), "{}", quiet.source);
        let kept = calibration_in(Some(&dir), || 8.0e5);
        assert_eq!(kept.particle_steps_per_second, 8.1e5, "{}", kept.source);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
