//! Analytic two-body cases: forces, torques, lever arms, end contacts, friction loading and sliding,
//! Lees-Edwards images.

mod common;
use common::*;
use rodpack_engine::boundary::LeesEdwardsBox;
use rodpack_engine::contact::{contact_geometry, evaluate_pair, Body, CappedSpring, ContactParameters};
use rodpack_engine::prelude::*;

const ROD: Shape = Shape { diameter: 1.0, length: 4.0, mass: 1.0 };

#[test]
fn crossed_rods_side_contact_pushes_with_k_n_delta_along_the_normal() {
    let delta = 0.01;
    let b = two_rods(
        ROD,
        ROD,
        Vec3::new(15.0, 15.0, 16.0 - delta),
        Vec3::X,
        Vec3::new(15.0, 15.0, 15.0),
        Vec3::Y,
        ContactParameters::elastic(),
    );
    let f = b.forces();
    assert!((f.forces[0] - Vec3::Z * delta).max_abs() < 1e-14, "{:?}", f.forces[0]);
    assert_eq!(f.forces[1], -f.forces[0]);
    // contact at both centres: no torque
    assert!(f.torques[0].max_abs() < 1e-15 && f.torques[1].max_abs() < 1e-15);
    let o = b.observe();
    assert_eq!(o.contacts, 1);
    assert_eq!((o.end_contact_fraction, o.end_contact_rod_fraction), (0.0, 0.0));
    assert!((o.energies.normal - 0.5 * delta * delta).abs() < 1e-17);
}

#[test]
fn off_centre_contact_gives_the_torque_of_the_lever_arm() {
    let (delta, s0) = (0.02, 1.3);
    // i shifted along its own axis: the contact sits at s_i = -s0 on i
    let b = two_rods(
        ROD,
        ROD,
        Vec3::new(15.0 + s0, 15.0, 16.0 - delta),
        Vec3::X,
        Vec3::new(15.0, 15.0, 15.0),
        Vec3::Y,
        ContactParameters::elastic(),
    );
    let f = b.forces();
    let force = Vec3::Z * delta;
    assert!((f.forces[0] - force).max_abs() < 1e-14);
    // tau_i = y_ij x F with y_ij = -s0 x - (d - delta)/2 z
    let expect = Vec3::new(-s0, 0.0, -(1.0 - delta) / 2.0).cross(force);
    assert!((f.torques[0] - expect).max_abs() < 1e-14, "{:?} vs {expect:?}", f.torques[0]);
    assert!((expect - Vec3::Y * (s0 * delta)).max_abs() < 1e-15);
    assert!(f.torques[1].max_abs() < 1e-15);
}

#[test]
fn lever_arms_meet_at_one_point_for_unequal_sizes() {
    let big = Shape { diameter: 1.4, length: 5.6, mass: 1.0 };
    let n_i = Vec3::new(1.0, 0.3, 0.2).normalized();
    let n_j = Vec3::new(-0.2, 1.0, 0.4).normalized();
    let body = |p: Vec3, n: Vec3, s: &Shape| Body {
        position: p,
        axis: n,
        half_length: 0.5 * s.length,
        diameter: s.diameter,
        velocity: Vec3::ZERO,
        angular_velocity: Vec3::ZERO,
    };
    let bx = LeesEdwardsBox::cubic(30.0);
    let (ri, rj) = (Vec3::new(15.7, 15.2, 16.0), Vec3::new(15.0, 15.0, 15.0));
    let g = contact_geometry(&bx, 0.0, &body(ri, n_i, &ROD), &body(rj, n_j, &big)).expect("contact");
    let pi = ri + g.lever_i;
    let pj = rj + g.lever_j;
    assert!((pi - pj).max_abs() < 1e-14, "{pi:?} {pj:?}");
    // the point sits on the line of centres of the two surfaces, (d_i - delta)/2 from i's backbone
    assert!(g.overlap > 0.0 && !g.is_end);
}

#[test]
fn rod_end_on_the_side_of_another_is_an_end_contact() {
    let delta = 0.05;
    // i stands on j: i along z, its lower end (at z = 15 + 1 - delta - ... ) touching j's side
    let zc = 15.0 + 2.0 + 1.0 - delta; // centre of i: half length 2 above the contact, d=1 between backbones
    let b = two_rods(ROD, ROD, Vec3::new(15.5, 15.0, zc), Vec3::Z, Vec3::new(15.0, 15.0, 15.0), Vec3::X, ContactParameters::elastic());
    let o = b.observe();
    assert_eq!(o.contacts, 1);
    assert_eq!(o.end_contact_fraction, 1.0);
    assert!((b.forces().forces[0] - Vec3::Z * delta).max_abs() < 1e-13);
    assert!((o.shear_stress_end - o.shear_stress).abs() < 1e-18 && o.shear_stress_side == 0.0);
}

#[test]
fn both_rods_of_an_end_contact_count_as_rods_in_end_contacts() {
    // i stands on j's side (an end contact); k crosses j side on side below it
    let delta = 0.05;
    let c = Configuration {
        bx: LeesEdwardsBox::cubic(30.0),
        shapes: vec![ROD; 3],
        positions: vec![Vec3::new(15.5, 15.0, 18.0 - delta), Vec3::new(15.0, 15.0, 15.0), Vec3::new(13.5, 15.0, 14.0 + delta)],
        axes: vec![Vec3::Z, Vec3::X, Vec3::Y],
    };
    let o = CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default()).unwrap().observe();
    assert_eq!(o.contacts, 2);
    assert_eq!(o.end_contact_fraction, 0.5);
    assert_eq!(o.end_contact_rod_fraction, 2.0 / 3.0);
}

#[test]
fn kinetic_stress_of_two_free_rods_is_their_momentum_flux() {
    let mut b = two_rods(ROD, ROD, Vec3::new(5.0, 5.0, 5.0), Vec3::X, Vec3::new(20.0, 20.0, 20.0), Vec3::Y, ContactParameters::elastic());
    let mut s = b.export_state();
    s.velocities = vec![Vec3::new(1.0, 2.0, 0.0), Vec3::new(-1.0, 0.5, 3.0)];
    b.import_state(&s).unwrap();
    let (o, v) = (b.observe(), 30.0 * 30.0 * 30.0);
    // K_xy = (1/V) sum m u_x u_y = (2 - 0.5) / V; tr K / 3 = sum m u^2 / 3V
    assert!((o.kinetic_shear_stress() + 1.5 / v).abs() < 1e-18, "{}", o.kinetic_shear_stress());
    assert!((o.kinetic_pressure() - 15.25 / (3.0 * v)).abs() < 1e-18, "{}", o.kinetic_pressure());
    assert_eq!(o.shear_stress, 0.0);
}

/// Rod i pressed on rod j with a fixed overlap and dragged sideways at constant speed: the tangential force
/// is `k_t` times the displacement until it reaches `mu |F_n|`, then stays at `mu |F_n|`, and the Coulomb
/// dissipation is the work done minus the spring energy.
#[test]
fn dragged_rod_loads_the_spring_then_slides_at_the_coulomb_limit() {
    let law = ContactParameters { k_n: 1.0, k_t: 2.0 / 7.0, c_n: 0.0, c_t: 0.0, mu: 0.3 };
    let bx = LeesEdwardsBox::cubic(30.0);
    let (delta, v, dt) = (0.02, 1e-3, 0.01);
    let f_n = law.k_n * delta;
    let slip = law.mu * f_n / law.k_t; // displacement at which sliding starts
    let j = Body {
        position: Vec3::new(15.0, 15.0, 15.0),
        axis: Vec3::Y,
        half_length: 2.0,
        diameter: 1.0,
        velocity: Vec3::ZERO,
        angular_velocity: Vec3::ZERO,
    };
    let mut i = Body { position: Vec3::new(15.0, 15.0, 16.0 - delta), axis: Vec3::X, velocity: Vec3::new(v, 0.0, 0.0), ..j };
    let mut spring = Vec3::ZERO;
    let (mut work, mut coulomb, mut f_prev) = (0.0, 0.0, 0.0);
    let steps = (3.0 * slip / (v * dt)) as usize;
    let mut slid_at = None;
    for step in 1..=steps {
        i.position.x += v * dt;
        let r = evaluate_pair::<CappedSpring, false>(&law, &bx, 0.0, &i, &j, 0.0, dt, &mut spring);
        let ft = r.tangential_force.x;
        let displacement = step as Real * v * dt;
        if r.sliding {
            slid_at.get_or_insert(displacement);
            assert!((ft.abs() - law.mu * f_n).abs() < 1e-15, "sliding force {ft}");
        } else {
            assert!((ft + law.k_t * displacement).abs() < 1e-12 * slip, "elastic force {ft} at {displacement}");
        }
        // the drive does work against the tangential force (trapezoid in displacement)
        work -= 0.5 * (ft + f_prev) * v * dt;
        f_prev = ft;
        coulomb += r.coulomb_loss;
        assert!((r.force.z - f_n).abs() < 1e-15);
    }
    let slid_at = slid_at.expect("never slid");
    assert!((slid_at - slip).abs() <= v * dt * 1.000001, "slid at {slid_at}, expected {slip}");
    let spring_energy = 0.5 * law.k_t * spring.norm2();
    assert!(coulomb > 0.0);
    let rel = (coulomb - (work - spring_energy)).abs() / work;
    // per sliding step the discrete loss exceeds the trapezoid work by k_t (v dt)^2 / 2: relative v dt / (2 slip)
    assert!(rel < v * dt / slip, "Coulomb {coulomb} vs work - spring {}: {rel}", work - spring_energy);
}

/// The same pair of rods, once inside the box and once straddling the y faces, under shear with the offset
/// wrapped many times: the same forces and the same motion.
#[test]
fn a_pair_across_the_lees_edwards_boundary_feels_what_it_feels_inside() {
    let law = ContactParameters::standard(0.4);
    let edge = 30.0;
    let run = |ri: Vec3, rj: Vec3, strain: Real| {
        let mut bx = LeesEdwardsBox::cubic(edge);
        bx.strain = strain;
        let c = Configuration {
            bx,
            shapes: vec![ROD, ROD],
            positions: vec![ri, rj],
            axes: vec![Vec3::X, Vec3::new(0.1, 0.2, 1.0).normalized()],
        };
        let mut b = CpuBackend::new(c, law, CpuOptions::default()).unwrap();
        let mut s = b.export_state();
        s.velocities = vec![Vec3::new(1e-3, -2e-3, 0.5e-3), Vec3::new(-1e-3, 1e-3, 0.0)];
        s.angular_momenta = vec![Vec3::new(0.0, 1e-3, 0.0), Vec3::new(0.0, 0.0, -1e-3)];
        b.import_state(&s).unwrap();
        b.set_drive(Drive::Steady { rate: 1e-2 });
        b.advance(50).unwrap();
        (b.forces(), b.observe())
    };
    let d = Vec3::new(0.2, 0.97, 0.1); // i above j, overlapping
    let inside = run(Vec3::new(10.0, 15.0, 12.0) + d, Vec3::new(10.0, 15.0, 12.0), 0.0);
    // j just below the top face, i's image across it; strain 13.37: the offset has wrapped many times
    let strain = 13.37;
    let mut bx = LeesEdwardsBox::cubic(edge);
    bx.strain = strain;
    let rj = Vec3::new(10.0, edge - 0.5, 12.0);
    let ri = bx.wrap(rj + d).position;
    assert!(ri.y < 1.0, "i should have been wrapped to the bottom");
    let across = run(ri, rj, strain);
    assert_eq!(inside.1.contacts, 1);
    assert_eq!(across.1.contacts, 1);
    for k in 0..2 {
        assert!((inside.0.forces[k] - across.0.forces[k]).max_abs() < 1e-11, "{:?} {:?}", inside.0.forces[k], across.0.forces[k]);
        assert!((inside.0.torques[k] - across.0.torques[k]).max_abs() < 1e-11);
    }
    assert!((inside.1.shear_stress - across.1.shear_stress).abs() < 1e-14);
    assert!((inside.1.energies.work - across.1.energies.work).abs() < 1e-14);
}

/// Two crossed rods pressed together (overlap `delta`, normal along y) and sheared by affine strain steps
/// alone, the zero-rate loading of the frictional `quasistatic`: the spring advances by the relative
/// displacement of the contact points each shift makes, so the tangential force is `k_t` times it until it
/// reaches `mu F_n`, then the contact slides at `mu F_n`. The dashpots play no role (the law's are on and
/// change nothing), the normal force stays `k_n delta`, and the work of the imposed strain splits into the
/// spring's energy (stick) and the Coulomb loss (slip): exactly over every step that only sticks or only
/// slides. Over the step in which the spring reaches the cap (here at its very end) the engine's rule (the
/// capped force times the whole displacement, less the spring's gain, as in the dynamics) counts
/// `(mu F_n - F_before)^2 / (2 k_t)` more loss than the exact split, second order in the step; the test
/// pins that too.
#[test]
fn crossed_rods_sheared_by_affine_steps_stick_with_k_t_then_slide_at_mu_f_n() {
    let (delta, mu) = (0.01, 0.1);
    let law = ContactParameters::standard(mu);
    // j above i by d - delta; an affine step moves j by d_gamma (d - delta) along x, along i's axis
    let gap = 1.0 - delta;
    let b_i = Vec3::new(15.0, 15.0, 15.0);
    let mut b = two_rods(ROD, ROD, b_i, Vec3::X, b_i + Vec3::Y * gap, Vec3::Z, law);
    b.mark_reference();
    let (f_n, cap) = (law.k_n * delta, mu * law.k_n * delta);
    let gamma_slide = cap / (law.k_t * gap);
    let d_gamma = gamma_slide / 10.0;
    let mut gamma = 0.0;
    for step in 1..=30 {
        b.apply_affine_strain(d_gamma);
        gamma += d_gamma;
        let f = b.forces().forces[1];
        let tangential = (law.k_t * gamma * gap).min(cap);
        // j is pushed back against the shift and up along the normal
        assert!((f.x + tangential).abs() < 1e-14 * cap.max(1.0) + 1e-15, "step {step}: F_x {} against {}", f.x, -tangential);
        assert!((f.y - f_n).abs() < 1e-14, "step {step}: F_y {}", f.y);
        assert!(f.z.abs() < 1e-15);
        let o = b.observe();
        let e = o.energies;
        assert!((e.tangential - 0.5 * tangential * tangential / law.k_t).abs() < 1e-15, "step {step}: {e:?}");
        let slid = (gamma - gamma_slide).max(0.0) * gap;
        // the transition step's excess: the spring stood at 0.9 of the cap before it
        let excess = if step >= 10 { (0.1 * cap).powi(2) / (2.0 * law.k_t) } else { 0.0 };
        let loss = cap * slid + excess;
        assert!((e.coulomb_dissipation - loss).abs() < 1e-9 * loss.max(1e-12), "step {step}: {} against {loss}", e.coulomb_dissipation);
        // the work of the imposed strain is the spring's energy and the slip's loss, nothing else
        assert!((e.work + excess - (e.tangential + e.coulomb_dissipation)).abs() < 1e-15, "step {step}: {e:?}");
        assert!(e.viscous_dissipation == 0.0 && e.normal > 0.0);
    }
}
