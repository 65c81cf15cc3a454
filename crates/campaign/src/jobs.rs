//! Grid expansion into jobs, and job identity.
//!
//! A job's id is the first 16 hex digits of the SHA-256 of its canonical text: its kind and its parameters
//! as `key=value` lines in sorted key order, numbers written exactly (Rust's shortest round-trip form,
//! `inf` for infinite friction). Growing a grid therefore reuses the ids of the jobs it already had, and
//! changing one value makes a new job. A shear job's parameters include the id of its packing.
//! The backend is not part of the identity (backends agree to their stated tolerances); the precision is.
//! A key added later stays out of the canonical text at its default (`box_rule`, `modulus_window`), so
//! the jobs of existing stores keep their ids. An imported packing (`packing: { from: FILE }`) has no
//! seed; the SHA-256 of its file (`source_sha256`) stands in its identity for where FIRE starts.

use crate::import::SOURCE_SHA256;
use crate::spec::{BoxRule, CampaignSpec, LawGrid, OneOrMany, PackingGrid, PackingStart, ProtocolGrid, ProtocolKind, RodCount};
use rodpack_engine::neighbour::DEFAULT_SKIN;
use rodpack_engine::packing::smallest_admitted_even_n;
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum JobKind {
    Packing,
    Ramp,
    Oscillate,
    Quasistatic,
}

impl fmt::Display for JobKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            JobKind::Packing => "packing",
            JobKind::Ramp => "ramp",
            JobKind::Oscillate => "oscillate",
            JobKind::Quasistatic => "quasistatic",
        })
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Value {
    Int(u64),
    Real(f64),
    Text(String),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Int(v) => write!(f, "{v}"),
            Value::Real(v) => write!(f, "{v:?}"),
            Value::Text(v) => write!(f, "{v:?}"),
        }
    }
}

impl Value {
    /// The value as a person reads it: numbers as in the canonical text, text without its quotes.
    pub fn plain(&self) -> String {
        match self {
            Value::Text(t) => t.clone(),
            number => number.to_string(),
        }
    }

    /// The value in a table's column `key`: an imported file's SHA-256 by its first 12 hex digits, anything
    /// else whole, text in quotes where `quoted` (as the plan shows it) or without ([`Value::plain`]).
    pub fn in_column(&self, key: &str, quoted: bool) -> String {
        match self {
            Value::Text(t) if key == SOURCE_SHA256 => t.chars().take(12).collect(),
            v if quoted => v.to_string(),
            v => v.plain(),
        }
    }

    /// A number as `f64` (an integer converted); `None` for text.
    pub fn number(&self) -> Option<f64> {
        match self {
            Value::Real(v) => Some(*v),
            Value::Int(v) => Some(*v as f64),
            Value::Text(_) => None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Job {
    pub id: String,
    pub kind: JobKind,
    pub parameters: BTreeMap<String, Value>,
    /// The packing a shear job starts from.
    pub depends_on: Option<String>,
    /// The text the id is the hash of.
    pub canonical: String,
    /// The file an imported packing is read from (`packing: { from: FILE }`); not part of the identity,
    /// which holds the file's hash (`source_sha256`), so a file moved is the same job.
    pub source: Option<PathBuf>,
}

impl Job {
    fn new(kind: JobKind, parameters: BTreeMap<String, Value>, depends_on: Option<String>) -> Self {
        let mut canonical = format!("kind={kind}\n");
        for (k, v) in &parameters {
            canonical.push_str(&format!("{k}={v}\n"));
        }
        Job { id: short_hash(&canonical), kind, parameters, depends_on, canonical, source: None }
    }

    /// A number parameter (an integer as `f64`); `None` if absent or text.
    pub fn real(&self, key: &str) -> Option<f64> {
        self.parameters.get(key)?.number()
    }
}

/// The first 16 hex digits of the SHA-256 of `text`: a job's id (of its canonical text) and the index's
/// `spec_hash` (of the campaign file).
pub fn short_hash(text: &str) -> String {
    hex_sha256(text.as_bytes())[..16].to_string()
}

/// The SHA-256 of `bytes` in hex (64 digits).
pub fn hex_sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// FIRE tolerance when the file gives none.
pub const DEFAULT_FIRE_TOLERANCE: f64 = 1e-10;

/// The jobs of a campaign, and what `plan` says about how they were formed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Expansion {
    /// Every job once, in plan order.
    pub jobs: Vec<Job>,
    /// Jobs that the grids give more than once, merged into one (one line per block that repeats them),
    /// then the file of each imported packing.
    pub notes: Vec<String>,
}

/// Every job of the campaign: the packings of every grid first, then the shear jobs in the order of the
/// protocol list, each over every packing and, for ramps and oscillations, every law of the block (its
/// own `law`, or the campaign's). Law defaults are MODEL.md's: `k_n = 1`, `k_t = 2/7 k_n`, `c_n = 0.5`,
/// `c_t = 0.1 c_n`. A job given twice (a value repeated, two grids or blocks that overlap) is one job.
pub fn expand(spec: &CampaignSpec) -> Vec<Job> {
    expansion(spec).jobs
}

/// [`expand`], with the notes of the jobs merged.
pub fn expansion(spec: &CampaignSpec) -> Expansion {
    let precision = Value::Text(format!("{:?}", spec.precision).to_lowercase());
    let mut merged = Merged::default();
    for (place, grid) in spec.packing.grids() {
        for params in packing_parameters(grid, &precision) {
            let mut job = Job::new(JobKind::Packing, params, None);
            if let Some(imported) = grid.imported.as_ref().filter(|_| !merged.first.contains_key(&job.id)) {
                merged.imports.push(format!(
                    "{place}: packing {} is imported from {} (SHA-256 {}...)",
                    job.id,
                    imported.path.display(),
                    &imported.sha256[..12]
                ));
                job.source = Some(imported.path.clone());
            }
            merged.add(job, &place);
        }
    }
    let packings = merged.jobs.clone();
    for (k, protocol) in spec.protocols.iter().enumerate() {
        let place = format!("protocols[{k}]");
        let laws = protocol.law(spec).map(law_parameters).unwrap_or_default();
        for packing in &packings {
            for job in shear_jobs(protocol, &laws, packing, &precision) {
                merged.add(job, &place);
            }
        }
    }
    merged.finish()
}

/// Jobs collected once each, with where the repeats came from.
#[derive(Default)]
struct Merged {
    jobs: Vec<Job>,
    /// The place in the file (`packing[1]`, `protocols[0]`) that first gave each id.
    first: HashMap<String, String>,
    /// `(place, place that gave them first)` and how many jobs it repeats, in the order met.
    repeats: Vec<((String, String), usize)>,
    /// A line for each imported packing: its file.
    imports: Vec<String>,
}

impl Merged {
    fn add(&mut self, job: Job, place: &str) {
        let Some(first) = self.first.get(&job.id) else {
            self.first.insert(job.id.clone(), place.to_string());
            self.jobs.push(job);
            return;
        };
        let key = (place.to_string(), first.clone());
        match self.repeats.iter_mut().find(|(k, _)| *k == key) {
            Some((_, count)) => *count += 1,
            None => self.repeats.push((key, 1)),
        }
    }

    fn finish(self) -> Expansion {
        let notes = self
            .repeats
            .into_iter()
            .map(|((place, first), count)| {
                let jobs = if count == 1 { "1 job".to_string() } else { format!("{count} jobs") };
                if place == first {
                    format!("{place} gives {jobs} more than once (a value repeated in its grid): merged, each runs once")
                } else {
                    format!("{place} gives {jobs} that {first} gives already: merged, each runs once")
                }
            })
            .chain(self.imports)
            .collect();
        Expansion { jobs: self.jobs, notes }
    }
}

/// The parameters of every packing of one grid (`n: auto` resolved at each alpha and phi).
fn packing_parameters(grid: &PackingGrid, precision: &Value) -> Vec<BTreeMap<String, Value>> {
    let tolerances = grid.fire_tolerance.as_ref().map(|t| t.values()).unwrap_or_else(|| vec![DEFAULT_FIRE_TOLERANCE]);
    // at its default the rule stays out of the identity: the ids of existing stores hold
    let box_rule = (grid.box_rule != BoxRule::default()).then(|| ("box_rule".to_string(), Value::Text(grid.box_rule.as_str().to_string())));
    if let Some(imported) = &grid.imported {
        // no seed and no start: the file's hash stands for where FIRE starts
        return tolerances
            .iter()
            .map(|&tol| {
                let mut params = BTreeMap::from([
                    ("n".to_string(), Value::Int(imported.n as u64)),
                    ("alpha".to_string(), Value::Real(imported.alpha)),
                    ("phi".to_string(), Value::Real(imported.phi)),
                    ("fire_tolerance".to_string(), Value::Real(tol)),
                    ("precision".to_string(), precision.clone()),
                    (SOURCE_SHA256.to_string(), Value::Text(imported.sha256.clone())),
                ]);
                params.extend(box_rule.clone());
                params
            })
            .collect();
    }
    let mut out = Vec::new();
    for count in grid.counts() {
        for &alpha in &grid.alphas() {
            for &phi in &grid.phis() {
                let n = match count {
                    RodCount::Given(n) => n,
                    RodCount::Auto => {
                        match smallest_admitted_even_n(alpha, phi, DEFAULT_SKIN, grid.box_rule, grid.n_min.unwrap_or(0)) {
                            Ok(n) => n,
                            // refused when the file was read
                            Err(_) => continue,
                        }
                    }
                };
                for &seed in &grid.seeds() {
                    for &tol in &tolerances {
                        let mut params = BTreeMap::from([
                            ("n".to_string(), Value::Int(n as u64)),
                            ("alpha".to_string(), Value::Real(alpha)),
                            ("phi".to_string(), Value::Real(phi)),
                            ("seed".to_string(), Value::Int(seed)),
                            ("fire_tolerance".to_string(), Value::Real(tol)),
                            ("precision".to_string(), precision.clone()),
                        ]);
                        params.extend(box_rule.clone());
                        // only a start other than the default is a parameter: the random start's jobs keep the ids
                        // they had before starts could be chosen
                        if grid.start == Some(PackingStart::Compress) {
                            params.insert("start".to_string(), Value::Text("compress".into()));
                        }
                        out.push(params);
                    }
                }
            }
        }
    }
    out
}

/// Every law of a law grid, as job parameters.
fn law_parameters(law: &LawGrid) -> Vec<BTreeMap<String, Value>> {
    let k_n = law.k_n.unwrap_or(1.0);
    let k_ts = law.k_t.as_ref().map(|k| k.values()).unwrap_or_else(|| vec![2.0 / 7.0 * k_n]);
    let c_n = law.c_n.unwrap_or(0.5);
    let c_ts = law.c_t.as_ref().map(|c| c.values()).unwrap_or_else(|| vec![0.1 * c_n]);
    let mut laws = Vec::new();
    for mu in law.mu.values() {
        for &c_t in &c_ts {
            for &k_t in &k_ts {
                laws.push(BTreeMap::from([
                    ("k_n".to_string(), Value::Real(k_n)),
                    ("k_t".to_string(), Value::Real(k_t)),
                    ("c_n".to_string(), Value::Real(c_n)),
                    ("c_t".to_string(), Value::Real(c_t)),
                    ("mu".to_string(), Value::Real(mu.0)),
                ]));
            }
        }
    }
    laws
}

/// A ramp's `snapshots` as one parameter: the strains ascending, each once, in the canonical number form,
/// separated by commas (the order and repeats of the file do not make another job).
fn snapshot_list(strains: &[f64]) -> Value {
    let mut s = strains.to_vec();
    s.sort_by(f64::total_cmp);
    s.dedup();
    Value::Text(s.iter().map(|g| format!("{g:?}")).collect::<Vec<_>>().join(","))
}

/// The jobs of one protocol block from one packing, over `laws` (the block's law grid).
fn shear_jobs(protocol: &ProtocolGrid, laws: &[BTreeMap<String, Value>], packing: &Job, precision: &Value) -> Vec<Job> {
    let base = BTreeMap::from([("packing".to_string(), Value::Text(packing.id.clone())), ("precision".to_string(), precision.clone())]);
    let job = |kind: JobKind, extra: &[(&str, Value)], law: Option<&BTreeMap<String, Value>>| {
        let mut m = base.clone();
        if let Some(l) = law {
            m.extend(l.clone());
        }
        m.extend(extra.iter().map(|(k, v)| (k.to_string(), v.clone())));
        Job::new(kind, m, Some(packing.id.clone()))
    };
    let values = |v: &Option<OneOrMany<f64>>| v.as_ref().map(|v| v.values()).unwrap_or_default();
    let mut out = Vec::new();
    match protocol.kind {
        ProtocolKind::Ramp => {
            // one entry per time step: absolute, relative to the default or to the limit, or the default
            let mut steps: Vec<Option<(&str, f64)>> = Vec::new();
            for (key, given) in protocol.time_steps() {
                steps.extend(values(given).into_iter().map(|v| Some((key, v))));
            }
            if steps.is_empty() {
                steps.push(None);
            }
            for l in laws {
                for rate in values(&protocol.strain_rate) {
                    let mu = l["mu"].number().expect("mu is a number");
                    let finals = match (&protocol.final_strain, protocol.final_strain_per_mu) {
                        (Some(f), _) => f.values(),
                        (None, Some(k)) => vec![k * mu],
                        (None, None) => vec![],
                    };
                    for f in finals {
                        for step in &steps {
                            let mut extra = vec![("strain_rate", Value::Real(rate)), ("final_strain", Value::Real(f))];
                            if let Some(s) = protocol.sampling {
                                extra.push(("smallest_strain", Value::Real(s.smallest_strain)));
                                extra.push(("per_decade", Value::Int(s.per_decade as u64)));
                                extra.push(("linear", Value::Int(s.linear as u64)));
                            }
                            if let Some((key, v)) = step {
                                extra.push((key, Value::Real(*v)));
                            }
                            if let Some([lo, hi]) = protocol.modulus_window {
                                extra.push(("modulus_window_lo", Value::Real(lo)));
                                extra.push(("modulus_window_hi", Value::Real(hi)));
                            }
                            if let Some(strains) = &protocol.snapshots {
                                extra.push(("snapshots", snapshot_list(strains)));
                            }
                            if let Some(k) = protocol.snapshots_per_decade {
                                extra.push(("snapshots_per_decade", Value::Int(k as u64)));
                            }
                            out.push(job(JobKind::Ramp, &extra, Some(l)));
                        }
                    }
                }
            }
        }
        ProtocolKind::Oscillate => {
            let (Some(cycles), Some(samples_per_cycle)) = (protocol.cycles, protocol.samples_per_cycle) else {
                return out; // refused when the file was read
            };
            for l in laws {
                for a in values(&protocol.amplitude) {
                    for rate in values(&protocol.strain_rate) {
                        let mut extra = vec![
                            ("amplitude", Value::Real(a)),
                            ("strain_rate", Value::Real(rate)),
                            ("cycles", Value::Int(cycles as u64)),
                            ("samples_per_cycle", Value::Int(samples_per_cycle as u64)),
                        ];
                        if let Some(w) = protocol.omega {
                            extra.push(("omega", Value::Real(w)));
                        }
                        out.push(job(JobKind::Oscillate, &extra, Some(l)));
                    }
                }
            }
        }
        ProtocolKind::Quasistatic => {
            for step in values(&protocol.strain_step) {
                for f in values(&protocol.final_strain) {
                    let extra = [
                        ("strain_step", Value::Real(step)),
                        ("final_strain", Value::Real(f)),
                        ("fire_tolerance", packing.parameters["fire_tolerance"].clone()),
                    ];
                    out.push(job(JobKind::Quasistatic, &extra, None));
                }
            }
        }
    }
    out
}
