//! The frictionless shear modulus by linear response against the quasistatic line it stands for: the
//! same `g_0` without a strain step, on a packing far enough from jamming that small quasistatic steps
//! resolve it; and the parts it is made of (an affine modulus above it, a positive relaxation).

use rodpack_engine::prelude::*;
use rodpack_protocols::linear_response::{linear_response_modulus, LinearResponseOptions};
use rodpack_protocols::quasistatic::{quasistatic, QuasistaticSpec};

fn packing() -> CpuBackend {
    let c = random_configuration(150, 1.0, 0.78, 4, DEFAULT_SKIN).unwrap();
    let mut b = CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default()).unwrap();
    let report = b.minimise(&FireOptions { force_tolerance: 1e-12, max_iterations: 400_000, ..Default::default() }).unwrap();
    assert!(report.converged, "{report:?}");
    b
}

#[test]
fn the_linear_response_modulus_is_the_quasistatic_g_0_without_a_strain_step() {
    let mut b = packing();
    let pressure = b.observe().pressure;
    let lr = linear_response_modulus(&mut b, &LinearResponseOptions::default()).unwrap();
    // quasistatic steps of 1e-7 up to 1e-6: linear, well inside the packing's first rearrangement
    let fire = FireOptions { force_tolerance: 1e-12, max_iterations: 400_000, ..Default::default() };
    let spec = QuasistaticSpec { modulus_window: Some((0.0, 1e-6)), ..QuasistaticSpec::new(1e-7, 1e-6, fire) };
    let qs = quasistatic(&mut packing(), spec, &mut |_| {}).unwrap();
    let g0 = qs.curve.modulus.unwrap().modulus;
    eprintln!("pressure {pressure:.3e}: linear response {lr:?}; quasistatic g_0 {g0:.6e}");
    assert!(lr.converged && lr.iterations > 10, "{lr:?}");
    assert!(lr.affine_modulus > lr.modulus && lr.relaxation > 0.0, "{lr:?}");
    assert!((lr.modulus / g0 - 1.0).abs() < 1e-3, "linear response {} against quasistatic {g0}", lr.modulus);
}
