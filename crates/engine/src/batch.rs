//! Systems of one packing advanced together, whatever the backend: a [`Batch`]. On the GPU it is one
//! [`crate::gpu::GpuBatch`] (every system in one set of buffers and dispatches); on the CPU, independent
//! backends advanced one after the other (the CPU gains nothing from a batch: a campaign runs its jobs
//! there one at a time). A runner that advances several protocol runs at once holds one, asks each run
//! for its steps, and calls [`Batch::advance_each`] once; a single run is a batch of one.

use crate::backend::Backend;
use crate::cpu::CpuOptions;
use crate::error::EngineError;
use crate::select::{backend_from_state, BackendChoice};
use crate::state::SystemState;

/// Systems of one packing, each a [`Backend`], advanced together.
pub struct Batch {
    systems: Vec<Box<dyn Backend>>,
    /// The device's batch the systems belong to (the GPU backend).
    #[cfg(feature = "gpu")]
    device: Option<crate::gpu::GpuBatch>,
}

impl Batch {
    /// One system per state, on the chosen backend (`cpu` as for [`backend_from_state`]). On the GPU the
    /// states must be of one packing: the same rods in the same box, with the same skin.
    pub fn from_states(choice: BackendChoice, states: &[SystemState], cpu: CpuOptions) -> Result<Self, EngineError> {
        #[cfg(feature = "gpu")]
        if choice.resolve() == BackendChoice::Gpu {
            let device =
                crate::gpu::GpuBatch::from_states(states, crate::gpu::GpuOptions { numerics: cpu.numerics, ..Default::default() })?;
            let systems = (0..device.len()).map(|k| Box::new(device.system(k)) as Box<dyn Backend>).collect();
            return Ok(Batch { systems, device: Some(device) });
        }
        let systems = states.iter().map(|s| backend_from_state(choice, s, cpu)).collect::<Result<_, _>>()?;
        Ok(Batch {
            systems,
            #[cfg(feature = "gpu")]
            device: None,
        })
    }

    pub fn len(&self) -> usize {
        self.systems.len()
    }

    pub fn is_empty(&self) -> bool {
        self.systems.is_empty()
    }

    /// System `k`.
    pub fn system(&mut self, k: usize) -> &mut dyn Backend {
        &mut *self.systems[k]
    }

    /// Advance each listed system `(k, steps)` by its own steps (on the GPU in one set of dispatches): a
    /// result per listed system, in the order listed; a failure stops that system only.
    pub fn advance_each(&mut self, steps: &[(usize, u64)]) -> Vec<Result<(), EngineError>> {
        #[cfg(feature = "gpu")]
        if let Some(device) = &self.device {
            return device.advance_each(steps);
        }
        steps.iter().map(|&(k, n)| self.systems[k].advance(n)).collect()
    }
}

/// The most systems like `state` (its rods, its contacts) one [`Batch`] holds on the chosen backend: on
/// the GPU what the adapter's limits allow ([`crate::gpu::GpuBatch::systems_that_fit`], measured on a batch
/// of one), on the CPU one.
pub fn batch_capacity(choice: BackendChoice, state: &SystemState, cpu: CpuOptions) -> Result<usize, EngineError> {
    #[cfg(feature = "gpu")]
    if choice.resolve() == BackendChoice::Gpu {
        let probe = crate::gpu::GpuBatch::from_states(
            std::slice::from_ref(state),
            crate::gpu::GpuOptions { numerics: cpu.numerics, ..Default::default() },
        )?;
        return Ok(probe.systems_that_fit());
    }
    let _ = (choice, state, cpu);
    Ok(1)
}
