//! # rodpack-export
//!
//! A packing (or a sheared state) with its contact network, in the files that viewers and analysis tools
//! open directly: extended XYZ ([`xyz`]: OVITO, `ase.io`) and GSD with the HOOMD schema ([`gsd`]: OVITO,
//! the `gsd` Python package). Both go through one [`Frame`]: the state in the frame these tools use, a
//! triclinic cell centred on the origin whose tilt is the Lees-Edwards offset, with each rod's orientation
//! as the quaternion that turns the body `z` axis onto its axis ([`quaternion`]). Each format also reads
//! back what it writes, so a round trip is tested and an exported file can start a run elsewhere.
//!
//! ```
//! use rodpack_engine::prelude::*;
//! use rodpack_export::Frame;
//!
//! let configuration = random_configuration(150, 1.0, 0.3, 1, DEFAULT_SKIN).unwrap();
//! let state = CpuBackend::new(configuration, ContactParameters::elastic(), CpuOptions::default()).unwrap().export_state();
//! let frame = Frame::of(&state);
//! let mut text = Vec::new();
//! rodpack_export::xyz::write_rods(&mut text, &frame, "").unwrap();
//! let back = rodpack_export::xyz::read_rods(std::str::from_utf8(&text).unwrap()).unwrap();
//! assert_eq!(back.positions, frame.positions);
//! ```
//!
//! Formats and names: `docs/export.md`, `schemas/results.md`. It knows nothing of stores or campaigns.

mod frame;
pub mod gsd;
pub mod quaternion;
pub mod xyz;

pub use frame::{Frame, RodType};

/// What can go wrong reading an exported file.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("{0}")]
    Format(String),
}

pub type Result<T> = std::result::Result<T, ExportError>;
