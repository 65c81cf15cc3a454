//! Every protocol on the GPU backend against the CPU reference, from the same packing: prepare, a
//! frictional ramp, oscillations at mu = 0 and mu = inf, the quasistatic line, and the frictional
//! quasistatic. Stated tolerances:
//! identical contact counts at every sample and relative differences of stresses and energies under
//! 1e-9 over these short f64 runs (the backends differ only in summation trees and the sin/cos series).
//!
//! Needs an adapter with SHADER_F64 (Mesa lavapipe in CI); without one the tests are reported as ignored,
//! with the reason, and under `RODPACK_REQUIRE_GPU=1` (set by `scripts/test`) they fail (the harness:
//! `rodpack-engine`'s `tests/common/harness.rs`).

use rodpack_engine::gpu::{GpuBackend, GpuOptions};
#[path = "../../engine/tests/common/harness.rs"]
mod harness;

use rodpack_engine::prelude::*;
use rodpack_protocols::oscillate::{oscillate, OscillateSpec};
use rodpack_protocols::prepare::{prepare, prepare_with_progress, PrepareSpec};
use rodpack_protocols::quasistatic::{quasistatic, QuasistaticRun, QuasistaticSpec};
use rodpack_protocols::ramp::{RampRun, RampSpec};
use rodpack_protocols::sample::Sample;
use rodpack_protocols::sampling::StrainSampling;
use rodpack_protocols::stints::StintRun;

const TOLERANCE: Real = 1e-9;

/// Both backends holding the same random start.
fn pair(n: usize, alpha: Real, phi: Real, seed: u64) -> (CpuBackend, GpuBackend) {
    let spec = PrepareSpec::new(n, alpha, phi, seed);
    let cpu = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
    let gpu = GpuBackend::from_state(&cpu.export_state(), GpuOptions::default()).unwrap();
    (cpu, gpu)
}

/// A relaxed packing, as a state both backends continue from.
fn packing() -> SystemState {
    let (mut cpu, _) = pair(150, 1.0, 0.76, 3);
    prepare(&mut cpu, &FireOptions { force_tolerance: 1e-10, ..Default::default() }).unwrap().state
}

fn rel(a: Real, b: Real, scale: Real) -> Real {
    (a - b).abs() / scale.max(1e-300)
}

/// Samples of the two backends agree: contacts exactly, stresses, energies and the contact forces (median,
/// branch, cap fractions) to `TOLERANCE` of their scale.
fn compare(what: &str, a: &[Sample], b: &[Sample]) {
    compare_samples(what, a, b, true)
}

/// [`compare`], the sliding contacts compared only when `sliding`.
fn compare_samples(what: &str, a: &[Sample], b: &[Sample], sliding: bool) {
    assert_eq!(a.len(), b.len(), "{what}: sample counts");
    let stress = a.iter().map(|o| o.shear_stress.abs().max(o.pressure.abs())).fold(0.0, Real::max);
    let energy = a.iter().map(|o| o.energies.potential() + o.energies.kinetic() + o.energies.work.abs()).fold(0.0, Real::max);
    let mut worst: (Real, Real) = (0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.step, y.step, "{what}");
        assert_eq!(x.contacts, y.contacts, "{what}: contacts at strain {}", x.strain);
        assert!(!sliding || x.sliding_contacts == y.sliding_contacts, "{what}: sliding contacts at strain {}", x.strain);
        assert_eq!(x.end_contact_rod_fraction, y.end_contact_rod_fraction, "{what}: rods in end contacts at strain {}", x.strain);
        // |K_xy| <= 3/2 tr(K)/3 for K = (1/V) sum m u u
        let (k, l) = (x.kinetic_shear_stress(), y.kinetic_shear_stress());
        assert!(rel(k, l, x.kinetic_pressure()) < TOLERANCE, "{what}: kinetic shear stress {k} vs {l} at strain {}", x.strain);
        worst.0 = worst.0.max(rel(x.shear_stress, y.shear_stress, stress)).max(rel(x.pressure, y.pressure, stress));
        let (f, g) = (&x.forces, &y.forces);
        assert_eq!(f.contacts, x.contacts, "{what}: the forces' contacts are the sample's at strain {}", x.strain);
        assert_eq!(
            (f.contacts, f.one_cap_rod_fraction, f.both_caps_rod_fraction),
            (g.contacts, g.one_cap_rod_fraction, g.both_caps_rod_fraction),
            "{what}"
        );
        for (p, q) in [(f.median_normal_force, g.median_normal_force), (f.mean_normal_force, g.mean_normal_force), (f.pressure, g.pressure)]
        {
            worst.0 = worst.0.max(rel(p, q, f.mean_normal_force.max(f.pressure.abs())));
        }
        assert!(rel(f.mean_branch_length, g.mean_branch_length, f.mean_branch_length) < TOLERANCE, "{what}: branch at strain {}", x.strain);
        for (p, q) in [
            (x.energies.potential(), y.energies.potential()),
            (x.energies.kinetic(), y.energies.kinetic()),
            (x.energies.work, y.energies.work),
            (x.energies.viscous_dissipation, y.energies.viscous_dissipation),
            (x.energies.coulomb_dissipation, y.energies.coulomb_dissipation),
        ] {
            worst.1 = worst.1.max(rel(p, q, energy));
        }
    }
    eprintln!("{what}: {} samples, largest relative differences: stress {:.2e}, energies {:.2e}", a.len(), worst.0, worst.1);
    assert!(worst.0 < TOLERANCE && worst.1 < TOLERANCE, "{what}: {worst:?}");
}

/// FIRE from a random start is chaotic: round-off differences (the reduction trees) change its path, and
/// the two backends end in different minima of the same landscape. They must agree as packings do.
fn prepare_gives_an_equivalent_packing() {
    let (mut cpu, mut gpu) = pair(150, 1.0, 0.76, 5);
    let fire = FireOptions { force_tolerance: 1e-10, progress_every: 100, ..Default::default() };
    let mut reports: Vec<FireProgress> = Vec::new();
    let a = prepare(&mut cpu, &fire).unwrap();
    let b = prepare_with_progress(&mut gpu, &fire, &mut |p| reports.push(p.minimisation.unwrap())).unwrap();
    // the device reports too: at the first batch, and the converged end
    let (first, last) = (reports[0], *reports.last().unwrap());
    assert!(first.iteration > 0 && first.max_force > fire.force_tolerance && first.energy > b.energy, "{first:?}");
    assert_eq!((last.iteration, last.energy), (b.fire.iterations, b.energy));
    eprintln!(
        "FIRE: cpu {} iterations, energy {:.6e}, z {:.4}; gpu {} iterations, energy {:.6e}, z {:.4}",
        a.fire.iterations, a.energy, a.contact_number, b.fire.iterations, b.energy, b.contact_number
    );
    assert!(a.fire.converged && b.fire.converged && a.jammed && b.jammed);
    assert!(b.fire.max_force < 1e-10 && b.fire.max_torque_over_half_length < 1e-10);
    assert!(rel(a.energy, b.energy, a.energy) < 0.2, "energy {} vs {}", a.energy, b.energy);
    assert!(rel(a.pressure, b.pressure, a.pressure) < 0.2, "pressure {} vs {}", a.pressure, b.pressure);
    assert!((a.contact_number - b.contact_number).abs() < 0.3, "z {} vs {}", a.contact_number, b.contact_number);
    assert_eq!(b.cost.backend, "gpu");
}

/// The first iterations of FIRE with the preparation's rotational inertia follow the CPU's path (before
/// round-off has grown): the device applies the same inertia. With the rods' own inertia the path is
/// visibly another one, so the comparison can tell.
fn fire_with_the_preparation_inertia_follows_the_cpu_at_first() {
    let iterations = 30;
    let fire = FireOptions { max_iterations: iterations, ..FireOptions::preparation() };
    let run = |b: &mut dyn Backend, fire: &FireOptions| {
        let r = b.minimise(fire).unwrap();
        assert_eq!(r.iterations, iterations);
        b.export_state().configuration
    };
    let farthest = |a: &Configuration, b: &Configuration| {
        let d = |x: &[Vec3], y: &[Vec3]| x.iter().zip(y).map(|(p, q)| (*p - *q).norm()).fold(0.0, Real::max);
        d(&a.positions, &b.positions).max(d(&a.axes, &b.axes))
    };
    let (mut cpu, mut gpu) = pair(150, 2.0, 0.74, 7);
    let (mut own, _) = pair(150, 2.0, 0.74, 7);
    let (a, b) = (run(&mut cpu, &fire), run(&mut gpu, &fire));
    let c = run(&mut own, &FireOptions { rotational_inertia: 1.0, ..fire });
    eprintln!(
        "FIRE, {iterations} iterations: cpu-gpu {:.2e}, own inertia against the preparation's {:.2e}",
        farthest(&a, &b),
        farthest(&a, &c)
    );
    assert!(farthest(&a, &b) < 1e-9, "{}", farthest(&a, &b));
    assert!(farthest(&a, &c) > 1e-3, "{}", farthest(&a, &c));
}

fn a_frictional_ramp_agrees() {
    let state = packing();
    let mut cpu = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let mut gpu = GpuBackend::from_state(&state, GpuOptions::default()).unwrap();
    // a window of its own: at this rate the default one would lie in the start-up transient
    let spec = RampSpec {
        sampling: StrainSampling { smallest_strain: 1e-4, per_decade: 4, linear: 4 },
        modulus_window: Some((1e-4, 1e-3)),
        ..RampSpec::new(ContactParameters::standard(0.3), 1e-3, 5e-3)
    };
    let a = RampRun::start(&mut cpu, spec).unwrap().run(&mut cpu, &mut |_| {}).unwrap();
    let b = RampRun::start(&mut gpu, spec).unwrap().run(&mut gpu, &mut |_| {}).unwrap();
    compare("ramp mu 0.3", &a.samples, &b.samples);
    for ((name, x), (_, y)) in a.headline().into_iter().zip(b.headline()) {
        assert!(x.is_nan() == y.is_nan() && (x.is_nan() || rel(x, y, x.abs()) < TOLERANCE), "{name}: {x} vs {y}");
    }
    assert_eq!(a.curve.analysis_warnings, b.curve.analysis_warnings);
    assert!(a.curve.modulus.is_some() && a.curve.side_contact_modulus.is_some() && a.curve.tangential_displacement_per_strain.is_some());
    assert!(a.samples.last().unwrap().sliding_contacts > 0, "the ramp should make contacts slide");
}

fn oscillations_agree_without_friction_and_without_sliding() {
    let state = packing();
    for mu in [0.0, Real::INFINITY] {
        let mut cpu = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
        let mut gpu = GpuBackend::from_state(&state, GpuOptions::default()).unwrap();
        let spec = OscillateSpec {
            law: ContactParameters::standard(mu),
            amplitude: 2e-3,
            strain_rate: 2e-3,
            omega: None,
            cycles: 1,
            samples_per_cycle: 8,
            time_step: None,
        };
        let a = oscillate(&mut cpu, spec, &mut |_| {}).unwrap();
        let b = oscillate(&mut gpu, spec, &mut |_| {}).unwrap();
        compare(&format!("oscillation mu {mu}"), &a.samples, &b.samples);
        let (ga, gb) = (a.cycles[0].storage_modulus, b.cycles[0].storage_modulus);
        assert!(rel(ga, gb, ga) < TOLERANCE, "G' {ga} vs {gb}");
    }
}

fn the_quasistatic_line_agrees() {
    let state = packing();
    let mut cpu = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let mut gpu = GpuBackend::from_state(&state, GpuOptions::default()).unwrap();
    let spec = QuasistaticSpec::new(1e-4, 5e-4, FireOptions { force_tolerance: 1e-11, ..Default::default() });
    let a = quasistatic(&mut cpu, spec, &mut |_| {}).unwrap();
    let b = quasistatic(&mut gpu, spec, &mut |_| {}).unwrap();
    assert!(a.all_converged && b.all_converged);
    // each point is a minimum found to 1e-11 in force: the two agree to what that tolerance fixes
    for (x, y) in a.samples.iter().zip(&b.samples) {
        assert_eq!(x.contacts, y.contacts);
        assert!(rel(x.shear_stress, y.shear_stress, x.pressure) < 1e-7, "{} vs {}", x.shear_stress, y.shear_stress);
    }
    let (ga, gb) = (a.curve.modulus.unwrap().modulus, b.curve.modulus.unwrap().modulus);
    eprintln!("quasistatic g0: cpu {ga:.10e} gpu {gb:.10e}");
    assert!(rel(ga, gb, ga) < 1e-5);
}

/// Contacts at the Coulomb cap, `|F_t| >= (1 - 1e-9) mu |F_n|` (what a relaxed state's sliding flag means:
/// the flag itself is set by round-off at the cap, on either backend).
fn at_the_cap(s: &SystemState) -> usize {
    let mu = s.law.mu;
    s.contacts
        .iter()
        .filter(|c| c.in_contact && c.tangential_force.norm() >= (1.0 - 1e-9) * mu * (c.force - c.tangential_force).norm())
        .count()
}

/// The frictional quasistatic (issue 23) on the device: the same increments (an affine step that advances
/// the springs, then FIRE with the springs carried along its path and back-steps) as the CPU's, at mu 0.01
/// past the crossover (springs slip in every increment, up to 22 contacts end at the cap). The paths agree to round-off, so every discrete decision
/// agrees: each relaxation's FIRE iterations, the contacts and the contacts at the Coulomb cap at every
/// sample; stresses, energies (the Coulomb losses included) and springs agree to round-off. (The sliding
/// flags of a relaxed state are round-off at the cap and are not compared: `at_the_cap`.)
fn the_frictional_quasistatic_agrees() {
    let state = packing();
    let mut cpu = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let mut gpu = GpuBackend::from_state(&state, GpuOptions::default()).unwrap();
    let fire = FireOptions { force_tolerance: 1e-10, ..Default::default() };
    let spec = QuasistaticSpec {
        law: Some(ContactParameters::standard(0.01)),
        modulus_window: Some((2e-4, 2e-3)),
        ..QuasistaticSpec::new(2e-4, 2e-3, fire)
    };
    let mut a = QuasistaticRun::start(&mut cpu, spec).unwrap();
    let mut b = QuasistaticRun::start(&mut gpu, spec).unwrap();
    let (mut springs, mut largest, mut at_cap): (Real, Real, usize) = (0.0, 0.0, 0);
    while !a.is_done() {
        let steps = (cpu.counters().steps, gpu.counters().steps);
        assert!(a.advance(&mut cpu, None, &mut |_| {}).unwrap() && b.advance(&mut gpu, None, &mut |_| {}).unwrap());
        let iterations = (cpu.counters().steps - steps.0, gpu.counters().steps - steps.1);
        let (sa, sb) = (cpu.export_state(), gpu.export_state());
        let pairs = |s: &SystemState| s.contacts.iter().map(|c| (c.i, c.j, c.in_contact)).collect::<Vec<_>>();
        assert_eq!(pairs(&sa), pairs(&sb));
        let d = sa.contacts.iter().zip(&sb.contacts).map(|(x, y)| (x.spring - y.spring).max_abs()).fold(0.0, Real::max);
        springs = springs.max(d);
        largest = largest.max(sa.contacts.iter().map(|c| c.spring.max_abs()).fold(0.0, Real::max));
        let (ca, cb) = (at_the_cap(&sa), at_the_cap(&sb));
        let o = a.samples.last().unwrap();
        eprintln!(
            "  strain {:.1e}: FIRE iterations cpu {} gpu {}; contacts {}, at the cap cpu {ca} gpu {cb}; Coulomb losses {:.3e}; springs differ by {d:.1e}",
            o.strain - a.initial.strain,
            iterations.0,
            iterations.1,
            o.contacts,
            o.energies.coulomb_dissipation
        );
        assert_eq!(iterations.0, iterations.1, "FIRE iterations at strain {}", o.strain);
        assert_eq!(ca, cb, "contacts at the cap at strain {}", o.strain);
        at_cap = at_cap.max(ca);
    }
    let (a, b) = (a.finish(&cpu), b.finish(&gpu));
    assert!(a.all_converged && b.all_converged);
    compare_samples("frictional quasistatic mu 0.01", &a.samples, &b.samples, false);
    eprintln!("frictional quasistatic: springs differ by {springs:.2e} (largest {largest:.2e}); at most {at_cap} contacts at the cap");
    assert!(at_cap > 0 && a.samples.last().unwrap().energies.coulomb_dissipation > 0.0, "the springs should slip");
    assert!(springs < 1e-9 * largest, "springs differ by {springs:e} (largest {largest:e})");
    for ((name, x), (_, y)) in a.curve.headline().into_iter().zip(b.curve.headline()) {
        assert!(x.is_nan() == y.is_nan() && (x.is_nan() || rel(x, y, x.abs()) < TOLERANCE), "{name}: {x} vs {y}");
    }
}

fn main() {
    harness::run(
        cases!(gpu_test: prepare_gives_an_equivalent_packing, fire_with_the_preparation_inertia_follows_the_cpu_at_first, a_frictional_ramp_agrees, oscillations_agree_without_friction_and_without_sliding, the_quasistatic_line_agrees, the_frictional_quasistatic_agrees),
    );
}
