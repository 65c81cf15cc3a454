//! `campaign.h5`: the spec, one row per job (status, parameters, headline results, the campaign files that
//! asked for it) and links to the job files. The rows are the campaign's jobs in plan order, then every
//! other job file the store holds (of an earlier version of the file, or of another campaign file run on
//! it), so a store never loses sight of a finished job. The runner keeps the table in memory and updates a
//! row as each job ends, so writing the index (still a whole new file each time, see the module page) reads
//! no job file.

use super::{put_str, put_strings, write_atomically, CampaignRecord, Result, Status, Store};
use crate::{short_hash, JobEntry, Value};
use std::collections::{BTreeMap, HashMap};

/// What the index says of one job.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct IndexRow {
    pub status: Status,
    /// The job's `/results` numbers (empty until it is done).
    pub results: BTreeMap<String, f64>,
    /// The bounds of a healthy run a done job crossed (its `indicators@warnings`, one per line).
    pub warnings: String,
}

/// Every job of the campaign in plan order, then the store's other job files, each with its row.
#[derive(Clone, Debug)]
pub struct IndexTable {
    jobs: Vec<JobEntry>,
    rows: Vec<IndexRow>,
    position: HashMap<String, usize>,
    /// The campaign files that ran on the store ([`Store::campaigns`]).
    campaigns: Vec<CampaignRecord>,
}

impl IndexTable {
    /// The rows as the job files say (one read of each; a missing or unreadable file is pending), with the
    /// store's job files that `jobs` does not hold after them (those that can be read: an unreadable one is
    /// set aside by a run of its own campaign).
    pub fn read(store: &Store, jobs: &[JobEntry]) -> IndexTable {
        let asked: std::collections::HashSet<&str> = jobs.iter().map(|j| j.id.as_str()).collect();
        let others: Vec<JobEntry> = store
            .job_file_ids()
            .into_iter()
            .filter(|id| !asked.contains(id.as_str()))
            .filter_map(|id| store.read_entry(&id).ok().flatten())
            .collect();
        let all: Vec<JobEntry> = jobs.iter().cloned().chain(others).collect();
        let rows = all
            .iter()
            .map(|j| match store.read_job_data(&j.id) {
                Some((status, _, d)) => IndexRow { status, results: d.results, warnings: d.warnings },
                None => IndexRow::default(),
            })
            .collect();
        let position = all.iter().enumerate().map(|(k, j)| (j.id.clone(), k)).collect();
        IndexTable { jobs: all, rows, position, campaigns: store.campaigns() }
    }

    /// For each job, the campaign files (their hashes, oldest first by the second of their first run, then by
    /// hash; one space between) that asked for it.
    fn asked_by(&self) -> Vec<String> {
        let mut by: HashMap<&str, Vec<&str>> = HashMap::new();
        for c in &self.campaigns {
            for id in &c.jobs {
                by.entry(id.as_str()).or_default().push(c.spec_hash.as_str());
            }
        }
        self.jobs.iter().map(|j| by.get(j.id.as_str()).map(|h| h.join(" ")).unwrap_or_default()).collect()
    }

    /// Set the row of job `id` (one of the table's jobs).
    pub fn update(&mut self, id: &str, row: IndexRow) {
        let k = self.position[id];
        self.rows[k] = row;
    }

    pub fn rows(&self) -> impl Iterator<Item = (&JobEntry, &IndexRow)> {
        self.jobs.iter().zip(&self.rows)
    }
}

impl Store {
    /// Write `campaign.h5` of campaign `name` with file text `spec_text` from `table`.
    pub fn write_index(&self, name: &str, spec_text: &str, table: &IndexTable) -> Result<()> {
        let jobs = &table.jobs;
        let path = self.root.join("campaign.h5");
        write_atomically(&path, |f| {
            put_str(f, "name", name)?;
            put_str(f, "spec", spec_text)?;
            put_str(f, "spec_hash", &short_hash(spec_text))?;
            let index = f.create_group("index")?;
            put_strings(&index, "id", jobs.iter().map(|j| j.id.as_str()))?;
            let kinds: Vec<String> = jobs.iter().map(|j| j.kind.clone()).collect();
            put_strings(&index, "kind", kinds.iter().map(String::as_str))?;
            put_strings(&index, "status", table.rows.iter().map(|r| r.status.as_str()))?;
            put_strings(&index, "depends_on", jobs.iter().map(|j| j.depends_on.as_deref().unwrap_or_default()))?;
            put_strings(&index, "warnings", table.rows.iter().map(|r| r.warnings.as_str()))?;
            put_strings(&index, "campaigns", table.asked_by().iter().map(String::as_str))?;
            // the campaign files of the `campaigns` column: their names, texts and first runs
            let campaigns = f.create_group("campaigns")?;
            for c in &table.campaigns {
                let g = campaigns.create_group(&c.spec_hash)?;
                put_str(&g, "name", &c.name)?;
                put_str(&g, "first_run", &c.first_run)?;
                put_str(&g, "spec", &c.spec)?;
            }
            let with_units = |d: hdf5::Dataset, name: &str| put_str(&d, "units", crate::units::of(name));
            let parameters: Vec<&BTreeMap<String, Value>> = jobs.iter().map(|j| &j.parameters).collect();
            let mut keys: Vec<&String> = parameters.iter().flat_map(|p| p.keys()).collect();
            keys.sort();
            keys.dedup();
            // one column per parameter (the packing's id and the precision are text): numbers as numbers (NaN
            // for a job without it), a text parameter (`box_rule`, `start`, `snapshots`, an imported packing's
            // file hash) as text (empty for a job without it)
            for k in keys.into_iter().filter(|k| *k != "packing" && *k != "precision") {
                if parameters.iter().any(|p| p.get(k.as_str()).is_some_and(|v| v.number().is_none())) {
                    let texts: Vec<String> = parameters.iter().map(|p| p.get(k.as_str()).map(|v| v.plain()).unwrap_or_default()).collect();
                    put_strings(&index, k, texts.iter().map(String::as_str))?;
                    continue;
                }
                let col: Vec<f64> = parameters.iter().map(|p| p.get(k.as_str()).and_then(Value::number).unwrap_or(f64::NAN)).collect();
                with_units(index.new_dataset_builder().with_data(col.as_slice()).create(k.as_str())?, k)?;
            }
            let mut result_keys: Vec<&String> = table.rows.iter().flat_map(|r| r.results.keys()).collect();
            result_keys.sort();
            result_keys.dedup();
            for k in result_keys {
                let col: Vec<f64> = table.rows.iter().map(|r| r.results.get(k).copied().unwrap_or(f64::NAN)).collect();
                with_units(index.new_dataset_builder().with_data(col.as_slice()).create(format!("result_{k}").as_str())?, k)?;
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

    /// Rewrite `campaign.h5` from the job files (after a report, to link it; the runner keeps its own table),
    /// unless it is up to date: nothing is written then, so a run with nothing to do works on a read-only store.
    pub fn rewrite_index(&self, name: &str, spec_text: &str, jobs: &[JobEntry]) -> Result<()> {
        if self.index_is_current(spec_text, jobs) {
            return Ok(());
        }
        self.write_index(name, spec_text, &IndexTable::read(self, jobs))
    }

    /// `campaign.h5` holds this spec and is newer than every job file (the campaign's and the others), every
    /// campaign record and the report.
    fn index_is_current(&self, spec_text: &str, jobs: &[JobEntry]) -> bool {
        let modified = |p: &std::path::Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
        let path = self.root.join("campaign.h5");
        let Some(written) = modified(&path) else { return false };
        let same_spec = hdf5::File::open(&path).ok().and_then(|f| super::get_str(&f, "spec")).is_some_and(|s| s == spec_text);
        let older = |p: std::path::PathBuf| modified(&p).is_none_or(|t| t <= written);
        let records = std::fs::read_dir(self.campaigns_dir()).into_iter().flatten().flatten().map(|e| e.path());
        same_spec
            && older(self.root.join("report.h5"))
            && jobs.iter().all(|j| older(self.job_path(&j.id)))
            && self.job_file_ids().iter().all(|id| older(self.job_path(id)))
            && records.into_iter().all(older)
    }
}
