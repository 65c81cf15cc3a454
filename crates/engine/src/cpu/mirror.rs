//! The interface of a `CpuBackend` serving as the GPU backend's host *mirror* (see `crate::gpu`): what
//! the device needs to know to run a call, and the import of what it computed. With the `Backend` trait
//! and three crate-visible methods of `cpu/mod.rs` (`shapes`, `likely_cause`, `refresh_forces`), these are
//! all the GPU side sees of the mirror: the CPU backend's fields stay its own.

use super::CpuBackend;
use crate::boundary::LeesEdwardsBox;
use crate::contact::{ContactParameters, LawKind};
use crate::drive::Drive;
use crate::error::EngineError;
use crate::state::{Configuration, ContactEntry, EnergyAccumulators, SystemState};
use crate::vec3::{Real, Vec3};

/// What the device reads of the host state at the start of a call.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MirrorSettings {
    pub law: ContactParameters,
    /// The law's compile-time variant (validated when the law was set).
    pub kind: LawKind,
    pub drive: Drive,
    /// The time step in use.
    pub dt: Real,
    /// The box (its lengths, and the strain of the mirror's state).
    pub bx: LeesEdwardsBox,
    pub time: Real,
    pub step: u64,
    /// The neighbour-list skin and the rebuild rule, which the device follows too.
    pub skin: Real,
    pub rebuild_every_step: bool,
    /// Whether the history keeps springs and reference overlaps.
    pub has_springs: bool,
    pub has_reference: bool,
}

/// What the device computed, handed back to the mirror; the rest of the state (the law, the drive, the
/// time-step choice, the skin, the shapes, the reference point) is the mirror's own.
#[derive(Clone, Debug)]
pub(crate) struct DeviceResults {
    pub time: Real,
    pub step: u64,
    pub strain: Real,
    pub positions: Vec<Vec3>,
    pub axes: Vec<Vec3>,
    pub velocities: Vec<Vec3>,
    pub angular_momenta: Vec<Vec3>,
    pub y_images: Vec<i64>,
    /// Every pair in contact at the last evaluation, with its recorded forces and history.
    pub contacts: Vec<ContactEntry>,
    /// Whether the device kept springs and reference overlaps.
    pub has_springs: bool,
    pub has_reference: bool,
    /// The device's work and dissipation integrals.
    pub work: Real,
    pub viscous_dissipation: Real,
    pub coulomb_dissipation: Real,
}

impl CpuBackend {
    pub(crate) fn mirror_settings(&self) -> MirrorSettings {
        MirrorSettings {
            law: self.law,
            kind: self.kind,
            drive: self.drive,
            dt: self.dt,
            bx: self.bx,
            time: self.time,
            step: self.step,
            skin: self.options.skin,
            rebuild_every_step: self.options.rebuild_every_step,
            has_springs: self.history.has_springs(),
            has_reference: self.history.has_reference(),
        }
    }

    /// Take the device's results as the current state, through the import a checkpoint uses (which
    /// rebuilds the list and restores each contact's last evaluation exactly).
    pub(crate) fn import_device_results(&mut self, r: DeviceResults) -> Result<(), EngineError> {
        let state = SystemState {
            configuration: Configuration {
                bx: LeesEdwardsBox { lengths: self.bx.lengths, strain: r.strain },
                shapes: self.shapes(),
                positions: r.positions,
                axes: r.axes,
            },
            velocities: r.velocities,
            angular_momenta: r.angular_momenta,
            y_images: r.y_images,
            time: r.time,
            step: r.step,
            law: self.law,
            drive: self.drive,
            time_step: self.time_step,
            skin: self.options.skin,
            contacts: r.contacts,
            has_springs: r.has_springs,
            has_reference: r.has_reference,
            energy: EnergyAccumulators {
                work: r.work,
                viscous_dissipation: r.viscous_dissipation,
                coulomb_dissipation: r.coulomb_dissipation,
                ..self.energy
            },
            reference_y: self.reference_y.clone(),
        };
        self.load_state(&state)
    }
}
