//! The campaign file: a YAML grid over packings, contact laws and protocols.
//!
//! Every grid value is a scalar or a list. Unknown keys are rejected, with the file, line and column.
//! `schemas/campaign.schema.json` is generated from these types (`rodpack campaign schema`), and a test
//! fails when the checked-in copy is stale.

use schemars::JsonSchema;
use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::marker::PhantomData;
use std::path::PathBuf;

/// A scalar as the YAML file gave it: what grid values are made from, and what a message quotes.
#[derive(Clone, Debug, PartialEq)]
pub enum Scalar<'a> {
    Whole(u64),
    Negative(i64),
    Real(f64),
    Text(&'a str),
    /// Anything else, described: `true`, `an empty value`, `a mapping`, `a list`.
    Other(String),
}

impl fmt::Display for Scalar<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Scalar::Whole(v) => write!(f, "{v}"),
            Scalar::Negative(v) => write!(f, "{v}"),
            Scalar::Real(v) => write!(f, "{v}"),
            Scalar::Text(t) => write!(f, "{t:?}"),
            Scalar::Other(what) => f.write_str(what),
        }
    }
}

/// A value of a grid key (a number, a whole number, a friction that may be `inf`, a rod count that may be
/// `auto`), read from one YAML scalar so that a wrong one is refused at its own line and column, with the
/// key, the value and what is accepted.
pub trait GridValue: Sized + Clone {
    /// Words accepted besides numbers (`inf`, `auto`), as the messages list them.
    const WORDS: &'static [&'static str] = &[];
    /// The value, or what is wrong with it (`is not a whole number`).
    fn from_scalar(s: &Scalar) -> Result<Self, String>;
}

impl GridValue for f64 {
    fn from_scalar(s: &Scalar) -> Result<Self, String> {
        match *s {
            Scalar::Whole(v) => Ok(v as f64),
            Scalar::Negative(v) => Ok(v as f64),
            Scalar::Real(v) => Ok(v),
            _ => Err("is not a number".into()),
        }
    }
}

impl GridValue for u64 {
    fn from_scalar(s: &Scalar) -> Result<Self, String> {
        match *s {
            Scalar::Whole(v) => Ok(v),
            Scalar::Negative(_) => Err("is negative, not a whole number of 0 or more".into()),
            _ => Err("is not a whole number".into()),
        }
    }
}

impl GridValue for usize {
    fn from_scalar(s: &Scalar) -> Result<Self, String> {
        u64::from_scalar(s).and_then(|v| usize::try_from(v).map_err(|_| "is too large".into()))
    }
}

impl GridValue for String {
    fn from_scalar(s: &Scalar) -> Result<Self, String> {
        match *s {
            Scalar::Text(t) => Ok(t.to_string()),
            _ => Err("is not a name".into()),
        }
    }
}

/// Names the alternatives of a grid key: `a number or a list`, `a number, a list, or auto`.
fn alternatives(words: &[&str], list: bool) -> String {
    let mut all: Vec<String> = vec!["a number".into()];
    if list {
        all.push("a list".into());
    }
    all.extend(words.iter().map(|w| w.to_string()));
    match all.len() {
        1 => all.remove(0),
        2 => format!("{} or {}", all[0], all[1]),
        k => format!("{}, or {}", all[..k - 1].join(", "), all[k - 1]),
    }
}

/// Reads one grid value (`list`: or a list of them) from whatever YAML node comes.
struct GridVisitor<T> {
    list: bool,
    value: PhantomData<T>,
}

impl<T: GridValue> GridVisitor<T> {
    fn scalar<E: de::Error>(&self, s: Scalar) -> Result<OneOrMany<T>, E> {
        T::from_scalar(&s)
            .map(OneOrMany::One)
            .map_err(|problem| E::custom(format!("{s} {problem}; give {}", alternatives(T::WORDS, self.list))))
    }
}

impl<'de, T: GridValue> Visitor<'de> for GridVisitor<T> {
    type Value = OneOrMany<T>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(&alternatives(T::WORDS, self.list))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        self.scalar(Scalar::Whole(v))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        self.scalar(if v >= 0 { Scalar::Whole(v as u64) } else { Scalar::Negative(v) })
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        self.scalar(Scalar::Real(v))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        self.scalar(Scalar::Text(v))
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Self::Value, E> {
        self.scalar(Scalar::Other(v.to_string()))
    }
    fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
        self.scalar(Scalar::Other("an empty value".into()))
    }
    fn visit_none<E: de::Error>(self) -> Result<Self::Value, E> {
        self.visit_unit()
    }
    fn visit_map<A: de::MapAccess<'de>>(self, _: A) -> Result<Self::Value, A::Error> {
        self.scalar(Scalar::Other("a mapping".into()))
    }
    fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        if !self.list {
            return self.scalar(Scalar::Other("a list".into()));
        }
        let mut values = Vec::new();
        while let Some(v) = seq.next_element_seed(GridElement::<T>(PhantomData))? {
            values.push(v);
        }
        if values.is_empty() {
            // a grid is every combination of its values: an empty list would make no jobs, silently
            return Err(de::Error::custom(format!("an empty list makes no jobs; give {}", alternatives(T::WORDS, true))));
        }
        Ok(OneOrMany::Many(values))
    }
}

/// One element of a list, read at its own position.
struct GridElement<T>(PhantomData<T>);

impl<'de, T: GridValue> de::DeserializeSeed<'de> for GridElement<T> {
    type Value = T;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<T, D::Error> {
        match d.deserialize_any(GridVisitor::<T> { list: false, value: PhantomData })? {
            OneOrMany::One(v) => Ok(v),
            OneOrMany::Many(_) => unreachable!("a list element is read without lists"),
        }
    }
}

/// A scalar or a list of values.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum OneOrMany<T> {
    One(T),
    Many(Vec<T>),
}

impl<'de, T: GridValue> Deserialize<'de> for OneOrMany<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(GridVisitor { list: true, value: PhantomData })
    }
}

impl<T: Clone> OneOrMany<T> {
    pub fn values(&self) -> Vec<T> {
        match self {
            OneOrMany::One(v) => vec![v.clone()],
            OneOrMany::Many(v) => v.clone(),
        }
    }
}

/// A real number that may also be `inf` (`.inf` or the word `inf` in YAML), as friction may.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Number(pub f64);

impl GridValue for Number {
    const WORDS: &'static [&'static str] = &["inf"];
    fn from_scalar(s: &Scalar) -> Result<Self, String> {
        match s {
            Scalar::Text(t) if matches!(t.trim().to_ascii_lowercase().as_str(), "inf" | "infinity" | ".inf") => Ok(Number(f64::INFINITY)),
            other => f64::from_scalar(other).map(Number),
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

/// A number of rods: given, or `auto`, the smallest even number the box rule admits (at least `n_min`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RodCount {
    Given(usize),
    Auto,
}

impl GridValue for RodCount {
    const WORDS: &'static [&'static str] = &["auto"];
    fn from_scalar(s: &Scalar) -> Result<Self, String> {
        match s {
            Scalar::Text("auto") => Ok(RodCount::Auto),
            other => usize::from_scalar(other).map(RodCount::Given),
        }
    }
}

impl Serialize for RodCount {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            RodCount::Given(n) => s.serialize_u64(*n as u64),
            RodCount::Auto => s.serialize_str("auto"),
        }
    }
}

impl JsonSchema for RodCount {
    fn schema_name() -> String {
        "RodCount".into()
    }
    fn json_schema(_: &mut schemars::gen::SchemaGenerator) -> schemars::schema::Schema {
        serde_json::from_value(serde_json::json!({
            "anyOf": [{ "type": "integer", "minimum": 2 }, { "type": "string", "enum": ["auto"] }],
            "description": "a number of rods, or `auto`: the smallest even number the box rule admits (at least `n_min`)"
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

/// A mapping or a list of them, read in place (so an error inside one stands at its own line).
enum OneOrList<T> {
    One(T),
    List(Vec<T>),
}

/// Reads what `packing:` and a block's `packings:` take: one mapping, or a list of them that is not empty
/// (`empty` says why and what to give instead).
struct MappingOrList<T> {
    expecting: &'static str,
    empty: &'static str,
    value: PhantomData<T>,
}

impl<'de, T: Deserialize<'de>> Visitor<'de> for MappingOrList<T> {
    type Value = OneOrList<T>;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(self.expecting)
    }
    fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<OneOrList<T>, A::Error> {
        T::deserialize(de::value::MapAccessDeserializer::new(map)).map(OneOrList::One)
    }
    fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<OneOrList<T>, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element()? {
            items.push(item);
        }
        if items.is_empty() {
            return Err(de::Error::custom(self.empty));
        }
        Ok(OneOrList::List(items))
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

/// `packings:` of a protocol block: the packings it runs from, one selector or a list of them (a packing
/// is chosen when any selector chooses it). A block without it runs from every packing. It chooses, and
/// is no part of any job's identity: a job it keeps has the id it has without it.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum PackingChoice {
    One(PackingSelector),
    Any(Vec<PackingSelector>),
}

impl<'de> Deserialize<'de> for PackingChoice {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let read = MappingOrList::<PackingSelector> {
            expecting: "a selector of packings (grid, alpha, phi, seed, pressure) or a list of selectors",
            empty: "an empty list of selectors chooses no packing; give a selector (grid, alpha, phi, seed, pressure), or leave \
                    `packings` out to run from every packing",
            value: PhantomData,
        };
        Ok(match d.deserialize_any(read)? {
            OneOrList::One(s) => PackingChoice::One(s),
            OneOrList::List(ss) => PackingChoice::Any(ss),
        })
    }
}

impl PackingChoice {
    /// Every selector with its place under `packings` (`""`, or `[k]` in a list).
    pub fn selectors(&self) -> Vec<(String, &PackingSelector)> {
        match self {
            PackingChoice::One(s) => vec![(String::new(), s)],
            PackingChoice::Any(ss) => ss.iter().enumerate().map(|(k, s)| (format!("[{k}]"), s)).collect(),
        }
    }

    /// Whether a packing, seen from one of the grids that give it, is chosen.
    pub fn chooses(&self, packing: &Candidate) -> bool {
        self.selectors().iter().any(|(_, s)| s.chooses(packing))
    }
}

/// One selector of `packings:`: the packings of the named grids (`grid`, each a grid's `name`) whose
/// `alpha`, `phi`, `seed` and target `pressure` are each among the values listed, for the keys it gives
/// (a packing without a target pressure has none, so `pressure` chooses only packings that have one). Numbers compare
/// exactly: both sides are read from the file by the same parser, so `0.11` chooses the packings of
/// `phi: [0.10, 0.11]` and `0.110` is the same value, while `0.1100001` is another.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PackingSelector {
    /// Names of packing grids (`name:` in `packing:`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<OneOrMany<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<OneOrMany<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi: Option<OneOrMany<f64>>,
    /// Seeds (an imported packing has none, so a seed chooses none of them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<OneOrMany<u64>>,
    /// Target pressures (`pressure:` of the packing grid).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure: Option<OneOrMany<f64>>,
}

impl PackingSelector {
    /// Whether `packing` has a value listed under every key the selector gives.
    pub fn chooses(&self, packing: &Candidate) -> bool {
        fn among<T: PartialEq + Clone>(listed: &Option<OneOrMany<T>>, value: Option<T>) -> bool {
            listed.as_ref().is_none_or(|l| value.is_some_and(|v| l.values().contains(&v)))
        }
        among(&self.grid, packing.grid.map(str::to_string))
            && among(&self.alpha, Some(packing.alpha))
            && among(&self.phi, Some(packing.phi))
            && among(&self.seed, packing.seed)
            && among(&self.pressure, packing.pressure)
    }
}

/// What a selector sees of a packing from one grid that gives it: the grid's name and the packing's
/// `alpha`, `phi`, `seed` (none for an imported packing) and target pressure (none without one).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate<'a> {
    pub grid: Option<&'a str>,
    pub alpha: f64,
    pub phi: f64,
    pub seed: Option<u64>,
    pub pressure: Option<f64>,
}

/// A setting of a protocol block that takes a list of values, an axis of the block's grid, by its key:
/// the law's `mu`, `c_t` and `k_t` (of the law the block runs with, its own or the campaign's), and the
/// block's own lists. Every combination of the axes' values is a job, except for the settings `pair`
/// names, whose lists are zipped ([`crate::axes`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, JsonSchema)]
pub enum Setting {
    #[serde(rename = "mu")]
    Mu,
    #[serde(rename = "c_t")]
    CT,
    #[serde(rename = "k_t")]
    KT,
    #[serde(rename = "strain_rate")]
    StrainRate,
    #[serde(rename = "final_strain")]
    FinalStrain,
    #[serde(rename = "amplitude")]
    Amplitude,
    #[serde(rename = "strain_step")]
    StrainStep,
    #[serde(rename = "first_strain")]
    FirstStrain,
}

impl fmt::Display for Setting {
    /// The key, as the file writes it (from the serde name, so the two cannot differ).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let key = serde_json::to_value(self).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default();
        f.write_str(&key)
    }
}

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

/// The frictional contact law of the shear protocols; MODEL.md's standard values by default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LawGrid {
    /// Friction coefficient: `0` frictionless; `10` is the paper's infinite friction (contacts that open
    /// and close near `delta = 0` still slide at 10), `inf` the exact limit that never slides.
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

pub use rodpack_protocols::time_step_rule::TimeStepRule;

/// `kind: ramp`: constant-rate start-up shear, for every law of the block.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RampGrid {
    /// The packings this block runs from (default: every packing); see [`PackingChoice`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub packings: Option<PackingChoice>,
    /// Settings whose lists are zipped instead of multiplied, the i-th value of each going together
    /// (`[mu, strain_rate]`: a rate per friction); see [`Setting`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pair: Option<Vec<Setting>>,
    /// The contact law grid of this block, in place of the campaign's `law`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<LawGrid>,
    /// `gammadot`.
    pub strain_rate: OneOrMany<f64>,
    /// The final strain (or `final_strain_per_mu`: exactly one of the two).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub final_strain: Option<OneOrMany<f64>>,
    /// `final_strain = factor * mu`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub final_strain_per_mu: Option<f64>,
    /// The strains it samples at (default: the protocol's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sampling: Option<SamplingSpec>,
    /// Fixed time steps (default: the law's default step). With `time_step_over_default`,
    /// `time_step_over_limit` and `time_step_per_period`, every value of the four keys makes its own jobs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step: Option<OneOrMany<f64>>,
    /// Time steps as fractions of the law's default step (`0.25`: a quarter of it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step_over_default: Option<OneOrMany<f64>>,
    /// Time steps as fractions of the stability limit of the law on the packing's contact network (`0.9`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step_over_limit: Option<OneOrMany<f64>>,
    /// Time steps as steps per period of the stiffest mode of the packing's contact network (`32`), at most
    /// half its stability limit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step_per_period: Option<OneOrMany<f64>>,
    /// `[lo, hi]`, the strains of the small-strain fits (modulus, side-contact modulus, displacements per
    /// strain); default: below the crossover and past the start-up transient (docs/observables.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modulus_window: Option<[f64; 2]>,
    /// Strains at which the configuration and its contact network are kept in the job file
    /// (`snapshots/<k>/`, schemas/results.md), each at the sample step nearest it (added to the samples).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snapshots: Option<Vec<f64>>,
    /// Snapshots at this many strains a decade, on the decades (`1`: `1e-4, 1e-3, ...`), from the smallest
    /// sampled strain to the final strain; instead of `snapshots`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snapshots_per_decade: Option<u32>,
}

impl RampGrid {
    /// The four time-step keys with what the block gives for each, by [`TimeStepRule::KEYS`].
    pub fn time_step_keys(&self) -> [(&'static str, &Option<OneOrMany<f64>>); 4] {
        let [fixed, over_default, over_limit, per_period] = TimeStepRule::KEYS;
        [
            (fixed, &self.time_step),
            (over_default, &self.time_step_over_default),
            (over_limit, &self.time_step_over_limit),
            (per_period, &self.time_step_per_period),
        ]
    }

    /// Every time-step rule the block asks for, each value its own jobs (empty: the law's default step).
    pub fn time_step_rules(&self) -> Vec<TimeStepRule> {
        let rule: [fn(f64) -> TimeStepRule; 4] =
            [TimeStepRule::Fixed, TimeStepRule::OverDefault, TimeStepRule::OverLimit, TimeStepRule::PerPeriod];
        self.time_step_keys()
            .into_iter()
            .zip(rule)
            .flat_map(|((_, values), rule)| values.as_ref().map(OneOrMany::values).unwrap_or_default().into_iter().map(rule))
            .collect()
    }

    /// The smallest final strain of the block's ramps over the frictions of `law`.
    pub fn smallest_final_strain(&self, law: &LawGrid) -> f64 {
        law.mu.values().into_iter().flat_map(|mu| self.final_strains(mu.0)).fold(f64::INFINITY, f64::min)
    }

    /// The final strains of the block's ramps at friction `mu`.
    pub fn final_strains(&self, mu: f64) -> Vec<f64> {
        match (&self.final_strain, self.final_strain_per_mu) {
            (Some(f), _) => f.values(),
            (None, Some(k)) => vec![k * mu],
            (None, None) => vec![],
        }
    }
}

/// `kind: oscillate`: `gamma_0 sin(omega t)`, for every law of the block.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct OscillateGrid {
    /// The packings this block runs from (default: every packing); see [`PackingChoice`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub packings: Option<PackingChoice>,
    /// Settings whose lists are zipped instead of multiplied, the i-th value of each going together
    /// (`[mu, strain_rate]`: a rate per friction); see [`Setting`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pair: Option<Vec<Setting>>,
    /// The contact law grid of this block, in place of the campaign's `law`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<LawGrid>,
    /// Strain amplitudes `gamma_0`.
    pub amplitude: OneOrMany<f64>,
    /// The peak rate `gamma_0 omega`, which sets `omega` unless `omega` is given.
    pub strain_rate: OneOrMany<f64>,
    /// The angular frequency (default `strain_rate / amplitude`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega: Option<f64>,
    /// Cycles, and samples in each.
    pub cycles: u32,
    pub samples_per_cycle: u32,
}

/// `kind: quasistatic`: shear at zero rate, strain increments each relaxed by FIRE; frictionless without
/// a law of its own, frictional (the tangential springs carried) with one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct QuasistaticGrid {
    /// The packings this block runs from (default: every packing); see [`PackingChoice`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub packings: Option<PackingChoice>,
    /// Settings whose lists are zipped instead of multiplied, the i-th value of each going together
    /// (`[mu, strain_rate]`: a rate per friction); see [`Setting`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pair: Option<Vec<Setting>>,
    /// Strain steps (the equal increments; with `first_strain`, the linear targets beside the logarithmic ones).
    pub strain_step: OneOrMany<f64>,
    pub final_strain: OneOrMany<f64>,
    /// Logarithmic increments from this strain (with `strain_steps_per_decade`): the targets
    /// `first_strain 10^(k / strain_steps_per_decade)` up to the final strain and every `strain_step`, as a
    /// ramp's log + linear samples; so one curve holds the small-strain modulus and the crossover.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_strain: Option<OneOrMany<f64>>,
    /// Logarithmic increments per decade of strain (with `first_strain`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain_steps_per_decade: Option<u32>,
    /// Strain cycles between `+final_strain` and `-final_strain` after the start-up, each leg from a
    /// reversal on the start-up's schedule (so its reloading is resolved as the start-up is).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cycles: Option<u32>,
    /// A frictional law grid for this block (`mu > 0`: the tangential springs carried through every strain
    /// step and relaxation, the zero-rate limit of a ramp; the dashpots play no role at zero rate). Without
    /// it the block is the frictionless reference (the elastic law); the campaign's `law` is not applied here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<LawGrid>,
}

/// A protocol block and its own grid, tagged by `kind`; a block runs from every packing, or from those its
/// `packings` chooses. A new kind
/// is a struct of its keys here, a variant below, its jobs in [`crate::jobs`] and its run in the executor.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum ProtocolGrid {
    Ramp(RampGrid),
    Oscillate(OscillateGrid),
    Quasistatic(QuasistaticGrid),
}

impl ProtocolGrid {
    /// The kinds by their names in the file.
    pub const KINDS: [&'static str; 3] = ["ramp", "oscillate", "quasistatic"];

    /// The block's `kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            ProtocolGrid::Ramp(_) => "ramp",
            ProtocolGrid::Oscillate(_) => "oscillate",
            ProtocolGrid::Quasistatic(_) => "quasistatic",
        }
    }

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
        match self {
            ProtocolGrid::Ramp(RampGrid { packings, .. })
            | ProtocolGrid::Oscillate(OscillateGrid { packings, .. })
            | ProtocolGrid::Quasistatic(QuasistaticGrid { packings, .. }) => packings.as_ref(),
        }
    }

    /// The settings the block zips (empty: every setting multiplies).
    pub fn pair(&self) -> &[Setting] {
        match self {
            ProtocolGrid::Ramp(RampGrid { pair, .. })
            | ProtocolGrid::Oscillate(OscillateGrid { pair, .. })
            | ProtocolGrid::Quasistatic(QuasistaticGrid { pair, .. }) => pair.as_deref().unwrap_or_default(),
        }
    }

    /// The keys a block of `kind` takes besides `kind` (from its struct's schema, so they cannot drift).
    pub fn keys_of(kind: &str) -> Vec<String> {
        let schema = match kind {
            "ramp" => schemars::schema_for!(RampGrid),
            "oscillate" => schemars::schema_for!(OscillateGrid),
            "quasistatic" => schemars::schema_for!(QuasistaticGrid),
            _ => return Vec::new(),
        };
        schema.schema.object.map(|o| o.properties.keys().cloned().collect()).unwrap_or_default()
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
                f.write_str("a protocol block: a mapping with `kind` (ramp, oscillate or quasistatic) and its keys")
            }
            fn visit_map<A: de::MapAccess<'de>>(self, mut map: A) -> Result<ProtocolGrid, A::Error> {
                let Some(first) = map.next_key::<String>()? else {
                    return Err(de::Error::custom("a protocol block needs `kind` (ramp, oscillate or quasistatic)"));
                };
                if first == "kind" {
                    let kind: String = map.next_value()?;
                    let rest = KeysOf { kind: &kind, map };
                    let rest = de::value::MapAccessDeserializer::new(rest);
                    return match kind.as_str() {
                        "ramp" => RampGrid::deserialize(rest).map(ProtocolGrid::Ramp),
                        "oscillate" => OscillateGrid::deserialize(rest).map(ProtocolGrid::Oscillate),
                        "quasistatic" => QuasistaticGrid::deserialize(rest).map(ProtocolGrid::Quasistatic),
                        other => Err(de::Error::unknown_variant(other, &ProtocolGrid::KINDS)),
                    };
                }
                // `kind` later in the block: collect the block, then read it by its kind
                let mut block = serde_yaml::Mapping::new();
                block.insert(first.into(), map.next_value()?);
                while let Some((k, v)) = map.next_entry::<serde_yaml::Value, serde_yaml::Value>()? {
                    block.insert(k, v);
                }
                let kind = block.remove("kind").and_then(|k| k.as_str().map(str::to_string));
                let Some(kind) = kind else {
                    return Err(de::Error::custom("a protocol block needs `kind` (ramp, oscillate or quasistatic)"));
                };
                if let Some(stray) = block.keys().filter_map(|k| k.as_str()).find(|k| !ProtocolGrid::keys_of(&kind).iter().any(|t| t == k))
                {
                    return Err(de::Error::custom(stray_key(&kind, stray)));
                }
                let block = serde_yaml::Value::Mapping(block);
                let read = match kind.as_str() {
                    "ramp" => serde_yaml::from_value(block).map(ProtocolGrid::Ramp),
                    "oscillate" => serde_yaml::from_value(block).map(ProtocolGrid::Oscillate),
                    "quasistatic" => serde_yaml::from_value(block).map(ProtocolGrid::Quasistatic),
                    other => return Err(de::Error::unknown_variant(other, &ProtocolGrid::KINDS)),
                };
                read.map_err(de::Error::custom)
            }
        }
        d.deserialize_map(BlockVisitor)
    }
}

/// `key: is not a key of a ramp block (a key of oscillate); a ramp block takes kind, ...`.
fn stray_key(kind: &str, key: &str) -> String {
    let elsewhere: Vec<&str> = ProtocolGrid::KINDS.into_iter().filter(|k| ProtocolGrid::keys_of(k).iter().any(|t| t == key)).collect();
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
