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
//! format 1 of each where they decode so, and are another format where they do not (older layouts).
//! Where a kind keeps the type of an earlier format (`quasistatic::format_1`, or the run over samples
//! without their contact forces, `RampRun<Sample<()>>`), its checkpoints of that format are read and
//! carried on ([`Kept::upgrade`]) instead of refused. The header's byte layout is in
//! schemas/results.md (`checkpoint/state`).

use rodpack_engine::state::SystemState;
use rodpack_protocols::frictional_prepare::FrictionalPreparation;
use rodpack_protocols::oscillate::OscillateRun;
use rodpack_protocols::prepare::{search_format_1, MinimisedStart, SearchCheckpoint};
use rodpack_protocols::quasistatic::{self, QuasistaticRun};
use rodpack_protocols::ramp::RampRun;
use rodpack_protocols::sample::Sample;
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
    /// What it is: written into every header and compared on reading, so never reworded.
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
    FrictionalPreparation: "frictional preparation checkpoint", 1;
    // a pressure search's kept start (`starts/<key>.h5`): a state of its own, not headed by a SystemState
    MinimisedStart: "kept start", 1;
}

/// The engine state and the run of `body` in the layout `Old`, carried into this build's run by `carry`.
fn carried<Old: DeserializeOwned, New>(body: &[u8], carry: impl FnOnce(&SystemState, Old) -> New) -> bincode::Result<(SystemState, New)> {
    bincode::deserialize::<(SystemState, Old)>(body).map(|(state, old)| {
        let run = carry(&state, old);
        (state, run)
    })
}

impl Kept for SearchCheckpoint {
    const WHAT: &'static str = "pressure search checkpoint";
    /// 2: a search can be kept in the middle of a minimisation ([`SearchCheckpoint::minimising`]).
    const FORMAT: u32 = 2;
    fn upgrade(format: u32, body: &[u8]) -> Option<bincode::Result<(SystemState, Self)>> {
        (format == 1).then(|| carried(body, |_, old: search_format_1::SearchCheckpoint| old.upgrade()))
    }
}

impl Kept for RampRun {
    const WHAT: &'static str = "ramp checkpoint";
    /// 2: every sample holds its contact forces ([`Sample`]).
    const FORMAT: u32 = 2;
    fn upgrade(format: u32, body: &[u8]) -> Option<bincode::Result<(SystemState, Self)>> {
        (format == 1).then(|| carried(body, |_, old: RampRun<Sample<()>>| old.before_forces()))
    }
}

impl Kept for OscillateRun {
    const WHAT: &'static str = "oscillation checkpoint";
    /// 2: every sample holds its contact forces ([`Sample`]).
    const FORMAT: u32 = 2;
    fn upgrade(format: u32, body: &[u8]) -> Option<bincode::Result<(SystemState, Self)>> {
        (format == 1).then(|| carried(body, |_, old: OscillateRun<Sample<()>>| old.before_forces()))
    }
}

impl Kept for QuasistaticRun {
    const WHAT: &'static str = "quasistatic checkpoint";
    /// 2: `relative_tolerance` in its spec, `reach` in the run; 3: every sample holds its contact forces
    /// ([`Sample`]).
    const FORMAT: u32 = 3;
    fn upgrade(format: u32, body: &[u8]) -> Option<bincode::Result<(SystemState, Self)>> {
        match format {
            1 => Some(carried(body, |state, old: quasistatic::format_1::Run| old.upgrade(&state.configuration))),
            2 => Some(carried(body, |_, old: QuasistaticRun<Sample<()>>| old.before_forces())),
            _ => None,
        }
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
    /// Written in another format (or, headerless, in a layout from before 7e201a3): this build does not
    /// read them as what they are. What to do is the reader's to say (a job's checkpoint: `JobError`).
    #[error("a {what} of format {found} (written by {written_by}), which this build ({BUILD}) does not read: it reads format {reads}")]
    OtherFormat { what: String, found: String, reads: String, written_by: String },
    /// Bytes that do not decode as what their header says, or that hold another kind: a damaged file.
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

/// The words for the build of headerless bytes.
const BEFORE_HEADERS: &str = "a build before the format headers (7e201a3 or earlier)";

/// `state` and `run`, headed, as the store keeps them.
pub fn encode<R: Kept>(state: &SystemState, run: &R) -> Vec<u8> {
    headed::<R>(&(state, run))
}

/// A kept start, headed.
pub fn encode_start(start: &MinimisedStart) -> Vec<u8> {
    headed::<MinimisedStart>(start)
}

fn headed<R: Kept>(body: &impl Serialize) -> Vec<u8> {
    let header = Header { what: R::WHAT.into(), state_format: STATE_FORMAT, run_format: R::FORMAT, written_by: BUILD.into() };
    let mut bytes = MAGIC.to_vec();
    bincode::serialize_into(&mut bytes, &header).expect("a header serialises");
    bincode::serialize_into(&mut bytes, body).expect("a kept state serialises");
    bytes
}

/// A kept state's header and the body after it; headerless bytes (`headed` false) as format 1 of any
/// kind, by a build before the headers.
struct Split<'b> {
    header: Header,
    headed: bool,
    body: &'b [u8],
}

fn split(bytes: &[u8]) -> Result<Split<'_>, KeptError> {
    use bincode::Options;
    let Some(rest) = bytes.strip_prefix(MAGIC.as_slice()) else {
        let header = Header {
            what: String::new(),
            state_format: HEADERLESS_FORMAT,
            run_format: HEADERLESS_FORMAT,
            written_by: BEFORE_HEADERS.into(),
        };
        return Ok(Split { header, headed: false, body: bytes });
    };
    // bincode 1's defaults, with a bound, so that a damaged length cannot ask for any memory
    let options = bincode::DefaultOptions::new().with_fixint_encoding().allow_trailing_bytes().with_limit(4096);
    let mut reader = rest;
    let header: Header = options
        .deserialize_from(&mut reader)
        .map_err(|e| KeptError::Damaged { what: "kept state's header".into(), reason: e.to_string() })?;
    Ok(Split { header, headed: true, body: reader })
}

impl Split<'_> {
    /// Why the body did not decode: damage where a header says what it is; headerless, a layout from
    /// before the headers that this build does not read.
    fn failed(&self, what: &str, reads: &str, e: bincode::Error) -> KeptError {
        match self.headed {
            true => KeptError::Damaged { what: what.into(), reason: e.to_string() },
            false => KeptError::OtherFormat {
                what: what.into(),
                found: format!("before the headers, in a layout this build does not read ({e})"),
                reads: reads.into(),
                written_by: BEFORE_HEADERS.into(),
            },
        }
    }
}

/// `bytes` as a `T` that is a `what` of run format `run_format` (and of this build's state format), or
/// carried on from an earlier run format by `upgrade`.
fn read_as<T: DeserializeOwned>(
    bytes: &[u8],
    what: &str,
    run_format: u32,
    upgrade: impl FnOnce(u32, &[u8]) -> Option<bincode::Result<T>>,
) -> Result<T, KeptError> {
    let reads = format!("{} ({what})", formats(STATE_FORMAT, Some(run_format)));
    let s = split(bytes)?;
    let h = &s.header;
    if s.headed && h.what != what {
        return Err(KeptError::Damaged { what: what.into(), reason: format!("it holds a {}, not a {what}", h.what) });
    }
    if h.state_format == STATE_FORMAT && h.run_format != run_format {
        if let Some(upgraded) = upgrade(h.run_format, s.body) {
            return upgraded.map_err(|e| s.failed(what, &reads, e));
        }
    }
    if h.state_format != STATE_FORMAT || h.run_format != run_format {
        let kind = if s.headed { h.what.as_str() } else { "before the headers" };
        return Err(KeptError::OtherFormat {
            what: what.into(),
            found: format!("{} ({kind})", formats(h.state_format, Some(h.run_format))),
            reads,
            written_by: h.written_by.clone(),
        });
    }
    bincode::deserialize(s.body).map_err(|e| s.failed(what, &reads, e))
}

/// The engine state and the run state of `bytes`, where both are of this build's formats (or of an
/// earlier run format this build carries on, [`Kept::upgrade`]).
pub fn decode<R: Kept>(bytes: &[u8]) -> Result<(SystemState, R), KeptError> {
    read_as(bytes, R::WHAT, R::FORMAT, R::upgrade)
}

/// The engine state alone, whatever run state follows it (an export reads any job's state so).
pub fn state_of(bytes: &[u8]) -> Result<SystemState, KeptError> {
    let reads = formats(STATE_FORMAT, None);
    let s = split(bytes)?;
    let what = if s.headed { s.header.what.as_str() } else { "state" };
    if s.header.state_format != STATE_FORMAT {
        return Err(KeptError::OtherFormat {
            found: formats(s.header.state_format, None),
            reads,
            what: what.into(),
            written_by: s.header.written_by.clone(),
        });
    }
    bincode::deserialize(s.body).map_err(|e| s.failed(what, &reads, e))
}

/// A kept start, where it is of this build's format (a pressure search that cannot read it makes it
/// again).
pub fn decode_start(bytes: &[u8]) -> Result<MinimisedStart, KeptError> {
    read_as(bytes, MinimisedStart::WHAT, MinimisedStart::FORMAT, |_, _| None)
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
        let header = split(&bytes).unwrap().header;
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
        assert!(text.contains("rodpack 9.9 (commit abc)") && text.contains("reads format 1 of the state"), "{text}");
        assert!(matches!(state_of(&bytes), Err(KeptError::OtherFormat { .. })));
        // a run state of another kind is refused too, though the numbers agree
        let as_ramp = decode::<RampRun>(&encode(&s, &())).unwrap_err();
        assert!(as_ramp.to_string().contains("ramp checkpoint"), "{as_ramp}");
    }

    fn quasistatic_run() -> (SystemState, QuasistaticRun) {
        use rodpack_engine::backend::Backend;
        use rodpack_engine::cpu::{CpuBackend, CpuOptions};
        use rodpack_engine::fire::FireOptions;
        use rodpack_protocols::quasistatic::QuasistaticSpec;
        use rodpack_protocols::stints::StintRun;
        let mut b = CpuBackend::from_state(&state(), CpuOptions::default()).unwrap();
        let mut run = QuasistaticRun::start(&mut b, QuasistaticSpec::new(1e-4, 2e-4, FireOptions::default())).unwrap();
        run.advance(&mut b, None, &mut |_| {}).unwrap();
        (b.export_state(), run)
    }

    /// `old` headed as `format` of kind `R` by another build.
    fn headed_as<R: Kept>(format: u32, body: &impl Serialize) -> Vec<u8> {
        let header = Header { what: R::WHAT.into(), state_format: 1, run_format: format, written_by: "b".into() };
        let mut bytes = MAGIC.to_vec();
        bincode::serialize_into(&mut bytes, &header).unwrap();
        bincode::serialize_into(&mut bytes, body).unwrap();
        bytes
    }

    /// The bytes of a run (its samples' forces NaN after an upgrade: compared by bytes, not `==`).
    fn bytes_of(run: &impl Serialize) -> Vec<u8> {
        bincode::serialize(run).unwrap()
    }

    /// A quasistatic checkpoint of format 1, headerless (every running study's) or headed, and one of
    /// format 2 (samples without their forces) are carried on as the run they were, the samples' forces
    /// unknown; one of a format this build has no reader for is refused.
    #[test]
    fn a_format_1_or_2_quasistatic_checkpoint_is_carried_on() {
        let (s, run) = quasistatic_run();
        let unknown = bytes_of(&run.clone().map_samples(|x| Sample::without_forces(x.observed)));
        let old = quasistatic::format_1::Run::of(&run);
        let headerless = bincode::serialize(&(&s, &old)).unwrap();
        assert_eq!(bytes_of(&decode::<QuasistaticRun>(&headerless).unwrap().1), unknown);
        assert_eq!(bytes_of(&decode::<QuasistaticRun>(&headed_as::<QuasistaticRun>(1, &(&s, &old))).unwrap().1), unknown);
        let format_2 = run.clone().map_samples(|x| Sample { observed: x.observed, forces: () });
        assert_eq!(bytes_of(&decode::<QuasistaticRun>(&headed_as::<QuasistaticRun>(2, &(&s, &format_2))).unwrap().1), unknown);
        let header = Header { what: QuasistaticRun::WHAT.into(), state_format: 1, run_format: 1, written_by: "b".into() };
        let later = Header { run_format: 9, ..header };
        let mut bytes = MAGIC.to_vec();
        bincode::serialize_into(&mut bytes, &later).unwrap();
        bincode::serialize_into(&mut bytes, &(&s, &run)).unwrap();
        assert!(matches!(decode::<QuasistaticRun>(&bytes), Err(KeptError::OtherFormat { .. })));
    }

    /// A pressure search's checkpoint of format 1 (kept after a minimisation only), headerless or headed, is
    /// carried on as kept after its last minimisation; one of format 2 kept mid-way reads back with its run.
    #[test]
    fn a_format_1_search_checkpoint_is_carried_on_as_kept_after_its_minimisation() {
        use rodpack_engine::fire::{FireControl, FireOptions, FireReport, FireRun, StallWatch};
        use rodpack_protocols::pressure_search::PressureSearch;
        let s = state();
        let search = PressureSearch { target: 1e-4, relative_tolerance: 0.1, ..Default::default() };
        let report = FireReport { converged: true, iterations: 77, energy: 0.5, ..Default::default() };
        let old = search_format_1::SearchCheckpoint {
            search: search.clone(),
            above: None,
            report: report.clone(),
            iterations: 99,
            compression_steps: 3,
        };
        for bytes in [bincode::serialize(&(&s, &old)).unwrap(), headed_as::<SearchCheckpoint>(1, &(&s, &old))] {
            let (back, c) = decode::<SearchCheckpoint>(&bytes).unwrap();
            assert_eq!(back, s);
            assert_eq!((c.search, c.report, c.iterations, c.compression_steps), (search.clone(), report.clone(), 99, 3));
            assert!(c.above.is_none() && c.minimising.is_none());
        }
        let o = FireOptions::default();
        let run = FireRun { control: FireControl::new(&o, 0.25), stall: StallWatch::new(&o), report: report.clone() };
        let now = SearchCheckpoint { minimising: Some(run.clone()), ..old.upgrade() };
        assert_eq!(decode::<SearchCheckpoint>(&encode(&s, &now)).unwrap().1.minimising, Some(run));
    }

    /// A ramp or oscillation checkpoint of format 1 (samples without their forces), headerless or headed,
    /// is carried on as the run it was, its samples' forces unknown; this build's reads back as it is.
    #[test]
    fn a_format_1_ramp_or_oscillation_checkpoint_is_carried_on() {
        use rodpack_engine::backend::Backend;
        use rodpack_engine::cpu::{CpuBackend, CpuOptions};
        use rodpack_protocols::oscillate::OscillateSpec;
        use rodpack_protocols::ramp::RampSpec;
        use rodpack_protocols::sampled::SampledRun;
        let mut b = CpuBackend::from_state(&state(), CpuOptions::default()).unwrap();
        let mut ramp = RampRun::start(&mut b, RampSpec::new(ContactParameters::standard(0.5), 1e-3, 1e-3)).unwrap();
        ramp.advance(&mut b).unwrap();
        let s = b.export_state();
        let unknown = bytes_of(&ramp.clone().map_samples(|x| Sample::without_forces(x.observed)));
        let old = ramp.clone().map_samples(|x| Sample { observed: x.observed, forces: () });
        assert_eq!(bytes_of(&decode::<RampRun>(&bincode::serialize(&(&s, &old)).unwrap()).unwrap().1), unknown);
        assert_eq!(bytes_of(&decode::<RampRun>(&headed_as::<RampRun>(1, &(&s, &old))).unwrap().1), unknown);
        assert!(decode::<RampRun>(&encode(&s, &ramp)).unwrap().1 == ramp);
        let spec = OscillateSpec {
            law: ContactParameters::standard(0.5),
            amplitude: 1e-3,
            strain_rate: 1e-3,
            omega: None,
            cycles: 1,
            samples_per_cycle: 4,
            time_step: None,
        };
        let mut osc = OscillateRun::start(&mut b, spec).unwrap();
        osc.advance(&mut b).unwrap();
        let s = b.export_state();
        let unknown = bytes_of(&osc.clone().map_samples(|x| Sample::without_forces(x.observed)));
        let old = osc.clone().map_samples(|x| Sample { observed: x.observed, forces: () });
        assert_eq!(bytes_of(&decode::<OscillateRun>(&headed_as::<OscillateRun>(1, &(&s, &old))).unwrap().1), unknown);
        assert!(osc.samples[0].forces.contacts == osc.samples[0].contacts, "a new sample holds its forces");
    }

    /// Headerless bytes that do not decode are of an older layout: refused as another format (the job is
    /// left), not taken for damage; a header of another kind is damage.
    #[test]
    fn headerless_bytes_of_another_layout_and_headers_of_another_kind() {
        let (s, run) = quasistatic_run();
        let mut short = bincode::serialize(&(&s, &run)).unwrap();
        short.truncate(short.len() / 2);
        assert!(matches!(decode::<RampRun>(&short), Err(KeptError::OtherFormat { .. })));
        let e = decode::<RampRun>(&encode(&s, &run)).unwrap_err();
        assert!(matches!(&e, KeptError::Damaged { reason, .. } if reason.contains("quasistatic checkpoint")), "{e}");
    }

    /// A kept start reads back, headed or headerless; a damaged header's lengths ask for no memory.
    #[test]
    fn a_kept_start_reads_back_and_a_damaged_header_is_refused() {
        let start = MinimisedStart { state: state(), fire: Default::default() };
        assert_eq!(decode_start(&encode_start(&start)).unwrap().state, start.state);
        assert_eq!(decode_start(&bincode::serialize(&start).unwrap()).unwrap().state, start.state);
        let mut bytes = encode_start(&start);
        bytes[8..16].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(matches!(decode_start(&bytes), Err(KeptError::Damaged { .. })));
    }
}
