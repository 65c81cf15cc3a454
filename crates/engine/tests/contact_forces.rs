//! The normal forces and cap contacts of a state (`contact_forces`), on hand-made configurations whose
//! answers are known: which rods touch with their own caps, the mean and median normal force, the virial
//! check and the affine tangential displacement per strain.

use rodpack_engine::boundary::LeesEdwardsBox;
use rodpack_engine::contact_forces::contact_forces;
use rodpack_engine::prelude::*;

const ROD: Shape = Shape { diameter: 1.0, length: 4.0, mass: 1.0 };

/// Rod 0 along x (caps at x = 13 and 17); rods 1 and 2 along y touch its +x and its -x cap with their
/// sides, overlaps `d1`, `d2`; rod 3 along y crosses rod 0's middle from above, overlap `d3`. Rod 4 is free.
fn four_touching_rods(d1: Real, d2: Real, d3: Real) -> Configuration {
    Configuration {
        bx: LeesEdwardsBox::cubic(30.0),
        shapes: vec![ROD; 5],
        positions: vec![
            Vec3::new(15.0, 15.0, 15.0),
            Vec3::new(18.0 - d1, 15.0, 15.0),
            Vec3::new(12.0 + d2, 15.0, 15.0),
            Vec3::new(15.3, 15.0, 16.0 - d3),
            Vec3::new(5.0, 5.0, 5.0),
        ],
        axes: vec![Vec3::X, Vec3::Y, Vec3::Y, Vec3::Y, Vec3::Z],
    }
}

fn at_rest(c: Configuration) -> CpuBackend {
    CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default()).unwrap()
}

#[test]
fn a_rod_counts_for_its_own_caps_and_its_side_partners_do_not() {
    let c = four_touching_rods(0.02, 0.03, 0.05);
    let b = at_rest(c.clone());
    let f = contact_forces(&b.export_state());
    assert_eq!(f.contacts, 3);
    // rod 0 has both caps in contacts; rods 1, 2, 3 touch with their sides; rod 4 touches nothing
    assert_eq!((f.one_cap_rod_fraction, f.both_caps_rod_fraction), (1.0 / 5.0, 1.0 / 5.0));
    // today's end_contact_rod_fraction counts the side partners of the end contacts too
    assert_eq!(b.observe().end_contact_rod_fraction, 3.0 / 5.0);
    // one cap only: move rod 2 away
    let mut c = c;
    c.positions[2].x -= 0.5;
    let f = contact_forces(&at_rest(c).export_state());
    assert_eq!(f.contacts, 2);
    assert_eq!((f.one_cap_rod_fraction, f.both_caps_rod_fraction), (1.0 / 5.0, 0.0));
}

#[test]
fn mean_and_median_normal_force_are_those_of_k_n_delta() {
    let (d1, d2, d3) = (0.02, 0.03, 0.08);
    let mut c = four_touching_rods(d1, d2, d3);
    let b = at_rest(c.clone());
    let f = contact_forces(&b.export_state());
    // k_n = 1: |F_n| = delta
    assert!((f.mean_normal_force - (d1 + d2 + d3) / 3.0).abs() < 1e-15, "{}", f.mean_normal_force);
    assert!((f.median_normal_force - d2).abs() < 1e-15, "{}", f.median_normal_force);
    // the per-sample mean is the same number
    assert!((b.observe().mean_normal_force - f.mean_normal_force).abs() < 1e-15);
    // the branch along the normal: 3 - d1 and 3 - d2 for the cap contacts (along x), 1 - d3 for rod 3 (along z)
    let branch = ((3.0 - d1) + (3.0 - d2) + (1.0 - d3)) / 3.0;
    assert!((f.mean_branch_length - branch).abs() < 1e-14, "{}", f.mean_branch_length);
    // the virial pressure sum F.D / 3V: each contact's force lies along its branch
    let v = 30.0f64.powi(3);
    let p = (d1 * (3.0 - d1) + d2 * (3.0 - d2) + d3 * (1.0 - d3)) / (3.0 * v);
    assert!((f.pressure / p - 1.0).abs() < 1e-12, "{} vs {p}", f.pressure);
    assert!((f.pressure / b.observe().pressure - 1.0).abs() < 1e-12);
    assert!((f.pressure_from_mean_force - 3.0 * f.mean_normal_force * branch / (3.0 * v)).abs() < 1e-18);
    // an even count: the mean of the two middle forces
    c.positions[3].z += 0.5;
    let f = contact_forces(&at_rest(c).export_state());
    assert!((f.median_normal_force - 0.5 * (d1 + d2)).abs() < 1e-15, "{}", f.median_normal_force);
}

#[test]
fn the_affine_tangential_displacement_is_the_branch_height_times_the_sheared_direction_off_the_normal() {
    // every branch of the four rods lies in the y = 15 plane (D_y = 0): the affine motion gamma D_y x is nil
    assert_eq!(contact_forces(&at_rest(four_touching_rods(0.02, 0.03, 0.05)).export_state()).affine_tangential_per_strain, 0.0);
    // two rods one above the other in y, touching side to side: normal y, branch D_y = -(1 - delta);
    // the affine motion gamma D_y x is all tangential
    let delta = 0.04;
    let c = Configuration {
        bx: LeesEdwardsBox::cubic(30.0),
        shapes: vec![ROD; 2],
        positions: vec![Vec3::new(15.0, 15.0, 15.0), Vec3::new(15.0, 16.0 - delta, 15.0)],
        axes: vec![Vec3::X, Vec3::Z],
    };
    let f = contact_forces(&at_rest(c).export_state());
    assert_eq!(f.contacts, 1);
    assert!((f.affine_tangential_per_strain - (1.0 - delta)).abs() < 1e-14, "{}", f.affine_tangential_per_strain);
    assert_eq!((f.one_cap_rod_fraction, f.both_caps_rod_fraction), (0.0, 0.0));
}

#[test]
fn a_state_without_contacts_has_zero_forces() {
    assert_eq!(contact_forces(&at_rest(four_touching_rods(-0.1, -0.1, -0.1)).export_state()), Default::default());
}
