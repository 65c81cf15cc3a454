//! The zero-rate limit of a strain cycle: the frictional quasistatic cycle (two increment sizes) against MD
//! oscillations at falling peak rates, on one packing of 150 rods of aspect ratio 1 (the tests' packing).
//! Prints G', G'', the loop's work and the Coulomb losses per cycle. `cargo run --release -p
//! rodpack-protocols --example cycle_zero_rate -- MU AMPLITUDE` (defaults 1e-3 1e-3); docs/accuracy.md.

use rodpack_engine::prelude::*;
use rodpack_protocols::oscillate::{oscillate, OscillateSpec};
use rodpack_protocols::prepare::{prepare, PrepareSpec};
use rodpack_protocols::quasistatic::{quasistatic, LogSteps, QuasistaticSpec};

fn main() {
    let args: Vec<Real> = std::env::args().skip(1).map(|a| a.parse().expect("a number")).collect();
    let (mu, amplitude) = (args.first().copied().unwrap_or(1e-3), args.get(1).copied().unwrap_or(1e-3));
    let spec = PrepareSpec::new(150, 1.0, 0.76, 5);
    let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
    let packing = prepare(&mut b, &FireOptions { force_tolerance: 1e-10, ..Default::default() }).unwrap();
    assert!(packing.jammed);
    let state = b.export_state();
    let law = ContactParameters::standard(mu);
    println!("mu {mu}, amplitude {amplitude}: what per cycle  G'  G''  loop work  Coulomb  seconds");
    for (step, first) in
        [(amplitude / 10.0, amplitude / 1000.0), (amplitude / 40.0, amplitude / 1000.0), (amplitude / 40.0, amplitude / 1e4)]
    {
        for tolerance in [1e-10, 1e-12] {
            let mut q = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
            let spec = QuasistaticSpec {
                strain_step: step,
                final_strain: amplitude,
                fire: FireOptions { force_tolerance: tolerance, ..Default::default() },
                modulus_window: None,
                law: Some(law),
                log_steps: Some(LogSteps { first_strain: first, per_decade: 5 }),
                cycles: Some(1),
                relative_tolerance: None,
            };
            let t = std::time::Instant::now();
            let r = quasistatic(&mut q, spec, &mut |_| {}).unwrap();
            let c = r.cycles[0];
            println!(
                "quasistatic step {step:.1e} first {first:.0e} tol {tolerance:.0e} ({} increments)  {:.4e}  {:.4e}  {:.4e}  {:.4e}  {:.1}",
                r.samples.len(),
                c.storage_modulus,
                c.loss_modulus,
                c.loop_work,
                c.dissipated,
                t.elapsed().as_secs_f64()
            );
        }
    }
    for rate in [1e-4, 1e-5, 1e-6] {
        let mut m = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
        let spec = OscillateSpec { law, amplitude, strain_rate: rate, omega: None, cycles: 2, samples_per_cycle: 64, time_step: None };
        let t = std::time::Instant::now();
        let r = oscillate(&mut m, spec, &mut |_| {}).unwrap();
        let c = r.cycles[1];
        println!(
            "MD peak rate {rate:.0e} (2nd cycle)  {:.4e}  {:.4e}  {:.4e}  {:.4e} (viscous and Coulomb)  {:.1}",
            c.storage_modulus,
            c.loss_modulus,
            c.loop_work,
            c.dissipated,
            t.elapsed().as_secs_f64()
        );
    }
}
