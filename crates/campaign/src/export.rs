//! A job's configuration out of the store, as the files of `rodpack-export` (`rodpack export`).
//!
//! A packing keeps its relaxed state; a running (or interrupted) ramp or oscillation its last checkpoint;
//! a finished one its final state (`checkpoint/state`, see `schemas/results.md`), and a ramp with
//! `snapshots` its state at each of them (`snapshots/<k>/state`). Each is exported with its contact network.

use crate::store::{Status, Store};
use rodpack_engine::state::SystemState;
use rodpack_export::{gsd, xyz, Frame};
use std::path::{Path, PathBuf};

/// The file formats of `rodpack export`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `<id>.xyz` and `<id>.contacts.xyz`.
    Xyz,
    /// `<id>.gsd`, the contacts as its bonds.
    Gsd,
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "xyz" => Ok(Format::Xyz),
            "gsd" => Ok(Format::Gsd),
            other => Err(format!("unknown format {other:?}: xyz (extended XYZ) or gsd")),
        }
    }
}

/// The engine state job `id` keeps: a packing's, a checkpoint's, or a finished shear job's final one.
pub fn job_state(store: &Store, id: &str) -> Result<SystemState, String> {
    let (status, bytes) = store.read(id).map_err(|e| e.to_string())?;
    let path = store.job_path(id);
    let bytes = bytes.ok_or_else(|| match status {
        Status::Pending => format!("job {id} has not started: no configuration to export"),
        Status::Failed => format!("job {id} failed before keeping a configuration ({})", path.display()),
        _ => format!(
            "{} keeps no configuration (a store written before rodpack kept final states); rerun the job to get one",
            path.display()
        ),
    })?;
    // every checkpoint begins with the engine state (the protocol's own state follows it)
    crate::kept::state_of(&bytes).map_err(|e| format!("{}: {e}", path.display()))
}

/// The job files of a store folder, or the one job file `path` names: `(store, id)` pairs.
pub fn jobs_at(path: &Path) -> Result<(Store, Vec<String>), String> {
    let is_job_file = path.extension().is_some_and(|e| e == "h5") && path.parent().is_some_and(|p| p.ends_with("jobs"));
    if is_job_file {
        let root = path.parent().and_then(Path::parent).expect("a job file lies in <store>/jobs");
        let id = path.file_stem().and_then(|s| s.to_str()).ok_or_else(|| format!("{}: not a job file name", path.display()))?;
        // before opening the store, which would make `jobs/` for a mistyped path
        if !path.exists() {
            return Err(format!("{}: no such job file", path.display()));
        }
        let store = Store::open(root).map_err(|e| e.to_string())?;
        return Ok((store, vec![id.to_string()]));
    }
    let root = if path.file_name().is_some_and(|n| n == "campaign.h5") { path.parent().unwrap_or(Path::new(".")) } else { path };
    if !root.join("jobs").is_dir() {
        return Err(format!("{}: neither a store folder (with jobs/) nor a job file (<store>/jobs/<id>.h5)", path.display()));
    }
    let store = Store::open(root).map_err(|e| e.to_string())?;
    let mut ids: Vec<String> = std::fs::read_dir(store.jobs_dir())
        .map_err(|e| format!("{}: {e}", store.jobs_dir().display()))?
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().to_str().and_then(|n| n.strip_suffix(".h5")).map(str::to_string))
        .filter(|n| !n.contains('.'))
        .collect();
    ids.sort();
    Ok((store, ids))
}

/// A kept state of a job: a snapshot (its bincode bytes) or the job's last state.
enum Kept {
    Snapshot(Vec<u8>),
    Last(Box<SystemState>),
}

/// How far (relative to the larger) the strain of a kept state, or the strain a snapshot was asked for,
/// may lie from the one asked for now. (A snapshot lands on the sample step nearest its strain: at small
/// strains and large steps it may stand further from it than this.)
pub const STRAIN_TOLERANCE: f64 = 0.05;

/// The kept state nearest `strain` among job `id`'s snapshots and its last state, with the name the files
/// take (`<id>.strain-<gamma>`): the nearest by its strain, or by the strain it was asked for; refused,
/// naming the strains kept, when neither lies within [`STRAIN_TOLERANCE`].
pub fn state_at_strain(store: &Store, id: &str, strain: f64) -> Result<(SystemState, String), String> {
    // (strain, strain asked for, the state: a snapshot's bytes, decoded once chosen, or the last state)
    let mut kept: Vec<(f64, f64, Kept)> = store
        .read_snapshots(id)
        .map_err(|e| e.to_string())?
        .into_iter()
        .map(|k| (k.strain, k.requested_strain, Kept::Snapshot(k.state)))
        .collect();
    if let Ok(last) = job_state(store, id) {
        let gamma = last.configuration.bx.strain;
        kept.push((gamma, gamma, Kept::Last(Box::new(last))));
    }
    let distance = |g: f64| (g - strain).abs() / g.abs().max(strain.abs()).max(f64::MIN_POSITIVE);
    let nearest = |of: fn(&(f64, f64, Kept)) -> f64| {
        kept.iter()
            .enumerate()
            .map(|(k, e)| (k, distance(of(e))))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .filter(|(_, d)| *d <= STRAIN_TOLERANCE)
    };
    match nearest(|e| e.0).or_else(|| nearest(|e| e.1)) {
        Some((k, _)) => {
            let (gamma, _, state) = kept.swap_remove(k);
            let state = match state {
                Kept::Snapshot(bytes) => {
                    crate::kept::state_of(&bytes).map_err(|e| format!("{}: snapshot: {e}", store.job_path(id).display()))?
                }
                Kept::Last(state) => *state,
            };
            Ok((state, format!("{id}.strain-{gamma:.4e}")))
        }
        _ => {
            let strains: Vec<String> = kept.iter().map(|(g, _, _)| format!("{g:.6e}")).collect();
            let list = if strains.is_empty() { "none".to_string() } else { strains.join(", ") };
            Err(format!(
                "job {id} keeps no configuration within {}% of strain {strain}: it keeps strains {list} (give one of them, or `snapshots:` in its ramp block for others)",
                100.0 * STRAIN_TOLERANCE
            ))
        }
    }
}

/// The parameters an exported file's name carries after the id, where the job has them.
pub const NAMED_PARAMETERS: [&str; 3] = ["alpha", "phi", "mu"];

/// The beginning of the names of job `id`'s exported files: its id, then its alpha, phi and mu (a shear
/// job's alpha and phi are its packing's), so that a folder of exports reads without the index:
/// `<id>.alpha-10.0.phi-0.44.mu-0.01`.
pub fn file_stem(store: &Store, id: &str) -> String {
    let (mut numbers, packing) = store.read_parameters(id);
    if !packing.is_empty() {
        for (k, v) in store.read_parameters(&packing).0 {
            numbers.entry(k).or_insert(v);
        }
    }
    let mut stem = id.to_string();
    for k in NAMED_PARAMETERS {
        if let Some(v) = numbers.get(k) {
            stem.push_str(&format!(".{k}-{v:?}"));
        }
    }
    stem
}

/// Write job `id`'s configuration and contact network into `out` in `format`; returns the files written.
/// Without `strain`: its last kept state, as `<stem>.*` ([`file_stem`]); with it, the kept state nearest
/// that strain ([`state_at_strain`]), as `<stem>.strain-<gamma>.*`.
pub fn export_job(store: &Store, id: &str, format: Format, out: &Path, strain: Option<f64>) -> Result<Vec<PathBuf>, String> {
    let stem = file_stem(store, id);
    let (state, name) = match strain {
        Some(s) => {
            let (state, name) = state_at_strain(store, id, s)?;
            (state, name.replacen(id, &stem, 1))
        }
        None => (job_state(store, id)?, stem),
    };
    let frame = Frame::of(&state);
    let note = format!("job={id} application=rodpack-{}", env!("CARGO_PKG_VERSION"));
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let write = |path: PathBuf, bytes: Vec<u8>| -> Result<PathBuf, String> {
        std::fs::write(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(path)
    };
    match format {
        Format::Xyz => {
            let (mut rods, mut contacts) = (Vec::new(), Vec::new());
            xyz::write_rods(&mut rods, &frame, &note).expect("writing to memory");
            xyz::write_contacts(&mut contacts, &frame, &note).expect("writing to memory");
            Ok(vec![write(out.join(format!("{name}.xyz")), rods)?, write(out.join(format!("{name}.contacts.xyz")), contacts)?])
        }
        Format::Gsd => {
            let bytes = gsd::to_bytes(&frame, &format!("rodpack {}", env!("CARGO_PKG_VERSION")));
            Ok(vec![write(out.join(format!("{name}.gsd")), bytes)?])
        }
    }
}
