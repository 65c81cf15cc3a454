//! Grid expansion into jobs, and job identity.
//!
//! A job's id is the first 16 hex digits of the SHA-256 of its canonical text: its kind and its parameters
//! as `key=value` lines in sorted key order, numbers written exactly (Rust's shortest round-trip form,
//! `inf` for infinite friction). Growing a grid therefore reuses the ids of the jobs it already had, and
//! changing one value makes a new job. A shear job's parameters include the id of its packing.
//! The backend is not part of the identity (backends agree to their stated tolerances); the precision is.

use crate::spec::{CampaignSpec, PackingStart, ProtocolGrid};
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::fmt;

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
}

impl Job {
    fn new(kind: JobKind, parameters: BTreeMap<String, Value>, depends_on: Option<String>) -> Self {
        let mut canonical = format!("kind={kind}\n");
        for (k, v) in &parameters {
            canonical.push_str(&format!("{k}={v}\n"));
        }
        Job { id: short_hash(&canonical), kind, parameters, depends_on, canonical }
    }

    /// A number parameter (an integer as `f64`); `None` if absent or text.
    pub fn real(&self, key: &str) -> Option<f64> {
        self.parameters.get(key)?.number()
    }
}

/// The first 16 hex digits of the SHA-256 of `text`: a job's id (of its canonical text) and the index's
/// `spec_hash` (of the campaign file).
pub fn short_hash(text: &str) -> String {
    Sha256::digest(text.as_bytes()).iter().take(8).map(|b| format!("{b:02x}")).collect()
}

/// FIRE tolerance when the file gives none.
pub const DEFAULT_FIRE_TOLERANCE: f64 = 1e-10;

/// Every job of the campaign: the packings first, then the shear jobs in the order of the protocol list,
/// each over every packing and, for ramps and oscillations, every law. Law defaults are MODEL.md's:
/// `k_n = 1`, `k_t = 2/7 k_n`, `c_n = 0.5`, `c_t = 0.1 c_n`.
pub fn expand(spec: &CampaignSpec) -> Vec<Job> {
    let p = &spec.packing;
    let precision = Value::Text(format!("{:?}", spec.precision).to_lowercase());
    let tolerances = p.fire_tolerance.as_ref().map(|t| t.values()).unwrap_or_else(|| vec![DEFAULT_FIRE_TOLERANCE]);
    let mut packings = Vec::new();
    for &n in &p.n.values() {
        for &alpha in &p.alpha.values() {
            for &phi in &p.phi.values() {
                for &seed in &p.seed.values() {
                    for &tol in &tolerances {
                        let mut params = BTreeMap::from([
                            ("n".to_string(), Value::Int(n as u64)),
                            ("alpha".to_string(), Value::Real(alpha)),
                            ("phi".to_string(), Value::Real(phi)),
                            ("seed".to_string(), Value::Int(seed)),
                            ("fire_tolerance".to_string(), Value::Real(tol)),
                            ("precision".to_string(), precision.clone()),
                        ]);
                        // only a start other than the default is a parameter: the random start's jobs keep
                        // the ids they had before starts could be chosen
                        if p.start == Some(PackingStart::Compress) {
                            params.insert("start".to_string(), Value::Text("compress".into()));
                        }
                        packings.push(Job::new(JobKind::Packing, params, None));
                    }
                }
            }
        }
    }
    let law = &spec.law;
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
    let mut shear = Vec::new();
    for protocol in &spec.protocols {
        for packing in &packings {
            let base =
                BTreeMap::from([("packing".to_string(), Value::Text(packing.id.clone())), ("precision".to_string(), precision.clone())]);
            let with = |extra: &[(&str, Value)], law: Option<&BTreeMap<String, Value>>| {
                let mut m = base.clone();
                if let Some(l) = law {
                    m.extend(l.clone());
                }
                m.extend(extra.iter().map(|(k, v)| (k.to_string(), v.clone())));
                m
            };
            match protocol {
                ProtocolGrid::Ramp {
                    strain_rate,
                    final_strain,
                    final_strain_per_mu,
                    sampling,
                    time_step,
                    time_step_over_default,
                    time_step_over_limit,
                } => {
                    // one entry per time step: absolute, relative to the default or to the limit, or the default
                    let mut steps: Vec<Option<(&str, f64)>> = Vec::new();
                    for (key, values) in [
                        ("time_step", time_step),
                        ("time_step_over_default", time_step_over_default),
                        ("time_step_over_limit", time_step_over_limit),
                    ] {
                        steps.extend(values.iter().flat_map(|v| v.values()).map(|v| Some((key, v))));
                    }
                    if steps.is_empty() {
                        steps.push(None);
                    }
                    for l in &laws {
                        for &rate in &strain_rate.values() {
                            let mu = match l["mu"] {
                                Value::Real(v) => v,
                                _ => unreachable!(),
                            };
                            let finals = match (final_strain, final_strain_per_mu) {
                                (Some(f), _) => f.values(),
                                (None, Some(k)) => vec![k * mu],
                                (None, None) => vec![],
                            };
                            for f in finals {
                                for step in &steps {
                                    let mut extra = vec![("strain_rate", Value::Real(rate)), ("final_strain", Value::Real(f))];
                                    if let Some(s) = sampling {
                                        extra.push(("smallest_strain", Value::Real(s.smallest_strain)));
                                        extra.push(("per_decade", Value::Int(s.per_decade as u64)));
                                        extra.push(("linear", Value::Int(s.linear as u64)));
                                    }
                                    if let Some((key, v)) = step {
                                        extra.push((key, Value::Real(*v)));
                                    }
                                    shear.push(Job::new(JobKind::Ramp, with(&extra, Some(l)), Some(packing.id.clone())));
                                }
                            }
                        }
                    }
                }
                ProtocolGrid::Oscillate { amplitude, strain_rate, omega, cycles, samples_per_cycle } => {
                    for l in &laws {
                        for &a in &amplitude.values() {
                            for &rate in &strain_rate.values() {
                                let mut extra = vec![
                                    ("amplitude", Value::Real(a)),
                                    ("strain_rate", Value::Real(rate)),
                                    ("cycles", Value::Int(*cycles as u64)),
                                    ("samples_per_cycle", Value::Int(*samples_per_cycle as u64)),
                                ];
                                if let Some(w) = omega {
                                    extra.push(("omega", Value::Real(*w)));
                                }
                                shear.push(Job::new(JobKind::Oscillate, with(&extra, Some(l)), Some(packing.id.clone())));
                            }
                        }
                    }
                }
                ProtocolGrid::Quasistatic { strain_step, final_strain } => {
                    for &step in &strain_step.values() {
                        let extra = [
                            ("strain_step", Value::Real(step)),
                            ("final_strain", Value::Real(*final_strain)),
                            ("fire_tolerance", packing.parameters["fire_tolerance"].clone()),
                        ];
                        shear.push(Job::new(JobKind::Quasistatic, with(&extra, None), Some(packing.id.clone())));
                    }
                }
            }
        }
    }
    packings.extend(shear);
    packings
}
