//! `campaigns/<spec_hash>.json`: every campaign file that has run on the store, with the jobs it asks for.
//!
//! A store is shared by the campaign files that name it: an edited file (one `mu` dropped), a second study
//! with `--store` of the first. The job files stay, whoever asked for them, and the index lists every one
//! ([`crate::IndexTable`]), each with the campaign files (by the hash of their text) that asked for it, read
//! from these records. A record is written when its campaign first runs on the store (and again only if its
//! jobs change, as an imported packing's file does), never by a read-only command.

use super::{io, Result, Store};
use crate::{host, short_hash};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::path::PathBuf;

/// One campaign file that ran on the store.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CampaignRecord {
    /// The first 16 hex digits of the SHA-256 of its text (the index's `spec_hash` when it wrote the index).
    pub spec_hash: String,
    pub name: String,
    /// When it first ran on this store (ISO 8601, UTC).
    pub first_run: String,
    /// Its text, as read.
    pub spec: String,
    /// The ids of the jobs it asks for, in plan order.
    pub jobs: Vec<String>,
}

impl Store {
    /// `campaigns/`: one record per campaign file that has run on the store.
    pub fn campaigns_dir(&self) -> PathBuf {
        self.root.join("campaigns")
    }

    /// Record that campaign `name` with text `spec_text` asks for the jobs `ids` (nothing is written when the
    /// record says so already). Returns the record.
    pub fn record_campaign(&self, name: &str, spec_text: &str, ids: &[String]) -> Result<CampaignRecord> {
        let spec_hash = short_hash(spec_text);
        let path = self.campaigns_dir().join(format!("{spec_hash}.json"));
        let earlier = self.campaigns().into_iter().find(|c| c.spec_hash == spec_hash);
        if let Some(c) = earlier.as_ref().filter(|c| c.jobs == ids && c.spec == spec_text) {
            return Ok(c.clone());
        }
        let record = CampaignRecord {
            spec_hash,
            name: name.to_string(),
            first_run: earlier.map(|c| c.first_run).unwrap_or_else(|| host::iso_time(host::now())),
            spec: spec_text.to_string(),
            jobs: ids.to_vec(),
        };
        io(&self.campaigns_dir(), std::fs::create_dir_all(self.campaigns_dir()))?;
        let text = serde_json::to_string_pretty(&record).expect("a campaign record is plain data");
        // a new file beside the old one, renamed over it: a reader sees one generation or the other
        let tmp = path.with_extension(format!("json.{}.tmp", std::process::id()));
        io(&tmp, std::fs::write(&tmp, text).and_then(|_| std::fs::File::open(&tmp)?.sync_all()))?;
        io(&path, std::fs::rename(&tmp, &path))?;
        Ok(record)
    }

    /// The campaign files that have run on the store, oldest first (none for a store from before the
    /// records, or one nothing has run on). A record that cannot be read is left out.
    pub fn campaigns(&self) -> Vec<CampaignRecord> {
        let Ok(entries) = std::fs::read_dir(self.campaigns_dir()) else { return Vec::new() };
        let mut out: Vec<CampaignRecord> = entries
            .flatten()
            .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
            .filter_map(|e| serde_json::from_str(&std::fs::read_to_string(e.path()).ok()?).ok())
            .collect();
        out.sort_by(|a, b| (&a.first_run, &a.spec_hash).cmp(&(&b.first_run, &b.spec_hash)));
        out
    }

    /// The ids of the job files in `jobs/` (the files set aside in `jobs/corrupt/` and temporaries are not).
    pub fn job_file_ids(&self) -> BTreeSet<String> {
        let Ok(entries) = std::fs::read_dir(self.jobs_dir()) else { return BTreeSet::new() };
        entries
            .flatten()
            .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
            .filter_map(|e| e.file_name().to_str()?.strip_suffix(".h5").map(str::to_string))
            .filter(|id| !id.contains('.'))
            .collect()
    }
}
