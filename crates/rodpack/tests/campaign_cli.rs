//! `rodpack campaign` as a user runs it: kills at random moments, two runners on one store, bad input,
//! and the Slurm script. The campaigns say `backend: cpu`, so that they test the same thing on a machine
//! with a GPU (the GPU campaign is `gpu_campaign.rs`).

use rodpack_campaign::calibration::CALIBRATION_VAR;
use rodpack_testkit::fingerprint;
use rodpack_testkit::PINNED_CALIBRATION;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

const EXE: &str = env!("CARGO_BIN_EXE_rodpack");

const SMALL: &str = "name: small
store: store
backend: cpu
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: [1, 2], fire_tolerance: 1.0e-8 }
law: { mu: [0.1, inf] }
protocols:
  - { kind: ramp, strain_rate: 1.0e-4, final_strain: 0.004, snapshots: [1.0e-4, 2.5e-3],
      sampling: { smallest_strain: 1.0e-5, per_decade: 3, linear: 12 } }
  - { kind: oscillate, amplitude: 1.0e-3, strain_rate: 1.0e-3, cycles: 1, samples_per_cycle: 16 }
";

fn setup(tag: &str, text: &str) -> PathBuf {
    rodpack_testkit::campaign_file(&format!("cli-{tag}"), text)
}

fn rodpack(args: &[&str]) -> Output {
    Command::new(EXE).args(args).env("RUST_LOG", "warn").env(CALIBRATION_VAR, PINNED_CALIBRATION).output().unwrap()
}

fn job_files(store: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(store.join("jobs"))
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "h5")).collect())
        .unwrap_or_default();
    v.sort();
    v
}

/// Every job of `file` done or skipped (`campaign status --json`).
fn all_done(file: &Path) -> bool {
    let states = rodpack_testkit::state_counts(&rodpack(&["campaign", "status", file.to_str().unwrap(), "--json"]).stdout);
    states.keys().all(|s| s == "done" || s == "skipped")
}

#[test]
fn kill_9_at_random_moments_then_rerun_gives_the_uninterrupted_results() {
    let whole = setup("whole", SMALL);
    assert!(rodpack(&["campaign", "run", whole.to_str().unwrap()]).status.success());
    let expected = fingerprint(&whole.parent().unwrap().join("store"));
    assert!(expected.len() > 20);

    let killed = setup("killed", SMALL);
    let store = killed.parent().unwrap().join("store");
    let mut seed: u64 = 0x9e3779b97f4a7c15;
    let mut kills = 0;
    // six runs killed at pseudo-random moments (whatever they had reached), then one left to finish
    for round in 0..6 {
        let mut child = Command::new(EXE)
            .args(["campaign", "run", killed.to_str().unwrap(), "--checkpoint-seconds", "0"])
            .env("RUST_LOG", "warn")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // pseudo-random moments between 0.2 and 1.4 s (xorshift, fixed seed: the test is repeatable)
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        std::thread::sleep(Duration::from_millis(200 + seed % 1200));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
        // every job file is readable at every kill point
        for path in job_files(&store) {
            assert!(hdf5::File::open(&path).is_ok(), "round {round}: {} unreadable after a kill", path.display());
        }
        if store.join("campaign.h5").exists() {
            assert!(hdf5::File::open(store.join("campaign.h5")).is_ok());
        }
    }
    assert!(kills >= 2, "the runs were too short to be killed ({kills} kills)");
    assert!(rodpack(&["campaign", "run", killed.to_str().unwrap()]).status.success());
    assert!(
        all_done(&killed),
        "the campaign did not finish: {}",
        String::from_utf8_lossy(&rodpack(&["campaign", "status", killed.to_str().unwrap()]).stdout)
    );
    assert_eq!(fingerprint(&store), expected, "results after kills differ from the uninterrupted run");
}

#[test]
fn two_runners_on_one_store_run_every_job_exactly_once() {
    let file = setup("two", SMALL);
    let spawn = || {
        Command::new(EXE)
            .args(["campaign", "run", file.to_str().unwrap()])
            .env("RUST_LOG", "info")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success() && b.status.success());
    assert!(all_done(&file));
    let logs = file.parent().unwrap().join("store/logs");
    let mut jobs = 0;
    for entry in std::fs::read_dir(&logs).unwrap() {
        let text = std::fs::read_to_string(entry.unwrap().path()).unwrap();
        assert_eq!(text.matches(": starting").count(), 1, "{text}");
        assert_eq!(text.matches(": done").count(), 1, "{text}");
        jobs += 1;
    }
    assert_eq!(jobs, 10);
}

#[test]
fn bad_input_gets_a_clear_message_and_leaves_finished_jobs_alone() {
    let expect_error = |args: &[&str], needle: &str| {
        let out = rodpack(args);
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(err.contains(needle), "expected {needle:?} in: {err}");
        assert!(!err.contains("panicked"), "{err}");
    };
    let malformed = setup("malformed", "name: x\npacking: { n: 150, alpha: [1.0\n");
    expect_error(&["campaign", "plan", malformed.to_str().unwrap()], "campaign.yaml:");
    let negative = setup("negative", &SMALL.replace("mu: [0.1, inf]", "mu: [-0.1, inf]"));
    expect_error(&["campaign", "run", negative.to_str().unwrap()], "mu: -0.1 must be non-negative");
    let impossible = setup("impossible", &SMALL.replace("phi: 0.76", "phi: 1.5"));
    expect_error(&["campaign", "plan", impossible.to_str().unwrap()], "packing.phi: 1.5 must lie between 0 and 1");
    // an imported packing whose file is not there
    let missing = setup("import-missing", &SMALL.replace("n: 150, alpha: 1.0, phi: 0.76, seed: [1, 2]", "from: packing.xyz"));
    expect_error(&["campaign", "plan", missing.to_str().unwrap()], "packing.from: cannot read");
    // a store that cannot be created (a file is in the way)
    let blocked = setup("blocked", SMALL);
    std::fs::write(blocked.parent().unwrap().join("store"), "not a folder").unwrap();
    expect_error(&["campaign", "run", blocked.to_str().unwrap()], "store");
    // a corrupted job file is set aside and computed again: campaign_faults.rs
}

#[test]
fn the_slurm_script_is_a_valid_sbatch_array() {
    let file = setup("slurm", SMALL);
    let out = rodpack(&["campaign", "slurm", file.to_str().unwrap(), "--time", "02:00:00", "--cpus", "8"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let script_path = file.parent().unwrap().join("store/slurm.sh");
    let script = std::fs::read_to_string(&script_path).unwrap();
    let lines: Vec<&str> = script.lines().collect();
    assert_eq!(lines[0], "#!/bin/bash");
    let directives: Vec<&str> = lines.iter().filter_map(|l| l.strip_prefix("#SBATCH ")).collect();
    let get = |key: &str| {
        directives.iter().find_map(|d| d.strip_prefix(&format!("--{key}="))).unwrap_or_else(|| panic!("no --{key} in {directives:?}"))
    };
    assert_eq!(get("array"), "0-1", "one task per packing");
    assert_eq!(get("cpus-per-task"), "8");
    assert_eq!(get("time"), "02:00:00");
    assert!(get("output").contains("%A_%a"));
    // the directives come before the first command, as sbatch requires
    let first_command = lines.iter().position(|l| !l.starts_with('#') && !l.trim().is_empty()).unwrap();
    assert!(lines.iter().rposition(|l| l.starts_with("#SBATCH")).unwrap() < first_command);
    assert!(
        lines[first_command].contains("campaign run")
            // the shard count is the script's own, so that a resubmission of some tasks keeps it
            && lines[first_command].contains("--shard \"$SLURM_ARRAY_TASK_ID/2\"")
    );
    assert!(Command::new("bash").args(["-n", script_path.to_str().unwrap()]).status().unwrap().success(), "bash -n rejects the script");
}

/// `k_n` raised a hundredfold while one ramp keeps a step made for `k_n = 1`: refused up front without the
/// debug switch; with it, caught within a few steps with a diagnosis that names the step against its
/// limit. Either way that job is failed and the campaign's other jobs finish; the report lists the failure.
#[test]
fn an_unstable_request_is_caught_with_its_cause_and_the_other_jobs_finish() {
    use rodpack_testkit::ONE_UNSTABLE_RAMP as STIFF;
    let failed_diagnosis = |file: &Path| {
        let out = rodpack(&["campaign", "status", file.to_str().unwrap(), "--json"]);
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let jobs = v["jobs"].as_array().unwrap().clone();
        let failed: Vec<String> = jobs.iter().filter(|j| j["state"] == "failed").map(|j| j["note"].as_str().unwrap().to_string()).collect();
        let done = jobs.iter().filter(|j| j["state"] == "done").count();
        (failed, done, jobs.len())
    };
    // a run with a failed job exits 2 (not 0: a batch system records it), and says why at error level, so
    // that RUST_LOG=warn (these runs') still shows it
    let exits_failed = |out: &Output| {
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.lines().any(|l| l.contains("ERROR") && l.contains(": failed: ")), "the failure at error level: {err}");
        let run = rodpack_testkit::run_summary(&out.stdout);
        assert_eq!((run.done.len(), run.already_done.len(), run.failed.len()), (2, 0, 1), "{run:?}");
    };
    // without the switch: refused before the first step
    let file = setup("stiff-refused", STIFF);
    exits_failed(&rodpack(&["campaign", "run", file.to_str().unwrap(), "--json"]));
    let (failed, done, total) = failed_diagnosis(&file);
    assert_eq!((failed.len(), done, total), (1, 2, 3), "{failed:?}");
    assert!(failed[0].contains("above the stability limit"), "{}", failed[0]);

    // with the debug switch: it runs, and is stopped a few steps in
    let file = setup("stiff-forced", STIFF);
    exits_failed(&rodpack(&["campaign", "run", file.to_str().unwrap(), "--debug-unchecked-time-step", "--json"]));
    let (failed, done, total) = failed_diagnosis(&file);
    assert_eq!((failed.len(), done, total), (1, 2, 3), "{failed:?}");
    let why = &failed[0];
    assert!(why.contains("unstable at step") && why.contains("times the stability limit"), "{why}");
    let step: u64 = why.split("unstable at step ").nth(1).unwrap().split(':').next().unwrap().trim().parse().unwrap();
    assert!(step <= 32, "caught only at step {step}: {why}");
    // the job log says it too, and the report lists the failure beside the finished jobs
    let logs = file.parent().unwrap().join("store/logs");
    let logged: String = std::fs::read_dir(&logs).unwrap().map(|e| std::fs::read_to_string(e.unwrap().path()).unwrap()).collect();
    assert!(logged.contains("failed: the run became unstable"), "{logged}");
    // every line of a job's log begins with when it was written (ISO 8601, UTC)
    let stamped = |l: &str| l.len() > 21 && l.as_bytes()[4] == b'-' && l.as_bytes()[10] == b'T' && l[..21].ends_with("Z ");
    assert!(logged.lines().all(stamped), "{logged}");
    let report = rodpack(&["campaign", "report", file.to_str().unwrap(), "--no-plot"]);
    assert!(report.status.success(), "{}", String::from_utf8_lossy(&report.stderr));
    let text = String::from_utf8_lossy(&report.stdout);
    assert!(text.contains("failed ramp") && text.contains("times the stability limit"), "{text}");
}

/// The report command writes the table, the CSV, `report.h5` (reached through `campaign.h5/report`) and,
/// with matplotlib, the PNG; without a plotter it still writes the rest and says why there is no plot.
#[test]
fn the_report_writes_its_table_csv_h5_and_plot_and_does_without_the_plot() {
    let file = setup("report", SMALL);
    assert!(rodpack(&["campaign", "run", file.to_str().unwrap()]).status.success());
    let out = rodpack(&["campaign", "report", file.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("group 0:") && text.contains("psteps/s"), "{text}");
    let store = file.parent().unwrap().join("store");
    let csv = std::fs::read_to_string(store.join("report.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 10, "two packings and eight shear jobs: {csv}");
    let f = hdf5::File::open(store.join("campaign.h5")).unwrap();
    let ids: Vec<hdf5::types::VarLenUnicode> = f.dataset("report/id").unwrap().read_raw().unwrap();
    assert_eq!(ids.len(), 10);
    let wall: Vec<f64> = f.dataset("report/wall_seconds").unwrap().read_raw().unwrap();
    assert!(wall.iter().all(|w| *w > 0.0));
    if text.contains("plot of error against wall time") {
        let png = std::fs::read(store.join("report.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    } else {
        assert!(text.contains("no plot:"), "{text}");
    }
    // no python on the PATH: table and CSV as before, and a clear message
    std::fs::remove_file(store.join("report.csv")).unwrap();
    let out = Command::new(EXE).args(["campaign", "report", file.to_str().unwrap()]).env("PATH", "/nonexistent").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("no plot: python3 not found"), "{text}");
    assert!(store.join("report.csv").exists());
}
