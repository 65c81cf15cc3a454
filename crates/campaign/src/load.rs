//! Reading a campaign file: YAML errors with file, line and column; then the checks that need the
//! physics (a packing the engine can make, a final strain for every ramp), naming the key and its line.
//!
//! Every error stands at the key it is about, in block and flow style alike: a wrong value is reported by
//! serde_yaml at the value (the grid types of [`crate::spec`] read each scalar themselves, so nothing is
//! buffered and the position is the value's own) and moved to its key; a check after parsing names its key
//! by its path (`protocols[1].law.mu`), found in the text by walking the YAML document to that node.

use crate::import;
use crate::spec::{
    CampaignSpec, Candidate, LawGrid, OneOrMany, PackingChoice, PackingGrid, PackingSelector, ProtocolGrid, RampGrid, RodCount, Setting,
};
use rodpack_engine::neighbour::DEFAULT_SKIN;
use rodpack_engine::packing::{check_packing_box, smallest_admitted_even_n};
use rodpack_protocols::prepare::pressure_floor;
use rodpack_protocols::pressure_search::{PressureTarget, DEFAULT_PRESSURE_TOLERANCE};
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum SpecError {
    #[error("{file}: cannot read: {source}")]
    Io { file: String, source: std::io::Error },
    #[error("{file}:{line}:{column}: {message}")]
    Invalid { file: String, line: usize, column: usize, message: String },
}

/// A campaign file, read and checked.
#[derive(Clone, Debug)]
pub struct Campaign {
    pub path: PathBuf,
    pub text: String,
    pub spec: CampaignSpec,
    /// `--store DIR` from the command line, over the file's `store`.
    pub store_override: Option<PathBuf>,
}

impl Campaign {
    /// The store folder: `store` relative to the file's folder, or `runs/<name>` beside the file.
    pub fn store(&self) -> PathBuf {
        if let Some(s) = &self.store_override {
            return s.clone();
        }
        let dir = self.path.parent().unwrap_or(Path::new("."));
        dir.join(self.spec.store.clone().unwrap_or_else(|| format!("runs/{}", self.spec.name)))
    }
}

pub fn load(path: &Path) -> Result<Campaign, SpecError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SpecError::Io { file: file.clone(), source })?;
    let spec = parse(&file, &text)?;
    Ok(Campaign { path: path.to_path_buf(), text, spec, store_override: None })
}

/// Parse and check the text of a campaign file (`file` names it in errors).
pub fn parse(file: &str, text: &str) -> Result<CampaignSpec, SpecError> {
    let mut spec: CampaignSpec = serde_yaml::from_str(text).map_err(|e| yaml_error(file, text, &e))?;
    let checker = Checker { file, text };
    checker.imports(&mut spec)?;
    checker.check(&spec)?;
    Ok(spec)
}

/// A YAML error at its position: a wrong value is reported at its key (on the key's line), an unknown key
/// at itself. The message is serde_yaml's (`packing.n: "two hundred" is not a whole number; ...`, the
/// path first) without the position it appends.
fn yaml_error(file: &str, text: &str, e: &serde_yaml::Error) -> SpecError {
    let message = e.to_string();
    let Some(at) = e.location() else {
        return SpecError::Invalid { file: file.to_string(), line: 1, column: 1, message };
    };
    let suffix = format!(" at line {} column {}", at.line(), at.column());
    let mut message = message.strip_suffix(&suffix).map(str::to_string).unwrap_or(message);
    if text.lines().nth(at.line().saturating_sub(1)).is_some_and(|l| l[..l.len() - l.trim_start().len()].contains('\t')) {
        message.push_str(": this line is indented with a tab, and YAML allows no tabs in indentation; indent with spaces");
    }
    let message = key_into_path(&message);
    // an error a block raises about one of its keys (`protocols[0].cycles: is not a key ...`) stands at
    // that key; any other at the key of the value serde_yaml stopped at
    let path = message.split_once(": ").map(|(p, _)| p).filter(|p| !p.contains(' '));
    let (line, column) = match path.and_then(|p| p.rsplit_once('.').map(|(_, key)| (p, key))) {
        Some((p, key)) if message.contains(&format!("{key}: is not a key")) => {
            position(text, p).unwrap_or_else(|| key_of_value(text, at.line(), at.column(), false))
        }
        _ => key_of_value(text, at.line(), at.column(), false),
    };
    SpecError::Invalid { file: file.to_string(), line, column, message }
}

/// `protocols[0]: cycles: is not ...` as `protocols[0].cycles: is not ...`: a message a block gives about one
/// of its keys, with the key in the path.
fn key_into_path(message: &str) -> String {
    let mut parts = message.splitn(3, ": ");
    match (parts.next(), parts.next(), parts.next()) {
        (Some(path), Some(key), Some(rest))
            if !path.contains(' ') && !key.is_empty() && key.chars().all(|c| c.is_ascii_lowercase() || c == '_') =>
        {
            format!("{path}.{key}: {rest}")
        }
        _ => message.to_string(),
    }
}

/// The byte offset of 1-based `line` and `column` (in characters) in `text`.
fn offset(text: &str, line: usize, column: usize) -> usize {
    let start: usize = text.split_inclusive('\n').take(line.saturating_sub(1)).map(str::len).sum();
    let rest = &text[start.min(text.len())..];
    start + rest.char_indices().nth(column.saturating_sub(1)).map_or(rest.len(), |(k, _)| k)
}

/// 1-based line and column (in characters) of byte offset `at`.
fn line_column(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..at];
    let line_start = before.rfind('\n').map_or(0, |k| k + 1);
    (before.matches('\n').count() + 1, before[line_start..].chars().count() + 1)
}

/// The position of the key whose value starts at `line`, `column`: `key: value` in block and flow style
/// (with `across_lines`, also a value on the lines below its key). A node that is not such a value (a
/// key itself, a list element) keeps its own position.
fn key_of_value(text: &str, line: usize, column: usize, across_lines: bool) -> (usize, usize) {
    let at = offset(text, line, column);
    let before = &text[..at];
    let gap = if across_lines { before.trim_end() } else { before.trim_end_matches([' ', '\t']) };
    let Some(key_end) = gap.strip_suffix(':').map(|g| g.trim_end_matches([' ', '\t'])) else { return (line, column) };
    let key_chars = |c: char| c.is_alphanumeric() || matches!(c, '_' | '-' | '"' | '\'');
    let key_start = key_end.trim_end_matches(key_chars).len();
    if key_start == key_end.len() {
        return (line, column);
    }
    line_column(text, key_start)
}

/// One step of a path into the file: a key of a mapping or an index into a list.
enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

/// `packing[1].n` as steps.
fn steps(path: &str) -> Vec<Step<'_>> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, indices) = part.split_once('[').map_or((part, ""), |(k, rest)| (k, rest));
        if !key.is_empty() {
            out.push(Step::Key(key));
        }
        out.extend(indices.split('[').filter_map(|i| i.trim_end_matches(']').parse().ok()).map(Step::Index));
    }
    out
}

/// What the seek below returns when it reaches its node: serde_yaml puts the node's position on it.
const FOUND: &str = "found";

/// Walks the YAML document to the node at the end of its steps and fails there (see [`position`]).
struct Seek<'s, 'p>(&'s [Step<'p>]);

impl<'de> serde::de::DeserializeSeed<'de> for Seek<'_, '_> {
    type Value = ();
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> serde::de::Visitor<'de> for Seek<'_, '_> {
    type Value = ();

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("any YAML node")
    }
    fn visit_bool<E: serde::de::Error>(self, _: bool) -> Result<(), E> {
        self.leaf()
    }
    fn visit_i64<E: serde::de::Error>(self, _: i64) -> Result<(), E> {
        self.leaf()
    }
    fn visit_u64<E: serde::de::Error>(self, _: u64) -> Result<(), E> {
        self.leaf()
    }
    fn visit_f64<E: serde::de::Error>(self, _: f64) -> Result<(), E> {
        self.leaf()
    }
    fn visit_str<E: serde::de::Error>(self, _: &str) -> Result<(), E> {
        self.leaf()
    }
    fn visit_unit<E: serde::de::Error>(self) -> Result<(), E> {
        self.leaf()
    }
    fn visit_none<E: serde::de::Error>(self) -> Result<(), E> {
        self.leaf()
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let [Step::Key(want), rest @ ..] = self.0 else { return self.leaf() };
        while let Some(key) = map.next_key::<serde_yaml::Value>()? {
            if key.as_str() == Some(want) {
                return map.next_value_seed(Seek(rest));
            }
            map.next_value::<serde::de::IgnoredAny>()?;
        }
        Ok(())
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let [Step::Index(want), rest @ ..] = self.0 else { return self.leaf() };
        for _ in 0..*want {
            if seq.next_element::<serde::de::IgnoredAny>()?.is_none() {
                return Ok(());
            }
        }
        seq.next_element_seed(Seek(rest)).map(drop)
    }
}

impl Seek<'_, '_> {
    /// At a scalar: found if the steps end here.
    fn leaf<E: serde::de::Error>(&self) -> Result<(), E> {
        if self.0.is_empty() {
            Err(E::custom(FOUND))
        } else {
            Ok(())
        }
    }
}

/// Line and column of the node at `path` (`protocols[0].law.mu`) in `text`, in block and flow style: for
/// a key's value, the key's. `None` if the file has no such node.
fn position(text: &str, path: &str) -> Option<(usize, usize)> {
    use serde::de::DeserializeSeed;
    let steps = steps(path);
    let err = Seek(&steps).deserialize(serde_yaml::Deserializer::from_str(text)).err()?;
    let at = err.location()?;
    let to_key = matches!(steps.last(), Some(Step::Key(_)));
    Some(if to_key { key_of_value(text, at.line(), at.column(), true) } else { (at.line(), at.column()) })
}

/// The checks that need the physics, each failing at the key it names.
struct Checker<'a> {
    file: &'a str,
    text: &'a str,
}

/// A finite, positive number.
fn positive(v: f64) -> bool {
    v > 0.0 && v.is_finite()
}

impl Checker<'_> {
    /// `path: message` at the position of `path` (or of the nearest node above it that the file has).
    fn fail(&self, path: &str, message: impl std::fmt::Display) -> SpecError {
        let mut at = path;
        let (line, column) = loop {
            if let Some(p) = position(self.text, at) {
                break p;
            }
            match at.rfind(['.', '[']) {
                Some(k) => at = &at[..k],
                None => break (1, 1),
            }
        };
        SpecError::Invalid { file: self.file.to_string(), line, column, message: format!("{path}: {message}") }
    }

    fn check(&self, spec: &CampaignSpec) -> Result<(), SpecError> {
        for (path, grid) in spec.packing.grids() {
            self.packing(&path, grid)?;
        }
        self.grid_names(spec)?;
        if let Some(law) = &spec.law {
            self.law("law", law)?;
            let takes_it = |p: &ProtocolGrid| match p {
                ProtocolGrid::Ramp(RampGrid { law, .. }) | ProtocolGrid::Oscillate(crate::spec::OscillateGrid { law, .. }) => law.is_none(),
                ProtocolGrid::Quasistatic(_) => false,
            };
            if !spec.protocols.iter().any(takes_it) {
                return Err(self.fail(
                    "law",
                    "is used by no protocol block: ramps and oscillations without a law of their own take it (quasistatic \
                     runs and a campaign of packings alone take none); remove it, or add such a block",
                ));
            }
        }
        let views = crate::jobs::packing_views(spec);
        for (k, protocol) in spec.protocols.iter().enumerate() {
            let path = format!("protocols[{k}]");
            let runs = protocol.choices(protocol.law(spec)).map_err(|e| self.fail(&format!("{path}.pair"), e))?;
            self.protocol(&path, protocol, spec, &runs)?;
            if let Some(chosen) = protocol.packings() {
                self.packings(&format!("{path}.packings"), chosen, spec, &views)?;
            }
        }
        Ok(())
    }

    /// The names of the packing grids, each given once.
    fn grid_names(&self, spec: &CampaignSpec) -> Result<(), SpecError> {
        let grids = spec.packing.grids();
        for (k, (place, grid)) in grids.iter().enumerate() {
            let Some(name) = &grid.name else { continue };
            if let Some((first, _)) = grids[..k].iter().find(|(_, g)| g.name.as_ref() == Some(name)) {
                return Err(self.fail(
                    &format!("{place}.name"),
                    format!("{name:?} names {first} already: give each grid its own name (a block's `packings: {{ grid: NAME }}` chooses by it)"),
                ));
            }
        }
        Ok(())
    }

    /// A block's `packings:`: every grid it names exists, every value it lists is that of some packing
    /// (of the grids it names), and each selector chooses at least one packing. `views` is what a selector
    /// sees of each packing ([`crate::jobs::packing_views`]).
    fn packings(&self, path: &str, chosen: &PackingChoice, spec: &CampaignSpec, views: &[Vec<Candidate>]) -> Result<(), SpecError> {
        let names: Vec<&str> = spec.packing.grids().into_iter().filter_map(|(_, g)| g.name.as_deref()).collect();
        for (at, selector) in chosen.selectors() {
            let path = format!("{path}{at}");
            let key = |k: &str| format!("{path}.{k}");
            let grids = selector.grid.as_ref().map(OneOrMany::values);
            for name in grids.iter().flatten() {
                if !names.contains(&name.as_str()) {
                    let named = if names.is_empty() {
                        "no grid of `packing:` has a name: give the grid `name: NAME` to choose it by name, or choose by alpha, \
                         phi and seed"
                            .to_string()
                    } else {
                        format!("the grids are named {}", names.join(", "))
                    };
                    return Err(self.fail(&key("grid"), format!("{name:?} names no packing grid: {named}")));
                }
            }
            // the packings of the named grids (of all, without `grid`), against which each key is held
            let by_grid = PackingSelector { grid: selector.grid.clone(), ..Default::default() };
            let of_grids: Vec<&Candidate> = views.iter().flatten().filter(|c| by_grid.chooses(c)).collect();
            let within = match &grids {
                Some(g) => format!(" of grid {}", g.join(", ")),
                None => String::new(),
            };
            self.listed(&key("alpha"), &selector.alpha, of_grids.iter().map(|c| Some(c.alpha)), &within)?;
            self.listed(&key("phi"), &selector.phi, of_grids.iter().map(|c| Some(c.phi)), &within)?;
            self.listed(&key("seed"), &selector.seed, of_grids.iter().map(|c| c.seed), &within)?;
            self.listed(&key("pressure"), &selector.pressure, of_grids.iter().map(|c| c.pressure), &within)?;
            self.listed(&key("preparation_mu"), &selector.preparation_mu, of_grids.iter().map(|c| c.preparation_mu), &within)?;
            if !views.iter().flatten().any(|c| selector.chooses(c)) {
                return Err(self.fail(
                    &path,
                    "chooses no packing: each value it lists is that of some packing, but no packing has them together; \
                     list values one packing has (a list of selectors under `packings` chooses the packings of any of them)",
                ));
            }
        }
        Ok(())
    }

    /// Every value a selector lists under `key` is the value of some packing (`have`, `None`: a packing
    /// without one), else the values there are.
    fn listed<T: PartialEq + Clone + PartialOrd + std::fmt::Display>(
        &self,
        key: &str,
        listed: &Option<OneOrMany<T>>,
        have: impl Iterator<Item = Option<T>>,
        within: &str,
    ) -> Result<(), SpecError> {
        let Some(listed) = listed else { return Ok(()) };
        let mut have: Vec<T> = have.flatten().collect();
        have.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
        have.dedup();
        match listed.values().into_iter().find(|v| !have.contains(v)) {
            None => Ok(()),
            Some(v) => {
                let values = have.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", ");
                let there = if values.is_empty() { "none of them has one".to_string() } else { format!("theirs are {values}") };
                Err(self.fail(
                    key,
                    format!("{v} chooses no packing: no packing{within} has it ({there}; numbers are compared exactly as written)"),
                ))
            }
        }
    }

    /// Read the file of every grid with `from` (relative to the campaign file's folder), check it against
    /// the grid's keys, and keep what it holds in the grid ([`crate::import`]).
    fn imports(&self, spec: &mut CampaignSpec) -> Result<(), SpecError> {
        let folder = Path::new(self.file).parent().unwrap_or(Path::new(""));
        for (place, g) in spec.packing.grids_mut() {
            let Some(from) = g.from.clone() else { continue };
            if let Some((key, message)) = import::refused_keys(g) {
                return Err(self.fail(&format!("{place}.{key}"), message));
            }
            // absolute, so that the job file's `source` names it wherever the runner was started
            let path = folder.join(&from);
            let path = std::path::absolute(&path).unwrap_or(path);
            let (sha256, source) = import::read(&path).map_err(|e| self.fail(&format!("{place}.from"), e))?;
            let imported = import::check(g, path, sha256, source.configuration())
                .map_err(|(key, message)| self.fail(&format!("{place}.{key}"), message))?;
            g.imported = Some(Box::new(imported));
        }
        Ok(())
    }

    fn packing(&self, path: &str, g: &PackingGrid) -> Result<(), SpecError> {
        let key = |k: &str| format!("{path}.{k}");
        for t in g.fire_tolerance.iter().flat_map(|t| t.values()) {
            if !positive(t) {
                return Err(self.fail(&key("fire_tolerance"), format!("{t} must be positive")));
            }
        }
        if g.law.is_some() && g.start.is_some() {
            return Err(self.fail(
                &key("start"),
                "a packing jammed with friction starts from random sequential addition at a quarter of phi: leave start out",
            ));
        }
        if g.compression_rate.is_some() && g.law.is_none() {
            return Err(self.fail(
                &key("compression_rate"),
                "applies to packings jammed with friction: give law (e.g. { mu: 0.1 }), or leave compression_rate out",
            ));
        }
        if let Some(law) = &g.law {
            self.law(&key("law"), law)?;
        }
        if let Some(rate) = g.compression_rate.filter(|r| !positive(*r)) {
            return Err(self.fail(&key("compression_rate"), format!("{rate} must be positive (a rate in 1/sqrt(m/k_n), e.g. 1e-4)")));
        }
        if g.from.is_some() {
            // checked against its file by `imports`
            return Ok(());
        }
        self.pressure_targets(path, g)?;
        let no_target = g.phi.is_none() && g.pressure.is_none();
        let missing: Vec<&str> =
            [("n", g.n.is_none()), ("alpha", g.alpha.is_none()), ("phi (or pressure)", no_target), ("seed", g.seed.is_none())]
                .into_iter()
                .filter(|(_, absent)| *absent)
                .map(|(k, _)| k)
                .collect();
        if !missing.is_empty() {
            return Err(self.fail(
                path,
                format!(
                    "a grid of packings needs n, alpha, seed, and phi or pressure as its target ({} missing), or `from: FILE` to import a \
                     packing made elsewhere",
                    missing.join(", ")
                ),
            ));
        }
        let counts = g.counts();
        let phis_of = |alpha: f64| g.phis_at(alpha);
        for n in &counts {
            if let RodCount::Given(n) = n {
                if *n < 2 {
                    return Err(self.fail(&key("n"), format!("{n} rods: a packing needs at least 2 (or give n: auto)")));
                }
            }
        }
        if g.n_min.is_some() && !counts.contains(&RodCount::Auto) {
            return Err(self.fail(&key("n_min"), "applies to n: auto only (give n: auto, or leave n_min out)"));
        }
        for alpha in g.alphas() {
            if !(alpha >= 0.0 && alpha.is_finite()) {
                return Err(self.fail(&key("alpha"), format!("{alpha} must be finite and non-negative")));
            }
        }
        for phi in g.phis() {
            if !(phi > 0.0 && phi < 1.0) {
                return Err(self.fail(&key("phi"), format!("{phi} must lie between 0 and 1")));
            }
        }
        // every combination the grid cannot make, each with its fix, in one message
        let mut impossible = Vec::new();
        let mut auto_refused = Vec::new();
        for n in &counts {
            for alpha in g.alphas() {
                for phi in phis_of(alpha) {
                    match *n {
                        RodCount::Given(n) => {
                            if let Err(e) = check_packing_box(n, alpha, phi, DEFAULT_SKIN, g.box_rule) {
                                let fix = match e {
                                    rodpack_engine::error::EngineError::BoxTooSmall { particles_needed, .. } => {
                                        format!(" (give n >= {particles_needed} for it, or n: auto)")
                                    }
                                    _ => String::new(),
                                };
                                impossible.push(format!("phi = {phi} with n = {n}, alpha = {alpha}: {e}{fix}"));
                            }
                        }
                        RodCount::Auto => {
                            if let Err(e) =
                                smallest_admitted_even_n(alpha, g.auto_n_phi(phi), DEFAULT_SKIN, g.box_rule, g.n_min.unwrap_or(0))
                            {
                                auto_refused.push(format!("auto at alpha = {alpha}, phi = {phi}: {e}"));
                            }
                        }
                    }
                }
            }
        }
        if !auto_refused.is_empty() {
            return Err(self.fail(&key("n"), auto_refused.join("; ")));
        }
        if !impossible.is_empty() {
            let combinations: usize = counts.len() * g.alphas().into_iter().map(|a| phis_of(a).len()).sum::<usize>();
            return Err(self.fail(
                &key("phi"),
                format!(
                    "{} of the {combinations} combinations of n, alpha and phi are not packings this code can make:\n  {}\n\
                     a grid is every combination of its values: give each alpha its own grid (`packing:` as a list of grids, \
                     each with its own phi and n), or n: auto",
                    impossible.len(),
                    impossible.join("\n  ")
                ),
            ));
        }
        Ok(())
    }

    /// A grid's target pressures: each positive and above the least pressure a packing counts as jammed at
    /// under each of the grid's FIRE tolerances; a tolerance only beside them, and between 0 and 1.
    fn pressure_targets(&self, path: &str, g: &PackingGrid) -> Result<(), SpecError> {
        let key = |k: &str| format!("{path}.{k}");
        let tolerance = g.pressure_tolerance.unwrap_or(DEFAULT_PRESSURE_TOLERANCE);
        if g.pressure_tolerance.is_some() && g.pressure.is_none() {
            return Err(self.fail(
                &key("pressure_tolerance"),
                "applies to target pressures: give pressure (e.g. [1e-5, 1e-4, 1e-3]), or leave pressure_tolerance out",
            ));
        }
        if !(tolerance > 0.0 && tolerance < 1.0) {
            return Err(self.fail(
                &key("pressure_tolerance"),
                format!("{tolerance} must lie between 0 and 1 (a relative tolerance: 0.05 takes pressures within 5 % of the target)"),
            ));
        }
        let fire_tolerances = g.fire_tolerance.as_ref().map(OneOrMany::values).unwrap_or_else(|| vec![crate::jobs::DEFAULT_FIRE_TOLERANCE]);
        for p in g.pressures() {
            if !positive(p) {
                return Err(self.fail(
                    &key("pressure"),
                    format!("{p} must be positive: a target pressure of the relaxed packing in k_n/d, e.g. 1e-4"),
                ));
            }
            for &fire_tolerance in &fire_tolerances {
                let target = PressureTarget { relative_tolerance: tolerance, ..PressureTarget::new(p) };
                target.check(pressure_floor(1.0, fire_tolerance)).map_err(|e| self.fail(&key("pressure"), e))?;
            }
        }
        Ok(())
    }

    fn law(&self, path: &str, law: &LawGrid) -> Result<(), SpecError> {
        for mu in law.mu.values() {
            if mu.0.is_nan() || mu.0 < 0.0 {
                return Err(self.fail(
                    &format!("{path}.mu"),
                    format!("{} must be non-negative (10 is the paper's infinite friction, inf the exact limit)", mu.0),
                ));
            }
        }
        for (k, values) in [("c_t", &law.c_t), ("k_t", &law.k_t)] {
            if let Some(v) = values.iter().flat_map(|v| v.values()).find(|v| !(*v >= 0.0 && v.is_finite())) {
                return Err(self.fail(&format!("{path}.{k}"), format!("{v} must be non-negative and finite")));
            }
        }
        for (k, value) in [("k_n", law.k_n), ("c_n", law.c_n)] {
            if let Some(v) = value.filter(|v| !(*v >= 0.0 && v.is_finite()) || (k == "k_n" && *v == 0.0)) {
                return Err(
                    self.fail(&format!("{path}.{k}"), format!("{v} must be {}", if k == "k_n" { "positive" } else { "non-negative" }))
                );
            }
        }
        Ok(())
    }

    /// A ramp's snapshots: strains in `(0, final_strain]` of every job of the block, or a count per decade.
    fn snapshots(&self, path: &str, p: &RampGrid, law: &LawGrid) -> Result<(), SpecError> {
        let key = |k: &str| format!("{path}.{k}");
        if p.snapshots.is_some() && p.snapshots_per_decade.is_some() {
            return Err(self.fail(&key("snapshots_per_decade"), "comes with `snapshots`: give the strains or a count per decade, not both"));
        }
        if p.snapshots_per_decade == Some(0) {
            return Err(self.fail(&key("snapshots_per_decade"), "needs at least 1 snapshot a decade (or leave it out)"));
        }
        let Some(strains) = &p.snapshots else { return Ok(()) };
        let smallest_final = p.smallest_final_strain(law);
        for (k, &g) in strains.iter().enumerate() {
            if !positive(g) {
                return Err(self.fail(&format!("{path}.snapshots[{k}]"), format!("{g} is not a strain: snapshots are positive strains")));
            }
            if g > smallest_final {
                return Err(self.fail(
                    &format!("{path}.snapshots[{k}]"),
                    format!("{g} lies beyond the final strain {smallest_final} of this block's ramps: give strains up to it"),
                ));
            }
        }
        Ok(())
    }

    /// Every value of `values` positive, or the first that is not, at `key`.
    fn all_positive(&self, key: &str, values: &OneOrMany<f64>, why: &str) -> Result<(), SpecError> {
        match values.values().into_iter().find(|v| !positive(*v)) {
            Some(v) => Err(self.fail(key, format!("{v} must be positive{why}"))),
            None => Ok(()),
        }
    }

    /// The block's law (its own, checked, or the campaign's), which a ramp and an oscillation need.
    fn law_of<'s>(&self, path: &str, own: &'s Option<LawGrid>, spec: &'s CampaignSpec, kind: &str) -> Result<&'s LawGrid, SpecError> {
        if let Some(own) = own {
            self.law(&format!("{path}.law"), own)?;
        }
        own.as_ref().or(spec.law.as_ref()).ok_or_else(|| {
            self.fail(path, format!("a {kind} block needs a contact law: give `law:` in the block, or at the top of the file"))
        })
    }

    /// A block's keys; `runs` are its settings run by run ([`ProtocolGrid::choices`]).
    fn protocol(&self, path: &str, p: &ProtocolGrid, spec: &CampaignSpec, runs: &[crate::axes::Choice]) -> Result<(), SpecError> {
        let key = |k: &str| format!("{path}.{k}");
        match p {
            ProtocolGrid::Ramp(r) => {
                let law = self.law_of(path, &r.law, spec, "ramp")?;
                self.all_positive(&key("strain_rate"), &r.strain_rate, "")?;
                for (k, values) in r.time_step_keys() {
                    if let Some(values) = values {
                        self.all_positive(&key(k), values, " (a step above the stability limit is refused when the job starts)")?;
                    }
                }
                match (&r.final_strain, r.final_strain_per_mu) {
                    (Some(_), Some(_)) | (None, None) => {
                        return Err(self.fail(path, "a ramp needs exactly one of final_strain and final_strain_per_mu"));
                    }
                    (None, Some(f)) => {
                        for mu in law.mu.values() {
                            if !positive(f * mu.0) {
                                return Err(self.fail(
                                    &key("final_strain_per_mu"),
                                    format!("{f} x mu = {} is not a final strain: use final_strain for mu = 0 or inf", mu.0),
                                ));
                            }
                        }
                    }
                    (Some(f), None) => self.all_positive(&key("final_strain"), f, "")?,
                }
                self.snapshots(path, r, law)?;
                let smallest_final = r.smallest_final_strain(law);
                if let Some(s) = r.sampling.filter(|s| !(s.smallest_strain > 0.0 && s.smallest_strain < smallest_final)) {
                    return Err(self.fail(
                        &key("sampling"),
                        format!("smallest_strain {} must lie between 0 and the final strain {smallest_final}", s.smallest_strain),
                    ));
                }
                if let Some([lo, hi]) = r.modulus_window {
                    if !(lo >= 0.0 && hi > lo && hi.is_finite()) {
                        return Err(self.fail(
                            &key("modulus_window"),
                            format!("[{lo}, {hi}] is not a window of strains: give [lo, hi], 0 <= lo < hi"),
                        ));
                    }
                    if hi > smallest_final {
                        return Err(self.fail(
                            &key("modulus_window"),
                            format!("[{lo}, {hi}] ends past the final strain {smallest_final} of this block's ramps: the fit would see no sample there"),
                        ));
                    }
                }
            }
            ProtocolGrid::Oscillate(o) => {
                self.law_of(path, &o.law, spec, "oscillate")?;
                self.all_positive(&key("amplitude"), &o.amplitude, "")?;
                self.all_positive(&key("strain_rate"), &o.strain_rate, "")?;
                if o.cycles == 0 {
                    return Err(self.fail(&key("cycles"), "needs at least 1 cycle"));
                }
                if o.samples_per_cycle < 4 {
                    return Err(self.fail(&key("samples_per_cycle"), "needs at least 4 samples per cycle"));
                }
                if let Some(w) = o.omega.filter(|w| !positive(*w)) {
                    return Err(self.fail(&key("omega"), format!("{w} must be positive")));
                }
            }
            ProtocolGrid::Quasistatic(q) => {
                if let Some(own) = &q.law {
                    self.law(&key("law"), own)?;
                }
                self.all_positive(&key("strain_step"), &q.strain_step, "")?;
                self.all_positive(&key("final_strain"), &q.final_strain, "")?;
                // each run's own settings (with `pair`, the zipped ones)
                let setting = |c: &crate::axes::Choice, s| c.get(s).expect("a quasistatic block's axes");
                for c in runs {
                    let (step, last) = (setting(c, Setting::StrainStep), setting(c, Setting::FinalStrain));
                    if step > last {
                        return Err(self.fail(&key("strain_step"), format!("{step} must not exceed the final strain {last}")));
                    }
                }
                match (&q.first_strain, q.strain_steps_per_decade) {
                    (None, None) => {}
                    (Some(first), Some(per_decade)) => {
                        self.all_positive(&key("first_strain"), first, "")?;
                        for c in runs {
                            let (f, step) = (setting(c, Setting::FirstStrain), setting(c, Setting::StrainStep));
                            if f >= step {
                                return Err(self.fail(
                                    &key("first_strain"),
                                    format!("{f} must be below the strain step {step}, (the first increment is the smallest)"),
                                ));
                            }
                        }
                        if per_decade == 0 {
                            return Err(self.fail(&key("strain_steps_per_decade"), "needs at least 1 increment per decade"));
                        }
                    }
                    (Some(_), None) => {
                        return Err(
                            self.fail(&key("strain_steps_per_decade"), "first_strain needs strain_steps_per_decade (e.g. 10) beside it")
                        )
                    }
                    (None, Some(_)) => {
                        return Err(self.fail(
                            &key("first_strain"),
                            "strain_steps_per_decade needs first_strain (the first increment, e.g. 1.0e-7) beside it",
                        ))
                    }
                }
                if q.cycles == Some(0) {
                    return Err(self.fail(&key("cycles"), "needs at least 1 cycle (leave it out for the start-up alone)"));
                }
                if let Some(why) = q.relative_tolerance.and_then(rodpack_protocols::quasistatic::relative_tolerance_refused) {
                    return Err(self.fail(&key("relative_tolerance"), why));
                }
            }
        }
        Ok(())
    }
}
