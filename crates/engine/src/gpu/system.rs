//! What the host keeps of one system of a batch (the device holds its state): the law, the drive, the time
//! step, the clock, which history it keeps, its counters, and its last observation. The CPU twin is the
//! part of `CpuBackend` that is not arrays.

use crate::backend::WorkCounters;
use crate::contact::{ContactParameters, LawKind};
use crate::drive::Drive;
use crate::numerics::NumericsOptions;
use crate::particle::Shape;
use crate::state::TimeStepChoice;
use crate::time_step::default_time_step;
use crate::vec3::Real;

#[derive(Clone, Debug)]
pub(super) struct SystemHost {
    pub law: ContactParameters,
    /// The law's variant (validated when the law was set).
    pub kind: LawKind,
    pub drive: Drive,
    pub time_step: TimeStepChoice,
    /// The time step in use.
    pub dt: Real,
    pub time: Real,
    pub step: u64,
    pub strain: Real,
    /// The skin (the state's), the rebuild rule, the time-step check and the box rule.
    pub numerics: NumericsOptions,
    /// Whether the system keeps springs, reference overlaps and reference heights.
    pub has_springs: bool,
    pub has_reference: bool,
    pub has_reference_y: bool,
    pub counters: WorkCounters,
    /// `status[BUILDS]` already added to the counters.
    pub builds_seen: u32,
    /// Wall seconds the host spent driving the device for this system (its share of each call).
    pub host_seconds: Real,
    /// The system's scalars after its last observation, while the state has not changed since.
    pub observed: Option<Vec<f64>>,
}

impl SystemHost {
    pub fn update_time_step(&mut self, shapes: &[Shape]) {
        self.dt = match self.time_step {
            TimeStepChoice::Default => default_time_step(&self.law, shapes),
            TimeStepChoice::Fixed(dt) => dt,
        };
    }

    /// The state changes: the last observation no longer holds.
    pub fn touched(&mut self) {
        self.observed = None;
    }
}
