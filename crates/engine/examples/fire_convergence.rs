//! How far FIRE gets on a random packing: `cargo run --release -p rodpack-engine --example fire_convergence -- ALPHA PHI N TOL`.
//! Prints the uphill steps, the final step, the residuals and the contact number (docs/model-notes.md).

use rodpack_engine::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() != 4 {
        eprintln!("usage: fire_convergence ALPHA PHI N TOL");
        std::process::exit(2);
    }
    let num = |k: usize| args[k].parse::<f64>().unwrap_or_else(|e| panic!("argument {}: {e}", k + 1));
    let (alpha, phi, n, tol) = (num(0), num(1), num(2) as usize, num(3));
    let c = random_configuration(n, alpha, phi, 3, DEFAULT_SKIN).unwrap_or_else(|e| panic!("{e}"));
    let mut b = CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default()).unwrap();
    let t = std::time::Instant::now();
    let r = b.minimise(&FireOptions { force_tolerance: tol, max_iterations: 100_000, ..Default::default() }).unwrap();
    println!(
        "alpha {alpha} phi {phi} N {n}: converged {} after {} iterations ({} uphill, final dt {:.3e} of the limit); E {:.4e}, max F {:.3e}, max T/(l/2) {:.3e}, z {:.2}, {:.1} s",
        r.converged,
        r.iterations,
        r.uphill_steps,
        r.final_dt,
        r.energy,
        r.max_force,
        r.max_torque_over_half_length,
        b.observe().contact_number,
        t.elapsed().as_secs_f64()
    );
}
