//! Campaign files: expansion, stable job identity, errors a user can act on, and the checked-in schema.

use rodpack_campaign::jobs::{expand, JobKind};
use rodpack_campaign::load::{load, parse, SpecError};
use std::collections::BTreeSet;
use std::path::Path;

fn quickstart() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../campaigns/quickstart.yaml")).unwrap()
}

fn ids(text: &str) -> Vec<String> {
    expand(&parse("test.yaml", text).unwrap()).into_iter().map(|j| j.id).collect()
}

#[test]
fn quickstart_expands_to_its_jobs_with_stable_ids() {
    let c = load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../campaigns/quickstart.yaml")).unwrap();
    let jobs = expand(&c.spec);
    // 2 seeds; 2 frictions x (ramp + oscillation) per packing
    assert_eq!(jobs.len(), 2 + 2 * 2 * 2);
    assert_eq!(jobs.iter().filter(|j| j.kind == JobKind::Packing).count(), 2);
    let unique: BTreeSet<&String> = jobs.iter().map(|j| &j.id).collect();
    assert_eq!(unique.len(), jobs.len(), "ids must be distinct");
    assert!(jobs.iter().filter(|j| j.kind != JobKind::Packing).all(|j| j.depends_on.as_ref().is_some_and(|p| unique.contains(p))));
    assert_eq!(ids(&quickstart()), ids(&quickstart()), "the same file gives the same ids");
}

#[test]
fn reordering_the_keys_changes_no_id() {
    let a = "name: x\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: [1, 2] }\nlaw: { mu: [0.1, inf], c_t: 0.05 }\nprotocols:\n  - { kind: ramp, strain_rate: 1e-4, final_strain: 0.01 }\n";
    let b = "protocols:\n  - { final_strain: 0.01, strain_rate: 1e-4, kind: ramp }\nlaw: { c_t: 0.05, mu: [0.1, inf] }\npacking: { seed: [1, 2], phi: 0.76, alpha: 1.0, n: 150 }\nname: x\n";
    assert_eq!(ids(a), ids(b));
    // writing a number differently but exactly the same changes nothing either
    assert_eq!(ids(a), ids(&a.replace("1e-4", "0.0001")));
    // changing one value makes new jobs
    assert_ne!(ids(a), ids(&a.replace("0.05", "0.06")));
}

#[test]
fn adding_one_friction_adds_exactly_its_jobs() {
    let text = quickstart();
    let before: BTreeSet<String> = ids(&text).into_iter().collect();
    let grown = text.replace("mu: [0.1, inf]", "mu: [0.1, 1.0, inf]");
    assert_ne!(grown, text);
    let after: BTreeSet<String> = ids(&grown).into_iter().collect();
    assert!(before.is_subset(&after), "every existing job keeps its id");
    // one more friction: a ramp and an oscillation for each of the two packings
    assert_eq!(after.len() - before.len(), 4);
}

#[test]
fn an_unknown_key_is_named_with_its_line_and_column() {
    let text = quickstart().replace("  c_t: 0.05", "  c_t: 0.05\n  friction_angle: 12");
    let err = parse("quickstart.yaml", &text).unwrap_err();
    let SpecError::Invalid { line, column, ref message, .. } = err else { panic!("{err}") };
    let want = text.lines().position(|l| l.contains("friction_angle")).unwrap() + 1;
    assert_eq!((line, column), (want, 3), "{err}");
    assert!(message.contains("friction_angle") && message.contains("mu"), "the message lists what is accepted: {message}");
    assert!(err.to_string().starts_with(&format!("quickstart.yaml:{want}:3:")));
}

#[test]
fn a_packing_the_engine_cannot_make_is_refused_with_the_fix() {
    let text = quickstart().replace("alpha: 5.0", "alpha: 40.0").replace("phi: 0.6", "phi: 0.9");
    let err = parse("q.yaml", &text).unwrap_err().to_string();
    let line = text.lines().position(|l| l.trim_start().starts_with("phi:")).unwrap() + 1;
    assert!(err.starts_with(&format!("q.yaml:{line}:")), "{err}");
    assert!(err.contains("phi = 0.9") && err.contains("alpha = 40") && err.contains("particles are needed"), "{err}");
}

#[test]
fn infinite_friction_is_accepted_and_other_words_are_not() {
    let base = "name: x\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1 }\nlaw: { mu: MU }\nprotocols:\n  - { kind: ramp, strain_rate: 1e-4, final_strain: 0.01 }\n";
    for ok in ["inf", ".inf", "[0.1, inf]"] {
        assert!(parse("x.yaml", &base.replace("MU", ok)).is_ok(), "{ok}");
    }
    let err = parse("x.yaml", &base.replace("MU", "lots")).unwrap_err().to_string();
    assert!(err.contains("x.yaml:3:"), "{err}");
}

#[test]
fn the_checked_in_schema_is_up_to_date() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../schemas/campaign.schema.json");
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        checked_in == rodpack_campaign::campaign_schema(),
        "schemas/campaign.schema.json is stale: run `cargo run -p rodpack -- campaign schema > schemas/campaign.schema.json`"
    );
}

/// A grid with every kind of job and every time-step rule.
const EVERY_KIND: &str = "name: g
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: [1, 2], fire_tolerance: [1.0e-8, 1.0e-7] }
law: { mu: [0.1, inf] }
protocols:
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.003, time_step_over_default: [1.0, 0.5], sampling: { smallest_strain: 1.0e-5, per_decade: 3, linear: 5 } }
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.002, time_step: 0.01 }
  - { kind: oscillate, amplitude: 1.0e-3, strain_rate: 1.0e-3, cycles: 1, samples_per_cycle: 8 }
  - { kind: quasistatic, strain_step: 1.0e-4, final_strain: 3.0e-4 }
";

/// Ids and canonical texts are what existing stores hold (written down from stores made before the job
/// parameters were typed): changing how a job is described must not rename it.
#[test]
fn ids_and_canonical_texts_are_those_of_existing_stores() {
    let jobs = expand(&parse("g.yaml", EVERY_KIND).unwrap());
    assert_eq!(jobs.len(), 40);
    let find = |id: &str| jobs.iter().find(|j| j.id == id).unwrap_or_else(|| panic!("no job {id}"));
    assert_eq!(
        find("89ae1364f4802bcd").canonical,
        "kind=packing\nalpha=1.0\nfire_tolerance=1e-8\nn=150\nphi=0.76\nprecision=\"f64\"\nseed=1\n"
    );
    assert_eq!(
        find("53f2299b8040cd50").canonical,
        "kind=ramp\nc_n=0.5\nc_t=0.05\nfinal_strain=0.003\nk_n=1.0\nk_t=0.2857142857142857\nlinear=5\nmu=0.1\n\
         packing=\"89ae1364f4802bcd\"\nper_decade=3\nprecision=\"f64\"\nsmallest_strain=1e-5\nstrain_rate=0.001\n\
         time_step_over_default=0.5\n"
    );
    for (id, kind) in [
        ("5b110a36fa767c6e", JobKind::Packing),
        ("860ddd1eca0be71e", JobKind::Ramp),
        ("cd8c08b00463b525", JobKind::Oscillate),
        ("0ffe682e73d02e56", JobKind::Quasistatic),
    ] {
        assert_eq!(find(id).kind, kind);
    }
    // every job's parameters make a spec of its kind
    for j in &jobs {
        rodpack_campaign::job_spec::JobSpec::of(j).unwrap_or_else(|e| panic!("{e}"));
    }
}

/// The plan's step estimates, as the string-keyed estimator gave them for the same grid: FIRE assumed for
/// packings, ramps at their default step and at half of it (153, 305) and at a fixed step (200),
/// oscillations (320), quasistatic strain steps (3 of 2000 FIRE iterations).
#[test]
fn the_plan_estimates_the_steps_it_did() {
    let expansion = rodpack_campaign::jobs::expansion(&parse("g.yaml", EVERY_KIND).unwrap());
    let plan = rodpack_campaign::plan::plan(&expansion, 1e6, &Default::default());
    let steps: Vec<u64> = plan.jobs.iter().map(|j| j.estimated_steps).collect();
    let mut expected = vec![20_000; 4];
    expected.extend([153, 305].repeat(8));
    expected.extend([200; 8]);
    expected.extend([320; 8]);
    expected.extend([6000; 4]);
    assert_eq!(steps, expected);
    assert!(plan.jobs.iter().all(|j| j.particles == 150));
}
