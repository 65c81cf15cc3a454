//! Prepare packings and print what decides jamming (pressure, rattlers) beside the old energy rule:
//! `cargo run --release -p rodpack-protocols --example jamming_probe -- N ALPHA PHI[,PHI..] TOL[,TOL..]` (seed 1).
use rodpack_engine::prelude::*;
use rodpack_protocols::prepare::{prepare, PrepareSpec};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (n, alpha): (usize, f64) = (args[1].parse().unwrap(), args[2].parse().unwrap());
    for phi in args[3].split(',').map(|s| s.parse::<f64>().unwrap()) {
        for tol in args[4].split(',').map(|s| s.parse::<f64>().unwrap()) {
            let spec = PrepareSpec::new(n, alpha, phi, 1);
            let mut b =
                CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
            let t = std::time::Instant::now();
            let r = prepare(&mut b, &FireOptions { force_tolerance: tol, ..Default::default() }).unwrap();
            println!("n {n} alpha {alpha} phi {phi} tol {tol:e}: p {:.3e} rattlers {}/{n} z {:.3} E/N {:.3e} energy rule {} jammed {} iterations {} converged {} {:.1}s f {:.3}",
                r.pressure, r.rattlers, r.contact_number, r.energy_per_particle, r.energy_per_particle >= 1e-20, r.jammed, r.fire.iterations, r.fire.converged, t.elapsed().as_secs_f64(), r.end_contact_rod_fraction);
        }
    }
}
