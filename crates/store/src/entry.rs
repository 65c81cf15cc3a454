//! What the store keeps of a job besides its results: its identity ([`JobEntry`]), made by the campaign from
//! the job's typed spec, and the values of its parameters ([`Value`]), typed as the campaign file gives them.

use serde::Serialize;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;

/// A parameter's value: a whole number, a real number or text. `Display` is the canonical form of a job's
/// identity: numbers written exactly (Rust's shortest round-trip form, `inf` for infinite friction), text in
/// quotes.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Int(u64),
    Real(f64),
    Text(String),
}

/// A number as a number, text as text; a real number JSON cannot hold (the infinite friction `mu: inf`) as
/// its canonical text (`"inf"`), not as `null`.
impl Serialize for Value {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Value::Int(v) => s.serialize_u64(*v),
            Value::Real(v) if v.is_finite() => s.serialize_f64(*v),
            Value::Real(v) => s.serialize_str(&format!("{v:?}")),
            Value::Text(t) => s.serialize_str(t),
        }
    }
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

/// A job as the store writes it into its file and the index.
#[derive(Clone, Debug, PartialEq)]
pub struct JobEntry {
    pub id: String,
    /// `packing`, `ramp`, `oscillate`, `quasistatic`.
    pub kind: String,
    /// The packing a shear job starts from.
    pub depends_on: Option<String>,
    /// The text the id is the hash of.
    pub canonical: String,
    pub parameters: BTreeMap<String, Value>,
    /// The file an imported packing was read from.
    pub source: Option<PathBuf>,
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
