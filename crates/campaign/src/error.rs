//! Why a job failed, as a value: the errors of the engine, the protocols and the store, and what the
//! executor itself finds, carried to the runner, which writes the formatted diagnosis into the job's file.

use crate::import::ImportError;
use crate::kept::KeptError;
use rodpack_engine::error::EngineError;
use rodpack_engine::fire::FireStall;
use rodpack_protocols::record::ProtocolError;
use rodpack_store::{Status, StoreError};

/// Why a job failed: the engine's, the protocol's or the store's own error, or what the executor found,
/// carried to the runner, which formats it as the job's diagnosis.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error(transparent)]
    Protocol(#[from] ProtocolError),
    #[error(transparent)]
    Store(#[from] StoreError),
    /// An imported packing's file, refused when the job starts (moved, changed, or not a packing).
    #[error(transparent)]
    Import(#[from] ImportError),
    #[error("an imported packing without its file: load the campaign file again")]
    ImportWithoutFile,
    #[error("its packing {id} is {}", status.as_str())]
    PackingNotDone { id: String, status: Status },
    /// FIRE made no progress for its stall window (a cycle or a stall, not slowness): the stall (its
    /// `Display` is the diagnosis), and the command that reproduces it.
    #[error("FIRE {stall}; to reproduce: {reproduce}")]
    FireStalled { stall: FireStall, reproduce: String },
    /// A snapshot or packing state that cannot be read: of another build's format, or damaged.
    #[error("{what}: {error}")]
    Kept { what: String, error: KeptError },
    /// The job's own checkpoint is of a format another build wrote and this one does not read: the job is
    /// left as its file holds it (not marked failed, which would drop the checkpoint), for that build to
    /// finish, or for `--restart-unreadable` to start again.
    #[error(
        "its checkpoint: {error}; finish the job with the build that wrote it, or start it again with \
         `rodpack campaign run --restart-unreadable`"
    )]
    OtherBuild { error: KeptError },
}

impl JobError {
    /// Whether the job is left as its file holds it ([`JobError::OtherBuild`]) instead of marked failed.
    pub fn is_left(&self) -> bool {
        matches!(self, JobError::OtherBuild { .. })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// The runner's diagnosis of a stall: FIRE's words for it and the command, as before the stall was a value.
    #[test]
    fn a_stalled_packing_is_worded_with_the_stall_and_the_command() {
        let stall = FireStall {
            window: 20000,
            iteration: 20417,
            energy: 1.25,
            residual: 3e-9,
            best_energy: 1.0,
            best_residual: 2e-9,
            uphill_steps: 12,
        };
        let e = JobError::FireStalled { stall, reproduce: "rodpack bench prepare --case 1:0.76".into() };
        assert_eq!(
            e.to_string(),
            "FIRE stalled: in the last 20000 iterations (to 20417) neither the energy fell below its best 1.000000000e0 nor the residual \
             below its best 2.000e-9 (now 1.250000000e0 and 3.000e-9; 12 uphill steps in all): a cycle or a plateau, not a minimum; to \
             reproduce: rodpack bench prepare --case 1:0.76"
        );
    }

    #[test]
    fn an_import_error_is_worded_as_the_import_words_it() {
        let path = PathBuf::from("/data/p.xyz");
        let changed = ImportError::Changed { path, sha256: "ab".repeat(32), expected: "cd".repeat(32) };
        let words = changed.to_string();
        assert_eq!(JobError::from(changed).to_string(), words);
        assert_eq!(
            words,
            "/data/p.xyz changed since the campaign file was read (SHA-256 abababababab..., the job's cdcdcdcdcdcd...): run the \
             campaign again (the changed file is a new job)"
        );
    }
}
