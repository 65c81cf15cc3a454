//! The plan: every job with the parameters that vary, its dependency, and an estimate of its cost.
//!
//! Step counts follow from the parameters (strain over rate and the law's default step; FIRE iterations
//! are not known in advance and are assumed, [`ASSUMED_FIRE_ITERATIONS`], [`ASSUMED_PRESSURE_RESCALES`],
//! [`ASSUMED_SEARCH_START_ITERATIONS`] once per shared start). Seconds come from a short
//! calibration of the CPU backend on this machine (particle-steps per second of a small frictional
//! packing under shear), so they are estimates to within a factor of a few, not promises.

use crate::execute::FRICTIONAL_START_FRACTION;
use crate::job_spec::{JobSpec, TimeStepRule, SOURCE_SHA256};
use crate::jobs::{Expansion, Job, JobKind, Value};
use crate::store::Status;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::particle::{Shape, LARGE_DIAMETER, SMALL_DIAMETER};
use rodpack_engine::time_step::{default_time_step, largest_network_limit, stability_limit, stiffest_two_body_period};
use rodpack_protocols::time_step_rule::refused_on_every_packing;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};

/// FIRE iterations assumed for a packing.
pub const ASSUMED_FIRE_ITERATIONS: u64 = 20_000;
/// FIRE iterations assumed per quasistatic strain increment without friction: the relaxation of the
/// frictionless network is slow near jamming (measured 807 an increment at alpha 5, phi 0.60, and 13173 at
/// alpha 10, phi 0.44, steps of `1e-4`: `runs/quasistatic-alpha5`, `-alpha10`, docs/accuracy.md).
pub const ASSUMED_FIRE_ITERATIONS_PER_STEP: u64 = 5_000;
/// ... and with friction (tangential springs hold the packing near its last state): 108 to 218 an increment
/// measured on the same packings, `mu` from `1e-3` to 10, increments from `1e-8` to `1e-3`.
pub const ASSUMED_FRICTIONAL_FIRE_ITERATIONS_PER_STEP: u64 = 250;
/// Rescales assumed for a packing at a target pressure, each a minimisation of
/// [`ASSUMED_RESCALE_ITERATIONS`] (3 to 7 measured on small packings: docs/model-notes.md, "prepare: a
/// target pressure"; 2, 2, 4, 6, 7 and 30, median 5, on the crossover study's alpha-10 packings).
pub const ASSUMED_PRESSURE_RESCALES: u64 = 5;
/// FIRE iterations assumed for the start of a pressure search, minimised at its `phi` near jamming:
/// 89142 and 195221 measured on the crossover study's alpha-10 starts (N 918, phi 0.422, to `1e-8`). It
/// is counted once for the packings of one start ([`Job::shared_start`]), which share it.
pub const ASSUMED_SEARCH_START_ITERATIONS: u64 = 140_000;
/// FIRE iterations assumed for one rescale of a pressure search: the mean of the 51 of the crossover
/// study's alpha-10 packings is 53682 (median 23397; from 1 to 2.1e5).
pub const ASSUMED_RESCALE_ITERATIONS: u64 = 50_000;

/// Bytes a job is taken to hold per rod: a round, generous figure (not measured; the state's vectors, forces,
/// neighbour list, contact history and a checkpoint's copy come to well under it), enough to refuse a job
/// this machine cannot hold (`n: 1000000000`) before anything is allocated.
pub const ESTIMATED_BYTES_PER_ROD: u64 = 4096;

/// This machine's memory in bytes (`MemTotal` of `/proc/meminfo`; `None` where it cannot be read).
pub fn machine_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kib: u64 = info.lines().find(|l| l.starts_with("MemTotal:"))?.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[derive(Clone, Debug, Serialize)]
pub struct PlannedJob {
    pub id: String,
    pub kind: JobKind,
    pub parameters: BTreeMap<String, Value>,
    pub depends_on: Option<String>,
    /// A shear job's packing's parameters (empty for a packing).
    pub packing_parameters: BTreeMap<String, Value>,
    /// From the store, where it exists.
    pub status: String,
    /// Why it failed or is skipped (from the store; empty otherwise).
    pub reason: String,
    pub particles: u64,
    pub estimated_steps: u64,
    pub estimated_seconds: f64,
    /// [`ESTIMATED_BYTES_PER_ROD`] times the rods.
    pub estimated_bytes: u64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Plan {
    pub jobs: Vec<PlannedJob>,
    /// Jobs the grids give more than once, merged ([`crate::jobs::Expansion::notes`]).
    pub notes: Vec<String>,
    /// Parameters that take more than one value among the jobs of one kind (and an imported packing's
    /// `source_sha256`).
    pub varying: BTreeMap<String, Vec<String>>,
    pub calibration_particle_steps_per_second: f64,
    pub total_steps: u64,
    pub total_particle_steps: u64,
    pub total_seconds: f64,
    /// The cost of each packing grid and protocol block, in the file's order.
    pub blocks: Vec<BlockCost>,
}

/// What one packing grid or protocol block costs: the jobs it gives first (a job two blocks give counts
/// for the first, [`crate::jobs::Place`]).
#[derive(Clone, Debug, Serialize)]
pub struct BlockCost {
    /// `packing`, `packing[k]`, `protocols[k]`.
    pub place: String,
    /// The kind of its jobs (`None` where it gives no job of its own).
    pub kind: Option<JobKind>,
    pub jobs: usize,
    pub estimated_steps: u64,
    /// Rods times steps, summed over its jobs.
    pub estimated_particle_steps: u64,
    pub estimated_seconds: f64,
}

/// Steps of a job on packings of aspect ratio `alpha`: strain over rate and the law's default step (or
/// the job's own step rule, against the two-body stability limit), or FIRE iterations assumed.
fn estimated_steps(spec: &JobSpec, alpha: f64) -> u64 {
    let shapes = shapes_of(alpha);
    let dt = |law: &ContactParameters, rule: Option<TimeStepRule>| {
        let default = default_time_step(law, &shapes);
        rule.map_or(default, |r| r.step(default, stability_limit(law, &shapes), stiffest_two_body_period(law, &shapes)))
    };
    match spec {
        // the compression from random sequential addition to phi (a pressure target: to the grid's phi, its
        // first guess), at the rate and the law's default step, then its relaxations
        JobSpec::Packing(p) if p.friction.is_some() => {
            let spec = p.frictional_spec().expect("a packing with a law");
            let strain = (1.0 / FRICTIONAL_START_FRACTION).ln() / 3.0;
            let relaxations = if p.pressure.is_some() { ASSUMED_PRESSURE_RESCALES } else { 1 };
            (strain / (spec.compression_rate * dt(&spec.law, None))).ceil() as u64 + relaxations * ASSUMED_FIRE_ITERATIONS
        }
        // the start's share is added by the plan, once per start
        JobSpec::Packing(p) if p.pressure.is_some() => ASSUMED_PRESSURE_RESCALES * ASSUMED_RESCALE_ITERATIONS,
        JobSpec::Packing(_) => ASSUMED_FIRE_ITERATIONS,
        JobSpec::Ramp(r) => (r.final_strain / (r.strain_rate * dt(&r.law, r.time_step))).ceil() as u64,
        JobSpec::Oscillate(s) => {
            let omega = s.oscillate_spec().angular_frequency();
            (s.cycles as f64 * std::f64::consts::TAU / omega / dt(&s.law, None)).ceil() as u64
        }
        JobSpec::Quasistatic(s) => {
            let spec = s.quasistatic_spec();
            let per_step =
                if spec.relaxation().friction { ASSUMED_FRICTIONAL_FIRE_ITERATIONS_PER_STEP } else { ASSUMED_FIRE_ITERATIONS_PER_STEP };
            spec.legs().iter().map(Vec::len).sum::<usize>() as u64 * per_step
        }
    }
}

/// The two species of a packing of aspect ratio `alpha`.
fn shapes_of(alpha: f64) -> [Shape; 2] {
    [Shape::with_aspect_ratio(SMALL_DIAMETER, alpha), Shape::with_aspect_ratio(LARGE_DIAMETER, alpha)]
}

/// The first ramp whose time step every packing would refuse when the run starts
/// ([`rodpack_protocols::time_step_rule::refused_on_every_packing`]), with why and the fix, naming the key:
/// what `plan` and `run` refuse before any packing is made (unless `--debug-unchecked-time-step`). Only the
/// ramps `only` names are checked (all of them when it is empty: `run --jobs` runs those alone).
pub fn time_step_refused(jobs: &[Job], only: &[String]) -> Option<String> {
    let alpha_of =
        |id: &str| jobs.iter().find(|j| j.id == id).and_then(|j| if let JobSpec::Packing(p) = &j.spec { Some(p.alpha) } else { None });
    jobs.iter().find_map(|job| {
        let JobSpec::Ramp(r) = &job.spec else { return None };
        if !(only.is_empty() || only.contains(&job.id)) {
            return None;
        }
        let (rule, alpha) = (r.time_step?, alpha_of(&r.packing)?);
        let shapes = shapes_of(alpha);
        let (default, largest) = (default_time_step(&r.law, &shapes), largest_network_limit(&r.law, &shapes));
        if !refused_on_every_packing(rule, default, largest) {
            return None;
        }
        let (key, value) = rule.key_and_value();
        let why = match rule {
            TimeStepRule::OverLimit(_) => "a step above the stability limit it is measured against".to_string(),
            _ => format!(
                "the step {:.4e} is above {largest:.4e}, the largest stability limit any packing with a contact has under this law \
                 (k_n {}, alpha {alpha})",
                rule.step(default, f64::NAN, f64::NAN),
                r.law.k_n
            ),
        };
        Some(format!(
            "ramp {} (mu {}): `{key}: {value}` is refused by every packing: {why}; use `time_step_over_limit` at most 1 (0.9: \
             nine tenths of the packing's measured limit), a step under the law's default {default:.4e}, or `time_step_per_period` \
             (`--debug-unchecked-time-step` on plan and run skips this check)",
            job.id, r.law.mu
        ))
    })
}

/// Below this many FIRE tolerances of load, an increment's stress is uncertain by more than 2 % (the
/// plan's note).
pub const AFFINE_LOAD_PER_TOLERANCE: f64 = 50.0;

/// One note per quasistatic block whose smallest increment loads a contact (`k_n |dgamma| (l + d)`, the
/// scale `relative_tolerance` is a fraction of: `QuasistaticSpec::load_of`) by less than
/// [`AFFINE_LOAD_PER_TOLERANCE`] times the FIRE tolerance, without `relative_tolerance`: its relaxations stop
/// almost at once and the curve there is close to the affine one.
fn affine_increment_notes(expansion: &Expansion) -> Vec<String> {
    let by_id: BTreeMap<&str, &Job> = expansion.jobs.iter().map(|j| (j.id.as_str(), j)).collect();
    let mut notes = Vec::new();
    for place in &expansion.places {
        // (the smallest load over its tolerance, with its increment, load and tolerance), and how many
        let (mut worst, mut count): (Option<(f64, f64, f64, f64)>, usize) = (None, 0);
        for job in place.jobs.iter().filter_map(|id| by_id.get(id.as_str())) {
            let JobSpec::Quasistatic(q) = &job.spec else { continue };
            let spec = q.quasistatic_spec();
            let Some(JobSpec::Packing(p)) = job.depends_on.as_deref().and_then(|id| by_id.get(id)).map(|j| &j.spec) else { continue };
            let reach = Shape::longest_reach(&shapes_of(p.alpha));
            let smallest = spec.legs().iter().flatten().map(|d| d.abs()).fold(f64::INFINITY, f64::min);
            let load = spec.load_of(smallest, reach);
            let ratio = load / q.fire_tolerance;
            if spec.relative_tolerance.is_none() && ratio < AFFINE_LOAD_PER_TOLERANCE {
                count += 1;
                if worst.is_none_or(|w| ratio < w.0) {
                    worst = Some((ratio, smallest, load, q.fire_tolerance));
                }
            }
        }
        if let Some((_, increment, load, tolerance)) = worst {
            notes.push(format!(
                "{}: {count} quasistatic job(s) with increments down to {increment:.1e}, which load a contact by about \
                 {load:.1e} (k_n |dgamma| (l + d)) against fire_tolerance {tolerance:.0e}: each relaxation may stop with a \
                 residual of up to {:.2} of its load, so the stress of those increments is uncertain by about that fraction \
                 (above 1: the curve there is the affine one); set `relative_tolerance: 0.01` in the block (new ids: the \
                 jobs done without it stay in the store)",
                place.place,
                tolerance / load
            ));
        }
    }
    notes
}

/// The plan of a campaign's jobs, with `rate` particle-steps per second and each job's status in the store
/// with its reason (`pending` for those not in `statuses`).
pub fn plan(expansion: &Expansion, rate: f64, statuses: &BTreeMap<String, (Status, String)>) -> Plan {
    let jobs = &expansion.jobs;
    let by_id: BTreeMap<&str, &Job> = jobs.iter().map(|j| (j.id.as_str(), j)).collect();
    // the starts of pressure searches already counted: the first packing of a start pays for it
    let mut started = BTreeSet::new();
    let planned: Vec<PlannedJob> = jobs
        .iter()
        .map(|job| {
            let packing = job.depends_on.as_deref().and_then(|id| by_id.get(id).copied()).unwrap_or(job);
            let start = job.shared_start().filter(|key| started.insert(key.clone())).map_or(0, |_| ASSUMED_SEARCH_START_ITERATIONS);
            let (particles, steps) = match &packing.spec {
                JobSpec::Packing(p) => (p.n as u64, start + estimated_steps(&job.spec, p.alpha)),
                // a shear job whose packing is not among the jobs: nothing to estimate
                _ => (0, 0),
            };
            PlannedJob {
                id: job.id.clone(),
                kind: job.kind(),
                parameters: job.parameters(),
                depends_on: job.depends_on.clone(),
                packing_parameters: if job.depends_on.is_some() { packing.parameters() } else { BTreeMap::new() },
                status: statuses.get(&job.id).map_or(Status::Pending, |s| s.0).as_str().to_string(),
                reason: statuses.get(&job.id).map(|s| s.1.clone()).unwrap_or_default(),
                particles,
                estimated_steps: steps,
                estimated_seconds: steps as f64 * particles as f64 / rate,
                estimated_bytes: particles * ESTIMATED_BYTES_PER_ROD,
            }
        })
        .collect();
    let mut values: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for j in jobs.iter() {
        for (k, v) in j.parameters() {
            if k != "packing" {
                values.entry(k).or_default().insert(v.to_string());
            }
        }
    }
    // an imported packing's file hash is shown as a packing's seed would be, whether or not it varies
    let varying =
        values.into_iter().filter(|(k, v)| v.len() > 1 || k == SOURCE_SHA256).map(|(k, v)| (k, v.into_iter().collect())).collect();
    let by_id: BTreeMap<&str, &PlannedJob> = planned.iter().map(|j| (j.id.as_str(), j)).collect();
    let blocks = expansion
        .places
        .iter()
        .map(|place| {
            let jobs: Vec<&PlannedJob> = place.jobs.iter().filter_map(|id| by_id.get(id.as_str()).copied()).collect();
            BlockCost {
                place: place.place.clone(),
                kind: jobs.first().map(|j| j.kind),
                jobs: jobs.len(),
                estimated_steps: jobs.iter().map(|j| j.estimated_steps).sum(),
                estimated_particle_steps: jobs.iter().map(|j| j.particle_steps()).sum(),
                estimated_seconds: jobs.iter().map(|j| j.estimated_seconds).sum(),
            }
        })
        .collect();
    Plan {
        total_steps: planned.iter().map(|j| j.estimated_steps).sum(),
        total_particle_steps: planned.iter().map(PlannedJob::particle_steps).sum(),
        total_seconds: planned.iter().map(|j| j.estimated_seconds).sum(),
        blocks,
        jobs: planned,
        notes: expansion.notes.iter().cloned().chain(affine_increment_notes(expansion)).collect(),
        varying,
        calibration_particle_steps_per_second: rate,
    }
}

impl PlannedJob {
    /// Rods times estimated steps.
    pub fn particle_steps(&self) -> u64 {
        self.particles * self.estimated_steps
    }
}

impl Plan {
    /// The first job whose memory estimate exceeds `memory` bytes, with a message that gives the figures.
    pub fn too_large_for(&self, memory: u64) -> Option<String> {
        let job = self.jobs.iter().find(|j| j.estimated_bytes > memory)?;
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        Some(format!(
            "{} {} holds {} rods: about {:.1} GiB ({} bytes a rod, an estimate), more than this machine's {:.1} GiB; \
             give fewer rods (n), or plan it where there is the memory",
            job.kind,
            job.id,
            job.particles,
            gib(job.estimated_bytes),
            ESTIMATED_BYTES_PER_ROD,
            gib(memory)
        ))
    }

    /// The table a person reads.
    pub fn table(&self) -> String {
        let keys: Vec<&String> = self.varying.keys().collect();
        let mut out = format!("{:<16} {:<12} {:<16}", "id", "kind", "after");
        for k in &keys {
            out.push_str(&format!(" {:>14}", k));
        }
        out.push_str(&format!(" {:>12} {:>12} {:>9}\n", "steps", "est. time", "status"));
        for j in &self.jobs {
            out.push_str(&format!("{:<16} {:<12} {:<16}", j.id, j.kind.to_string(), j.depends_on.as_deref().unwrap_or("-")));
            for k in &keys {
                out.push_str(&format!(
                    " {:>14}",
                    j.parameters
                        .get(*k)
                        .or(j.packing_parameters.get(*k))
                        .map(|v| crate::jobs::column_text(v, k, true))
                        .unwrap_or_else(|| "-".into())
                ));
            }
            out.push_str(&format!(" {:>12} {:>12} {:>9}\n", j.estimated_steps, human(j.estimated_seconds), j.status));
        }
        let count = |k: JobKind| self.jobs.iter().filter(|j| j.kind == k).count();
        out.push_str(&format!(
            "\n{} jobs ({} packings, {} ramps, {} oscillations, {} quasistatic); {} steps, about {} on this machine's CPU \
             (calibrated at {:.3e} particle-steps/s; FIRE iterations assumed)\n",
            self.jobs.len(),
            count(JobKind::Packing),
            count(JobKind::Ramp),
            count(JobKind::Oscillate),
            count(JobKind::Quasistatic),
            self.total_steps,
            human(self.total_seconds),
            self.calibration_particle_steps_per_second
        ));
        out.push_str(&format!(
            "\n{:<16} {:<12} {:>8} {:>16} {:>12} {:>7}\n",
            "block", "kind", "jobs", "particle-steps", "est. time", "share"
        ));
        for b in &self.blocks {
            out.push_str(&format!(
                "{:<16} {:<12} {:>8} {:>16.3e} {:>12} {:>6.1}%\n",
                b.place,
                b.kind.map_or("-".to_string(), |k| k.to_string()),
                b.jobs,
                b.estimated_particle_steps as f64,
                human(b.estimated_seconds),
                100.0 * b.estimated_seconds / self.total_seconds.max(f64::MIN_POSITIVE)
            ));
        }
        for note in &self.notes {
            out.push_str(&format!("note: {note}\n"));
        }
        // skipped jobs, one line per reason (the jobs of one packing share it)
        let mut reasons: Vec<(&str, usize)> = Vec::new();
        for j in self.jobs.iter().filter(|j| j.status == Status::Skipped.as_str()) {
            match reasons.iter_mut().find(|(r, _)| *r == j.reason) {
                Some((_, count)) => *count += 1,
                None => reasons.push((&j.reason, 1)),
            }
        }
        for (reason, count) in reasons {
            out.push_str(&format!("skipped: {count} job{}: {reason}\n", if count == 1 { "" } else { "s" }));
        }
        out
    }
}

/// Seconds as a person reads them: `45 s`, `12 min`, `3.5 h`, `2.1 d`.
pub fn human(seconds: f64) -> String {
    if seconds < 120.0 {
        format!("{seconds:.0} s")
    } else if seconds < 7200.0 {
        format!("{:.0} min", seconds / 60.0)
    } else if seconds < 2.0 * 86400.0 {
        format!("{:.1} h", seconds / 3600.0)
    } else {
        format!("{:.1} d", seconds / 86400.0)
    }
}
