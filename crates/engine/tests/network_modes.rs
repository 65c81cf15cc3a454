//! The measured stability limit of a packing (`network_modes`) against where its dynamics really go
//! unstable: below the limit a sheared packing runs, above it it blows up, for laws whose limit is set by
//! the springs and for laws whose limit is set by the dashpots.

mod common;

use common::*;
use rodpack_engine::prelude::*;

/// Whether `steps` steps at `factor` times the measured limit of `law` on the relaxed packing `state`, sheared at
/// `1e-4`, run without an instability and close the energy budget to 1 % of the work (the step checked by
/// nothing: `unchecked_time_step`). The measured limit is returned.
fn runs_at(state: &SystemState, law: ContactParameters, factor: Real, steps: u64) -> Result<Real, String> {
    let options = CpuOptions { numerics: NumericsOptions { unchecked_time_step: true, ..Default::default() }, ..Default::default() };
    let mut b = CpuBackend::from_state(state, options).expect("backend");
    b.set_law(law).map_err(|e| e.to_string())?;
    let limit = b.stability_limit();
    b.set_time_step(factor * limit).map_err(|e| e.to_string())?;
    b.set_drive(Drive::Steady { rate: 1e-4 });
    b.mark_reference();
    b.advance(steps).map_err(|e| {
        let said = format!("{factor} times the limit {limit:.5}: {e}");
        eprintln!("  {said}");
        said
    })?;
    // an instability that saturates (a contact that chatters open and shut) shows in the energy budget
    let e = b.observe().energies;
    let missed = e.balance_residual / e.work;
    let said = format!("{factor} times the limit {limit:.5}: the budget misses {missed:.3e} of the work");
    eprintln!("  {said}");
    if missed.abs() > 1e-2 {
        return Err(said);
    }
    Ok(limit)
}

fn the_measured_limit_separates_stable_from_unstable_steps() {
    let (mut b, report) = relaxed_packing(150, 2.0, 0.7, 2, 1e-7);
    assert!(report.converged, "{report:?}");
    let state = b.export_state();
    let viscous = ContactParameters { c_t: 2.0, mu: 0.0, ..ContactParameters::standard(0.0) };
    let dashpots = ContactParameters { c_t: 4.0 * 0.5, ..ContactParameters::standard(0.5) };
    // the limit is the formula's worst case, sharp where the stiffest mode is the most damped (the
    // dashpot-bound laws: unstable by 1.15) and conservative where it is not: on this packing the
    // spring-bound standard law ran at 1.2 and blew up at 1.25 (docs/model-notes.md, "Time step")
    let laws = [
        ("standard, mu 10", ContactParameters::standard(10.0), 1.3),
        ("viscous c_t 2", viscous, 1.15),
        ("c_t 4 c_n, mu 0.5", dashpots, 1.15),
    ];
    for (name, law, unstable_by) in laws {
        // what each run gave is printed (`-- --nocapture`; docs/model-notes.md, "Time step")
        eprintln!("{name}:");
        let limit = runs_at(&state, law, 0.95, 3000).unwrap_or_else(|e| panic!("{name}: unstable at 0.95 of the limit: {e}"));
        let above = runs_at(&state, law, unstable_by, 3000);
        assert!(above.is_err(), "{name}: stable at {unstable_by} times the measured limit {limit}");
        // the default step lies well below the limit
        b.set_law(law).unwrap();
        b.use_default_time_step();
        assert!(b.time_step() < 0.5 * limit, "{name}: default {} against the limit {limit}", b.time_step());
    }
}

/// The default step and a step below the network's limit run, a step above it is refused with the limit in the
/// message; a backend continued from the exported state measures the same modes (the state keeps the contacts
/// they are measured on).
fn the_check_accepts_the_default_and_refuses_above_the_limit() {
    let (mut b, _) = relaxed_packing(150, 2.0, 0.7, 2, 1e-6);
    b.set_law(ContactParameters::standard(0.5)).unwrap();
    let default = b.time_step();
    assert!(b.set_time_step(default).is_ok());
    let limit = b.stability_limit();
    let msg = b.set_time_step(1.01 * limit).unwrap_err().to_string();
    assert!(msg.contains(&format!("{limit:.6}")), "{msg}");
    assert!(b.set_time_step(0.99 * limit).is_ok());
    let continued = CpuBackend::from_state(&b.export_state(), CpuOptions { threads: 2, ..Default::default() }).unwrap();
    assert_eq!(continued.network_modes(), b.network_modes());
    assert!(b.network_modes().contacts > 150, "{:?}", b.network_modes());
}

fn main() {
    harness::run(
        cases!(test: the_measured_limit_separates_stable_from_unstable_steps, the_check_accepts_the_default_and_refuses_above_the_limit),
    );
}
