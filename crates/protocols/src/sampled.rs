//! What ramps and oscillations share: they advance the backend one sample at a time, and the run's own
//! value together with the backend's exported state is all that is needed to continue exactly.
//!
//! A sample is two halves: the steps to it ([`SampledRun::steps_to_next_sample`]), then its record
//! ([`SampledRun::record_sample`]). [`SampledRun::advance`] does both on one backend; a runner that
//! advances several runs in one batch of systems (`rodpack_engine::batch::Batch::advance_each`) takes the
//! steps of each, advances them together, and records each.

use crate::record::{Meter, Progress, ProtocolError};
use crate::sample::Sample;
use rodpack_engine::backend::Backend;

pub trait SampledRun {
    fn is_done(&self) -> bool;
    /// Steps from the last sample (or the start) to the next one.
    fn steps_to_next_sample(&self) -> Result<u64, ProtocolError>;
    /// Record the sample the backend has reached, `steps_to_next_sample` steps on. The backend must be the
    /// one the run started on, or one restored from its exported state at the last sample.
    fn record_sample(&mut self, backend: &mut dyn Backend) -> Result<&Sample, ProtocolError>;
    /// The run's wall time and steps, which whoever advances it adds to.
    fn meter(&mut self) -> &mut Meter;
    fn samples(&self) -> &[Sample];
    fn progress(&self) -> Progress;

    /// Advance to the next sample and record it.
    fn advance(&mut self, backend: &mut dyn Backend) -> Result<&Sample, ProtocolError> {
        let steps = self.steps_to_next_sample()?;
        self.meter().run(backend, |b| b.advance(steps))?;
        self.record_sample(backend)
    }

    /// Advance to the end, reporting progress after every sample.
    fn run_to_end(&mut self, backend: &mut dyn Backend, progress: &mut dyn FnMut(&Progress)) -> Result<(), ProtocolError> {
        while !self.is_done() {
            self.advance(backend)?;
            progress(&self.progress());
        }
        Ok(())
    }
}
