//! # rodpack-engine
//!
//! The simulation state of a packing of frictional spherocylinders and the operations on it: contact
//! geometry, the Cundall-Strack contact law, neighbour lists, velocity-Verlet dynamics under Lees-Edwards
//! shear, and FIRE minimisation. It knows nothing of files, campaigns or YAML; `rodpack-protocols`
//! composes its operations into prepare/ramp/oscillate/quasistatic runs.
//!
//! The physics is `MODEL.md` (in `shared/`), implemented here once:
//!
//! | concept | home |
//! |---|---|
//! | 3-vectors, the precision (`Real = f64`) | [`vec3`] |
//! | rod shape, volume, inertia of a spherocylinder | [`particle`] |
//! | periodic box, Lees-Edwards offset, minimum image, wrapping | [`boundary`] |
//! | closest points of two backbones (parallel, crossing, end/side); the smooth near-parallel distance | [`geometry`] |
//! | one pair: lever arms, Cundall-Strack law in four compile-time variants | [`contact`] |
//! | Verlet list by sub-segment cells, O(N) for long rods | [`neighbour`] |
//! | tangential springs carried across rebuilds | [`history`] |
//! | stability limit and default time step | [`time_step`] |
//! | the stiffest modes of a packing's contact network, measured, and the limit they set | [`network_modes`] |
//! | the imposed strain (rest, steady, oscillatory) | [`drive`] |
//! | an isotropic affine strain of a state (box, centres, the springs it loads) | [`isotropic_strain`] |
//! | FIRE 2.0 control, its options, report and progress | [`fire`] |
//! | stress, contact statistics, energy budget | [`observables`] |
//! | the contact network of a state: pairs, contact points, normal and tangential forces | [`contact_network`] |
//! | a state's mean and median normal force, its virial check, the rods touching with their own caps | [`contact_forces`] |
//! | random initial configurations (bidisperse, isotropic; overlapping or by random sequential addition) | [`packing`] |
//! | checkpointable state | [`state`] |
//! | what every backend shares of its numerics: skin, rebuild policy, time-step check, box rule; the checks of a state before a backend loads it; the largest healthy motion per step | [`numerics`] |
//! | the interface of every backend | [`backend`] |
//! | choosing a backend (`auto`, `cpu`, `gpu`) and making one from the choice | [`select`] |
//! | systems of one packing advanced together (a GPU batch, or CPU backends one after another) | [`batch`] |
//! | the double-precision reference backend | [`cpu`] |
//! | the wgpu/WGSL backend (f64 kernels, device-side step and FIRE loops; the `gpu` feature) | `gpu` |
//!
//! ```
//! use rodpack_engine::prelude::*;
//!
//! // two crossed rods of aspect ratio 4, slightly overlapping, in a box of 20
//! let shape = Shape::with_aspect_ratio(1.0, 4.0);
//! let configuration = Configuration {
//!     bx: LeesEdwardsBox::cubic(20.0),
//!     shapes: vec![shape, shape],
//!     positions: vec![Vec3::new(10.0, 10.0, 10.0), Vec3::new(10.0, 10.0, 10.95)],
//!     axes: vec![Vec3::X, Vec3::Y],
//! };
//! let mut engine = CpuBackend::new(configuration, ContactParameters::standard(0.5), CpuOptions::default()).unwrap();
//! let before = engine.observe();
//! assert_eq!(before.contacts, 1);
//! engine.set_drive(Drive::Steady { rate: 1e-3 });
//! engine.advance(100).unwrap();
//! assert!(engine.observe().energies.kinetic() > 0.0);
//! ```
//!
//! Units: lengths in the small diameter `d = 1`, mass `m = 1`, time `sqrt(m/k_n)`, stress `k_n/d`.
//!
//! Where MODEL.md is silent (no SLLOD term, the near-parallel regularisation, the time-step bound, FIRE
//! details) the choice is written in `docs/model-notes.md`.
//!
//! The GPU backend and its dependency on wgpu are behind the `gpu` cargo feature, on by default; a build
//! with `--no-default-features` has the CPU backend only, and refuses `gpu` with a message saying so.
//!
//! What the engine does not do: choose protocols, sample schedules or files; it reports observables when
//! asked and keeps integrals (work, dissipation) between samples.

pub mod backend;
pub mod batch;
pub mod boundary;
pub mod contact;
pub mod contact_forces;
pub mod contact_network;
pub mod cpu;
pub mod drive;
pub mod error;
pub mod fire;
pub mod geometry;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod history;
pub mod isotropic_strain;
pub mod neighbour;
pub mod network_modes;
pub mod numerics;
pub mod observables;
pub mod packing;
pub mod particle;
pub mod select;
pub mod state;
pub mod time_step;
pub mod vec3;

/// The names most users need.
pub mod prelude {
    pub use crate::backend::{Backend, BackendInfo, ForceSnapshot};
    pub use crate::boundary::LeesEdwardsBox;
    pub use crate::contact::{ContactParameters, LawKind};
    pub use crate::cpu::{CpuBackend, CpuOptions};
    pub use crate::drive::Drive;
    pub use crate::error::EngineError;
    pub use crate::fire::{FireHooks, FireOptions, FireProgress, FireReport};
    #[cfg(feature = "gpu")]
    pub use crate::gpu::{GpuBackend, GpuOptions};
    pub use crate::neighbour::DEFAULT_SKIN;
    pub use crate::numerics::NumericsOptions;
    pub use crate::observables::{Energies, Observables};
    pub use crate::packing::random_configuration;
    pub use crate::particle::Shape;
    pub use crate::select::BackendChoice;
    pub use crate::state::{Configuration, SystemState};
    pub use crate::vec3::{Real, Vec3};
}
