//! Pressure as a packing's target (`PrepareSpec::pressure`): the search rescales a minimised packing
//! affinely and minimises it again until its pressure is the target's; and the flag on packings whose
//! overlaps are unphysical (`PrepareResult::unphysical_overlap`).

use rodpack_engine::boundary::BoxRule;
use rodpack_engine::prelude::*;
use rodpack_protocols::prepare::{
    prepare_packing, prepare_packing_kept, MinimisedStart, PrepareResult, PrepareSpec, SearchCheckpoint, SearchKeeping,
    UNPHYSICAL_OVERLAP_RATIO,
};
use rodpack_protocols::pressure_search::PressureTarget;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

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

/// A [`SearchKeeping`] in memory: what a search kept, and a checkpoint to resume from; with `midway`, a
/// minimisation under way is kept whenever it asks, and the `interrupt` is set once `interrupt_after`
/// checkpoints were kept in the middle of a minimisation.
#[derive(Default)]
struct Kept {
    start: Mutex<Option<MinimisedStart>>,
    checkpoints: Mutex<Vec<(SystemState, SearchCheckpoint)>>,
    resume_from: Option<(SystemState, SearchCheckpoint)>,
    midway: bool,
    interrupt_after: Option<usize>,
    interrupt: AtomicBool,
}

impl SearchKeeping for Kept {
    fn start(&self) -> Option<MinimisedStart> {
        self.start.lock().unwrap().clone()
    }
    fn keep_start(&self, start: &MinimisedStart) {
        *self.start.lock().unwrap() = Some(start.clone());
    }
    fn checkpoint(&self) -> Option<(SystemState, SearchCheckpoint)> {
        self.resume_from.clone()
    }
    fn keep_checkpoint(&self, state: &SystemState, checkpoint: &SearchCheckpoint) {
        let mut kept = self.checkpoints.lock().unwrap();
        kept.push((state.clone(), checkpoint.clone()));
        let midway = kept.iter().filter(|(_, c)| c.minimising.is_some()).count();
        if self.interrupt_after.is_some_and(|n| midway >= n) {
            self.interrupt.store(true, Ordering::Relaxed);
        }
    }
    fn minimisation_due(&self) -> bool {
        self.midway
    }
}

/// A search stopped after one of its minimisations (its first rescale, its last) and resumed from the
/// checkpoint it kept there, on a new backend, ends at the packing of a search never stopped, to the bit; so does one that takes the
/// start another search kept.
#[test]
fn a_search_resumed_from_its_first_or_last_checkpoint_or_a_kept_start_ends_at_the_packing_of_one_never_stopped() {
    let s = PrepareSpec::new(N, ALPHA, 0.74, 1);
    let spec = PrepareSpec { fire: FireOptions { force_tolerance: 1e-7, ..s.fire }, pressure: Some(PressureTarget::new(1e-4)), ..s };
    let run = |keeping: &Kept| {
        let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
        let r = prepare_packing_kept(&mut b, &spec, &mut |_| {}, None, Some(keeping)).unwrap();
        (r, b.export_state())
    };
    let first = Kept::default();
    let (whole, state) = run(&first);
    let checkpoints = first.checkpoints.into_inner().unwrap();
    let search = whole.pressure_search.as_ref().unwrap();
    assert!(search.converged && checkpoints.len() >= 2, "{} checkpoints: {}", checkpoints.len(), describe(&whole));
    assert!(!search.shared_start);
    // the start is above the target, so every checkpoint carries the loosest jammed packing above it
    assert!(checkpoints.iter().all(|(_, c)| c.above.is_some()), "{}", describe(&whole));
    // each checkpoint holds the points before its minimisation: one more per rescale
    for (k, (_, c)) in checkpoints.iter().enumerate() {
        assert_eq!(c.search.points.len(), k + 1);
        assert_eq!(c.search.points[..], search.points[..k + 1]);
    }
    let start = first.start.into_inner().unwrap();
    assert!(start.as_ref().is_some_and(|s| s.fire.converged), "a converged start is kept");
    // the first checkpoint and the last (the first: the most left to do; the last: the restart from the
    // loosest jammed packing above the target, where there was one, already behind it)
    let ends = [checkpoints.first().cloned(), checkpoints.last().cloned()];
    for resume_from in ends.into_iter().chain([None]) {
        let resumed = Kept { start: Mutex::new(start.clone()), resume_from, ..Default::default() };
        let from_checkpoint = resumed.resume_from.is_some();
        let (r, s) = run(&resumed);
        // the same rods, at rest, with the same contacts (the list of pairs out of contact is the neighbour
        // list's, which the backend builds where it stands, and NaN reference overlaps never compare equal)
        let touching = |s: &SystemState| {
            let mut c: Vec<_> = s.contacts.iter().filter(|c| c.in_contact).map(|c| (c.i, c.j, c.force, c.torque_i, c.torque_j)).collect();
            c.sort_by_key(|c| (c.0, c.1));
            c
        };
        assert_eq!(s.configuration, state.configuration, "resumed from a checkpoint: {from_checkpoint}");
        assert_eq!(
            (&s.velocities, &s.angular_momenta, s.energy.clone()),
            (&state.velocities, &state.angular_momenta, state.energy.clone())
        );
        assert_eq!(touching(&s), touching(&state), "resumed from a checkpoint: {from_checkpoint}");
        let rs = r.pressure_search.as_ref().unwrap();
        assert_eq!(
            (rs.points.clone(), r.energy.to_bits(), r.pressure.to_bits()),
            (search.points.clone(), whole.energy.to_bits(), whole.pressure.to_bits())
        );
        assert_eq!(rs.shared_start, !from_checkpoint, "a search that took the kept start says so");
    }
}

/// A search kept in the middle of its minimisations (every 100 FIRE iterations: its start's and every
/// rescale's) and resumed from such a checkpoint on a new backend, ends at the packing of a search never
/// stopped, to the bit: from the middle of its start, of its first rescale and of its last; and so does one
/// interrupted in a rescale, from the checkpoint it kept where it was interrupted. Keeping changes nothing:
/// the search that kept them all is the one never stopped.
#[test]
fn a_search_resumed_from_the_middle_of_a_minimisation_ends_at_the_packing_of_one_never_stopped() {
    let s = PrepareSpec::new(N, ALPHA, 0.74, 1);
    let fire = FireOptions { force_tolerance: 1e-7, progress_every: 100, ..s.fire };
    let spec = PrepareSpec { fire, pressure: Some(PressureTarget::new(1e-4)), ..s };
    let run = |keeping: &Kept| {
        let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
        let r = prepare_packing_kept(&mut b, &spec, &mut |_| {}, Some(&keeping.interrupt), Some(keeping)).unwrap();
        (r, b.export_state())
    };
    let never = Kept::default();
    let (whole, state) = run(&never);
    let all = Kept { midway: true, ..Default::default() };
    let (kept_all, kept_state) = run(&all);
    assert_eq!((kept_state.configuration, kept_all.energy.to_bits()), (state.configuration.clone(), whole.energy.to_bits()));
    let checkpoints = all.checkpoints.into_inner().unwrap();
    let midway: Vec<_> = checkpoints.iter().filter(|(_, c)| c.minimising.is_some()).cloned().collect();
    let rescales = whole.pressure_search.as_ref().unwrap().points.len() - 1;
    let in_start = midway.iter().find(|(_, c)| c.search.points.is_empty()).cloned();
    let in_first = midway.iter().find(|(_, c)| c.search.points.len() == 1).cloned();
    let in_last = midway.iter().rev().find(|(_, c)| c.search.points.len() == rescales).cloned();
    assert!(
        rescales >= 2 && in_start.is_some() && in_first.is_some() && in_last.is_some(),
        "{} kept midway: {}",
        midway.len(),
        describe(&whole)
    );
    // interrupted in its first rescale, after two checkpoints there: it keeps one more where it stops
    let stopped = Kept {
        midway: true,
        interrupt_after: Some(midway.iter().filter(|(_, c)| c.search.points.is_empty()).count() + 2),
        ..Default::default()
    };
    let (r, _) = run(&stopped);
    assert!(r.fire.interrupted(), "{}", describe(&r));
    let at_stop = stopped.checkpoints.into_inner().unwrap().pop();
    assert!(at_stop.as_ref().is_some_and(|(_, c)| c.minimising.is_some() && c.search.points.len() == 1));
    for (what, resume_from) in [("start", in_start), ("first rescale", in_first), ("last rescale", in_last), ("interrupt", at_stop)] {
        let at = resume_from.as_ref().map(|(_, c)| c.iterations + c.minimising.as_ref().unwrap().report.iterations);
        let resumed = Kept { resume_from, ..Default::default() };
        let (r, s) = run(&resumed);
        assert_eq!(s.configuration, state.configuration, "resumed from the middle of the {what} (FIRE iteration {at:?})");
        let rs = r.pressure_search.as_ref().unwrap();
        // (its cost is this run's: the steps before the checkpoint are the stopped run's)
        assert_eq!(
            (rs.points.clone(), r.energy.to_bits(), r.pressure.to_bits(), r.fire.clone()),
            (whole.pressure_search.as_ref().unwrap().points.clone(), whole.energy.to_bits(), whole.pressure.to_bits(), whole.fire.clone()),
            "resumed from the middle of the {what}"
        );
        assert!(r.cost.steps < whole.cost.steps, "resumed from the middle of the {what}: {} steps", r.cost.steps);
    }
}

/// The progress of a search counts the FIRE iterations of all its minimisations, and its total is what the
/// minimisation under way may still take on top of them: never a count past its total (as "1129595 of
/// 1000000" read, the most of one minimisation against the iterations of all).
#[test]
fn a_search_never_reports_more_iterations_than_its_total() {
    let s = PrepareSpec::new(N, ALPHA, 0.74, 1);
    let fire = FireOptions { force_tolerance: TOLERANCE, max_iterations: 20_000, progress_every: 50, ..s.fire };
    let spec = PrepareSpec { fire, pressure: Some(PressureTarget::new(1e-4)), ..s };
    let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
    let mut heard = Vec::new();
    let r = prepare_packing(&mut b, &spec, &mut |p| heard.push((p.samples_done, p.samples_total))).unwrap();
    let all: u64 = r.pressure_search.as_ref().unwrap().points.iter().map(|q| q.fire_iterations).sum();
    assert!(all > fire.max_iterations / 4, "a search of several minimisations: {all} iterations");
    assert!(heard.iter().all(|&(done, total)| done <= total && total - done <= fire.max_iterations as usize), "{heard:?}");
    assert!(heard.iter().any(|&(_, total)| total > fire.max_iterations as usize), "the later minimisations count on");
}
