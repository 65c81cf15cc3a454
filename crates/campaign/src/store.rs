//! The HDF5 store: `campaign.h5` (the index) and `jobs/<id>.h5` (one job each). Layout: `schemas/results.md`.
//!
//! Crash safety: a file is never modified in place. Every write builds a complete new file beside the old
//! one (`<name>.tmp`), syncs it, renames it over the old one and syncs the folder, so a kill at any
//! instant leaves the last complete generation and h5py can read any file at any time.

use crate::jobs::Job;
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

/// A job's state in the store.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    Pending,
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
    fn parse(s: &str) -> Status {
        match s {
            "running" => Status::Running,
            "done" => Status::Done,
            "failed" => Status::Failed,
            _ => Status::Pending,
        }
    }
}

/// A 1-D series with its unit and meaning.
#[derive(Clone, Debug, Default)]
pub struct Series {
    pub values: Vec<f64>,
    pub units: &'static str,
    pub description: &'static str,
}

/// Everything one generation of a job file holds.
#[derive(Clone, Debug, Default)]
pub struct JobRecord {
    pub status: Option<Status>,
    pub diagnosis: String,
    /// `/results` attributes (headline numbers).
    pub results: BTreeMap<String, f64>,
    /// `/results` string attributes.
    pub notes: BTreeMap<String, String>,
    /// `/cost` and `/indicators` attributes.
    pub cost: BTreeMap<String, f64>,
    pub cost_text: BTreeMap<String, String>,
    pub indicators: BTreeMap<String, f64>,
    /// Bounds of a healthy run the job crossed (`/indicators@warnings`, one per line; empty when none).
    pub warnings: Vec<String>,
    /// `/series/<name>`.
    pub series: BTreeMap<String, Series>,
    /// `/packing/<name>`: row-major arrays with their shapes.
    pub arrays: BTreeMap<String, (Vec<f64>, Vec<usize>)>,
    /// `/checkpoint/state`: the engine state and the protocol's run state (bincode; opaque to analysts).
    pub checkpoint: Option<Vec<u8>>,
}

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

/// A column of `report.h5`.
#[derive(Clone, Debug)]
pub enum Column {
    Numbers(Vec<f64>),
    Text(Vec<String>),
    /// Stored as `u8` 0/1 (h5py reads numbers; `.astype(bool)` for flags).
    Flags(Vec<bool>),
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

    pub fn job_path(&self, id: &str) -> PathBuf {
        self.root.join("jobs").join(format!("{id}.h5"))
    }

    /// The status of a job, and its checkpoint if it has one.
    pub fn read(&self, id: &str) -> Result<(Status, Option<Vec<u8>>)> {
        let path = self.job_path(id);
        if !path.exists() {
            return Ok((Status::Pending, None));
        }
        let file = hdf5::File::open(&path).map_err(|e| StoreError::Corrupt {
            path: path.display().to_string(),
            message: format!("not a readable job file ({e}); move it aside to rerun the job"),
        })?;
        let status = Status::parse(&get_str(&file, "status").unwrap_or_default());
        let checkpoint = file.dataset("checkpoint/state").ok().and_then(|d| d.read_raw::<u8>().ok());
        Ok((status, checkpoint))
    }

    /// The `/results` numbers of a job file (empty if none).
    pub fn read_results(&self, id: &str) -> BTreeMap<String, f64> {
        hdf5::File::open(self.job_path(id)).ok().and_then(|f| f.group("results").ok().map(|g| attrs(&g).0)).unwrap_or_default()
    }

    /// Status, diagnosis and what the report needs of a job file (`None` if there is none or it is unreadable).
    pub fn read_job_data(&self, id: &str) -> Option<(Status, String, crate::report::JobData)> {
        let f = hdf5::File::open(self.job_path(id)).ok()?;
        let status = Status::parse(&get_str(&f, "status").unwrap_or_default());
        let group = |name: &str| f.group(name).ok().map(|g| attrs(&g)).unwrap_or_default();
        let series = |name: &str| f.dataset(&format!("series/{name}")).and_then(|d| d.read_raw::<f64>()).unwrap_or_default();
        let (cost, cost_text) = group("cost");
        let (indicators, indicator_text) = group("indicators");
        let data = crate::report::JobData {
            results: group("results").0,
            cost,
            cost_text,
            indicators,
            warnings: indicator_text.get("warnings").cloned().unwrap_or_default(),
            strain: series("strain"),
            shear_stress: series("shear_stress"),
        };
        Some((status, get_str(&f, "diagnosis").unwrap_or_default(), data))
    }

    /// Write `report.h5`: one dataset per column, in the group `/report` of `campaign.h5` through its link.
    pub fn write_report(&self, columns: &[(String, Column)]) -> Result<()> {
        write_atomically(&self.root.join("report.h5"), |f| {
            put_str(f, "description", "rodpack campaign report: cost and error of every finished job (schemas/results.md)")?;
            for (name, col) in columns {
                let name = name.as_str();
                match col {
                    Column::Numbers(v) => {
                        f.new_dataset_builder().with_data(v.as_slice()).create(name)?;
                    }
                    Column::Text(v) => {
                        let v: Vec<VarLenUnicode> = v.iter().map(|s| vlu(s)).collect();
                        f.new_dataset_builder().with_data(v.as_slice()).create(name)?;
                    }
                    Column::Flags(v) => {
                        let v: Vec<u8> = v.iter().map(|&b| b as u8).collect();
                        f.new_dataset_builder().with_data(v.as_slice()).create(name)?;
                    }
                }
            }
            Ok(())
        })
    }

    /// Write a complete new generation of a job's file.
    pub fn write_job(&self, job: &Job, record: &JobRecord) -> Result<()> {
        let path = self.job_path(&job.id);
        write_atomically(&path, |f| {
            put_str(f, "id", &job.id)?;
            put_str(f, "kind", &job.kind.to_string())?;
            put_str(f, "status", record.status.unwrap_or(Status::Pending).as_str())?;
            put_str(f, "diagnosis", &record.diagnosis)?;
            put_str(f, "canonical_parameters", &job.canonical)?;
            put_str(f, "depends_on", job.depends_on.as_deref().unwrap_or(""))?;
            let params = f.create_group("parameters")?;
            for (k, v) in &job.parameters {
                match v {
                    crate::jobs::Value::Text(t) => put_str(&params, k, t)?,
                    _ => put_f64(&params, k, job.real(k).unwrap_or(f64::NAN))?,
                }
            }
            let results = f.create_group("results")?;
            for (k, v) in &record.results {
                put_f64(&results, k, *v)?;
            }
            for (k, v) in &record.notes {
                put_str(&results, k, v)?;
            }
            let cost = f.create_group("cost")?;
            for (k, v) in &record.cost {
                put_f64(&cost, k, *v)?;
            }
            for (k, v) in &record.cost_text {
                put_str(&cost, k, v)?;
            }
            let indicators = f.create_group("indicators")?;
            for (k, v) in &record.indicators {
                put_f64(&indicators, k, *v)?;
            }
            put_str(&indicators, "warnings", &record.warnings.join("\n"))?;
            if !record.series.is_empty() {
                let g = f.create_group("series")?;
                for (k, s) in &record.series {
                    let d = g.new_dataset_builder().with_data(s.values.as_slice()).create(k.as_str())?;
                    put_str(&d, "units", s.units)?;
                    put_str(&d, "description", s.description)?;
                }
            }
            if !record.arrays.is_empty() {
                let g = f.create_group("packing")?;
                for (k, (values, shape)) in &record.arrays {
                    let d = g.new_dataset::<f64>().shape(shape.as_slice()).create(k.as_str())?;
                    d.write_raw(values.as_slice())?;
                }
            }
            if let Some(bytes) = &record.checkpoint {
                let g = f.create_group("checkpoint")?;
                let d = g.new_dataset_builder().with_data(bytes.as_slice()).create("state")?;
                put_str(&d, "format", "bincode 1 of (rodpack_engine::state::SystemState, protocol run state)")?;
            }
            Ok(())
        })
    }

    /// Rewrite `campaign.h5`: the spec, one row per job, and external links to the job files.
    pub fn write_index(
        &self,
        name: &str,
        spec_text: &str,
        spec_hash: &str,
        jobs: &[Job],
        rows: &[(Status, BTreeMap<String, f64>)],
    ) -> Result<()> {
        let path = self.root.join("campaign.h5");
        write_atomically(&path, |f| {
            put_str(f, "name", name)?;
            put_str(f, "spec", spec_text)?;
            put_str(f, "spec_hash", spec_hash)?;
            let index = f.create_group("index")?;
            let strings = |v: Vec<String>| v.iter().map(|s| vlu(s)).collect::<Vec<_>>();
            index.new_dataset_builder().with_data(strings(jobs.iter().map(|j| j.id.clone()).collect()).as_slice()).create("id")?;
            index.new_dataset_builder().with_data(strings(jobs.iter().map(|j| j.kind.to_string()).collect()).as_slice()).create("kind")?;
            index
                .new_dataset_builder()
                .with_data(strings(rows.iter().map(|r| r.0.as_str().to_string()).collect()).as_slice())
                .create("status")?;
            index
                .new_dataset_builder()
                .with_data(strings(jobs.iter().map(|j| j.depends_on.clone().unwrap_or_default()).collect()).as_slice())
                .create("depends_on")?;
            let mut keys: Vec<&String> = jobs.iter().flat_map(|j| j.parameters.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys.into_iter().filter(|k| *k != "packing" && *k != "precision") {
                let col: Vec<f64> = jobs.iter().map(|j| j.real(k).unwrap_or(f64::NAN)).collect();
                index.new_dataset_builder().with_data(col.as_slice()).create(k.as_str())?;
            }
            let mut result_keys: Vec<&String> = rows.iter().flat_map(|r| r.1.keys()).collect();
            result_keys.sort();
            result_keys.dedup();
            for k in result_keys {
                let col: Vec<f64> = rows.iter().map(|r| r.1.get(k).copied().unwrap_or(f64::NAN)).collect();
                index.new_dataset_builder().with_data(col.as_slice()).create(format!("result_{k}").as_str())?;
            }
            let links = f.create_group("jobs")?;
            for j in jobs {
                links.link_external(&format!("jobs/{}.h5", j.id), "/", &j.id)?;
            }
            if self.root.join("report.h5").exists() {
                f.link_external("report.h5", "/", "report")?;
            }
            Ok(())
        })
    }
}
