//! What the quasistatic runs and the frictional preparation share: they advance a backend one stint at a
//! time (a strain increment and its relaxation; a compression stint, or a relaxation), a stint that is
//! a minimisation stops at once when asked (and then records nothing: the backend is mid-stint, and the
//! run goes on from its last checkpoint, not from there), and the run's own value with the backend's
//! exported state between two stints is a checkpoint that continues exactly.
//!
//! A runner drives every such run with one loop (`rodpack_campaign`'s executor): a stint, its progress,
//! a checkpoint every so often, before a long stint ([`StintRun::checkpoint_before_next`]) and when a
//! stop is asked for between stints, until [`StintRun::is_done`].

use crate::record::{Progress, ProtocolError};
use crate::sample::Sample;
use rodpack_engine::backend::Backend;
use std::sync::atomic::AtomicBool;

pub trait StintRun {
    fn is_done(&self) -> bool;
    /// The next stint. Once `interrupt` is set a minimisation in it stops where it is and this returns
    /// `false` with nothing recorded. `progress` hears where a long stint's minimisation stands.
    fn advance(
        &mut self,
        backend: &mut dyn Backend,
        interrupt: Option<&AtomicBool>,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<bool, ProtocolError>;
    /// Where the run stands after its last stint.
    fn progress(&self) -> Progress;
    /// The samples recorded so far (a checkpoint keeps them as the job's series).
    fn samples(&self) -> &[Sample];
    /// Whether the next stint is long (a relaxation of a whole packing, not one of many short stints): a
    /// runner writes a checkpoint before it, so that a stop during it loses none of the stints before.
    fn checkpoint_before_next(&self) -> bool {
        false
    }
}
