//! Drift over a long run: 10^6 steps of a small sheared packing. The energy budget, the total momentum and
//! the contact number must not drift: the budget closes to the bound of the stability suite, the momentum
//! stays at round-off (under the bound a job warns at), and the contact number of the last quarter of the
//! run is that of the second quarter to within 10 % (measured: 8.29 and 7.88 over 10^6 steps, 8.30 and 7.90
//! over 10^5 steps of ten times the strain each: the slow change is the packing's, not the integrator's).
//! Slow (a few minutes): `cargo test --release -p rodpack-protocols --test drift -- --ignored --nocapture`.

use rodpack_engine::prelude::*;
use rodpack_protocols::record::{momentum_per_particle, WARN_MOMENTUM_PER_PARTICLE};
use rodpack_protocols::stability::BUDGET_BOUND;

#[test]
#[ignore = "10^6 steps: a few minutes; scripts/test --long"]
fn a_million_steps_of_shear_keep_the_budget_the_momentum_and_the_contact_number() {
    let steps: u64 = std::env::var("RODPACK_DRIFT_STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(1_000_000);
    let c = random_configuration(80, 1.0, 0.78, 5, DEFAULT_SKIN).unwrap();
    let mut b = CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default()).unwrap();
    assert!(b.minimise(&FireOptions { force_tolerance: 1e-10, max_iterations: 200_000, ..Default::default() }).unwrap().converged);
    b.set_law(ContactParameters::standard(0.5)).unwrap();
    b.mark_reference();
    // strain 2 over the run: the offset wraps twice, at increments of about 2e-6 per step
    let rate = 2.0 / (steps as f64 * b.time_step());
    b.set_drive(Drive::Steady { rate });
    let t0 = std::time::Instant::now();
    let chunks = 100;
    let mut samples = Vec::new();
    for k in 0..chunks {
        b.advance(steps * (k + 1) / chunks - steps * k / chunks).unwrap();
        samples.push(b.observe());
    }
    let n = b.particle_count();
    let last = samples.last().unwrap();
    let e = &last.energies;
    let budget = e.balance_residual.abs() / e.work.abs();
    let momentum = momentum_per_particle(&samples, n);
    let mean_z = |a: usize, b: usize| samples[a..b].iter().map(|o| o.contact_number).sum::<f64>() / (b - a) as f64;
    let (z2, z4) = (mean_z(chunks as usize / 4, chunks as usize / 2), mean_z(3 * chunks as usize / 4, chunks as usize));
    println!(
        "{steps} steps of {n} rods in {:.1} s (dt {:.4e}, rate {rate:.3e}, strain {:.3}): budget residual/work {budget:.3e} \
         (work {:.4e}), momentum/particle {momentum:.3e}, z second quarter {z2:.4} last quarter {z4:.4}",
        t0.elapsed().as_secs_f64(),
        b.time_step(),
        last.strain,
        e.work
    );
    assert!(budget < BUDGET_BOUND, "budget residual {budget:e}");
    assert!(momentum < WARN_MOMENTUM_PER_PARTICLE, "momentum {momentum:e}");
    assert!((z4 - z2).abs() < 0.1 * z2, "contact number drifted from {z2} to {z4}");
}
