//! Why a job failed, as a value: the errors of the engine, the protocols and the store, and what the
//! executor itself finds, carried to the runner, which writes the formatted diagnosis into the job's file.

use crate::import::ImportError;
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
    /// A checkpoint, snapshot or packing state the job's file holds but that cannot be decoded.
    #[error("{what}: unreadable: {reason}")]
    Unreadable { what: String, reason: String },
}
