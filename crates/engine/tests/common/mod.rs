//! Small systems shared by the engine's physics tests.
#![allow(dead_code)]

use rodpack_engine::prelude::*;

/// Makes a backend continuing from a state; `rebuild_every_step` forces a neighbour build at every step.
pub type Factory = fn(&SystemState, bool) -> Box<dyn Backend>;

pub fn cpu(state: &SystemState, rebuild_every_step: bool) -> Box<dyn Backend> {
    Box::new(CpuBackend::from_state(state, CpuOptions { rebuild_every_step, ..Default::default() }).expect("CPU backend"))
}

#[cfg(feature = "gpu")]
pub fn gpu(state: &SystemState, rebuild_every_step: bool) -> Box<dyn Backend> {
    use rodpack_engine::gpu::{GpuBackend, GpuOptions};
    let options = GpuOptions { cpu: CpuOptions { rebuild_every_step, ..Default::default() }, ..Default::default() };
    Box::new(GpuBackend::from_state(state, options).expect("GPU backend"))
}

/// A build without the GPU backend: the GPU instances of the suite are skipped (by `available`).
#[cfg(not(feature = "gpu"))]
pub fn gpu(_: &SystemState, _: bool) -> Box<dyn Backend> {
    unreachable!("`available` skips the GPU tests in a build without the gpu feature")
}

/// Whether `backend` can run here (for the GPU: `adapter_for_test`, which says why a test is skipped; in a
/// build without the `gpu` feature the GPU tests are skipped, saying so, and fail under
/// `RODPACK_REQUIRE_GPU=1`).
pub fn available(backend: &str, test: &str) -> bool {
    #[cfg(feature = "gpu")]
    return backend != "gpu" || rodpack_engine::gpu::adapter_for_test(&format!("{backend}::{test}"));
    #[cfg(not(feature = "gpu"))]
    {
        if backend != "gpu" {
            return true;
        }
        let why = format!("{backend}::{test}: SKIPPED, this build has no GPU backend (the gpu feature is off)");
        assert!(std::env::var("RODPACK_REQUIRE_GPU").as_deref() != Ok("1"), "{why}, but RODPACK_REQUIRE_GPU=1");
        eprintln!("{why}");
        false
    }
}

/// One `#[test]` per backend and test function: `physics_suite!(cpu, gpu: test_a, test_b)`.
#[macro_export]
macro_rules! physics_suite {
    ($first:ident $(, $rest:ident)* : $($test:ident),* $(,)?) => {
        mod $first {
            $(
                #[test]
                fn $test() {
                    if super::available(stringify!($first), stringify!($test)) {
                        super::$test(super::$first);
                    }
                }
            )*
        }
        physics_suite!($($rest),* : $($test),*);
    };
    (: $($test:ident),* $(,)?) => {};
}

/// A configuration at rest under `law`, as a state any backend starts from.
pub fn at_rest(configuration: Configuration, law: ContactParameters) -> SystemState {
    CpuBackend::new(configuration, law, CpuOptions::default()).expect("configuration").export_state()
}

/// A random packing relaxed by FIRE on the backend `make` builds.
pub fn relaxed_on(make: Factory, n: usize, alpha: Real, phi: Real, seed: u64, tolerance: Real) -> (Box<dyn Backend>, FireReport) {
    let c = random_configuration(n, alpha, phi, seed, SKIN).expect("configuration");
    let mut b = make(&at_rest(c, ContactParameters::elastic()), false);
    let report = b.minimise(&FireOptions { force_tolerance: tolerance, max_iterations: 200_000, ..Default::default() });
    (b, report)
}

pub const SKIN: Real = 0.3;

/// A random packing of `n` rods at `phi`, relaxed by FIRE with the elastic law.
pub fn relaxed_packing(n: usize, alpha: Real, phi: Real, seed: u64, tolerance: Real) -> (CpuBackend, FireReport) {
    let c = random_configuration(n, alpha, phi, seed, SKIN).expect("configuration");
    let mut b = CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default()).expect("backend");
    let report = b.minimise(&FireOptions { force_tolerance: tolerance, max_iterations: 200_000, ..Default::default() });
    (b, report)
}

/// Two rods in a box of edge 30 (no periodic neighbours matter).
pub fn two_rods(shape_i: Shape, shape_j: Shape, r_i: Vec3, n_i: Vec3, r_j: Vec3, n_j: Vec3, law: ContactParameters) -> CpuBackend {
    let c =
        Configuration { bx: LeesEdwardsBox::cubic(30.0), shapes: vec![shape_i, shape_j], positions: vec![r_i, r_j], axes: vec![n_i, n_j] };
    CpuBackend::new(c, law, CpuOptions::default()).expect("two rods")
}

/// Bit-level identity of two states (Debug prints the shortest round-trip form of every float).
pub fn same_bits<T: std::fmt::Debug>(a: &T, b: &T) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

/// A state with random peculiar and angular velocities of the given scale.
pub fn with_random_velocities(mut s: SystemState, scale: Real, seed: u64) -> SystemState {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut r = || rng.gen_range(-scale..scale);
    for v in s.velocities.iter_mut() {
        *v = Vec3::new(r(), r(), r());
    }
    for l in s.angular_momenta.iter_mut() {
        *l = Vec3::new(r(), r(), r());
    }
    s
}
