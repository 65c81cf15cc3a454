//! Running a tiny campaign into a store on the CPU backend: every job done, a second run does nothing,
//! and a ramp stopped after a checkpoint and resumed ends with exactly the series of an uninterrupted run.

use rodpack_campaign::load::load;
use rodpack_campaign::run::{run, RunOptions};
use rodpack_campaign::status::{status, statuses};
use rodpack_campaign::store::indicators::TIME_STEP_OVER_NETWORK_LIMIT;
use rodpack_campaign::store::Status;
use rodpack_testkit::{campaign_file, on_cpu};
use std::path::{Path, PathBuf};

const TINY: &str = "
name: tiny
store: store
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }
law: { mu: [0.1, inf] }
protocols:
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.005, sampling: { smallest_strain: 1.0e-5, per_decade: 3, linear: 5 } }
  - { kind: quasistatic, strain_step: 1.0e-4, final_strain: 3.0e-4 }
";

fn campaign_in(tag: &str) -> PathBuf {
    campaign_file(&format!("run-{tag}"), TINY)
}

fn series(store: &Path, id: &str, name: &str) -> Vec<f64> {
    let f = hdf5::File::open(store.join("jobs").join(format!("{id}.h5"))).unwrap();
    f.dataset(&format!("series/{name}")).unwrap().read_raw::<f64>().unwrap()
}

/// Whether two series are the same, length and every bit.
fn identical(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn a_campaign_runs_once_and_a_second_run_does_nothing() {
    let file = campaign_in("once");
    let c = load(&file).unwrap();
    let first = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((first.done.len(), first.failed.len(), first.already_done.len()), (4, 0, 0));
    assert!(status(&c).unwrap().iter().all(|(_, s, _)| *s == Status::Done));
    let second = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((second.done.len(), second.already_done.len()), (0, 4));
    assert!(c.store().join("campaign.h5").exists());
    // no temporary generation is left behind
    let leftovers: Vec<_> = std::fs::read_dir(c.store().join("jobs"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

/// A runner killed after writing a job's results and before removing its claim leaves the claim behind:
/// the job is still done, and the next run clears the claim.
#[test]
fn a_claim_left_on_a_finished_job_does_not_make_it_running() {
    let file = campaign_in("left-claim");
    let c = load(&file).unwrap();
    run(&c, &on_cpu(), &|_, _| {}).unwrap();
    let (job, _, _) = status(&c).unwrap().into_iter().next().unwrap();
    let claim = c.store().join("jobs").join(format!("{}.claim", job.id));
    // a dead holder on this host: no process has pid 4e9
    let host = rodpack_campaign::claim::host_name();
    std::fs::write(&claim, format!("{host} 4000000000 1 1\n")).unwrap();
    let rows = status(&c).unwrap();
    assert!(rows.iter().all(|(_, s, _)| *s == Status::Done), "{rows:?}");
    // a live holder of a finished job does not make it running either
    std::fs::write(&claim, format!("{host} {} 1 0\n", std::process::id())).unwrap();
    assert!(status(&c).unwrap().iter().all(|(_, s, _)| *s == Status::Done));
    std::fs::write(&claim, format!("{host} 4000000000 1 1\n")).unwrap();
    let second = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!(second.already_done.len(), 4);
    assert!(!claim.exists(), "the stale claim of a finished job should be removed");
}

#[test]
fn two_workers_give_the_same_results_as_one() {
    let one = load(&campaign_in("one-worker")).unwrap();
    run(&one, &RunOptions { workers: 1, threads: 2, ..on_cpu() }, &|_, _| {}).unwrap();
    let two = load(&campaign_in("two-workers")).unwrap();
    let s = run(&two, &RunOptions { workers: 2, threads: 2, ..on_cpu() }, &|_, _| {}).unwrap();
    assert_eq!((s.done.len(), s.failed.len()), (4, 0));
    let mut compared = 0;
    for (job, status, _) in status(&one).unwrap() {
        assert_eq!(status, Status::Done);
        if job.kind() != rodpack_campaign::jobs::JobKind::Packing {
            for name in ["shear_stress", "strain", "energy_balance_residual"] {
                let (a, b) = (series(&one.store(), &job.id, name), series(&two.store(), &job.id, name));
                assert!(a.len() >= 3, "{name} of {} has {} samples", job.id, a.len());
                assert!(identical(&a, &b), "{name} of {} depends on the workers", job.id);
            }
            compared += 1;
        }
    }
    assert_eq!(compared, 3, "two ramps and a quasistatic run");
}

#[test]
fn an_interrupted_ramp_resumes_to_the_same_series() {
    let whole = load(&campaign_in("whole")).unwrap();
    run(&whole, &on_cpu(), &|_, _| {}).unwrap();

    let parts = load(&campaign_in("parts")).unwrap();
    let stopped = run(&parts, &RunOptions { stop_after_samples: Some(4), checkpoint_seconds: 1e9, ..on_cpu() }, &|_, _| {}).unwrap();
    assert!(stopped.interrupted);
    let running: Vec<_> = status(&parts).unwrap().into_iter().filter(|(_, s, _)| *s == Status::Running).collect();
    assert_eq!(running.len(), 1, "one ramp holds a checkpoint");
    let resumed = run(&parts, &on_cpu(), &|_, _| {}).unwrap();
    assert!(!resumed.interrupted && resumed.failed.is_empty());
    let id = &running[0].0.id;
    for name in ["shear_stress", "strain", "energy_balance_residual", "sliding_contacts"] {
        let (a, b) = (series(&whole.store(), id, name), series(&parts.store(), id, name));
        assert!(a.len() > 4, "{name} has {} samples: the ramp was not stopped part way", a.len());
        assert!(identical(&a, &b), "{name} differs after resume");
    }
}

/// `campaign status` reads where a stopped quasistatic run stands from its checkpoint, as a ramp's.
#[test]
fn the_status_of_a_stopped_quasistatic_run_gives_its_increments() {
    let text = "name: q\nstore: store\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }\nprotocols:\n  - { kind: quasistatic, strain_step: 1.0e-4, final_strain: 5.0e-4 }\n";
    let c = load(&campaign_file("status-quasistatic", text)).unwrap();
    let stopped = run(&c, &RunOptions { stop_after_samples: Some(2), checkpoint_seconds: 1e9, ..on_cpu() }, &|_, _| {}).unwrap();
    assert!(stopped.interrupted);
    let row = statuses(&c).unwrap().into_iter().find(|s| s.kind == "quasistatic").unwrap();
    let p = row.progress.expect("the progress of its checkpoint");
    assert_eq!((p.samples_done, p.samples_total), (2, 5));
    assert!((p.fraction - 0.4).abs() < 1e-12 && (p.strain - 2e-4).abs() < 1e-12, "{p:?}");
}

/// A checkpoint another build wrote in another format (its header's run format changed in place, as a
/// build with another layout of the ramp would write it) is never read as this build's: the job is left
/// as its file holds it, counted failed, and `restart_unreadable` starts it again to the same series.
#[test]
fn a_checkpoint_of_another_format_is_left_or_started_again() {
    let whole = load(&campaign_in("format-whole")).unwrap();
    run(&whole, &on_cpu(), &|_, _| {}).unwrap();
    let parts = load(&campaign_in("format-parts")).unwrap();
    run(&parts, &RunOptions { stop_after_samples: Some(4), checkpoint_seconds: 1e9, ..on_cpu() }, &|_, _| {}).unwrap();
    let running: Vec<_> = status(&parts).unwrap().into_iter().filter(|(_, s, _)| *s == Status::Running).collect();
    let id = running[0].0.id.clone();
    let path = parts.store().join("jobs").join(format!("{id}.h5"));
    // the header: magic (8), `what` (u64 length and its bytes), then the state's format and the run's (u32)
    let patched = {
        let f = hdf5::File::open_rw(&path).unwrap();
        let d = f.dataset("checkpoint/state").unwrap();
        let mut bytes = d.read_raw::<u8>().unwrap();
        assert_eq!(&bytes[..7], b"rodpack", "a headed checkpoint");
        let what = u64::from_le_bytes(bytes[8..16].try_into().unwrap()) as usize;
        assert_eq!(&bytes[16..16 + what], b"ramp checkpoint");
        let at = 16 + what + 4;
        bytes[at..at + 4].copy_from_slice(&7u32.to_le_bytes());
        d.write_raw(&bytes).unwrap();
        bytes
    };
    let said = std::sync::Mutex::new(Vec::new());
    let left = run(&parts, &on_cpu(), &|_, line| said.lock().unwrap().push(line.to_string())).unwrap();
    assert_eq!(left.failed.len(), 1, "{left:?}");
    let reason = &left.failed[0].reason;
    assert!(reason.contains("format 1 of the state and 7 of the run") && reason.contains("--restart-unreadable"), "{reason}");
    let kept = hdf5::File::open(&path).unwrap().dataset("checkpoint/state").unwrap().read_raw::<u8>().unwrap();
    assert_eq!(kept, patched, "the job's file, its checkpoint with it, is left as it was");
    assert!(said.lock().unwrap().iter().any(|l| l.contains("left as it is")));
    // and `campaign status` says why it stands still
    let note = statuses(&parts).unwrap().into_iter().find(|s| s.id == id).unwrap().note;
    assert!(note.contains("7 of the run") && note.contains("--restart-unreadable"), "{note}");
    let again = run(&parts, &RunOptions { restart_unreadable: true, ..on_cpu() }, &|_, _| {}).unwrap();
    assert!(again.failed.is_empty() && again.done.contains(&id), "{again:?}");
    let (a, b) = (series(&whole.store(), &id, "shear_stress"), series(&parts.store(), &id, "shear_stress"));
    assert!(identical(&a, &b), "the ramp started again ends as an uninterrupted one");
}

#[test]
fn shards_keep_a_packing_with_its_jobs_and_cover_every_job_once() {
    let text = "name: s\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: [1, 2, 3] }\nlaw: { mu: [0.1, inf] }\nprotocols:\n  - { kind: ramp, strain_rate: 1e-3, final_strain: 0.01 }\n";
    let jobs = rodpack_campaign::jobs::expand(&rodpack_campaign::load::parse("s.yaml", text).unwrap());
    let shard = rodpack_campaign::run::shards(&jobs, 2);
    let by_id: std::collections::HashMap<&str, usize> = jobs.iter().zip(&shard).map(|(j, s)| (j.id.as_str(), *s)).collect();
    for (j, s) in jobs.iter().zip(&shard) {
        if let Some(p) = &j.depends_on {
            assert_eq!(by_id[p.as_str()], *s, "a shear job shares its packing's shard");
        }
    }
    assert_eq!(shard.len(), jobs.len());
    assert!(shard.iter().all(|s| *s < 2), "{shard:?}");
    // three packings dealt round-robin: two in shard 0, one in shard 1, each with its two ramps
    assert_eq!(shard.iter().filter(|s| **s == 0).count(), 2 * 3);
    assert_eq!(shard.iter().filter(|s| **s == 1).count(), 3);
}

#[test]
fn a_live_claim_is_left_alone_and_a_stale_one_is_taken_over() {
    let file = campaign_in("claims");
    let c = load(&file).unwrap();
    let jobs = rodpack_campaign::jobs::expand(&c.spec);
    let packing = &jobs[0];
    let dir = c.store().join("jobs");
    std::fs::create_dir_all(&dir).unwrap();
    let host = rodpack_campaign::claim::host_name();
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs();
    // a live holder: this very process
    std::fs::write(dir.join(format!("{}.claim", packing.id)), format!("{host} {} {now}\n", std::process::id())).unwrap();
    let log = std::sync::Mutex::new(Vec::new());
    let s = run(&c, &on_cpu(), &|_, l| log.lock().unwrap().push(l.to_string())).unwrap();
    assert!(!s.busy.is_empty(), "{log:?}");
    let held = statuses(&c).unwrap().into_iter().find(|s| s.id == packing.id).unwrap();
    assert!(held.state == Status::Running && held.holder.is_some(), "{held:?}");
    // a dead holder on this host: taken over, and said so
    std::fs::write(dir.join(format!("{}.claim", packing.id)), format!("{host} 4000000000 {now}\n")).unwrap();
    let log = std::sync::Mutex::new(Vec::new());
    let s = run(&c, &on_cpu(), &|_, l| log.lock().unwrap().push(l.to_string())).unwrap();
    assert_eq!(s.failed.len(), 0);
    let log = log.into_inner().unwrap();
    assert!(log.iter().any(|l| l.contains("taking over the stale claim")), "{log:?}");
    assert!(status(&c).unwrap().iter().all(|(_, st, _)| *st == Status::Done));
    assert!(!dir.join(format!("{}.claim", packing.id)).exists(), "claims are released");
}

/// Two aspect ratios, each with its own `phi` and `n` (one of them `n: auto`), run into one store whose
/// index lists every job with the ramps' headline results.
#[test]
fn a_campaign_of_two_grids_runs_into_one_store() {
    let text = "name: grids\nstore: store\npacking:\n  - { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }\n  \
                - { n: auto, alpha: 0.5, phi: 0.8, seed: 1, fire_tolerance: 1.0e-8 }\nlaw: { mu: 0.1 }\nprotocols:\n  \
                - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.005, modulus_window: [1.0e-4, 1.0e-3], \
                sampling: { smallest_strain: 1.0e-5, per_decade: 3, linear: 5 } }\n";
    let c = load(&campaign_file("run-grids", text)).unwrap();
    let s = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((s.done.len(), s.failed.len(), s.skipped.len()), (4, 0, 0));
    let f = hdf5::File::open(c.store().join("campaign.h5")).unwrap();
    let strings = |name: &str| -> Vec<String> {
        let v: Vec<hdf5::types::VarLenUnicode> = f.dataset(name).unwrap().read_raw().unwrap();
        v.iter().map(|s| s.as_str().to_string()).collect()
    };
    let jobs = rodpack_campaign::jobs::expand(&c.spec);
    assert_eq!(strings("index/id"), jobs.iter().map(|j| j.id.clone()).collect::<Vec<_>>());
    assert!(strings("index/status").iter().all(|s| s == "done"));
    let column = |name: &str| f.dataset(&format!("index/{name}")).unwrap().read_raw::<f64>().unwrap();
    assert_eq!(&column("alpha")[..2], [1.0, 0.5], "the packings of both grids");
    assert_eq!(strings("index/depends_on")[2..], [jobs[0].id.clone(), jobs[1].id.clone()]);
    // the window given is the window used (widened by half a step at each end), beside the headline results
    assert_eq!(&column("modulus_window_lo")[2..], [1.0e-4, 1.0e-4]);
    assert!(column("result_modulus_window_lo")[2..].iter().all(|lo| *lo > 0.8e-4 && *lo <= 1.0e-4));
    assert!(column("result_modulus_window_hi")[2..].iter().all(|hi| *hi >= 1.0e-3 && *hi < 1.02e-3));
    assert!(column("result_modulus")[2..].iter().all(|g| g.is_finite() && *g > 0.0));
    for name in ["crossover_strain", "plateau_stress", "large_strain_modulus", "side_contact_modulus", "end_contact_rod_fraction"] {
        assert!(f.dataset(&format!("index/result_{name}")).is_ok(), "no column result_{name}");
    }
}

/// `mu: [0.1, 0.1]` is one job per packing, and a store left with the temporary files of the index writes
/// that failed on a duplicated id (as older versions left it) is cleaned on the next run.
#[test]
fn a_repeated_value_runs_once_and_leftover_temporaries_are_removed() {
    let text = TINY.replace("mu: [0.1, inf]", "mu: [0.1, 0.1]");
    let c = load(&campaign_file("run-repeated", &text)).unwrap();
    let jobs_dir = c.store().join("jobs");
    std::fs::create_dir_all(&jobs_dir).unwrap();
    let an_hour_ago = std::time::SystemTime::now() - std::time::Duration::from_secs(3600);
    let leftovers = [c.store().join("campaign.h5.4000000.tmp"), jobs_dir.join("0123456789abcdef.h5.4000000.tmp")];
    for path in &leftovers {
        std::fs::write(path, "an unfinished generation").unwrap();
        std::fs::File::options().write(true).open(path).unwrap().set_modified(an_hour_ago).unwrap();
    }
    let log = std::sync::Mutex::new(Vec::new());
    let s = run(&c, &on_cpu(), &|_, l| log.lock().unwrap().push(l.to_string())).unwrap();
    assert_eq!((s.done.len(), s.failed.len()), (3, 0), "a packing, one ramp and one quasistatic run");
    assert!(leftovers.iter().all(|p| !p.exists()));
    assert_eq!(log.into_inner().unwrap().iter().filter(|l| l.starts_with("removed ")).count(), 2);
    let again = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((again.done.len(), again.already_done.len(), again.failed.len()), (0, 3, 0));
}

/// A packing far below jamming is recorded as not jammed; its shear jobs are skipped with the reason, the
/// rest of the campaign runs, and the packing's log shows FIRE at work.
#[test]
fn shear_jobs_on_a_packing_below_jamming_are_skipped_with_the_reason() {
    let text = TINY.replace("phi: 0.76, seed: 1", "phi: [0.3, 0.76], seed: 1");
    let c = load(&campaign_file("run-unjammed", &text)).unwrap();
    let s = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((s.done.len(), s.failed.len(), s.skipped.len()), (2 + 3, 0, 3), "both packings and the jammed one's 3 shear jobs");
    let rows = status(&c).unwrap();
    let jobs = rodpack_campaign::jobs::expand(&c.spec);
    let dilute = jobs.iter().find(|j| j.real("phi") == Some(0.3)).unwrap();
    let store = rodpack_campaign::store::Store::open(&c.store()).unwrap();
    let results = store.read_results(&dilute.id);
    assert_eq!(results["jammed"], 0.0);
    // the reason is the jamming rule's own words for the packing's record
    let spec = dilute.spec.packing().unwrap();
    let rule =
        rodpack_protocols::prepare::below_jamming(results["pressure"], 1.0, spec.fire_tolerance, results["rattlers"] as usize, spec.n);
    for (job, st, why) in &rows {
        if job.depends_on.as_deref() == Some(dilute.id.as_str()) {
            assert_eq!(*st, Status::Skipped);
            assert!(why.starts_with("packing below jamming: ") && Some(why) == rule.as_ref(), "{why} {rule:?}");
        } else {
            assert_eq!(*st, Status::Done, "{job:?}");
        }
    }
    let log = std::fs::read_to_string(store.log_path(&dilute.id)).unwrap();
    assert!(log.contains("FIRE iteration") && log.contains("done: FIRE converged") && log.contains("below jamming"), "{log}");
    // a second run decides again and changes nothing
    let again = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((again.done.len(), again.skipped.len(), again.failed.len()), (0, 3, 0));
    let plan = rodpack_campaign::plan::plan(
        &rodpack_campaign::jobs::expansion(&c.spec),
        1e6,
        &rows.iter().map(|(j, s, why)| (j.id.clone(), (*s, why.clone()))).collect(),
    );
    assert!(plan.table().contains("skipped: 3 jobs: packing below jamming"), "{}", plan.table());
}

/// A campaign of packings alone runs, and records whether each carries load.
#[test]
fn a_campaign_of_packings_alone_runs() {
    let text = "name: phi-j\nstore: store\npacking: { n: 150, alpha: 1.0, phi: [0.3, 0.76], seed: 1, fire_tolerance: 1.0e-8 }\n";
    let c = load(&campaign_file("run-packings", text)).unwrap();
    let s = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((s.done.len(), s.failed.len()), (2, 0));
    let f = hdf5::File::open(c.store().join("campaign.h5")).unwrap();
    let jammed: Vec<f64> = f.dataset("index/result_jammed").unwrap().read_raw().unwrap();
    assert_eq!(jammed, [0.0, 1.0]);
}

/// `--batch`: on the GPU the ramps and oscillations of one packing go together, up to the size, in plan
/// order; quasistatic runs and packings alone; on the CPU every job alone. The size reads as the command
/// line writes it.
#[test]
fn batches_group_the_ramps_and_oscillations_of_one_packing() {
    use rodpack_campaign::jobs::JobKind;
    use rodpack_campaign::run::{groups, BatchSize};
    use rodpack_engine::select::BackendChoice;
    let text = "name: b\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: [1, 2] }\nlaw: { mu: [0.1, 0.2, inf] }\nprotocols:\n  - { kind: ramp, strain_rate: 1e-3, final_strain: 0.01 }\n  - { kind: oscillate, amplitude: 1.0e-3, strain_rate: 1.0e-3, cycles: 1, samples_per_cycle: 8 }\n  - { kind: quasistatic, strain_step: 1.0e-4, final_strain: 3.0e-4 }\n";
    let jobs = rodpack_campaign::jobs::expand(&rodpack_campaign::load::parse("b.yaml", text).unwrap());
    let shear: Vec<&rodpack_campaign::jobs::Job> = jobs.iter().filter(|j| j.kind() != JobKind::Packing).collect();
    // per packing three ramps, three oscillations (one per mu) and one quasistatic run
    assert_eq!(shear.len(), 2 * 7);
    assert_eq!(shear.iter().filter(|j| j.kind() == JobKind::Quasistatic).count(), 2);
    let sizes = |batch: &str, backend| {
        let g = groups(&shear, batch.parse().unwrap(), backend);
        // every job once, in plan order within each group, and a group is of one packing and batchable kinds
        let mut all: Vec<&str> = g.iter().flatten().map(|j| j.id.as_str()).collect();
        all.sort();
        let mut want: Vec<&str> = shear.iter().map(|j| j.id.as_str()).collect();
        want.sort();
        assert_eq!(all, want);
        for group in g.iter().filter(|g| g.len() > 1) {
            assert!(group.iter().all(|j| j.depends_on == group[0].depends_on && j.kind() != JobKind::Quasistatic), "{group:?}");
        }
        let mut s: Vec<usize> = g.iter().map(|g| g.len()).collect();
        s.sort();
        s
    };
    let alone = vec![1; 14];
    assert_eq!(sizes("1", BackendChoice::Gpu), alone);
    assert_eq!(sizes("4", BackendChoice::Cpu), alone);
    assert_eq!(sizes("auto", BackendChoice::Cpu), alone);
    // per packing: the six ramps and oscillations together, the quasistatic run alone
    assert_eq!(sizes("auto", BackendChoice::Gpu), vec![1, 1, 6, 6]);
    assert_eq!(sizes("4", BackendChoice::Gpu), vec![1, 1, 2, 2, 4, 4]);
    assert_eq!("auto".parse::<BatchSize>(), Ok(BatchSize::Auto));
    assert_eq!("8".parse::<BatchSize>(), Ok(BatchSize::Fixed(8)));
    assert_eq!(BatchSize::default(), BatchSize::Fixed(1));
    for bad in ["0", "-2", "all", ""] {
        let e = bad.parse::<BatchSize>().unwrap_err();
        assert!(e.contains("give auto or a whole number"), "{e}");
    }
}

const SNAPSHOTS: &str = "
name: snapshots
store: store
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }
law: { mu: 0.1 }
protocols:
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.005, snapshots: [2.5e-3, 1.0e-4],
      sampling: { smallest_strain: 1.0e-5, per_decade: 3, linear: 5 } }
";

/// Every snapshot of a job file, by path, as bits.
fn snapshot_bits(store: &Path, id: &str) -> Vec<(String, Vec<u64>)> {
    rodpack_testkit::snapshot_bits(&hdf5::File::open(store.join("jobs").join(format!("{id}.h5"))).unwrap())
}

/// A ramp keeps its configuration and contact network at the strains asked for, each on a sample (one of
/// them off the log and linear schedule, so a sample is added there), with as many contacts as the
/// series' contact number at that sample says; and a ramp stopped between them and resumed keeps the same
/// snapshots, bit for bit.
#[test]
fn a_ramp_keeps_snapshots_on_its_samples_and_a_resumed_one_the_same() {
    let whole = load(&campaign_file("snap-whole", SNAPSHOTS)).unwrap();
    let s = run(&whole, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((s.done.len(), s.failed.len()), (2, 0));
    let ramp = rodpack_campaign::jobs::expand(&whole.spec).pop().unwrap();
    assert_eq!(ramp.parameters()["snapshots"], rodpack_campaign::jobs::Value::Text("0.0001,0.0025".into()));
    let f = hdf5::File::open(whole.store().join("jobs").join(format!("{}.h5", ramp.id))).unwrap();
    let strain = series(&whole.store(), &ramp.id, "strain");
    let z = series(&whole.store(), &ramp.id, "contact_number");
    // the schedule without snapshots has no sample within 1e-4 of 2.5e-3: one was added
    assert!(strain.iter().any(|g| (g - 2.5e-3).abs() < 1e-6), "{strain:?}");
    for (k, want) in [(0, 1e-4), (1, 2.5e-3)] {
        let g = f.group(&format!("snapshots/{k}")).unwrap();
        let attr = |name: &str| g.attr(name).unwrap().read_scalar::<f64>().unwrap();
        assert_eq!(attr("requested_strain"), want);
        let at = strain.iter().position(|s| s.to_bits() == attr("strain").to_bits()).expect("the snapshot's strain is a sample's");
        // at the step nearest the strain asked for
        let per_step = 1.0e-3 * f.group("cost").unwrap().attr("time_step").unwrap().read_scalar::<f64>().unwrap();
        assert!((attr("strain") - want).abs() <= 0.5 * per_step * (1.0 + 1e-9), "{} for {want}", attr("strain"));
        let pairs = g.dataset("contacts/pairs").unwrap();
        assert_eq!(pairs.shape()[1], 2);
        assert_eq!(2.0 * pairs.shape()[0] as f64 / 150.0, z[at], "z = 2 N_c / N at sample {at}");
        assert_eq!(g.dataset("positions").unwrap().shape(), [150, 3]);
        let box_lengths: Vec<f64> = g.dataset("box").unwrap().read_raw().unwrap();
        assert!((attr("shear_offset") - (attr("strain") * box_lengths[1]).rem_euclid(box_lengths[0])).abs() < 1e-12);
        // the tangential forces are across the normals
        let (n, t): (Vec<f64>, Vec<f64>) = (
            g.dataset("contacts/normals").unwrap().read_raw().unwrap(),
            g.dataset("contacts/tangential_forces").unwrap().read_raw().unwrap(),
        );
        assert!(n.chunks(3).zip(t.chunks(3)).all(|(n, t)| (n[0] * t[0] + n[1] * t[1] + n[2] * t[2]).abs() < 1e-12));
    }
    assert!(f.group("snapshots/2").is_err(), "two snapshots asked for");

    // stopped after the first snapshot (the 4th sample, 1e-4) and before the second
    let parts = load(&campaign_file("snap-parts", SNAPSHOTS)).unwrap();
    let stopped = run(&parts, &RunOptions { stop_after_samples: Some(6), checkpoint_seconds: 1e9, ..on_cpu() }, &|_, _| {}).unwrap();
    assert!(stopped.interrupted);
    assert_eq!(snapshot_bits(&parts.store(), &ramp.id).len(), 8, "the checkpoint keeps the first snapshot");
    run(&parts, &on_cpu(), &|_, _| {}).unwrap();
    let expected = snapshot_bits(&whole.store(), &ramp.id);
    assert_eq!(expected.len(), 16);
    assert!(snapshot_bits(&parts.store(), &ramp.id) == expected, "the snapshots differ after resume");
    for name in ["strain", "shear_stress"] {
        assert!(identical(&series(&whole.store(), &ramp.id, name), &series(&parts.store(), &ramp.id, name)));
    }
}

/// A job file write that the file system refuses for want of space (the temporary generation is a link to
/// `/dev/full`, whose every write fails with ENOSPC) ends the run with one line, without HDF5's error
/// stack, and leaves no temporary file; the next run (space freed) finishes the campaign.
#[test]
fn a_full_disk_is_said_in_one_line_and_the_next_run_finishes() {
    let c = load(&campaign_file("full-disk", TINY)).unwrap();
    let packing = rodpack_campaign::jobs::expand(&c.spec).remove(0);
    let jobs_dir = c.store().join("jobs");
    std::fs::create_dir_all(&jobs_dir).unwrap();
    let tmp = jobs_dir.join(format!("{}.h5.{}.tmp", packing.id, std::process::id()));
    std::os::unix::fs::symlink("/dev/full", &tmp).unwrap();
    let e = run(&c, &on_cpu(), &|_, _| {}).expect_err("the write fails");
    assert_eq!(
        e.to_string(),
        format!("no space left on device while writing jobs/{}.h5: nothing finished is lost; free space and run again", packing.id)
    );
    assert!(std::fs::symlink_metadata(&tmp).is_err(), "the temporary generation is removed");
    let s = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((s.done.len(), s.failed.len()), (4, 0));
}

/// The temporary generation of a job file whose writer is dead (no process with its pid on this host) is
/// removed by the next run however new it is; a live writer's, and one claimed from another host, stay.
#[test]
fn the_temporaries_of_dead_writers_are_removed() {
    let c = load(&campaign_file("dead-writers", "name: d\nstore: store\npacking: { n: 150, alpha: 1.0, phi: 0.3, seed: 1 }\n")).unwrap();
    let store = rodpack_campaign::store::Store::open(&c.store()).unwrap();
    let dir = store.jobs_dir();
    let path = |id: &str, pid: u32| dir.join(format!("{id}.h5.{pid}.tmp"));
    let (dead, live, elsewhere) =
        (path("00000000000000aa", 4_000_000_000), path("00000000000000bb", std::process::id()), path("00000000000000cc", 4_000_000_000));
    for p in [&dead, &live, &elsewhere] {
        std::fs::write(p, "an unfinished generation").unwrap();
    }
    std::fs::write(dir.join("00000000000000cc.claim"), "another-host 4000000000 1 1\n").unwrap();
    assert_eq!(store.remove_leftover_temporaries(&rodpack_campaign::claim::claimed_elsewhere(&store.jobs_dir())), vec![dead.clone()]);
    assert!(!dead.exists() && live.exists() && elsewhere.exists());
}

/// A study over four aspect ratios in one file (each with its own `phi` list and `n: auto`) plans and runs
/// into one store, whose index lists every job with its own alpha, phi and n. The packings are dilute
/// (so the test is quick): their ramps are skipped, which is what a `phi_J` scan starts with.
#[test]
fn a_study_over_four_aspect_ratios_runs_into_one_store() {
    let text = "name: four-alpha\nstore: store\npacking:\n\
        \x20 - { n: auto, alpha: 5.0, phi: [0.05, 0.10], seed: 1, fire_tolerance: 1.0e-8 }\n\
        \x20 - { n: auto, alpha: 10.0, phi: 0.04, seed: 1, fire_tolerance: 1.0e-8 }\n\
        \x20 - { n: auto, alpha: 20.0, phi: 0.02, seed: 1, fire_tolerance: 1.0e-8 }\n\
        \x20 - { n: auto, alpha: 40.0, phi: 0.01, seed: 1, fire_tolerance: 1.0e-8 }\n\
        law: { mu: 10 }\nprotocols:\n  - { kind: ramp, strain_rate: 1.0e-4, final_strain: 1.0e-3 }\n";
    let c = load(&campaign_file("run-four-alpha", text)).unwrap();
    let s = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((s.done.len(), s.failed.len(), s.skipped.len()), (5, 0, 5));
    let f = hdf5::File::open(c.store().join("campaign.h5")).unwrap();
    let column = |name: &str| -> Vec<f64> { f.dataset(&format!("index/{name}")).unwrap().read_raw().unwrap() };
    let (kinds, alpha, phi, n): (Vec<hdf5::types::VarLenUnicode>, _, _, _) =
        (f.dataset("index/kind").unwrap().read_raw().unwrap(), column("alpha"), column("phi"), column("n"));
    let mut packings: Vec<(f64, f64, f64)> =
        (0..kinds.len()).filter(|&k| kinds[k].as_str() == "packing").map(|k| (alpha[k], phi[k], n[k])).collect();
    packings.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let pairs: Vec<(f64, f64)> = packings.iter().map(|p| (p.0, p.1)).collect();
    assert_eq!(pairs, [(5.0, 0.05), (5.0, 0.10), (10.0, 0.04), (20.0, 0.02), (40.0, 0.01)], "only the listed pairs");
    // n: auto is the box rule's smallest even n: it grows with alpha (box of three rod lengths)
    assert!(packings.iter().all(|p| p.2 >= 2.0 && p.2 % 2.0 == 0.0), "{packings:?}");
    assert!(packings[3].2 > packings[2].2 && packings[4].2 > packings[3].2, "{packings:?}");
    assert_eq!(kinds.len(), 10, "five packings and a ramp on each");
}

const STEP_RULES: &str = "
name: step-rules
store: store
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }
law: { mu: 0.5 }
protocols:
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 1.0e-3, time_step_per_period: [64, 32], time_step_over_limit: 0.5 }
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 1.0e-3 }
";

/// The rules measured on the packing's contact network: a fraction of its limit, steps per period of its
/// stiffest mode.
#[test]
fn time_steps_by_the_limit_and_by_the_period_are_those_of_the_packings_network() {
    let c = load(&campaign_file("step-rules", STEP_RULES)).unwrap();
    let s = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((s.done.len(), s.failed.len()), (5, 0), "a packing and four ramps");
    let store = rodpack_campaign::store::Store::open(&c.store()).unwrap();
    let jobs = rodpack_campaign::jobs::expand(&c.spec);
    let data = |key: &str, v: f64| {
        let job = jobs.iter().find(|j| j.real(key) == Some(v)).unwrap_or_else(|| panic!("no job with {key} {v}"));
        store.read_job_data(&job.id).unwrap().2
    };
    let default = jobs
        .iter()
        .find(|j| {
            j.kind() == rodpack_campaign::jobs::JobKind::Ramp
                && j.real("time_step_over_limit").is_none()
                && j.real("time_step_per_period").is_none()
        })
        .unwrap();
    let default = store.read_job_data(&default.id).unwrap().2;
    let (p64, p32, half) = (data("time_step_per_period", 64.0), data("time_step_per_period", 32.0), data("time_step_over_limit", 0.5));
    let dt = |d: &rodpack_campaign::store::JobData| d.cost["time_step"];
    // twice the steps per period, half the step; neither the default
    assert!((dt(&p64) * 64.0 / (dt(&p32) * 32.0) - 1.0).abs() < 1e-12, "{} {}", dt(&p64), dt(&p32));
    assert!(dt(&p32) != dt(&default) && dt(&p64) != dt(&default));
    // the indicator is against the same limit as the rule
    assert!((half.indicators[TIME_STEP_OVER_NETWORK_LIMIT] - 0.5).abs() < 1e-9, "{:?}", half.indicators);
    assert!((dt(&p32) / dt(&half) - p32.indicators[TIME_STEP_OVER_NETWORK_LIMIT] / 0.5).abs() < 1e-9);
    // the budget misses more the longer the step (measured: 64 per period, the default, 32 per period and half
    // the limit at steps 0.0166, 0.0197, 0.0332, 0.110 miss 2.5e-3, 3.0e-3, 5.2e-3, 2.0e-2 of the work)
    let budget = |d: &rodpack_campaign::store::JobData| d.indicators["energy_balance_relative"].abs();
    let mut by_step = [&p64, &default, &p32, &half];
    by_step.sort_by(|a, b| dt(a).total_cmp(&dt(b)));
    assert!(by_step.windows(2).all(|w| budget(w[0]) < budget(w[1])), "{:?}", by_step.map(|d| (dt(d), budget(d))));
}

/// A packing whose FIRE cannot improve (a tolerance below round-off) stops as stalled and fails with the
/// diagnosis and the command that reproduces it, instead of running to the iteration limit; its shear
/// job fails with it.
#[test]
fn a_packing_whose_fire_stalls_fails_with_the_diagnosis_and_the_command_that_reproduces_it() {
    let file = campaign_file(
        "run-stalled",
        "name: stalled\nstore: store\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-300 }\n\
         protocols:\n  - { kind: quasistatic, strain_step: 1.0e-4, final_strain: 2.0e-4 }\n",
    );
    let c = load(&file).unwrap();
    let s = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((s.done.len(), s.failed.len()), (0, 2), "{s:?}");
    let rows = status(&c).unwrap();
    let (_, state, note) = rows.iter().find(|(j, _, _)| j.depends_on.is_none()).unwrap();
    assert_eq!(*state, Status::Failed);
    assert!(note.contains("FIRE stalled: in the last 20000 iterations"), "{note}");
    assert!(note.contains("to reproduce: rodpack bench prepare --case 1:0.76 --n 150 --seed 1 --tolerance 1e-300"), "{note}");
}

/// A quasistatic block with a law of its own is the frictional zero-rate limit: its jobs carry the law's
/// parameters (the frictionless block's do not, so its ids stay), run on the CPU, and at `mu = inf` store a
/// modulus well above the frictionless one of the same packing.
#[test]
fn a_quasistatic_block_with_its_own_law_runs_frictional_and_stiffer() {
    let text = "
name: frictional
store: store
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-9 }
protocols:
  - { kind: quasistatic, strain_step: 1.0e-5, final_strain: 1.0e-4 }
  - { kind: quasistatic, strain_step: 1.0e-5, final_strain: 1.0e-4, law: { mu: [inf, 0] } }
";
    let file = campaign_file("run-frictional-qs", text);
    let c = load(&file).unwrap();
    let jobs = rodpack_campaign::jobs::expand(&c.spec);
    let qs: Vec<_> = jobs.iter().filter(|j| j.depends_on.is_some()).collect();
    assert_eq!(qs.len(), 3);
    assert!(!qs[0].parameters().contains_key("mu") && qs[1].parameters().contains_key("mu"), "{:?}", qs[1].parameters());
    let summary = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((summary.done.len(), summary.failed.len()), (4, 0), "{summary:?}");
    let store = rodpack_campaign::store::Store::open(&c.store()).unwrap();
    let modulus = |id: &str| store.read_results(id)["modulus"];
    let (free, inf, zero) = (modulus(&qs[0].id), modulus(&qs[1].id), modulus(&qs[2].id));
    assert!(inf > 2.0 * free, "mu = inf {inf} against frictionless {free}");
    assert_eq!(zero.to_bits(), free.to_bits(), "mu = 0 is the frictionless reference");
}

/// A frictional quasistatic block with logarithmic increments and a strain cycle runs from the campaign
/// file: its strain series goes to the amplitude and back through its negative, and the record holds the
/// start-up's results beside the cycle's moduli (a loop: the loss modulus is positive). Stopped after 12
/// increments (a checkpoint) and run again, it ends with the same bits as the run that was not stopped.
#[test]
fn a_quasistatic_cycle_with_logarithmic_increments_runs_from_a_campaign_file_and_resumes_exactly() {
    let text = "
name: cycle
store: store
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-9 }
protocols:
  - { kind: quasistatic, strain_step: 2.0e-4, final_strain: 1.0e-3, first_strain: 1.0e-7, strain_steps_per_decade: 3, cycles: 1, law: { mu: 1.0e-3 } }
";
    let file = campaign_file("run-qs-cycle", text);
    let c = load(&file).unwrap();
    let summary = run(&c, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!((summary.done.len(), summary.failed.len()), (2, 0), "{summary:?}");
    let jobs = rodpack_campaign::jobs::expand(&c.spec);
    let qs = jobs.iter().find(|j| j.depends_on.is_some()).unwrap();
    assert_eq!(qs.parameters()["cycles"].to_string(), "1");
    let store = rodpack_campaign::store::Store::open(&c.store()).unwrap();
    let (_, _, data) = store.read_job_data(&qs.id).unwrap();
    let (lo, hi) = data.strain.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &g| (a.min(g), b.max(g)));
    assert!((hi - 1e-3).abs() < 1e-12 && (lo + 1e-3).abs() < 1e-12, "the strain spans -A..A: {lo:e} {hi:e}");
    let r = &data.results;
    assert!(r["storage_modulus"] > 0.0 && r["loss_modulus"] > 0.0 && r["modulus"] > r["storage_modulus"], "{r:?}");
    assert!(r.contains_key("crossover_strain") && r["all_converged"] == 1.0, "{r:?}");
    let parts = load(&campaign_file("run-qs-cycle-parts", text)).unwrap();
    let stopped = run(&parts, &RunOptions { stop_after_samples: Some(12), checkpoint_seconds: 1e9, ..on_cpu() }, &|_, _| {}).unwrap();
    assert!(stopped.interrupted);
    let held: Vec<_> = status(&parts).unwrap().into_iter().filter(|(_, s, _)| *s == Status::Running).collect();
    assert_eq!(held.len(), 1, "the quasistatic run holds a checkpoint");
    assert_eq!(series(&parts.store(), &qs.id, "strain").len(), 12, "its series so far");
    let resumed = run(&parts, &on_cpu(), &|_, _| {}).unwrap();
    assert!(!resumed.interrupted && resumed.failed.is_empty(), "{resumed:?}");
    for name in ["shear_stress", "strain", "coulomb_dissipation", "sliding_contacts"] {
        let (a, b) = (series(&c.store(), &qs.id, name), series(&parts.store(), &qs.id, name));
        assert!(a.len() > 12 && identical(&a, &b), "{name} differs after resume ({} and {} samples)", a.len(), b.len());
    }
}
