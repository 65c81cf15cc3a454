//! kept: the bytes of every state the campaign keeps in its store, and what makes them safe to read back
//! with another build. A packing's state, a finished job's last state, a snapshot's, a running job's
//! checkpoint (its engine state and its protocol's run state) and a kept pressure-search start are bincode,
//! which has no field names: read with types of another layout it fails, or worse, reads other numbers.
//! So each is headed by what it is, the format of the engine state and of the protocol's run state it
//! holds, and the build that wrote it ([`BUILD`]). A reader refuses bytes of another format with that
//! build's name, instead of resuming from them ([`KeptError`]).
//!
//! The formats are numbers kept by hand: [`STATE_FORMAT`] for [`SystemState`], [`Kept::FORMAT`] for each
//! run state. Change the layout of one (a field added, removed, reordered or retyped, anywhere inside) and
//! bump its number: the test `kept_layouts` traces every layout and fails, naming the number to bump,
//! until the pinned trace is renewed. Bytes from before the headers (`rodpack` up to `7e201a3`) read as
//! format 1 of each. Where a kind keeps the type of an earlier format (`quasistatic::format_1`), its
//! checkpoints of that format are read and carried on ([`Kept::upgrade`]) instead of refused.

use rodpack_engine::state::SystemState;
use rodpack_protocols::frictional_prepare::FrictionalPreparation;
use rodpack_protocols::oscillate::OscillateRun;
use rodpack_protocols::prepare::{MinimisedStart, SearchCheckpoint};
use rodpack_protocols::quasistatic::{self, QuasistaticRun};
use rodpack_protocols::ramp::RampRun;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// The build that wrote what it keeps: the package version and the commit it was built at (uncommitted
/// changes are not shown; `unknown` where the build had no git).
pub const BUILD: &str = concat!("rodpack ", env!("CARGO_PKG_VERSION"), " (commit ", env!("RODPACK_COMMIT"), ")");

/// The layout of [`SystemState`], the engine state every kept state begins with.
pub const STATE_FORMAT: u32 = 1;

/// Bytes from before the headers: every format was 1.
const HEADERLESS_FORMAT: u32 = 1;

/// The first bytes of a headed state. Headerless bytes begin with a bincode `SystemState` (a length or a
/// number), never with these.
const MAGIC: &[u8; 8] = b"rodpack\x00";

/// What a kept state holds after its engine state: a protocol's run state, or nothing (`()`: a packing's
/// or a finished job's state, a snapshot's).
pub trait Kept: Serialize + DeserializeOwned {
    /// What it is, in the reader's words.
    const WHAT: &'static str;
    /// The layout of this run state: bump it when the layout changes (`kept_layouts` says so).
    const FORMAT: u32;
    /// The engine state and run state of `body` in an earlier run format `format`, carried into this one,
    /// where this build still reads that layout (`None`: it does not).
    fn upgrade(format: u32, body: &[u8]) -> Option<bincode::Result<(SystemState, Self)>> {
        let _ = (format, body);
        None
    }
}

/// `Kept` for run states read in their own format only: `type: what, format`.
macro_rules! kept {
    ($($t:ty: $what:literal, $format:literal;)*) => {
        $(impl Kept for $t {
            const WHAT: &'static str = $what;
            const FORMAT: u32 = $format;
        })*
    };
}

kept! {
    (): "state", 1;
    RampRun: "ramp checkpoint", 1;
    OscillateRun: "oscillation checkpoint", 1;
    FrictionalPreparation: "frictional preparation checkpoint", 1;
    SearchCheckpoint: "pressure search checkpoint", 1;
    // a pressure search's kept start (`starts/<key>.h5`): a state of its own, not headed by a SystemState
    MinimisedStart: "kept start", 1;
}

impl Kept for QuasistaticRun {
    const WHAT: &'static str = "quasistatic checkpoint";
    /// 2: `relative_tolerance` in its spec, `reach` in the run.
    const FORMAT: u32 = 2;
    fn upgrade(format: u32, body: &[u8]) -> Option<bincode::Result<(SystemState, Self)>> {
        (format == 1).then(|| {
            bincode::deserialize::<(SystemState, quasistatic::format_1::Run)>(body).map(|(state, old)| {
                let run = old.upgrade(&state.configuration);
                (state, run)
            })
        })
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Header {
    what: String,
    state_format: u32,
    run_format: u32,
    written_by: String,
}

/// Why kept bytes were not read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KeptError {
    /// Written in another format: read them with the build that wrote them, or start the job again.
    #[error(
        "a {what} of format {found} (written by {written_by}), which this build ({BUILD}) does not read: it reads \
         format {reads}; finish the job with the build that wrote it, or start the job again (remove its file, \
         `jobs/<id>.h5`, or `rodpack campaign run --restart-unreadable`)"
    )]
    OtherFormat { what: String, found: String, reads: String, written_by: String },
    /// Bytes of this format that do not decode: a damaged file.
    #[error("an unreadable {what} ({reason})")]
    Damaged { what: String, reason: String },
}

/// The formats as `state S, run R` (the run's left out for a bare state).
fn formats(state: u32, run: Option<u32>) -> String {
    match run {
        Some(r) => format!("{state} of the state and {r} of the run"),
        None => format!("{state} of the state"),
    }
}

/// `state` and `run`, headed, as the store keeps them.
pub fn encode<R: Kept>(state: &SystemState, run: &R) -> Vec<u8> {
    headed::<R>(STATE_FORMAT, &(state, run))
}

/// A kept start, headed.
pub fn encode_start(start: &MinimisedStart) -> Vec<u8> {
    headed::<MinimisedStart>(0, start)
}

fn headed<R: Kept>(state_format: u32, body: &impl Serialize) -> Vec<u8> {
    let header = Header { what: R::WHAT.into(), state_format, run_format: R::FORMAT, written_by: BUILD.into() };
    let mut bytes = MAGIC.to_vec();
    bincode::serialize_into(&mut bytes, &header).expect("a header serialises");
    bincode::serialize_into(&mut bytes, body).expect("a kept state serialises");
    bytes
}

/// The header and the body after it; headerless bytes as format 1 by an unknown build.
fn split(bytes: &[u8]) -> Result<(Header, &[u8]), KeptError> {
    match bytes.strip_prefix(MAGIC.as_slice()) {
        None => Ok((
            Header {
                what: String::new(),
                state_format: HEADERLESS_FORMAT,
                run_format: HEADERLESS_FORMAT,
                written_by: "a build before the format headers (up to 7e201a3)".into(),
            },
            bytes,
        )),
        Some(rest) => {
            let mut reader = rest;
            let header: Header = bincode::deserialize_from(&mut reader)
                .map_err(|e| KeptError::Damaged { what: "kept state's header".into(), reason: e.to_string() })?;
            Ok((header, reader))
        }
    }
}

/// The engine state and the run state of `bytes`, where both are of this build's formats.
pub fn decode<R: Kept>(bytes: &[u8]) -> Result<(SystemState, R), KeptError> {
    let (header, body) = split(bytes)?;
    let what = if header.what.is_empty() { R::WHAT.to_string() } else { header.what.clone() };
    let same_kind = header.what.is_empty() || header.what == R::WHAT;
    if same_kind && header.state_format == STATE_FORMAT && header.run_format != R::FORMAT {
        if let Some(upgraded) = R::upgrade(header.run_format, body) {
            return upgraded.map_err(|e| KeptError::Damaged { what, reason: e.to_string() });
        }
    }
    if header.state_format != STATE_FORMAT || header.run_format != R::FORMAT || !same_kind {
        return Err(KeptError::OtherFormat {
            found: format!("{} ({what})", formats(header.state_format, Some(header.run_format))),
            reads: format!("{} ({})", formats(STATE_FORMAT, Some(R::FORMAT)), R::WHAT),
            what,
            written_by: header.written_by,
        });
    }
    bincode::deserialize(body).map_err(|e| KeptError::Damaged { what, reason: e.to_string() })
}

/// The engine state alone, whatever run state follows it (an export reads any job's state so).
pub fn state_of(bytes: &[u8]) -> Result<SystemState, KeptError> {
    let (header, body) = split(bytes)?;
    let what = if header.what.is_empty() { "state".to_string() } else { header.what.clone() };
    if header.state_format != STATE_FORMAT {
        return Err(KeptError::OtherFormat {
            found: formats(header.state_format, None),
            reads: formats(STATE_FORMAT, None),
            what,
            written_by: header.written_by,
        });
    }
    bincode::deserialize(body).map_err(|e| KeptError::Damaged { what, reason: e.to_string() })
}

/// A kept start, where it is of this build's format.
pub fn decode_start(bytes: &[u8]) -> Result<MinimisedStart, KeptError> {
    let (header, body) = split(bytes)?;
    if header.run_format != MinimisedStart::FORMAT {
        return Err(KeptError::OtherFormat {
            what: MinimisedStart::WHAT.into(),
            found: header.run_format.to_string(),
            reads: MinimisedStart::FORMAT.to_string(),
            written_by: header.written_by,
        });
    }
    bincode::deserialize(body).map_err(|e| KeptError::Damaged { what: MinimisedStart::WHAT.into(), reason: e.to_string() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rodpack_engine::contact::ContactParameters;
    use rodpack_engine::packing::random_configuration;

    fn state() -> SystemState {
        SystemState::at_rest(random_configuration(40, 1.0, 0.3, 3, 0.3).unwrap(), ContactParameters::standard(0.5), 0.3)
    }

    #[test]
    fn a_headed_state_reads_back_and_names_its_build() {
        let s = state();
        let bytes = encode(&s, &());
        assert!(bytes.starts_with(MAGIC));
        let (back, ()) = decode::<()>(&bytes).unwrap();
        assert_eq!(back, s);
        assert_eq!(state_of(&bytes).unwrap(), s);
        let (header, _) = split(&bytes).unwrap();
        assert_eq!(header.written_by, BUILD);
        assert_eq!((header.state_format, header.run_format, header.what.as_str()), (STATE_FORMAT, 1, "state"));
    }

    /// Bytes from before the headers read as format 1 (what every store up to now holds).
    #[test]
    fn headerless_bytes_read_as_format_1() {
        let s = state();
        let old = bincode::serialize(&(&s, ())).unwrap();
        assert_eq!(decode::<()>(&old).unwrap().0, s);
        assert_eq!(state_of(&old).unwrap(), s);
    }

    /// A checkpoint of another format is refused with its writer's name, never read as this one.
    #[test]
    fn another_format_is_refused_with_the_build_that_wrote_it() {
        let s = state();
        let header =
            Header { what: "state".into(), state_format: STATE_FORMAT + 1, run_format: 1, written_by: "rodpack 9.9 (commit abc)".into() };
        let mut bytes = MAGIC.to_vec();
        bincode::serialize_into(&mut bytes, &header).unwrap();
        bincode::serialize_into(&mut bytes, &(&s, ())).unwrap();
        let e = decode::<()>(&bytes).unwrap_err();
        assert!(matches!(e, KeptError::OtherFormat { .. }), "{e}");
        let text = e.to_string();
        assert!(text.contains("rodpack 9.9 (commit abc)") && text.contains("--restart-unreadable"), "{text}");
        assert!(matches!(state_of(&bytes), Err(KeptError::OtherFormat { .. })));
        // a run state of another kind is refused too, though the numbers agree
        let as_ramp = decode::<RampRun>(&encode(&s, &())).unwrap_err();
        assert!(as_ramp.to_string().contains("ramp checkpoint"), "{as_ramp}");
    }
}
