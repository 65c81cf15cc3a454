//! The GPU backend against the CPU reference at the level of single force evaluations and short runs, for
//! every variant of the contact law, and the GPU's own machinery (row overflow). The protocols' parity is
//! in `rodpack-protocols/tests/gpu_parity.rs`; the shared physics suite in `packing_physics.rs`.
//!
//! Needs an adapter with SHADER_F64 (Mesa lavapipe in CI); without one the GPU tests are reported as
//! ignored, with the reason, and under `RODPACK_REQUIRE_GPU=1` (set by `scripts/test`) they fail (the
//! harness: `common/harness.rs`).

mod common;
use common::*;
use rodpack_engine::gpu::{GpuBackend, GpuOptions};
use rodpack_engine::neighbour::{brute_force_pairs, NeighbourList, Segment};
use rodpack_engine::prelude::*;

fn dense(law: ContactParameters) -> SystemState {
    let c = random_configuration(300, 2.0, 0.45, 11, SKIN).unwrap();
    with_random_velocities(at_rest(c, law), 1e-2, 3)
}

fn largest(v: &[Vec3]) -> Real {
    v.iter().map(|x| x.max_abs()).fold(0.0, Real::max)
}

fn worst_difference(a: &[Vec3], b: &[Vec3]) -> Real {
    a.iter().zip(b).map(|(x, y)| (*x - *y).max_abs()).fold(0.0, Real::max)
}

fn every_law_variant_gives_the_cpu_forces_under_shear() {
    for law in [
        ContactParameters::elastic(),
        ContactParameters::standard(0.0),
        ContactParameters::standard(0.5),
        ContactParameters::standard(Real::INFINITY),
    ] {
        let s = dense(law);
        let mut cpu = CpuBackend::from_state(&s, CpuOptions::default()).unwrap();
        let mut gpu = GpuBackend::from_state(&s, GpuOptions::default()).unwrap();
        for b in [&mut cpu as &mut dyn Backend, &mut gpu] {
            b.set_drive(Drive::Steady { rate: 1e-2 });
            b.mark_reference();
            b.advance(40).unwrap();
        }
        let (fa, fb) = (cpu.forces(), gpu.forces());
        let (df, dt) = (
            worst_difference(&fa.forces, &fb.forces) / largest(&fa.forces),
            worst_difference(&fa.torques, &fb.torques) / largest(&fa.torques),
        );
        let (sa, sb) = (cpu.export_state(), gpu.export_state());
        let dx = worst_difference(&sa.configuration.positions, &sb.configuration.positions);
        let dn = worst_difference(&sa.configuration.axes, &sb.configuration.axes);
        eprintln!("{:?}: forces {df:.1e}, torques {dt:.1e} of the largest; positions {dx:.1e}, axes {dn:.1e}", law.kind().unwrap());
        assert!(df < 1e-10 && dt < 1e-10 && dx < 1e-12 && dn < 1e-12);
        assert_eq!(sa.y_images, sb.y_images);
        assert_eq!(sa.contacts.len(), sb.contacts.len());
        let springs = sa.contacts.iter().zip(&sb.contacts).map(|(x, y)| (x.spring - y.spring).max_abs()).fold(0.0, Real::max);
        assert!(springs < 1e-12, "springs differ by {springs:e}");
        let (oa, ob) = (cpu.observe(), gpu.observe());
        assert_eq!(
            (oa.contacts, oa.sliding_contacts, oa.reference_contacts_remaining),
            (ob.contacts, ob.sliding_contacts, ob.reference_contacts_remaining)
        );
    }
}

fn a_row_overflow_grows_the_table_and_changes_nothing() {
    let s = dense(ContactParameters::standard(0.5));
    let run = |row_slack| {
        let mut b = GpuBackend::from_state(&s, GpuOptions { row_slack, ..Default::default() }).unwrap();
        b.set_drive(Drive::Steady { rate: 5e-2 });
        b.advance(150).unwrap();
        (b.export_state(), b.counters())
    };
    let ((roomy, c0), (tight, c1)) = (run((1.5, 8)), run((1.0, 0)));
    eprintln!("table grows: roomy {}, tight {}", c0.table_grows, c1.table_grows);
    assert_eq!(c0.table_grows, 0);
    assert!(c1.table_grows > 0, "rows filled to capacity should have overflowed");
    assert!(same_bits(&roomy, &tight));
}

fn a_request_for_an_adapter_that_does_not_exist_is_refused_with_the_list() {
    let c = random_configuration(100, 2.0, 0.3, 1, SKIN).unwrap();
    let options = GpuOptions { adapter: Some("no such adapter".into()), ..Default::default() };
    let err = GpuBackend::new(c, ContactParameters::elastic(), options).err().expect("refused");
    let msg = err.to_string();
    assert!(msg.contains("SHADER_F64") && msg.contains("no such adapter") && msg.contains("--backend cpu"), "{msg}");
}

/// The device's cell-list build lists exactly the pairs within `d_ij + skin` (the O(N^2) oracle's, on the
/// device's own positions), across Lees-Edwards faces at large strains (offsets of many box lengths, both
/// signs), for spheres (many cells) and rods (few cells); and the forces are the CPU's.
fn the_device_neighbour_build_misses_no_pair_across_sheared_faces() {
    for (alpha, phi, n) in [(0.0, 0.5, 400), (2.0, 0.45, 300), (4.0, 0.3, 300)] {
        for strain in [0.37, 1.7, -2.45, 13.1] {
            let mut c = random_configuration(n, alpha, phi, 17, SKIN).unwrap();
            c.bx.strain = strain;
            let s = with_random_velocities(at_rest(c, ContactParameters::standard(0.5)), 1e-3, 4);
            let mut cpu = CpuBackend::from_state(&s, CpuOptions::default()).unwrap();
            let options = GpuOptions { numerics: NumericsOptions { rebuild_every_step: true, ..Default::default() }, ..Default::default() };
            let mut gpu = GpuBackend::from_state(&s, options).unwrap();
            cpu.advance(3).unwrap();
            gpu.advance(3).unwrap();
            assert!(gpu.counters().neighbour_builds >= 3);
            // built at every step: the rows are those of the final positions
            let rows = gpu.device_neighbour_rows();
            let listed: Vec<(u32, u32)> =
                rows.iter().enumerate().flat_map(|(i, r)| r.iter().filter(move |&&j| j > i as u32).map(move |&j| (i as u32, j))).collect();
            let mirrored = rows.iter().enumerate().all(|(i, r)| r.iter().all(|&j| rows[j as usize].contains(&(i as u32))));
            assert!(mirrored && rows.iter().all(|r| r.is_sorted_by(|a, b| a < b)), "rows are both-way and ascending");
            let st = gpu.export_state();
            let segments: Vec<Segment> = (0..n)
                .map(|i| Segment {
                    centre: st.configuration.positions[i],
                    axis: st.configuration.axes[i],
                    half_length: 0.5 * st.configuration.shapes[i].length,
                    diameter: st.configuration.shapes[i].diameter,
                })
                .collect();
            let oracle = brute_force_pairs(&st.configuration.bx, &segments, SKIN);
            let missing: Vec<_> = oracle.iter().filter(|p| listed.binary_search(p).is_err()).take(5).collect();
            let extra: Vec<_> = listed.iter().filter(|p| oracle.binary_search(p).is_err()).take(5).collect();
            assert!(missing.is_empty() && extra.is_empty(), "alpha {alpha} strain {strain}: missing {missing:?}, extra {extra:?}");
            assert_eq!(listed, oracle);
            let (oa, ob) = (cpu.observe(), gpu.observe());
            assert_eq!(oa.contacts, ob.contacts, "alpha {alpha} strain {strain}");
            let (fa, fb) = (cpu.forces(), gpu.forces());
            let d = worst_difference(&fa.forces, &fb.forces) / largest(&fa.forces);
            assert!(d < 1e-10, "alpha {alpha} strain {strain}: forces differ by {d:e}");
        }
    }
}

/// `n` rods of aspect ratio `alpha` (diameters 1 and 1.4) in the smallest box the box rule admits (or
/// `min_edge`), random axes, centres uniform in x and z and within `slab / 2` of the y face: rods cross
/// the y face, where the Lees-Edwards offset shifts their images, and long rods meet many others.
fn slab_of_rods(n: usize, alpha: Real, slab: Real, min_edge: Real, strain: Real, seed: u64) -> Configuration {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let shapes: Vec<Shape> = (0..n).map(|k| Shape::with_aspect_ratio(if k % 2 == 0 { 1.0 } else { 1.4 }, alpha)).collect();
    let l_max = shapes.iter().map(|s| s.length).fold(0.0, Real::max);
    let edge = (3.0 * l_max).max(2.0 * (l_max + 1.4 + SKIN)).max(min_edge) * 1.01;
    let mut bx = LeesEdwardsBox::cubic(edge);
    bx.strain = strain;
    let positions = (0..n)
        .map(|_| {
            let y: Real = rng.gen_range(-0.5 * slab..0.5 * slab);
            bx.wrap(Vec3::new(rng.gen_range(0.0..edge), y, rng.gen_range(0.0..edge))).position
        })
        .collect();
    let axes = (0..n)
        .map(|_| {
            let z: Real = rng.gen_range(-1.0..1.0);
            let phi: Real = rng.gen_range(0.0..std::f64::consts::TAU);
            let s = (1.0 - z * z).sqrt();
            Vec3::new(s * phi.cos(), s * phi.sin(), z)
        })
        .collect();
    Configuration { bx, shapes, positions, axes }
}

/// The device's sub-segment build gives the CPU's rows exactly (every partner of every rod, not just the
/// counts) for short and long rods, alpha 1 to 80, in boxes sheared past a strain of 10 either way (the
/// Lees-Edwards offset across the y face, which the slab of rods straddles), with cells kept one per
/// bucket (alpha 1, 10, 40) and hashed into buckets (alpha 80, a dilute box).
fn the_device_build_lists_the_cpus_rows_at_any_aspect_ratio() {
    for (alpha, n, slab, min_edge) in [(1.0, 300, 12.0, 12.0), (10.0, 300, 12.0, 0.0), (40.0, 500, 10.0, 0.0), (80.0, 600, 8.0, 0.0)] {
        for strain in [0.0, 10.7, -13.3] {
            let c = slab_of_rods(n, alpha, slab, min_edge, strain, 7);
            let mut gpu = GpuBackend::from_state(&at_rest(c.clone(), ContactParameters::elastic()), GpuOptions::default()).unwrap();
            gpu.rebuild_neighbour_list().unwrap();
            let rows = gpu.device_neighbour_rows();
            let segments: Vec<Segment> = (0..n)
                .map(|i| Segment {
                    centre: c.positions[i],
                    axis: c.axes[i],
                    half_length: 0.5 * c.shapes[i].length,
                    diameter: c.shapes[i].diameter,
                })
                .collect();
            let mut list = NeighbourList::default();
            list.build(&c.bx, &segments, SKIN);
            let mut cpu_rows = vec![Vec::new(); n];
            for i in 0..n {
                for &j in list.row(i) {
                    cpu_rows[i].push(j);
                    cpu_rows[j as usize].push(i as u32);
                }
            }
            cpu_rows.iter_mut().for_each(|r| r.sort_unstable());
            let pairs = list.pair_count();
            eprintln!("alpha {alpha} strain {strain}: {pairs} pairs, {:.2} per rod", pairs as Real / n as Real);
            assert!(pairs as Real > 0.5 * n as Real, "alpha {alpha}: too few pairs ({pairs}) to test the build");
            let differing: Vec<usize> = (0..n).filter(|&i| rows[i] != cpu_rows[i]).take(3).collect();
            assert!(
                differing.is_empty(),
                "alpha {alpha} strain {strain}: rows differ, e.g. {:?}",
                differing.iter().map(|&i| (i, &rows[i], &cpu_rows[i])).collect::<Vec<_>>()
            );
        }
    }
}

/// A step above the stability limit (let through by the debug switch: three times the two-body limit,
/// far above the network's) is caught within a few steps on the device as on the CPU, with the CPU's
/// diagnosis: a rod moving more than half its radius per step, and the step against the limit as the cause.
fn an_unstable_step_is_caught_on_the_device() {
    let (packed, _) = relaxed_packing(150, 1.0, 0.78, 2, 1e-6);
    let law = ContactParameters::standard(0.5);
    let dt = 3.0 * rodpack_engine::time_step::stability_limit(&law, &packed.export_state().configuration.shapes);
    let numerics = NumericsOptions { unchecked_time_step: true, ..Default::default() };
    let mut backends: Vec<Box<dyn Backend>> = vec![
        Box::new(CpuBackend::from_state(&packed.export_state(), CpuOptions { numerics, ..Default::default() }).unwrap()),
        Box::new(GpuBackend::from_state(&packed.export_state(), GpuOptions { numerics, ..Default::default() }).unwrap()),
    ];
    for b in backends.iter_mut() {
        b.set_law(law).unwrap();
        b.set_drive(Drive::Steady { rate: 1e-3 });
        b.set_time_step(dt).unwrap();
        match b.advance(2000) {
            Err(EngineError::Unstable { step, what, cause, .. }) => {
                eprintln!("{}: caught at step {step}: {what}; {cause}", b.info().name);
                assert!(step <= 32, "caught only at step {step}");
                assert!(what.contains("of its radius") && cause.contains("times the stability limit"), "{what}; {cause}");
            }
            other => panic!("{}: expected an instability, got {other:?}", b.info().name),
        }
    }
}

/// Two crossed rods thrown at each other along the line of their centres, on the device: an elastic
/// collision of equal masses exchanges the velocities, and the CPU integrates the same trajectory.
fn two_rods_collide_elastically_on_the_device() {
    let rod = Shape { diameter: 1.0, length: 4.0, mass: 1.0 };
    let c = Configuration {
        bx: LeesEdwardsBox::cubic(30.0),
        shapes: vec![rod, rod],
        positions: vec![Vec3::new(15.0, 15.0, 16.5), Vec3::new(15.0, 15.0, 13.5)],
        axes: vec![Vec3::X, Vec3::Y],
    };
    let mut s = at_rest(c, ContactParameters::elastic());
    s.velocities = vec![Vec3::new(0.0, 0.0, -0.05), Vec3::new(0.0, 0.0, 0.05)];
    let mut cpu = CpuBackend::from_state(&s, CpuOptions::default()).unwrap();
    let mut gpu = GpuBackend::from_state(&s, GpuOptions::default()).unwrap();
    // 2 units of gap at 0.1 closing speed, then the contact (about pi time units): 60 time units in all
    let steps = (60.0 / cpu.time_step()).round() as u64;
    cpu.advance(steps).unwrap();
    gpu.advance(steps).unwrap();
    let (a, b) = (cpu.export_state(), gpu.export_state());
    assert!(b.contacts.is_empty(), "the rods should have separated");
    for k in 0..2 {
        let expected = s.velocities[1 - k];
        // to the integrator's error at the default step (measured 4.1e-6 of 0.05)
        assert!((b.velocities[k] - expected).max_abs() < 1e-5, "rod {k}: {:?} against {expected:?}", b.velocities[k]);
        assert!((a.velocities[k] - b.velocities[k]).max_abs() < 1e-14);
        assert!((a.configuration.positions[k] - b.configuration.positions[k]).max_abs() < 1e-12);
    }
}

/// The relative difference of two observables against a scale.
fn off(a: Real, b: Real, scale: Real) -> Real {
    (a - b).abs() / scale.max(1e-300)
}

/// Every field of a sample the device reduces (stress and its parts, pressure, energies and their budget,
/// contact, end and sliding counts, the mean squares, the momentum) is the CPU's to round-off, after a
/// sheared run from a reference point and after an affine step of the quasistatic protocol (a kernel).
fn every_observable_of_a_sample_is_the_cpus() {
    let s = dense(ContactParameters::standard(0.5));
    let mut cpu = CpuBackend::from_state(&s, CpuOptions::default()).unwrap();
    let mut gpu = GpuBackend::from_state(&s, GpuOptions::default()).unwrap();
    let mut samples: Vec<(Observables, Observables)> = Vec::new();
    for b in [&mut cpu as &mut dyn Backend, &mut gpu] {
        b.set_drive(Drive::Steady { rate: 1e-2 });
        b.mark_reference();
        b.advance(60).unwrap();
    }
    samples.push((cpu.observe(), gpu.observe()));
    for b in [&mut cpu as &mut dyn Backend, &mut gpu] {
        b.set_drive(Drive::Rest);
        b.apply_affine_strain(2e-3);
    }
    samples.push((cpu.observe(), gpu.observe()));
    for (what, (a, b)) in ["sheared run", "affine step"].iter().zip(&samples) {
        assert!(a.contacts > 100 && a.sliding_contacts > 0 && a.reference_contacts_remaining > 0, "{what}: a dense sliding packing: {a:?}");
        assert_eq!(
            (a.step, a.contacts, a.sliding_contacts, a.reference_contacts_remaining),
            (b.step, b.contacts, b.sliding_contacts, b.reference_contacts_remaining),
            "{what}"
        );
        assert_eq!((a.time, a.strain, a.strain_rate), (b.time, b.strain, b.strain_rate), "{what}");
        let stress = a.contact_stress.iter().flatten().fold(0.0 as Real, |m, x| m.max(x.abs()));
        let kinetic = a.kinetic_stress.iter().flatten().fold(0.0 as Real, |m, x| m.max(x.abs()));
        let mut worst: Vec<(&str, Real)> = Vec::new();
        for r in 0..3 {
            for c in 0..3 {
                worst.push(("contact stress", off(a.contact_stress[r][c], b.contact_stress[r][c], stress)));
                worst.push(("kinetic stress", off(a.kinetic_stress[r][c], b.kinetic_stress[r][c], kinetic)));
            }
        }
        for (name, x, y) in [
            ("pressure", a.pressure, b.pressure),
            ("shear stress", a.shear_stress, b.shear_stress),
            ("normal part", a.shear_stress_normal, b.shear_stress_normal),
            ("tangential part", a.shear_stress_tangential, b.shear_stress_tangential),
            ("side part", a.shear_stress_side, b.shear_stress_side),
            ("end part", a.shear_stress_end, b.shear_stress_end),
        ] {
            worst.push((name, off(x, y, stress)));
        }
        let e = (&a.energies, &b.energies);
        let energy = e.0.potential() + e.0.kinetic() + e.0.work.abs();
        for (name, x, y) in [
            ("normal energy", e.0.normal, e.1.normal),
            ("tangential energy", e.0.tangential, e.1.tangential),
            ("translational kinetic", e.0.kinetic_translational, e.1.kinetic_translational),
            ("rotational kinetic", e.0.kinetic_rotational, e.1.kinetic_rotational),
            ("work", e.0.work, e.1.work),
            ("viscous dissipation", e.0.viscous_dissipation, e.1.viscous_dissipation),
            ("Coulomb dissipation", e.0.coulomb_dissipation, e.1.coulomb_dissipation),
            ("balance residual", e.0.balance_residual, e.1.balance_residual),
        ] {
            worst.push((name, off(x, y, energy)));
        }
        for (name, x, y) in [
            ("contact number", a.contact_number, b.contact_number),
            ("end-contact fraction", a.end_contact_fraction, b.end_contact_fraction),
            ("rods in end contacts", a.end_contact_rod_fraction, b.end_contact_rod_fraction),
            ("spring mean square", a.spring_mean_square, b.spring_mean_square),
            ("overlap mean square", a.overlap_mean_square, b.overlap_mean_square),
            ("mean normal force", a.mean_normal_force, b.mean_normal_force),
            ("reference overlap change", a.reference_overlap_change_mean_square, b.reference_overlap_change_mean_square),
            ("nonaffine y mean square", a.nonaffine_y_mean_square, b.nonaffine_y_mean_square),
            ("largest overlap ratio", a.max_overlap_ratio, b.max_overlap_ratio),
        ] {
            worst.push((name, off(x, y, x.abs())));
        }
        let p = a.momentum.max_abs().max(1e-12);
        worst.push(("momentum", (a.momentum - b.momentum).max_abs() / p));
        let (name, w) = worst.iter().fold(("", 0.0 as Real), |m, &(n, x)| if x > m.1 { (n, x) } else { m });
        eprintln!("{what}: worst relative difference {w:.1e} ({name})");
        assert!(w < 1e-9, "{what}: {name} differs by {w:e} of its scale");
    }
}

/// Systems of one packing under different laws, rates and step counts (and one whose time step is far
/// above the limit) advanced in one batch give, bit for bit, what each gives alone on the same device;
/// the unstable one fails alone and the others go on.
fn a_batch_advances_each_system_as_it_runs_alone() {
    let (packed, _) = relaxed_packing(150, 1.0, 0.78, 2, 1e-6);
    let state = packed.export_state();
    let numerics = NumericsOptions { unchecked_time_step: true, ..Default::default() };
    let options = GpuOptions { numerics, steps_per_submit: 16, ..Default::default() };
    let law = ContactParameters::standard(0.5);
    let too_long = 3.0 * rodpack_engine::time_step::stability_limit(&law, &state.configuration.shapes);
    // (law, rate, steps, time step)
    let systems = [
        (ContactParameters::standard(0.0), 1e-2, 90u64, None),
        (ContactParameters::standard(0.5), 3e-3, 70, None),
        (ContactParameters::standard(Real::INFINITY), 1e-2, 90, None),
        (ContactParameters::elastic(), 0.0, 40, None),
        (ContactParameters::standard(0.5), 1e-3, 500, Some(too_long)),
    ];
    let setup = |b: &mut dyn Backend, (law, rate, _, dt): (ContactParameters, Real, u64, Option<Real>)| {
        b.set_law(law).unwrap();
        b.set_drive(if rate > 0.0 { Drive::Steady { rate } } else { Drive::Rest });
        if let Some(dt) = dt {
            b.set_time_step(dt).unwrap();
        }
        b.mark_reference();
    };
    let alone: Vec<(Result<(), EngineError>, SystemState, Observables)> = systems
        .iter()
        .map(|&sys| {
            let mut b = GpuBackend::from_state(&state, options.clone()).unwrap();
            setup(&mut b, sys);
            let r = b.advance(sys.2);
            (r, b.export_state(), b.observe())
        })
        .collect();
    let batch = rodpack_engine::gpu::GpuBatch::from_states(&vec![state.clone(); systems.len()], options).unwrap();
    let mut members: Vec<GpuBackend> = (0..systems.len()).map(|k| batch.system(k)).collect();
    for (b, &sys) in members.iter_mut().zip(&systems) {
        setup(b, sys);
    }
    let results = batch.advance_each(&systems.iter().enumerate().map(|(k, s)| (k, s.2)).collect::<Vec<_>>());
    for (k, (r, (alone_r, alone_s, alone_o))) in results.iter().zip(&alone).enumerate() {
        let last = k == systems.len() - 1;
        assert_eq!(r.is_err(), last, "system {k}: {r:?}");
        assert_eq!(alone_r.is_err(), last, "system {k} alone: {alone_r:?}");
        let (s, o) = (members[k].export_state(), members[k].observe());
        assert_eq!(s.step, alone_s.step, "system {k}");
        assert!(same_bits(&s, alone_s), "system {k}: the batch's state differs from the system's alone");
        assert!(same_bits(&o, alone_o), "system {k}: the batch's observables differ from the system's alone");
    }
    // the batch's systems went their own ways: no two end states alike
    let ends: Vec<String> = members.iter().map(|b| format!("{:?}", b.export_state().velocities)).collect();
    assert!(ends.iter().enumerate().all(|(k, e)| ends[..k].iter().all(|f| f != e)));
    // and a later call on one system alone leaves the others where they are
    let before = members[1].export_state();
    members[0].advance(10).unwrap();
    assert!(same_bits(&before, &members[1].export_state()));
}

/// Worst differences of two states: positions and axes, and springs (the same contacts, in the same order;
/// lengths, in diameters), the forces and torques of the last evaluation (relative to the largest), and
/// the Coulomb losses booked (relative).
struct StateDifference {
    place: Real,
    springs: Real,
    forces: Real,
    coulomb: Real,
}

fn state_difference(a: &SystemState, b: &SystemState) -> StateDifference {
    let (ca, cb) = (&a.configuration, &b.configuration);
    assert_eq!(
        a.contacts.iter().map(|c| (c.i, c.j, c.in_contact)).collect::<Vec<_>>(),
        b.contacts.iter().map(|c| (c.i, c.j, c.in_contact)).collect::<Vec<_>>()
    );
    let force_scale = a.contacts.iter().map(|c| c.force.max_abs()).fold(1e-300, Real::max);
    StateDifference {
        place: worst_difference(&ca.positions, &cb.positions).max(worst_difference(&ca.axes, &cb.axes)),
        springs: a.contacts.iter().zip(&b.contacts).map(|(x, y)| (x.spring - y.spring).max_abs()).fold(0.0, Real::max),
        forces: a
            .contacts
            .iter()
            .zip(&b.contacts)
            .map(|(x, y)| (x.force - y.force).max_abs().max((x.torque_i - y.torque_i).max_abs()).max((x.torque_j - y.torque_j).max_abs()))
            .fold(0.0, Real::max)
            / force_scale,
        coulomb: (a.energy.coulomb_dissipation - b.energy.coulomb_dissipation).abs() / a.energy.coulomb_dissipation.abs().max(1e-300),
    }
}

/// The frictional FIRE (`FireOptions::friction`, the frictional quasistatic relaxation) on the device
/// follows the CPU's path: a relaxed packing under mu = 0.02, affine steps each relaxed with the springs
/// carried (rotated, capped, advanced over FIRE's own step and its back-steps). Over a limited number of
/// iterations (the path, not only its end) and then to convergence, both agree in every discrete decision
/// (iterations, back-steps and the final step to the bit, contacts, sliding) and to round-off in
/// positions, springs, forces and losses.
fn a_frictional_minimisation_follows_the_cpu() {
    let (packed, _) = relaxed_packing(150, 1.0, 0.78, 2, 1e-8);
    let state = packed.export_state();
    let law = ContactParameters::standard(0.02);
    let mut cpu = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
    let mut gpu = GpuBackend::from_state(&state, GpuOptions::default()).unwrap();
    let mut worst: (Real, Real, Real, Real, Real) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (k, (d_gamma, max_iterations)) in
        [(0.0, 1_000_000), (2e-3, 150), (0.0, 1_000_000), (2e-3, 1_000_000), (2e-3, 1_000_000)].into_iter().enumerate()
    {
        let fire = FireOptions { friction: true, force_tolerance: 1e-10, max_iterations, ..Default::default() };
        let mut reports = Vec::new();
        for b in [&mut cpu as &mut dyn Backend, &mut gpu] {
            if k == 0 {
                b.set_law(law).unwrap();
            }
            if d_gamma != 0.0 {
                b.apply_affine_strain(d_gamma);
            }
            reports.push(b.minimise(&fire).unwrap());
        }
        let (ra, rb) = (&reports[0], &reports[1]);
        let d = state_difference(&cpu.export_state(), &gpu.export_state());
        let (oa, ob) = (cpu.observe(), gpu.observe());
        let stress = (oa.shear_stress - ob.shear_stress).abs() / oa.pressure;
        eprintln!(
            "frictional FIRE {k} (dgamma {d_gamma:e}): cpu {} iterations, {} back-steps, dt {:.6e}, {} sliding of {}, converged {}; gpu {} iterations, {} back-steps, dt {:.6e}, {} sliding; \
             differences: place {:.1e}, springs {:.1e}, forces {:.1e}, coulomb {:.1e}, stress {:.1e}, energy {:.1e}",
            ra.iterations, ra.uphill_steps, ra.final_dt, oa.sliding_contacts, oa.contacts, ra.converged, rb.iterations, rb.uphill_steps, rb.final_dt, ob.sliding_contacts,
            d.place, d.springs, d.forces, d.coulomb, stress, (ra.energy - rb.energy).abs() / ra.energy
        );
        assert_eq!((ra.iterations, ra.uphill_steps, ra.converged), (rb.iterations, rb.uphill_steps, rb.converged), "step {k}");
        assert_eq!(ra.final_dt.to_bits(), rb.final_dt.to_bits(), "step {k}: FIRE's final step");
        assert_eq!((oa.contacts, oa.sliding_contacts), (ob.contacts, ob.sliding_contacts), "step {k}");
        worst = (worst.0.max(d.place), worst.1.max(d.springs), worst.2.max(d.forces), worst.3.max(d.coulomb), worst.4.max(stress));
    }
    assert!(cpu.export_state().energy.coulomb_dissipation > 0.0, "the springs should slip");
    eprintln!(
        "frictional FIRE, worst: place {:.1e}, springs {:.1e}, forces {:.1e}, coulomb {:.1e}, stress {:.1e}",
        worst.0, worst.1, worst.2, worst.3, worst.4
    );
    assert!(worst.0 < 1e-9 && worst.1 < 1e-9 && worst.2 < 1e-9 && worst.3 < 1e-9 && worst.4 < 1e-9, "{worst:?}");
}

/// A frictional FIRE from an overlapping start of long rods, listed with a small skin (rows that change as
/// the rods move) gives the same bits whether the device's rows overflow or not: the first build and an
/// iteration's build (iteration 6 here) are redone with more room. (A back-step's build that overflows is
/// redone by the same code and then the rest of its iteration; no start tried made one overflow.)
fn a_row_overflow_in_a_frictional_minimisation_changes_nothing() {
    let c = random_configuration(300, 4.0, 0.4, 11, SKIN).unwrap();
    let s = at_rest(c, ContactParameters::standard(0.5));
    let fire = FireOptions { friction: true, max_iterations: 2000, skin: Some(0.35), ..Default::default() };
    let run = |row_slack| {
        let mut b = GpuBackend::from_state(&s, GpuOptions { row_slack, fire_iterations_per_submit: 50, ..Default::default() }).unwrap();
        let r = b.minimise(&fire).unwrap();
        (r, b.export_state(), b.counters())
    };
    let ((ra, roomy, c0), (rb, tight, c1)) = (run((1.5, 8)), run((1.0, 0)));
    eprintln!(
        "frictional FIRE: {} iterations, {} back-steps; table grows: roomy {}, tight {}",
        ra.iterations, ra.uphill_steps, c0.table_grows, c1.table_grows
    );
    assert!(ra.uphill_steps > 0, "the start should make FIRE step back");
    assert!(c1.table_grows > c0.table_grows, "rows filled to capacity should have overflowed");
    assert!(same_bits(&ra, &rb) && same_bits(&roomy, &tight));
}

/// The device keeps its box: `scale_box` is refused with the reason, and the system is left as it was.
fn the_device_refuses_to_scale_its_box_and_says_why() {
    let s = dense(ContactParameters::standard(0.5));
    let mut gpu = GpuBackend::from_state(&s, GpuOptions::default()).unwrap();
    let e = gpu.scale_box(s.configuration.bx.lengths.x * 0.99).unwrap_err().to_string();
    assert!(e.contains("GPU backend keeps its box") && e.contains("CPU backend"), "{e}");
    assert_eq!(gpu.export_state().configuration.bx, s.configuration.bx);
}

fn main() {
    harness::run(
        cases!(test: a_request_for_an_adapter_that_does_not_exist_is_refused_with_the_list; gpu_test: every_law_variant_gives_the_cpu_forces_under_shear, a_row_overflow_grows_the_table_and_changes_nothing, the_device_neighbour_build_misses_no_pair_across_sheared_faces, the_device_build_lists_the_cpus_rows_at_any_aspect_ratio, an_unstable_step_is_caught_on_the_device, two_rods_collide_elastically_on_the_device, every_observable_of_a_sample_is_the_cpus, a_batch_advances_each_system_as_it_runs_alone, a_frictional_minimisation_follows_the_cpu, a_row_overflow_in_a_frictional_minimisation_changes_nothing, the_device_refuses_to_scale_its_box_and_says_why),
    );
}
