//! The binary as a user runs it.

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

#[test]
fn info_names_the_cpu_reference_backend_and_says_what_is_missing() {
    let out = rodpack(&["info"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("cpu") && text.contains("f64"), "{text}");
    assert!(text.contains("gpu"), "info should say whether a GPU backend exists: {text}");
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
