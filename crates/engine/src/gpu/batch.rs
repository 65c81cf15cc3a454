//! Several systems of one packing on the device in one set of buffers: a [`GpuBatch`]. Every kernel runs
//! all of them in one dispatch, each with its own uniform block (law, drive, time step, strain), status
//! words, reductions and instability flag, so a sweep over the law or the rate on one packing keeps a large
//! device busy. Each system is a [`GpuBackend`] (the protocols run on it unchanged); `advance_each`
//! advances several by their own numbers of steps in one call. A system that fails or is done sits the
//! following steps out; the others go on.

use super::{GpuBackend, GpuOptions, Systems};
use crate::error::EngineError;
use crate::state::SystemState;
use std::cell::RefCell;
use std::rc::Rc;

/// Systems of one packing sharing the device's buffers and dispatches.
pub struct GpuBatch {
    systems: Rc<RefCell<Systems>>,
}

impl GpuBatch {
    /// A batch holding these states, one system each: the same rods in the same box, with the same skin
    /// (laws, drives, time steps, strains and histories may differ).
    pub fn from_states(states: &[SystemState], options: GpuOptions) -> Result<Self, EngineError> {
        Ok(GpuBatch { systems: Rc::new(RefCell::new(Systems::new(states, options)?)) })
    }

    pub fn len(&self) -> usize {
        self.systems.borrow().systems()
    }

    /// Bytes of the batch's storage buffers on the device (what a batch size is chosen against).
    pub fn device_bytes(&self) -> u64 {
        self.systems.borrow().buffers.sizes.total_bytes()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// System `k` as a backend of its own (it shares the batch's device and buffers).
    pub fn system(&self, k: usize) -> GpuBackend {
        assert!(k < self.len(), "system {k} of a batch of {}", self.len());
        GpuBackend { systems: Rc::clone(&self.systems), index: k }
    }

    /// Advance each listed system `(k, steps)` by its own steps in one set of dispatches: a result per
    /// listed system (a failure stops that system only).
    pub fn advance_each(&self, steps: &[(usize, u64)]) -> Vec<Result<(), EngineError>> {
        self.systems.borrow_mut().advance(steps)
    }
}
