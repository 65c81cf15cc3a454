//! Pressure as a packing's target (`PrepareSpec::pressure`): the search rescales a minimised packing
//! affinely and minimises it again until its pressure is the target's; and the flag on packings whose
//! overlaps are unphysical (`PrepareResult::unphysical_overlap`).

use rodpack_engine::boundary::BoxRule;
use rodpack_engine::prelude::*;
use rodpack_protocols::prepare::{prepare_packing, PrepareResult, PrepareSpec, UNPHYSICAL_OVERLAP_RATIO};
use rodpack_protocols::pressure_search::PressureTarget;

/// The small case of `tests/prepare_starts.rs`: 150 rods at alpha 2, whose jamming point is about 0.68.
const N: usize = 150;
const ALPHA: Real = 2.0;
const TOLERANCE: Real = 1e-9;

fn prepared(phi: Real, pressure: Option<Real>) -> PrepareResult {
    prepared_of(N, phi, pressure)
}

fn prepared_of(n: usize, phi: Real, pressure: Option<Real>) -> PrepareResult {
    let s = PrepareSpec::new(n, ALPHA, phi, 1);
    let spec = PrepareSpec { fire: FireOptions { force_tolerance: TOLERANCE, ..s.fire }, pressure: pressure.map(PressureTarget::new), ..s };
    let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
    prepare_packing(&mut b, &spec, &mut |_| {}).unwrap()
}

fn describe(r: &PrepareResult) -> String {
    let s = r.pressure_search.as_ref().unwrap();
    let points: Vec<String> = s.points.iter().map(|q| format!("({:.6}, {:.3e}, {})", q.phi, q.pressure, q.fire_iterations)).collect();
    format!(
        "target {:e}: p {:.4e} at phi {:.6} after {} rescales ({} FIRE iterations in all, {} in the last), z {:.3}, largest overlap {:.4}; (phi, p, FIRE iterations): {}",
        s.target,
        r.pressure,
        r.volume_fraction(),
        s.rescales(),
        r.cost.steps,
        r.fire.iterations,
        r.contact_number,
        r.indicators.max_overlap_ratio,
        points.join(" ")
    )
}

/// The search meets each target within its tolerance, at a `phi` where FIRE converged, and the lower
/// pressure lies at the lower `phi` (closer to jamming); from a start above both targets and one below
/// jamming alike.
#[test]
fn a_small_packing_reaches_its_target_pressure_and_two_targets_order_phi_as_pressure() {
    let mut reached = Vec::new();
    for (phi, target) in [(0.74, 1e-3), (0.74, 1e-4), (0.64, 1e-3)] {
        let r = prepared(phi, Some(target));
        eprintln!("start phi {phi}, {}", describe(&r));
        let s = r.pressure_search.as_ref().unwrap();
        assert!(s.converged, "{:?}", s.stop);
        assert!((r.pressure / target - 1.0).abs() <= s.relative_tolerance, "p {} against {target}", r.pressure);
        assert!(r.fire.converged && r.jammed, "{:?}", r.fire.stop);
        assert_eq!(s.points.last().unwrap().phi, r.volume_fraction());
        assert!(s.rescales() <= 15, "{} rescales", s.rescales());
        assert!(r.warnings().is_empty(), "{:?}", r.warnings());
        reached.push((target, r.volume_fraction()));
    }
    let (high, low) = (reached[0].1, reached[1].1);
    assert!(low < high, "phi {low} at 1e-4 is not below phi {high} at 1e-3");
    eprintln!("phi at 1e-3: {high:.6} (from 0.74), {:.6} (from 0.64); at 1e-4: {low:.6}", reached[2].1);
}

/// A packing compressed far above jamming has overlaps a fifth of the contact diameter and more, and is
/// flagged; the same rods at a small pressure are not.
#[test]
fn the_overlap_flag_is_set_far_above_jamming_and_not_near_it() {
    // 200 rods: 150 at alpha 2 fit no box denser than phi 0.8
    let far = prepared_of(200, 0.95, None);
    eprintln!("phi 0.95: p {:.4e}, largest overlap {:.4}", far.pressure, far.indicators.max_overlap_ratio);
    assert!(far.indicators.max_overlap_ratio > UNPHYSICAL_OVERLAP_RATIO && far.unphysical_overlap());
    let w = far.warnings();
    assert!(w.iter().any(|w| w.starts_with("unphysical overlaps")) && !w.iter().any(|w| w.starts_with("largest overlap")), "{w:?}");
    let near = prepared_of(200, 0.74, Some(1e-4));
    eprintln!("{}", describe(&near));
    assert!(!near.unphysical_overlap() && near.indicators.max_overlap_ratio < 0.05, "{}", near.indicators.max_overlap_ratio);
}

/// Longer rods: 500 at alpha 5 (the paper's reading of the box, `small_rods`), from phi 0.60 to `1e-4` and
/// `1e-3`. Minutes on a laptop core, so `#[ignore]`d (`scripts/test --long`); docs/model-notes.md quotes it.
#[test]
#[ignore]
fn longer_rods_reach_their_target_pressures_too() {
    let mut reached = Vec::new();
    for target in [1e-3, 1e-4] {
        let s = PrepareSpec::new(500, 5.0, 0.60, 1);
        let spec = PrepareSpec {
            fire: FireOptions { force_tolerance: TOLERANCE, ..s.fire },
            box_rule: BoxRule::SmallRods,
            pressure: Some(PressureTarget::new(target)),
            ..s
        };
        let opts = CpuOptions { numerics: NumericsOptions { box_rule: BoxRule::SmallRods, ..Default::default() }, ..Default::default() };
        let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), opts).unwrap();
        let r = prepare_packing(&mut b, &spec, &mut |_| {}).unwrap();
        eprintln!("alpha 5, {} ({:.0} s)", describe(&r), r.cost.wall_seconds);
        assert!(r.pressure_search.as_ref().unwrap().converged && (r.pressure / target - 1.0).abs() <= 0.05);
        reached.push(r.volume_fraction());
    }
    assert!(reached[1] < reached[0], "{reached:?}");
}

/// Near jamming a decompressed packing may unjam, and compressed again it jams at another phi: every
/// decompression starts from the loosest jammed packing above the target, and a target not reached leaves
/// the jammed packing nearest it, never one below jamming (the alpha-10 search for 1e-5 at N 918 ended
/// below jamming after 30 rescales before this rule).
#[test]
fn a_search_near_jamming_decompresses_jammed_packings_and_keeps_one() {
    // at N 150 this search converges in 5 rescales without unjamming (so do 1.1e-6, 2e-6, 4e-6): the test
    // holds the rule's invariants; the restart itself is exercised by larger packings nearer jamming
    let target = 1e-6;
    let r = prepared(0.74, Some(target));
    eprintln!("{}", describe(&r));
    let s = r.pressure_search.as_ref().unwrap();
    assert!(r.jammed && r.pressure > 0.0, "the packing is jammed: {:?}", r.warnings());
    for from in &s.restarts_from {
        let p = s.points.iter().find(|q| q.phi == *from).expect("a restart from a minimised packing");
        assert!(p.carries_load && p.pressure > target, "restart from {p:?}");
    }
    if s.converged {
        assert!((r.pressure / target - 1.0).abs() <= s.relative_tolerance);
    } else {
        let nearest = s.points.iter().filter(|q| q.carries_load).map(|q| (q.pressure / target).ln().abs()).fold(f64::INFINITY, f64::min);
        assert!(((r.pressure / target).ln().abs() - nearest).abs() < 1e-9, "kept the nearest jammed packing: {}", describe(&r));
    }
}
