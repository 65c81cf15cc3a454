//! Every case of the stability suite, at the small size, on the CPU reference backend and on the GPU
//! backend: it finishes with the energy budget closed to the suite's bound, or it is refused up front, as
//! the case expects. The GPU instance runs the cases that reach distinct paths of its kernels (the Coulomb cap
//! at mu = 1e-7, no cap at mu = inf, exactly parallel and crossing rods, pairs across the Lees-Edwards face at
//! strain 13, alpha 80, a refused step); on lavapipe the whole suite takes about four minutes, which
//! `rodpack stability --backend gpu` runs. It needs an adapter with SHADER_F64 (lavapipe in CI); without one
//! it is reported as ignored, with the reason, and under `RODPACK_REQUIRE_GPU=1` (set by `scripts/test`) it
//! fails (the harness: `rodpack-engine`'s `tests/common/harness.rs`).

#[path = "../../engine/tests/common/harness.rs"]
mod harness;

use rodpack_engine::prelude::*;
use rodpack_protocols::stability::{run_case, Expect, Outcome, BUDGET_BOUND, CASES};

fn cpu(c: Configuration) -> Result<Box<dyn Backend>, EngineError> {
    Ok(Box::new(CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default())?))
}

fn gpu(c: Configuration) -> Result<Box<dyn Backend>, EngineError> {
    rodpack_engine::select::new_backend(BackendChoice::Gpu, c, ContactParameters::elastic(), CpuOptions::default())
}

fn every_stability_case_finishes_within_its_budget_or_is_refused_up_front() {
    cases(&cpu, |_| true);
}

fn the_stability_cases_pass_on_the_gpu_too() {
    let on_gpu =
        ["mu_1e-7", "mu_inf", "exactly_parallel", "exactly_crossing", "straddling_at_strain_13", "alpha_80_tangle", "dt_1.1_limit"];
    for name in on_gpu {
        assert!(CASES.iter().any(|c| c.name == name), "no case {name}");
    }
    cases(&gpu, |name| on_gpu.contains(&name));
}

fn cases(make: &dyn Fn(Configuration) -> Result<Box<dyn Backend>, EngineError>, chosen: impl Fn(&str) -> bool) {
    let mut failures = Vec::new();
    for case in CASES.iter().filter(|c| chosen(c.name)) {
        let t = std::time::Instant::now();
        let outcome = run_case(case, 1, make);
        println!("{:<24} {:?} {:.2} s: {:?}", case.name, case.expect, t.elapsed().as_secs_f64(), outcome);
        if !outcome.passes(case.expect) {
            failures.push(format!("{} (expects {:?}): {:?}", case.name, case.expect, outcome));
        }
    }
    assert!(failures.is_empty(), "bound {BUDGET_BOUND:e}; failing cases:\n{}", failures.join("\n"));
}

fn the_suite_covers_both_outcomes_and_names_why_a_request_is_refused() {
    let refused: Vec<_> = CASES.iter().filter(|c| c.expect == Expect::Refuse).collect();
    assert!(refused.len() >= 2 && CASES.len() - refused.len() >= 10);
    let dt = CASES.iter().find(|c| c.name == "dt_1.1_limit").unwrap();
    match run_case(dt, 1, &cpu) {
        Outcome::Refused(why) => assert!(why.contains("above the stability limit"), "{why}"),
        other => panic!("{other:?}"),
    }
    let long = CASES.iter().find(|c| c.name == "alpha_80_random_dense").unwrap();
    match run_case(long, 1, &cpu) {
        Outcome::Refused(why) => assert!(why.contains("particles are needed"), "{why}"),
        other => panic!("{other:?}"),
    }
}

fn main() {
    harness::run(
        cases!(test: every_stability_case_finishes_within_its_budget_or_is_refused_up_front, the_suite_covers_both_outcomes_and_names_why_a_request_is_refused; gpu_test: the_stability_cases_pass_on_the_gpu_too),
    );
}
