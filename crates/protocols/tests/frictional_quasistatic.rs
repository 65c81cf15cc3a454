//! The frictional `quasistatic` (issue 23): the zero-rate limit of the ramp, its tangential springs carried
//! through every affine strain step and relaxation. On packings of 150 rods of aspect ratio 1 (those of
//! `protocols.rs`): at `mu = 0` it is the frictionless reference to the bit; with friction that nothing
//! overcomes it is infinite friction, stiffer than the frictionless line, and within a few per cent of the
//! slowest MD ramp; the work of the imposed strain is the stored energy, the Coulomb losses and what the
//! relaxation removed (never negative).

use rodpack_engine::prelude::*;
use rodpack_protocols::prepare::{prepare, PrepareSpec};
use rodpack_protocols::quasistatic::{quasistatic, LogSteps, QuasistaticResult, QuasistaticSpec};
use rodpack_protocols::ramp::{RampRun, RampSpec};
use rodpack_protocols::sampling::StrainSampling;

/// A jammed packing of 150 rods of aspect ratio 1 at `phi`.
fn packing(phi: Real, seed: u64) -> SystemState {
    let spec = PrepareSpec::new(150, 1.0, phi, seed);
    let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
    let r = prepare(&mut b, &FireOptions { force_tolerance: 1e-10, ..Default::default() }).unwrap();
    assert!(r.fire.converged && r.jammed, "{:?}", r.fire);
    b.export_state()
}

fn run(state: &SystemState, law: Option<ContactParameters>, strain_step: Real, final_strain: Real) -> QuasistaticResult {
    let mut b = CpuBackend::from_state(state, CpuOptions::default()).unwrap();
    let fire = FireOptions { force_tolerance: 1e-10, ..Default::default() };
    let spec =
        QuasistaticSpec { modulus_window: Some((strain_step, final_strain)), law, ..QuasistaticSpec::new(strain_step, final_strain, fire) };
    quasistatic(&mut b, spec, &mut |_| {}).unwrap()
}

fn same_bits<T: std::fmt::Debug>(a: &T, b: &T) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

#[test]
fn at_mu_zero_it_is_the_frictionless_reference_to_the_bit() {
    let state = packing(0.76, 11);
    let reference = run(&state, None, 1e-4, 5e-4);
    let mu_zero = run(&state, Some(ContactParameters::standard(0.0)), 1e-4, 5e-4);
    assert!(reference.all_converged);
    assert!(
        same_bits(&reference.curve.stress_change, &mu_zero.curve.stress_change),
        "{:?} vs {:?}",
        reference.curve.stress_change,
        mu_zero.curve.stress_change
    );
    assert!(same_bits(&reference.curve.modulus, &mu_zero.curve.modulus));
}

#[test]
fn friction_nothing_overcomes_is_infinite_friction_stiffer_than_none_and_the_slowest_ramps_limit() {
    let state = packing(0.76, 5);
    let (step, last) = (1e-5, 1e-4);
    let free = run(&state, None, step, last);
    let inf = run(&state, Some(ContactParameters::standard(Real::INFINITY)), step, last);
    let huge = run(&state, Some(ContactParameters::standard(1e12)), step, last);
    assert!(inf.all_converged && huge.all_converged && free.all_converged);
    assert!(inf.samples.iter().all(|o| o.sliding_contacts == 0) && huge.samples.iter().all(|o| o.sliding_contacts == 0));
    assert!(same_bits(&inf.curve.stress_change, &huge.curve.stress_change), "a cap never reached changes nothing");
    let (g_inf, g_0) = (inf.curve.modulus.unwrap().modulus, free.curve.modulus.unwrap().modulus);
    // the springs are loaded: the tangential stress carries part of the load
    let tangential = inf.samples.last().unwrap().shear_stress_tangential - inf.initial.shear_stress_tangential;
    assert!(tangential.abs() > 0.01 * inf.curve.stress_change.last().unwrap().abs(), "tangential stress {tangential:e}");
    assert!(g_inf > 1.2 * g_0, "friction stiffens the linear response: g_inf {g_inf:e} against g_0 {g_0:e}");
    // the MD ramp at mu = inf, slow (1e-6: the window from 1e-4 is 100 time units past the start) and its
    // rate-proportional part small: the quasistatic modulus is its limit
    let mut b = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let (lo, hi) = (1e-4, 1e-3);
    let spec = RampSpec {
        sampling: StrainSampling { smallest_strain: lo, per_decade: 5, linear: 1 },
        modulus_window: Some((lo, hi)),
        ..RampSpec::new(ContactParameters::standard(Real::INFINITY), 1e-6, hi)
    };
    let ramp = RampRun::start(&mut b, spec).unwrap().run(&mut b, &mut |_| {}).unwrap();
    let g_ramp = ramp.curve.modulus.unwrap().modulus;
    let qs_far = run(&state, Some(ContactParameters::standard(Real::INFINITY)), 1e-4, hi);
    let g_qs = qs_far.curve.modulus.unwrap().modulus;
    eprintln!("g_0 {g_0:.5e}; quasistatic g_inf {g_inf:.5e} (to 1e-4), {g_qs:.5e} (to 1e-3); ramp at 1e-6: {g_ramp:.5e}");
    // (issue 23 asks 1 %; measured: 1e-5)
    assert!((g_qs / g_ramp - 1.0).abs() < 0.01, "quasistatic {g_qs:e} against the ramp at 1e-6 {g_ramp:e}");
}

#[test]
fn finite_friction_slides_and_the_work_is_stored_slipped_or_relaxed_away() {
    let state = packing(0.76, 9);
    let r = run(&state, Some(ContactParameters::standard(0.05)), 2e-4, 2e-2);
    assert!(r.all_converged);
    let sliding: Vec<usize> = r.samples.iter().map(|o| o.sliding_contacts).collect();
    assert!(sliding.iter().any(|&s| s > 0), "some contacts slide: {sliding:?}");
    let e = |o: &Observables| o.energies;
    let (first, end) = (e(&r.initial), e(r.samples.last().unwrap()));
    assert!(end.coulomb_dissipation > first.coulomb_dissipation, "slip removes energy: {end:?}");
    // every sample: W = dE_pot + D_coulomb + what the relaxation removed, which is never negative
    for o in &r.samples {
        let now = e(o);
        let work = now.work - first.work;
        let stored = now.potential() - first.potential();
        let slipped = now.coulomb_dissipation - first.coulomb_dissipation;
        let relaxed = work - stored - slipped;
        assert!(relaxed > -1e-9 * work.abs().max(1e-12), "strain {:.3e}: W {work:e} dE {stored:e} D_c {slipped:e}", o.strain);
    }
    // and the friction softens the response: the secant stress at the end is below infinite friction's
    let inf = run(&state, Some(ContactParameters::standard(Real::INFINITY)), 2e-4, 2e-2);
    assert!(r.curve.stress_change.last().unwrap() < inf.curve.stress_change.last().unwrap());
}

/// The ledger stored like a ramp's (`ErrorIndicators::energy_budget`): the work of the affine steps, the
/// stored energy, the Coulomb losses, and the residual, which at zero rate is what the relaxations removed.
/// At infinite friction below any rearrangement the path is reversible: that share of the work falls with
/// the increment (each relaxation removes a second-order energy, `N` of them a first-order one).
#[test]
fn the_ledger_is_stored_and_the_relaxations_share_of_the_work_falls_with_the_increment() {
    let state = packing(0.76, 9);
    let law = Some(ContactParameters::standard(Real::INFINITY));
    let share = |step: Real| {
        let r = run(&state, law, step, 1e-3);
        let b = r.indicators.energy_budget.expect("a quasistatic run's ledger");
        let last = r.samples.last().unwrap().energies;
        assert_eq!(b.work, last.work - r.initial.energies.work);
        // nothing slides at infinite friction; a contact that opens drops its spring's energy, booked there too
        assert!(b.coulomb_dissipation >= 0.0 && b.coulomb_dissipation < 1e-3 * b.work, "{b:?}");
        assert!(b.residual >= -1e-12 * b.work && b.work > 0.0, "{b:?}");
        b.residual / b.work
    };
    let (coarse, fine) = (share(2e-4), share(5e-5));
    eprintln!("the relaxations' share of the work: {coarse:.3e} at increments of 2e-4, {fine:.3e} at 5e-5");
    assert!(fine < 0.5 * coarse, "{fine} against {coarse}");
}

/// `log_steps` increments from `first` at `per_decade` a decade, then every `strain_step`, to `final_strain`;
/// the default window (`modulus_window: None`) unless `window` is given.
fn run_log(
    state: &SystemState,
    law: ContactParameters,
    (first, per_decade, strain_step, final_strain): (Real, u32, Real, Real),
    window: Option<(Real, Real)>,
) -> QuasistaticResult {
    let mut b = CpuBackend::from_state(state, CpuOptions::default()).unwrap();
    let fire = FireOptions { force_tolerance: 1e-10, ..Default::default() };
    let log_steps = Some(LogSteps { first_strain: first, per_decade });
    let spec =
        QuasistaticSpec { modulus_window: window, law: Some(law), log_steps, ..QuasistaticSpec::new(strain_step, final_strain, fire) };
    quasistatic(&mut b, spec, &mut |_| {}).unwrap()
}

/// The zero-rate start-up curve in one run: logarithmic increments from 1e-6 resolve the small-strain
/// modulus (infinite friction's, below the crossover) and equal ones of 1e-3 the large-strain line; the
/// ramp's analysis reads the crossover from it with the default window, which starts at the first
/// increment (no transient). The large-strain slope is the frictionless curve's over the same strains (the
/// paper's `g_0`), and the plateau is `g_inf gamma_c` up to the rounding of the bend.
#[test]
fn logarithmic_increments_resolve_the_modulus_and_the_crossover_at_zero_rate() {
    let state = packing(0.76, 5);
    let mu = 0.01;
    let path = (1e-6, 5, 1e-3, 2e-2);
    let r = run_log(&state, ContactParameters::standard(mu), path, None);
    assert!(r.all_converged);
    let c = &r.curve;
    eprintln!("mu {mu}: {:?}\n{:?}", c.headline(), c.analysis_warnings);
    // the increments: the first is first_strain, the targets reach the final strain
    assert!((c.strain[0] / 1e-6 - 1.0).abs() < 1e-9 && (c.strain.last().unwrap() / 2e-2 - 1.0).abs() < 1e-9, "{:?}", c.strain);
    assert_eq!(c.strain.len(), r.spec.increments().len());
    let w = c.modulus_window.unwrap();
    assert!(!w.given && w.transient_strain == 0.0 && w.window.0 == c.strain[0], "no transient: {w:?}");
    let g = c.modulus.unwrap().modulus;
    let inf = run_log(&state, ContactParameters::standard(Real::INFINITY), (1e-6, 5, 1e-4, 1e-4), Some(w.window));
    let g_inf = inf.curve.modulus.unwrap().modulus;
    assert!((g / g_inf - 1.0).abs() < 0.02, "below the crossover friction is infinite: {g:e} against {g_inf:e}");
    let (gamma_c, large) = (c.crossover_strain.unwrap(), c.large_strain_line.unwrap());
    // above the crossover: between the frictionless curve over the same strains and its small-strain g_0
    // (docs/model-notes.md, "The large-strain slope"; measured on this packing: 0.0356 between 0.0132 and g_0)
    let g_0 = run(&state, None, 1e-4, 1e-3).curve.modulus.unwrap().modulus;
    let free = run(&state, None, 1e-3, 2e-2);
    let mut b = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let spec = QuasistaticSpec { modulus_window: Some(large.window), ..free.spec };
    let free_far = quasistatic(&mut b, spec, &mut |_| {}).unwrap().curve.modulus.unwrap().modulus;
    eprintln!(
        "gamma_c {gamma_c:.4e}; large-strain slope {:.4e}: frictionless {free_far:.4e} over {:?}, g_0 {g_0:.4e}",
        large.modulus, large.window
    );
    assert!(
        large.modulus > 0.7 * free_far && large.modulus < 1.3 * g_0,
        "large-strain slope {:e}: frictionless {free_far:e} there, g_0 {g_0:e}",
        large.modulus
    );
    assert!(large.intercept > 0.5 * g * gamma_c && large.intercept < g * gamma_c, "{large:?} {gamma_c:e}");
    assert!(gamma_c > 0.02 * mu && gamma_c < 0.5 * mu, "{gamma_c:e}");
}

#[test]
fn the_increments_are_the_strain_steps_or_the_ramps_log_and_linear_schedule() {
    let fire = FireOptions::default();
    let equal = QuasistaticSpec::new(1e-4, 5e-4, fire);
    assert_eq!(equal.increments(), vec![1e-4; 5], "each exactly strain_step, as before log steps existed");
    let log = QuasistaticSpec { log_steps: Some(LogSteps { first_strain: 1e-6, per_decade: 2 }), ..equal };
    let steps = log.increments();
    let mut total = 0.0;
    let targets: Vec<Real> = steps
        .iter()
        .map(|d| {
            total += d;
            total
        })
        .collect();
    // the union of 1e-6, 3.16e-6, ..., 3.16e-4 and 1e-4 (once), 2e-4, ..., 5e-4, ascending
    assert_eq!(steps.len(), 10, "{targets:?}");
    assert!(steps.iter().all(|d| *d > 0.0));
    assert!((targets[1] / 10f64.sqrt() / 1e-6 - 1.0).abs() < 1e-12 && (targets[7] / 10f64.powf(-3.5) - 1.0).abs() < 1e-12, "{targets:?}");
    assert!((targets[9] / 5e-4 - 1.0).abs() < 1e-12, "{targets:?}");
}

/// Quasistatic strain cycles: the legs after the start-up take the start-up's schedule from each reversal;
/// with friction nothing overcomes the loop is closed (elastic: no loss, the secant is `g_inf`), and with
/// friction the strain overcomes it opens: its work is positive, below the work the engine booked over the
/// loop, which is the Coulomb losses plus what the relaxations removed (never negative).
#[test]
fn strain_cycles_are_elastic_at_infinite_friction_and_open_a_loop_where_contacts_slide() {
    let state = packing(0.76, 5);
    let amplitude = 1e-3;
    let cycle = |mu: Real| {
        let mut b = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
        let fire = FireOptions { force_tolerance: 1e-10, ..Default::default() };
        let spec = QuasistaticSpec {
            strain_step: 1e-4,
            final_strain: amplitude,
            fire,
            modulus_window: None,
            law: Some(ContactParameters::standard(mu)),
            log_steps: Some(LogSteps { first_strain: 1e-6, per_decade: 5 }),
            cycles: Some(1),
            relative_tolerance: None,
        };
        let r = quasistatic(&mut b, spec, &mut |_| {}).unwrap();
        assert!(r.all_converged, "mu {mu}");
        r
    };
    // the path: up to +A, down to -A, up to +A, each leg from its reversal on the same schedule
    let inf = cycle(Real::INFINITY);
    let legs = inf.spec.legs();
    assert_eq!(legs.len(), 3);
    assert_eq!((legs[1].len(), legs[2].len()), (legs[2].len(), inf.spec.leg_increments(2.0 * amplitude).len()));
    assert!(legs[1][0] == -1e-6 && legs[2][0] == 1e-6, "each leg starts at the first strain: {:?}", &legs[1][..3]);
    let strain_at = |r: &QuasistaticResult, k: usize| r.samples[k].strain - r.initial.strain;
    let ends = [legs[0].len() - 1, legs[0].len() + legs[1].len() - 1, inf.samples.len() - 1];
    for (end, target) in ends.iter().zip([amplitude, -amplitude, amplitude]) {
        assert!((strain_at(&inf, *end) - target).abs() < 1e-12, "leg end {end}: {}", strain_at(&inf, *end));
    }
    let c = inf.cycles[0];
    let g_inf = inf.curve.modulus.unwrap().modulus;
    eprintln!("mu inf: {c:?}, g_inf {g_inf:.4e}");
    assert!(c.loss_modulus.abs() < 0.01 * c.storage_modulus, "no slip, no loop: {c:?}");
    assert!((c.storage_modulus / g_inf - 1.0).abs() < 0.05, "the secant is g_inf: {c:?} against {g_inf:e}");
    let r = cycle(1e-3);
    let c = r.cycles[0];
    let (start, end) = (&r.samples[ends[0]], &r.samples[ends[2]]);
    let work = end.energies.work - start.energies.work;
    eprintln!("mu 1e-3: {c:?}; the engine's work over the loop {work:.4e}; gamma_c {:?}", r.curve.crossover_strain);
    assert!(c.loss_modulus > 0.05 * c.storage_modulus, "slip opens the loop: {c:?}");
    assert!(c.storage_modulus < g_inf, "{c:?}");
    // the engine books each increment's work at the stress before and just after the affine shift, above
    // the relaxed stress the samples hold, and FIRE's damping takes the excess away: both shrink with the
    // increment (docs/accuracy.md, "Quasistatic cycles": 5.52e-5 from the samples against 9.34e-5 here)
    assert!(c.loop_work > 0.0 && work > c.loop_work, "the loop's work from the samples {:e} against the engine's {work:e}", c.loop_work);
    let relaxed = work - c.stored - c.dissipated;
    assert!(
        c.dissipated > 0.0 && relaxed > -1e-9 * work.abs(),
        "W {work:e} = dE {:e} + D_c {:e} + relaxed {relaxed:e}",
        c.stored,
        c.dissipated
    );
}

/// Increments whose affine shift loads the contacts by less than FIRE's tolerance are not relaxed at all:
/// their curve is the affine one, stiffer than `g_0`. With `relative_tolerance` each relaxation goes to a
/// fraction of its own load, and the start to the first increment's, so strains of `1e-11` give the
/// `g_0` that increments of `1e-5` give.
#[test]
fn a_relative_tolerance_resolves_increments_below_the_fire_tolerance() {
    let state = packing(0.76, 5);
    let g_0 = run(&state, None, 1e-5, 5e-5).curve.modulus.unwrap().modulus;
    let tiny = |relative_tolerance: Option<Real>| {
        let mut b = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
        let fire = FireOptions { force_tolerance: 1e-10, ..Default::default() };
        let spec = QuasistaticSpec { modulus_window: Some((1e-11, 5e-11)), relative_tolerance, ..QuasistaticSpec::new(1e-11, 5e-11, fire) };
        let r = quasistatic(&mut b, spec, &mut |_| {}).unwrap();
        assert!(r.all_converged);
        (r.curve.modulus.unwrap().modulus, r.indicators.fire_residual.unwrap())
    };
    let (plain, plain_residual) = tiny(None);
    let (relative, residual) = tiny(Some(0.01));
    println!("g_0 {g_0:.5e}; at increments of 1e-11: {plain:.5e} (residual {plain_residual:.1e}), relative 0.01: {relative:.5e} (residual {residual:.1e})");
    assert!(plain > 1.2 * g_0, "without it the curve is stiffer (affine): {plain:e} against g_0 {g_0:e}");
    assert!((relative - g_0).abs() < 0.05 * g_0, "{relative:e} against g_0 {g_0:e}");
    // each relaxation stopped at a hundredth of the load of an increment, k_n |dgamma| (l + d), the longest rods'
    let (reach, k_n) = (Shape::longest_reach(&state.configuration.shapes), ContactParameters::elastic().k_n);
    assert!(residual <= 0.01 * k_n * 1e-11 * reach && plain_residual > 100.0 * residual, "{residual:e} {plain_residual:e} (reach {reach})");
}

#[test]
fn a_relative_tolerance_outside_0_to_1_is_refused_with_the_key() {
    let state = packing(0.76, 5);
    let mut b = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let spec = QuasistaticSpec { relative_tolerance: Some(2.0), ..QuasistaticSpec::new(1e-4, 1e-3, FireOptions::default()) };
    let e = quasistatic(&mut b, spec, &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("relative_tolerance: 2 is not a fraction between 0 and 1"), "{e}");
}

/// A stop during the start's relaxation ends it at once (a start near jamming, or relaxed to a
/// `relative_tolerance`, can take minutes): no run, and the packing's state is not the reference of any.
/// Without a stop the start reports its FIRE as it goes, as a packing's does.
#[test]
fn a_stop_during_the_start_relaxation_ends_it_at_once_and_the_start_says_how_it_goes() {
    use rodpack_protocols::quasistatic::QuasistaticRun;
    let state = packing(0.76, 5);
    let mut b = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let fire = FireOptions { progress_every: 10, ..FireOptions::default() };
    let spec = QuasistaticSpec { relative_tolerance: Some(0.01), ..QuasistaticSpec::new(1e-11, 5e-11, fire) };
    let stop = std::sync::atomic::AtomicBool::new(true);
    let before = b.counters().steps;
    assert!(QuasistaticRun::start_unless(&mut b, spec, Some(&stop), &mut |_| {}).unwrap().is_none());
    assert!(b.counters().steps - before <= 1, "FIRE went on after the stop");
    stop.store(false, std::sync::atomic::Ordering::Relaxed);
    let mut c = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let mut heard = Vec::new();
    assert!(QuasistaticRun::start_unless(&mut c, spec, Some(&stop), &mut |p| heard.push(p.clone())).unwrap().is_some());
    assert!(c.counters().steps > 10, "the start is relaxed to the increments' tolerance");
    assert!(!heard.is_empty() && heard.iter().all(|p| p.protocol == "quasistatic" && p.minimisation.is_some()), "{heard:?}");
}

/// After a reversal the increments start again from the first strain: the state at the reversal, reached
/// by large increments, is relaxed to what the small one after it needs, so the first increments of the
/// way back show the elastic modulus as the start-up's do (frictionless, so the path is elastic there).
#[test]
fn the_increments_after_a_reversal_are_as_well_resolved_as_the_start_ups() {
    let state = packing(0.76, 5);
    let g_0 = run(&state, None, 1e-5, 5e-5).curve.modulus.unwrap().modulus;
    let mut b = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let fire = FireOptions { force_tolerance: 1e-10, ..Default::default() };
    let spec = QuasistaticSpec {
        log_steps: Some(LogSteps { first_strain: 1e-11, per_decade: 1 }),
        cycles: Some(1),
        relative_tolerance: Some(0.01),
        ..QuasistaticSpec::new(1e-6, 3e-6, fire)
    };
    let r = quasistatic(&mut b, spec, &mut |_| {}).unwrap();
    assert!(r.all_converged);
    let up = spec.legs()[0].len();
    let local = |k: usize| {
        let (a, b) = if k == 0 { (&r.initial, &r.samples[0].observed) } else { (&r.samples[k - 1].observed, &r.samples[k].observed) };
        (b.shear_stress - a.shear_stress) / (b.strain - a.strain)
    };
    let (first_up, first_back) = (local(0), local(up));
    println!("g_0 {g_0:.5e}; first increment of 1e-11 up {first_up:.5e}, back {first_back:.5e}");
    assert!((first_up - g_0).abs() < 0.05 * g_0, "{first_up:e} against {g_0:e}");
    assert!((first_back - g_0).abs() < 0.05 * g_0, "after the reversal: {first_back:e} against {g_0:e}");
}

/// A frictionless packing tightened to a relative tolerance is tightened without springs: the frictional
/// shear starts from zero springs at balance, as from the packing, however small `mu f_n` (carried along
/// the tightening the springs loaded to their caps before any strain).
#[test]
fn a_frictionless_packing_is_tightened_without_springs() {
    let state = packing(0.76, 5);
    assert!(!state.has_springs);
    let mut b = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let fire = FireOptions { force_tolerance: 1e-8, ..Default::default() };
    let spec = QuasistaticSpec {
        law: Some(ContactParameters::standard(1e-6)),
        relative_tolerance: Some(0.01),
        ..QuasistaticSpec::new(1e-11, 3e-11, fire)
    };
    let r = quasistatic(&mut b, spec, &mut |_| {}).unwrap();
    assert_eq!((r.initial.spring_mean_square, r.initial.sliding_contacts), (0.0, 0), "{:?}", r.initial);
    assert!(r.samples[0].sliding_contacts <= r.samples.last().unwrap().sliding_contacts);
}
