//! The campaign file: a YAML grid over packings, contact laws and protocols.
//!
//! Every grid value is a scalar or a list. Unknown keys are rejected, with the file, line and column.
//! `schemas/campaign.schema.json` is generated from these types (`rodpack campaign schema`), and a test
//! fails when the checked-in copy is stale.

use schemars::JsonSchema;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A scalar or a list of values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum OneOrMany<T> {
    One(T),
    Many(Vec<T>),
}

impl<T: Clone> OneOrMany<T> {
    pub fn values(&self) -> Vec<T> {
        match self {
            OneOrMany::One(v) => vec![v.clone()],
            OneOrMany::Many(v) => v.clone(),
        }
    }
}

/// A real number that may also be `inf` (`.inf` or the string `inf` in YAML), as friction may.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Number(pub f64);

impl<'de> Deserialize<'de> for Number {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Float(f64),
            Text(String),
        }
        match Raw::deserialize(d)? {
            Raw::Float(v) => Ok(Number(v)),
            Raw::Text(t) if matches!(t.trim().to_ascii_lowercase().as_str(), "inf" | "infinity" | ".inf") => Ok(Number(f64::INFINITY)),
            Raw::Text(t) => Err(serde::de::Error::custom(format!("`{t}` is not a number (numbers, or `inf`, are accepted)"))),
        }
    }
}

impl Serialize for Number {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0.is_infinite() && self.0 > 0.0 {
            s.serialize_str("inf")
        } else {
            s.serialize_f64(self.0)
        }
    }
}

impl JsonSchema for Number {
    fn schema_name() -> String {
        "Number".into()
    }
    fn json_schema(_: &mut schemars::gen::SchemaGenerator) -> schemars::schema::Schema {
        serde_json::from_value(serde_json::json!({
            "anyOf": [{ "type": "number" }, { "type": "string", "enum": ["inf", ".inf", "infinity"] }],
            "description": "a number, or `inf`"
        }))
        .expect("a valid schema")
    }
}

pub use rodpack_engine::select::BackendChoice;

/// The schema of [`BackendChoice`] (the engine's type, which knows nothing of schemars): its names, from
/// the type itself.
struct BackendChoiceSchema;

impl JsonSchema for BackendChoiceSchema {
    fn schema_name() -> String {
        "BackendChoice".into()
    }
    fn json_schema(_: &mut schemars::gen::SchemaGenerator) -> schemars::schema::Schema {
        let names: Vec<&str> = BackendChoice::ALL.iter().map(|c| c.as_str()).collect();
        serde_json::from_value(serde_json::json!({
            "type": "string",
            "enum": names,
            "description": "`auto`: the GPU backend on a hardware GPU with SHADER_F64 where there is one, else the CPU (a \
                software adapter such as lavapipe is never chosen automatically); `cpu`; `gpu`."
        }))
        .expect("a valid schema")
    }
}

/// The arithmetic of the jobs: `f64`, what both backends compute in, is the only value (it is part of
/// every job's identity).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    #[default]
    F64,
}

/// The whole campaign file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CampaignSpec {
    /// Name of the campaign (also the default store folder `runs/<name>`).
    pub name: String,
    /// Store folder, relative to the campaign file.
    #[serde(default)]
    pub store: Option<String>,
    #[serde(default)]
    #[schemars(with = "BackendChoiceSchema")]
    pub backend: BackendChoice,
    #[serde(default)]
    pub precision: Precision,
    pub packing: PackingGrid,
    pub law: LawGrid,
    pub protocols: Vec<ProtocolGrid>,
}

/// Packings: one job per combination.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PackingGrid {
    /// Number of rods.
    pub n: OneOrMany<usize>,
    /// Aspect ratio `l/d`.
    pub alpha: OneOrMany<f64>,
    /// Volume fraction.
    pub phi: OneOrMany<f64>,
    pub seed: OneOrMany<u64>,
    /// FIRE tolerance on the largest force and torque over half length (default `1e-10`).
    #[serde(default)]
    pub fire_tolerance: Option<OneOrMany<f64>>,
    /// Where FIRE starts (default `random`).
    #[serde(default)]
    pub start: Option<PackingStart>,
}

/// The start of a packing's preparation (`rodpack_protocols::prepare::Start`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum PackingStart {
    /// Uniformly random rods at the final volume fraction (an overlap soup), then FIRE.
    #[default]
    Random,
    /// Random sequential addition at a quarter of the final volume fraction, then compression in steps of
    /// 5 % in phi with FIRE to `1e-4` between them, and FIRE to `fire_tolerance` at the end. Another quench:
    /// its packings have measurably more contacts and pressure than the random start's (docs/model-notes.md).
    Compress,
}

/// The frictional contact law of the shear protocols; MODEL.md's standard values by default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LawGrid {
    /// Friction coefficient: `0` frictionless, `inf` never sliding.
    pub mu: OneOrMany<Number>,
    /// Tangential damping (default `0.1 c_n`).
    #[serde(default)]
    pub c_t: Option<OneOrMany<f64>>,
    /// Normal stiffness (default 1).
    #[serde(default)]
    pub k_n: Option<f64>,
    /// Tangential stiffness (default `2/7 k_n`).
    #[serde(default)]
    pub k_t: Option<OneOrMany<f64>>,
    /// Normal damping (default 0.5).
    #[serde(default)]
    pub c_n: Option<f64>,
}

/// Log + linear sampling of a ramp.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SamplingSpec {
    pub smallest_strain: f64,
    pub per_decade: u32,
    pub linear: u32,
}

/// A protocol and its own grid; every shear protocol starts from every packing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ProtocolGrid {
    /// Constant-rate start-up shear, for every law.
    Ramp {
        strain_rate: OneOrMany<f64>,
        /// Final strain; or give `final_strain_per_mu` for `final_strain = factor * mu`.
        #[serde(default)]
        final_strain: Option<OneOrMany<f64>>,
        #[serde(default)]
        final_strain_per_mu: Option<f64>,
        #[serde(default)]
        sampling: Option<SamplingSpec>,
        /// Fixed time steps (default: the law's default step). With `time_step_over_default` and
        /// `time_step_over_limit`, every value of the three keys makes its own jobs.
        #[serde(default)]
        time_step: Option<OneOrMany<f64>>,
        /// Time steps as fractions of the law's default step (`0.25`: a quarter of it).
        #[serde(default)]
        time_step_over_default: Option<OneOrMany<f64>>,
        /// Time steps as fractions of the law's stability limit (`0.9`).
        #[serde(default)]
        time_step_over_limit: Option<OneOrMany<f64>>,
    },
    /// `gamma_0 sin(omega t)`, for every law.
    Oscillate {
        amplitude: OneOrMany<f64>,
        /// Peak strain rate `gamma_0 omega` (sets `omega` unless `omega` is given).
        strain_rate: OneOrMany<f64>,
        #[serde(default)]
        omega: Option<f64>,
        cycles: u32,
        samples_per_cycle: u32,
    },
    /// Frictionless strain steps with FIRE (independent of the law).
    Quasistatic { strain_step: OneOrMany<f64>, final_strain: f64 },
}

#[cfg(test)]
mod tests {
    use crate::jobs::expand;
    use crate::load::parse;

    const DEMO: &str = "name: demo\npacking: { n: 150, alpha: 1.0, phi: 0.78, seed: 1 }\nlaw: { mu: 0.1 }\n\
                        protocols:\n  - { kind: ramp, strain_rate: 1e-4, final_strain: 0.01 }\n";

    #[test]
    fn precision_f64_is_the_default_and_changes_no_job_id_and_nothing_else_is_accepted() {
        let ids = |text: &str| expand(&parse("demo.yaml", text).unwrap()).into_iter().map(|j| j.id).collect::<Vec<_>>();
        assert_eq!(ids(DEMO), ids(&format!("precision: f64\n{DEMO}")));
        let err = parse("demo.yaml", &format!("precision: mixed\n{DEMO}")).unwrap_err().to_string();
        assert!(err.starts_with("demo.yaml:1:") && err.contains("precision") && err.contains("`f64`"), "{err}");
    }

    #[test]
    fn the_backend_is_read_by_its_name_and_left_out_of_the_job_ids() {
        let spec = parse("demo.yaml", &format!("backend: cpu\n{DEMO}")).unwrap();
        assert_eq!(spec.backend, super::BackendChoice::Cpu);
        let ids = |text: &str| expand(&parse("demo.yaml", text).unwrap()).into_iter().map(|j| j.id).collect::<Vec<_>>();
        assert_eq!(ids(DEMO), ids(&format!("backend: gpu\n{DEMO}")));
        let err = parse("demo.yaml", &format!("backend: fast\n{DEMO}")).unwrap_err().to_string();
        assert!(err.contains("backend") && err.contains("`fast`"), "{err}");
    }
}
