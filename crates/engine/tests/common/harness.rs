// Included by test files that each use part of it.
#![allow(dead_code)]

//! The test harness of the test files that hold GPU tests (`harness = false` in their Cargo.toml; the
//! protocols' include this file by path), so that a GPU test that cannot run says so in the summary:
//!
//! - with a usable adapter, every test runs;
//! - without one, the GPU tests are reported as `ignored` (the summary counts them) and the reason is
//!   printed above the results; run with `--ignored` they fail with it;
//! - without one under `RODPACK_REQUIRE_GPU=1` (CI, `scripts/test`), they fail with it.
//!
//! Otherwise it is libtest's command line (filters, `--exact`, `--list`, `--test-threads`), through
//! libtest-mimic, which does not capture the tests' output.

use libtest_mimic::{Arguments, Trial};
#[cfg(feature = "gpu")]
use rodpack_engine::gpu::{gpu_test_gate, GpuTestGate};

/// One test: its name, its body, and whether it needs an adapter.
pub struct Case {
    pub name: String,
    pub body: fn(),
    pub gpu: bool,
}

/// A test that needs no adapter.
pub fn test(name: impl Into<String>, body: fn()) -> Case {
    Case { name: name.into(), body, gpu: false }
}

/// A test that needs an adapter with SHADER_F64.
pub fn gpu_test(name: impl Into<String>, body: fn()) -> Case {
    Case { name: name.into(), body, gpu: true }
}

/// Run the cases as libtest would, with the GPU ones gated by the adapter, and exit.
pub fn run(cases: Vec<Case>) -> ! {
    let args = Arguments::from_args();
    let gate = if cases.iter().any(|c| c.gpu) { gpu_test_gate() } else { GpuTestGate::Run };
    if let GpuTestGate::Skip(why) = &gate {
        println!("GPU tests ignored: {why}");
    }
    let trials = cases
        .into_iter()
        .map(|c| {
            let body = c.body;
            match (&gate, c.gpu) {
                (GpuTestGate::Run, _) | (_, false) => Trial::test(c.name, move || {
                    body();
                    Ok(())
                }),
                (GpuTestGate::Skip(why), true) => {
                    let why = why.clone();
                    Trial::test(c.name, move || Err(why.into())).with_ignored_flag(true)
                }
                (GpuTestGate::Fail(why), true) => {
                    let why = why.clone();
                    Trial::test(c.name, move || Err(why.into()))
                }
            }
        })
        .collect();
    libtest_mimic::run(&args, trials).exit()
}

/// The cases of test functions: `cases!(test: a, b; gpu_test: c)` names each after its function.
#[macro_export]
macro_rules! cases {
    ($($kind:ident: $($test:ident),* $(,)?);* $(;)?) => {
        vec![$($(harness::$kind(stringify!($test), $test)),*),*]
    };
}

/// A build without the GPU backend (the `gpu` feature off): the GPU tests cannot run, as on a machine
/// without an adapter.
#[cfg(not(feature = "gpu"))]
enum GpuTestGate {
    Run,
    Skip(String),
    Fail(String),
}

#[cfg(not(feature = "gpu"))]
fn gpu_test_gate() -> GpuTestGate {
    let why = rodpack_engine::error::EngineError::NoGpuBackend.to_string();
    if std::env::var("RODPACK_REQUIRE_GPU").as_deref() == Ok("1") {
        GpuTestGate::Fail(format!("{why}, but RODPACK_REQUIRE_GPU=1"))
    } else {
        GpuTestGate::Skip(why)
    }
}
