//! Physics of small random packings: Newton's third law, energy conservation and balance, the virial
//! stress, FIRE, and the numerical guarantees (threads, neighbour rebuilds, checkpoints).
//!
//! The physics is written once and run on every backend (as OpenMM does): each test that is a function of
//! a [`Factory`] is instantiated by `physics_suite!` for the CPU reference and for the GPU backend. Where no
//! adapter with SHADER_F64 exists the GPU instances are reported as ignored, with the reason;
//! `RODPACK_REQUIRE_GPU=1` (set by `scripts/test`, which installs Mesa lavapipe) makes that a failure (the
//! harness: `common/harness.rs`). Tests of one backend's own machinery (threads, allocation) are plain tests.

mod common;
use common::*;
use rodpack_engine::fire::{FireControl, FireKeeping, FireRun, FireStopped, StallWatch};
use rodpack_engine::prelude::*;

/// A dense random packing, not relaxed: many overlaps of every kind.
fn dense_random(n: usize, alpha: Real, phi: Real, seed: u64, law: ContactParameters) -> CpuBackend {
    let c = random_configuration(n, alpha, phi, seed, SKIN).unwrap();
    CpuBackend::new(c, law, CpuOptions::default()).unwrap()
}

fn newtons_third_law_holds_in_a_dense_random_packing(make: Factory) {
    let law = ContactParameters::standard(0.5);
    let s = with_random_velocities(dense_random(300, 2.0, 0.45, 11, law).export_state(), 1e-2, 3);
    let mut b = make(&s, false);
    b.set_drive(Drive::Steady { rate: 1e-2 });
    b.advance(20).unwrap();
    let f = b.forces();
    let total = f.forces.iter().fold(Vec3::ZERO, |a, &x| a + x);
    let scale: Real = f.forces.iter().map(|x| x.norm()).sum();
    assert!(b.observe().contacts > 300);
    assert!(total.norm() < 1e-13 * scale, "total force {total:?} of {scale}");
    // every pair's two sides are exact negatives: gathering +F for i and -F for j from the contact list
    // reproduces the per-particle forces bit for bit
    let st = b.export_state();
    let mut rebuilt = vec![Vec3::ZERO; 300];
    let mut minus = vec![Vec3::ZERO; 300];
    for c in st.contacts.iter().filter(|c| c.in_contact) {
        rebuilt[c.i as usize] += c.force;
        minus[c.j as usize] -= c.force;
    }
    for k in 0..300 {
        let sum = rebuilt[k] + minus[k];
        assert!((sum - f.forces[k]).max_abs() <= 1e-15 * scale, "particle {k}");
    }
}

fn relabelling_the_particles_changes_no_force() {
    let law = ContactParameters::standard(0.5);
    let c = random_configuration(200, 3.0, 0.35, 5, SKIN).unwrap();
    let mut rev = c.clone();
    rev.shapes.reverse();
    rev.positions.reverse();
    rev.axes.reverse();
    let a = CpuBackend::new(c, law, CpuOptions::default()).unwrap().forces();
    let b = CpuBackend::new(rev, law, CpuOptions::default()).unwrap().forces();
    let worst = (0..200)
        .map(|k| (a.forces[k] - b.forces[199 - k]).max_abs().max((a.torques[k] - b.torques[199 - k]).max_abs()))
        .fold(0.0, Real::max);
    let scale = a.forces.iter().map(|f| f.max_abs()).fold(0.0, Real::max);
    assert!(worst < 1e-12 * scale, "relabelling changed a force by {worst:e} of {scale:e}");
}

/// Short rods: every kind of contact (side, end, nearly parallel) occurs in a small box.
const ALPHA_DYN: Real = 1.0;

/// Largest deviation of the total energy over a fixed time, frictionless and undamped.
fn energy_drift(make: Factory, s: &SystemState, dt: Real, time: Real) -> Real {
    let mut b2 = make(s, false);
    b2.set_time_step(dt).unwrap();
    let total = |o: &Observables| o.energies.potential() + o.energies.kinetic();
    let e0 = total(&b2.observe());
    let steps = (time / dt).round() as u64;
    let chunk = (steps / 50).max(1);
    let mut worst: Real = 0.0;
    let mut done = 0;
    while done < steps {
        b2.advance(chunk).unwrap();
        done += chunk;
        worst = worst.max((total(&b2.observe()) - e0).abs());
    }
    worst / e0
}

fn frictionless_undamped_dynamics_conserves_energy_with_error_falling_as_dt_squared(make: Factory) {
    // relaxed far enough that every rod is held by its contacts (full convergence is not needed here)
    let (packed, fire) = relaxed_packing(150, ALPHA_DYN, 0.78, 2, 1e-6);
    assert!(fire.energy > 0.0 && fire.max_force < 1e-2, "{fire:?}");
    let s = with_random_velocities(packed.export_state(), 2e-3, 9);
    let dt = packed.time_step();
    let e1 = energy_drift(make, &s, dt, 40.0);
    let e2 = energy_drift(make, &s, dt / 2.0, 40.0);
    let e4 = energy_drift(make, &s, dt / 4.0, 40.0);
    assert!(e1 < 1e-3, "relative energy error {e1} at the default step");
    let (r1, r2) = (e1 / e2, e2 / e4);
    eprintln!("relative energy error at dt, dt/2, dt/4: {e1:.3e} {e2:.3e} {e4:.3e} (ratios {r1:.2} {r2:.2})");
    assert!((3.0..5.5).contains(&r1) && (3.0..5.5).contains(&r2), "errors {e1:e} {e2:e} {e4:e}: ratios {r1} {r2}");
}

/// Relative energy-balance residual of a frictional, damped shear run at step `dt`.
fn balance(
    make: Factory,
    prepared: &CpuBackend,
    law: ContactParameters,
    dt: Option<Real>,
    rate: Real,
    strain: Real,
) -> (Real, Observables) {
    let mut b = make(&prepared.export_state(), false);
    b.set_law(law).unwrap();
    if let Some(dt) = dt {
        b.set_time_step(dt).unwrap();
    }
    b.mark_reference();
    b.set_drive(Drive::Steady { rate });
    let steps = (strain / rate / b.time_step()).round() as u64;
    b.advance(steps).unwrap();
    let o = b.observe();
    (o.energies.relative_balance_residual().abs(), o)
}

fn friction_and_damping_under_shear_close_the_energy_budget(make: Factory) {
    let (prepared, _) = relaxed_packing(150, ALPHA_DYN, 0.78, 4, 1e-6);
    let law = ContactParameters::standard(0.3);
    let mut probe = CpuBackend::new(prepared.export_state().configuration.clone(), law, CpuOptions::default()).unwrap();
    probe.set_law(law).unwrap();
    let dt0 = probe.time_step();
    let (r1, o1) = balance(make, &prepared, law, None, 1e-3, 0.05);
    let (r2, o2) = balance(make, &prepared, law, Some(dt0 / 2.0), 1e-3, 0.05);
    eprintln!("energy-balance residual / work: {r1:.3e} at dt = {dt0:.4}, {r2:.3e} at dt/2; {:?}", o1.energies);
    // the run must exercise every term of the budget
    assert!(o1.energies.work > 0.0 && o1.energies.viscous_dissipation > 0.0 && o1.energies.coulomb_dissipation > 0.0, "{:?}", o1.energies);
    assert!(o1.sliding_contacts > 0 || o1.energies.coulomb_dissipation > 0.0);
    assert!(r1 < 1e-3, "residual {r1} of the work at the default step");
    assert!(r2 <= 0.55 * r1, "halving the step: residual {r1:e} -> {r2:e}");
    assert!((o1.energies.work / o2.energies.work - 1.0).abs() < 1e-2);
}

fn virial_shear_stress_is_the_strain_derivative_of_the_elastic_energy() {
    let law = ContactParameters::elastic();
    let b = dense_random(300, 2.0, 0.40, 8, law);
    let o = b.observe();
    let h = 1e-6;
    let energy_at = |g: Real| {
        let mut c = CpuBackend::new(b.export_state().configuration.clone(), law, CpuOptions::default()).unwrap();
        c.apply_affine_strain(g);
        c.observe().energies.normal
    };
    let du = (energy_at(h) - energy_at(-h)) / (2.0 * h);
    let v = b.export_state().configuration.bx.volume();
    let sigma_fd = du / v;
    assert!(o.shear_stress.abs() > 1e-6);
    assert!((o.shear_stress - sigma_fd).abs() < 1e-6 * o.shear_stress.abs(), "virial {} vs dU/dgamma/V {sigma_fd}", o.shear_stress);
    // the same with a strain that has already wrapped the offset
    let mut wrapped = CpuBackend::new(b.export_state().configuration.clone(), law, CpuOptions::default()).unwrap();
    wrapped.apply_affine_strain(2.0);
    let ow = wrapped.observe();
    let e = |g: Real| {
        let mut c = CpuBackend::new(wrapped.export_state().configuration.clone(), law, CpuOptions::default()).unwrap();
        c.apply_affine_strain(g);
        c.observe().energies.normal
    };
    let fd = (e(h) - e(-h)) / (2.0 * h) / v;
    assert!((ow.shear_stress - fd).abs() < 1e-6 * ow.shear_stress.abs().max(1e-9));
}

fn sheared_run(make: Factory, rebuild_every_step: bool, law: ContactParameters, steps: u64) -> Box<dyn Backend> {
    let c = random_configuration(250, 2.0, 0.45, 21, SKIN).unwrap();
    let mut b = make(&at_rest(c, ContactParameters::elastic()), rebuild_every_step);
    b.minimise(&FireOptions { force_tolerance: 1e-6, ..Default::default() }).unwrap();
    b.set_law(law).unwrap();
    b.set_drive(Drive::Steady { rate: 5e-3 });
    let s = with_random_velocities(b.export_state(), 1e-3, 1);
    b.import_state(&s).unwrap();
    b.advance(steps).unwrap();
    b
}

fn history_survives_neighbour_rebuilds_exactly(make: Factory) {
    let law = ContactParameters::standard(0.2);
    let rare = sheared_run(make, false, law, 400);
    let every = sheared_run(make, true, law, 400);
    assert!(every.counters().neighbour_builds > 400);
    assert!(rare.counters().neighbour_builds < every.counters().neighbour_builds / 4);
    assert!(rare.observe().sliding_contacts > 0, "the run should have sliding contacts");
    assert!(same_bits(&rare.forces(), &every.forces()), "forces differ between rebuild schedules");
    assert!(same_bits(&rare.observe(), &every.observe()));
}

fn one_and_two_threads_give_bit_identical_results() {
    let law = ContactParameters::standard(0.2);
    let threads = |n: usize| -> Factory {
        if n == 1 {
            |s, _| Box::new(CpuBackend::from_state(s, CpuOptions { threads: 1, ..Default::default() }).unwrap())
        } else {
            |s, _| Box::new(CpuBackend::from_state(s, CpuOptions { threads: 2, ..Default::default() }).unwrap())
        }
    };
    let one = sheared_run(threads(1), false, law, 300);
    let two = sheared_run(threads(2), false, law, 300);
    assert_eq!((one.info().threads, two.info().threads), (1, 2));
    assert!(same_bits(&one.export_state(), &two.export_state()));
    assert!(same_bits(&one.observe(), &two.observe()));
}

fn a_run_continued_from_its_exported_state_is_bit_identical(make: Factory) {
    let law = ContactParameters::standard(0.2);
    let mut whole = sheared_run(make, false, law, 100);
    whole.mark_reference();
    let mut first = make(&whole.export_state(), false);
    whole.advance(300).unwrap();
    first.advance(150).unwrap();
    let checkpoint = first.export_state();
    let mut resumed = make(&checkpoint, false);
    let (ro, fo) = (format!("{:?}", resumed.observe()), format!("{:?}", first.observe()));
    if ro != fo {
        for (a, b) in ro.split(", ").zip(fo.split(", ")) {
            if a != b {
                eprintln!("resumed {a} vs {b}");
            }
        }
    }
    assert!(same_bits(&resumed.observe(), &first.observe()));
    resumed.advance(150).unwrap();
    assert!(same_bits(&whole.export_state(), &resumed.export_state()));
    assert!(same_bits(&whole.observe(), &resumed.observe()));
}

fn a_friction_so_large_that_nothing_slides_equals_infinite_friction(make: Factory) {
    let finite = sheared_run(make, false, ContactParameters::standard(1e9), 200);
    let infinite = sheared_run(make, false, ContactParameters::standard(Real::INFINITY), 200);
    assert_eq!(finite.observe().sliding_contacts, 0);
    let (a, b) = (finite.forces(), infinite.forces());
    if finite.info().name == "cpu" {
        assert!(same_bits(&a, &b));
    } else {
        // the two laws are two compiled kernels, and a driver may fuse multiply-adds differently in each
        let scale = a.forces.iter().map(|f| f.max_abs()).fold(0.0, Real::max);
        let worst = a.forces.iter().zip(&b.forces).map(|(x, y)| (*x - *y).max_abs()).fold(0.0, Real::max);
        assert!(worst <= 1e-12 * scale, "{worst:e} of {scale:e}");
    }
}

fn a_frictionless_scene_allocates_no_contact_history() {
    let mut b = dense_random(200, 2.0, 0.4, 1, ContactParameters::elastic());
    assert!(b.history().springs.is_empty() && b.history().reference_overlap.is_empty());
    b.set_law(ContactParameters::standard(0.0)).unwrap();
    assert!(b.history().springs.is_empty(), "mu = 0 has no spring");
    b.set_law(ContactParameters::standard(0.5)).unwrap();
    assert_eq!(b.history().springs.len(), b.neighbour_list().slots());
    b.set_law(ContactParameters::elastic()).unwrap();
    assert!(b.history().springs.is_empty());
    b.minimise(&FireOptions { max_iterations: 50, ..Default::default() }).unwrap();
    assert!(b.history().springs.is_empty(), "FIRE allocates no history");
}

fn assert_mostly_downhill(r: &FireReport) {
    let trace = &r.energy_trace;
    assert!(trace.first().unwrap().1 > 1e2 * trace.last().unwrap().1, "{trace:?}");
    let rises = trace.windows(2).filter(|w| w[1].1 > w[0].1 * (1.0 + 1e-9)).count();
    assert!(rises * 10 < trace.len(), "energy rose in {rises} of {} trace intervals", trace.len());
}

fn fire_converges_for_overlapping_spheres_above_jamming(make: Factory) {
    // alpha = 0: the spherocylinder degenerates to a sphere, no near-parallel contacts
    let (above, r) = relaxed_on(make, 150, 0.0, 0.70, 3, 1e-10);
    assert!(r.converged, "{r:?}");
    assert!(r.max_force < 1e-10 && r.energy > 1e-4, "phi 0.70 spheres are jammed: {r:?}");
    assert_mostly_downhill(&r);
    let o = above.observe();
    assert!(o.contact_number > 5.0 && o.pressure > 0.0);
}

fn fire_converges_for_overlapping_rods_above_jamming(make: Factory) {
    for (alpha, phi, n) in [(2.0, 0.70, 200), (1.0, 0.74, 150)] {
        let (packed, r) = relaxed_on(make, n, alpha, phi, 3, 1e-10);
        assert!(r.converged, "alpha {alpha} phi {phi}: {r:?}");
        assert!(r.max_force < 1e-10 && r.max_torque_over_half_length < 1e-10);
        assert!(r.energy > 1e-3, "alpha {alpha} phi {phi} is jammed: {r:?}");
        assert_mostly_downhill(&r);
        let o = packed.observe();
        assert!(o.contact_number > 8.0 && o.pressure > 0.0, "z {} p {}", o.contact_number, o.pressure);
    }
}

fn fire_empties_the_energy_of_rods_below_jamming(make: Factory) {
    for (alpha, phi) in [(2.0, 0.30), (2.0, 0.60)] {
        let (_, r) = relaxed_on(make, 200, alpha, phi, 3, 1e-10);
        assert!(r.converged && r.energy / 200.0 < 1e-20, "alpha {alpha} phi {phi}: {r:?}");
    }
}

/// A minimisation asked for a residual below round-off cannot get there: once neither its energy nor its
/// residual improves for `stall_iterations` it stops as stalled, with the diagnosis, long before
/// `max_iterations` (issue 22: a cycle ran to the iteration limit).
fn fire_that_cannot_improve_stops_as_stalled_with_the_diagnosis(make: Factory) {
    let c = random_configuration(150, 1.0, 0.74, 3, SKIN).unwrap();
    let mut b = make(&at_rest(c, ContactParameters::elastic()), false);
    let o = FireOptions { force_tolerance: 1e-300, max_iterations: 1_000_000, stall_iterations: 2000, ..Default::default() };
    let r = b.minimise(&o).unwrap();
    let Some(FireStopped::Stalled(stall)) = r.stop else { panic!("not stalled: {r:?}") };
    assert!(!r.converged && !r.interrupted(), "{r:?}");
    assert!(r.iterations < o.max_iterations / 10, "{} iterations", r.iterations);
    // the stall as found: its window, where, and the state then (the report's)
    assert_eq!((stall.window, stall.iteration, stall.uphill_steps), (2000, r.iterations, r.uphill_steps), "{stall:?}");
    assert_eq!((stall.energy, stall.residual), (r.energy, r.max_force.max(r.max_torque_over_half_length)), "{stall:?}");
    assert!(stall.best_residual.is_finite() && stall.best_energy.is_finite(), "{stall:?}");
    // it stalled at the round-off floor of a jammed packing, not on the way there
    assert!(r.energy > 1e-3 && r.max_force.max(r.max_torque_over_half_length) < 1e-9, "{r:?}");
}

/// A minimisation whose caller has asked it to stop ends at once, reporting it was interrupted.
fn an_interrupted_minimisation_stops_at_once_and_says_so(make: Factory) {
    let c = random_configuration(150, 1.0, 0.74, 3, SKIN).unwrap();
    let mut b = make(&at_rest(c, ContactParameters::elastic()), false);
    let stop = std::sync::atomic::AtomicBool::new(true);
    let r =
        b.minimise_with(&FireOptions { force_tolerance: 1e-10, ..Default::default() }, FireHooks::new(&mut |_| {}, Some(&stop))).unwrap();
    assert!(!r.converged && r.stalled().is_none(), "{r:?}");
    assert_eq!(r.stop, Some(FireStopped::Interrupted));
    // the host stops at the next iteration; a device after its first submit
    assert!(r.iterations <= 200, "{} iterations", r.iterations);
    assert!(b.observe().energies.kinetic() == 0.0, "ends at rest");
}

/// Keeps what a minimisation's [`FireKeeping`] is given: the first time it is due, and where it is
/// interrupted (the keeper sets the interrupt on its first keep).
struct Keeper<'a> {
    due_at_call: usize,
    calls: usize,
    kept: Vec<(SystemState, FireRun)>,
    interrupt: &'a std::sync::atomic::AtomicBool,
}

impl FireKeeping for Keeper<'_> {
    fn due(&mut self) -> bool {
        self.calls += 1;
        self.calls == self.due_at_call
    }
    fn keep(&mut self, state: SystemState, run: FireRun) {
        self.kept.push((state, run));
        self.interrupt.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

/// A minimisation kept mid-way, and kept again where it is then interrupted, goes on from either (in a new
/// backend that imports the kept state) to the same bits as one never stopped: the packing, every entry of
/// its report and trace. A backend that does not resume minimisations never keeps one, and refuses to go on
/// with one.
fn a_kept_minimisation_goes_on_to_the_bits_of_one_never_stopped(make: Factory) {
    let c = random_configuration(150, 2.0, 0.62, 5, SKIN).unwrap();
    let start = at_rest(c, ContactParameters::elastic());
    let o = FireOptions { force_tolerance: 1e-10, progress_every: 100, trace_every: 50, ..Default::default() };
    let mut whole = make(&start, false);
    let whole_report = whole.minimise(&o).unwrap();
    assert!(whole_report.converged && whole_report.iterations > 400, "{} iterations", whole_report.iterations);
    let stop = std::sync::atomic::AtomicBool::new(false);
    let mut keeper = Keeper { due_at_call: 2, calls: 0, kept: vec![], interrupt: &stop };
    let mut b = make(&start, false);
    let stopped = b.minimise_with(&o, FireHooks::new(&mut |_| {}, Some(&stop)).keeping(Some(&mut keeper))).unwrap();
    if !b.resumes_minimisations() {
        assert!(keeper.kept.is_empty() && stopped.converged, "kept by a backend that does not resume: {stopped:?}");
        let run = FireRun { control: FireControl::new(&o, 1.0), stall: StallWatch::new(&o), report: FireReport::default() };
        let refused = b.minimise_with(&o, FireHooks::new(&mut |_| {}, None).resuming(Some(run)));
        assert!(matches!(refused, Err(EngineError::NotOnThisBackend(_))), "{refused:?}");
        return;
    }
    assert!(stopped.interrupted(), "{stopped:?}");
    let at: Vec<u64> = keeper.kept.iter().map(|(_, run)| run.report.iterations).collect();
    assert_eq!(at, [200, 201], "kept when due (the second report), then where interrupted");
    assert!(keeper.kept[0].0.velocities.iter().any(|v| v.norm() > 0.0), "kept in motion");
    let whole_state = whole.export_state();
    // the pairs listed apart depend on when the list was built; those in contact do not (in words: their
    // reference overlap is NaN, and Debug writes every number so that it reads back to its bits)
    let touching = |s: &SystemState| format!("{:?}", s.contacts.iter().filter(|c| c.in_contact).collect::<Vec<_>>());
    for (state, run) in keeper.kept {
        let mut resumed = make(&state, false);
        let report = resumed.minimise_with(&o, FireHooks::new(&mut |_| {}, None).resuming(Some(run))).unwrap();
        assert_eq!(report, whole_report, "the report of the resumed minimisation");
        let end = resumed.export_state();
        assert_eq!(end.configuration, whole_state.configuration, "the packing");
        assert_eq!(end.skin, whole_state.skin, "the backend's own skin, not FIRE's");
        assert_eq!(touching(&end), touching(&whole_state), "the contacts");
    }
}

fn a_time_step_above_the_stability_limit_is_refused_with_the_limit() {
    let mut b = dense_random(200, 2.0, 0.4, 1, ContactParameters::standard(0.5));
    let limit = b.stability_limit();
    let err = b.set_time_step(1.01 * limit).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains(&format!("{limit:.6}")), "{msg}");
    assert!(b.set_time_step(0.9 * limit).is_ok());
    // switching to a stiffer law with the step fixed is refused too (the network limit of this packing is set
    // by its dashpots, docs/model-notes.md: the stiffness has to grow well past them to move it)
    let stiff = ContactParameters { k_n: 100.0, ..ContactParameters::standard(0.5) };
    assert!(matches!(b.set_law(stiff), Err(EngineError::TimeStepAboveLimit { .. })));
    b.use_default_time_step();
    // undamped, the limit is 2/omega: the default leaves well over 30 steps per stiffest period
    let mut elastic = dense_random(200, 2.0, 0.4, 1, ContactParameters::elastic());
    elastic.use_default_time_step();
    let steps_per_period = std::f64::consts::PI * elastic.stability_limit() / elastic.time_step();
    assert!(steps_per_period > 35.0, "{steps_per_period} steps per period");
    // the default is a sixteenth of the two-body limit, and below the network limit of the packing
    let shapes = b.export_state().configuration.shapes;
    let two_body = rodpack_engine::time_step::stability_limit(&b.law(), &shapes);
    assert!(b.time_step() < two_body / 10.0 && b.time_step() < limit, "default {} two-body {two_body} network {limit}", b.time_step());
    assert!(limit <= two_body);
}

fn a_box_smaller_than_three_rod_lengths_is_refused_with_the_rods_needed() {
    let shape = Shape::with_aspect_ratio(1.0, 10.0);
    let c = Configuration {
        bx: LeesEdwardsBox::cubic(25.0),
        shapes: vec![shape; 100],
        positions: vec![Vec3::new(1.0, 1.0, 1.0); 100],
        axes: vec![Vec3::X; 100],
    };
    let err = CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default()).err().expect("refused");
    let msg = err.to_string();
    // (30 / 25)^3 * 100 = 172.8
    assert!(msg.contains("three rod lengths") && msg.contains("173 particles"), "{msg}");
}

fn the_minimisation_does_not_depend_on_the_neighbour_skin(make: Factory) {
    let c = random_configuration(150, 2.0, 0.7, 4, SKIN).unwrap();
    let run = |skin: Real| {
        let mut b = make(&at_rest(c.clone(), ContactParameters::elastic()), false);
        let r = b.minimise(&FireOptions { force_tolerance: 1e-8, skin: Some(skin), ..Default::default() }).unwrap();
        (r, b.export_state(), b.counters().neighbour_builds)
    };
    let (r1, s1, builds_small) = run(SKIN);
    let (r2, s2, builds_large) = run(2.0);
    assert!(r1.converged && same_bits(&r1, &r2) && same_bits(&s1, &s2));
    assert!(builds_large * 2 < builds_small, "{builds_large} vs {builds_small} builds");
}

fn main() {
    let mut cases = physics_suite!(
        newtons_third_law_holds_in_a_dense_random_packing,
        frictionless_undamped_dynamics_conserves_energy_with_error_falling_as_dt_squared,
        friction_and_damping_under_shear_close_the_energy_budget,
        history_survives_neighbour_rebuilds_exactly,
        a_run_continued_from_its_exported_state_is_bit_identical,
        a_friction_so_large_that_nothing_slides_equals_infinite_friction,
        fire_converges_for_overlapping_spheres_above_jamming,
        fire_converges_for_overlapping_rods_above_jamming,
        fire_empties_the_energy_of_rods_below_jamming,
        the_minimisation_does_not_depend_on_the_neighbour_skin,
        fire_that_cannot_improve_stops_as_stalled_with_the_diagnosis,
        an_interrupted_minimisation_stops_at_once_and_says_so,
        a_kept_minimisation_goes_on_to_the_bits_of_one_never_stopped,
    );
    cases.extend(cases!(test: relabelling_the_particles_changes_no_force, virial_shear_stress_is_the_strain_derivative_of_the_elastic_energy, one_and_two_threads_give_bit_identical_results, a_frictionless_scene_allocates_no_contact_history, a_time_step_above_the_stability_limit_is_refused_with_the_limit, a_box_smaller_than_three_rod_lengths_is_refused_with_the_rods_needed));
    harness::run(cases);
}
