//! What ramps and oscillations share: they advance the backend one sample at a time, and the run's own
//! value together with the backend's exported state is all that is needed to continue exactly.

use crate::record::{Progress, ProtocolError};
use rodpack_engine::backend::Backend;
use rodpack_engine::observables::Observables;
use serde::de::DeserializeOwned;
use serde::Serialize;

pub trait SampledRun: Serialize + DeserializeOwned {
    fn is_done(&self) -> bool;
    /// Advance to the next sample and record it. The backend must be the one the run started on, or one
    /// restored from its exported state at the last sample.
    fn advance(&mut self, backend: &mut dyn Backend) -> Result<&Observables, ProtocolError>;
    fn samples(&self) -> &[Observables];
    fn progress(&self) -> Progress;

    /// Advance to the end, reporting progress after every sample.
    fn run_to_end(&mut self, backend: &mut dyn Backend, progress: &mut dyn FnMut(&Progress)) -> Result<(), ProtocolError> {
        while !self.is_done() {
            self.advance(backend)?;
            progress(&self.progress());
        }
        Ok(())
    }
}
