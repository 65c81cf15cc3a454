//! Packings jammed with friction (`packing: { law: { mu: ... } }`, issue 25): their identity (the ids of
//! packings without a law stand), the errors that name the key, and a run that stores the frictional
//! results and the springs, which the shear job on the packing starts from.

use rodpack_campaign::jobs::{expand, Job, JobKind};
use rodpack_campaign::load::{load, parse};
use rodpack_campaign::run::{run, RunOptions};
use rodpack_campaign::status::status;
use rodpack_campaign::store::{Status, Store};
use rodpack_engine::state::SystemState;
use rodpack_testkit::{campaign_file, on_cpu};

fn packings(text: &str) -> Vec<Job> {
    expand(&parse("t.yaml", text).unwrap()).into_iter().filter(|j| j.kind() == JobKind::Packing).collect()
}

fn refused(text: &str) -> String {
    parse("t.yaml", text).unwrap_err().to_string()
}

#[test]
fn a_law_makes_one_packing_per_choice_with_the_law_in_its_identity_and_leaves_the_others_ids() {
    let frictionless = "{ n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }";
    let both = packings(&format!(
        "name: t\npacking:\n  - {frictionless}\n  - {{ n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8, law: {{ mu: [0.1, 1.0] }} }}\n"
    ));
    assert_eq!(both.len(), 3);
    // the id of `a_phi_only_packing_keeps_its_canonical_text_and_id` (tests/pressure_target.rs)
    assert_eq!(both[0].id, "89ae1364f4802bcd");
    for (job, mu) in both[1..].iter().zip(["0.1", "1.0"]) {
        assert!(job.canonical.contains(&format!("\npreparation_mu={mu}\n")), "{}", job.canonical);
        assert!(job.canonical.contains("\ncompression_rate=0.0001\n") && job.canonical.contains("\npreparation_k_t="), "{}", job.canonical);
        assert!(!job.canonical.contains("\nmu="), "the law is not named as a shear job's");
        assert_ne!(job.id, both[0].id);
    }
    let faster = packings("name: t\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, law: { mu: 0.1 }, compression_rate: 1e-3 }\n");
    let default = packings("name: t\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, law: { mu: 0.1 } }\n");
    assert_ne!(faster[0].id, default[0].id, "the rate is part of the identity");
    // a frictional packing with a target pressure shares no frictionless start
    let target = packings("name: t\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, pressure: 1e-3, law: { mu: 0.1 } }\n");
    assert!(target[0].canonical.contains("\npressure_target=0.001\n") && target[0].shared_start().is_none());
}

#[test]
fn a_law_where_it_cannot_apply_is_refused_at_its_key() {
    let e = refused("name: t\npacking: { from: elsewhere.xyz, law: { mu: 0.1 } }\n");
    assert!(e.contains("packing.law: a packing made elsewhere"), "{e}");
    let e = refused("name: t\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, start: compress, law: { mu: 0.1 } }\n");
    assert!(e.contains("packing.start: a packing jammed with friction"), "{e}");
    let e = refused("name: t\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, compression_rate: 1e-3 }\n");
    assert!(e.contains("packing.compression_rate: applies to packings jammed with friction"), "{e}");
    let e = refused("name: t\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, law: { mu: 0.1 }, compression_rate: -1 }\n");
    assert!(e.contains("packing.compression_rate: -1 must be positive"), "{e}");
    let e = refused("name: t\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, law: { mu: -1 } }\n");
    assert!(e.contains("packing.law"), "{e}");
}

#[test]
fn a_run_stores_the_frictional_packing_with_its_springs_and_shears_it() {
    let file = campaign_file(
        "frictional-run",
        "name: frictional\nstore: store\npacking: { n: 80, alpha: 1.0, phi: 0.66, seed: 3, fire_tolerance: 1.0e-11, law: { mu: 1.0 }, \
         compression_rate: 1e-2 }\nprotocols:\n  - kind: ramp\n    law: { mu: 1.0 }\n    strain_rate: 1.0e-4\n    final_strain: 1.0e-4\n    \
         sampling: { smallest_strain: 1.0e-5, per_decade: 2, linear: 2 }\n",
    );
    let c = load(&file).unwrap();
    let lines = std::sync::Mutex::new(Vec::new());
    let summary = run(&c, &on_cpu(), &|_, line| lines.lock().unwrap().push(line.to_string())).unwrap();
    let lines = lines.into_inner().unwrap();
    assert_eq!(summary.done.len(), 2, "{lines:#?}");
    let store = Store::open(&c.store()).unwrap();
    let jobs = expand(&c.spec);
    let packing = jobs.iter().find(|j| j.kind() == JobKind::Packing).unwrap();
    let (status, _, data) = store.read_job_data(&packing.id).unwrap();
    assert_eq!(status, Status::Done);
    let r = &data.results;
    assert_eq!((r["stable"], r["jammed"], r["isostatic_contact_number"]), (1.0, 1.0, 4.0), "{r:?}");
    assert!(r["tangential_energy"] > 0.0 && r["energy"] > r["tangential_energy"], "{r:?}");
    assert!((0.0..=1.0).contains(&r["at_cap_fraction"]) && r["contact_number"] < 8.0, "{r:?}");
    assert!(lines.iter().any(|l| l.contains("jammed with friction (mu 1)")), "{lines:#?}");
    // the packing the shear job reads keeps its springs
    let (_, bytes) = store.read(&packing.id).unwrap();
    let (state, ()): (SystemState, ()) = rodpack_campaign::kept::decode(&bytes.unwrap()).unwrap();
    assert!(state.has_springs && state.contacts.iter().any(|e| e.in_contact && e.spring.norm() > 0.0));
    let ramp = jobs.iter().find(|j| j.kind() == JobKind::Ramp).unwrap();
    assert_eq!(store.read_job_data(&ramp.id).unwrap().0, Status::Done);
}

/// A frictional packing whose target pressure lies past what its box can reach stops at the box rule, and
/// says so: a warning that names the pressure reached and the fix, beside `pressure_target_reached` 0.
#[test]
fn a_frictional_packing_that_stops_short_of_its_target_says_why() {
    let file = campaign_file(
        "frictional-short",
        "name: frictional\nstore: store\npacking: { n: 80, alpha: 1.0, phi: 0.66, seed: 3, pressure: 0.5, fire_tolerance: 1.0e-9, \
         law: { mu: 1.0 }, compression_rate: 1e-2 }\n",
    );
    let c = load(&file).unwrap();
    let summary = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!(summary.done.len(), 1);
    let store = Store::open(&c.store()).unwrap();
    let packing = expand(&c.spec).into_iter().find(|j| j.kind() == JobKind::Packing).unwrap();
    let (_, _, data) = store.read_job_data(&packing.id).unwrap();
    assert_eq!(data.results["pressure_target_reached"], 0.0, "{:?}", data.results);
    let said = data.warnings.lines().find(|w| w.contains("target not reached")).unwrap_or_else(|| panic!("{:?}", data.warnings));
    assert!(said.contains("breaks the box rule") && said.contains("give more rods"), "{said}");
    assert!(said.contains(&format!("{:.4e}", data.results["pressure"])), "the pressure reached: {said}");
}

/// A frictional packing is a run of stints in the executor's one loop: stopped twice in its compression,
/// then in the middle of its relaxation (whose checkpoint, written before it, is the compression's end),
/// and resumed, it stores the packing of an uninterrupted run to the bit, and each stop leaves a
/// checkpoint that the next run takes up.
#[test]
fn a_frictional_packing_stopped_in_its_compression_and_in_its_relaxation_resumes_to_the_same_bits() {
    let text =
        "name: frictional\nstore: store\npacking: { n: 70, alpha: 1.0, phi: 0.64, seed: 5, fire_tolerance: 1.0e-10, law: { mu: 0.5 }, \
                compression_rate: 2e-2 }\n";
    let whole = load(&campaign_file("frictional-whole", text)).unwrap();
    run(&whole, &on_cpu(), &|_, _| {}).unwrap();
    let packing = expand(&whole.spec).remove(0);
    let store = Store::open(&whole.store()).unwrap();
    let (status_whole, _, data) = store.read_job_data(&packing.id).unwrap();
    assert_eq!(status_whole, Status::Done);
    let rescales = data.results["rescales"] as usize;
    assert!(rescales > 40 && data.results["relaxations"] == 1.0, "{:?}", data.results);

    let parts = load(&campaign_file("frictional-parts", text)).unwrap();
    // the second stop 20 stints before the compression's end
    for budget in [20, rescales - 40] {
        let said = std::sync::Mutex::new(Vec::new());
        let options = RunOptions { stop_after_samples: Some(budget), checkpoint_seconds: 1e9, ..on_cpu() };
        let stopped = run(&parts, &options, &|_, line| said.lock().unwrap().push(line.to_string())).unwrap();
        assert!(stopped.interrupted, "stopped after {budget} stints");
        let said = said.into_inner().unwrap();
        assert!(said.iter().any(|l| l.contains("stopped; the preparation goes on from its checkpoint")), "{said:#?}");
        let held: Vec<_> = status(&parts).unwrap().into_iter().filter(|(_, s, _)| *s == Status::Running).collect();
        assert_eq!(held.len(), 1, "the packing holds a checkpoint after {budget} stints");
    }
    // a stop asked for in the middle of the relaxation (at FIRE's first report) keeps the checkpoint
    // written before it
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = stop.clone();
    let sink: rodpack_campaign::run::ProgressSink = std::sync::Arc::new(move |p| {
        if p.now.as_ref().is_some_and(|now| now.minimisation.is_some()) {
            flag.store(true, std::sync::atomic::Ordering::Relaxed);
        }
    });
    let said = std::sync::Mutex::new(Vec::new());
    let options = RunOptions { stop: Some(stop), progress: Some(sink), checkpoint_seconds: 1e9, ..on_cpu() };
    let stopped = run(&parts, &options, &|_, line| said.lock().unwrap().push(line.to_string())).unwrap();
    let said = said.into_inner().unwrap();
    assert!(stopped.interrupted && said.iter().any(|l| l.contains("stopped; the preparation goes on from its checkpoint")), "{said:#?}");
    let (_, bytes) = Store::open(&parts.store()).unwrap().read(&packing.id).unwrap();
    let (_, kept): (SystemState, rodpack_protocols::frictional_prepare::FrictionalPreparation) =
        rodpack_campaign::kept::decode(&bytes.unwrap()).unwrap();
    assert_eq!((kept.rescales as usize, kept.relaxations.len()), (rescales, 0), "the checkpoint is the compression's end");
    let resumed = run(&parts, &on_cpu(), &|_, _| {}).unwrap();
    assert!(!resumed.interrupted && resumed.failed.is_empty(), "{resumed:?}");
    let parts_store = Store::open(&parts.store()).unwrap();
    let (_, _, resumed_data) = parts_store.read_job_data(&packing.id).unwrap();
    let state = |s: &Store| {
        let (_, bytes) = s.read(&packing.id).unwrap();
        let (state, ()): (SystemState, ()) = rodpack_campaign::kept::decode(&bytes.unwrap()).unwrap();
        format!("{state:?}")
    };
    assert!(state(&store) == state(&parts_store), "the packing differs after two resumes");
    for key in ["phi_reached", "pressure", "contact_number", "at_cap_fraction", "tangential_energy", "md_steps", "rescales"] {
        assert_eq!(data.results[key].to_bits(), resumed_data.results[key].to_bits(), "{key}");
    }
}

/// The plan costs a frictional packing as its compression (from the dilute start to its `phi`, at its
/// rate and the law's default step) and its relaxation, not as a frictionless packing's FIRE alone.
#[test]
fn the_plan_costs_a_frictional_packing_by_its_compression_rate() {
    let steps = |extra: &str| {
        let text = format!("name: t\npacking: {{ n: 150, alpha: 1.0, phi: 0.66, seed: 1{extra} }}\n");
        let expansion = rodpack_campaign::jobs::expansion(&parse("t.yaml", &text).unwrap());
        rodpack_campaign::plan::plan(&expansion, 1e6, &Default::default()).jobs[0].estimated_steps
    };
    let fire = rodpack_campaign::plan::ASSUMED_FIRE_ITERATIONS;
    assert_eq!(steps(""), fire);
    let (slow, fast) =
        (steps(", law: { mu: 0.1 }, compression_rate: 1e-4") - fire, steps(", law: { mu: 0.1 }, compression_rate: 1e-3") - fire);
    // ln(4)/3 of linear strain at 1e-4 and the default step of the law (about 0.05 for alpha 1): thousands of steps
    assert!(slow > 10_000 && slow.abs_diff(10 * fast) <= 10, "{slow} and {fast}");
}
