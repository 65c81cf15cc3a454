//! The layouts of the states a store keeps (`rodpack_campaign::kept`), traced from their types and pinned
//! beside the format numbers they belong to: a layout that changes without its number fails here, so no
//! build reads another's checkpoint as its own.

use rodpack_campaign::kept::{Kept, STATE_FORMAT};
use rodpack_engine::state::SystemState;
use rodpack_protocols::frictional_prepare::FrictionalPreparation;
use rodpack_protocols::oscillate::OscillateRun;
use rodpack_protocols::prepare::{MinimisedStart, SearchCheckpoint};
use rodpack_protocols::quasistatic::QuasistaticRun;
use rodpack_protocols::ramp::RampRun;
use rodpack_protocols::sample::Sample;
use serde_reflection::{ContainerFormat, Format, Registry, Samples, Tracer, TracerConfig};
use sha2::{Digest, Sha256};

/// Every enum inside the kept states: traced first, so that each of their variants is in the layout (a
/// new enum inside one fails the trace with its name: add it here).
fn enums(tracer: &mut Tracer) {
    use rodpack_engine::{boundary::BoxRule, drive::Drive, fire::FireStopped, state::TimeStepChoice};
    use rodpack_protocols::frictional_prepare::{FrictionalStop, JammingTarget, Stage};
    use rodpack_protocols::pressure_search::SearchStopped;
    tracer.trace_simple_type::<Drive>().unwrap();
    tracer.trace_simple_type::<TimeStepChoice>().unwrap();
    tracer.trace_simple_type::<BoxRule>().unwrap();
    tracer.trace_simple_type::<FireStopped>().unwrap();
    tracer.trace_simple_type::<SearchStopped>().unwrap();
    tracer.trace_simple_type::<JammingTarget>().unwrap();
    tracer.trace_simple_type::<FrictionalStop>().unwrap();
    tracer.trace_simple_type::<Stage>().unwrap();
}

/// The layout of `T` as a digest of its traced formats (every container it holds, by name). A field's
/// serde alias shows as one more name with no format (`RampRun`'s old indicator name): the trace reads it
/// so, always the same, and bincode never sees names.
fn layout<T: serde::de::DeserializeOwned>() -> String {
    traced::<T>(|_| {}, None)
}

/// [`layout`] of `T` with the registry edited by `edit`, and one name's references renamed in the text
/// (`(from, to)`), before it is digested.
fn traced<T: serde::de::DeserializeOwned>(edit: impl FnOnce(&mut Registry), rename: Option<(&str, &str)>) -> String {
    let mut tracer = Tracer::new(TracerConfig::default());
    enums(&mut tracer);
    let samples = Samples::new();
    let (top, _) = tracer.trace_type_once::<T>(&samples).unwrap();
    let mut registry = tracer.registry_unchecked();
    edit(&mut registry);
    let mut text = format!("{top:?}\n{registry:?}");
    if let Some((from, to)) = rename {
        text = text.replace(&format!("TypeName({from:?})"), &format!("TypeName({to:?})"));
    }
    let digest = Sha256::digest(text.as_bytes());
    digest.iter().take(8).map(|b| format!("{b:02x}")).collect()
}

/// The layout of `(SystemState, R)` with `Sample<()>` traced as the `Observables` it wraps: the container
/// `Sample` dropped and every reference to it made one to `Observables`.
fn without_sample<R: serde::de::DeserializeOwned>() -> String {
    traced::<(SystemState, R)>(
        |registry| {
            let wrapper = registry.remove("Sample");
            assert!(
                matches!(&wrapper, Some(ContainerFormat::Struct(f)) if f.len() == 2 && f[0].value == Format::TypeName("Observables".into()) && f[1].value == Format::Unit),
                "Sample<()> is no (Observables, ()): {wrapper:?}"
            );
        },
        Some(("Sample", "Observables")),
    )
}

/// Row `(format, layout)` of kind `R`: the layout traced now against the one pinned for its format.
fn check<R: Kept>(name: &str, (format, pinned): (u32, &str), failures: &mut Vec<String>) {
    let found = layout::<(SystemState, R)>();
    match (R::FORMAT == format, found == pinned) {
        (true, true) => {}
        (true, false) => failures.push(format!(
            "{name} ({}): the layout changed ({pinned} is now {found}) but not its format number {format}: if a type \
             it holds changed, bump that kind's `Kept::FORMAT` in crates/campaign/src/kept.rs (or `STATE_FORMAT`, for a \
             change inside SystemState: every row changes), give kept.rs a reader of the old format where running \
             studies hold it, then pin ({{new format}}, \"{found}\") here; if no type changed (serde-reflection \
             updated: every row changes), pin the new traces without bumping",
            R::WHAT
        )),
        (false, _) => failures.push(format!(
            "{name} ({}): format {} has no pinned layout (the row is for {format}): pin ({}, \"{found}\") here",
            R::WHAT,
            R::FORMAT,
            R::FORMAT
        )),
    }
}

#[test]
fn kept_layouts_are_those_of_their_format_numbers() {
    // each kind's (run format, layout) at state format 1: renew a row only with its format number bumped
    assert_eq!(STATE_FORMAT, 1, "a new state format: renew every row below");
    let mut failures = Vec::new();
    check::<()>("packing or final state", (1, "6889cc7a5fdfc2c0"), &mut failures);
    check::<RampRun>("ramp", (2, "76f3e64612853a6b"), &mut failures);
    check::<OscillateRun>("oscillation", (2, "3123619833ac6f71"), &mut failures);
    check::<QuasistaticRun>("quasistatic", (3, "c13a5bf37b43f548"), &mut failures);
    check::<FrictionalPreparation>("frictional preparation", (1, "3573b03cbc7ae951"), &mut failures);
    check::<SearchCheckpoint>("pressure search", (2, "e4ccd518e5a3273f"), &mut failures);
    // the earlier formats a kind still reads: their types must trace as the layouts they were pinned with
    // (format 1 of the pressure search: `prepare::search_format_1`).
    // Format 1 of the ramp and the oscillation and 2 of the quasistatic run are the runs over `Sample<()>`:
    // with the wrapper taken out of the trace (`Sample<()>` holds the bare `Observables` and a unit, which
    // bincode writes as nothing) each must trace as the run did when its samples were `Observables`
    let quasistatic_1 = layout::<(SystemState, rodpack_protocols::quasistatic::format_1::Run)>();
    if quasistatic_1 != "4d3a068abe950d00" {
        failures.push(format!("quasistatic format 1 (quasistatic::format_1::Run) traces as {quasistatic_1}, not as format 1 did"));
    }
    let search_1 = layout::<(SystemState, rodpack_protocols::prepare::search_format_1::SearchCheckpoint)>();
    if search_1 != "010caba70a42f2ee" {
        failures.push(format!("pressure search format 1 (prepare::search_format_1) traces as {search_1}, not as format 1 did"));
    }
    let before_forces = [
        ("ramp format 1 (RampRun<Sample<()>>)", without_sample::<RampRun<Sample<()>>>(), "936b2a3d3d74ffe1"),
        ("oscillation format 1 (OscillateRun<Sample<()>>)", without_sample::<OscillateRun<Sample<()>>>(), "77ff67e4cdfe7487"),
        ("quasistatic format 2 (QuasistaticRun<Sample<()>>)", without_sample::<QuasistaticRun<Sample<()>>>(), "3d34502f611c736d"),
    ];
    for (what, found, pinned) in before_forces {
        if found != pinned {
            failures.push(format!("{what} traces, without its Sample wrapper, as {found}, not as that format did ({pinned})"));
        }
    }
    let start = layout::<MinimisedStart>();
    if (MinimisedStart::FORMAT, start.as_str()) != (1, "6838ee1a452e1c29") {
        failures.push(format!("kept start: format {} has layout {start}: bump its Kept::FORMAT and pin it", MinimisedStart::FORMAT));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
