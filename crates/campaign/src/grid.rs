//! The values of a campaign file's grids: a scalar or a list ([`OneOrMany`], each value read at its own
//! line and column by [`GridValue`]), numbers that may be `inf`, rod counts that may be `auto`, the contact
//! law grid, the packings a protocol block chooses and the settings it zips. The file itself is
//! [`crate::spec`], the protocol blocks [`crate::kinds`]; both are made of these.

use crate::axes::Axis;
use schemars::JsonSchema;
use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::marker::PhantomData;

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

/// The arithmetic of the jobs: `f64`, what both backends compute in, is the only value (it is part of
/// every job's identity).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    #[default]
    F64,
}

/// A mapping or a list of them, read in place (so an error inside one stands at its own line).
pub(crate) enum OneOrList<T> {
    One(T),
    List(Vec<T>),
}

/// Reads what `packing:` and a block's `packings:` take: one mapping, or a list of them that is not empty
/// (`empty` says why and what to give instead).
pub(crate) struct MappingOrList<T> {
    pub(crate) expecting: &'static str,
    pub(crate) empty: &'static str,
    pub(crate) value: PhantomData<T>,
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

/// `packings:` of a protocol block: the packings it runs from, one selector or a list of them (a packing
/// is chosen when any selector chooses it). A block without it runs from every packing. It chooses, and
/// is no part of any job's identity: a job it keeps has the id it has without it.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum PackingChoice {
    One(PackingSelector),
    Any(Vec<PackingSelector>),
}

/// The keys of a [`PackingSelector`], as the messages name them.
macro_rules! selector_keys {
    () => {
        "grid, alpha, phi, seed, pressure, preparation_mu"
    };
}

impl<'de> Deserialize<'de> for PackingChoice {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let read = MappingOrList::<PackingSelector> {
            expecting: concat!("a selector of packings (", selector_keys!(), ") or a list of selectors"),
            empty: concat!(
                "an empty list of selectors chooses no packing; give a selector (",
                selector_keys!(),
                "), or leave `packings` out to run from every packing"
            ),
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
/// `alpha`, `phi`, `seed`, target `pressure` and `preparation_mu` are each among the values listed, for the
/// keys it gives (a packing without a target pressure or a preparation law has none, so `pressure` and
/// `preparation_mu` choose only packings that have one). Numbers compare
/// exactly: both sides are read from the file by the same parser, so `0.11` chooses the packings of
/// `phi: [0.10, 0.11]` and `0.110` is the same value, while `0.1100001` is another.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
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
    /// The friction a packing was jammed with (`law: { mu: ... }` of the packing grid; 0 for the frictional
    /// preparation's own frictionless limit). A packing of the frictionless FIRE preparation has none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preparation_mu: Option<OneOrMany<f64>>,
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
            && among(&self.preparation_mu, packing.preparation_mu)
    }
}

/// What a selector sees of a packing from one grid that gives it: the grid's name and the packing's
/// `alpha`, `phi`, `seed` (none for an imported packing), target pressure (none without one) and the
/// friction it is jammed with (none for the frictionless FIRE preparation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate<'a> {
    pub grid: Option<&'a str>,
    pub alpha: f64,
    pub phi: f64,
    pub seed: Option<u64>,
    pub pressure: Option<f64>,
    pub preparation_mu: Option<f64>,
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

impl LawGrid {
    /// The law's axes in the order of its expansion: `mu`, then `c_t` and `k_t` where given.
    pub fn axes(&self) -> Vec<Axis> {
        let mut axes = vec![Axis { setting: Setting::Mu, values: self.mu.values().into_iter().map(|mu| mu.0).collect() }];
        axes.extend(self.c_t.as_ref().map(|v| Axis { setting: Setting::CT, values: v.values() }));
        axes.extend(self.k_t.as_ref().map(|v| Axis { setting: Setting::KT, values: v.values() }));
        axes
    }
}

/// Log + linear sampling of a ramp.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SamplingSpec {
    pub smallest_strain: f64,
    pub per_decade: u32,
    pub linear: u32,
}
