//! Small systems shared by the engine's physics tests.
#![allow(dead_code)]

pub mod harness;

use rodpack_engine::prelude::*;

/// Makes a backend continuing from a state; `rebuild_every_step` forces a neighbour build at every step.
pub type Factory = fn(&SystemState, bool) -> Box<dyn Backend>;

pub fn cpu(state: &SystemState, rebuild_every_step: bool) -> Box<dyn Backend> {
    Box::new(
        CpuBackend::from_state(
            state,
            CpuOptions { numerics: NumericsOptions { rebuild_every_step, ..Default::default() }, ..Default::default() },
        )
        .expect("CPU backend"),
    )
}

#[cfg(feature = "gpu")]
pub fn gpu(state: &SystemState, rebuild_every_step: bool) -> Box<dyn Backend> {
    use rodpack_engine::gpu::{GpuBackend, GpuOptions};
    let options = GpuOptions { numerics: NumericsOptions { rebuild_every_step, ..Default::default() }, ..Default::default() };
    Box::new(GpuBackend::from_state(state, options).expect("GPU backend"))
}

/// A build without the GPU backend: the harness reports the GPU tests as ignored (or failed under
/// `RODPACK_REQUIRE_GPU=1`) without running them.
#[cfg(not(feature = "gpu"))]
pub fn gpu(_: &SystemState, _: bool) -> Box<dyn Backend> {
    unreachable!("the harness runs no GPU test in a build without the gpu feature")
}

/// The cases of a physics suite, each test function once per backend: `physics_suite!(a, b)` gives
/// `cpu::a`, `gpu::a`, `cpu::b`, `gpu::b` (the GPU ones gated by the adapter, see `harness`).
#[macro_export]
macro_rules! physics_suite {
    ($($test:ident),* $(,)?) => {
        vec![$(
            harness::test(concat!("cpu::", stringify!($test)), || $test(cpu)),
            harness::gpu_test(concat!("gpu::", stringify!($test)), || $test(gpu)),
        )*]
    };
}

/// A configuration at rest under `law`, as a state any backend starts from.
pub fn at_rest(configuration: Configuration, law: ContactParameters) -> SystemState {
    CpuBackend::new(configuration, law, CpuOptions::default()).expect("configuration").export_state()
}

/// A random packing relaxed by FIRE on the backend `make` builds.
pub fn relaxed_on(make: Factory, n: usize, alpha: Real, phi: Real, seed: u64, tolerance: Real) -> (Box<dyn Backend>, FireReport) {
    let c = random_configuration(n, alpha, phi, seed, SKIN).expect("configuration");
    let mut b = make(&at_rest(c, ContactParameters::elastic()), false);
    let report = b.minimise(&FireOptions { force_tolerance: tolerance, max_iterations: 200_000, ..Default::default() }).unwrap();
    (b, report)
}

pub const SKIN: Real = DEFAULT_SKIN;

/// A random packing of `n` rods at `phi`, relaxed by FIRE with the elastic law.
pub fn relaxed_packing(n: usize, alpha: Real, phi: Real, seed: u64, tolerance: Real) -> (CpuBackend, FireReport) {
    let c = random_configuration(n, alpha, phi, seed, SKIN).expect("configuration");
    let mut b = CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default()).expect("backend");
    let report = b.minimise(&FireOptions { force_tolerance: tolerance, max_iterations: 200_000, ..Default::default() }).unwrap();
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
