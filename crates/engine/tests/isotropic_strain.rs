//! `Backend::scale_box`, the isotropic compression step of the frictional preparation: the CPU backend's
//! in-place scaling against the default (the exported state scaled by `scale_to_cubic_box` and imported
//! again), and its neighbour table, kept across scalings, against one built from scratch.

mod common;
use common::*;
use rodpack_engine::isotropic_strain::scale_to_cubic_box;
use rodpack_engine::prelude::*;
use std::collections::BTreeMap;

/// Random rods of aspect ratio 2 at `phi` (overlapping: no relaxation), under a capped spring law.
fn frictional_start(phi: Real) -> CpuBackend {
    let c = random_configuration(200, 2.0, phi, 3, SKIN).unwrap();
    CpuBackend::new(c, ContactParameters::standard(0.5), CpuOptions::default()).unwrap()
}

/// The contacts of a state by pair: spring and force.
fn contacts(s: &SystemState) -> BTreeMap<(u32, u32), (Vec3, Vec3)> {
    s.contacts.iter().filter(|e| e.in_contact).map(|e| ((e.i, e.j), (e.spring, e.force))).collect()
}

fn agree(a: &SystemState, b: &SystemState, what: &str) {
    let (ca, cb) = (contacts(a), contacts(b));
    assert!(!ca.is_empty());
    assert_eq!(ca.keys().collect::<Vec<_>>(), cb.keys().collect::<Vec<_>>(), "{what}: the contacts differ");
    for (pair, (sa, fa)) in &ca {
        let (sb, fb) = cb[pair];
        assert!(
            (*sa - sb).max_abs() <= 1e-12 && (*fa - fb).max_abs() <= 1e-12,
            "{what}: pair {pair:?}: {sa:?} {fa:?} against {sb:?} {fb:?}"
        );
    }
    for (pa, pb) in a.configuration.positions.iter().zip(&b.configuration.positions) {
        assert!((*pa - *pb).max_abs() <= 1e-12, "{what}: {pa:?} against {pb:?}");
    }
    assert_eq!(a.configuration.bx, b.configuration.bx, "{what}");
}

#[test]
fn scaling_in_place_gives_the_springs_and_forces_of_scaling_the_exported_state() {
    let mut in_place = frictional_start(0.22);
    let mut by_import = frictional_start(0.22);
    let mut edge = in_place.export_state().configuration.bx.lengths.x;
    for k in 0..40 {
        edge *= 1.0 - 2e-3;
        in_place.scale_box(edge).unwrap();
        let mut s = by_import.export_state();
        scale_to_cubic_box(&mut s, edge).unwrap();
        by_import.import_state(&s).unwrap();
        by_import.set_law(by_import.law()).unwrap();
        // a few steps of dynamics between the scalings, as the preparation makes
        if k % 10 == 9 {
            in_place.advance(3).unwrap();
            by_import.advance(3).unwrap();
        }
    }
    let (a, b) = (in_place.export_state(), by_import.export_state());
    assert!(a.contacts.iter().any(|e| e.in_contact && e.spring.norm() > 1e-4), "the compression loads springs");
    agree(&a, &b, "after 40 scalings");
    // the table was kept: fewer builds than scalings
    assert!(in_place.counters().neighbour_builds < 20, "{} builds", in_place.counters().neighbour_builds);
}

#[test]
fn a_table_kept_across_a_large_compression_finds_every_contact_a_new_table_finds() {
    // 25 % of linear strain with no dynamics: the skin is used up by the scaling alone, which the rebuild
    // rule must count (without it no rod moves and the table would never be rebuilt)
    let mut b = frictional_start(0.12);
    let start = b.export_state();
    let mut edge = start.configuration.bx.lengths.x;
    let builds = b.counters().neighbour_builds;
    for _ in 0..50 {
        edge *= 1.0 - 5e-3;
        b.scale_box(edge).unwrap();
    }
    assert!(b.counters().neighbour_builds > builds, "the scaling used up the skin");
    let kept = b.export_state();
    // a new table, and the law evaluated on it (an import restores the saved contacts as they were)
    let mut fresh = CpuBackend::from_state(&kept, CpuOptions::default()).unwrap();
    fresh.set_law(fresh.law()).unwrap();
    let fresh = fresh.export_state();
    assert!(contacts(&kept).len() > contacts(&start).len(), "the compression made contacts");
    agree(&kept, &fresh, "against a new table");
}

#[test]
fn scaling_refuses_a_box_the_rule_forbids() {
    let mut b = frictional_start(0.22);
    let e = b.scale_box(3.0).unwrap_err().to_string();
    assert!(e.contains("box"), "{e}");
}
