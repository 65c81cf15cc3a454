//! Every case of the stability suite, at the small size, on the CPU reference backend: it finishes with the
//! energy budget closed to the suite's bound, or it is refused up front, as the case expects.

use rodpack_engine::prelude::*;
use rodpack_protocols::stability::{run_case, Expect, Outcome, BUDGET_BOUND, CASES};

fn cpu(c: Configuration) -> Result<Box<dyn Backend>, EngineError> {
    Ok(Box::new(CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default())?))
}

#[test]
fn every_stability_case_finishes_within_its_budget_or_is_refused_up_front() {
    let mut failures = Vec::new();
    for case in CASES {
        let t = std::time::Instant::now();
        let outcome = run_case(case, 1, &cpu);
        println!("{:<24} {:?} {:.2} s: {:?}", case.name, case.expect, t.elapsed().as_secs_f64(), outcome);
        if !outcome.passes(case.expect) {
            failures.push(format!("{} (expects {:?}): {:?}", case.name, case.expect, outcome));
        }
    }
    assert!(failures.is_empty(), "bound {BUDGET_BOUND:e}; failing cases:\n{}", failures.join("\n"));
}

#[test]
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
