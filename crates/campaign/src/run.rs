//! Running a campaign: every job that is not done, packings first, on the chosen backend. Ramps and
//! oscillations checkpoint between samples (every `checkpoint_seconds` of wall time, and on Ctrl-C) and
//! resume from their last checkpoint.
//! A job that fails is marked failed with its diagnosis and the others go on.

use crate::jobs::{Job, JobKind};
use crate::load::Campaign;
use crate::store::{JobRecord, Series, Status, Store, StoreError};
use rodpack_engine::backend::Backend;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::cpu::{CpuBackend, CpuOptions};
use rodpack_engine::fire::FireOptions;
use rodpack_engine::observables::Observables;
use rodpack_engine::select::{backend_from_state, BackendChoice};
use rodpack_engine::state::SystemState as State;
use rodpack_engine::state::SystemState;
use rodpack_protocols::oscillate::{OscillateRun, OscillateSpec};
use rodpack_protocols::prepare::{prepare, PrepareSpec};
use rodpack_protocols::quasistatic::{quasistatic, QuasistaticSpec};
use rodpack_protocols::ramp::{RampResult, RampRun, RampSpec};
use rodpack_protocols::record::{Cost, ErrorIndicators};
use rodpack_protocols::sampled::SampledRun;
use rodpack_protocols::sampling::StrainSampling;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::time::Instant;

/// What the runner reports while a job runs (after every sample, and once when it ends).
#[derive(Clone, Debug, PartialEq)]
pub struct JobProgress {
    pub id: String,
    pub kind: JobKind,
    pub samples_done: usize,
    pub samples_total: usize,
    pub strain: f64,
    pub steps_per_second: f64,
    pub finished: bool,
}

pub type ProgressSink = std::sync::Arc<dyn Fn(&JobProgress) + Send + Sync>;

#[derive(Clone)]
pub struct RunOptions {
    pub threads: usize,
    pub checkpoint_seconds: f64,
    /// Run only these job ids (empty: all).
    pub only: Vec<String>,
    /// Stop after this many samples of ramps in total (tests of resume; `None`: never).
    pub stop_after_samples: Option<usize>,
    /// `(k, n)`: run only the k-th (from 0) of n shards; a packing and its jobs share a shard.
    pub shard: Option<(usize, usize)>,
    /// Jobs run at the same time (the threads are shared out between them).
    pub workers: usize,
    /// Where progress goes (bars on a terminal, log lines elsewhere); `None`: nowhere.
    pub progress: Option<ProgressSink>,
    /// Set (by Ctrl-C) to stop: a running ramp writes a checkpoint at its next sample and the run ends.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// The backend every job runs on (`Auto`: a hardware GPU with f64 where there is one).
    pub backend: BackendChoice,
    /// Debug switch: let fixed time steps above the stability limit through (to see such a run caught).
    pub unchecked_time_step: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            threads: 0,
            checkpoint_seconds: 120.0,
            only: Vec::new(),
            stop_after_samples: None,
            shard: None,
            workers: 1,
            progress: None,
            stop: None,
            backend: BackendChoice::Auto,
            unchecked_time_step: false,
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSummary {
    pub done: usize,
    pub skipped: usize,
    pub failed: usize,
    /// Jobs another live runner holds.
    pub busy: usize,
    pub interrupted: bool,
}

/// The shard (from 0) of every job: packings are dealt round-robin in plan order, and every shear job
/// goes with its packing.
pub fn shards(jobs: &[Job], n: usize) -> Vec<usize> {
    let mut of_packing = std::collections::HashMap::new();
    for j in jobs.iter().filter(|j| j.kind == JobKind::Packing) {
        let k = of_packing.len() % n.max(1);
        of_packing.insert(j.id.clone(), k);
    }
    jobs.iter().map(|j| of_packing[j.depends_on.as_ref().unwrap_or(&j.id)]).collect()
}

pub fn spec_hash(text: &str) -> String {
    Sha256::digest(text.as_bytes()).iter().take(8).map(|b| format!("{b:02x}")).collect()
}

fn cost_record(cost: &Cost, ind: &ErrorIndicators, rec: &mut JobRecord) {
    rec.cost.insert("wall_seconds".into(), cost.wall_seconds);
    rec.cost.insert("steps".into(), cost.steps as f64);
    rec.cost.insert("particle_steps_per_second".into(), cost.particle_steps_per_second);
    rec.cost.insert("threads".into(), cost.threads as f64);
    rec.cost.insert("time_step".into(), cost.time_step);
    rec.cost_text.insert("backend".into(), cost.backend.clone());
    rec.cost_text.insert("device".into(), cost.device.clone());
    rec.cost_text.insert("precision".into(), cost.precision.clone());
    rec.indicators.insert("energy_balance_relative".into(), ind.energy_balance_relative);
    rec.indicators.insert("max_overlap_ratio".into(), ind.max_overlap_ratio);
    rec.indicators.insert("time_step_over_limit".into(), ind.time_step_over_limit);
    rec.indicators.insert("fire_residual".into(), ind.fire_residual.unwrap_or(f64::NAN));
    rec.indicators.insert("momentum_per_particle".into(), ind.momentum_per_particle);
    rec.warnings = ind.warnings();
}

/// The observables of MODEL.md as one series each.
fn series(samples: &[Observables]) -> BTreeMap<String, Series> {
    let mut out = BTreeMap::new();
    let mut add = |name: &str, units: &'static str, description: &'static str, f: &dyn Fn(&Observables) -> f64| {
        out.insert(name.to_string(), Series { values: samples.iter().map(f).collect(), units, description });
    };
    add("time", "sqrt(m/k_n)", "time since the start of the run", &|o| o.time);
    add("strain", "1", "shear strain gamma", &|o| o.strain);
    add("shear_stress", "k_n/d", "sigma = -P_xy, contact part", &|o| o.shear_stress);
    add("shear_stress_normal", "k_n/d", "sigma from the normal forces", &|o| o.shear_stress_normal);
    add("shear_stress_tangential", "k_n/d", "sigma from the tangential forces", &|o| o.shear_stress_tangential);
    add("shear_stress_side", "k_n/d", "sigma from side contacts", &|o| o.shear_stress_side);
    add("shear_stress_end", "k_n/d", "sigma from end contacts", &|o| o.shear_stress_end);
    add("pressure", "k_n/d", "tr(P)/3, contact part", &|o| o.pressure);
    add("contact_number", "1", "z = 2 N_c / N", &|o| o.contact_number);
    add("end_contact_fraction", "1", "fraction of end contacts", &|o| o.end_contact_fraction);
    add("sliding_contacts", "1", "contacts at the Coulomb limit", &|o| o.sliding_contacts as f64);
    add("spring_mean_square", "d^2", "<xi.xi> over contacts", &|o| o.spring_mean_square);
    add("overlap_mean_square", "d^2", "<delta^2> over contacts", &|o| o.overlap_mean_square);
    add("reference_overlap_change_mean_square", "d^2", "<(delta - delta_0)^2> over the initial contacts", &|o| {
        o.reference_overlap_change_mean_square
    });
    add("nonaffine_y_mean_square", "d^2", "(1/N) sum (Y_i - Y_i(0))^2", &|o| o.nonaffine_y_mean_square);
    add("energy_normal", "k_n d^2", "E_n", &|o| o.energies.normal);
    add("energy_tangential", "k_n d^2", "E_t", &|o| o.energies.tangential);
    add("energy_kinetic", "k_n d^2", "translational plus rotational kinetic energy", &|o| o.energies.kinetic());
    add("work", "k_n d^2", "W = V int sigma dgamma", &|o| o.energies.work);
    add("viscous_dissipation", "k_n d^2", "int sum (c_n v_n^2 + c_t v_t^2) dt", &|o| o.energies.viscous_dissipation);
    add("coulomb_dissipation", "k_n d^2", "spring energy removed by sliding", &|o| o.energies.coulomb_dissipation);
    add("energy_balance_residual", "k_n d^2", "W - dE_pot - dE_kin - D_visc - D_coulomb", &|o| o.energies.balance_residual);
    out
}

fn packing_record(state: &SystemState, results: BTreeMap<String, f64>) -> JobRecord {
    let c = &state.configuration;
    let n = c.len();
    let flat = |v: &[rodpack_engine::vec3::Vec3]| v.iter().flat_map(|p| [p.x, p.y, p.z]).collect::<Vec<f64>>();
    let mut rec = JobRecord { status: Some(Status::Done), results, ..Default::default() };
    rec.arrays.insert("positions".into(), (flat(&c.positions), vec![n, 3]));
    rec.arrays.insert("axes".into(), (flat(&c.axes), vec![n, 3]));
    rec.arrays.insert("diameters".into(), (c.shapes.iter().map(|s| s.diameter).collect(), vec![n]));
    rec.arrays.insert("lengths".into(), (c.shapes.iter().map(|s| s.length).collect(), vec![n]));
    rec.arrays.insert("box".into(), (vec![c.bx.lengths.x, c.bx.lengths.y, c.bx.lengths.z], vec![3]));
    rec.checkpoint = Some(bincode::serialize(&(state, ())).expect("a state serialises"));
    rec
}

fn packing_state(store: &Store, id: &str) -> Result<SystemState, String> {
    let (status, bytes) = store.read(id).map_err(|e| e.to_string())?;
    if status != Status::Done {
        return Err(format!("its packing {id} is {}", status.as_str()));
    }
    let bytes = bytes.ok_or_else(|| format!("packing {id} has no state"))?;
    bincode::deserialize::<(SystemState, ())>(&bytes).map(|s| s.0).map_err(|e| format!("packing {id}: unreadable state: {e}"))
}

fn ramp_results(r: &RampResult) -> BTreeMap<String, f64> {
    let mut m = BTreeMap::new();
    m.insert("modulus".into(), r.modulus.map(|f| f.modulus).unwrap_or(f64::NAN));
    m.insert("crossover_strain".into(), r.crossover_strain.unwrap_or(f64::NAN));
    let last = r.samples.last().cloned().unwrap_or_default();
    m.insert("final_shear_stress".into(), last.shear_stress);
    m.insert("final_contact_number".into(), last.contact_number);
    m.insert("final_pressure".into(), last.pressure);
    m
}

/// What a sampled run needs from the runner.
struct Ctx<'a> {
    store: &'a Store,
    cpu: CpuOptions,
    backend: BackendChoice,
    opts: &'a RunOptions,
    samples_left: &'a std::sync::Mutex<Option<usize>>,
    report: &'a (dyn Fn(&Job, &rodpack_protocols::record::Progress) + Sync),
}

impl Ctx<'_> {
    /// The job's backend, continuing from `state`.
    fn open(&self, state: &State) -> Result<Box<dyn Backend>, String> {
        backend_from_state(self.backend, state, self.cpu).map_err(|e| e.to_string())
    }
}

/// Start a sampled run from the job's packing, or continue it from the job's checkpoint; advance it to
/// the end, writing a checkpoint every `checkpoint_seconds` and when asked to stop (then `None`).
fn sampled<R: SampledRun>(
    ctx: &Ctx,
    job: &Job,
    checkpoint: &Option<Vec<u8>>,
    start: impl FnOnce(&mut dyn Backend) -> Result<R, String>,
) -> Result<Option<(Box<dyn Backend>, R)>, String> {
    let (mut b, mut run) = match checkpoint {
        Some(bytes) => {
            let (state, run): (SystemState, R) = bincode::deserialize(bytes).map_err(|e| format!("unreadable checkpoint: {e}"))?;
            (ctx.open(&state)?, run)
        }
        None => {
            let state = packing_state(ctx.store, job.depends_on.as_deref().unwrap_or_default())?;
            let mut b = ctx.open(&state)?;
            let run = start(&mut *b)?;
            (b, run)
        }
    };
    let mut last_checkpoint = Instant::now();
    while !run.is_done() {
        run.advance(&mut *b).map_err(|e| e.to_string())?;
        (ctx.report)(job, &run.progress());
        let budget_spent = ctx.samples_left.lock().unwrap().as_mut().is_some_and(|n| {
            *n = n.saturating_sub(1);
            *n == 0
        });
        let stop = budget_spent || ctx.opts.stop.as_ref().is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed));
        if stop || last_checkpoint.elapsed().as_secs_f64() >= ctx.opts.checkpoint_seconds {
            let rec = JobRecord {
                status: Some(Status::Running),
                series: series(run.samples()),
                checkpoint: Some(bincode::serialize(&(b.export_state(), &run)).expect("a run state serialises")),
                ..Default::default()
            };
            ctx.store.write_job(job, &rec).map_err(|e| e.to_string())?;
            last_checkpoint = Instant::now();
            if stop {
                return Ok(None);
            }
        }
    }
    Ok(Some((b, run)))
}

/// Run every job that is not done. Returns what happened; store errors end the run.
pub fn run(campaign: &Campaign, opts: &RunOptions, log: &(dyn Fn(&str) + Sync)) -> Result<RunSummary, StoreError> {
    let store = Store::open(&campaign.store())?;
    let logs = store.root.join("logs");
    let _ = std::fs::create_dir_all(&logs);
    // every line also goes to the job's own log file
    let log = |line: &str| {
        log(line);
        if let Some(id) = line.split_whitespace().nth(1).map(|s| s.trim_end_matches(':')) {
            if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(logs.join(format!("{id}.log"))) {
                use std::io::Write;
                let _ = writeln!(f, "{line}");
            }
        }
    };
    let report = |job: &Job, p: &rodpack_protocols::record::Progress| {
        if let Some(sink) = &opts.progress {
            sink(&JobProgress {
                id: job.id.clone(),
                kind: job.kind,
                samples_done: p.samples_done,
                samples_total: p.samples_total,
                strain: p.strain,
                steps_per_second: p.steps_per_second,
                finished: false,
            });
        }
    };
    let finished = |job: &Job| {
        if let Some(sink) = &opts.progress {
            sink(&JobProgress {
                id: job.id.clone(),
                kind: job.kind,
                samples_done: 0,
                samples_total: 0,
                strain: 0.0,
                steps_per_second: 0.0,
                finished: true,
            });
        }
    };
    let stopping = || opts.stop.as_ref().is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed));
    let jobs = crate::jobs::expand(&campaign.spec);
    let summary = std::sync::Mutex::new(RunSummary::default());
    let samples_left = std::sync::Mutex::new(opts.stop_after_samples);
    let workers = opts.workers.max(1);
    // the cores are shared out between the workers
    let threads = if opts.threads == 0 { std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) } else { opts.threads };
    let cpu = CpuOptions { threads: (threads / workers).max(1), unchecked_time_step: opts.unchecked_time_step, ..Default::default() };
    let index_lock = std::sync::Mutex::new(());
    let write_index = |store: &Store| -> Result<(), StoreError> {
        let _one_at_a_time = index_lock.lock().unwrap();
        write_index(campaign, store, &jobs)
    };
    let shard_of = shards(&jobs, opts.shard.map(|s| s.1).unwrap_or(1));
    let interrupted = std::sync::atomic::AtomicBool::new(false);
    let count = |f: &dyn Fn(&mut RunSummary)| f(&mut summary.lock().unwrap());
    // resolved once: `auto` probes the adapters
    let ctx = Ctx { store: &store, cpu, backend: opts.backend.resolve(), opts, samples_left: &samples_left, report: &report };
    let process = |job: &Job| -> Result<(), StoreError> {
        if stopping() || interrupted.load(std::sync::atomic::Ordering::Relaxed) {
            count(&|s| s.interrupted = true);
            return Ok(());
        }
        if store.read(&job.id)?.0 == Status::Done {
            remove_stale_claim(&store.root.join("jobs"), job, &log);
            count(&|s| s.skipped += 1);
            return Ok(());
        }
        // a shear job waits for its packing: another runner may still be preparing it
        if let Some(packing) = &job.depends_on {
            match store.read(packing)?.0 {
                Status::Done => {}
                Status::Failed => {
                    let diagnosis = format!("its packing {packing} failed");
                    store
                        .write_job(job, &JobRecord { status: Some(Status::Failed), diagnosis: diagnosis.clone(), ..Default::default() })?;
                    count(&|s| s.failed += 1);
                    log(&format!("{} {}: failed: {diagnosis}", job.kind, job.id));
                    return write_index(&store);
                }
                other => {
                    log(&format!("{} {}: waiting, its packing {packing} is {}", job.kind, job.id, other.as_str()));
                    count(&|s| s.busy += 1);
                    return Ok(());
                }
            }
        }
        let jobs_dir = store.root.join("jobs");
        let _claim = match crate::claim::try_claim(&jobs_dir, &job.id)
            .map_err(|source| StoreError::Io { path: jobs_dir.display().to_string(), source })?
        {
            crate::claim::Attempt::Taken(c) => c,
            crate::claim::Attempt::TakenOver(c, h) => {
                log(&format!("{} {}: taking over the stale claim of {} pid {}", job.kind, job.id, h.host, h.pid));
                c
            }
            crate::claim::Attempt::Busy(h) => {
                log(&format!("{} {}: held by {} pid {}, left to it", job.kind, job.id, h.host, h.pid));
                count(&|s| s.busy += 1);
                return Ok(());
            }
        };
        // read again under the claim: another runner may have finished it meanwhile
        let (status, checkpoint) = store.read(&job.id)?;
        if status == Status::Done {
            count(&|s| s.skipped += 1);
            return Ok(());
        }
        log(&format!("{} {}: starting{}", job.kind, job.id, if checkpoint.is_some() { " from its checkpoint" } else { "" }));
        let outcome: Result<Option<JobRecord>, String> = (|| match job.kind {
            JobKind::Packing => {
                let spec = PrepareSpec::new(
                    job.real("n").unwrap() as usize,
                    job.real("alpha").unwrap(),
                    job.real("phi").unwrap(),
                    job.real("seed").unwrap() as u64,
                );
                let start = CpuBackend::new(spec.initial_configuration().map_err(|e| e.to_string())?, ContactParameters::elastic(), cpu)
                    .map_err(|e| e.to_string())?
                    .export_state();
                let mut b = ctx.open(&start)?;
                let r = prepare(&mut *b, &FireOptions { force_tolerance: job.real("fire_tolerance").unwrap(), ..Default::default() });
                let mut results = BTreeMap::new();
                results.insert("energy".into(), r.energy);
                results.insert("pressure".into(), r.pressure);
                results.insert("contact_number".into(), r.contact_number);
                results.insert("contact_number_without_rattlers".into(), r.contact_number_without_rattlers);
                results.insert("end_contact_fraction".into(), r.end_contact_fraction);
                results.insert("rattlers".into(), r.rattlers as f64);
                results.insert("jammed".into(), if r.jammed { 1.0 } else { 0.0 });
                results.insert("fire_converged".into(), if r.fire.converged { 1.0 } else { 0.0 });
                let mut rec = packing_record(&r.state, results);
                cost_record(&r.cost, &r.indicators, &mut rec);
                Ok(Some(rec))
            }
            JobKind::Ramp => {
                let sampling = match (job.real("smallest_strain"), job.real("per_decade"), job.real("linear")) {
                    (Some(s), Some(p), Some(l)) => StrainSampling { smallest_strain: s, per_decade: p as u32, linear: l as u32 },
                    _ => StrainSampling::default(),
                };
                let spec =
                    RampSpec { sampling, ..RampSpec::new(job.law(), job.real("strain_rate").unwrap(), job.real("final_strain").unwrap()) };
                let start = |b: &mut dyn Backend| {
                    // the default step and the limit of this law on this packing (the limit depends on its contacts)
                    b.set_law(spec.law).map_err(|e| e.to_string())?;
                    b.use_default_time_step();
                    let spec = RampSpec { time_step: job.time_step(b.time_step(), b.stability_limit()), ..spec };
                    RampRun::start(b, spec).map_err(|e| e.to_string())
                };
                let Some((b, run)) = sampled(&ctx, job, &checkpoint, start)? else {
                    return Ok(None);
                };
                let r = run.finish(&*b);
                let mut rec =
                    JobRecord { status: Some(Status::Done), results: ramp_results(&r), series: series(&r.samples), ..Default::default() };
                cost_record(&r.cost, &r.indicators, &mut rec);
                Ok(Some(rec))
            }
            JobKind::Oscillate => {
                let spec = OscillateSpec {
                    law: job.law(),
                    amplitude: job.real("amplitude").unwrap(),
                    strain_rate: job.real("strain_rate").unwrap(),
                    omega: job.real("omega"),
                    cycles: job.real("cycles").unwrap() as u32,
                    samples_per_cycle: job.real("samples_per_cycle").unwrap() as u32,
                    time_step: None,
                };
                let Some((b, run)) = sampled(&ctx, job, &checkpoint, |b| OscillateRun::start(b, spec).map_err(|e| e.to_string()))? else {
                    return Ok(None);
                };
                let r = run.finish(&*b);
                let mut rec = JobRecord { status: Some(Status::Done), series: series(&r.samples), ..Default::default() };
                let cycle = |f: &dyn Fn(&rodpack_protocols::oscillate::CycleResult) -> f64| Series {
                    values: r.cycles.iter().map(f).collect(),
                    units: "k_n/d or k_n d^2",
                    description: "per cycle",
                };
                rec.series.insert("cycle_storage_modulus".into(), cycle(&|c| c.storage_modulus));
                rec.series.insert("cycle_loss_modulus".into(), cycle(&|c| c.loss_modulus));
                rec.series.insert("cycle_loop_work".into(), cycle(&|c| c.loop_work));
                rec.series.insert("cycle_dissipated".into(), cycle(&|c| c.dissipated));
                if let Some(c) = r.cycles.last() {
                    rec.results.insert("storage_modulus".into(), c.storage_modulus);
                    rec.results.insert("loss_modulus".into(), c.loss_modulus);
                }
                cost_record(&r.cost, &r.indicators, &mut rec);
                Ok(Some(rec))
            }
            JobKind::Quasistatic => {
                let state = packing_state(&store, job.depends_on.as_deref().unwrap())?;
                let mut b = ctx.open(&state)?;
                let spec = QuasistaticSpec {
                    strain_step: job.real("strain_step").unwrap(),
                    final_strain: job.real("final_strain").unwrap(),
                    fire: FireOptions { force_tolerance: job.real("fire_tolerance").unwrap(), ..Default::default() },
                    modulus_window: None,
                };
                let r = quasistatic(&mut *b, spec, &mut |p| report(job, p)).map_err(|e| e.to_string())?;
                let mut rec = JobRecord { status: Some(Status::Done), series: series(&r.samples), ..Default::default() };
                rec.results.insert("modulus".into(), r.modulus.map(|m| m.modulus).unwrap_or(f64::NAN));
                rec.results.insert("all_converged".into(), if r.all_converged { 1.0 } else { 0.0 });
                cost_record(&r.cost, &r.indicators, &mut rec);
                Ok(Some(rec))
            }
        })();
        match outcome {
            Ok(Some(rec)) => {
                store.write_job(job, &rec)?;
                count(&|s| s.done += 1);
                for w in &rec.warnings {
                    log(&format!("{} {}: warning: {w}", job.kind, job.id));
                }
                log(&format!("{} {}: done", job.kind, job.id));
            }
            Ok(None) => {
                count(&|s| s.interrupted = true);
                interrupted.store(true, std::sync::atomic::Ordering::Relaxed);
                log(&format!("{} {}: stopped after a checkpoint", job.kind, job.id));
            }
            Err(diagnosis) => {
                store.write_job(job, &JobRecord { status: Some(Status::Failed), diagnosis: diagnosis.clone(), ..Default::default() })?;
                count(&|s| s.failed += 1);
                log(&format!("{} {}: failed: {diagnosis}", job.kind, job.id));
            }
        }
        finished(job);
        write_index(&store)
    };
    // packings first, then the jobs that start from them; each phase shared by the workers
    for phase in [true, false] {
        let queue: std::sync::Mutex<std::collections::VecDeque<&Job>> = std::sync::Mutex::new(
            jobs.iter()
                .zip(&shard_of)
                .filter(|(j, &k)| {
                    (j.kind == JobKind::Packing) == phase
                        && (opts.only.is_empty() || opts.only.contains(&j.id))
                        && opts.shard.is_none_or(|(mine, _)| mine == k)
                })
                .map(|(j, _)| j)
                .collect(),
        );
        let errors = std::sync::Mutex::new(Vec::new());
        std::thread::scope(|scope| {
            for _ in 0..workers {
                scope.spawn(|| loop {
                    let Some(job) = queue.lock().unwrap().pop_front() else { break };
                    if let Err(e) = process(job) {
                        errors.lock().unwrap().push(e);
                        break;
                    }
                });
            }
        });
        if let Some(e) = errors.into_inner().unwrap().into_iter().next() {
            return Err(e);
        }
    }
    write_index(&store)?;
    Ok(summary.into_inner().unwrap())
}

/// Rewrite `campaign.h5` from the job files: the spec, every job's status and headline results, the links.
pub fn write_index(campaign: &Campaign, store: &Store, jobs: &[Job]) -> Result<(), StoreError> {
    let rows: Vec<(Status, BTreeMap<String, f64>)> =
        jobs.iter().map(|j| (store.read(&j.id).map(|r| r.0).unwrap_or(Status::Pending), store.read_results(&j.id))).collect();
    store.write_index(&campaign.spec.name, &campaign.text, &spec_hash(&campaign.text), jobs, &rows)
}

/// Status of every job: `(job, status, diagnosis)`.
/// A finished job's claim left by a runner killed after writing the results and before removing it.
fn remove_stale_claim(jobs_dir: &std::path::Path, job: &Job, log: &dyn Fn(&str)) {
    if let Some(h) = crate::claim::holder(jobs_dir, &job.id).filter(crate::claim::Holder::is_stale) {
        if std::fs::remove_file(crate::claim::claim_path(jobs_dir, &job.id)).is_ok() {
            log(&format!("{} {}: done; removed the stale claim of {} pid {}", job.kind, job.id, h.host, h.pid));
        }
    }
}

pub fn status(campaign: &Campaign) -> Result<Vec<(Job, Status, String)>, StoreError> {
    let store = Store::open(&campaign.store())?;
    crate::jobs::expand(&campaign.spec)
        .into_iter()
        .map(|j| {
            let (s, _) = store.read(&j.id)?;
            // a claim counts only while its holder lives, and never over a finished job: a runner killed
            // between writing a job's results and removing its claim leaves the claim behind
            if let Some(h) = crate::claim::holder(&store.root.join("jobs"), &j.id).filter(|_| s != Status::Done) {
                if !h.is_stale() {
                    return Ok((j, Status::Running, format!("claimed by {} pid {} since {}", h.host, h.pid, h.since)));
                }
                return Ok((j, s, format!("stale claim of {} pid {} (the next run takes it over)", h.host, h.pid)));
            }
            let diagnosis = hdf5::File::open(store.job_path(&j.id))
                .ok()
                .and_then(|f| f.attr("diagnosis").ok()?.read_scalar::<hdf5::types::VarLenUnicode>().ok())
                .map(|d| d.as_str().to_string())
                .unwrap_or_default();
            Ok((j, s, diagnosis))
        })
        .collect()
}
