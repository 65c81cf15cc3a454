//! The interface every backend implements, and the protocols are written against.
//!
//! A backend owns the state on its device. The protocols ask it to advance `k` steps under a drive, to
//! minimise, to change the contact law or the drive, and to report observables at sample points only;
//! nothing else crosses the interface between samples. Which backend runs, and how one is made from a
//! choice, is [`crate::select`].

use crate::contact::ContactParameters;
use crate::drive::Drive;
use crate::error::EngineError;
use crate::fire::{FireHooks, FireOptions, FireProgress, FireReport};
use crate::network_modes::NetworkModes;
use crate::observables::Observables;
use crate::state::SystemState;
use crate::vec3::{Real, Vec3};

/// What a backend says about itself, for cost records.
#[derive(Clone, Debug, PartialEq)]
pub struct BackendInfo {
    /// `cpu` or `gpu`.
    pub name: String,
    /// Device description (processor, adapter).
    pub device: String,
    /// The arithmetic: `f64` on both backends.
    pub precision: String,
    pub threads: usize,
}

/// Per-particle force and torque at the last evaluation (for tests and backend parity).
#[derive(Clone, Debug, PartialEq)]
pub struct ForceSnapshot {
    pub forces: Vec<Vec3>,
    pub torques: Vec<Vec3>,
}

/// Counters that show what the backend did (cost records, tests).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WorkCounters {
    /// Force evaluations of dynamics steps and FIRE iterations.
    pub steps: u64,
    pub neighbour_builds: u64,
    pub table_grows: u32,
}

pub trait Backend {
    fn info(&self) -> BackendInfo;
    fn particle_count(&self) -> usize;

    fn law(&self) -> ContactParameters;
    /// Switch the contact law, keeping positions, velocities and contacts. Springs start from zero when
    /// the new law has them and the old one had not; they are dropped when the new law has none.
    fn set_law(&mut self, law: ContactParameters) -> Result<(), EngineError>;

    fn drive(&self) -> Drive;
    fn set_drive(&mut self, drive: Drive);

    fn time_step(&self) -> Real;
    /// Fix the time step; refused above the stability limit.
    fn set_time_step(&mut self, dt: Real) -> Result<(), EngineError>;
    /// [`Backend::set_time_step`] against a stability `limit` the caller has just measured (of
    /// [`Backend::network_modes`] under the current law), so that the network is not measured again.
    fn set_time_step_under(&mut self, dt: Real, limit: Real) -> Result<(), EngineError>;
    /// Go back to the default step of the current law.
    fn use_default_time_step(&mut self);
    /// The stiffest modes of the current contact network under the current law.
    fn network_modes(&self) -> NetworkModes;
    /// The stability limit of the current law and contact network ([`crate::network_modes`]).
    fn stability_limit(&self) -> Real {
        self.network_modes().stability_limit()
    }

    /// Advance `steps` velocity-Verlet steps under the current drive and law.
    fn advance(&mut self, steps: u64) -> Result<(), EngineError>;
    /// Shift every centre affinely by `d_gamma * y` along x and add `d_gamma` to the strain (quasistatic steps).
    fn apply_affine_strain(&mut self, d_gamma: Real);
    /// Scale the (cubic) box to the edge `edge` and every centre with it, the axes and velocities kept, the
    /// springs of the contacts advanced by the tangential part of the relative displacement the strain
    /// makes ([`crate::isotropic_strain`]), and evaluate the forces there (which projects and caps the
    /// springs); the box rule is checked first. The work of the box is not booked: a compression has no
    /// energy budget. The CPU backend does it in place; the GPU backend refuses
    /// ([`EngineError::NotOnThisBackend`]): its cell grid, and a batch's systems, share one box.
    fn scale_box(&mut self, edge: Real) -> Result<(), EngineError>;
    /// FIRE 2.0 with the elastic law; ends with zero velocities and forces of the current law. Not
    /// converging is a report (why, in [`FireReport::stop`]); an error is what kept FIRE from running (the
    /// device's, or a request this backend refuses).
    fn minimise(&mut self, options: &FireOptions) -> Result<FireReport, EngineError> {
        self.minimise_with_progress(options, &mut |_| {})
    }
    /// [`Backend::minimise`], calling `progress` about every `options.progress_every` iterations (a
    /// device backend reports at the end of the first batch of iterations past each multiple). The
    /// minimisation is the same with or without it.
    fn minimise_with_progress(
        &mut self,
        options: &FireOptions,
        progress: &mut dyn FnMut(&FireProgress),
    ) -> Result<FireReport, EngineError> {
        self.minimise_with(options, FireHooks::new(progress, None))
    }
    /// [`Backend::minimise_with_progress`] that also stops, with its report `interrupted`, once
    /// `hooks.interrupt` is set: at the next iteration on the host, after the submit in flight on a
    /// device (a second or less). The state is then where FIRE stood, at rest.
    fn minimise_with(&mut self, options: &FireOptions, hooks: FireHooks) -> Result<FireReport, EngineError>;
    /// Whether [`Backend::minimise_with`] keeps a minimisation under way and goes on with a kept one
    /// ([`FireHooks::keep`], [`FireHooks::resume`]), without friction: the CPU backend does; a device
    /// backend, whose FIRE control lives on the device, neither keeps nor resumes (a caller then starts a
    /// minimisation afresh from the kept state).
    fn resumes_minimisations(&self) -> bool {
        false
    }

    /// Observables of the current state.
    fn observe(&self) -> Observables;
    /// Start the energy budget, `delta_0` and `Y(0)` here.
    fn mark_reference(&mut self);

    fn export_state(&self) -> SystemState;
    fn import_state(&mut self, state: &SystemState) -> Result<(), EngineError>;

    fn forces(&self) -> ForceSnapshot;
    fn counters(&self) -> WorkCounters;
    /// Wall seconds the host spent driving a device (computing the steps' uniform blocks and encoding
    /// them; not the submits, nor waiting), where there is a device; `None` for a backend that computes on
    /// the host.
    fn host_seconds(&self) -> Option<Real> {
        None
    }
}
