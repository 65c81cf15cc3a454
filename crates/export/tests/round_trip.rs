//! Every format reads back what it writes, and the cell it writes has the Lees-Edwards images.

use rodpack_engine::contact_network::contact_network;
use rodpack_engine::prelude::*;
use rodpack_export::{gsd, xyz, Frame};

/// A small frictional packing sheared to strain 0.37 (so the cell is tilted), with contacts carrying
/// normal and tangential forces.
fn sheared_state() -> SystemState {
    let mut c = random_configuration(150, 1.0, 0.76, 7, DEFAULT_SKIN).unwrap();
    c.bx.strain = 0.37;
    let mut b = CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default()).unwrap();
    b.minimise(&FireOptions { force_tolerance: 1e-8, max_iterations: 50_000, ..Default::default() }).unwrap();
    b.set_law(ContactParameters::standard(0.5)).unwrap();
    b.set_drive(Drive::Steady { rate: 1e-3 });
    b.advance(200).unwrap();
    b.export_state()
}

fn text(write: impl FnOnce(&mut Vec<u8>) -> std::io::Result<()>) -> String {
    let mut out = Vec::new();
    write(&mut out).unwrap();
    String::from_utf8(out).unwrap()
}

#[test]
fn extended_xyz_reads_back_bit_for_bit() {
    let state = sheared_state();
    let frame = Frame::of(&state);
    assert!(frame.contacts.len() > 10 && frame.contacts.iter().any(|c| c.tangential_force.norm() > 0.0));
    assert!(frame.tilt != 0.0);
    let rods = xyz::read_rods(&text(|w| xyz::write_rods(w, &frame, "job=abc"))).unwrap();
    let written = text(|w| xyz::write_contacts(w, &frame, ""));
    let contacts = xyz::read_contacts(&written).unwrap();
    assert_eq!(rods.positions, frame.positions);
    assert_eq!(rods.axes, frame.axes);
    assert_eq!((rods.edges, rods.tilt, rods.strain, rods.time, rods.step), (frame.edges, frame.tilt, frame.strain, frame.time, frame.step));
    assert_eq!((&rods.types, &rods.type_ids, &rods.masses), (&frame.types, &frame.type_ids, &frame.masses));
    // everything but the springs, which this format drops and says so
    assert!(written.lines().nth(1).unwrap().ends_with(xyz::SPRINGS_DROPPED), "{}", written.lines().nth(1).unwrap());
    let without_springs: Vec<_> =
        frame.contacts.iter().map(|c| rodpack_engine::contact_network::ContactRecord { spring: Vec3::ZERO, ..*c }).collect();
    assert_eq!(contacts, without_springs);
}

#[test]
fn a_frame_gives_back_the_configuration_it_came_from() {
    let state = sheared_state();
    let c = &state.configuration;
    let back = Frame::of(&state).configuration().unwrap();
    assert_eq!((back.bx, &back.shapes, &back.axes), (c.bx, &c.shapes, &c.axes));
    for (p, q) in back.positions.iter().zip(&c.positions) {
        assert!(c.bx.minimum_image(*p - *q).max_abs() < 1e-12, "{p:?} vs {q:?}");
    }
    // and the contact network of the rebuilt state is the same pairs
    let rebuilt = CpuBackend::new(back, ContactParameters::elastic(), CpuOptions::default()).unwrap().export_state();
    let pairs = |s: &SystemState| contact_network(s).iter().map(|c| (c.i, c.j)).collect::<Vec<_>>();
    assert_eq!(pairs(&rebuilt), pairs(&state));
}

#[test]
fn the_tilted_cell_has_the_lees_edwards_images() {
    let state = sheared_state();
    let frame = Frame::of(&state);
    let bx = state.configuration.bx;
    let [a, b, c] = frame.cell();
    // the nearest image in the triclinic lattice of the frame against the engine's minimum image
    let nearest = |mut d: Vec3| {
        d -= b * (d.y / b.y).round();
        d -= a * (d.x / a.x).round();
        d -= c * (d.z / c.z).round();
        d
    };
    let n = frame.positions.len();
    for i in 0..n {
        // the frame is inside its cell: fractional coordinates in [-1/2, 1/2)
        let p = frame.positions[i];
        let s = [(p.x - frame.tilt * p.y / b.y) / a.x, p.y / b.y, p.z / c.z];
        assert!(s.iter().all(|s| (-0.5..0.5).contains(s)), "rod {i} at {s:?}");
        for j in 0..i {
            let engine = bx.minimum_image(state.configuration.positions[i] - state.configuration.positions[j]);
            let viewer = nearest(frame.positions[i] - frame.positions[j]);
            assert!((engine - viewer).max_abs() < 1e-9, "pair {i} {j}: {engine:?} vs {viewer:?}");
        }
    }
    // each contact point lies within reach of its rods in the frame too
    for k in &frame.contacts {
        for q in [k.i as usize, k.j as usize] {
            let s = frame.shape(q);
            assert!(nearest(k.point - frame.positions[q]).norm() <= 0.5 * (s.diameter + s.length) + 1e-9);
        }
    }
}

#[test]
fn gsd_reads_back_to_single_precision_and_keeps_the_contacts_exactly() {
    let state = sheared_state();
    let frame = Frame::of(&state);
    let bytes = gsd::to_bytes(&frame, "rodpack test");
    let back = gsd::read_frame(&bytes).unwrap();
    let tol = 1e-6 * frame.edges.max_abs();
    assert!((back.edges - frame.edges).max_abs() < tol && (back.tilt - frame.tilt).abs() < tol);
    assert_eq!(back.strain, frame.strain);
    for (p, q) in back.positions.iter().zip(&frame.positions) {
        assert!((*p - *q).max_abs() < tol);
    }
    for (p, q) in back.axes.iter().zip(&frame.axes) {
        assert!((*p - *q).max_abs() < 1e-6);
    }
    assert_eq!((&back.types, &back.type_ids), (&frame.types, &frame.type_ids));
    // the contacts, the springs of the contact history with them
    assert!(frame.contacts.iter().any(|c| c.spring.norm() > 0.0));
    assert_eq!(back.contacts, frame.contacts);
    // the chunks a HOOMD reader expects, with their shapes
    let chunks = gsd::read_chunks(&bytes).unwrap();
    let n = frame.positions.len() as u64;
    assert_eq!((chunks["particles/position"].1, chunks["particles/position"].2), (n, 3));
    assert_eq!(chunks["particles/orientation"].2, 4);
    assert_eq!(chunks["bonds/group"].1, frame.contacts.len() as u64);
}

#[test]
fn a_frame_without_contacts_has_no_bonds() {
    let c = random_configuration(150, 1.0, 0.05, 2, DEFAULT_SKIN).unwrap();
    let frame = Frame::of_configuration(&c);
    let back = gsd::read_frame(&gsd::to_bytes(&frame, "t")).unwrap();
    assert!(back.contacts.is_empty());
    assert_eq!(back.positions.len(), 150);
}

#[test]
fn cells_that_are_not_lees_edwards_cells_are_refused() {
    let text = "1\nLattice=\"10 0 0 0 10 1 0 0 10\" Properties=pos:R:3:radius:R:1:length:R:1:axis:R:3\n0 0 0 0.5 2 0 0 1\n";
    let e = xyz::read_rods(text).unwrap_err().to_string();
    assert!(e.contains("not a Lees-Edwards cell"), "{e}");
    // a tilt that is not the strain's offset
    let text = "1\nLattice=\"10 0 0 1 10 0 0 0 10\" Properties=pos:R:3:radius:R:1:length:R:1:axis:R:3 strain=0.5\n0 0 0 0.5 2 0 0 1\n";
    let e = xyz::read_rods(text).unwrap().configuration().unwrap_err().to_string();
    assert!(e.contains("is not the Lees-Edwards offset"), "{e}");
    assert!(gsd::read_frame(b"not a gsd file at all, not even close to 256 bytes").is_err());
}
