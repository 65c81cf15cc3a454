//! # rodpack-testkit
//!
//! Support for tests that run campaigns (this crate's and the binary's): a campaign file in a fresh
//! temporary folder of its own, run options pinned to the CPU backend, so that what a test checks does
//! not change with the adapters of the machine it runs on, and the job files and their bits that tests
//! compare between stores, and the structured output of `campaign run --json` and `campaign status --json`
//! that they assert on (not the text of the tables).

use rodpack_campaign::run::RunOptions;
use rodpack_engine::select::BackendChoice;
use std::path::{Path, PathBuf};

/// `text` written as `campaign.yaml` in the folder `rodpack-<tag>-<pid>` of the temporary folder, emptied
/// first (so a test's reruns start clean and test binaries running at once never share one); returns the
/// file's path. A store given as `store: store` lands beside the file.
pub fn campaign_file(tag: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rodpack-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let file = dir.join("campaign.yaml");
    std::fs::write(&file, text).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    file
}

/// A campaign with one failing job: `k_n` raised a hundredfold while one of its two ramps keeps a step made
/// for `k_n = 1` (0.1: above the stability limit of the packing's network, 0.032, below the largest a network
/// of these rods can have, 0.156, so the plan cannot refuse it): that ramp is refused before its first step
/// (or, with `--debug-unchecked-time-step`, caught unstable a few steps in); the packing and the other ramp
/// finish.
pub const ONE_UNSTABLE_RAMP: &str = "name: stiff
store: store
backend: cpu
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }
law: { mu: 0.5, k_n: 100.0 }
protocols:
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.002, time_step: [0.002, 0.1], sampling: { smallest_strain: 1.0e-4, per_decade: 2, linear: 4 } }
";

/// The CPU particle-steps per second the tests plan with, given through
/// [`crate::calibration::CALIBRATION_VAR`]: never measured, never read from the user's cache, so that the
/// plan's estimates and the `--time` limits checked against them are the same on a busy machine and a
/// quiet one (what a test checks of real run times is the machine's, and stated as such).
pub const PINNED_CALIBRATION: &str = "8e5";

/// The default run options on the CPU backend.
pub fn on_cpu() -> RunOptions {
    RunOptions { backend: BackendChoice::Cpu, ..Default::default() }
}

/// The job files (`STORE/jobs/*.h5`) of a store, sorted: what tests compare between two stores.
pub fn job_files(store: &Path) -> Vec<PathBuf> {
    let dir = store.join("jobs");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "h5"))
        .collect();
    files.sort();
    files
}

/// Every series, result and snapshot ([`snapshot_bits`]) of every job file of a store, as bits (cost and timing excluded): what a test
/// compares for bit-identity between two stores.
pub fn fingerprint(store: &Path) -> Vec<(String, Vec<u64>)> {
    let mut out = Vec::new();
    for path in job_files(store) {
        let f = hdf5::File::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if let Ok(g) = f.group("series") {
            for s in g.member_names().unwrap() {
                let v: Vec<f64> = g.dataset(&s).unwrap().read_raw().unwrap();
                out.push((format!("{name}/series/{s}"), v.iter().map(|x| x.to_bits()).collect()));
            }
        }
        out.extend(snapshot_bits(&f).into_iter().map(|(k, v)| (format!("{name}/snapshots/{k}"), v)));
        let g = f.group("results").unwrap();
        for a in g.attr_names().unwrap() {
            if let Ok(v) = g.attr(&a).unwrap().read_scalar::<f64>() {
                out.push((format!("{name}/results/{a}"), vec![v.to_bits()]));
            }
        }
    }
    out
}

/// Every snapshot of an open job file (`snapshots/<k>/`: its strain, state, configuration and contact
/// network), by path below `snapshots/`, as bits; empty without snapshots.
pub fn snapshot_bits(f: &hdf5::File) -> Vec<(String, Vec<u64>)> {
    let mut out = Vec::new();
    let Ok(all) = f.group("snapshots") else { return out };
    for k in all.member_names().unwrap() {
        let g = all.group(&k).unwrap();
        out.push((format!("{k}@strain"), vec![g.attr("strain").unwrap().read_scalar::<f64>().unwrap().to_bits()]));
        out.push((format!("{k}/state"), g.dataset("state").unwrap().read_raw::<u8>().unwrap().into_iter().map(u64::from).collect()));
        for name in ["positions", "orientations", "contacts/points", "contacts/normal_forces", "contacts/tangential_forces"] {
            let v: Vec<f64> = g.dataset(name).unwrap().read_raw().unwrap();
            out.push((format!("{k}/{name}"), v.iter().map(|x| x.to_bits()).collect()));
        }
        let pairs: Vec<i64> = g.dataset("contacts/pairs").unwrap().read_raw().unwrap();
        out.push((format!("{k}/contacts/pairs"), pairs.into_iter().map(|x| x as u64).collect()));
    }
    out
}

/// `campaign run --json`'s summary, from the run's stdout: the jobs it finished, found done, failed (with
/// why), skipped (with why) and left to other runners (README, "Commands").
pub fn run_summary(stdout: &[u8]) -> rodpack_campaign::run::RunSummary {
    serde_json::from_slice(stdout)
        .unwrap_or_else(|e| panic!("not the summary of campaign run --json ({e}):\n{}", String::from_utf8_lossy(stdout)))
}

/// The jobs of `campaign status --json` counted by state, from its stdout: `{"done": 3, "pending": 1}`
/// (a state no job is in is not there).
pub fn state_counts(stdout: &[u8]) -> std::collections::BTreeMap<String, usize> {
    let status: serde_json::Value =
        serde_json::from_slice(stdout).unwrap_or_else(|e| panic!("not campaign status --json ({e}):\n{}", String::from_utf8_lossy(stdout)));
    let mut counts = std::collections::BTreeMap::new();
    for job in status["jobs"].as_array().expect("a list of jobs") {
        *counts.entry(job["state"].as_str().expect("a state").to_string()).or_insert(0) += 1;
    }
    counts
}

/// Counts by state as [`state_counts`] gives them, for an assertion: `counts(&[("done", 3)])`.
pub fn counts(states: &[(&str, usize)]) -> std::collections::BTreeMap<String, usize> {
    states.iter().filter(|(_, n)| *n > 0).map(|(s, n)| (s.to_string(), *n)).collect()
}
