//! A campaign on the GPU backend, end to end through the binary: the packing is prepared on the CPU, the
//! shear jobs run once with `--backend gpu` and once with `--backend cpu` on copies of that store, and
//! every series agrees to the parity tolerance; the cost records say which backend ran. Without an adapter
//! with SHADER_F64 it is reported as ignored in the summary, with the reason; under `RODPACK_REQUIRE_GPU=1`
//! (set by `scripts/test`) it fails (the harness: `rodpack-engine`'s `tests/common/harness.rs`).

#[path = "../../engine/tests/common/harness.rs"]
mod harness;

use std::path::Path;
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
    Command::new(exe()).args(args).env("RUST_LOG", "warn").output().unwrap()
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
    for path in rodpack_campaign::testing::job_files(store) {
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
    harness::run(vec![harness::gpu_test(
        "a_campaign_runs_on_the_gpu_with_the_cpu_results",
        a_campaign_runs_on_the_gpu_with_the_cpu_results,
    )]);
}

fn a_campaign_runs_on_the_gpu_with_the_cpu_results() {
    let file = rodpack_campaign::testing::campaign_file("gpu-campaign", CAMPAIGN);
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
    let status = ok(rodpack(&["campaign", "status", f, "--store", gpu_store.to_str().unwrap()]));
    assert!(status.contains(" 0 running, 0 failed, 0 pending"), "{status}");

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
