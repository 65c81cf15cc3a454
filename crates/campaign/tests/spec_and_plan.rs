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
    // 2 seeds; 2 frictions x (ramp + oscillation) and the two quasistatic runs (g_0, mu = 0.05) per packing
    assert_eq!(jobs.len(), 2 + 2 * (2 * 2 + 2));
    assert_eq!(jobs.iter().filter(|j| j.kind() == JobKind::Packing).count(), 2);
    let unique: BTreeSet<&String> = jobs.iter().map(|j| &j.id).collect();
    assert_eq!(unique.len(), jobs.len(), "ids must be distinct");
    assert!(jobs.iter().filter(|j| j.kind() != JobKind::Packing).all(|j| j.depends_on.as_ref().is_some_and(|p| unique.contains(p))));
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
    let grown = text.replace("mu: [1.0, inf]", "mu: [0.1, 1.0, inf]");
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
        assert_eq!(find(id).kind(), kind);
    }
}

/// The plan's step estimates, as the string-keyed estimator gave them for the same grid: FIRE assumed for
/// packings, ramps at their default step and at half of it (153, 305) and at a fixed step (200),
/// oscillations (320), frictionless quasistatic strain steps (3 of `ASSUMED_FIRE_ITERATIONS_PER_STEP`, 5000
/// since the frictional and frictionless relaxations are costed apart; 2000 for both before).
#[test]
fn the_plan_estimates_the_steps_it_did() {
    let expansion = rodpack_campaign::jobs::expansion(&parse("g.yaml", EVERY_KIND).unwrap());
    let plan = rodpack_campaign::plan::plan(&expansion, 1e6, &Default::default());
    let steps: Vec<u64> = plan.jobs.iter().map(|j| j.estimated_steps).collect();
    let mut expected = vec![20_000; 4];
    expected.extend([153, 305].repeat(8));
    expected.extend([200; 8]);
    expected.extend([320; 8]);
    expected.extend([3 * rodpack_campaign::plan::ASSUMED_FIRE_ITERATIONS_PER_STEP; 4]);
    assert_eq!(steps, expected);
    assert!(plan.jobs.iter().all(|j| j.particles == 150));
    // a frictional relaxation converges in far fewer iterations than a frictionless one: costed apart
    let frictional = EVERY_KIND.replace("{ kind: quasistatic,", "{ kind: quasistatic, law: { mu: 0.1 },");
    let expansion = rodpack_campaign::jobs::expansion(&parse("g.yaml", &frictional).unwrap());
    let plan = rodpack_campaign::plan::plan(&expansion, 1e6, &Default::default());
    let last: Vec<u64> = plan.jobs.iter().rev().take(4).map(|j| j.estimated_steps).collect();
    assert_eq!(last, vec![3 * rodpack_campaign::plan::ASSUMED_FRICTIONAL_FIRE_ITERATIONS_PER_STEP; 4]);
}

/// One grid per aspect ratio, each with its own `phi` list and `n` (or `n: auto`): the packings are the
/// union, and a one-grid file gives the ids it always did.
const TWO_ALPHAS: &str = "name: two
packing:
  - { n: 150, alpha: 1.0, phi: [0.74, 0.76], seed: 1 }
  - { n: auto, alpha: 0.5, phi: 0.7, seed: 1 }
law: { mu: 0.1 }
protocols:
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.003 }
";

#[test]
fn a_list_of_grids_gives_each_alpha_its_own_phi_and_n() {
    use rodpack_engine::packing::smallest_admitted_even_n;
    let jobs = expand(&parse("two.yaml", TWO_ALPHAS).unwrap());
    let packings: Vec<_> = jobs.iter().filter(|j| j.kind() == JobKind::Packing).collect();
    let of = |j: &rodpack_campaign::jobs::Job| (j.real("alpha").unwrap(), j.real("phi").unwrap(), j.real("n").unwrap() as usize);
    let auto = smallest_admitted_even_n(0.5, 0.7, rodpack_engine::neighbour::DEFAULT_SKIN, Default::default(), 0).unwrap();
    assert_eq!(packings.iter().map(|j| of(j)).collect::<Vec<_>>(), [(1.0, 0.74, 150), (1.0, 0.76, 150), (0.5, 0.7, auto)]);
    assert_eq!(jobs.len(), 6, "one ramp per packing");
    // the first grid alone is the one-grid file it always was: same ids
    let one = "name: two\npacking: { n: 150, alpha: 1.0, phi: [0.74, 0.76], seed: 1 }\nlaw: { mu: 0.1 }\n\
               protocols:\n  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.003 }\n";
    let listed: BTreeSet<String> = jobs.iter().map(|j| j.id.clone()).collect();
    assert!(ids(one).iter().all(|id| listed.contains(id)));
    // n: auto with n_min: at least n_min, even; n_min without auto is refused at its key
    let at_least = expand(&parse("a.yaml", &TWO_ALPHAS.replace("n: auto,", "n: auto, n_min: 301,")).unwrap());
    assert!(at_least.iter().any(|j| j.real("alpha") == Some(0.5) && j.real("n") == Some(auto.max(302) as f64)), "{auto}");
    let err = parse("a.yaml", &TWO_ALPHAS.replace("n: 150,", "n: 150, n_min: 200,")).unwrap_err().to_string();
    assert!(err.starts_with("a.yaml:3:") && err.contains("packing[0].n_min") && err.contains("n: auto"), "{err}");
}

/// The Cartesian product of `alpha: [1, 40]` and `phi: [0.76, 0.1]` holds combinations no box admits at
/// `n = 150` (both at alpha 40): every one is named, with the `n` it needs, and the fix.
#[test]
fn every_impossible_combination_is_named_with_its_fix() {
    let text = TWO_ALPHAS.replace("alpha: 1.0, phi: [0.74, 0.76]", "alpha: [1.0, 40.0], phi: [0.76, 0.1]");
    let err = parse("x.yaml", &text).unwrap_err().to_string();
    assert!(err.starts_with("x.yaml:3:") && err.contains("packing[0].phi: 2 of the 4 combinations"), "{err}");
    for combination in ["phi = 0.76 with n = 150, alpha = 40", "phi = 0.1 with n = 150, alpha = 40"] {
        assert!(err.contains(combination), "{combination}: {err}");
    }
    assert!(err.contains("give n >= ") && err.contains("its own grid") && err.contains("n: auto"), "{err}");
    // with n: auto every combination is a packing
    let auto = text.replace("n: 150, alpha: [1.0, 40.0]", "n: auto, alpha: [1.0, 40.0]");
    assert_eq!(expand(&parse("x.yaml", &auto).unwrap()).iter().filter(|j| j.kind() == JobKind::Packing).count(), 5);
}

/// A value repeated, two grids or two blocks that overlap: each job once, with a note in the plan.
#[test]
fn jobs_given_twice_are_one_job_with_a_note() {
    let single = ids(TWO_ALPHAS);
    let repeated = TWO_ALPHAS
        .replace("mu: 0.1", "mu: [0.1, 0.1]")
        .replace("  - { n: auto", "  - { n: 150, alpha: 1.0, phi: 0.76, seed: 1 }\n  - { n: auto")
        .replace("protocols:\n", "protocols:\n  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.003, law: { mu: 0.1 } }\n");
    let expansion = rodpack_campaign::jobs::expansion(&parse("r.yaml", &repeated).unwrap());
    assert_eq!(expansion.jobs.iter().map(|j| j.id.clone()).collect::<Vec<_>>(), single);
    let notes = expansion.notes.join("\n");
    assert!(notes.contains("packing[1] gives 1 job that packing[0] gives already"), "{notes}");
    assert!(notes.contains("protocols[1] gives 6 jobs that protocols[0] gives already"), "{notes}");
    let plan = rodpack_campaign::plan::plan(&expansion, 1e6, &Default::default());
    assert!(plan.table().contains("note: protocols[1] gives 6 jobs"), "{}", plan.table());
}

/// A block's own law replaces the campaign's for its jobs; a ramp with no law anywhere is refused at the block.
#[test]
fn a_protocol_block_may_carry_its_own_law() {
    let text = TWO_ALPHAS.replace(
        "protocols:\n",
        "protocols:\n  - { kind: oscillate, amplitude: 1.0e-3, strain_rate: 1.0e-3, cycles: 1, samples_per_cycle: 8, law: { mu: [1.0e-5, 10] } }\n",
    );
    let jobs = expand(&parse("l.yaml", &text).unwrap());
    let mus = |kind: JobKind| -> BTreeSet<String> {
        jobs.iter().filter(|j| j.kind() == kind).map(|j| format!("{}", j.real("mu").unwrap())).collect()
    };
    assert_eq!(mus(JobKind::Oscillate), BTreeSet::from(["0.00001".to_string(), "10".to_string()]));
    assert_eq!(mus(JobKind::Ramp), BTreeSet::from(["0.1".to_string()]));
    let lawless = text.replace("law: { mu: 0.1 }\n", "");
    let err = parse("l.yaml", &lawless).unwrap_err().to_string();
    let line = lawless.lines().position(|l| l.contains("kind: ramp")).unwrap() + 1;
    assert!(err.starts_with(&format!("l.yaml:{line}:")) && err.contains("protocols[1]: a ramp block needs a contact law"), "{err}");
    // a key of another kind is refused at its key, saying whose it is
    let stray = TWO_ALPHAS.replace("final_strain: 0.003 }", "final_strain: 0.003, cycles: 2 }");
    let err = parse("s.yaml", &stray).unwrap_err().to_string();
    assert!(err.contains("protocols[0].cycles: is not a key of a ramp block (a key of oscillate and quasistatic)"), "{err}");
}

/// Finding `phi_J` is a campaign of packings alone: no `protocols` (or an empty list), no `law`.
#[test]
fn a_campaign_of_packings_alone_is_accepted() {
    for text in [
        "name: p\npacking: { n: 150, alpha: 1.0, phi: [0.5, 0.6, 0.7], seed: 1 }\n",
        "name: p\npacking: { n: 150, alpha: 1.0, phi: [0.5, 0.6, 0.7], seed: 1 }\nprotocols: []\n",
    ] {
        let expansion = rodpack_campaign::jobs::expansion(&parse("p.yaml", text).unwrap());
        assert_eq!(expansion.jobs.len(), 3);
        assert!(expansion.jobs.iter().all(|j| j.kind() == JobKind::Packing));
        assert_eq!(rodpack_campaign::plan::plan(&expansion, 1e6, &Default::default()).jobs.len(), 3);
    }
}

/// A value of the wrong type is refused at its key's line and column, with the key, the value and what
/// is accepted, in block and in flow style.
#[test]
fn a_wrong_type_is_named_at_its_key() {
    let block = "name: t\npacking:\n  n: NVALUE\n  alpha: 1.0\n  phi: 0.76\n  seed: SEED\nlaw:\n  mu: MU\nprotocols: []\n";
    let flow = "name: t\npacking: { alpha: 1.0, n: NVALUE, phi: 0.76, seed: SEED }\nlaw: { mu: MU }\n";
    let good = [("NVALUE", "150"), ("SEED", "1"), ("MU", "0.1")];
    let with = |text: &str, key: &str, value: &str| {
        let mut t = text.replace(key, value);
        for (k, v) in good {
            t = t.replace(k, v);
        }
        t
    };
    for (placeholder, value, key, says) in [
        ("NVALUE", "\"two hundred\"", "packing.n", "\"two hundred\" is not a whole number; give a number, a list, or auto"),
        ("SEED", "-1", "packing.seed", "-1 is negative"),
        ("MU", "infinite", "law.mu", "\"infinite\" is not a number; give a number, a list, or inf"),
    ] {
        for text in [block, flow] {
            let text = with(text, placeholder, value);
            let err = parse("t.yaml", &text).unwrap_err();
            let SpecError::Invalid { line, column, ref message, .. } = err else { panic!("{err}") };
            let bare = key.rsplit('.').next().unwrap();
            let want_line = text.lines().position(|l| l.contains(&format!("{bare}: {value}"))).unwrap();
            let want_column = text.lines().nth(want_line).unwrap().find(&format!("{bare}: {value}")).unwrap() + 1;
            assert_eq!((line, column), (want_line + 1, want_column), "{err}\n{text}");
            assert!(message.starts_with(&format!("{key}: ")) && message.contains(says), "{message}");
        }
    }
    // in a list of grids the path carries the index
    let listed = "name: t\npacking:\n  - { n: 150, alpha: 1.0, phi: 0.76, seed: 1 }\n  - { n: 150, alpha: 1.0, phi: abc, seed: 1 }\n";
    let err = parse("t.yaml", listed).unwrap_err().to_string();
    assert!(err.starts_with("t.yaml:4:") && err.contains("packing[1].phi: \"abc\" is not a number"), "{err}");
    // n: 0 is blamed on n, not on phi
    let err = parse("t.yaml", &with(block, "NVALUE", "0")).unwrap_err().to_string();
    assert!(err.starts_with("t.yaml:3:3:") && err.contains("packing.n: 0 rods"), "{err}");
}

/// The box rule at its default leaves the ids alone; the paper's reading is a new packing.
#[test]
fn the_box_rule_is_part_of_a_packing_only_when_it_is_not_the_default() {
    let base = "name: b\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1 RULE}\n";
    assert_eq!(ids(&base.replace("RULE", "")), ids(&base.replace("RULE", ", box_rule: longest_rods ")));
    assert_ne!(ids(&base.replace("RULE", "")), ids(&base.replace("RULE", ", box_rule: small_rods ")));
    let err = parse("b.yaml", &base.replace("RULE", ", box_rule: big ")).unwrap_err().to_string();
    assert!(err.contains("box_rule") && err.contains("longest_rods"), "{err}");
}

/// `snapshots` and `snapshots_per_decade` are parameters of a ramp only when given (the ids of a block
/// without them stay those above), in one canonical form whatever the order in the file, and refused at
/// their key when they cannot be taken.
#[test]
fn snapshots_are_parameters_only_when_given_and_checked_at_their_key() {
    let plain = "name: s\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1 }\nlaw: { mu: 0.1 }\n\
                 protocols:\n  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.003 }\n";
    let with = |keys: &str| plain.replace("final_strain: 0.003 }", &format!("final_strain: 0.003, {keys} }}"));
    let ramp = |text: &str| expand(&parse("s.yaml", text).unwrap_or_else(|e| panic!("{e}"))).pop().unwrap();
    assert!(!ramp(plain).canonical.contains("snapshots"));
    let listed = ramp(&with("snapshots: [1.0e-3, 1.0e-4, 1.0e-3]"));
    assert!(listed.canonical.contains("snapshots=\"0.0001,0.001\"\n"), "{}", listed.canonical);
    assert_eq!(listed.id, ramp(&with("snapshots: [1.0e-4, 1.0e-3]")).id);
    assert_ne!(listed.id, ramp(plain).id);
    assert!(ramp(&with("snapshots_per_decade: 2")).canonical.contains("snapshots_per_decade=2\n"));
    let err = |keys: &str| parse("s.yaml", &with(keys)).unwrap_err().to_string();
    let e = err("snapshots: [1.0e-4, 0.01]");
    assert!(e.starts_with("s.yaml:5:") && e.contains("protocols[0].snapshots[1]: 0.01 lies beyond the final strain 0.003"), "{e}");
    assert!(err("snapshots: [-1.0e-4]").contains("snapshots[0]: -0.0001 is not a strain"));
    assert!(err("snapshots: [1.0e-4], snapshots_per_decade: 1").contains("snapshots_per_decade: comes with `snapshots`"));
    assert!(err("snapshots_per_decade: 0").contains("at least 1"));
    let e = parse(
        "s.yaml",
        &plain.replace("kind: ramp", "kind: quasistatic, strain_step: 1.0e-4, snapshots: [1.0e-4]").replace("strain_rate: 1.0e-3, ", ""),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("snapshots: is not a key of a quasistatic block (a key of ramp)"), "{e}");
}

/// A protocol block is its kind's own struct: a wrong value in it is refused at its key's line and column,
/// a key of another kind at that key, and a block whose `kind` comes later reads the same as one where it
/// comes first.
#[test]
fn a_protocol_block_is_read_as_its_kind() {
    let base = "name: t\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1 }\nlaw: { mu: 0.1 }\nprotocols:\n  - kind: ramp\n    final_strain: 0.01\n    strain_rate: RATE\n";
    let err = parse("t.yaml", &base.replace("RATE", "fast")).unwrap_err();
    let SpecError::Invalid { line, column, ref message, .. } = err else { panic!("{err}") };
    assert_eq!((line, column), (7, 5), "{err}");
    assert!(message.starts_with("protocols[0].strain_rate: \"fast\" is not a number"), "{message}");
    let stray = base.replace("RATE", "1e-3") + "    cycles: 2\n";
    let err = parse("t.yaml", &stray).unwrap_err();
    let SpecError::Invalid { line, column, ref message, .. } = err else { panic!("{err}") };
    assert_eq!((line, column), (8, 5), "{err}");
    assert!(message.starts_with("protocols[0].cycles: is not a key of a ramp block (a key of oscillate and quasistatic)"), "{message}");
    let first = expand(&parse("t.yaml", &base.replace("RATE", "1e-3")).unwrap());
    let later =
        base.replace("RATE", "1e-3").replace("  - kind: ramp\n    final_strain: 0.01\n", "  - final_strain: 0.01\n    kind: ramp\n");
    let later = expand(&parse("t.yaml", &later).unwrap());
    assert_eq!(first, later);
    assert!(matches!(later[1].spec, rodpack_campaign::job_spec::JobSpec::Ramp(_)));
    let err = parse("t.yaml", &base.replace("RATE", "1e-3").replace("kind: ramp", "kind: shear")).unwrap_err().to_string();
    assert!(err.contains("shear") && err.contains("ramp") && err.contains("quasistatic"), "{err}");
}

/// A shear job is shown with its packing: the plan's JSON gives the packing's parameters, typed, beside the
/// job's own, and the table's row of a ramp shows its packing's varying `phi` (not `-`).
#[test]
fn the_plan_shows_each_shear_job_with_its_packing() {
    let text = "name: t\npacking: { n: 150, alpha: 1.0, phi: [0.76, 0.78], seed: 1 }\nlaw: { mu: 0.1 }\n\
                protocols:\n  - { kind: ramp, strain_rate: 1e-3, final_strain: 0.01 }\n";
    let plan = rodpack_campaign::plan::plan(&rodpack_campaign::jobs::expansion(&parse("t.yaml", text).unwrap()), 1e6, &Default::default());
    let ramps: Vec<_> = plan.jobs.iter().filter(|j| j.kind == JobKind::Ramp).collect();
    assert_eq!(ramps.len(), 2);
    for (ramp, phi) in ramps.iter().zip([0.76, 0.78]) {
        assert_eq!(ramp.packing_parameters.get("phi"), Some(&rodpack_campaign::jobs::Value::Real(phi)));
        assert_eq!(ramp.parameters.get("mu"), Some(&rodpack_campaign::jobs::Value::Real(0.1)), "numbers as numbers");
        let row = plan.table().lines().find(|l| l.starts_with(&ramp.id)).unwrap().to_string();
        assert!(row.contains(&format!("{phi}")), "{row}");
    }
    let json = serde_json::to_value(&plan.jobs[2]).unwrap();
    assert_eq!(json["packing_parameters"]["phi"], serde_json::json!(0.76));
    assert_eq!(json["depends_on"], serde_json::json!(plan.jobs[0].id));
}

/// A tab in the indentation (an editor's default) gets YAML's message with the reason and the fix: YAML
/// allows no tabs there.
#[test]
fn tab_indentation_is_named_as_not_allowed_in_yaml() {
    let text = "name: t\npacking:\n\tn: 150\n\talpha: 1.0\n";
    let e = parse("tabs.yaml", text).unwrap_err().to_string();
    assert!(e.starts_with("tabs.yaml:") && e.contains("indented with a tab") && e.contains("indent with spaces"), "{e}");
    // spaces where the tab was: no such message
    let spaced = parse("spaces.yaml", &text.replace('\t', "  ")).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(!spaced.contains("tab"), "{spaced}");
}

/// What a file says but cannot mean is refused at its key: an empty grid (no jobs), a law no block uses, a
/// modulus window or a smallest sampled strain past the final strain; a packing far too large for the
/// machine is planned without making its rods, and the plan names the job and the memory it needs.
#[test]
fn meaningless_requests_are_refused_when_the_file_is_read() {
    let base = "name: t\npacking: { n: 150, alpha: 1.0, phi: PHI, seed: 1 }\nlaw: { mu: MU }\nprotocols:\n  - { kind: ramp, strain_rate: 1e-3, final_strain: 0.01EXTRA }\n";
    let with = |phi: &str, mu: &str, extra: &str| base.replace("PHI", phi).replace("MU", mu).replace("EXTRA", extra);
    let refused = |text: &str| parse("t.yaml", text).unwrap_err().to_string();
    let e = refused(&with("[]", "0.1", ""));
    assert!(e.contains("packing.phi: an empty list makes no jobs"), "{e}");
    let e = refused(&with("0.76", "[]", ""));
    assert!(e.contains("law.mu: an empty list makes no jobs"), "{e}");
    let e = refused("name: t\npacking: []\n");
    assert!(e.contains("packing") && e.contains("empty list of grids"), "{e}");
    let e = refused("name: t\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1 }\nlaw: { mu: 0.1 }\n");
    assert!(e.starts_with("t.yaml:3:") && e.contains("law: is used by no protocol block"), "{e}");
    let e = refused(&with("0.76", "0.1", ", modulus_window: [1e-4, 0.05]"));
    assert!(e.contains("protocols[0].modulus_window") && e.contains("past the final strain 0.01"), "{e}");
    let e = refused(&with("0.76", "0.1", ", sampling: { smallest_strain: 0.02, per_decade: 3, linear: 4 }"));
    assert!(e.contains("protocols[0].sampling") && e.contains("smallest_strain 0.02"), "{e}");
    assert!(parse("t.yaml", &with("0.76", "0.1", ", modulus_window: [1e-4, 1e-3]")).is_ok());
    // a billion rods: read and planned with no rod made, and refused by the plan for a machine of 24 GiB
    let huge = parse("t.yaml", &with("0.76", "0.1", "").replace("n: 150", "n: 1000000000")).unwrap();
    let plan = rodpack_campaign::plan::plan(&rodpack_campaign::jobs::expansion(&huge), 1e6, &Default::default());
    let why = plan.too_large_for(24 << 30).expect("refused");
    assert!(why.contains(&plan.jobs[0].id) && why.contains("1000000000 rods") && why.contains("24.0 GiB"), "{why}");
    let small = rodpack_campaign::plan::plan(
        &rodpack_campaign::jobs::expansion(&parse("t.yaml", &with("0.76", "0.1", "")).unwrap()),
        1e6,
        &Default::default(),
    );
    assert_eq!(small.too_large_for(24 << 30), None);
}

/// A quasistatic block's logarithmic increments: both keys or neither, a first strain below the step; given,
/// they are part of the job's identity (and a list of first strains is a grid), absent they add nothing, so
/// the ids of equal-step blocks stand.
#[test]
fn logarithmic_increments_and_cycles_of_a_quasistatic_block_are_keys_of_the_job_and_half_of_a_pair_is_refused() {
    let text = |extra: &str| {
        format!(
            "name: t\npacking: {{ n: 150, alpha: 1.0, phi: 0.76, seed: 1 }}\nprotocols:\n  - {{ kind: quasistatic, strain_step: 1.0e-3, final_strain: 2.0e-2{extra} }}\n"
        )
    };
    let refused = |extra: &str| parse("t.yaml", &text(extra)).unwrap_err().to_string();
    let e = refused(", first_strain: 1.0e-6");
    assert!(e.contains("protocols[0].strain_steps_per_decade") && e.contains("first_strain needs"), "{e}");
    let e = refused(", strain_steps_per_decade: 5");
    assert!(e.contains("protocols[0].first_strain") && e.contains("needs first_strain"), "{e}");
    let e = refused(", first_strain: 2.0e-3, strain_steps_per_decade: 5");
    assert!(e.contains("protocols[0].first_strain") && e.contains("below the strain step 0.001"), "{e}");
    let e = refused(", first_strain: 1.0e-6, strain_steps_per_decade: 0");
    assert!(e.contains("protocols[0].strain_steps_per_decade"), "{e}");
    let e = refused(", cycles: 0");
    assert!(e.contains("protocols[0].cycles") && e.contains("at least 1 cycle"), "{e}");
    let cycled = expand(&parse("t.yaml", &text(", cycles: 2")).unwrap());
    assert_eq!(cycled.iter().find(|j| j.kind() == JobKind::Quasistatic).unwrap().parameters()["cycles"].to_string(), "2");
    let jobs = |extra: &str| expand(&parse("t.yaml", &text(extra)).unwrap());
    let (equal, log) = (jobs(""), jobs(", first_strain: [1.0e-6, 1.0e-7], strain_steps_per_decade: 5"));
    let qs = |jobs: &[rodpack_campaign::jobs::Job]| jobs.iter().filter(|j| j.kind() == JobKind::Quasistatic).cloned().collect::<Vec<_>>();
    let (equal, log) = (qs(&equal), qs(&log));
    assert_eq!((equal.len(), log.len()), (1, 2));
    assert!(!equal[0].parameters().contains_key("first_strain") && !equal[0].parameters().contains_key("strain_steps_per_decade"));
    let p = log[0].parameters();
    assert_eq!((p["first_strain"].to_string(), p["strain_steps_per_decade"].to_string()), ("1e-6".to_string(), "5".to_string()), "{p:?}");
    assert!(log[0].id != log[1].id && log.iter().all(|j| j.id != equal[0].id));
}

/// Increments that load the contacts by little more than FIRE's tolerance are noted in the plan, with the
/// key that resolves them; with `relative_tolerance` they are not, and one outside 0 to 1 is refused.
#[test]
fn increments_below_the_fire_tolerance_are_noted_with_the_key_that_resolves_them() {
    let text = |extra: &str| {
        format!(
            "name: q\npacking: {{ n: 150, alpha: 1.0, phi: 0.76, seed: 1 }}\nprotocols:\n  - {{ kind: quasistatic, strain_step: \
             1.0e-4, final_strain: 1.0e-3, first_strain: FIRST, strain_steps_per_decade: 5{extra} }}\n"
        )
    };
    let notes = |text: &str, first: &str| {
        let expansion = rodpack_campaign::jobs::expansion(&parse("q.yaml", &text.replace("FIRST", first)).unwrap());
        rodpack_campaign::plan::plan(&expansion, 1e6, &Default::default()).notes.join("\n")
    };
    let noted = notes(&text(""), "1.0e-10");
    assert!(noted.contains("protocols[0]: 1 quasistatic job(s) with increments down to 5.8e-11"), "{noted}");
    assert!(noted.contains("relative_tolerance: 0.01") && noted.contains("above 1: the curve there is the affine one"), "{noted}");
    assert_eq!(notes(&text(""), "1.0e-6"), "", "increments of 1e-6 load contacts far above the tolerance");
    assert_eq!(notes(&text(", relative_tolerance: 0.01"), "1.0e-10"), "");
    let err = parse("q.yaml", &text(", relative_tolerance: 2.0").replace("FIRST", "1.0e-10")).unwrap_err().to_string();
    assert!(err.contains("protocols[0].relative_tolerance") && err.contains("between 0 and 1"), "{err}");
}
