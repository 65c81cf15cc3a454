//! The protocols on small packings: reproducibility, the linear regime, the approach to the quasistatic
//! line, friction's effect, oscillation moduli and loop energy, and exact continuation.

use rodpack_engine::prelude::*;
use rodpack_protocols::oscillate::{oscillate, OscillateSpec};
use rodpack_protocols::prepare::{prepare, PrepareResult, PrepareSpec};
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
    let spec = PrepareSpec::new(N, ALPHA, phi, seed);
    let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
    let r = prepare(&mut b, &fire());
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

#[test]
fn a_ramp_with_infinite_friction_is_linear_in_strain() {
    let (mut b, _) = prepared(0.76, 5);
    let rate = 1e-6;
    // the decade from 100 to 1000 time units after the start, long against the collision time (~2)
    let lo = 100.0 * rate;
    let sampling = StrainSampling { smallest_strain: lo, per_decade: 5, linear: 1 };
    let r = ramp(&mut b, ContactParameters::standard(Real::INFINITY), rate, 10.0 * lo, sampling, Some((lo, 10.0 * lo)));
    let secants: Vec<Real> = r.strain.iter().zip(&r.secant_moduli).filter(|(g, _)| **g >= lo * 0.999).map(|(_, s)| *s).collect();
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
        QuasistaticSpec { strain_step: 1e-4, final_strain, fire: fire(), modulus_window: Some(window) },
        &mut |_| {},
    )
    .unwrap();
    assert!(qs.all_converged);
    let g0 = qs.modulus.unwrap().modulus;
    assert!(g0 > 0.0);
    let sampling = StrainSampling { smallest_strain: 1e-4, per_decade: 0, linear: 20 };
    let errors: Vec<Real> = [1e-3, 1e-4, 1e-5]
        .iter()
        .map(|&rate| {
            let r = ramp(&mut fresh(), ContactParameters::standard(0.0), rate, final_strain, sampling, Some(window));
            (r.modulus.unwrap().modulus / g0 - 1.0).abs()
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
    let inf = ramp(&mut fresh(), ContactParameters::standard(Real::INFINITY), 1e-4, 2e-3, sampling, None);
    assert!(large.samples.iter().all(|o| o.sliding_contacts == 0));
    assert!(same_bits(&large.samples, &inf.samples));

    let mu = 0.05;
    let finite = ramp(&mut fresh(), ContactParameters::standard(mu), 1e-4, 0.05, sampling, None);
    let frictionless = ramp(&mut fresh(), ContactParameters::standard(0.0), 1e-4, 0.05, sampling, None);
    let sliding: Vec<usize> = finite.samples.iter().map(|o| o.sliding_contacts).collect();
    assert!(sliding.last().unwrap() > &(4 * sliding[2]).max(1), "sliding contacts {sliding:?}");
    let g_fric = finite.modulus.unwrap().modulus;
    let g_inf = inf.modulus.unwrap().modulus;
    assert!((g_fric / g_inf - 1.0).abs() < 0.05, "small strains are frictional: {g_fric} vs {g_inf}");
    let g_free = frictionless.modulus.unwrap().modulus;
    let last = *finite.secant_moduli.last().unwrap();
    eprintln!("ramp: g(mu=inf) {g_inf:.4e} g(mu={mu}) {g_fric:.4e} g(mu=0) {g_free:.4e}; secant at 0.05 {last:.4e}; crossover {:?}; sliding {sliding:?}", finite.crossover_strain);
    assert!(g_free < g_fric, "friction stiffens the linear response: {g_free} vs {g_fric}");
    assert!(last < 0.5 * g_fric, "the secant modulus falls: {last} vs {g_fric}");
    assert!(finite.crossover_strain.is_some_and(|c| c > 1e-5 && c < 0.05), "{:?}", finite.crossover_strain);
    // at large strain the tangent modulus has come down to the frictionless one
    let tangent = |r: &rodpack_protocols::ramp::RampResult| {
        let n = r.strain.len();
        linear_slope(&r.strain[n - 5..], &r.stress_change[n - 5..])
    };
    // at large strain the tangent modulus has come down to the frictionless (quasistatic, linear) one
    let qs = quasistatic(
        &mut fresh(),
        QuasistaticSpec { strain_step: 1e-4, final_strain: 1e-3, fire: fire(), modulus_window: None },
        &mut |_| {},
    )
    .unwrap();
    let g0 = qs.modulus.unwrap().modulus;
    let t_fric = tangent(&finite);
    eprintln!("tangent modulus over the last samples, mu = {mu}: {t_fric:.4e}; frictionless quasistatic g0 {g0:.4e}");
    assert!((t_fric / g0 - 1.0).abs() < 0.3, "tangent {t_fric} vs frictionless g0 {g0}");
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
    let g = r.modulus.unwrap().modulus;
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
    let options = CpuOptions { unchecked_time_step: true, ..Default::default() };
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
