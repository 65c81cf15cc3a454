//! The CPU pair pass in lanes computes the bits of the scalar pass, pair for pair: every law, at rest and
//! under shear, across periodic and Lees-Edwards images, with pairs off the lanes' path (parallel and
//! nearly parallel axes, crossing backbones) among them.

mod common;

use common::{same_bits, with_random_velocities, SKIN};
use rodpack_engine::cpu::PairKernel;
use rodpack_engine::prelude::*;

fn backend(state: &SystemState, pair_kernel: PairKernel, threads: usize) -> CpuBackend {
    CpuBackend::from_state(state, CpuOptions { threads, pair_kernel, ..Default::default() }).expect("backend")
}

/// Dense random rods, briefly relaxed so that a step is stable, with random velocities. `aligned`: the
/// axes within a few degrees of z, and after the relaxation a fifth of them exactly along it (parallel
/// and nearly parallel pairs).
fn scene(alpha: Real, phi: Real, aligned: bool, seed: u64) -> SystemState {
    let mut c = random_configuration(600, alpha, phi, seed, SKIN).expect("configuration");
    let tilted = |k: usize| {
        let (tilt, turn) = (0.08 * (k as Real * 0.37).sin(), k as Real * 2.399);
        Vec3::new(tilt * turn.cos(), tilt * turn.sin(), 1.0).normalized()
    };
    if aligned {
        c.axes = (0..c.axes.len()).map(tilted).collect();
    }
    let mut b = CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default()).expect("backend");
    b.minimise(&FireOptions { force_tolerance: 1e-12, max_iterations: 300, ..Default::default() }).unwrap();
    let mut c = b.export_state().configuration;
    if aligned {
        c.axes.iter_mut().step_by(5).for_each(|a| *a = Vec3::Z);
    }
    let at_rest = CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default()).expect("backend").export_state();
    with_random_velocities(at_rest, 1e-2, seed)
}

/// The two kernels side by side, step by step, under each law, at rest and sheared.
fn same_under_every_law(state: &SystemState) {
    let laws = [
        ContactParameters::elastic(),
        ContactParameters::standard(0.0),
        ContactParameters::standard(0.5),
        ContactParameters::standard(1e-3),
        ContactParameters::standard(Real::INFINITY),
    ];
    for law in laws {
        for drive in [Drive::Rest, Drive::Steady { rate: 2e-3 }] {
            let (mut scalar, mut lanes) = (backend(state, PairKernel::Scalar, 1), backend(state, PairKernel::Lanes, 2));
            for b in [&mut scalar, &mut lanes] {
                b.set_law(law).unwrap();
                b.set_drive(drive);
            }
            for round in 0..6 {
                scalar.advance(25).unwrap();
                lanes.advance(25).unwrap();
                let (a, b) = (scalar.export_state(), lanes.export_state());
                assert!(a.contacts.iter().any(|c| c.in_contact), "the scene has contacts");
                assert!(same_bits(&a, &b), "law {law:?}, drive {drive:?}: the kernels part after {} steps", 25 * (round + 1));
            }
        }
    }
}

#[test]
fn lanes_and_scalar_pass_agree_to_the_bit_on_isotropic_rods() {
    same_under_every_law(&scene(4.0, 0.4, false, 3));
}

#[test]
fn lanes_and_scalar_pass_agree_to_the_bit_where_rods_are_parallel_or_nearly() {
    let state = scene(3.0, 0.8, true, 4);
    // the scene holds what the lanes hand to the scalar evaluation: contacts between exactly parallel rods,
    // and between rods within the regularisation's 6 degrees
    let axes = &state.configuration.axes;
    let touching: Vec<_> = state.contacts.iter().filter(|c| c.in_contact).collect();
    let parallel = touching.iter().filter(|c| axes[c.i as usize] == axes[c.j as usize]).count();
    let nearly = touching.iter().filter(|c| 1.0 - axes[c.i as usize].dot(axes[c.j as usize]).powi(2) < 0.01).count();
    assert!(parallel > 5 && nearly > parallel + 20, "parallel {parallel}, nearly parallel {nearly} of {}", touching.len());
    same_under_every_law(&state);
}

#[test]
fn lanes_and_scalar_pass_agree_to_the_bit_on_crossing_backbones() {
    // two rods through one centre (r = 0: the normal from n_i x n_j), a third across both
    let shape = Shape::with_aspect_ratio(1.0, 5.0);
    let c = Configuration {
        bx: LeesEdwardsBox::cubic(30.0),
        shapes: vec![shape; 3],
        positions: vec![Vec3::new(10.0, 10.0, 10.0), Vec3::new(10.0, 10.0, 10.0), Vec3::new(10.3, 10.2, 10.5)],
        axes: vec![Vec3::X, Vec3::Y, Vec3::new(0.6, 0.0, 0.8)],
    };
    let state = with_random_velocities(
        CpuBackend::new(c, ContactParameters::standard(0.5), CpuOptions::default()).unwrap().export_state(),
        1e-3,
        5,
    );
    let (mut scalar, mut lanes) = (backend(&state, PairKernel::Scalar, 1), backend(&state, PairKernel::Lanes, 1));
    for _ in 0..4 {
        scalar.advance(10).unwrap();
        lanes.advance(10).unwrap();
        assert!(same_bits(&scalar.export_state(), &lanes.export_state()));
    }
}
