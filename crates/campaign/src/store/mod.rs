//! The HDF5 store: `campaign.h5` (the index, [`IndexTable`]), `jobs/<id>.h5` (one job each, [`JobRecord`]
//! written, [`JobData`] read) and `report.h5` (typed [`Column`]s). Layout: `schemas/results.md`.
//!
//! Crash safety: a file is never modified in place. Every write builds a complete new file beside the old
//! one (`<name>.tmp`), syncs it, renames it over the old one and syncs the folder, so a kill at any
//! instant leaves the last complete generation and h5py can read any file at any time.

mod index;
mod job_file;
mod report_file;

pub use index::{IndexRow, IndexTable};
pub use job_file::{JobData, JobRecord, Series};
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
}

fn h5<T>(path: &Path, r: hdf5::Result<T>) -> Result<T> {
    r.map_err(|source| StoreError::Hdf5 { path: path.display().to_string(), source })
}

fn io<T>(path: &Path, r: std::io::Result<T>) -> Result<T> {
    r.map_err(|source| StoreError::Io { path: path.display().to_string(), source })
}

/// A job's state in the store (the `status` attribute of its file; `pending` when there is no file).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Status {
    #[default]
    Pending,
    /// Being run, or stopped with a checkpoint to resume from.
    Running,
    Done,
    Failed,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Pending => "pending",
            Status::Running => "running",
            Status::Done => "done",
            Status::Failed => "failed",
        }
    }

    /// The status an attribute names (`pending` for anything else, as for a file without one).
    fn parse(s: &str) -> Status {
        match s {
            "running" => Status::Running,
            "done" => Status::Done,
            "failed" => Status::Failed,
            _ => Status::Pending,
        }
    }
}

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

/// Write a file by building it beside the target and renaming it over (see the module page).
fn write_atomically(path: &Path, build: impl FnOnce(&hdf5::File) -> hdf5::Result<()>) -> Result<()> {
    // one temporary name per process, so two runners on one store never write the same file
    let tmp = path.with_extension(format!("h5.{}.tmp", std::process::id()));
    {
        let file = h5(&tmp, hdf5::File::create(&tmp))?;
        h5(&tmp, build(&file))?;
        h5(&tmp, file.flush())?;
    }
    io(&tmp, std::fs::File::open(&tmp).and_then(|f| f.sync_all()))?;
    io(path, std::fs::rename(&tmp, path))?;
    if let Some(dir) = path.parent() {
        io(dir, std::fs::File::open(dir).and_then(|f| f.sync_all()))?;
    }
    Ok(())
}

impl Store {
    pub fn open(root: &Path) -> Result<Self> {
        io(root, std::fs::create_dir_all(root.join("jobs")))?;
        Ok(Store { root: root.to_path_buf() })
    }

    /// `jobs/`: the job files, their claims.
    pub fn jobs_dir(&self) -> PathBuf {
        self.root.join("jobs")
    }

    pub fn job_path(&self, id: &str) -> PathBuf {
        self.jobs_dir().join(format!("{id}.h5"))
    }

    /// `logs/<id>.log`: the lines the runner wrote about one job.
    pub fn log_path(&self, id: &str) -> PathBuf {
        self.root.join("logs").join(format!("{id}.log"))
    }
}
