//! `jobs/<id>.h5`: one job's parameters, status, results, series, cost, indicators and checkpoint.

use super::{attrs, get_str, put_f64, put_str, write_atomically, Result, Status, Store, StoreError};
use crate::{short_hash, JobEntry, Value};
use std::collections::BTreeMap;

/// A 1-D series with its unit and meaning.
#[derive(Clone, Debug, Default)]
pub struct Series {
    pub values: Vec<f64>,
    pub units: &'static str,
    pub description: &'static str,
}

/// The values of a dataset of a snapshot.
#[derive(Clone, Debug, PartialEq)]
pub enum ArrayValues {
    Real(Vec<f64>),
    Whole(Vec<i64>),
}

/// A row-major dataset with its shape and unit.
#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    pub values: ArrayValues,
    pub shape: Vec<usize>,
    pub units: &'static str,
}

/// One configuration a shear job keeps (`snapshots/<k>/`): made from its engine state at a sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Snapshot {
    /// Attributes of the group (`strain`, `requested_strain`, `step`, ...).
    pub attributes: BTreeMap<String, f64>,
    /// Datasets by their path in the group (`positions`, `contacts/normal_force`).
    pub arrays: BTreeMap<String, Array>,
    /// `state`: the engine state (bincode) the rest was made from, read back to resume and to export.
    pub state: Vec<u8>,
}

/// A snapshot as read back: where it stands and its state.
#[derive(Clone, Debug, PartialEq)]
pub struct KeptSnapshot {
    pub strain: f64,
    pub requested_strain: f64,
    pub state: Vec<u8>,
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
    /// `/snapshots/<k>`, in the order taken.
    pub snapshots: Vec<Snapshot>,
}

/// What the report reads of one finished job file.
#[derive(Clone, Debug, Default)]
pub struct JobData {
    pub results: BTreeMap<String, f64>,
    pub cost: BTreeMap<String, f64>,
    pub cost_text: BTreeMap<String, String>,
    pub indicators: BTreeMap<String, f64>,
    pub warnings: String,
    /// `series/strain` and `series/shear_stress` (empty for packings).
    pub strain: Vec<f64>,
    pub shear_stress: Vec<f64>,
}

impl Store {
    /// A job's file, `None` if it has none yet; an error naming the file (and the fix) if it is unreadable
    /// or is not job `id`'s ([`check_identity`]): either way the next run sets it aside.
    fn open_job(&self, id: &str) -> Result<Option<hdf5::File>> {
        let path = self.job_path(id);
        if !path.exists() {
            return Ok(None);
        }
        let corrupt = |what: String| StoreError::Corrupt {
            path: path.display().to_string(),
            message: format!("{what}; the next `campaign run` moves it to jobs/corrupt/ and computes the job again (or delete it)"),
        };
        let file = hdf5::File::open(&path).map_err(|e| corrupt(format!("not a readable job file ({e})")))?;
        check_identity(&file, id).map_err(corrupt)?;
        Ok(Some(file))
    }

    /// Move an unreadable job file to `jobs/corrupt/<id>.h5`, with `<id>.reason` saying why, so the job can be
    /// computed again and nothing is deleted. Returns where it went.
    pub fn set_aside(&self, id: &str, reason: &str) -> Result<std::path::PathBuf> {
        let dir = self.jobs_dir().join("corrupt");
        super::io(&dir, std::fs::create_dir_all(&dir))?;
        let to = dir.join(format!("{id}.h5"));
        super::io(&to, std::fs::rename(self.job_path(id), &to))?;
        let note = dir.join(format!("{id}.reason"));
        super::io(&note, std::fs::write(&note, format!("{reason}\n")))?;
        Ok(to)
    }

    /// The status of a job, and its checkpoint if it has one.
    pub fn read(&self, id: &str) -> Result<(Status, Option<Vec<u8>>)> {
        let Some(file) = self.open_job(id)? else { return Ok((Status::Pending, None)) };
        Ok((status_of(&file), checkpoint_of(&file)))
    }

    /// The status of a job and its diagnosis (why it failed or was skipped; else empty), without its checkpoint.
    pub fn read_status(&self, id: &str) -> Result<(Status, String)> {
        let Some(file) = self.open_job(id)? else { return Ok((Status::Pending, String::new())) };
        Ok((status_of(&file), get_str(&file, "diagnosis").unwrap_or_default()))
    }

    /// The numeric `/parameters` of a job file and the packing it starts from (`depends_on`; empty for a
    /// packing); nothing without a readable file.
    pub fn read_parameters(&self, id: &str) -> (BTreeMap<String, f64>, String) {
        let Some(f) = self.open_job(id).ok().flatten() else { return Default::default() };
        let numbers = f.group("parameters").ok().map(|g| attrs(&g).0).unwrap_or_default();
        (numbers, get_str(&f, "depends_on").unwrap_or_default())
    }

    /// The job a file holds, as its campaign made it (id, kind, packing, canonical text, parameters typed as
    /// written): what the index lists of a job file no campaign file of this run asks for. `None` without a
    /// file; an error for one that cannot be read or is not job `id`'s.
    pub fn read_entry(&self, id: &str) -> Result<Option<JobEntry>> {
        let Some(f) = self.open_job(id)? else { return Ok(None) };
        let mut parameters = BTreeMap::new();
        if let Ok(g) = f.group("parameters") {
            for name in g.attr_names().unwrap_or_default() {
                let Ok(a) = g.attr(&name) else { continue };
                let integer = matches!(a.dtype().and_then(|t| t.to_descriptor()), Ok(hdf5::types::TypeDescriptor::Integer(_)));
                let value = if integer {
                    a.read_scalar::<i64>().ok().map(|v| Value::Int(v as u64))
                } else if let Ok(v) = a.read_scalar::<f64>() {
                    Some(Value::Real(v))
                } else {
                    a.read_scalar::<hdf5::types::VarLenUnicode>().ok().map(|v| Value::Text(v.as_str().to_string()))
                };
                parameters.extend(value.map(|v| (name, v)));
            }
        }
        Ok(Some(JobEntry {
            id: id.to_string(),
            kind: get_str(&f, "kind").unwrap_or_default(),
            depends_on: get_str(&f, "depends_on").filter(|d| !d.is_empty()),
            canonical: get_str(&f, "canonical_parameters").unwrap_or_default(),
            parameters,
            source: get_str(&f, "source").map(std::path::PathBuf::from),
        }))
    }

    /// The `/results` numbers of a job file (empty if none).
    pub fn read_results(&self, id: &str) -> BTreeMap<String, f64> {
        self.open_job(id).ok().flatten().and_then(|f| f.group("results").ok().map(|g| attrs(&g).0)).unwrap_or_default()
    }

    /// Status, diagnosis and what the report needs of a job file (`None` if there is none or it is unreadable).
    pub fn read_job_data(&self, id: &str) -> Option<(Status, String, JobData)> {
        let f = self.open_job(id).ok()??;
        let group = |name: &str| f.group(name).ok().map(|g| attrs(&g)).unwrap_or_default();
        let series = |name: &str| f.dataset(&format!("series/{name}")).and_then(|d| d.read_raw::<f64>()).unwrap_or_default();
        let (cost, cost_text) = group("cost");
        let (indicators, indicator_text) = group("indicators");
        // a store written before an indicator was renamed: under its name now
        let indicators = indicators.into_iter().map(|(k, v)| (crate::indicators::current_name(&k).to_string(), v)).collect();
        let data = JobData {
            results: group("results").0,
            cost,
            cost_text,
            indicators,
            warnings: indicator_text.get("warnings").cloned().unwrap_or_default(),
            strain: series("strain"),
            shear_stress: series("shear_stress"),
        };
        Some((status_of(&f), get_str(&f, "diagnosis").unwrap_or_default(), data))
    }

    /// The snapshots job `id` keeps, in the order taken (none without a file or snapshots).
    pub fn read_snapshots(&self, id: &str) -> Result<Vec<KeptSnapshot>> {
        let Some(file) = self.open_job(id)? else { return Ok(Vec::new()) };
        let mut out = Vec::new();
        while let Ok(g) = file.group(&format!("snapshots/{}", out.len())) {
            let number = |name: &str| g.attr(name).and_then(|a| a.read_scalar::<f64>()).unwrap_or(f64::NAN);
            let state = g.dataset("state").and_then(|d| d.read_raw::<u8>());
            let state = super::h5(&self.job_path(id), state)?;
            out.push(KeptSnapshot { strain: number("strain"), requested_strain: number("requested_strain"), state });
        }
        Ok(out)
    }

    /// Write a complete new generation of a job's file.
    pub fn write_job(&self, job: &JobEntry, record: &JobRecord) -> Result<()> {
        let path = self.job_path(&job.id);
        write_atomically(&path, |f| {
            put_str(f, "id", &job.id)?;
            put_str(f, "kind", &job.kind)?;
            put_str(f, "status", record.status.unwrap_or(Status::Pending).as_str())?;
            put_str(f, "diagnosis", &record.diagnosis)?;
            put_str(f, "canonical_parameters", &job.canonical)?;
            put_str(f, "depends_on", job.depends_on.as_deref().unwrap_or(""))?;
            if let Some(source) = &job.source {
                put_str(f, "source", &source.display().to_string())?;
            }
            let params = f.create_group("parameters")?;
            for (k, v) in &job.parameters {
                // typed as in the campaign file, so readers get integers back as integers
                match v {
                    Value::Text(t) => put_str(&params, k, t)?,
                    Value::Int(i) => params.new_attr::<i64>().shape(()).create(k.as_str())?.write_scalar(&(*i as i64))?,
                    Value::Real(x) => put_f64(&params, k, *x)?,
                }
            }
            let results = f.create_group("results")?;
            for (k, v) in &record.results {
                put_f64(&results, k, *v)?;
            }
            for (k, v) in &record.notes {
                put_str(&results, k, v)?;
            }
            // attributes have no attributes: the unit of each result is an attribute of `results/units`
            let units = results.create_group("units")?;
            for k in record.results.keys() {
                put_str(&units, k, crate::units::of(k))?;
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
            if !record.snapshots.is_empty() {
                let all = f.create_group("snapshots")?;
                for (k, snapshot) in record.snapshots.iter().enumerate() {
                    write_snapshot(&all.create_group(&k.to_string())?, snapshot)?;
                }
            }
            if let Some(bytes) = &record.checkpoint {
                let g = f.create_group("checkpoint")?;
                let d = g.new_dataset_builder().with_data(bytes.as_slice()).create("state")?;
                put_str(
                    &d,
                    "format",
                    "rodpack_campaign::kept header, then bincode 1 of (rodpack_engine::state::SystemState, protocol run state)",
                )?;
            }
            Ok(())
        })
    }
}

/// `snapshots/<k>/`: its attributes, its datasets (in subgroups where a path has one) and its state.
fn write_snapshot(g: &hdf5::Group, snapshot: &Snapshot) -> hdf5::Result<()> {
    for (k, v) in &snapshot.attributes {
        put_f64(g, k, *v)?;
    }
    for (path, array) in &snapshot.arrays {
        let (parent, name) = match path.rsplit_once('/') {
            Some((sub, name)) => (g.group(sub).or_else(|_| g.create_group(sub))?, name),
            None => (g.clone(), path.as_str()),
        };
        let d = match &array.values {
            ArrayValues::Real(v) => {
                let d = parent.new_dataset::<f64>().shape(array.shape.as_slice()).create(name)?;
                d.write_raw(v.as_slice())?;
                d
            }
            ArrayValues::Whole(v) => {
                let d = parent.new_dataset::<i64>().shape(array.shape.as_slice()).create(name)?;
                d.write_raw(v.as_slice())?;
                d
            }
        };
        put_str(&d, "units", array.units)?;
    }
    let d = g.new_dataset_builder().with_data(snapshot.state.as_slice()).create("state")?;
    put_str(&d, "format", "rodpack_campaign::kept header, then bincode 1 of (rodpack_engine::state::SystemState, ())")
}

/// A job file anywhere (another store's `jobs/<id>.h5`, to import its packing): its kind, status and
/// `checkpoint/state`.
pub fn read_job_file(path: &std::path::Path) -> Result<(String, Status, Option<Vec<u8>>)> {
    let file = hdf5::File::open(path)
        .map_err(|e| StoreError::Corrupt { path: path.display().to_string(), message: format!("not a readable job file ({e})") })?;
    Ok((get_str(&file, "kind").unwrap_or_default(), status_of(&file), checkpoint_of(&file)))
}

/// A job file is not trusted by its name: the id inside it must be the one its name gives, and its
/// canonical parameters must be that job's (the id is their hash), so that a file copied or renamed from
/// another job or store is not taken for this one. A file without an id (none is written so) fails too.
fn check_identity(file: &hdf5::File, id: &str) -> std::result::Result<(), String> {
    let inside = get_str(file, "id").unwrap_or_default();
    if inside != id {
        return Err(format!("the file holds job {inside:?}, not job {id} its name says (renamed or copied from elsewhere)"));
    }
    let canonical = get_str(file, "canonical_parameters").unwrap_or_default();
    if short_hash(&canonical) != id {
        let one_line = canonical.trim_end().replace('\n', " ");
        return Err(format!("its parameters ({one_line}) are not those of job {id} (the id is the hash of a job's parameters: edited or copied from elsewhere)"));
    }
    Ok(())
}

fn checkpoint_of(file: &hdf5::File) -> Option<Vec<u8>> {
    file.dataset("checkpoint/state").ok().and_then(|d| d.read_raw::<u8>().ok())
}

fn status_of(file: &hdf5::File) -> Status {
    Status::parse(&get_str(file, "status").unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::indicators::TIME_STEP_OVER_NETWORK_LIMIT;

    /// A job file written before the indicator had a name of its own is read with it under its name now.
    #[test]
    fn an_indicator_stored_under_its_old_name_is_read_under_its_new_one() {
        let root = std::env::temp_dir().join(format!("rodpack-store-renamed-indicator-{}", std::process::id()));
        let store = Store::open(&root).unwrap();
        let canonical = "kind=ramp\nstrain_rate=0.001\n".to_string();
        let job = JobEntry {
            id: short_hash(&canonical),
            kind: "ramp".into(),
            depends_on: None,
            canonical,
            parameters: BTreeMap::new(),
            source: None,
        };
        let record = |name: &str| JobRecord {
            status: Some(Status::Done),
            indicators: BTreeMap::from([(name.to_string(), 0.5), ("max_overlap_ratio".to_string(), 0.01)]),
            ..Default::default()
        };
        for name in ["time_step_over_limit", TIME_STEP_OVER_NETWORK_LIMIT] {
            store.write_job(&job, &record(name)).unwrap();
            let (_, _, data) = store.read_job_data(&job.id).unwrap();
            assert_eq!(data.indicators.get(TIME_STEP_OVER_NETWORK_LIMIT), Some(&0.5), "stored as {name}: {:?}", data.indicators);
            assert!(!data.indicators.contains_key("time_step_over_limit"));
            assert_eq!(data.indicators.get("max_overlap_ratio"), Some(&0.01));
        }
        std::fs::remove_dir_all(&root).unwrap();
    }
}
