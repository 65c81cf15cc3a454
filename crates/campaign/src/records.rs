//! What a finished (or checkpointed) run leaves in its job file: the protocol's results as a
//! [`JobRecord`] (headline numbers, the observables as series, cost and indicators), and the engine state
//! saved in a packing or a checkpoint, read back when a shear job starts or resumes.

use crate::error::JobError;
use crate::kept::{Kept, KeptError};
use crate::store::indicators::TIME_STEP_OVER_NETWORK_LIMIT;
use crate::store::{Array, ArrayValues, JobRecord, Series, Snapshot, Status, Store};
use rodpack_engine::contact_forces::ContactForces;
use rodpack_engine::contact_network::{contact_network, ContactRecord};
use rodpack_engine::observables::Observables;
use rodpack_engine::state::{Configuration, SystemState};
use rodpack_engine::vec3::Vec3;
use rodpack_protocols::curve::Curve;
use rodpack_protocols::oscillate::{CycleResult, OscillateResult};
use rodpack_protocols::prepare::PrepareResult;
use rodpack_protocols::pressure_search::SearchPoint;
use rodpack_protocols::quasistatic::QuasistaticResult;
use rodpack_protocols::ramp::RampResult;
use rodpack_protocols::record::{Cost, ErrorIndicators};
use rodpack_protocols::sample::Sample;
use std::collections::BTreeMap;

/// A finished job's record: `results` and `series`, with the cost and the indicators of the run.
fn done(results: BTreeMap<String, f64>, series: BTreeMap<String, Series>, cost: &Cost, ind: &ErrorIndicators) -> JobRecord {
    let mut rec = JobRecord { status: Some(Status::Done), results, series, ..Default::default() };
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
    rec.indicators.insert(TIME_STEP_OVER_NETWORK_LIMIT.into(), ind.time_step_over_network_limit);
    rec.indicators.insert("fire_residual".into(), ind.fire_residual.unwrap_or(f64::NAN));
    rec.indicators.insert("momentum_per_particle".into(), ind.momentum_per_particle);
    if let Some(b) = &ind.energy_budget {
        rec.indicators.insert("energy_balance_over_flows".into(), b.residual_over_flows());
        for (name, value) in [
            ("budget_work", b.work),
            ("budget_normal_energy_change", b.normal_change),
            ("budget_tangential_energy_change", b.tangential_change),
            ("budget_kinetic_energy_change", b.kinetic_change),
            ("budget_viscous_dissipation", b.viscous_dissipation),
            ("budget_coulomb_dissipation", b.coulomb_dissipation),
            ("budget_residual", b.residual),
        ] {
            rec.results.insert(name.into(), value);
        }
    }
    rec.warnings = ind.warnings();
    rec
}

/// A job that failed, with why.
pub fn failed(diagnosis: String) -> JobRecord {
    JobRecord { status: Some(Status::Failed), diagnosis, ..Default::default() }
}

/// Name the runner that wrote a job's end in its record's cost: `runner_host`, `runner_build` (the build,
/// [`crate::kept::BUILD`], so a store says which commit wrote which job) and `runner_pid`, and in a
/// Slurm task its ids (`slurm_job`, `slurm_array_job`, `slurm_array_task`, `slurm_restarts`), from the
/// environment Slurm gives it (schemas/results.md): which task ran a job, for its user and for tests.
pub fn stamp_runner(rec: &mut JobRecord) {
    rec.cost_text.insert("runner_host".into(), rodpack_store::host::host_name());
    rec.cost_text.insert("runner_build".into(), crate::kept::BUILD.into());
    rec.cost.insert("runner_pid".into(), std::process::id() as f64);
    if let Some(task) = crate::slurm_task::SlurmTask::from_env() {
        let ids = [("slurm_job", Some(task.job)), ("slurm_array_job", task.array_job), ("slurm_array_task", task.array_task)];
        for (key, id) in ids.into_iter().chain([("slurm_restarts", Some(task.restarts))]) {
            if let Some(id) = id {
                rec.cost.insert(key.into(), id as f64);
            }
        }
    }
}

/// A job not run, with why (a shear job on a packing below jamming).
pub fn skipped(reason: String) -> JobRecord {
    JobRecord { status: Some(Status::Skipped), diagnosis: reason, ..Default::default() }
}

fn flag(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// The observables of MODEL.md as one series each, and the contact forces of every sample ([`FORCES`]
/// but their mean, which the observables hold; NaN in samples kept before the forces were recorded).
pub fn series(samples: &[Sample]) -> BTreeMap<String, Series> {
    let mut out = BTreeMap::new();
    for &(name, units, description, f) in FORCES.iter().filter(|q| q.0 != "mean_normal_force") {
        out.insert(name.to_string(), Series { values: samples.iter().map(|s| f(&s.forces)).collect(), units, description });
    }
    let mut add = |name: &str, units: &'static str, description: &'static str, f: &dyn Fn(&Observables) -> f64| {
        out.insert(name.to_string(), Series { values: samples.iter().map(|s| f(s)).collect(), units, description });
    };
    add("time", "sqrt(m/k_n)", "time since the start of the run", &|o| o.time);
    add("strain", "1", "shear strain gamma", &|o| o.strain);
    add("shear_stress", "k_n/d", "sigma = -P_xy, contact part", &|o| o.shear_stress);
    add("shear_stress_normal", "k_n/d", "sigma from the normal forces", &|o| o.shear_stress_normal);
    add("shear_stress_tangential", "k_n/d", "sigma from the tangential forces", &|o| o.shear_stress_tangential);
    add("shear_stress_side", "k_n/d", "sigma from side contacts", &|o| o.shear_stress_side);
    add("shear_stress_end", "k_n/d", "sigma from end contacts", &|o| o.shear_stress_end);
    add("pressure", "k_n/d", "tr(P)/3, contact part", &|o| o.pressure);
    add("kinetic_shear_stress", "k_n/d", "-K_xy, K = (1/V) sum m u u (peculiar velocities)", &|o| o.kinetic_shear_stress());
    add("kinetic_pressure", "k_n/d", "tr(K)/3", &|o| o.kinetic_pressure());
    add("contact_number", "1", "z = 2 N_c / N", &|o| o.contact_number);
    add("end_contact_fraction", "1", "fraction of end contacts", &|o| o.end_contact_fraction);
    add("end_contact_rod_fraction", "1", "fraction of rods in at least one end contact (both rods of an end contact count)", &|o| {
        o.end_contact_rod_fraction
    });
    add("mean_normal_force", "k_n d", "<|F_n|> over contacts", &|o| o.mean_normal_force);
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

/// A relaxed packing: its headline numbers, its arrays for analysts, and its state for the shear jobs.
pub fn packing(r: &PrepareResult) -> JobRecord {
    let mut results = BTreeMap::from([
        ("energy".to_string(), r.energy),
        ("pressure".to_string(), r.pressure),
        ("contact_number".to_string(), r.contact_number),
        ("contact_number_without_rattlers".to_string(), r.contact_number_without_rattlers),
        ("end_contact_fraction".to_string(), r.end_contact_fraction),
        ("end_contact_rod_fraction".to_string(), r.end_contact_rod_fraction),
        ("rattlers".to_string(), r.rattlers as f64),
        ("jammed".to_string(), flag(r.jammed)),
        ("fire_converged".to_string(), flag(r.fire.converged)),
        ("fire_iterations".to_string(), r.fire.iterations as f64),
        ("phi_reached".to_string(), r.volume_fraction()),
        ("max_overlap_ratio".to_string(), r.indicators.max_overlap_ratio),
        ("overlap_unphysical".to_string(), flag(r.unphysical_overlap())),
    ]);
    let mut series = BTreeMap::new();
    if let Some(search) = &r.pressure_search {
        results.insert("pressure_converged".into(), flag(search.converged));
        results.insert("pressure_rescales".into(), search.rescales() as f64);
        results.insert("pressure_start_shared".into(), flag(search.shared_start));
        let of =
            |f: fn(&SearchPoint) -> f64, units, description| Series { values: search.points.iter().map(f).collect(), units, description };
        series.insert(
            "search_phi".to_string(),
            of(|q| q.phi, "1", "volume fraction of each packing the pressure search minimised (the start's first, the packing's last)"),
        );
        series.insert("search_pressure".to_string(), of(|q| q.pressure, "k_n/d", "pressure of each packing the pressure search minimised"));
        series.insert(
            "search_fire_iterations".to_string(),
            of(|q| q.fire_iterations as f64, "1", "FIRE iterations of each minimisation of the pressure search"),
        );
    }
    results.extend(force_results("", &r.forces));
    let mut rec = done(results, series, &r.cost, &r.indicators);
    // the packing's own words for its overlaps and its pressure target
    rec.warnings = r.warnings();
    for (name, array) in configuration_arrays(&r.state.configuration) {
        if let ArrayValues::Real(values) = array.values {
            rec.arrays.insert(name.to_string(), (values, array.shape));
        }
    }
    rec.checkpoint = Some(crate::kept::encode(&r.state, &()));
    rec
}

/// A state's normal forces and cap contacts by name, units and meaning: a packing's results, a shear job's
/// start (`start_*`), and a series over its samples. `virial_ratio` is the pressure over
/// `pressure_from_mean_force`; `one_cap_rod_fraction` is the paper's `f`.
type ForceQuantity = (&'static str, &'static str, &'static str, fn(&ContactForces) -> f64);
const FORCES: [ForceQuantity; 8] = [
    ("mean_normal_force", "k_n d", "<|F_n|> over contacts", |f| f.mean_normal_force),
    ("median_normal_force", "k_n d", "the median of |F_n| over contacts", |f| f.median_normal_force),
    ("mean_branch_length", "d", "<|D.e|> over contacts: the centre-to-centre branch along the normal", |f| f.mean_branch_length),
    ("pressure_from_mean_force", "k_n/d", "N_c <|F_n|> <|D.e|> / (3V): the pressure of uncorrelated normal forces", |f| {
        f.pressure_from_mean_force
    }),
    ("virial_ratio", "1", "the contact pressure over pressure_from_mean_force", |f| f.pressure / f.pressure_from_mean_force),
    ("affine_tangential_per_strain", "d", "how fast a spring grows per strain if the rods followed the strain affinely", |f| {
        f.affine_tangential_per_strain
    }),
    ("one_cap_rod_fraction", "1", "rods with at least one of their own caps in a contact (the paper's f)", |f| f.one_cap_rod_fraction),
    ("both_caps_rod_fraction", "1", "rods with both caps in contacts", |f| f.both_caps_rod_fraction),
];

/// A state's normal forces and cap contacts as results ([`FORCES`]), each name after `prefix` (`start_`
/// for the start of a shear job).
fn force_results(prefix: &str, f: &ContactForces) -> Vec<(String, f64)> {
    FORCES.iter().map(|&(name, _, _, value)| (format!("{prefix}{name}"), value(f))).collect()
}

fn flat(v: &[Vec3]) -> Vec<f64> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

fn real(values: Vec<f64>, shape: Vec<usize>, units: &'static str) -> Array {
    Array { values: ArrayValues::Real(values), shape, units }
}

/// A configuration as row-major arrays with their shapes and units: `positions` (in the box `[0, L)`),
/// `axes`, `diameters`, `lengths`, `box` (what a packing's `packing/` and a snapshot hold).
fn configuration_arrays(c: &Configuration) -> Vec<(&'static str, Array)> {
    let n = c.len();
    vec![
        ("positions", real(flat(&c.positions), vec![n, 3], "d")),
        ("axes", real(flat(&c.axes), vec![n, 3], "1")),
        ("diameters", real(c.shapes.iter().map(|s| s.diameter).collect(), vec![n], "d")),
        ("lengths", real(c.shapes.iter().map(|s| s.length).collect(), vec![n], "d")),
        ("box", real(vec![c.bx.lengths.x, c.bx.lengths.y, c.bx.lengths.z], vec![3], "d")),
    ]
}

/// A shear job's configuration at a sample, kept as `snapshots/<k>/` (schemas/results.md): the
/// configuration with the orientations as quaternions, the box with its strain and Lees-Edwards offset,
/// the contact network of the state's last force evaluation, and the state itself.
pub fn snapshot(state: &SystemState, requested_strain: f64) -> Snapshot {
    let c = &state.configuration;
    let mut arrays: BTreeMap<String, Array> = configuration_arrays(c).into_iter().map(|(k, a)| (k.to_string(), a)).collect();
    let n = c.len();
    let orientations = c.axes.iter().flat_map(|&a| rodpack_export::quaternion::from_z_to(a)).collect();
    arrays.insert("orientations".into(), real(orientations, vec![n, 4], "1 (w, x, y, z)"));
    let network = contact_network(state);
    let m = network.len();
    let whole = |values: Vec<i64>, shape: Vec<usize>| Array { values: ArrayValues::Whole(values), shape, units: "1" };
    let vectors = |f: fn(&ContactRecord) -> Vec3| flat(&network.iter().map(f).collect::<Vec<_>>());
    arrays.insert("contacts/pairs".into(), whole(network.iter().flat_map(|e| [e.i as i64, e.j as i64]).collect(), vec![m, 2]));
    arrays.insert("contacts/points".into(), real(vectors(|e| e.point), vec![m, 3], "d"));
    arrays.insert("contacts/normals".into(), real(vectors(|e| e.normal), vec![m, 3], "1"));
    arrays.insert("contacts/overlaps".into(), real(network.iter().map(|e| e.overlap).collect(), vec![m], "d"));
    arrays.insert("contacts/normal_forces".into(), real(vectors(|e| e.normal_force), vec![m, 3], "k_n d"));
    arrays.insert("contacts/tangential_forces".into(), real(vectors(|e| e.tangential_force), vec![m, 3], "k_n d"));
    arrays.insert("contacts/springs".into(), real(vectors(|e| e.spring), vec![m, 3], "d"));
    arrays.insert("contacts/sliding".into(), whole(network.iter().map(|e| e.sliding as i64).collect(), vec![m]));
    arrays.insert("contacts/is_end".into(), whole(network.iter().map(|e| e.is_end as i64).collect(), vec![m]));
    let attributes = BTreeMap::from([
        ("strain".to_string(), c.bx.strain),
        ("requested_strain".to_string(), requested_strain),
        ("shear_offset".to_string(), c.bx.lees_edwards_offset()),
        ("time".to_string(), state.time),
        ("step".to_string(), state.step as f64),
    ]);
    Snapshot { attributes, arrays, state: crate::kept::encode(state, &()) }
}

/// A ramp: its headline results (the paper's observables, `NaN` where not measured, with the window of
/// the small-strain fits), the last sample's state, and the analysis warnings among the job's warnings.
pub fn ramp(r: &RampResult) -> JobRecord {
    start_up(&r.curve, &r.start_forces, &r.samples, &r.cost, &r.indicators, BTreeMap::new())
}

/// A start-up curve's record: the curve's headline results (a ramp's and a quasistatic run's alike), the
/// last sample's stress, contact number and pressure, the start's normal forces (`start_*`), and `extra`.
fn start_up(
    curve: &Curve,
    start_forces: &ContactForces,
    samples: &[Sample],
    cost: &Cost,
    indicators: &ErrorIndicators,
    extra: BTreeMap<String, f64>,
) -> JobRecord {
    let last = samples.last().cloned().unwrap_or_default();
    let mut results: BTreeMap<String, f64> = curve.headline().into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    results.insert("final_shear_stress".into(), last.shear_stress);
    results.insert("final_contact_number".into(), last.contact_number);
    results.insert("final_pressure".into(), last.pressure);
    results.extend(force_results(crate::units::START, start_forces));
    results.extend(extra);
    let mut rec = done(results, series(samples), cost, indicators);
    rec.warnings.extend(curve.analysis_warnings.iter().cloned());
    rec
}

/// An oscillation: the samples' series, one entry per cycle, and the last cycle's moduli.
pub fn oscillation(r: &OscillateResult) -> JobRecord {
    let mut results = BTreeMap::new();
    if let Some(c) = r.cycles.last() {
        results.insert("storage_modulus".into(), c.storage_modulus);
        results.insert("loss_modulus".into(), c.loss_modulus);
    }
    // the omega the run used (given, or its default from the strain rate): what readers time cycles by
    results.insert("omega".into(), r.omega);
    let mut series = series(&r.samples);
    series.extend(cycle_series(&r.cycles, "viscous plus Coulomb dissipation the engine accumulated over each cycle"));
    done(results, series, &r.cost, &r.indicators)
}

/// The `cycle_*` series of an oscillation's or a quasistatic run's cycles; `dissipated` says what the
/// engine booked as dissipation there.
fn cycle_series(cycles: &[CycleResult], dissipated: &'static str) -> BTreeMap<String, Series> {
    let mut series = BTreeMap::new();
    let cycle = |f: &dyn Fn(&CycleResult) -> f64, units: &'static str, description: &'static str| Series {
        values: cycles.iter().map(f).collect(),
        units,
        description,
    };
    series.insert(
        "cycle_storage_modulus".into(),
        cycle(&|c| c.storage_modulus, "k_n/d", "G' of each cycle: the stress in phase with the strain over the amplitude"),
    );
    series.insert(
        "cycle_loss_modulus".into(),
        cycle(&|c| c.loss_modulus, "k_n/d", "G'' of each cycle: the stress in phase with the strain rate over the amplitude"),
    );
    series.insert("cycle_loop_work".into(), cycle(&|c| c.loop_work, "k_n d^2", "V oint sigma dgamma over each cycle, from the samples"));
    series.insert("cycle_dissipated".into(), cycle(&|c| c.dissipated, "k_n d^2", dissipated));
    series
}

/// A quasistatic run: a start-up's record, `all_converged`, and with cycles the `cycle_*` series and the
/// last cycle's moduli (as an oscillation's; `storage_modulus` the secant between the reversals).
pub fn quasistatic(r: &QuasistaticResult) -> JobRecord {
    let mut extra = BTreeMap::from([("all_converged".to_string(), flag(r.all_converged))]);
    if let Some(c) = r.cycles.last() {
        extra.insert("storage_modulus".into(), c.storage_modulus);
        extra.insert("loss_modulus".into(), c.loss_modulus);
    }
    let mut rec = start_up(&r.curve, &r.start_forces, &r.samples, &r.cost, &r.indicators, extra);
    if !r.cycles.is_empty() {
        rec.series.extend(cycle_series(
            &r.cycles,
            "Coulomb losses the engine booked over each cycle (FIRE's damping removed the rest of the work)",
        ));
    }
    rec
}

/// A sampled run stopped between samples: its series and snapshots so far and what it needs to continue
/// exactly.
pub fn checkpoint<R: Kept>(state: &SystemState, run: &R, samples: &[Sample], snapshots: &[Snapshot]) -> JobRecord {
    JobRecord {
        status: Some(Status::Running),
        series: series(samples),
        checkpoint: Some(crate::kept::encode(state, run)),
        snapshots: snapshots.to_vec(),
        ..Default::default()
    }
}

/// The snapshots a checkpointed job keeps, made again from their states (so a resumed job writes them
/// exactly as the run before it did).
pub fn kept_snapshots(store: &Store, id: &str) -> Result<Vec<Snapshot>, JobError> {
    let kept = store.read_snapshots(id)?;
    kept.into_iter()
        .map(|k| {
            let state = crate::kept::state_of(&k.state).map_err(|e| JobError::Kept { what: format!("job {id}: snapshot"), error: e })?;
            Ok(snapshot(&state, k.requested_strain))
        })
        .collect()
}

/// The engine state and the run a checkpoint holds.
pub fn resume<R: Kept>(bytes: &[u8]) -> Result<(SystemState, R), JobError> {
    crate::kept::decode(bytes).map_err(|error| match error {
        KeptError::OtherFormat { .. } => JobError::OtherBuild { error },
        KeptError::Damaged { .. } => JobError::Kept { what: "its checkpoint".into(), error },
    })
}

/// The state packing `id` left, to start a shear job from.
pub fn packing_state(store: &Store, id: &str) -> Result<SystemState, JobError> {
    let (status, bytes) = store.read(id)?;
    if status != Status::Done {
        return Err(JobError::PackingNotDone { id: id.to_string(), status });
    }
    let what = format!("packing {id}");
    let bytes = bytes.ok_or_else(|| JobError::Kept {
        what: what.clone(),
        error: KeptError::Damaged { what: "state".into(), reason: "the file holds none".into() },
    })?;
    crate::kept::decode::<()>(&bytes).map(|s| s.0).map_err(|error| JobError::Kept { what, error })
}
