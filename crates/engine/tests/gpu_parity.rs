//! The GPU backend against the CPU reference: the same states, the same calls, results within stated
//! tolerances. Runs on any adapter with SHADER_F64 (Mesa lavapipe in CI). Without one the tests print
//! that they were skipped and why; with `RODPACK_REQUIRE_GPU=1` (set by `scripts/test`, which installs
//! lavapipe) a missing adapter is a failure.

mod common;
use common::*;
use rodpack_engine::gpu::{usable_adapter, GpuBackend, GpuOptions};
use rodpack_engine::prelude::*;

/// Whether an adapter can run the kernels; prints why not, or fails when one is required.
fn have_gpu(test: &str) -> bool {
    if usable_adapter().is_some() {
        return true;
    }
    let why = format!("{test}: SKIPPED, no adapter with SHADER_F64 (adapters: {:?})", rodpack_engine::gpu::adapters());
    assert!(std::env::var("RODPACK_REQUIRE_GPU").as_deref() != Ok("1"), "{why}, but RODPACK_REQUIRE_GPU=1");
    eprintln!("{why}");
    false
}

fn gpu_from(state: &SystemState) -> GpuBackend {
    GpuBackend::from_state(state, GpuOptions::default()).expect("GPU backend")
}

fn rel(a: Real, b: Real) -> Real {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn a_frictional_ramp_matches_the_cpu() {
    if !have_gpu("a_frictional_ramp_matches_the_cpu") {
        return;
    }
    let (mut cpu, report) = relaxed_packing(120, 2.0, 0.62, 3, 1e-9);
    assert!(report.converged);
    cpu.set_law(ContactParameters::standard(0.3)).unwrap();
    cpu.mark_reference();
    cpu.set_drive(Drive::Steady { rate: 1e-3 });
    let mut gpu = gpu_from(&cpu.export_state());
    for _ in 0..4 {
        cpu.advance(50).unwrap();
        gpu.advance(50).unwrap();
        let (a, b) = (cpu.observe(), gpu.observe());
        eprintln!(
            "strain {:.3e}: shear stress cpu {:.15e} gpu {:.15e}; contacts {} {}",
            a.strain, a.shear_stress, b.shear_stress, a.contacts, b.contacts
        );
        assert_eq!(a.contacts, b.contacts);
        assert_eq!(a.step, b.step);
        assert!(rel(a.shear_stress, b.shear_stress) < 1e-9, "{} vs {}", a.shear_stress, b.shear_stress);
        assert!(rel(a.pressure, b.pressure) < 1e-9);
    }
}
