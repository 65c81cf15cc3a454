//! A packing grid over target pressures (`packing: { pressure: [...] }`): its jobs and their identity,
//! the errors that name the key, and a run that stores the reached `phi`, the search and the flag on
//! unphysical overlaps.

use rodpack_campaign::jobs::{expand, Job, JobKind};
use rodpack_campaign::load::{load, parse};
use rodpack_campaign::run::run;
use rodpack_campaign::store::{Status, Store};
use rodpack_protocols::pressure_search::default_start_phi;
use rodpack_testkit::{campaign_file, on_cpu};
use std::sync::Mutex;

fn packings(text: &str) -> Vec<Job> {
    expand(&parse("t.yaml", text).unwrap()).into_iter().filter(|j| j.kind() == JobKind::Packing).collect()
}

fn refused(text: &str) -> String {
    parse("t.yaml", text).unwrap_err().to_string()
}

/// A packing without `pressure` keeps the canonical text and id it had before the key existed (those of
/// `ids_and_canonical_texts_are_those_of_existing_stores` in `tests/spec_and_plan.rs`).
#[test]
fn a_phi_only_packing_keeps_its_canonical_text_and_id() {
    let jobs = packings("name: t\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }\n");
    assert_eq!(jobs.len(), 1);
    assert_eq!(jobs[0].canonical, "kind=packing\nalpha=1.0\nfire_tolerance=1e-8\nn=150\nphi=0.76\nprecision=\"f64\"\nseed=1\n");
    assert_eq!(jobs[0].id, "89ae1364f4802bcd");
    // a grid of pressures beside it changes nothing of it
    let both = packings(
        "name: t\npacking:\n  - { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }\n  - { n: 150, alpha: 1.0, seed: 1, pressure: 1e-4 }\n",
    );
    assert_eq!(both[0].id, "89ae1364f4802bcd");
    assert_eq!(both.len(), 2);
}

/// One packing per target, its target and tolerance in its identity, `phi` its start (given, or the
/// default at its alpha), and `n: auto` counted with room for the search to compress.
#[test]
fn a_pressure_grid_makes_one_packing_per_target_with_the_target_in_its_identity() {
    let jobs = packings("name: t\npacking: { n: 150, alpha: 2.0, phi: 0.74, seed: 1, pressure: [1e-5, 1e-4, 1e-3] }\n");
    assert_eq!(jobs.len(), 3);
    // numbers in the canonical text are Rust's shortest round-trip form
    for (job, target) in jobs.iter().zip(["1e-5", "0.0001", "0.001"]) {
        assert!(job.canonical.contains(&format!("\npressure_target={target}\n")), "{}", job.canonical);
        assert!(job.canonical.contains("\npressure_tolerance=0.05\n") && job.canonical.contains("\nphi=0.74\n"), "{}", job.canonical);
        assert!(!job.canonical.contains("\npressure="), "the parameter is not named as the packing's result");
    }
    let tighter = packings("name: t\npacking: { n: 150, alpha: 2.0, phi: 0.74, seed: 1, pressure: 1e-4, pressure_tolerance: 0.01 }\n");
    assert_ne!(tighter[0].id, jobs[1].id, "the tolerance is part of the identity");
    let defaulted = packings("name: t\npacking: { n: 150, alpha: 2.0, seed: 1, pressure: 1e-4 }\n");
    assert_eq!(defaulted[0].real("phi"), Some(default_start_phi(2.0)));
    // n: auto at the start's phi, and at 10 % above it with a pressure target
    let auto =
        |extra: &str| packings(&format!("name: t\npacking: {{ n: auto, alpha: 5.0, phi: 0.58, seed: 1{extra} }}\n"))[0].real("n").unwrap();
    assert!(auto(", pressure: 1e-4") > auto(""), "{} rods against {}", auto(", pressure: 1e-4"), auto(""));
    // the plan assumes the search's start and rescales, the start once for the targets that share it
    use rodpack_campaign::plan::{
        ASSUMED_FIRE_ITERATIONS, ASSUMED_PRESSURE_RESCALES, ASSUMED_RESCALE_ITERATIONS, ASSUMED_SEARCH_START_ITERATIONS,
    };
    let text = "name: t\npacking:\n  - { n: 150, alpha: 2.0, phi: 0.74, seed: 1, pressure: [1e-4, 1e-3] }\n  - { n: 150, alpha: 2.0, phi: 0.74, seed: 1 }\n  \
                - { n: 150, alpha: 2.0, phi: 0.74, seed: 2, pressure: 1e-4 }\n";
    let plan = rodpack_campaign::plan::plan(&rodpack_campaign::jobs::expansion(&parse("t.yaml", text).unwrap()), 1e6, &Default::default());
    let steps: Vec<u64> = plan.jobs.iter().map(|j| j.estimated_steps).collect();
    let rescales = ASSUMED_PRESSURE_RESCALES * ASSUMED_RESCALE_ITERATIONS;
    let first = ASSUMED_SEARCH_START_ITERATIONS + rescales;
    assert_eq!(steps, [first, rescales, ASSUMED_FIRE_ITERATIONS, first], "seed 1's two targets share a start, seed 2 has its own");
}

/// Every wrong request is refused when the file is read, at its key, with what to do.
#[test]
fn wrong_pressure_targets_are_refused_at_their_key() {
    let grid = |extra: &str| format!("name: t\npacking: {{ n: 150, alpha: 2.0, phi: 0.74, seed: 1{extra} }}\n");
    let e = refused(&grid(", pressure: -1e-4"));
    assert!(e.contains("packing.pressure: -0.0001 must be positive"), "{e}");
    let e = refused(&grid(", pressure: [1e-4, 0]"));
    assert!(e.contains("packing.pressure: 0 must be positive"), "{e}");
    let e = refused(&grid(", pressure: 1e-7"));
    assert!(e.contains("packing.pressure: pressure target 1e-7 is below 1e-6"), "{e}");
    // the floor follows a loose FIRE tolerance
    let e = refused(&grid(", pressure: 1e-4, fire_tolerance: 1e-5"));
    assert!(e.contains("packing.pressure") && e.contains("below 1e-3") && e.contains("fire_tolerance"), "{e}");
    let e = refused(&grid(", pressure_tolerance: 0.1"));
    assert!(e.contains("packing.pressure_tolerance: applies to target pressures"), "{e}");
    let e = refused(&grid(", pressure: 1e-4, pressure_tolerance: 1.5"));
    assert!(e.contains("packing.pressure_tolerance: 1.5 must lie between 0 and 1"), "{e}");
    let e = refused("name: t\npacking: { from: elsewhere.xyz, pressure: 1e-4 }\n");
    assert!(e.contains("packing.pressure: an imported packing") && e.contains("leave pressure out"), "{e}");
    let e = refused("name: t\npacking: { n: 150, alpha: 2.0, seed: 1 }\n");
    assert!(e.contains("phi or pressure as its target (phi (or pressure) missing)"), "{e}");
}

/// A run stores the reached `phi`, the search and the overlap flag, and warns in the log and the store
/// about the packing far above jamming only.
#[test]
fn a_run_stores_the_reached_phi_and_flags_the_packing_with_unphysical_overlaps() {
    let file = campaign_file(
        "pressure-run",
        "name: pressure\nstore: store\npacking:\n  - { n: 150, alpha: 2.0, phi: 0.74, seed: 1, fire_tolerance: 1.0e-9, pressure: 1e-3 }\n  \
         - { n: 200, alpha: 2.0, phi: 0.95, seed: 1, fire_tolerance: 1.0e-9 }\n",
    );
    let c = load(&file).unwrap();
    let lines = Mutex::new(Vec::new());
    let summary = run(&c, &on_cpu(), &|level, line| lines.lock().unwrap().push(format!("{level} {line}"))).unwrap();
    assert_eq!(summary.done.len(), 2);
    let store = Store::open(&c.store()).unwrap();
    let jobs = expand(&c.spec);
    let (status, _, target) = store.read_job_data(&jobs[0].id).unwrap();
    assert_eq!(status, Status::Done);
    let r = &target.results;
    eprintln!("{r:?}");
    assert_eq!((r["pressure_converged"], r["overlap_unphysical"]), (1.0, 0.0));
    assert!((r["pressure"] / 1e-3 - 1.0).abs() <= 0.05 && r["phi_reached"] < 0.74 && r["pressure_rescales"] >= 1.0, "{r:?}");
    assert!(target.warnings.is_empty(), "{}", target.warnings);
    let (_, _, far) = store.read_job_data(&jobs[1].id).unwrap();
    assert_eq!(far.results["overlap_unphysical"], 1.0);
    assert!(far.results["max_overlap_ratio"] > 0.2 && (far.results["phi_reached"] - 0.95).abs() < 1e-12, "{:?}", far.results);
    assert!(far.warnings.starts_with("unphysical overlaps: the largest delta/d_ij is"), "{}", far.warnings);
    let lines = lines.into_inner().unwrap();
    let warned: Vec<&String> = lines.iter().filter(|l| l.starts_with("WARN") && l.contains("unphysical overlaps")).collect();
    assert_eq!(warned.len(), 1, "{lines:#?}");
    assert!(warned[0].contains(&jobs[1].id), "{}", warned[0]);
    assert!(lines.iter().any(|l| l.contains("pressure target 1e-3 reached")), "{lines:#?}");
}

/// The targets of one start share its minimisation: the first search keeps it in `starts/`, the second
/// takes it from there (its results say so), and the second's packing is the one a search alone makes,
/// every result to the bit.
#[test]
fn the_targets_of_one_start_share_its_minimisation_and_make_the_packings_a_search_alone_makes() {
    let text = |targets: &str| {
        format!("name: shared\nstore: store\npacking: {{ n: 150, alpha: 2.0, phi: 0.74, seed: 1, fire_tolerance: 1.0e-7, pressure: {targets} }}\n")
    };
    let results = |file: &std::path::Path| {
        let c = load(file).unwrap();
        let summary = run(&c, &on_cpu(), &|_, _| {}).unwrap();
        let store = Store::open(&c.store()).unwrap();
        let jobs = expand(&c.spec);
        assert_eq!(summary.done.len(), jobs.len());
        let kept = jobs[0].shared_start().map(|key| store.start_path(&key).exists());
        (jobs.iter().map(|j| store.read_job_data(&j.id).unwrap().2.results).collect::<Vec<_>>(), kept)
    };
    let (both, kept) = results(&campaign_file("shared-start", &text("[1e-3, 3e-4]")));
    assert_eq!(kept, Some(true), "the first search keeps its start");
    assert_eq!((both[0]["pressure_start_shared"], both[1]["pressure_start_shared"]), (0.0, 1.0));
    let (alone, _) = results(&campaign_file("shared-start-alone", &text("3e-4")));
    assert_eq!(alone[0]["pressure_start_shared"], 0.0);
    let without_flag = |r: &std::collections::BTreeMap<String, f64>| {
        r.iter().filter(|(k, _)| *k != "pressure_start_shared").map(|(k, v)| (k.clone(), v.to_bits())).collect::<Vec<_>>()
    };
    assert_eq!(without_flag(&both[1]), without_flag(&alone[0]), "{:?}\n{:?}", both[1], alone[0]);
    assert!(both[1]["pressure_rescales"] >= 1.0 && both[1]["energy"] > 0.0, "{:?}", both[1]);
}

/// What a search said and kept when it was stopped, and when it was run again to its end; and the results
/// of the same search never stopped. The stop is asked for from the first log line `stop_at` accepts, on the
/// runner's thread, so the search stops at the same point whatever the speed.
struct StoppedAndResumed {
    /// The stopped run's lines, the job's state and whether its file held a checkpoint, and what `campaign
    /// status` said of it then.
    first: Vec<String>,
    stored: (Status, bool),
    note: String,
    /// The lines of the run that finished it, its results, and those of a search never stopped.
    second: Vec<String>,
    resumed: Results,
    never_stopped: Results,
}

type Results = std::collections::BTreeMap<String, f64>;

fn stopped_and_resumed(name: &str, stop_at: impl Fn(&str) -> bool + Sync, options: rodpack_campaign::run::RunOptions) -> StoppedAndResumed {
    use rodpack_campaign::run::RunOptions;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let text = format!(
        "name: {name}\nstore: store\npacking: {{ n: 150, alpha: 2.0, phi: 0.74, seed: 1, fire_tolerance: 1.0e-7, pressure: 1e-4 }}\n"
    );
    let c = load(&campaign_file(&format!("search-{name}"), &text)).unwrap();
    let id = expand(&c.spec)[0].id.clone();
    let stop = Arc::new(AtomicBool::new(false));
    let lines = Mutex::new(Vec::new());
    let log = |_: rodpack_campaign::run::Level, line: &str| {
        if stop_at(line) {
            stop.store(true, Ordering::Relaxed);
        }
        lines.lock().unwrap().push(line.to_string());
    };
    let summary = run(&c, &RunOptions { stop: Some(stop.clone()), ..options }, &log).unwrap();
    let store = Store::open(&c.store()).unwrap();
    let (status, checkpoint) = store.read(&id).unwrap();
    let first = std::mem::take(&mut *lines.lock().unwrap());
    assert!(summary.interrupted && summary.done.is_empty(), "{summary:?}\n{first:#?}");
    let note = rodpack_campaign::status::statuses(&c).unwrap().remove(0).note;
    let summary = run(&c, &on_cpu(), &log).unwrap();
    let second = lines.into_inner().unwrap();
    assert_eq!(summary.done, [id.clone()], "{second:#?}");
    let resumed = store.read_job_data(&id).unwrap().2.results;
    let c = load(&campaign_file(&format!("search-{name}-whole"), &text)).unwrap();
    assert_eq!(run(&c, &on_cpu(), &|_, _| {}).unwrap().done.len(), 1);
    let never_stopped = Store::open(&c.store()).unwrap().read_job_data(&id).unwrap().2.results;
    StoppedAndResumed { first, stored: (status, checkpoint.is_some()), note, second, resumed, never_stopped }
}

impl StoppedAndResumed {
    /// The resumed search's results are the uninterrupted one's, to the bit (a packing's cost is not among
    /// its results).
    fn ends_as_never_stopped(&self) {
        let bits = |r: &Results| r.iter().map(|(k, v)| (k.clone(), v.to_bits())).collect::<Vec<_>>();
        assert_eq!(bits(&self.resumed), bits(&self.never_stopped), "{:?}\n{:?}", self.resumed, self.never_stopped);
    }
}

/// A search stopped after its first rescale keeps it as its checkpoint (its file running, the stop line
/// says so), the next run goes on from it ("starting from its checkpoint") and ends at the packing of a
/// search never stopped, every result to the bit. Stopped from the log line of the kept rescale, the search
/// stops before its next minimisation.
#[test]
fn a_search_stopped_after_a_rescale_resumes_from_it_and_ends_at_the_packing_of_one_never_stopped() {
    let r = stopped_and_resumed("resumed", |l| l.contains("rescale 1 minimised") && l.contains("kept as its checkpoint"), on_cpu());
    let (first, second) = (&r.first, &r.second);
    assert_eq!(r.stored, (Status::Running, true), "{first:#?}");
    assert!(first.iter().any(|l| l.contains("stopped; the pressure search goes on from its checkpoint")), "{first:#?}");
    // `campaign status` says where the search stands
    assert!(
        r.note.starts_with("pressure search for 1e-4: rescale 1 minimised at phi 0.") && r.note.contains("FIRE iterations so far"),
        "{}",
        r.note
    );
    assert!(second.iter().any(|l| l.contains("starting from its checkpoint")), "{second:#?}");
    assert!(!second.iter().any(|l| l.contains("rescale 1 minimised")), "rescale 1 is not made again: {second:#?}");
    r.ends_as_never_stopped();
    assert!(r.resumed["pressure_rescales"] >= 2.0, "{:?}", r.resumed);
}

/// A search keeps its minimisation under way every `checkpoint_seconds` (here every 1000 FIRE iterations:
/// 0 s), each a line in its log; stopped in the middle of a rescale's minimisation it keeps where it stood,
/// `campaign status` says so, and the next run goes on from there and ends at the packing of a search never
/// stopped, every result to the bit. Stopped from the line of the first checkpoint kept in rescale 2, the
/// search stops at its next FIRE iteration.
#[test]
fn a_search_stopped_in_the_middle_of_a_minimisation_goes_on_from_where_it_stood() {
    let every_time = rodpack_campaign::run::RunOptions { checkpoint_seconds: 0.0, ..on_cpu() };
    let r =
        stopped_and_resumed("midway", |l| l.contains("rescale 2 minimising at phi") && l.contains("kept as its checkpoint"), every_time);
    let (first, second) = (&r.first, &r.second);
    assert_eq!(r.stored, (Status::Running, true), "{first:#?}");
    let midway: Vec<&String> = first.iter().filter(|l| l.contains("minimising at phi") || l.contains("the start's minimisation")).collect();
    assert!(midway.iter().any(|l| l.contains("the start's minimisation at FIRE iteration 1000")), "{first:#?}");
    let last = midway.last().unwrap();
    assert!(last.contains("rescale 2 minimising at phi") && last.contains("at FIRE iteration 1001 "), "kept where it stopped: {first:#?}");
    assert!(first.iter().any(|l| l.contains("stopped; the pressure search goes on from its checkpoint")), "{first:#?}");
    assert!(
        r.note.starts_with("pressure search for 1e-4: rescale 2 minimising at phi 0.")
            && r.note.contains("at FIRE iteration 1001, the one before"),
        "{}",
        r.note
    );
    assert!(second.iter().any(|l| l.contains("starting from its checkpoint")), "{second:#?}");
    assert!(!second.iter().any(|l| l.contains("rescale 1 minimised")), "rescale 1 is not made again: {second:#?}");
    r.ends_as_never_stopped();
}

/// The shards of a Slurm array keep the targets of one start together (the start is made once), and deal
/// the starts round-robin.
#[test]
fn the_targets_of_one_start_share_a_shard() {
    let jobs =
        expand(&parse("t.yaml", "name: t\npacking: { n: 150, alpha: 2.0, phi: 0.74, seed: [1, 2], pressure: [1e-4, 1e-3] }\n").unwrap());
    let shard = rodpack_campaign::run::shards(&jobs, 2);
    let of = |seed: f64| -> Vec<usize> { jobs.iter().zip(&shard).filter(|(j, _)| j.real("seed") == Some(seed)).map(|(_, &k)| k).collect() };
    assert_eq!((of(1.0), of(2.0)), (vec![0, 0], vec![1, 1]), "{shard:?}");
}
