//! The complete state of a simulation, independent of any backend's memory layout.
//!
//! [`Configuration`] is a packing: box, shapes, centres and axes. [`SystemState`] adds everything a run
//! needs to continue exactly: velocities, the drive, the law, the contacts with their tangential springs
//! and the forces they last exerted, and the energy accumulators. Importing an exported state and
//! advancing gives bit-identical results to never having stopped, on every backend
//! (`a_run_continued_from_its_exported_state_is_bit_identical` in `tests/packing_physics.rs`).

use crate::boundary::LeesEdwardsBox;
use crate::contact::ContactParameters;
use crate::drive::Drive;
use crate::particle::Shape;
use crate::vec3::{Real, Vec3};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Configuration {
    pub bx: LeesEdwardsBox,
    pub shapes: Vec<Shape>,
    /// Centres, wrapped into the box.
    pub positions: Vec<Vec3>,
    /// Unit axes.
    pub axes: Vec<Vec3>,
}

impl Configuration {
    pub fn len(&self) -> usize {
        self.shapes.len()
    }
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }
    /// `phi = sum V_i / V_box`.
    pub fn volume_fraction(&self) -> Real {
        self.shapes.iter().map(Shape::volume).sum::<Real>() / self.bx.volume()
    }
}

/// The time step: the default for the current law (follows the law when it changes) or fixed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum TimeStepChoice {
    Default,
    Fixed(Real),
}

/// One contact (or remembered pair) in canonical order `i < j`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactEntry {
    pub i: u32,
    pub j: u32,
    /// Tangential spring `xi` (zero without a spring law).
    pub spring: Vec3,
    /// Overlap at the reference point (`NaN` if none).
    pub reference_overlap: Real,
    /// Force on i at the last evaluation, and its tangential part.
    pub force: Vec3,
    pub tangential_force: Vec3,
    /// Torques of this contact on i and on j.
    pub torque_i: Vec3,
    pub torque_j: Vec3,
    pub sliding: bool,
    /// The pair touched at the last evaluation.
    pub in_contact: bool,
}

/// Integrals kept since the reference point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyAccumulators {
    pub work: Real,
    pub viscous_dissipation: Real,
    pub coulomb_dissipation: Real,
    /// Potential and kinetic energy at the reference point.
    pub reference_potential: Real,
    pub reference_kinetic: Real,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SystemState {
    pub configuration: Configuration,
    pub velocities: Vec<Vec3>,
    pub angular_momenta: Vec<Vec3>,
    /// Times each particle crossed the y faces (unwrapped `Y = y + images Ly`).
    pub y_images: Vec<i64>,
    pub time: Real,
    pub step: u64,
    pub law: ContactParameters,
    pub drive: Drive,
    pub time_step: TimeStepChoice,
    pub skin: Real,
    pub contacts: Vec<ContactEntry>,
    /// Whether the history keeps springs and reference overlaps.
    pub has_springs: bool,
    pub has_reference: bool,
    pub energy: EnergyAccumulators,
    /// Unwrapped `Y_i` at the reference point (empty if none).
    pub reference_y: Vec<Real>,
}

impl SystemState {
    /// A configuration at rest under `law`, listing pairs within `skin`: what a backend made from a
    /// configuration starts from.
    pub fn at_rest(configuration: Configuration, law: ContactParameters, skin: Real) -> Self {
        let n = configuration.len();
        let zeros = vec![Vec3::ZERO; n];
        SystemState {
            configuration,
            velocities: zeros.clone(),
            angular_momenta: zeros,
            y_images: vec![0; n],
            time: 0.0,
            step: 0,
            law,
            drive: Drive::Rest,
            time_step: TimeStepChoice::Default,
            skin,
            contacts: Vec::new(),
            has_springs: law.kind().map(crate::contact::LawKind::has_spring).unwrap_or(false),
            has_reference: false,
            energy: EnergyAccumulators::default(),
            reference_y: Vec::new(),
        }
    }
}
