//! The frictional preparation (issue 25): compression with MD under the frictional law, the springs
//! carried, then relaxation with the springs kept.
//!
//! The case known by hand is a zigzag chain: ten rods of aspect ratio 2, their axes along z, their centres
//! alternately above and below a line along x, each touching its two neighbours (the last the first's
//! periodic image) with the normal at `theta = 30` degrees to x. The normal forces on a rod have
//! y-parts that add (`2 F_n sin theta`, pushing an upper rod up), so without friction the chain is not
//! in balance and opens until its contacts are lost; with friction the tangential springs balance them
//! when `F_t / F_n = tan theta` at every contact (the torques about the rod's axis of its two contacts
//! cancel by the mirror symmetry), which needs `mu >= tan theta = 0.577`.

use rodpack_engine::prelude::*;
use rodpack_protocols::frictional_prepare::{
    dilute_start, frictional_balance, prepare_with_friction, FrictionalPreparation, FrictionalPrepareResult, FrictionalPrepareSpec,
    FrictionalStop, JammingTarget, FRICTIONAL_ISOSTATIC_CONTACT_NUMBER,
};
use rodpack_protocols::prepare::PrepareSpec;
use rodpack_protocols::quasistatic::{QuasistaticRun, QuasistaticSpec};
use rodpack_protocols::ramp::{RampRun, RampSpec};
use rodpack_protocols::stints::StintRun;

const RODS: usize = 10;
const THETA: Real = std::f64::consts::PI / 6.0;

/// The zigzag chain at centre distance `r`, in a cubic box of edge `RODS r cos theta`.
fn zigzag(r: Real) -> Configuration {
    let (a, h) = (r * THETA.cos(), 0.5 * r * THETA.sin());
    let edge = RODS as Real * a;
    let shape = Shape::with_aspect_ratio(1.0, 2.0);
    Configuration {
        bx: LeesEdwardsBox::cubic(edge),
        shapes: vec![shape; RODS],
        positions: (0..RODS).map(|k| Vec3::new((k as Real + 0.5) * a, 0.5 * edge + if k % 2 == 0 { h } else { -h }, 0.5 * edge)).collect(),
        axes: vec![Vec3::Z; RODS],
    }
}

fn fire() -> FireOptions {
    FireOptions { force_tolerance: 1e-11, ..Default::default() }
}

/// The chain from just touching (`r = 0.999`), compressed by 1 % in length under the standard law at `mu`.
fn prepared_zigzag(mu: Real) -> (CpuBackend, FrictionalPrepareResult) {
    let start = zigzag(0.999);
    let phi = start.volume_fraction() * 1.01f64.powi(3);
    let mut b = CpuBackend::new(start, ContactParameters::standard(mu), CpuOptions::default()).unwrap();
    let spec = FrictionalPrepareSpec {
        compression_rate: 1e-3,
        ..FrictionalPrepareSpec::new(ContactParameters::standard(mu), JammingTarget::VolumeFraction(phi), fire())
    };
    let result = prepare_with_friction(&mut b, spec).unwrap();
    (b, result)
}

#[test]
fn a_zigzag_chain_is_held_by_its_springs_with_f_t_over_f_n_tan_theta_and_loses_its_load_without_them() {
    let (mut b, r) = prepared_zigzag(10.0);
    assert_eq!(r.stop, FrictionalStop::Reached);
    assert!(r.stable && r.jammed, "{:?}", r.balance);
    assert_eq!(r.balance.contacts, RODS, "every rod touches its two neighbours");
    assert_eq!(r.balance.at_cap, 0, "mu = 10 is far above tan theta");
    assert_eq!((r.at_cap_fraction, r.contact_number), (0.0, 2.0));
    // by hand: F_t / F_n = tan theta of each contact's own normal (the chain keeps its shape to the overlap)
    let network = rodpack_engine::contact_network::contact_network(&r.state);
    let mut hand_push = 0.0;
    for c in &network {
        let tan_theta = c.normal.y.abs() / c.normal.x.abs();
        assert!((tan_theta / THETA.tan() - 1.0).abs() < 0.05, "the chain keeps its angle: {tan_theta}");
        let ratio = c.tangential_force.norm() / c.normal_force.norm();
        assert!((ratio / tan_theta - 1.0).abs() < 1e-6, "F_t/F_n {ratio} against tan theta {tan_theta}");
        assert!(c.normal_force.norm() > 1e-3, "loaded: {:e}", c.normal_force.norm());
        hand_push = c.normal_force.norm() * 2.0 * tan_theta / (1.0 + tan_theta * tan_theta).sqrt();
    }
    // the springs zeroed: the normal forces' y-parts, 2 F_n sin theta, are unbalanced
    let mut zeroed = r.state.clone();
    zeroed.contacts.iter_mut().for_each(|e| e.spring = Vec3::ZERO);
    b.import_state(&zeroed).unwrap();
    let off = frictional_balance(&mut b, 1e-11).unwrap();
    assert!(!off.balanced(), "{off:?}");
    assert!((off.max_force / hand_push - 1.0).abs() < 0.05, "net force {:e} against 2 F_n sin theta {hand_push:e}", off.max_force);
    // re-imported with its springs it is stable again
    b.import_state(&r.state).unwrap();
    assert!(frictional_balance(&mut b, 1e-11).unwrap().stable());
}

#[test]
fn a_zigzag_chain_under_too_little_friction_slides_open_and_carries_no_load() {
    for mu in [0.3, 0.0] {
        let (_, r) = prepared_zigzag(mu);
        assert!(!r.jammed, "mu = {mu} is below tan theta: {:?} pressure {:e}", r.balance, r.pressure);
        assert!(r.pressure < 1e-8, "mu = {mu}: pressure {:e}", r.pressure);
    }
}

/// 80 rods of aspect ratio 1 from the dilute start at phi 0.3, compressed to `phi` at `rate`.
fn random_spec(rate: Real, phi: Real, mu: Real) -> (Configuration, FrictionalPrepareSpec) {
    let prepare = PrepareSpec::new(80, 1.0, phi, 3);
    let start = dilute_start(&prepare, 0.3 / phi).unwrap();
    // rescales of up to 1e-4 (ten steps apart at 1e-3): coarse, and fast, for a packing at a pressure of 1e-2
    let spec = FrictionalPrepareSpec {
        compression_rate: rate,
        rescale_strain: 1e-4,
        ..FrictionalPrepareSpec::new(ContactParameters::standard(mu), JammingTarget::VolumeFraction(phi), fire())
    };
    (start, spec)
}

#[test]
fn a_random_packing_jammed_with_friction_is_stable_with_its_springs_below_the_frictionless_contact_number() {
    let (start, spec) = random_spec(1e-3, 0.68, 1.0);
    let mut b = CpuBackend::new(start, spec.law, CpuOptions::default()).unwrap();
    let r = prepare_with_friction(&mut b, spec).unwrap();
    eprintln!(
        "phi {:.4} p {:.3e} z {:.3} z_nr {:.3} rattlers {} at cap {:.3} E_t/E_n {:.3} steps {} relaxation {} iterations",
        r.phi,
        r.pressure,
        r.contact_number,
        r.contact_number_without_rattlers,
        r.rattlers,
        r.at_cap_fraction,
        r.tangential_energy / r.normal_energy,
        r.md_steps,
        r.relaxations[0].iterations
    );
    assert!(r.stable && r.jammed, "{:?} p {:e}", r.balance, r.pressure);
    assert!(r.tangential_energy > 0.0, "the springs are loaded");
    assert!(
        r.contact_number_without_rattlers < 8.0 && r.contact_number_without_rattlers > FRICTIONAL_ISOSTATIC_CONTACT_NUMBER - 0.5,
        "z {}",
        r.contact_number_without_rattlers
    );
    assert!((0.0..=1.0).contains(&r.at_cap_fraction));
    // without friction the same packing is not in balance
    let mut zeroed = r.state.clone();
    zeroed.contacts.iter_mut().for_each(|e| e.spring = Vec3::ZERO);
    b.import_state(&zeroed).unwrap();
    assert!(!frictional_balance(&mut b, 1e-11).unwrap().balanced());
}

#[test]
fn a_preparation_resumed_from_a_checkpoint_gives_the_packing_of_an_uninterrupted_one_to_the_bit() {
    let (start, spec) = random_spec(1e-2, 0.66, 0.5);
    let mut whole = CpuBackend::new(start.clone(), spec.law, CpuOptions::default()).unwrap();
    let uninterrupted = prepare_with_friction(&mut whole, spec).unwrap();

    let mut b = CpuBackend::new(start, spec.law, CpuOptions::default()).unwrap();
    let mut run = FrictionalPreparation::start(&mut b, spec).unwrap();
    for _ in 0..7 {
        run.advance(&mut b, None, &mut |_| {}).unwrap();
    }
    let (checkpoint, state) = (run.clone(), b.export_state());
    drop((run, b));
    let mut b = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let mut run = checkpoint;
    while !run.is_done() {
        run.advance(&mut b, None, &mut |_| {}).unwrap();
    }
    let resumed = run.finish(&mut b).unwrap();
    assert_eq!(format!("{:?}", resumed.state), format!("{:?}", uninterrupted.state));
    assert_eq!((resumed.rescales, resumed.md_steps), (uninterrupted.rescales, uninterrupted.md_steps));
}

/// An interrupt leaves the compression's few steps alone and stops the relaxation at once, with nothing
/// recorded; the run taken up again from where the compression ended gives the uninterrupted packing.
#[test]
fn an_interrupt_stops_the_relaxation_and_records_nothing() {
    let (start, spec) = random_spec(1e-2, 0.66, 0.5);
    let mut whole = CpuBackend::new(start.clone(), spec.law, CpuOptions::default()).unwrap();
    let uninterrupted = prepare_with_friction(&mut whole, spec).unwrap();

    let mut b = CpuBackend::new(start, spec.law, CpuOptions::default()).unwrap();
    let mut run = FrictionalPreparation::start(&mut b, spec).unwrap();
    let stop = std::sync::atomic::AtomicBool::new(true);
    let mut at_end_of_compression = (run.clone(), b.export_state());
    while run.advance(&mut b, Some(&stop), &mut |_| {}).unwrap() {
        at_end_of_compression = (run.clone(), b.export_state());
    }
    assert!(!run.is_done() && run.relaxations.is_empty(), "the interrupted relaxation is not recorded");
    assert_eq!(run.rescales, uninterrupted.rescales, "the compression ran to its end under the interrupt");
    let (mut run, state) = at_end_of_compression;
    let mut b = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let mut heard = Vec::new();
    while !run.is_done() {
        assert!(run.advance(&mut b, None, &mut |p| heard.push(p.clone())).unwrap());
    }
    // the relaxation reports as a packing's FIRE does: its iteration in samples_done
    assert!(!heard.is_empty() && heard.iter().all(|p| p.minimisation.is_some_and(|m| m.iteration as usize == p.samples_done)));
    let resumed = run.finish(&mut b).unwrap();
    assert_eq!(format!("{:?}", resumed.state), format!("{:?}", uninterrupted.state));
}

/// The convergence check of the compression rate (docs/model-notes.md, "Frictional preparation"): 80 rods
/// of aspect ratio 1 from phi 0.3 to the pressure `1e-3` at several rates and `mu`, `phi`, `z` and the
/// fraction at the cap printed. A measurement, not a check: run it with
/// `cargo test --release -p rodpack-protocols --test frictional_preparation -- --ignored --nocapture`.
#[test]
#[ignore]
fn measure_how_phi_and_z_move_with_the_compression_rate() {
    for mu in [0.1, 1.0] {
        for rate in [3e-3, 1e-3, 3e-4, 1e-4] {
            for seed in [3, 4] {
                let prepare = PrepareSpec::new(80, 1.0, 0.75, seed);
                let start = dilute_start(&prepare, 0.3 / 0.75).unwrap();
                let target = JammingTarget::Pressure { pressure: 1e-3, relative_tolerance: 0.1 };
                let spec = FrictionalPrepareSpec {
                    compression_rate: rate,
                    ..FrictionalPrepareSpec::new(ContactParameters::standard(mu), target, fire())
                };
                let mut b = CpuBackend::new(start, spec.law, CpuOptions::default()).unwrap();
                let r = prepare_with_friction(&mut b, spec).unwrap();
                eprintln!(
                    "mu {mu:<5} rate {rate:.0e} seed {seed}: phi {:.4} p {:.3e} z {:.3} z_nr {:.3} rattlers {:>2} at cap {:.3} relaxations {} md steps {:>7} stable {} jammed {} {:.1} s",
                    r.phi,
                    r.pressure,
                    r.contact_number,
                    r.contact_number_without_rattlers,
                    r.rattlers,
                    r.at_cap_fraction,
                    r.relaxations.len(),
                    r.md_steps,
                    r.stable,
                    r.jammed,
                    r.cost.wall_seconds
                );
            }
        }
    }
}

#[test]
fn shear_from_a_frictional_packing_starts_from_its_springs_and_its_stress() {
    let (start, spec) = random_spec(1e-2, 0.68, 1.0);
    let mut b = CpuBackend::new(start, spec.law, CpuOptions::default()).unwrap();
    let packing = prepare_with_friction(&mut b, spec).unwrap();
    assert!(packing.jammed && packing.tangential_energy > 0.0);
    let stress = |o: &Observables| (o.pressure, o.shear_stress, o.energies.tangential);
    let at_rest = b.observe();
    // the ramp at the preparation law and at mu = 10, the quasistatic run at mu = 10: the packing's springs,
    // its stress and its tangential energy are the start (the reference is the packing's stress, not zero)
    for mu in [1.0, 10.0] {
        let mut b = CpuBackend::from_state(&packing.state, CpuOptions::default()).unwrap();
        let ramp = RampRun::start(&mut b, RampSpec::new(ContactParameters::standard(mu), 1e-4, 1e-4)).unwrap();
        assert_eq!(stress(&ramp.initial), stress(&at_rest), "ramp at mu = {mu}");
        let mut b = CpuBackend::from_state(&packing.state, CpuOptions::default()).unwrap();
        let fire = FireOptions { force_tolerance: 1e-11, ..Default::default() };
        let spec = QuasistaticSpec { law: Some(ContactParameters::standard(mu)), ..QuasistaticSpec::new(1e-5, 1e-5, fire) };
        let qs = QuasistaticRun::start(&mut b, spec).unwrap();
        let (p, s, e_t) = stress(&qs.initial);
        // the relaxation under its own law starts balanced: nothing moves beyond the tolerance
        assert!(
            (p / at_rest.pressure - 1.0).abs() < 1e-6 && (e_t / at_rest.energies.tangential - 1.0).abs() < 1e-6,
            "quasistatic at mu = {mu}: {p:e} {s:e} {e_t:e}"
        );
    }
}

#[test]
fn a_pressure_target_is_met_by_compressing_until_the_dynamics_reaches_it_then_relaxing() {
    let prepare = PrepareSpec::new(80, 1.0, 0.75, 3);
    let start = dilute_start(&prepare, 0.3 / 0.75).unwrap();
    let target = JammingTarget::Pressure { pressure: 1e-2, relative_tolerance: 0.2 };
    let spec = FrictionalPrepareSpec {
        compression_rate: 1e-3,
        rescale_strain: 1e-4,
        ..FrictionalPrepareSpec::new(ContactParameters::standard(1.0), target, fire())
    };
    let mut b = CpuBackend::new(start, spec.law, CpuOptions::default()).unwrap();
    let r = prepare_with_friction(&mut b, spec).unwrap();
    eprintln!("phi {:.4} p {:.4e} z {:.3} relaxations {}", r.phi, r.pressure, r.contact_number, r.relaxations.len());
    assert_eq!(r.stop, FrictionalStop::Reached);
    assert!(r.stable && r.jammed);
    assert!(r.pressure >= 0.8e-2, "relaxed pressure {:e} under the target's band", r.pressure);
    assert!(r.relaxations.iter().all(|f| f.converged));
}
