//! A campaign on the GPU backend, end to end through the binary: the packing is prepared on the CPU, the
//! shear jobs run once with `--backend gpu` and once with `--backend cpu` on copies of that store, and
//! every series agrees to the parity tolerance; the cost records say which backend ran. Batches
//! (`--batch`): a sweep run in batches gives every job the bits it has run alone, through stops and
//! resumes that split and regroup the batches, and a job that fails leaves the others to finish. Without an adapter
//! with SHADER_F64 it is reported as ignored in the summary, with the reason; under `RODPACK_REQUIRE_GPU=1`
//! (set by `scripts/test`) it fails (the harness: `rodpack-engine`'s `tests/common/harness.rs`).

#[path = "../../engine/tests/common/harness.rs"]
mod harness;

use rodpack_campaign::calibration::CALIBRATION_VAR;
use rodpack_testkit::PINNED_CALIBRATION;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const EXE: &str = env!("CARGO_BIN_EXE_rodpack");

/// The binary under test: `RODPACK_BIN` where set (scripts/gpu-check runs this test binary on a machine
/// where the build's path does not exist), else the one cargo built beside it.
fn exe() -> String {
    std::env::var("RODPACK_BIN").unwrap_or_else(|_| EXE.into())
}

const CAMPAIGN: &str = "name: gpu
store: store
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }
law: { mu: [0.1, inf] }
protocols:
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.002, sampling: { smallest_strain: 1.0e-4, per_decade: 3, linear: 4 } }
  - { kind: oscillate, amplitude: 1.0e-3, strain_rate: 1.0e-3, cycles: 1, samples_per_cycle: 8 }
";

fn rodpack(args: &[&str]) -> Output {
    Command::new(exe()).args(args).env("RUST_LOG", "warn").env(CALIBRATION_VAR, PINNED_CALIBRATION).output().unwrap()
}

fn ok(out: Output) -> String {
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{text}");
    text
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// Every series of every shear job file: (file/series, values).
fn series(store: &Path) -> Vec<(String, Vec<f64>)> {
    let mut out = Vec::new();
    for path in rodpack_testkit::job_files(store) {
        let f = hdf5::File::open(&path).unwrap();
        let Ok(g) = f.group("series") else { continue };
        for s in g.member_names().unwrap() {
            let v: Vec<f64> = g.dataset(&s).unwrap().read_raw().unwrap();
            out.push((format!("{}/{s}", path.file_name().unwrap().to_string_lossy()), v));
        }
    }
    out
}

fn main() {
    harness::run(vec![
        harness::gpu_test("a_campaign_runs_on_the_gpu_with_the_cpu_results", a_campaign_runs_on_the_gpu_with_the_cpu_results),
        harness::gpu_test("a_sweep_in_batches_gives_each_job_its_results_alone", a_sweep_in_batches_gives_each_job_its_results_alone),
        harness::gpu_test("a_batched_job_that_fails_fails_alone", a_batched_job_that_fails_fails_alone),
    ]);
}

/// The campaign's packing prepared on the CPU, and copies of its store, one per name: (file, stores).
fn prepared(tag: &str, text: &str, copies: &[&str]) -> (PathBuf, Vec<PathBuf>) {
    let file = rodpack_testkit::campaign_file(tag, text);
    let dir = file.parent().unwrap().to_path_buf();
    let f = file.to_str().unwrap();
    // a file with an unstable step on purpose (STIFF): plan would refuse it
    let plan = ok(rodpack(&["campaign", "plan", f, "--json", "--debug-unchecked-time-step"]));
    let plan: serde_json::Value = serde_json::from_str(&plan).unwrap();
    let packings: Vec<&str> =
        plan["jobs"].as_array().unwrap().iter().filter(|j| j["kind"] == "packing").map(|j| j["id"].as_str().unwrap()).collect();
    ok(rodpack(&["campaign", "run", f, "--backend", "cpu", "--jobs", &packings.join(",")]));
    let stores = copies.iter().map(|c| dir.join(c)).collect::<Vec<_>>();
    for s in &stores {
        copy_dir(&dir.join("store"), s);
    }
    (file, stores)
}

/// The bits of every job file (`testing::fingerprint`), and the number of shear jobs done.
fn fingerprint(file: &Path, store: &Path) -> (Vec<(String, Vec<u64>)>, usize) {
    let mut campaign = rodpack_campaign::load::load(file).unwrap();
    campaign.store_override = Some(store.to_path_buf());
    let rows = rodpack_campaign::status::status(&campaign).unwrap();
    let done = rows.iter().filter(|(j, s, _)| j.depends_on.is_some() && *s == rodpack_campaign::store::Status::Done).count();
    (rodpack_testkit::fingerprint(store), done)
}

/// `rodpack_campaign::run` on the GPU in `store` (the sample budget is not on the command line).
fn run_in(file: &Path, store: &Path, batch: &str, stop_after_samples: Option<usize>) -> rodpack_campaign::run::RunSummary {
    let mut campaign = rodpack_campaign::load::load(file).unwrap();
    campaign.store_override = Some(store.to_path_buf());
    let opts = rodpack_campaign::run::RunOptions {
        backend: rodpack_engine::select::BackendChoice::Gpu,
        batch: batch.parse().unwrap(),
        stop_after_samples,
        checkpoint_seconds: 1e9,
        ..Default::default()
    };
    rodpack_campaign::run::run(&campaign, &opts, &|_, _| {}).unwrap()
}

/// The batch each shear job finished in (`cost/batch_systems` of its file), sorted.
fn batch_sizes(store: &Path) -> Vec<u64> {
    let mut sizes: Vec<u64> = rodpack_testkit::job_files(store)
        .iter()
        .filter_map(|path| {
            let f = hdf5::File::open(path).unwrap();
            f.group("cost").unwrap().attr("batch_systems").ok().map(|a| a.read_scalar::<f64>().unwrap() as u64)
        })
        .collect();
    sizes.sort();
    sizes
}

/// Four ramps (two frictions, two rates) and two oscillations on one packing.
const SWEEP: &str = "name: sweep
store: store
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }
law: { mu: [0.1, inf] }
protocols:
  - { kind: ramp, strain_rate: [1.0e-3, 2.0e-3], final_strain: 0.002, sampling: { smallest_strain: 1.0e-4, per_decade: 3, linear: 4 } }
  - { kind: oscillate, amplitude: 1.0e-3, strain_rate: 1.0e-3, cycles: 1, samples_per_cycle: 8 }
";

fn a_sweep_in_batches_gives_each_job_its_results_alone() {
    let (file, stores) = prepared("gpu-batch-sweep", SWEEP, &["alone", "batched", "stopped"]);
    let f = file.to_str().unwrap();
    let store = |k: usize| stores[k].to_str().unwrap();
    ok(rodpack(&["campaign", "run", f, "--backend", "gpu", "--store", store(0)]));
    ok(rodpack(&["campaign", "run", f, "--backend", "gpu", "--batch", "4", "--store", store(1)]));
    let (alone, done) = fingerprint(&file, &stores[0]);
    assert_eq!(done, 6, "four ramps and two oscillations");
    assert_eq!(batch_sizes(&stores[0]), [1; 6], "alone: every job a batch of one");
    // six jobs in batches of four: a batch of four (ramps and an oscillation together), then one of two
    assert_eq!(batch_sizes(&stores[1]), [2, 2, 4, 4, 4, 4]);
    assert_eq!(fingerprint(&file, &stores[1]), (alone.clone(), 6), "batched jobs differ from the same jobs run alone");

    // stopped in a batch of all six, resumed alone and stopped again, then resumed in batches of three
    let s = run_in(&file, &stores[2], "auto", Some(9));
    assert!(s.interrupted && s.done.is_empty() && s.failed.is_empty(), "{s:?}");
    let s = run_in(&file, &stores[2], "1", Some(4));
    assert!(s.interrupted && s.failed.is_empty(), "{s:?}");
    let s = run_in(&file, &stores[2], "3", None);
    assert!(!s.interrupted && s.failed.is_empty(), "{s:?}");
    // the jobs left after the two stops finished in batches of at most three
    let resumed = batch_sizes(&stores[2]);
    assert!(resumed.len() == 6 && resumed.iter().all(|&k| (1..=3).contains(&k)) && resumed.contains(&3), "{resumed:?}");
    assert_eq!(fingerprint(&file, &stores[2]), (alone, 6), "jobs stopped and resumed in other batches differ from the same jobs run alone");
}

/// Two frictions, each at a safe time step and at one a hundred times too large, let through by the
/// debug switch: the two unstable ramps fail where they fail alone, and the two others finish with the
/// bits they have alone.
const STIFF: &str = "name: stiff
store: store
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }
law: { mu: [0.5, 1.0], k_n: 100.0 }
protocols:
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.002, time_step: [0.002, 0.2], sampling: { smallest_strain: 1.0e-4, per_decade: 2, linear: 4 } }
";

fn a_batched_job_that_fails_fails_alone() {
    let (file, stores) = prepared("gpu-batch-stiff", STIFF, &["alone", "batched"]);
    let f = file.to_str().unwrap();
    let mut diagnoses = Vec::new();
    for (store, batch) in stores.iter().zip(["1", "4"]) {
        let s = store.to_str().unwrap();
        // the two unstable ramps fail: the run says so by its exit code (2: some jobs failed)
        let out = rodpack(&["campaign", "run", f, "--backend", "gpu", "--batch", batch, "--debug-unchecked-time-step", "--store", s]);
        assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
        let out = ok(rodpack(&["campaign", "status", f, "--json", "--store", s]));
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let jobs = v["jobs"].as_array().unwrap().clone();
        let failed: Vec<String> =
            jobs.iter().filter(|j| j["state"] == "failed").map(|j| format!("{}: {}", j["id"], j["note"].as_str().unwrap())).collect();
        assert_eq!(failed.len(), 2, "{failed:#?}");
        assert!(failed.iter().all(|d| d.contains("unstable at step")), "{failed:#?}");
        assert_eq!(jobs.iter().filter(|j| j["state"] == "done").count(), 3, "the packing and the two stable ramps");
        diagnoses.push(failed);
    }
    assert_eq!(batch_sizes(&stores[1]), [4, 4], "the four ramps shared one batch (the two that finish record it)");
    assert_eq!(diagnoses[0], diagnoses[1], "a batched job fails as it fails alone");
    let (alone, batched) = (fingerprint(&file, &stores[0]), fingerprint(&file, &stores[1]));
    assert_eq!(alone.1, 2);
    assert_eq!(alone, batched, "the stable ramps of a batch differ from the same ramps run alone");
}

fn a_campaign_runs_on_the_gpu_with_the_cpu_results() {
    let file = rodpack_testkit::campaign_file("gpu-campaign", CAMPAIGN);
    let dir = file.parent().unwrap();
    let f = file.to_str().unwrap();
    let plan: serde_json::Value = serde_json::from_str(&ok(rodpack(&["campaign", "plan", f, "--json"]))).unwrap();
    let packing = plan["jobs"].as_array().unwrap().iter().find(|j| j["kind"] == "packing").unwrap()["id"].as_str().unwrap().to_string();
    ok(rodpack(&["campaign", "run", f, "--backend", "cpu", "--jobs", &packing]));
    let (cpu_store, gpu_store) = (dir.join("cpu"), dir.join("gpu"));
    copy_dir(&dir.join("store"), &cpu_store);
    copy_dir(&dir.join("store"), &gpu_store);
    ok(rodpack(&["campaign", "run", f, "--backend", "cpu", "--store", cpu_store.to_str().unwrap()]));
    ok(rodpack(&["campaign", "run", f, "--backend", "gpu", "--store", gpu_store.to_str().unwrap()]));
    let status = ok(rodpack(&["campaign", "status", f, "--json", "--store", gpu_store.to_str().unwrap()]));
    let states = rodpack_testkit::state_counts(status.as_bytes());
    assert!(states.keys().all(|s| s == "done" || s == "skipped"), "{states:?}");

    let (a, b) = (series(&cpu_store), series(&gpu_store));
    assert_eq!(a.len(), b.len());
    assert!(a.len() >= 8, "{} series", a.len());
    for ((name, x), (name_b, y)) in a.iter().zip(&b) {
        assert_eq!(name, name_b);
        assert_eq!(x.len(), y.len(), "{name}");
        let scale = x.iter().map(|v| v.abs()).fold(0.0, f64::max).max(1e-300);
        let worst = x.iter().zip(y).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max) / scale;
        // the balance residual is itself a difference of the energies, at the level of their round-off
        let tolerance = if name.contains("residual") { 1e-6 } else { 1e-9 };
        assert!(worst < tolerance, "{name}: relative difference {worst:e}");
    }
    // the cost record names the backend that ran each shear job
    let mut gpu_jobs = 0;
    for e in std::fs::read_dir(gpu_store.join("jobs")).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_none_or(|x| x != "h5") {
            continue;
        }
        let f = hdf5::File::open(&path).unwrap();
        let backend: hdf5::types::VarLenUnicode = f.group("cost").unwrap().attr("backend").unwrap().read_scalar().unwrap();
        if backend.as_str() == "gpu" {
            gpu_jobs += 1;
        }
    }
    assert_eq!(gpu_jobs, 4, "two ramps and two oscillations ran on the GPU");
}
