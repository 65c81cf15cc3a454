//! The protocols on small packings: reproducibility, the linear regime, the approach to the quasistatic
//! line, friction's effect, oscillation moduli and loop energy, and exact continuation.

use rodpack_engine::prelude::*;
use rodpack_engine::time_step::default_time_step;
use rodpack_protocols::oscillate::{oscillate, OscillateSpec};
use rodpack_protocols::prepare::{prepare, prepare_with_progress, PrepareResult, PrepareSpec};
use rodpack_protocols::quasistatic::{quasistatic, QuasistaticSpec};
use rodpack_protocols::ramp::{RampResult, RampRun, RampSpec};
use rodpack_protocols::sampled::SampledRun;
use rodpack_protocols::sampling::StrainSampling;

const ALPHA: Real = 1.0;
const N: usize = 150;

fn fire() -> FireOptions {
    FireOptions { force_tolerance: 1e-10, ..Default::default() }
}

fn prepared(phi: Real, seed: u64) -> (CpuBackend, PrepareResult) {
    prepared_of(N, phi, seed)
}

fn prepared_of(n: usize, phi: Real, seed: u64) -> (CpuBackend, PrepareResult) {
    let spec = PrepareSpec::new(n, ALPHA, phi, seed);
    let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
    let r = prepare(&mut b, &fire()).unwrap();
    (b, r)
}

/// Least-squares slope with intercept.
fn linear_slope(x: &[Real], y: &[Real]) -> Real {
    let n = x.len() as Real;
    let (mx, my) = (x.iter().sum::<Real>() / n, y.iter().sum::<Real>() / n);
    let sxy: Real = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: Real = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

fn same_bits<T: std::fmt::Debug>(a: &T, b: &T) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

fn ramp(
    b: &mut CpuBackend,
    law: ContactParameters,
    rate: Real,
    final_strain: Real,
    sampling: StrainSampling,
    window: Option<(Real, Real)>,
) -> RampResult {
    let spec = RampSpec { sampling, modulus_window: window, ..RampSpec::new(law, rate, final_strain) };
    RampRun::start(b, spec).unwrap().run(b, &mut |_| {}).unwrap()
}

#[test]
fn prepare_is_reproducible_force_balanced_and_follows_the_distance_to_jamming() {
    let (_, a) = prepared(0.76, 3);
    let (_, b) = prepared(0.76, 3);
    assert!(same_bits(&a.state, &b.state), "the same seed must give the same packing");
    assert!(a.fire.converged && a.fire.max_force < 1e-10 && a.fire.max_torque_over_half_length < 1e-10, "{:?}", a.fire);
    assert!(a.jammed);
    let mut last = (Real::INFINITY, Real::INFINITY);
    for phi in [0.80, 0.76, 0.72] {
        let (_, r) = prepared(phi, 3);
        assert!(r.fire.converged, "phi {phi}: {:?}", r.fire);
        eprintln!(
            "prepare phi {phi}: p {:.4e} z {:.3} (without {} rattlers {:.3}) E/N {:.3e}",
            r.pressure, r.contact_number, r.rattlers, r.contact_number_without_rattlers, r.energy_per_particle
        );
        assert!(
            r.pressure < last.0 && r.contact_number_without_rattlers < last.1,
            "phi {phi}: p {} z {}",
            r.pressure,
            r.contact_number_without_rattlers
        );
        last = (r.pressure, r.contact_number_without_rattlers);
    }
    let (_, below) = prepared(0.40, 3);
    assert!(!below.jammed && below.energy_per_particle < 1e-20, "{:?}", below.fire);
}

fn prepared_to(phi: Real, tolerance: Real) -> PrepareResult {
    let spec = PrepareSpec::new(N, ALPHA, phi, 3);
    let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
    prepare(&mut b, &FireOptions { force_tolerance: tolerance, ..Default::default() }).unwrap()
}

#[test]
fn jamming_is_decided_by_the_load_the_packing_carries_not_by_its_energy() {
    // below jamming, every rod a rattler, yet FIRE stops at tolerance 1e-8 with overlaps of that order: the
    // energy per rod (2e-18) is above the old floor of 1e-20, the pressure (6e-11) far below the new one
    let dilute = prepared_to(0.6, 1e-8);
    eprintln!("phi 0.6, tolerance 1e-8: p {:.3e} E/N {:.3e} rattlers {}", dilute.pressure, dilute.energy_per_particle, dilute.rattlers);
    assert!(!dilute.jammed, "{:?}", dilute.below_jamming());
    let why = dilute.below_jamming().unwrap();
    assert!(why.starts_with(&format!("packing below jamming: {N}/{N} rattlers, pressure")), "{why}");
    // just below jamming, a loose tolerance leaves a pressure that follows the tolerance: not load
    for tolerance in [1e-5, 1e-6, 1e-8] {
        let marginal = prepared_to(0.7, tolerance);
        eprintln!("phi 0.7, tolerance {tolerance:e}: p {:.3e} rattlers {}", marginal.pressure, marginal.rattlers);
        assert!(!marginal.jammed, "tolerance {tolerance}: {marginal:?}");
    }
    let jammed = prepared_to(0.76, 1e-5);
    assert!(jammed.jammed && jammed.below_jamming().is_none(), "p {} rattlers {}", jammed.pressure, jammed.rattlers);
}

#[test]
fn prepare_reports_where_fire_stands() {
    let spec = PrepareSpec::new(N, ALPHA, 0.76, 3);
    let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
    let fire = FireOptions { force_tolerance: 1e-10, progress_every: 10, ..Default::default() };
    let mut seen: Vec<FireProgress> = Vec::new();
    let r = prepare_with_progress(&mut b, &fire, &mut |p| {
        // the total: what the minimisation under way may still take, on top of the count
        assert_eq!(p.protocol, "prepare");
        assert!(p.samples_total >= p.samples_done && p.samples_total - p.samples_done <= fire.max_iterations as usize, "{p:?}");
        seen.push(p.minimisation.unwrap());
    })
    .unwrap();
    let (first, last) = (seen[0], *seen.last().unwrap());
    assert_eq!(first.iteration, 0);
    assert!(first.max_force > fire.force_tolerance && first.energy > r.energy, "{first:?}");
    assert_eq!((last.iteration, last.max_force, last.energy), (r.fire.iterations, r.fire.max_force, r.energy));
    assert!(last.max_force < last.force_tolerance && last.max_torque_over_half_length < last.force_tolerance);
    assert!(seen.windows(2).all(|w| w[0].iteration <= w[1].iteration));
    // the reports change nothing
    let (_, quiet) = prepared(0.76, 3);
    assert!(same_bits(&quiet.state, &r.state));
}

#[test]
fn a_ramp_with_infinite_friction_is_linear_in_strain() {
    let (mut b, _) = prepared(0.76, 5);
    let rate = 1e-6;
    // the decade from 100 to 1000 time units after the start, long against the collision time (~2)
    let lo = 100.0 * rate;
    let sampling = StrainSampling { smallest_strain: lo, per_decade: 5, linear: 1 };
    let r = ramp(&mut b, ContactParameters::standard(Real::INFINITY), rate, 10.0 * lo, sampling, Some((lo, 10.0 * lo)));
    let secants: Vec<Real> =
        r.curve.strain.iter().zip(&r.curve.secant_moduli).filter(|(g, _)| **g >= lo * 0.999).map(|(_, s)| *s).collect();
    let (min, max) = secants.iter().fold((Real::INFINITY, 0.0 as Real), |(a, z), s| (a.min(*s), z.max(*s)));
    assert!(secants.len() >= 5 && min > 0.0);
    eprintln!("ramp mu = inf: secant moduli over the decade vary by {:.3e}", max / min - 1.0);
    assert!(max / min - 1.0 < 0.02, "secant moduli {secants:?}");
    assert_eq!(r.samples.last().unwrap().sliding_contacts, 0);
}

#[test]
fn frictionless_ramps_approach_the_quasistatic_line_as_the_rate_falls() {
    let (start, _) = prepared(0.76, 7);
    let state = start.export_state();
    let fresh = || CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let (final_strain, window) = (2e-3, (2e-4, 2e-3));
    let mut qs_backend = fresh();
    let qs = quasistatic(
        &mut qs_backend,
        QuasistaticSpec { modulus_window: Some(window), ..QuasistaticSpec::new(1e-4, final_strain, fire()) },
        &mut |_| {},
    )
    .unwrap();
    assert!(qs.all_converged);
    let g0 = qs.curve.modulus.unwrap().modulus;
    assert!(g0 > 0.0);
    let sampling = StrainSampling { smallest_strain: 1e-4, per_decade: 0, linear: 20 };
    let errors: Vec<Real> = [1e-3, 1e-4, 1e-5]
        .iter()
        .map(|&rate| {
            let r = ramp(&mut fresh(), ContactParameters::standard(0.0), rate, final_strain, sampling, Some(window));
            (r.curve.modulus.unwrap().modulus / g0 - 1.0).abs()
        })
        .collect();
    eprintln!("quasistatic g0 {g0:.5e}; ramp modulus relative differences at rates 1e-3, 1e-4, 1e-5: {errors:?}");
    assert!(errors[0] > errors[1] && errors[1] > errors[2], "relative modulus differences {errors:?} (g0 {g0})");
    assert!(errors[2] < 0.1, "{errors:?}");
}

#[test]
fn friction_so_large_that_nothing_slides_is_infinite_friction_and_finite_friction_softens() {
    let (start, _) = prepared(0.76, 9);
    let state = start.export_state();
    let fresh = || CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let sampling = StrainSampling { smallest_strain: 1e-5, per_decade: 4, linear: 10 };
    let large = ramp(&mut fresh(), ContactParameters::standard(1e12), 1e-4, 2e-3, sampling, None);
    // at this rate the start-up transient (three shear-wave crossings of the box, about 1.5e-3 in strain)
    // covers the strains below the crossover: no default window; the comparisons below use one window
    let why = &large.curve.analysis_warnings;
    assert!(large.curve.modulus.is_none() && why[0].contains("start-up transient") && why[0].contains("ramp at most at"), "{why:?}");
    let window = Some((1e-5, 1e-4));
    let inf = ramp(&mut fresh(), ContactParameters::standard(Real::INFINITY), 1e-4, 2e-3, sampling, window);
    assert!(large.samples.iter().all(|o| o.sliding_contacts == 0));
    assert!(same_bits(&large.samples, &inf.samples));

    let mu = 0.05;
    let finite = ramp(&mut fresh(), ContactParameters::standard(mu), 1e-4, 0.05, sampling, window);
    let frictionless = ramp(&mut fresh(), ContactParameters::standard(0.0), 1e-4, 0.05, sampling, window);
    let sliding: Vec<usize> = finite.samples.iter().map(|o| o.sliding_contacts).collect();
    assert!(sliding.last().unwrap() > &(4 * sliding[2]).max(1), "sliding contacts {sliding:?}");
    let g_fric = finite.curve.modulus.unwrap().modulus;
    let g_inf = inf.curve.modulus.unwrap().modulus;
    assert!((g_fric / g_inf - 1.0).abs() < 0.05, "small strains are frictional: {g_fric} vs {g_inf}");
    let g_free = frictionless.curve.modulus.unwrap().modulus;
    let secant_at =
        |strain: Real| finite.curve.strain.iter().zip(&finite.curve.secant_moduli).find(|(g, _)| **g >= strain).map(|(_, s)| *s).unwrap();
    let (early, last) = (secant_at(1e-4), *finite.curve.secant_moduli.last().unwrap());
    eprintln!(
        "ramp: g(mu=inf) {g_inf:.4e} g(mu={mu}) {g_fric:.4e} g(mu=0) {g_free:.4e}; secant at 1e-4 {early:.4e}, at 0.05 {last:.4e}; \
         sliding {sliding:?}; {:?}",
        finite.curve.analysis_warnings
    );
    assert!(g_free < g_fric, "friction stiffens the linear response: {g_free} vs {g_fric}");
    assert!(last < 0.5 * early, "the secant modulus falls: {last} vs {early}");
    // with the transient's slope for g, the lines meet past the middle of the ramp: not the large-strain regime
    assert!(finite.curve.crossover_strain.is_none() && finite.curve.large_strain_line.is_none());
    assert!(finite
        .curve
        .analysis_warnings
        .iter()
        .any(|w| w.starts_with("crossover_strain: the ramp ends at strain 5.000e-2, inside the crossover")));
    // at large strain the tangent modulus has come down to the frictionless one
    let tangent = |r: &rodpack_protocols::ramp::RampResult| {
        let n = r.curve.strain.len();
        linear_slope(&r.curve.strain[n - 5..], &r.curve.stress_change[n - 5..])
    };
    // at large strain the tangent modulus has come down to the frictionless (quasistatic, linear) one
    let qs = quasistatic(&mut fresh(), QuasistaticSpec::new(1e-4, 1e-3, fire()), &mut |_| {}).unwrap();
    let g0 = qs.curve.modulus.unwrap().modulus;
    let t_fric = tangent(&finite);
    eprintln!("tangent modulus over the last samples, mu = {mu}: {t_fric:.4e}; frictionless quasistatic g0 {g0:.4e}");
    assert!((t_fric / g0 - 1.0).abs() < 0.3, "tangent {t_fric} vs frictionless g0 {g0}");
    // the budget term by term: sliding books Coulomb losses and only sliding does, the dashpots dissipate,
    // the drive does work, and the integration misses a small part of what flows (the parts closing on the
    // work is the residual's definition, so not tested)
    for (r, slides) in [(&finite, true), (&frictionless, false)] {
        let b = r.indicators.energy_budget.expect("a ramp's budget");
        assert_eq!(b.coulomb_dissipation > 0.0, slides, "{b:?}");
        assert!(b.viscous_dissipation > 0.0 && b.work > 0.0, "{b:?}");
        assert!(b.residual_over_flows().abs() < 1e-3, "{b:?}");
    }
}

/// A ramp whose backend has run past its next sample (a checkpoint's run restored beside another
/// state) says so instead of underflowing its step count.
#[test]
fn a_ramp_whose_state_has_run_past_its_next_sample_reports_the_mismatch() {
    let (mut b, _) = prepared(0.76, 5);
    let spec = RampSpec::new(ContactParameters::standard(0.1), 1e-3, 1e-2);
    let mut run = RampRun::start(&mut b, spec).unwrap();
    let first = run.steps_to_next_sample().unwrap();
    run.advance(&mut b).unwrap();
    let second = run.steps_to_next_sample().unwrap();
    b.advance(first + second + 5).unwrap();
    run.record_sample(&mut b).unwrap();
    let err = run.steps_to_next_sample().unwrap_err().to_string();
    assert!(err.contains("state and run do not match"), "{err}");
}

#[test]
/// Strong dashpots on a dense packing (phi 0.8, up to 14 contacts on a rod): the case where the Gershgorin
/// bound of earlier versions lay below the default step. The measured limit of the network lies above it, and
/// the oscillation runs at the default.
fn an_oscillation_with_strong_dashpots_in_a_dense_packing_runs_below_the_networks_limit() {
    let (start, _) = prepared(0.80, 11);
    let state = start.export_state();
    let law = ContactParameters { c_n: 4.0, c_t: 4.0, ..ContactParameters::standard(Real::INFINITY) };
    let mut b = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    b.set_law(law).unwrap();
    b.use_default_time_step();
    let (default, limit) = (b.time_step(), b.stability_limit());
    assert!(2.0 * default < limit, "the default step {default} against the network's limit {limit}");
    let spec = OscillateSpec { law, amplitude: 1e-4, strain_rate: 1e-5, omega: None, cycles: 1, samples_per_cycle: 16, time_step: None };
    let osc = oscillate(&mut b, spec, &mut |_| {}).unwrap();
    assert!(b.time_step() <= default, "step {} over the default {default}", b.time_step());
    let c = osc.cycles[0];
    // stable: an elastic solid at this slow drive, its loop dissipating (storage above loss)
    assert!(c.storage_modulus > c.loss_modulus && c.loss_modulus > 0.0 && c.loop_work > 0.0, "{c:?}");
}

#[test]
fn oscillation_moduli_and_loop_energy() {
    let (start, _) = prepared(0.76, 11);
    let state = start.export_state();
    let fresh = || CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    // mu = inf at small amplitude: elastic
    let amplitude = 1e-4;
    let spec = OscillateSpec {
        law: ContactParameters::standard(Real::INFINITY),
        amplitude,
        strain_rate: 1e-6,
        omega: None,
        cycles: 2,
        samples_per_cycle: 32,
        time_step: None,
    };
    let osc = oscillate(&mut fresh(), spec, &mut |_| {}).unwrap();
    let c = osc.cycles[1];
    assert!(c.loss_modulus.abs() < 0.05 * c.storage_modulus, "{c:?}");
    let r = ramp(
        &mut fresh(),
        ContactParameters::standard(Real::INFINITY),
        1e-6,
        amplitude,
        StrainSampling { smallest_strain: 1e-5, per_decade: 5, linear: 1 },
        Some((1e-5, 1e-4)),
    );
    let g = r.curve.modulus.unwrap().modulus;
    eprintln!("oscillate mu = inf: G' {:.4e} G'' {:.3e}, ramp modulus {g:.4e}", c.storage_modulus, c.loss_modulus);
    assert!((c.storage_modulus / g - 1.0).abs() < 0.05, "G' {} vs ramp modulus {g}", c.storage_modulus);

    // finite friction past the crossover: a loop that dissipates
    let spec = OscillateSpec {
        law: ContactParameters::standard(0.05),
        amplitude: 0.01,
        strain_rate: 1e-3,
        cycles: 3,
        samples_per_cycle: 64,
        ..spec
    };
    let osc = oscillate(&mut fresh(), spec, &mut |_| {}).unwrap();
    let c = osc.cycles[2];
    eprintln!("oscillate mu = 0.05, gamma_0 = 0.01: {c:?}");
    assert!(c.loop_work > 0.0 && c.loss_modulus > 0.0, "{c:?}");
    assert!(
        ((c.loop_work - c.stored) / c.dissipated - 1.0).abs() < 0.02,
        "loop {} stored {} dissipated {}",
        c.loop_work,
        c.stored,
        c.dissipated
    );
}

#[test]
fn a_ramp_continued_from_its_exported_state_gives_the_same_samples() {
    let (start, _) = prepared(0.76, 13);
    let state = start.export_state();
    let fresh = |s: &SystemState| CpuBackend::from_state(s, CpuOptions::default()).unwrap();
    let spec = RampSpec {
        sampling: StrainSampling { smallest_strain: 1e-5, per_decade: 4, linear: 6 },
        ..RampSpec::new(ContactParameters::standard(0.1), 1e-3, 0.01)
    };
    let mut b = fresh(&state);
    let whole = RampRun::start(&mut b, spec).unwrap().run(&mut b, &mut |_| {}).unwrap();

    let mut b = fresh(&state);
    let mut run = RampRun::start(&mut b, spec).unwrap();
    for _ in 0..7 {
        run.advance(&mut b).unwrap();
    }
    let (saved_run, saved_state) = (run.clone(), b.export_state());
    drop(b);
    let mut resumed = fresh(&saved_state);
    let result = saved_run.run(&mut resumed, &mut |_| {}).unwrap();
    assert!(same_bits(&whole.samples, &result.samples));
}

#[test]
fn a_blow_up_stops_the_ramp_with_a_diagnosis() {
    // a step three times the two-body stability limit (far above the limit of the packing's contact network),
    // let through by the debug switch
    let (prepared, _) = prepared(0.76, 15);
    let options = CpuOptions { numerics: NumericsOptions { unchecked_time_step: true, ..Default::default() }, ..Default::default() };
    let mut b = CpuBackend::from_state(&prepared.export_state(), options).unwrap();
    let law = ContactParameters::standard(0.5);
    b.set_law(law).unwrap();
    let two_body = rodpack_engine::time_step::stability_limit(&law, &b.export_state().configuration.shapes);
    let spec = RampSpec { time_step: Some(3.0 * two_body), ..RampSpec::new(law, 1e-3, 1e-2) };
    let err = RampRun::start(&mut b, spec).unwrap().run(&mut b, &mut |_| {}).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("unstable at step") && msg.contains("particle") && msg.contains("times the stability limit"), "{msg}");
    let step: u64 = msg.split("unstable at step ").nth(1).unwrap().split(':').next().unwrap().parse().unwrap();
    assert!(step <= 32, "caught at step {step}");
}

#[test]
fn rods_thrown_through_each_other_keep_the_budget_and_are_flagged() {
    // a legal but absurd request: rods thrown at each other far faster than the contacts can resolve. The
    // integration stays stable and the budget closes (springs dropped loaded when contacts open count as
    // lost), but the rods pass through each other: the overlap warning says so.
    let (mut b, _) = prepared(0.76, 15);
    let mut s = b.export_state();
    for (k, v) in s.velocities.iter_mut().enumerate() {
        *v = Vec3::new(3.0, -2.0, 1.0) * if k % 2 == 0 { 1.0 } else { -1.0 };
    }
    b.import_state(&s).unwrap();
    let e0 = b.observe().energies.kinetic();
    let spec = RampSpec::new(ContactParameters { k_n: 1.0, k_t: 1.0, c_n: 0.0, c_t: 0.0, mu: Real::INFINITY }, 1e-3, 1e-2);
    let r = RampRun::start(&mut b, spec).unwrap().run(&mut b, &mut |_| {}).unwrap();
    let e = r.samples.last().unwrap().energies;
    assert!(e.balance_residual.abs() < 0.1 * e0, "residual {} of {e0}", e.balance_residual);
    assert!(r.indicators.max_overlap_ratio > 0.9);
    assert!(r.indicators.warnings().iter().any(|w| w.contains("largest overlap")), "{:?}", r.indicators.warnings());
}

/// The paper's observables read from a slow ramp of a real packing, with the default window. The friction
/// does not set the cost: the window ends a tenth below the crossover the packing's forces predict
/// (`mu <f_n> / (k_t a)`, `a` the affine tangential growth: 0.0049 here, the crossover 0.011), and the start-up transient (three shear-wave
/// crossings of the box) must end well before, so the rate goes with `mu`; the large-strain line must
/// start 3 crossover strains out (`gamma_c` is `0.2 mu` on this packing), so the final strain goes with
/// `mu` too. The box does: the smallest the box rule admits at alpha 1, phi 0.76 is 74 rods (80 here, where
/// `L/c` is 6.3), and the step: twice the default (the ramp checks it against the network's limit;
/// docs/accuracy.md puts the stress curve's error at twice the default near `3e-5`, far below what this
/// test resolves). Measured on a shared 2-core machine under load 10: 29 s user and 13 s system time
/// (88 s wall); at N 150 and the default step it took about five minutes.
#[test]
fn a_slow_ramp_reads_the_papers_observables_with_the_default_window() {
    let (start, _) = prepared_of(80, 0.76, 9);
    let state = start.export_state();
    let one_thread = CpuOptions { threads: 1, ..Default::default() };
    let fresh = || CpuBackend::from_state(&state, one_thread).unwrap();
    // at 6.5e-6 the transient ends near strain 1.2e-4, under the window's end 0.005 mu; gamma_c 1.03e-2, so
    // the large-strain line from 0.035 starts 3.4 crossover strains out
    let (mu, rate) = (0.05, 6.5e-6);
    let sampling = StrainSampling { smallest_strain: 1e-6, per_decade: 20, linear: 30 };
    let ramp = |law: ContactParameters, final_strain: Real| {
        let time_step = Some(2.0 * default_time_step(&law, &state.configuration.shapes));
        let spec = RampSpec { sampling, time_step, ..RampSpec::new(law, rate, final_strain) };
        let mut b = fresh();
        RampRun::start(&mut b, spec).unwrap().run(&mut b, &mut |_| {}).unwrap()
    };
    let finite = ramp(ContactParameters::standard(mu), 0.07);
    let inf = ramp(ContactParameters::standard(Real::INFINITY), 1e-3);
    let qs = quasistatic(&mut fresh(), QuasistaticSpec::new(1e-4, 1e-3, fire()), &mut |_| {}).unwrap();
    eprintln!("mu {mu}: {:?}\n{:?}", finite.headline(), finite.curve.analysis_warnings);
    eprintln!("mu inf: {:?}\n{:?}", inf.headline(), inf.curve.analysis_warnings);
    let (w, g) = (finite.curve.modulus_window.unwrap(), finite.curve.modulus.unwrap());
    let f = &finite.start_forces;
    let estimate = mu * f.mean_normal_force / (ContactParameters::standard(mu).k_t * f.affine_tangential_per_strain);
    assert!((w.crossover_estimate / estimate - 1.0).abs() < 1e-12, "{w:?} vs {estimate}");
    assert!(!w.given && w.window.0 >= w.transient_strain && (w.window.1 / (0.1 * estimate) - 1.0).abs() < 1e-12, "{w:?}");
    let g_inf = inf.curve.modulus.unwrap().modulus;
    assert!((g.modulus / g_inf - 1.0).abs() < 0.05, "below the crossover friction is infinite: {} vs {g_inf}", g.modulus);
    let (gamma_c, large) = (finite.curve.crossover_strain.unwrap(), finite.curve.large_strain_line.unwrap());
    // the estimate is low (the springs grow more slowly than the affine motion), so the window ends below
    assert!(estimate < gamma_c && gamma_c < 10.0 * estimate, "estimate {estimate} against the crossover {gamma_c}");
    // past the crossover: the paper's large-strain slope g_0, here between the frictionless curve over the
    // same strains (which yields: 0.0133 on this packing) and its small-strain g_0 (0.0437); measured 0.0236
    // (docs/model-notes.md, "The large-strain slope")
    let g0 = qs.curve.modulus.unwrap().modulus;
    let spec = QuasistaticSpec { modulus_window: Some(large.window), ..QuasistaticSpec::new(1e-3, 0.07, fire()) };
    let free_far = quasistatic(&mut fresh(), spec, &mut |_| {}).unwrap().curve.modulus.unwrap().modulus;
    eprintln!("large-strain slope {:.4e}: frictionless {free_far:.4e} over {:?}, g_0 {g0:.4e} at 1e-3", large.modulus, large.window);
    assert!(
        large.modulus > 0.7 * free_far && large.modulus < 1.3 * g0,
        "large-strain slope {}: frictionless {free_far} there, g_0 {g0}",
        large.modulus
    );
    // the paper's sigma_y ~ g_inf gamma_c, and the crossover where the secant has fallen between g and g_0
    assert!(large.intercept > 0.5 * g.modulus * gamma_c && large.intercept < g.modulus * gamma_c, "{large:?} {gamma_c}");
    assert!(gamma_c > 0.02 * mu && gamma_c < 0.5 * mu, "{gamma_c}");
    assert!(finite.curve.side_contact_modulus.unwrap().modulus < g.modulus);
    for d in [
        finite.curve.tangential_displacement_per_strain,
        finite.curve.normal_overlap_change_per_strain,
        finite.curve.nonaffine_y_per_strain,
    ] {
        assert!(d.is_some_and(|d| d > 0.0), "{d:?}");
    }
}
