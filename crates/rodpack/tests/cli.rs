//! The binary as a user runs it.

use rodpack_testkit::{counts, state_counts};
use std::process::{Command, Stdio};

fn rodpack(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rodpack")).args(args).env("RUST_LOG", "warn").output().expect("rodpack runs")
}

#[test]
fn help_lists_the_commands() {
    let out = rodpack(&["--help"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("info") && text.contains("bench"), "{text}");
}

/// Every campaign command is named where commands are listed, and every argument has its help line.
#[test]
fn help_lists_figures_and_explains_every_argument() {
    let help = |args: &[&str]| {
        let out = rodpack(args);
        assert!(out.status.success(), "{args:?}");
        String::from_utf8_lossy(&out.stdout).to_string()
    };
    let top = help(&["--help"]);
    let campaign_line = top.lines().find(|l| l.trim_start().starts_with("campaign")).unwrap_or_else(|| panic!("{top}"));
    assert!(campaign_line.contains("figures"), "{campaign_line}");
    let campaign = help(&["campaign", "--help"]);
    assert!(campaign.lines().next().unwrap_or("").contains("figures"), "{campaign}");
    // an argument's help: its line and the next (clap puts long help under the name)
    let about = |text: &str, name: &str| {
        let lines: Vec<&str> = text.lines().collect();
        let k = lines.iter().position(|l| l.trim_start().starts_with(name)).unwrap_or_else(|| panic!("no {name} in {text}"));
        format!("{} {}", lines[k], lines.get(k + 1).unwrap_or(&""))
    };
    for command in ["plan", "run", "status", "report", "figures", "slurm"] {
        let text = help(&["campaign", command, "--help"]);
        assert!(about(&text, "<FILE>").contains("campaign file"), "{command}: {text}");
        if text.contains("--json") {
            assert!(about(&text, "--json").contains("JSON"), "{command}: {text}");
        }
    }
    for command in ["run", "slurm"] {
        let checkpoints = about(&help(&["campaign", command, "--help"]), "--checkpoint-seconds");
        assert!(checkpoints.contains("oscillation") && checkpoints.contains("quasistatic"), "{command}: {checkpoints}");
    }
}

/// `--workers 0` and `slurm --tasks 0` would do nothing (or silently one): refused, naming the flag.
#[test]
fn zero_workers_or_tasks_are_refused_naming_the_flag() {
    let file = rodpack_testkit::campaign_file(
        "cli-zero",
        "name: zero\nstore: store\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1 }\nlaw: { mu: 0.5 }\n\
         protocols:\n  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.001 }\n",
    );
    let f = file.to_str().unwrap();
    for (args, flag) in
        [(vec!["campaign", "run", f, "--workers", "0"], "--workers"), (vec!["campaign", "slurm", f, "--tasks", "0"], "--tasks")]
    {
        let out = rodpack(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(flag) && err.contains("1 or more"), "{args:?}: {err}");
    }
    assert!(!file.parent().unwrap().join("store").exists(), "nothing ran, nothing was written");
}

#[test]
fn info_names_the_cpu_reference_backend_and_says_what_is_missing() {
    let out = rodpack(&["info"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("cpu  f64 reference"), "{text}");
    // what `auto` picks here, as the engine itself resolves it
    let auto = format!("auto resolves to: {:?}", rodpack_engine::select::BackendChoice::Auto.resolve());
    assert!(text.contains(&auto), "expected {auto:?} in: {text}");
    #[cfg(feature = "gpu")]
    {
        // every adapter wgpu finds, or the hint for installing one
        let adapters = rodpack_engine::gpu::adapters();
        for a in &adapters {
            assert!(text.contains(&format!("adapter: {} [{} {}]", a.name, a.backend, a.device_type)), "{a:?} not in: {text}");
        }
        assert_eq!(text.contains("adapters: none found"), adapters.is_empty(), "{text}");
    }
    #[cfg(not(feature = "gpu"))]
    assert!(text.contains("this build has no GPU backend: rebuild with --features gpu"), "{text}");
}

#[test]
fn a_neighbour_benchmark_prints_its_table_and_refusals() {
    let out = rodpack(&["bench", "neighbour", "--alpha", "10", "--n", "500,2000", "--repeats", "1", "--threads", "1"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("pairs/particle"), "{text}");
    assert!(text.contains("refused") && text.contains("particles are needed"), "N = 500 at phi 0.3 must be refused: {text}");
}

#[test]
fn output_into_a_closed_pipe_ends_quietly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_rodpack"))
        .args(["bench", "neighbour", "--alpha", "10", "--n", "500", "--repeats", "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away at once
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn ctrl_c_keeps_a_checkpoint_and_the_next_run_finishes_the_job() {
    use std::io::BufRead;
    let file = rodpack_testkit::campaign_file(
        "cli-ctrlc",
        "name: c\nstore: store\nbackend: cpu\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }\nlaw: { mu: 0.1 }\n\
         protocols:\n  - { kind: ramp, strain_rate: 1.0e-5, final_strain: 0.006, sampling: { smallest_strain: 1.0e-6, per_decade: 4, linear: 200 } }\n",
    );
    let exe = env!("CARGO_BIN_EXE_rodpack");
    let mut child = Command::new(exe)
        .args(["campaign", "run", file.to_str().unwrap(), "--json"])
        .env("RUST_LOG", "info")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // interrupt once the ramp has taken its first sample (the progress log says so), whatever the load
    let (sampled, seen) = std::sync::mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut log = String::new();
        for line in std::io::BufReader::new(stderr).lines().map_while(Result::ok) {
            if line.contains("ramp ") && line.contains(": sample ") {
                let _ = sampled.send(());
            }
            log.push_str(&line);
            log.push('\n');
        }
        log
    });
    let started = seen.recv_timeout(std::time::Duration::from_secs(300));
    Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    let out = child.wait_with_output().unwrap();
    let log = reader.join().unwrap();
    assert!(started.is_ok(), "the ramp took no sample within 300 s: {log}");
    // 128 + SIGINT: stopped, not finished
    assert_eq!(out.status.code(), Some(130), "{log}");
    assert!(log.contains("stopped after a checkpoint"), "{log}");
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(summary["interrupted"] == true && summary["signal"] == "SIGINT", "{summary}");
    assert_eq!(summary["done"].as_array().map(Vec::len), Some(1), "the packing: {summary}");
    let status = rodpack(&["campaign", "status", file.to_str().unwrap(), "--json"]);
    assert_eq!(state_counts(&status.stdout), counts(&[("done", 1), ("interrupted", 1)]), "the ramp holds a checkpoint");
    let jobs: serde_json::Value = serde_json::from_slice(&status.stdout).unwrap();
    let ramp = jobs["jobs"].as_array().unwrap().iter().find(|j| j["state"] == "interrupted").unwrap();
    assert!(ramp["progress"]["samples_done"].as_u64() > Some(0), "progress from the checkpoint: {ramp}");
    let again = rodpack(&["campaign", "run", file.to_str().unwrap()]);
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    let status = rodpack(&["campaign", "status", file.to_str().unwrap(), "--json"]);
    assert_eq!(state_counts(&status.stdout), counts(&[("done", 2)]));
}

#[test]
fn a_sigterm_during_a_packing_s_fire_ends_the_run_within_seconds() {
    use std::io::BufRead;
    // alpha 10 near jamming to 1e-12: FIRE takes minutes here, far longer than the bound below; with a target
    // pressure, so that the stop is one of a pressure search's minimisations (the search's path is the plain
    // packing's with rescales after it)
    let file = rodpack_testkit::campaign_file(
        "cli-sigterm-fire",
        "name: c\nstore: store\nbackend: cpu\npacking: { n: 2300, alpha: 10.0, phi: 0.44, seed: 7, fire_tolerance: 1.0e-12, pressure: 1.0e-3 }\n",
    );
    let exe = env!("CARGO_BIN_EXE_rodpack");
    let mut child = Command::new(exe)
        .args(["campaign", "run", file.to_str().unwrap(), "--threads", "1"])
        .env("RUST_LOG", "info")
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // the signal once FIRE runs (its first progress line), whatever the load
    let (minimising, seen) = std::sync::mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut log = String::new();
        for line in std::io::BufReader::new(stderr).lines().map_while(Result::ok) {
            if line.contains("FIRE iteration") {
                let _ = minimising.send(());
            }
            log.push_str(&line);
            log.push('\n');
        }
        log
    });
    let started = seen.recv_timeout(std::time::Duration::from_secs(300));
    let signalled = std::time::Instant::now();
    Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    let status = child.wait().unwrap();
    let took = signalled.elapsed().as_secs_f64();
    let log = reader.join().unwrap();
    assert!(started.is_ok(), "FIRE reported no progress within 300 s: {log}");
    // an absolute bound for Slurm's KillWait, generous on a loaded machine (the stop comes at FIRE's next iteration)
    assert!(took < 10.0, "the run took {took:.1} s to end after SIGTERM: {log}");
    // 128 + SIGTERM: stopped, not finished
    assert_eq!(status.code(), Some(143), "{log}");
    // the search keeps where its minimisation stood (on the CPU), and says so
    assert!(log.contains("the start's minimisation at FIRE iteration") && log.contains("kept as its checkpoint"), "{log}");
    assert!(log.contains("stopped; the pressure search goes on from its checkpoint on the next run"), "{log}");
    // an interrupted search says so, not that its target was missed at a pressure of a packing that is none
    assert!(log.contains("pressure search for 1e-3 interrupted after 0 rescales"), "{log}");
    assert!(!log.contains("not reached"), "{log}");
    let states = state_counts(&rodpack(&["campaign", "status", file.to_str().unwrap(), "--json"]).stdout);
    assert!(!states.contains_key("done") && !states.contains_key("failed"), "{states:?}");
}

/// `bench modulus` on a store: a row for its packing with the linear-response g_0 below the affine
/// modulus, converged, and the frictional packing beside it skipped with the reason.
#[test]
fn bench_modulus_measures_the_frictionless_packings_of_a_store() {
    let file = rodpack_testkit::campaign_file(
        "cli-modulus",
        "name: m\nstore: store\nbackend: cpu\npacking:\n  - { n: 150, alpha: 1.0, phi: 0.78, seed: 4, fire_tolerance: 1.0e-10 }\n  \
         - { n: 80, alpha: 1.0, phi: 0.66, seed: 3, fire_tolerance: 1.0e-10, law: { mu: 1.0 }, compression_rate: 1.0e-2 }\n",
    );
    assert!(rodpack(&["campaign", "run", file.to_str().unwrap()]).status.success());
    let store = file.parent().unwrap().join("store");
    let out = rodpack(&["bench", "modulus", store.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    let rows: Vec<&str> = text.lines().skip(2).collect();
    assert_eq!(rows.len(), 2, "{text}");
    let skipped = rows.iter().filter(|r| r.contains("skipped: jammed with friction")).count();
    assert_eq!(skipped, 1, "{text}");
    let row: Vec<&str> = rows.iter().find(|r| !r.contains("skipped")).unwrap().split_whitespace().collect();
    let (affine, g0): (f64, f64) = (row[7].parse().unwrap(), row[8].parse().unwrap());
    assert!(g0 > 0.0 && g0 < affine && !text.contains("not converged"), "{text}");
}
