//! The contact network read off a state: analytic contact points and forces for two rods, and, for a
//! sheared frictional packing, forces that add up to each rod's total force.

mod common;
use common::*;
use rodpack_engine::contact_network::contact_network;
use rodpack_engine::prelude::*;

const ROD: Shape = Shape { diameter: 1.0, length: 4.0, mass: 1.0 };

#[test]
fn off_centre_crossing_gives_the_contact_point_and_k_n_delta_along_the_normal() {
    let (delta, s0) = (0.02, 1.3);
    let r_i = Vec3::new(15.0 + s0, 15.0, 16.0 - delta);
    let b = two_rods(ROD, ROD, r_i, Vec3::X, Vec3::new(15.0, 15.0, 15.0), Vec3::Y, ContactParameters::elastic());
    let network = contact_network(&b.export_state());
    assert_eq!(network.len(), 1);
    let c = network[0];
    assert_eq!((c.i, c.j, c.sliding, c.is_end), (0, 1, false, false));
    // the lever arm y_ij = -s0 x - (d - delta)/2 z from the centre of i
    let point = r_i + Vec3::new(-s0, 0.0, -(1.0 - delta) / 2.0);
    assert!((c.point - point).max_abs() < 1e-13, "{:?} vs {point:?}", c.point);
    assert!((c.normal - Vec3::Z).max_abs() < 1e-15);
    assert!((c.overlap - delta).abs() < 1e-14);
    assert!((c.normal_force - Vec3::Z * delta).max_abs() < 1e-15);
    assert_eq!(c.tangential_force, Vec3::ZERO);
}

#[test]
fn rods_apart_have_no_contact() {
    let b = two_rods(ROD, ROD, Vec3::new(15.0, 15.0, 16.1), Vec3::X, Vec3::new(15.0, 15.0, 15.0), Vec3::Y, ContactParameters::elastic());
    assert!(contact_network(&b.export_state()).is_empty());
}

#[test]
fn contact_forces_of_a_sheared_frictional_packing_add_up_to_each_rods_force() {
    let (mut b, _) = relaxed_packing(150, 1.0, 0.76, 1, 1e-8);
    b.set_law(ContactParameters::standard(0.5)).unwrap();
    b.set_drive(Drive::Steady { rate: 1e-3 });
    b.advance(300).unwrap();
    let state = b.export_state();
    let network = contact_network(&state);
    assert!(network.len() > 20, "{} contacts", network.len());
    assert!(network.iter().any(|c| c.tangential_force.norm() > 0.0), "friction carries load after shearing");
    let mut total = vec![Vec3::ZERO; state.configuration.len()];
    let mut along = 0;
    // each record carries its contact's spring, as the state holds it
    let springs: std::collections::HashMap<_, _> = state.contacts.iter().filter(|e| e.in_contact).map(|e| ((e.i, e.j), e.spring)).collect();
    assert!(network.iter().any(|c| c.spring.norm() > 0.0));
    assert!(network.iter().all(|c| c.spring == springs[&(c.i, c.j)]));
    for c in &network {
        let f = c.normal_force + c.tangential_force;
        total[c.i as usize] += f;
        total[c.j as usize] -= f;
        // the tangential part lies across the normal; the normal part along it, but for nearly parallel rods,
        // whose elastic force is the gradient of the regularised distance (docs/model-notes.md): within 0.1 rad
        assert!(c.tangential_force.dot(c.normal).abs() <= 1e-12 * c.tangential_force.norm().max(1e-300));
        let sin = c.normal_force.cross(c.normal).norm() / c.normal_force.norm().max(1e-300);
        assert!(sin < 0.1, "normal force {sin} rad off the normal");
        along += (sin < 1e-12) as usize;
        // the contact point lies within both rods' reach: at most (d + l)/2 from each centre (minimum image)
        let bx = state.configuration.bx;
        for q in [c.i as usize, c.j as usize] {
            let s = state.configuration.shapes[q];
            let reach = bx.minimum_image(c.point - state.configuration.positions[q]).norm();
            assert!(reach <= 0.5 * (s.diameter + s.length) + 1e-12, "contact point {reach} from rod {q}");
        }
    }
    assert!(along * 10 >= network.len() * 8, "{along} of {} normal forces along the normal", network.len());
    let forces = b.forces().forces;
    for (q, (sum, f)) in total.iter().zip(&forces).enumerate() {
        assert!((*sum - *f).max_abs() < 1e-12, "rod {q}: contacts add to {sum:?}, the backend has {f:?}");
    }
}
