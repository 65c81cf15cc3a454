//! A job's configuration out of the store, as the files of `rodpack-export` (`rodpack export`).
//!
//! A packing keeps its relaxed state; a running (or interrupted) ramp or oscillation its last checkpoint;
//! a finished one its final state (`checkpoint/state`, see `schemas/results.md`). Each is exported with
//! its contact network.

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
    bincode::deserialize::<SystemState>(&bytes).map_err(|e| format!("{}: unreadable state ({e})", path.display()))
}

/// The job files of a store folder, or the one job file `path` names: `(store, id)` pairs.
pub fn jobs_at(path: &Path) -> Result<(Store, Vec<String>), String> {
    let is_job_file = path.extension().is_some_and(|e| e == "h5") && path.parent().is_some_and(|p| p.ends_with("jobs"));
    if is_job_file {
        let root = path.parent().and_then(Path::parent).expect("a job file lies in <store>/jobs");
        let id = path.file_stem().and_then(|s| s.to_str()).ok_or_else(|| format!("{}: not a job file name", path.display()))?;
        let store = Store::open(root).map_err(|e| e.to_string())?;
        if !path.exists() {
            return Err(format!("{}: no such job file", path.display()));
        }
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

/// Write job `id`'s configuration and contact network into `out` in `format`; returns the files written.
/// With `strain`, refused unless the kept state is at that strain (snapshots at chosen strains are not
/// kept yet: one state per job).
pub fn export_job(store: &Store, id: &str, format: Format, out: &Path, strain: Option<f64>) -> Result<Vec<PathBuf>, String> {
    let state = job_state(store, id)?;
    let gamma = state.configuration.bx.strain;
    if let Some(s) = strain {
        if (s - gamma).abs() > 1e-9 * s.abs().max(1e-12) {
            return Err(format!(
                "job {id} keeps its configuration at strain {gamma} only (asked for {s}); snapshots at other strains are not stored yet"
            ));
        }
    }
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
            Ok(vec![write(out.join(format!("{id}.xyz")), rods)?, write(out.join(format!("{id}.contacts.xyz")), contacts)?])
        }
        Format::Gsd => {
            let bytes = gsd::to_bytes(&frame, &format!("rodpack {}", env!("CARGO_PKG_VERSION")));
            Ok(vec![write(out.join(format!("{id}.gsd")), bytes)?])
        }
    }
}
