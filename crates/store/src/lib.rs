//! # rodpack-store
//!
//! The HDF5 store of a campaign, what `rodpack export` and the Python package read: `campaign.h5` (the index, [`IndexTable`]), `jobs/<id>.h5` (one job each, [`JobRecord`]
//! written, [`JobData`] read), `report.h5` (typed [`Column`]s) and `campaigns/<spec_hash>.json` (each
//! campaign file that ran on the store and the jobs it asks for, [`CampaignRecord`]). Layout:
//! `schemas/results.md`.
//!
//! Crash safety: a file is never modified in place. Every write builds a complete new file beside the old
//! one (`<name>.tmp`), syncs it, renames it over the old one and syncs the folder, so a kill at any
//! instant leaves the last complete generation and h5py can read any file at any time.

mod campaigns;
mod entry;
pub mod host;
mod index;
pub mod indicators;
mod job_file;
mod report_file;
pub mod units;

pub use campaigns::CampaignRecord;
pub use entry::{hex_sha256, short_hash, JobEntry, Value};

pub use index::{IndexRow, IndexTable};
pub use job_file::{read_job_file, Array, ArrayValues, JobData, JobRecord, KeptSnapshot, Series, Snapshot};
pub use report_file::Column;

use hdf5::types::VarLenUnicode;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::str::FromStr;

pub type Result<T> = std::result::Result<T, StoreError>;

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("{path}: {source}")]
    Hdf5 { path: String, source: hdf5::Error },
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path}: {message}")]
    Corrupt { path: String, message: String },
    /// A write that the file system refused for want of space (or quota): one line, no HDF5 error stack.
    /// The file written is a new generation beside the old one, so the old one stands.
    #[error("no space left on device while writing {name}: nothing finished is lost; free space and run again")]
    NoSpace { name: String },
}

/// `ENOSPC` and `EDQUOT` (Linux numbering; HDF5 reports them in its error stack by number and by text).
const NO_SPACE_ERRNOS: [i32; 2] = [28, 122];

impl StoreError {
    /// Whether the file system ran out of space (or quota) under this error.
    pub fn is_no_space(&self) -> bool {
        match self {
            StoreError::Io { source, .. } => source.raw_os_error().is_some_and(|e| NO_SPACE_ERRNOS.contains(&e)),
            StoreError::Hdf5 { source, .. } => {
                let text = source.to_string();
                text.contains("No space left on device")
                    || text.contains("Disk quota exceeded")
                    || NO_SPACE_ERRNOS.iter().any(|e| text.contains(&format!("errno = {e},")))
            }
            StoreError::NoSpace { .. } => true,
            StoreError::Corrupt { .. } => false,
        }
    }
}

/// A store file's name as the messages give it: `jobs/<id>.h5`, `campaign.h5`.
fn store_name(path: &Path) -> String {
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    match path.parent().and_then(Path::file_name) {
        Some(dir) if dir == "jobs" => format!("jobs/{name}"),
        _ => name,
    }
}

fn h5<T>(path: &Path, r: hdf5::Result<T>) -> Result<T> {
    r.map_err(|source| StoreError::Hdf5 { path: path.display().to_string(), source })
}

fn io<T>(path: &Path, r: std::io::Result<T>) -> Result<T> {
    r.map_err(|source| StoreError::Io { path: path.display().to_string(), source })
}

/// A job's status: what its file says (its `status` attribute; `pending` when there is no file), and, as
/// `campaign status` refines it from the claims and the file's readability, `interrupted` and `corrupt`
/// (never written to a file).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    #[default]
    Pending,
    /// Being run, or stopped with a checkpoint to resume from (`campaign status`: a live runner holds it).
    Running,
    /// `campaign status`: stopped at a checkpoint, nobody holds it; the next run resumes it.
    Interrupted,
    Done,
    Failed,
    /// Not run, for a reason in its diagnosis: a shear job whose packing is below jamming. The next run
    /// decides again (a job whose reason is gone runs).
    Skipped,
    /// `campaign status`: its file cannot be read (the note says which file and what to do).
    Corrupt,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Pending => "pending",
            Status::Running => "running",
            Status::Interrupted => "interrupted",
            Status::Done => "done",
            Status::Failed => "failed",
            Status::Skipped => "skipped",
            Status::Corrupt => "corrupt",
        }
    }

    /// What the runner and the plan act on: an interrupted job is running (it resumes), a corrupt one pending
    /// (it is run again once its file is set aside).
    pub fn stored(self) -> Status {
        match self {
            Status::Interrupted => Status::Running,
            Status::Corrupt => Status::Pending,
            s => s,
        }
    }

    /// The status an attribute names (`pending` for anything else, as for a file without one).
    fn parse(s: &str) -> Status {
        match s {
            "running" => Status::Running,
            "done" => Status::Done,
            "failed" => Status::Failed,
            "skipped" => Status::Skipped,
            _ => Status::Pending,
        }
    }
}

/// Age after which a temporary generation is a leftover ([`Store::remove_leftover_temporaries`]).
pub const LEFTOVER_SECONDS: f64 = 600.0;

/// A store folder.
pub struct Store {
    pub root: PathBuf,
}

fn vlu(s: &str) -> VarLenUnicode {
    VarLenUnicode::from_str(s).unwrap_or_else(|_| VarLenUnicode::from_str("(not representable)").unwrap())
}

fn put_str(loc: &hdf5::Location, name: &str, value: &str) -> hdf5::Result<()> {
    loc.new_attr::<VarLenUnicode>().shape(()).create(name)?.write_scalar(&vlu(value))
}

fn put_f64(loc: &hdf5::Location, name: &str, value: f64) -> hdf5::Result<()> {
    loc.new_attr::<f64>().shape(()).create(name)?.write_scalar(&value)
}

fn get_str(loc: &hdf5::Location, name: &str) -> Option<String> {
    loc.attr(name).ok()?.read_scalar::<VarLenUnicode>().ok().map(|s| s.as_str().to_string())
}

/// A 1-D dataset of strings.
fn put_strings<'a>(loc: &hdf5::Group, name: &str, values: impl Iterator<Item = &'a str>) -> hdf5::Result<()> {
    let v: Vec<VarLenUnicode> = values.map(vlu).collect();
    loc.new_dataset_builder().with_data(v.as_slice()).create(name)?;
    Ok(())
}

/// The `f64` and the string attributes of a group.
fn attrs(loc: &hdf5::Location) -> (BTreeMap<String, f64>, BTreeMap<String, String>) {
    let (mut numbers, mut text) = (BTreeMap::new(), BTreeMap::new());
    for name in loc.attr_names().unwrap_or_default() {
        let Ok(a) = loc.attr(&name) else { continue };
        if let Ok(v) = a.read_scalar::<f64>() {
            numbers.insert(name, v);
        } else if let Ok(v) = a.read_scalar::<VarLenUnicode>() {
            text.insert(name, v.as_str().to_string());
        }
    }
    (numbers, text)
}

/// Write a file by building it beside the target and renaming it over (see the module page); a write
/// refused for want of space is [`StoreError::NoSpace`], with the temporary generation removed.
fn write_atomically(path: &Path, build: impl FnOnce(&hdf5::File) -> hdf5::Result<()>) -> Result<()> {
    let tmp = temporary_of(path);
    let written = build_and_rename(path, &tmp, build);
    match written {
        Err(e) if e.is_no_space() => {
            let _ = std::fs::remove_file(&tmp);
            Err(StoreError::NoSpace { name: store_name(path) })
        }
        other => other,
    }
}

/// `<name>.h5.<pid>.tmp`: one temporary name per process, so two runners on one store never write the
/// same file.
fn temporary_of(path: &Path) -> PathBuf {
    path.with_extension(format!("h5.{}.tmp", std::process::id()))
}

/// The pid of a temporary generation's writer, from its name (`None` for any other file).
fn writer_of(name: &str) -> Option<u32> {
    name.strip_suffix(".tmp")?.rsplit_once(".h5.")?.1.parse().ok()
}

fn build_and_rename(path: &Path, tmp: &Path, build: impl FnOnce(&hdf5::File) -> hdf5::Result<()>) -> Result<()> {
    let built = (|| {
        let file = h5(tmp, hdf5::File::create(tmp))?;
        h5(tmp, build(&file))?;
        h5(tmp, file.flush())?;
        // closed here, where HDF5 writes what it still holds: a full disk shows now, not at the rename
        h5(tmp, file.close())
    })();
    if built.is_err() {
        // a generation that could not be completed is not left behind
        let _ = std::fs::remove_file(tmp);
        return built;
    }
    io(tmp, std::fs::File::open(tmp).and_then(|f| f.sync_all()))?;
    io(path, std::fs::rename(tmp, path))?;
    if let Some(dir) = path.parent() {
        io(dir, std::fs::File::open(dir).and_then(|f| f.sync_all()))?;
    }
    Ok(())
}

impl Store {
    /// The store at `root`, made (with `jobs/`) where it does not exist yet: for the commands that write.
    pub fn open(root: &Path) -> Result<Self> {
        io(root, std::fs::create_dir_all(root.join("jobs")))?;
        Ok(Store { root: root.to_path_buf() })
    }

    /// The store at `root` to read, creating nothing (the read-only commands: status, plan, report,
    /// figures, export): a folder that does not exist yet reads as a store where nothing has run.
    pub fn to_read(root: &Path) -> Self {
        Store { root: root.to_path_buf() }
    }

    /// `jobs/`: the job files, their claims.
    pub fn jobs_dir(&self) -> PathBuf {
        self.root.join("jobs")
    }

    pub fn job_path(&self, id: &str) -> PathBuf {
        self.jobs_dir().join(format!("{id}.h5"))
    }

    /// `starts/<key>.h5`: a pressure search's start, minimised at the packing's `phi` (bytes the campaign
    /// makes; opaque here), which the searches for the other targets from the same start take instead of
    /// minimising it again. A cache: a store without it computes the start again, to the same bits on the
    /// same backend (a start is not told apart by the backend that made it, as job ids are not).
    pub fn start_path(&self, key: &str) -> PathBuf {
        self.root.join("starts").join(format!("{key}.h5"))
    }

    /// Keep a minimised start under `key` (written atomically, so a reader sees all of it or nothing); a
    /// start already kept stays (every search of a start makes the same bits). The workers of one process
    /// write one at a time: their temporary name is the process's.
    pub fn write_start(&self, key: &str, bytes: &[u8]) -> Result<()> {
        static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
        let path = self.start_path(key);
        if path.exists() {
            return Ok(());
        }
        if let Some(dir) = path.parent() {
            io(dir, std::fs::create_dir_all(dir))?;
        }
        write_atomically(&path, |f| {
            let d = f.new_dataset_builder().with_data(bytes).create("start")?;
            put_str(&d, "format", "rodpack_campaign::kept header, then bincode 1 of rodpack_protocols::prepare::MinimisedStart")
        })
    }

    /// The start kept under `key`, if there is one that reads.
    pub fn read_start(&self, key: &str) -> Option<Vec<u8>> {
        let file = hdf5::File::open(self.start_path(key)).ok()?;
        file.dataset("start").ok()?.read_raw::<u8>().ok()
    }

    /// Remove the temporary generations (`<name>.h5.<pid>.tmp`) that a writer left behind: those not
    /// touched for [`LEFTOVER_SECONDS`] (a generation is renamed into place seconds after it is begun;
    /// an older one is a write that failed, as every index write of a store with a duplicated job id did
    /// before ids were merged), and a job file's whose writer is dead: no process with its pid on this
    /// host, and the job not claimed from another host (whose processes this host cannot see; a runner
    /// writes a job's file only under its claim: `claimed_elsewhere` says whether a job id is). Returns the
    /// paths removed.
    pub fn remove_leftover_temporaries(&self, claimed_elsewhere: &dyn Fn(&str) -> bool) -> Vec<PathBuf> {
        let mut removed = Vec::new();
        for dir in [self.root.clone(), self.jobs_dir(), self.root.join("starts")] {
            let Ok(entries) = std::fs::read_dir(&dir) else { continue };
            for entry in entries.flatten() {
                let path = entry.path();
                let name = entry.file_name().to_string_lossy().to_string();
                let Some(pid) = writer_of(&name) else { continue };
                let age = entry.metadata().and_then(|m| m.modified()).ok().and_then(|t| t.elapsed().ok());
                let old = age.is_some_and(|a| a.as_secs_f64() > LEFTOVER_SECONDS);
                let dead_writer = dir == self.jobs_dir() && !host::process_alive(pid) && {
                    let id = name.split('.').next().unwrap_or_default();
                    !claimed_elsewhere(id)
                };
                if (old || dead_writer) && std::fs::remove_file(&path).is_ok() {
                    removed.push(path);
                }
            }
        }
        removed
    }

    /// `logs/<id>.log`: the lines the runner wrote about one job.
    pub fn log_path(&self, id: &str) -> PathBuf {
        self.root.join("logs").join(format!("{id}.log"))
    }
}
