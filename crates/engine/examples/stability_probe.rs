//! Run a sheared frictional rod packing at a given fraction of the stability limit and report whether it
//! stays finite: `cargo run --release -p rodpack-engine --example stability_probe -- ALPHA PHI N FRACTION STEPS`.

use rodpack_engine::prelude::*;

fn main() {
    let a: Vec<f64> = std::env::args().skip(1).map(|x| x.parse().expect("number")).collect();
    let [alpha, phi, n, fraction, steps] = a[..] else {
        eprintln!("usage: stability_probe ALPHA PHI N FRACTION STEPS");
        std::process::exit(2);
    };
    let c = random_configuration(n as usize, alpha, phi, 7, DEFAULT_SKIN).unwrap_or_else(|e| panic!("{e}"));
    let mut b = CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default()).unwrap();
    let fire = b.minimise(&FireOptions { force_tolerance: 1e-8, ..Default::default() }).unwrap();
    b.set_law(ContactParameters::standard(0.5)).unwrap();
    let dt = fraction * b.stability_limit();
    b.set_time_step(dt).unwrap();
    b.mark_reference();
    b.set_drive(Drive::Steady { rate: 1e-3 });
    let result = b.advance(steps as u64);
    let o = b.observe();
    println!(
        "alpha {alpha} phi {phi} N {n}: FIRE {} ({} it); dt {dt:.4} = {fraction} of the limit; {:?}; z {:.2}, max overlap {:.3e}, balance residual/work {:.2e}",
        fire.converged,
        fire.iterations,
        result.map(|_| "finite"),
        o.contact_number,
        o.max_overlap_ratio,
        o.energies.relative_balance_residual()
    );
}
