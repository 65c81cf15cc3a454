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

use crate::axes::{combinations, Choice};
use crate::job_spec::{
    JobSpec, OscillateJob, PackingFriction, PackingJob, PackingOrigin, PackingPressure, QuasistaticJob, RampJob, TimeStepRule,
    SOURCE_SHA256,
};
use crate::spec::{CampaignSpec, Candidate, LawGrid, PackingGrid, Precision, ProtocolGrid, RodCount, Setting};
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::neighbour::DEFAULT_SKIN;
use rodpack_engine::packing::smallest_admitted_even_n;
use rodpack_protocols::frictional_prepare::DEFAULT_COMPRESSION_RATE;
use rodpack_protocols::pressure_search::DEFAULT_PRESSURE_TOLERANCE;
use rodpack_protocols::sampling::StrainSampling;
use rodpack_store::JobEntry;
use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;

pub use crate::job_spec::JobKind;
pub use rodpack_store::{hex_sha256, short_hash, Value};

/// A parameter's value in a table's column `key`: an imported file's SHA-256 by its first 12 hex digits,
/// anything else whole, text in quotes where `quoted` (as the plan shows it) or without ([`Value::plain`]).
pub fn column_text(value: &Value, key: &str, quoted: bool) -> String {
    match value {
        Value::Text(t) if key == SOURCE_SHA256 => t.chars().take(12).collect(),
        v if quoted => v.to_string(),
        v => v.plain(),
    }
}

/// A job: its typed spec, and the identity made from it.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    pub id: String,
    pub spec: JobSpec,
    /// The packing a shear job starts from.
    pub depends_on: Option<String>,
    /// The text the id is the hash of: the kind and [`JobSpec::parameters`] as `key=value` lines.
    pub canonical: String,
    /// The file an imported packing is read from (`packing: { from: FILE }`); not part of the identity,
    /// which holds the file's hash (`source_sha256`), so a file moved is the same job.
    pub source: Option<PathBuf>,
}

impl Job {
    /// The job of `spec`, its id the hash of its canonical text.
    pub fn new(spec: JobSpec) -> Self {
        let kind = spec.kind();
        let mut canonical = format!("kind={kind}\n");
        for (k, v) in spec.parameters() {
            canonical.push_str(&format!("{k}={v}\n"));
        }
        let depends_on = match &spec {
            JobSpec::Packing(_) => None,
            JobSpec::Ramp(RampJob { packing, .. })
            | JobSpec::Oscillate(OscillateJob { packing, .. })
            | JobSpec::Quasistatic(QuasistaticJob { packing, .. }) => Some(packing.clone()),
        };
        Job { id: short_hash(&canonical), spec, depends_on, canonical, source: None }
    }

    pub fn kind(&self) -> JobKind {
        self.spec.kind()
    }

    /// The start a packing with a target pressure shares with the other targets of its rods, seed, `phi`
    /// and tolerance: the id of the packing at that `phi` without a target, which is what the start is
    /// (`None` for a packing without a target, and for other jobs).
    pub fn shared_start(&self) -> Option<String> {
        let JobSpec::Packing(p) = &self.spec else { return None };
        p.pressure?;
        if p.friction.is_some() {
            // a frictional packing compresses to its target: no frictionless start to share
            return None;
        }
        Some(Job::new(JobSpec::Packing(PackingJob { pressure: None, ..p.clone() })).id)
    }

    /// The job's parameters by name (derived from its spec: [`JobSpec::parameters`]).
    pub fn parameters(&self) -> BTreeMap<String, Value> {
        self.spec.parameters()
    }

    /// What the store keeps of the job.
    pub fn entry(&self) -> JobEntry {
        JobEntry {
            id: self.id.clone(),
            kind: self.kind().to_string(),
            depends_on: self.depends_on.clone(),
            canonical: self.canonical.clone(),
            parameters: self.parameters(),
            source: self.source.clone(),
        }
    }

    /// A number parameter (an integer as `f64`); `None` if absent or text.
    pub fn real(&self, key: &str) -> Option<f64> {
        self.parameters().get(key)?.number()
    }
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
    /// Every packing grid and protocol block of the file, in its order, with the jobs it gives first:
    /// what `plan` costs block by block.
    pub places: Vec<Place>,
}

/// A packing grid or a protocol block, and the jobs it gives that no place before it gives.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Place {
    /// Where it is in the file: `packing`, `packing[k]`, `protocols[k]`.
    pub place: String,
    /// The ids of its jobs, in plan order.
    pub jobs: Vec<String>,
}

/// Every job of the campaign: the packings of every grid first, then the shear jobs in the order of the
/// protocol list, each block over every packing it runs from (all of them, or those its `packings`
/// chooses) and every choice of its settings ([`crate::axes`]: for ramps and oscillations the laws of the
/// block's own `law` or the campaign's, its rates, strains and amplitudes, multiplied or, where `pair`
/// says, zipped). Law defaults are MODEL.md's: `k_n = 1`, `k_t = 2/7 k_n`, `c_n = 0.5`, `c_t = 0.1 c_n`.
/// A job given twice (a value repeated, two grids or blocks that overlap) is one job.
pub fn expand(spec: &CampaignSpec) -> Vec<Job> {
    expansion(spec).jobs
}

/// [`expand`], with the notes of the jobs merged.
pub fn expansion(spec: &CampaignSpec) -> Expansion {
    let mut merged = Merged::default();
    let packings = packings(spec, &mut merged);
    for (k, protocol) in spec.protocols.iter().enumerate() {
        merged.open(&format!("protocols[{k}]"));
        let law = protocol.law(spec);
        // refused when the file was read
        let Ok(choices) = protocol.choices(law) else { continue };
        for (packing, seen) in &packings {
            let JobSpec::Packing(p) = &packing.spec else { continue };
            if protocol.packings().is_some_and(|chosen| !seen.iter().any(|c| chosen.chooses(c))) {
                continue;
            }
            let from = From { id: &packing.id, packing: p, precision: spec.precision };
            for job in shear_jobs(protocol, law, &choices, &from) {
                merged.add(Job::new(job));
            }
        }
    }
    merged.finish()
}

/// What a block's `packings:` sees of every packing of the campaign, in plan order: one view per grid
/// that gives the packing. The file's checks ([`crate::load`]) hold selectors against them.
pub fn packing_views(spec: &CampaignSpec) -> Vec<Vec<Candidate<'_>>> {
    packings(spec, &mut Merged::default()).into_iter().map(|(_, seen)| seen).collect()
}

/// The packings of every grid, each once (merged into `merged`), with the view of it from each grid that
/// gives it.
fn packings<'s>(spec: &'s CampaignSpec, merged: &mut Merged) -> Vec<(Job, Vec<Candidate<'s>>)> {
    let mut seen: HashMap<String, Vec<Candidate<'s>>> = HashMap::new();
    for (place, grid) in spec.packing.grids() {
        merged.open(&place);
        for packing in packing_jobs(grid, spec.precision) {
            let seed = match packing.origin {
                PackingOrigin::Seeded { seed, .. } => Some(seed),
                PackingOrigin::Imported { .. } => None,
            };
            let pressure = packing.pressure.map(|t| t.pressure);
            let preparation_mu = packing.friction.map(|f| f.law.mu);
            let view = Candidate { grid: grid.name.as_deref(), alpha: packing.alpha, phi: packing.phi, seed, pressure, preparation_mu };
            let mut job = Job::new(JobSpec::Packing(packing));
            seen.entry(job.id.clone()).or_default().push(view);
            if let Some(imported) = grid.imported.as_ref().filter(|_| !merged.first.contains_key(&job.id)) {
                merged.imports.push(format!(
                    "{place}: packing {} is imported from {} (SHA-256 {}...)",
                    job.id,
                    imported.path.display(),
                    &imported.sha256[..12]
                ));
                job.source = Some(imported.path.clone());
            }
            merged.add(job);
        }
    }
    merged.jobs.iter().map(|job| (job.clone(), seen.remove(&job.id).unwrap_or_default())).collect()
}

/// Jobs collected once each, with where the repeats came from.
#[derive(Default)]
struct Merged {
    jobs: Vec<Job>,
    /// The places of the file so far; jobs are added to the last.
    places: Vec<Place>,
    /// The place in the file (`packing[1]`, `protocols[0]`) that first gave each id.
    first: HashMap<String, String>,
    /// `(place, place that gave them first)` and how many jobs it repeats, in the order met.
    repeats: Vec<((String, String), usize)>,
    /// A line for each imported packing: its file.
    imports: Vec<String>,
}

impl Merged {
    /// Start the jobs of the grid or block at `place`.
    fn open(&mut self, place: &str) {
        self.places.push(Place { place: place.to_string(), jobs: Vec::new() });
    }

    fn add(&mut self, job: Job) {
        let place = self.places.last_mut().expect("a place is open");
        let Some(first) = self.first.get(&job.id) else {
            self.first.insert(job.id.clone(), place.place.clone());
            place.jobs.push(job.id.clone());
            self.jobs.push(job);
            return;
        };
        let key = (place.place.clone(), first.clone());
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
        Expansion { jobs: self.jobs, notes, places: self.places }
    }
}

/// Every packing of one grid (`n: auto` resolved at each alpha and phi).
fn packing_jobs(grid: &PackingGrid, precision: Precision) -> Vec<PackingJob> {
    let tolerances = grid.fire_tolerance.as_ref().map(|t| t.values()).unwrap_or_else(|| vec![DEFAULT_FIRE_TOLERANCE]);
    let job = |n: usize, alpha: f64, phi: f64, origin: PackingOrigin, fire_tolerance: f64, pressure: Option<f64>| PackingJob {
        n,
        alpha,
        phi,
        origin,
        fire_tolerance,
        box_rule: grid.box_rule,
        precision,
        pressure: pressure.map(|pressure| PackingPressure {
            pressure,
            relative_tolerance: grid.pressure_tolerance.unwrap_or(DEFAULT_PRESSURE_TOLERANCE),
        }),
        friction: None,
    };
    // without `law`, the frictionless preparation; with it, one packing per choice of its settings
    let frictions: Vec<Option<PackingFriction>> = match &grid.law {
        None => vec![None],
        Some(law) => combinations(&law.axes(), &[])
            .expect("no pairs")
            .iter()
            .map(|choice| {
                Some(PackingFriction {
                    law: law_at(law, choice),
                    compression_rate: grid.compression_rate.unwrap_or(DEFAULT_COMPRESSION_RATE),
                })
            })
            .collect(),
    };
    // without `pressure`, one packing at `phi`; with it, one per target
    let pressures: Vec<Option<f64>> = match &grid.pressure {
        Some(p) => p.values().into_iter().map(Some).collect(),
        None => vec![None],
    };
    if let Some(imported) = &grid.imported {
        // no seed and no start: the file's hash stands for where FIRE starts
        return tolerances
            .iter()
            .map(|&tol| {
                job(imported.n, imported.alpha, imported.phi, PackingOrigin::Imported { sha256: imported.sha256.clone() }, tol, None)
            })
            .collect();
    }
    let start = grid.start.unwrap_or_default();
    let mut out = Vec::new();
    for count in grid.counts() {
        for &alpha in &grid.alphas() {
            for &phi in &grid.phis_at(alpha) {
                let n = match count {
                    RodCount::Given(n) => n,
                    RodCount::Auto => {
                        match smallest_admitted_even_n(alpha, grid.auto_n_phi(phi), DEFAULT_SKIN, grid.box_rule, grid.n_min.unwrap_or(0)) {
                            Ok(n) => n,
                            // refused when the file was read
                            Err(_) => continue,
                        }
                    }
                };
                for &seed in &grid.seeds() {
                    for &tol in &tolerances {
                        for &pressure in &pressures {
                            for &friction in &frictions {
                                out.push(PackingJob {
                                    friction,
                                    ..job(n, alpha, phi, PackingOrigin::Seeded { seed, start }, tol, pressure)
                                });
                            }
                        }
                    }
                }
            }
        }
    }
    out
}

/// The law of a law grid at one choice of its settings. Defaults are MODEL.md's: `k_n = 1`, `k_t = 2/7 k_n`,
/// `c_n = 0.5`, `c_t = 0.1 c_n`.
fn law_at(law: &LawGrid, choice: &Choice) -> ContactParameters {
    let k_n = law.k_n.unwrap_or(1.0);
    let c_n = law.c_n.unwrap_or(0.5);
    ContactParameters {
        k_n,
        k_t: choice.get(Setting::KT).unwrap_or(2.0 / 7.0 * k_n),
        c_n,
        c_t: choice.get(Setting::CT).unwrap_or(0.1 * c_n),
        mu: choice.get(Setting::Mu).expect("a law grid has mu"),
    }
}

/// The packing a block's jobs start from.
struct From<'a> {
    id: &'a str,
    packing: &'a PackingJob,
    precision: Precision,
}

/// The jobs of one protocol block from one packing, one per choice of its settings (`choices`, of the
/// block with `law`, [`ProtocolGrid::choices`]) and, for a ramp, per time step.
fn shear_jobs(protocol: &ProtocolGrid, law: Option<&LawGrid>, choices: &[Choice], from: &From) -> Vec<JobSpec> {
    let (packing, precision) = (from.id.to_string(), from.precision);
    let mut out = Vec::new();
    match protocol {
        ProtocolGrid::Ramp(block) => {
            // a ramp needs a law (refused when the file was read)
            let Some(law) = law else { return out };
            // one entry per time step: absolute, relative to the default or to the limit, or the default
            let mut steps: Vec<Option<TimeStepRule>> = block.time_step_rules().into_iter().map(Some).collect();
            if steps.is_empty() {
                steps.push(None);
            }
            let sampling =
                block.sampling.map(|s| StrainSampling { smallest_strain: s.smallest_strain, per_decade: s.per_decade, linear: s.linear });
            for choice in choices {
                let law = law_at(law, choice);
                // final_strain, or final_strain_per_mu times the friction (exactly one, checked when read)
                let Some(final_strain) = choice.get(Setting::FinalStrain).or(block.final_strain_per_mu.map(|k| k * law.mu)) else {
                    continue;
                };
                let choice = choice.clone().with(Setting::FinalStrain, final_strain);
                for &time_step in &steps {
                    out.push(JobSpec::Ramp(block.job(&choice, packing.clone(), precision, law, sampling, time_step, block.snapshots())));
                }
            }
        }
        ProtocolGrid::Oscillate(block) => {
            let Some(law) = law else { return out };
            for choice in choices {
                out.push(JobSpec::Oscillate(block.job(choice, packing.clone(), precision, law_at(law, choice))));
            }
        }
        ProtocolGrid::Quasistatic(block) => {
            for choice in choices {
                // without a law of its own: frictionless
                let law = law.map(|l| law_at(l, choice));
                out.push(JobSpec::Quasistatic(block.job(choice, packing.clone(), precision, law, from.packing.fire_tolerance)));
            }
        }
    }
    out
}
