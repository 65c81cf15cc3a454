//! The campaign file: a YAML grid over packings, contact laws and protocols.
//!
//! Every grid value is a scalar or a list. Unknown keys are rejected, with the file, line and column.
//! `schemas/campaign.schema.json` is generated from these types (`rodpack campaign schema`), and a test
//! fails when the checked-in copy is stale.

use crate::axes::{combinations, Axis, Choice, PairError};
use crate::grid::{MappingOrList, OneOrList};
use crate::kind::ProtocolBlock;
use schemars::JsonSchema;
use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use std::fmt;
use std::marker::PhantomData;
use std::path::PathBuf;

pub use crate::grid::{
    Candidate, GridValue, LawGrid, Number, OneOrMany, PackingChoice, PackingSelector, Precision, RodCount, SamplingSpec, Scalar, Setting,
};
pub use crate::kinds::{OscillateGrid, QuasistaticGrid, RampGrid};
pub use rodpack_protocols::time_step_rule::TimeStepRule;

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

pub use rodpack_engine::boundary::BoxRule;

/// The schema of [`BoxRule`] (the engine's type): its names, from the type itself.
struct BoxRuleSchema;

impl JsonSchema for BoxRuleSchema {
    fn schema_name() -> String {
        "BoxRule".into()
    }
    fn json_schema(_: &mut schemars::gen::SchemaGenerator) -> schemars::schema::Schema {
        let names: Vec<&str> = BoxRule::ALL.iter().map(|r| r.as_str()).collect();
        serde_json::from_value(serde_json::json!({
            "type": "string",
            "enum": names,
            "description": "`longest_rods` (default): every box edge at least three lengths of the longest rods; \
                `small_rods`: three lengths of the small rods, the paper's reading (its 6144 rods at alpha 40, phi 0.1 \
                have a box of about 154: 3 x 40 = 120 fits, 3 x 56 = 168 does not). Either way at least \
                2 (l_max + d_max + skin)."
        }))
        .expect("a valid schema")
    }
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
    /// One grid of packings, or a list of grids (each alpha with its own `phi` list): the packings are
    /// the union, identical ones counted once.
    pub packing: Packings,
    /// The contact law of the ramps and oscillations that give none of their own.
    #[serde(default)]
    pub law: Option<LawGrid>,
    /// Protocol blocks, each run from every packing or from those its `packings` chooses; none: a campaign
    /// of packings alone.
    #[serde(default)]
    pub protocols: Vec<ProtocolGrid>,
}

/// `packing:` of a campaign file: one grid or a list of grids.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum Packings {
    One(PackingGrid),
    Many(Vec<PackingGrid>),
}

impl<'de> Deserialize<'de> for Packings {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let read = MappingOrList::<PackingGrid> {
            expecting: "a grid of packings (n, alpha, phi, seed) or a list of grids",
            empty: "an empty list of grids makes no packing; give a grid (n, alpha, phi, seed) or a list of them",
            value: PhantomData,
        };
        Ok(match d.deserialize_any(read)? {
            OneOrList::One(g) => Packings::One(g),
            OneOrList::List(gs) => Packings::Many(gs),
        })
    }
}

impl Packings {
    /// Every grid with its place in the file (`packing`, or `packing[k]` in a list).
    pub fn grids(&self) -> Vec<(String, &PackingGrid)> {
        match self {
            Packings::One(g) => vec![("packing".to_string(), g)],
            Packings::Many(gs) => gs.iter().enumerate().map(|(k, g)| (format!("packing[{k}]"), g)).collect(),
        }
    }

    /// [`Packings::grids`], to fill in what an imported packing's file holds.
    pub fn grids_mut(&mut self) -> Vec<(String, &mut PackingGrid)> {
        match self {
            Packings::One(g) => vec![("packing".to_string(), g)],
            Packings::Many(gs) => gs.iter_mut().enumerate().map(|(k, g)| (format!("packing[{k}]"), g)).collect(),
        }
    }
}

/// A grid of packings: one job per combination; or, with `from`, one packing made elsewhere.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PackingGrid {
    /// A name for the grid, by which a protocol block's `packings: { grid: NAME }` chooses its packings
    /// (not part of any job's identity).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Number of rods, or `auto`: the smallest even number the box rule admits at each alpha and phi.
    /// Required, with `alpha`, `phi` and `seed`, unless `from` is given (then it is checked against the file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n: Option<OneOrMany<RodCount>>,
    /// With `n: auto`: at least this many rods.
    #[serde(default)]
    pub n_min: Option<usize>,
    /// Aspect ratio `l/d`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<OneOrMany<f64>>,
    /// Volume fraction; with `pressure`, where the search for the target pressure starts (default: a
    /// little above the jamming point measured at each alpha, `pressure_search::default_start_phi`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi: Option<OneOrMany<f64>>,
    /// Target pressures `p = tr(P)/3` of the relaxed packings, in `k_n/d` (`[1e-5, 1e-4, 1e-3]`): each
    /// packing is prepared at `phi`, then rescaled affinely (box and centres) and relaxed again until its
    /// pressure is within `pressure_tolerance` of the target, at fixed `n` (docs/model-notes.md). Packings
    /// of different alpha at one pressure are at the same distance to jamming; the `phi` reached is the
    /// result `phi_reached`. Not with `from`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure: Option<OneOrMany<f64>>,
    /// With `pressure`: the relative tolerance, `|p / pressure - 1| <= pressure_tolerance` (default 0.05);
    /// part of the packing's identity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_tolerance: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<OneOrMany<u64>>,
    /// A packing made elsewhere, relative to the campaign file: an extended XYZ or a GSD written by
    /// `rodpack export`, or another store's packing job file (`STORE/jobs/<id>.h5`). FIRE relaxes it to
    /// `fire_tolerance` (docs/model-notes.md); `n`, `alpha` and `phi`, where given, are checked against it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<String>,
    /// What `from` holds, read when the file is loaded (`crate::import`).
    #[serde(skip)]
    #[schemars(skip)]
    pub imported: Option<Box<ImportedPacking>>,
    /// FIRE tolerance on the largest force and torque over half length (default `1e-10`).
    #[serde(default)]
    pub fire_tolerance: Option<OneOrMany<f64>>,
    /// The rods the box edge is measured against (`longest_rods`, the default, or `small_rods`).
    #[serde(default)]
    #[schemars(with = "BoxRuleSchema")]
    pub box_rule: BoxRule,
    /// Where FIRE starts (default `random`).
    #[serde(default)]
    pub start: Option<PackingStart>,
    /// Jam with friction (issue 25): the law of the preparation, as a protocol block's `law` (`mu`, and
    /// `c_t`, `k_t`, `k_n`, `c_n` where given; one packing per choice). The packing is compressed with MD
    /// under it from random sequential addition at a quarter of `phi`, the springs carried, to `phi` (or
    /// to each target `pressure`), and relaxed with its springs kept; the shear jobs on it start from its
    /// springs (docs/model-notes.md, "Frictional preparation"). Left out: the frictionless preparation, and
    /// the ids of packings without it stand. Not with `from` or `start`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<LawGrid>,
    /// With `law`: the linear compression rate `-(1/3) d ln V/dt`, in `1/sqrt(m/k_n)` (default `1e-4`);
    /// part of the packing's identity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compression_rate: Option<f64>,
}

impl PackingGrid {
    /// The rod counts of the grid (none where `n` is left out).
    pub fn counts(&self) -> Vec<RodCount> {
        self.n.as_ref().map(OneOrMany::values).unwrap_or_default()
    }

    /// The aspect ratios (none where `alpha` is left out).
    pub fn alphas(&self) -> Vec<f64> {
        self.alpha.as_ref().map(OneOrMany::values).unwrap_or_default()
    }

    /// The volume fractions (none where `phi` is left out).
    pub fn phis(&self) -> Vec<f64> {
        self.phi.as_ref().map(OneOrMany::values).unwrap_or_default()
    }

    /// The volume fractions the packings at `alpha` are prepared at: `phi`, or without it, for target
    /// pressures, the search's default start at `alpha`.
    pub fn phis_at(&self, alpha: f64) -> Vec<f64> {
        match (&self.phi, &self.pressure) {
            (None, Some(_)) => vec![rodpack_protocols::pressure_search::default_start_phi(alpha)],
            _ => self.phis(),
        }
    }

    /// The target pressures (none where `pressure` is left out).
    pub fn pressures(&self) -> Vec<f64> {
        self.pressure.as_ref().map(OneOrMany::values).unwrap_or_default()
    }

    /// The volume fraction `n: auto` counts the rods at for packings prepared at `phi`: `phi` itself, or
    /// with target pressures `PRESSURE_AUTO_N_MARGIN` above it, so that the search may compress that far
    /// before the box breaks the box rule.
    pub fn auto_n_phi(&self, phi: f64) -> f64 {
        if self.pressure.is_some() {
            phi * (1.0 + PRESSURE_AUTO_N_MARGIN)
        } else {
            phi
        }
    }

    /// The seeds (none where `seed` is left out).
    pub fn seeds(&self) -> Vec<u64> {
        self.seed.as_ref().map(OneOrMany::values).unwrap_or_default()
    }
}

/// With target pressures, `n: auto` counts the rods at this much more than the start's `phi` (relative):
/// the room the search has to compress before the box is too small for the box rule.
pub const PRESSURE_AUTO_N_MARGIN: f64 = 0.1;

/// What `from` names, read when the campaign file is loaded (by `crate::import`).
#[derive(Clone, Debug, PartialEq)]
pub struct ImportedPacking {
    /// The campaign file's folder joined with `from`, made absolute.
    pub path: PathBuf,
    /// SHA-256 of the file's bytes, 64 hex digits.
    pub sha256: String,
    /// The campaign's `n`, `alpha`, `phi` where given (and checked), else the file's.
    pub n: usize,
    pub alpha: f64,
    pub phi: f64,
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

/// The protocol kinds by their names in the file, each a line `"name" => Variant(Grid)`: its variant of the
/// enum (tagged by `kind`, as the schema says), its name ([`ProtocolGrid::kind`], [`ProtocolGrid::KINDS`]),
/// what every block has ([`ProtocolGrid::block`]), how a block of it is read and which keys it takes.
macro_rules! protocol_grid {
    ($(#[$meta:meta])* pub enum $Enum:ident { $( $name:literal => $Variant:ident($Grid:ident), )* }) => {
        $(#[$meta])*
        #[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
        #[serde(tag = "kind")]
        pub enum $Enum {
            $( #[serde(rename = $name)] $Variant($Grid), )*
        }

        impl $Enum {
            /// The kinds by their names in the file.
            pub const KINDS: &'static [&'static str] = &[$($name),*];

            /// The block's `kind`.
            pub fn kind(&self) -> &'static str {
                match self {
                    $( $Enum::$Variant(_) => $name, )*
                }
            }

            /// What the block has whatever its kind (its `packings`, `pair` and the axes of its lists).
            pub fn block(&self) -> &dyn ProtocolBlock {
                match self {
                    $( $Enum::$Variant(block) => block, )*
                }
            }

            /// A block of `kind` from its keys (all but `kind`).
            fn read<'de, D: Deserializer<'de>>(kind: &str, keys: D) -> Result<Self, D::Error> {
                match kind {
                    $( $name => $Grid::deserialize(keys).map($Enum::$Variant), )*
                    other => Err(de::Error::unknown_variant(other, Self::KINDS)),
                }
            }

            /// The keys a block of `kind` takes besides `kind` (from its struct's schema, so they cannot drift).
            pub fn keys_of(kind: &str) -> Vec<String> {
                let schema = match kind {
                    $( $name => schemars::schema_for!($Grid), )*
                    _ => return Vec::new(),
                };
                schema.schema.object.map(|o| o.properties.keys().cloned().collect()).unwrap_or_default()
            }
        }
    };
}

protocol_grid! {
    /// A protocol block and its own grid, tagged by `kind`; a block runs from every packing, or from those its
    /// `packings` chooses. Each kind is one definition in [`crate::kinds`] (its block, its job and the job's
    /// parameters), whose page says what a new kind or a new key needs.
    pub enum ProtocolGrid {
        "ramp" => Ramp(RampGrid),
        "oscillate" => Oscillate(OscillateGrid),
        "quasistatic" => Quasistatic(QuasistaticGrid),
    }
}

impl ProtocolGrid {
    /// The law grid of this block (its own, or the campaign's); `None` for a kind without a law.
    pub fn law<'a>(&'a self, campaign: &'a CampaignSpec) -> Option<&'a LawGrid> {
        match self {
            ProtocolGrid::Ramp(RampGrid { law, .. }) | ProtocolGrid::Oscillate(OscillateGrid { law, .. }) => {
                law.as_ref().or(campaign.law.as_ref())
            }
            // its own law only: the campaign's would change the frictionless reference's jobs
            ProtocolGrid::Quasistatic(QuasistaticGrid { law, .. }) => law.as_ref(),
        }
    }

    /// The packings the block runs from (`None`: every packing).
    pub fn packings(&self) -> Option<&PackingChoice> {
        self.block().packings()
    }

    /// The settings the block zips (empty: every setting multiplies).
    pub fn pair(&self) -> &[Setting] {
        self.block().pair()
    }

    /// The axes of the block with `law` (its law, [`ProtocolGrid::law`]), in the order of its expansion:
    /// the law's (`mu`, then `c_t` and `k_t` where given), then the block's, in the order of its keys.
    pub fn axes(&self, law: Option<&LawGrid>) -> Vec<Axis> {
        let mut axes = law.map(LawGrid::axes).unwrap_or_default();
        axes.extend(self.block().axes_of_keys());
        axes
    }

    /// Every choice of settings of the block with `law` ([`ProtocolGrid::law`]), its `pair` zipped.
    pub fn choices(&self, law: Option<&LawGrid>) -> Result<Vec<Choice>, PairError> {
        combinations(&self.axes(law), self.pair())
    }
}

/// Reads a block straight into its kind's struct where `kind` is its first key (as every example writes it),
/// so a wrong value is reported at its own line and column; otherwise through a buffer (serde's tagged form).
/// A key of another kind is refused at the key, saying whose it is and what this kind takes.
impl<'de> Deserialize<'de> for ProtocolGrid {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct BlockVisitor;
        impl<'de> Visitor<'de> for BlockVisitor {
            type Value = ProtocolGrid;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "a protocol block: a mapping with `kind` ({}) and its keys", kinds_in_words())
            }
            fn visit_map<A: de::MapAccess<'de>>(self, mut map: A) -> Result<ProtocolGrid, A::Error> {
                let Some(first) = map.next_key::<String>()? else {
                    return Err(de::Error::custom(format!("a protocol block needs `kind` ({})", kinds_in_words())));
                };
                if first == "kind" {
                    let kind: String = map.next_value()?;
                    let rest = KeysOf { kind: &kind, map };
                    let rest = de::value::MapAccessDeserializer::new(rest);
                    return ProtocolGrid::read(&kind, rest);
                }
                // `kind` later in the block: collect the block, then read it by its kind
                let mut block = serde_yaml::Mapping::new();
                block.insert(first.into(), map.next_value()?);
                while let Some((k, v)) = map.next_entry::<serde_yaml::Value, serde_yaml::Value>()? {
                    block.insert(k, v);
                }
                let kind = block.remove("kind").and_then(|k| k.as_str().map(str::to_string));
                let Some(kind) = kind else {
                    return Err(de::Error::custom(format!("a protocol block needs `kind` ({})", kinds_in_words())));
                };
                if let Some(stray) = block.keys().filter_map(|k| k.as_str()).find(|k| !ProtocolGrid::keys_of(&kind).iter().any(|t| t == k))
                {
                    return Err(de::Error::custom(stray_key(&kind, stray)));
                }
                if !ProtocolGrid::KINDS.contains(&kind.as_str()) {
                    return Err(de::Error::unknown_variant(&kind, ProtocolGrid::KINDS));
                }
                ProtocolGrid::read(&kind, serde_yaml::Value::Mapping(block)).map_err(de::Error::custom)
            }
        }
        d.deserialize_map(BlockVisitor)
    }
}

/// The kinds as a message lists them: `ramp, oscillate or quasistatic`.
fn kinds_in_words() -> String {
    match ProtocolGrid::KINDS.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => ProtocolGrid::KINDS.join(", "),
    }
}

/// `key: is not a key of a ramp block (a key of oscillate); a ramp block takes kind, ...`.
fn stray_key(kind: &str, key: &str) -> String {
    let elsewhere: Vec<&str> = ProtocolGrid::KINDS.iter().copied().filter(|k| ProtocolGrid::keys_of(k).iter().any(|t| t == key)).collect();
    let whose = if elsewhere.is_empty() { "a key of no block".to_string() } else { format!("a key of {}", elsewhere.join(" and ")) };
    format!("{key}: is not a key of a {kind} block ({whose}); a {kind} block takes kind, {}", ProtocolGrid::keys_of(kind).join(", "))
}

/// The rest of a block after its `kind`, refusing a key its kind does not take at the key itself.
struct KeysOf<'k, A> {
    kind: &'k str,
    map: A,
}

impl<'de, A: de::MapAccess<'de>> de::MapAccess<'de> for KeysOf<'_, A> {
    type Error = A::Error;
    fn next_key_seed<K: de::DeserializeSeed<'de>>(&mut self, seed: K) -> Result<Option<K::Value>, A::Error> {
        // the key is read as text first to check it, then handed on
        let Some(key) = self.map.next_key::<String>()? else { return Ok(None) };
        if key == "kind" {
            return Err(de::Error::custom(format!("kind: is given twice in one block (it is {})", self.kind)));
        }
        if !ProtocolGrid::keys_of(self.kind).contains(&key) {
            return Err(de::Error::custom(stray_key(self.kind, &key)));
        }
        seed.deserialize(de::value::StringDeserializer::new(key)).map(Some)
    }
    fn next_value_seed<V: de::DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, A::Error> {
        self.map.next_value_seed(seed)
    }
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
