//! Prepare a packing and ramp it, printing the headline results and why any is missing:
//! `cargo run --release -p rodpack-protocols --example ramp_observables -- N ALPHA PHI SEED FIRE_TOL MU RATE FINAL
//! SMALLEST PER_DECADE LINEAR [C_T]`; `QS=1` adds the quasistatic `g_0` (steps of 1e-4 to 1e-3), `PRINT=1` the curve.
use rodpack_engine::prelude::*;
use rodpack_protocols::prepare::{prepare, PrepareSpec};
use rodpack_protocols::quasistatic::{quasistatic, QuasistaticSpec};
use rodpack_protocols::ramp::{RampRun, RampSpec};
use rodpack_protocols::sampling::StrainSampling;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let f = |i: usize| a[i].parse::<f64>().unwrap();
    let spec = PrepareSpec::new(f(1) as usize, f(2), f(3), f(4) as u64);
    let t = std::time::Instant::now();
    let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
    let p = prepare(&mut b, &FireOptions { force_tolerance: f(5), ..Default::default() }).unwrap();
    println!(
        "packing: p {:.4e} z {:.3} rattlers {} jammed {} f_rod {:.3} end fraction {:.3} ({:.1}s)",
        p.pressure,
        p.contact_number,
        p.rattlers,
        p.jammed,
        p.end_contact_rod_fraction,
        p.end_contact_fraction,
        t.elapsed().as_secs_f64()
    );
    let state = p.state.clone();
    let mut law = ContactParameters::standard(f(6));
    if a.len() > 12 {
        law.c_t = f(12);
    }
    let sampling = StrainSampling { smallest_strain: f(9), per_decade: f(10) as u32, linear: f(11) as u32 };
    let t = std::time::Instant::now();
    let r = RampRun::start(&mut b, RampSpec { sampling, ..RampSpec::new(law, f(7), f(8)) }).unwrap().run(&mut b, &mut |_| {}).unwrap();
    println!(
        "ramp mu {} rate {:e} to {}: {:.1}s, {} steps, dt {:.4e}",
        law.mu,
        f(7),
        f(8),
        t.elapsed().as_secs_f64(),
        r.cost.steps,
        r.cost.time_step
    );
    for (n, v) in r.headline() {
        println!("  {n} = {v:.5e}");
    }
    println!("  modulus fit {:?}", r.curve.modulus);
    println!("  window {:?}", r.curve.modulus_window);
    println!(
        "  initial shear stress {:.4e}, f_rod {:.3}, final kinetic shear stress {:.3e}",
        r.initial.shear_stress,
        r.initial.end_contact_rod_fraction,
        r.samples.last().unwrap().kinetic_shear_stress()
    );
    for w in &r.curve.analysis_warnings {
        println!("  warning: {w}");
    }
    if std::env::var("QS").is_ok() {
        let mut q = CpuBackend::from_state(&state, CpuOptions::default()).unwrap();
        let qs =
            quasistatic(&mut q, QuasistaticSpec::new(1e-4, 1e-3, FireOptions { force_tolerance: f(5), ..Default::default() }), &mut |_| {})
                .unwrap();
        println!("quasistatic g0 {:?} {:?}", qs.curve.modulus, qs.curve.analysis_warnings);
    }
    if std::env::var("PRINT").is_ok() {
        for (g, s) in r.curve.strain.iter().zip(&r.curve.stress_change) {
            println!("{g:.5e} {s:.5e}");
        }
    }
}
