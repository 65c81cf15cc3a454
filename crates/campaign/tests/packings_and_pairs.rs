//! A protocol block attached to chosen packings (`packings:`) and settings zipped instead of multiplied
//! (`pair:`): which jobs they give, that they rename none, the cost per block, and the errors at the key.

use rodpack_campaign::jobs::{expand, expansion, Job, JobKind};
use rodpack_campaign::load::parse;
use std::collections::{BTreeMap, BTreeSet};

/// Two named grids, two seeds each: alpha 1 at phi 0.74 and 0.76, alpha 0.5 at phi 0.7 (six packings).
const GRIDS: &str = "name: attach
packing:
  - { name: long, n: 150, alpha: 1.0, phi: [0.74, 0.76], seed: [1, 2] }
  - { name: short, n: 150, alpha: 0.5, phi: 0.7, seed: [1, 2] }
law: { mu: [0.1, 1.0] }
protocols:
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.003 }
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.004SELECT }
";

fn with(select: &str) -> String {
    GRIDS.replace("SELECT", select)
}

fn ids(jobs: &[Job]) -> Vec<String> {
    jobs.iter().map(|j| j.id.clone()).collect()
}

/// The second block's ramps (final strain 0.004) per packing, by the packing's `(alpha, phi, seed)`.
fn second_block_by_packing(text: &str) -> BTreeMap<(String, String, u64), usize> {
    let jobs = expand(&parse("a.yaml", text).unwrap_or_else(|e| panic!("{e}")));
    let packing = |id: &str| jobs.iter().find(|j| j.id == id).unwrap();
    let mut out = BTreeMap::new();
    for j in jobs.iter().filter(|j| j.kind() == JobKind::Ramp && j.real("final_strain") == Some(0.004)) {
        let p = packing(j.depends_on.as_deref().unwrap());
        let key = (p.real("alpha").unwrap().to_string(), p.real("phi").unwrap().to_string(), p.real("seed").unwrap() as u64);
        *out.entry(key).or_default() += 1;
    }
    out
}

fn key(alpha: &str, phi: &str, seed: u64) -> (String, String, u64) {
    (alpha.to_string(), phi.to_string(), seed)
}

#[test]
fn a_selector_runs_its_block_from_the_packings_it_chooses_only() {
    // without the key: every packing, two frictions each
    assert_eq!(second_block_by_packing(&with("")).values().sum::<usize>(), 6 * 2);
    // by grid: the packings of `short`, its two seeds
    assert_eq!(
        second_block_by_packing(&with(", packings: { grid: short }")),
        BTreeMap::from([(key("0.5", "0.7", 1), 2), (key("0.5", "0.7", 2), 2)])
    );
    // by phi and seed (across grids), and phi written another way
    for phi in ["0.76", "0.760", "[0.76, 0.7]"] {
        let chosen = second_block_by_packing(&with(&format!(", packings: {{ phi: {phi}, seed: 1 }}")));
        assert!(chosen.contains_key(&key("1", "0.76", 1)) && chosen.values().all(|&n| n == 2), "{phi}: {chosen:?}");
        assert_eq!(chosen.len(), if phi.starts_with('[') { 2 } else { 1 }, "{phi}");
    }
    // a list of selectors: the union
    assert_eq!(
        second_block_by_packing(&with(", packings: [{ grid: long, phi: 0.74, seed: 2 }, { alpha: 0.5, seed: 1 }]")),
        BTreeMap::from([(key("1", "0.74", 2), 2), (key("0.5", "0.7", 1), 2)])
    );
    // the first block, without the key, still runs from all six
    let jobs = expand(&parse("a.yaml", &with(", packings: { grid: short }")).unwrap());
    assert_eq!(jobs.iter().filter(|j| j.real("final_strain") == Some(0.003)).count(), 12);
}

/// The selector only chooses: the jobs it keeps, the packings, and every job of a block without it have
/// the ids of the file without it (and naming grids renames nothing).
#[test]
fn a_selector_and_grid_names_rename_no_job() {
    let every: Vec<String> = ids(&expand(&parse("a.yaml", &with("")).unwrap()));
    let unnamed = with("").replace("name: long, ", "").replace("name: short, ", "");
    assert_eq!(ids(&expand(&parse("a.yaml", &unnamed).unwrap())), every, "names are not part of any id");
    let chosen = ids(&expand(&parse("a.yaml", &with(", packings: { grid: long, seed: 1 }")).unwrap()));
    let mut rest = every.iter();
    assert!(chosen.iter().all(|id| rest.any(|e| e == id)), "the jobs kept are the jobs there were, in their order");
    assert_eq!(chosen.len(), 6 + 6 * 2 + 2 * 2);
}

/// Each paired job is the job of a one-off block with those values as scalars: the same id, and no other.
#[test]
fn paired_settings_give_the_ids_of_one_off_blocks() {
    let base = "name: pairs\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1 }\nprotocols:\n";
    let cases = [
        (
            "  - { kind: ramp, law: { mu: [0.1, 1.0, 10], c_t: [0.05, 0.5] }, strain_rate: [1.0e-3, 1.0e-4, 1.0e-5], final_strain: 0.003, pair: [mu, strain_rate] }\n",
            [("0.1", "strain_rate: 1.0e-3, final_strain: 0.003"), ("1.0", "strain_rate: 1.0e-4, final_strain: 0.003"), ("10", "strain_rate: 1.0e-5, final_strain: 0.003")]
                .iter()
                .flat_map(|(mu, rest)| {
                    ["0.05", "0.5"].map(|c_t| format!("  - {{ kind: ramp, law: {{ mu: {mu}, c_t: {c_t} }}, {rest} }}\n"))
                })
                .collect::<Vec<_>>(),
        ),
        (
            "  - { kind: ramp, law: { mu: [0.1, 1.0] }, strain_rate: 1.0e-3, final_strain: [0.002, 0.004], pair: [final_strain, mu] }\n",
            vec![
                "  - { kind: ramp, law: { mu: 0.1 }, strain_rate: 1.0e-3, final_strain: 0.002 }\n".into(),
                "  - { kind: ramp, law: { mu: 1.0 }, strain_rate: 1.0e-3, final_strain: 0.004 }\n".into(),
            ],
        ),
        (
            "  - { kind: oscillate, law: { mu: [0.1, 1.0] }, amplitude: [1.0e-3, 2.0e-3], strain_rate: [1.0e-3, 1.0e-4], cycles: 1, samples_per_cycle: 8, pair: [mu, strain_rate] }\n",
            ["1.0e-3", "2.0e-3"]
                .iter()
                .flat_map(|a| {
                    [("0.1", "1.0e-3"), ("1.0", "1.0e-4")].map(|(mu, rate)| {
                        format!("  - {{ kind: oscillate, law: {{ mu: {mu} }}, amplitude: {a}, strain_rate: {rate}, cycles: 1, samples_per_cycle: 8 }}\n")
                    })
                })
                .collect(),
        ),
        (
            "  - { kind: quasistatic, law: { mu: [0.1, 1.0] }, strain_step: 1.0e-4, final_strain: [2.0e-4, 3.0e-4], pair: [mu, final_strain] }\n",
            vec![
                "  - { kind: quasistatic, law: { mu: 0.1 }, strain_step: 1.0e-4, final_strain: 2.0e-4 }\n".into(),
                "  - { kind: quasistatic, law: { mu: 1.0 }, strain_step: 1.0e-4, final_strain: 3.0e-4 }\n".into(),
            ],
        ),
    ];
    for (paired, one_offs) in cases {
        let paired_ids: BTreeSet<String> = ids(&expand(&parse("p.yaml", &format!("{base}{paired}")).unwrap())).into_iter().collect();
        let one_off_ids: BTreeSet<String> =
            ids(&expand(&parse("p.yaml", &format!("{base}{}", one_offs.concat())).unwrap())).into_iter().collect();
        assert_eq!(paired_ids, one_off_ids, "{paired}");
        assert_eq!(paired_ids.len(), 1 + one_offs.len(), "{paired}: one job per pair and the packing");
    }
}

/// `plan` costs every grid and block: the jobs each gives first, their particle-steps and seconds, which
/// add up to the totals; a block attached to fewer packings costs less.
#[test]
fn the_plan_gives_the_cost_of_each_block() {
    let plan = |text: &str| rodpack_campaign::plan::plan(&expansion(&parse("a.yaml", text).unwrap()), 1e6, &Default::default());
    let every = plan(&with(""));
    let places: Vec<&str> = every.blocks.iter().map(|b| b.place.as_str()).collect();
    assert_eq!(places, ["packing[0]", "packing[1]", "protocols[0]", "protocols[1]"]);
    assert_eq!(every.blocks.iter().map(|b| b.jobs).collect::<Vec<_>>(), [4, 2, 12, 12]);
    assert_eq!(every.blocks.iter().map(|b| b.jobs).sum::<usize>(), every.jobs.len());
    assert_eq!(every.blocks.iter().map(|b| b.estimated_particle_steps).sum::<u64>(), every.total_particle_steps);
    let seconds: f64 = every.blocks.iter().map(|b| b.estimated_seconds).sum();
    assert!((seconds - every.total_seconds).abs() <= 1e-9 * every.total_seconds);
    assert_eq!(every.blocks[2].kind, Some(JobKind::Ramp));
    let attached = plan(&with(", packings: { grid: short }"));
    assert_eq!(attached.blocks[3].jobs, 4);
    assert!(attached.blocks[3].estimated_particle_steps < every.blocks[3].estimated_particle_steps);
    // a block whose jobs an earlier one gives: no jobs of its own, and no kind
    let twice = plan(&with("").replace("final_strain: 0.004", "final_strain: 0.003"));
    assert_eq!((twice.blocks[3].jobs, twice.blocks[3].kind), (0, None));
    assert!(every.table().contains("protocols[1]"), "{}", every.table());
}

/// Every error at the key, with the fix: a grid no grid is named, a value no packing has, values no one
/// packing has together, a key a selector does not take, two grids of one name, pairs that cannot zip.
#[test]
fn what_a_selector_or_a_pair_cannot_mean_is_refused_at_its_key() {
    let err = |text: &str| parse("e.yaml", text).unwrap_err().to_string();
    let line_of = |text: &str, what: &str| text.lines().position(|l| l.contains(what)).unwrap() + 1;
    let text = with(", packings: { grid: [short, tall] }");
    let e = err(&text);
    assert!(e.starts_with(&format!("e.yaml:{}:", line_of(&text, "tall"))), "{e}");
    assert!(e.contains("protocols[1].packings.grid: \"tall\" names no packing grid: the grids are named long, short"), "{e}");
    let e = err(&with(", packings: { grid: short }").replace("name: long, ", "").replace("name: short, ", ""));
    assert!(e.contains("protocols[1].packings.grid") && e.contains("give the grid `name: NAME`"), "{e}");
    let e = err(&with(", packings: { phi: 0.75 }"));
    assert!(e.contains("protocols[1].packings.phi: 0.75 chooses no packing") && e.contains("0.7, 0.74, 0.76"), "{e}");
    let e = err(&with(", packings: { grid: short, phi: 0.74 }"));
    assert!(e.contains("protocols[1].packings.phi: 0.74 chooses no packing: no packing of grid short has it (theirs are 0.7"), "{e}");
    let e = err(&with(", packings: [{ seed: 1 }, { alpha: 0.5, phi: 0.76 }]"));
    assert!(e.contains("protocols[1].packings[1]: chooses no packing") && e.contains("together"), "{e}");
    let e = err(&with(", packings: { n: 150 }"));
    assert!(e.contains("protocols[1].packings") && e.contains("unknown field `n`") && e.contains("`alpha`, `phi`"), "{e}");
    let e = err(&with(", packings: []"));
    assert!(e.contains("protocols[1].packings") && e.contains("leave `packings` out"), "{e}");
    let e = err(&with("").replace("name: short", "name: long"));
    assert!(e.contains("packing[1].name: \"long\" names packing[0] already"), "{e}");
    // pairs
    let text = with(", strain_rate: [1.0e-3, 1.0e-4, 1.0e-5], pair: [mu, strain_rate]")
        .replace("strain_rate: 1.0e-3, final_strain: 0.004", "final_strain: 0.004");
    let e = err(&text);
    assert!(e.starts_with(&format!("e.yaml:{}:", line_of(&text, "pair:"))), "{e}");
    assert!(e.contains("protocols[1].pair: mu has 2 values and strain_rate has 3"), "{e}");
    let e = err(&with(", pair: [mu, c_t]"));
    assert!(e.contains("protocols[1].pair: c_t is not a setting with values in this block (it has mu, strain_rate, final_strain)"), "{e}");
    let e = err(&with(", pair: [mu]"));
    assert!(e.contains("protocols[1].pair: names mu alone"), "{e}");
    let e = err(&with(", pair: [mu, friction]"));
    assert!(e.contains("protocols[1].pair") && e.contains("unknown variant `friction`") && e.contains("strain_rate"), "{e}");
}

/// Packings at target pressures are chosen by their target: a block at `pressure: 1.0e-4` runs from the two
/// seeds at that target only, and a target no packing has is refused at the key with the targets there are.
#[test]
fn a_selector_chooses_packings_by_their_target_pressure() {
    let text = "name: p
packing: { n: 150, alpha: 1.0, phi: 0.74, pressure: [1.0e-4, 1.0e-3], seed: [1, 2] }
law: { mu: 0.1 }
protocols:
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.003 }
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.004, packings: { pressure: PRESSURE } }
";
    let jobs = expand(&parse("p.yaml", &text.replace("PRESSURE", "1.0e-4")).unwrap_or_else(|e| panic!("{e}")));
    let target = |id: &str| jobs.iter().find(|j| j.id == id).and_then(|p| p.real("pressure_target"));
    let chosen: Vec<Option<f64>> =
        jobs.iter().filter(|j| j.real("final_strain") == Some(0.004)).map(|j| target(j.depends_on.as_deref().unwrap())).collect();
    assert_eq!(chosen, vec![Some(1e-4), Some(1e-4)]);
    assert_eq!(jobs.iter().filter(|j| j.real("final_strain") == Some(0.003)).count(), 4);
    let err = parse("p.yaml", &text.replace("PRESSURE", "3.0e-4")).unwrap_err().to_string();
    assert!(err.contains("packings.pressure") && err.contains("0.0001") && err.contains("0.001"), "{err}");
}

/// Packings jammed with friction are chosen by the friction they were jammed with: a block at each
/// packing's own `mu` (issue 25: `g` at the preparation's friction beside the paper's `mu = 10`) pairs a
/// selector with a law; the FIRE-prepared packing has no preparation friction, and a value no packing has
/// is refused with the ones there are.
#[test]
fn a_selector_chooses_packings_by_the_friction_they_were_jammed_with() {
    let text = "name: f
packing:
  - { n: 150, alpha: 1.0, phi: 0.74, seed: 1 }
  - { n: 150, alpha: 1.0, phi: 0.74, seed: 1, law: { mu: [0.0, 0.1, 1.0] } }
protocols:
  - { kind: quasistatic, law: { mu: 10 }, strain_step: 1.0e-4, final_strain: 1.0e-3 }
  - { kind: quasistatic, law: { mu: 0.1 }, strain_step: 1.0e-3, final_strain: 1.0e-2, packings: { preparation_mu: MU } }
";
    let jobs = expand(&parse("f.yaml", &text.replace("MU", "0.1")).unwrap_or_else(|e| panic!("{e}")));
    let jammed_with = |id: &str| jobs.iter().find(|j| j.id == id).and_then(|p| p.real("preparation_mu"));
    let own: Vec<Option<f64>> =
        jobs.iter().filter(|j| j.real("mu") == Some(0.1)).map(|j| jammed_with(j.depends_on.as_deref().unwrap())).collect();
    assert_eq!(own, vec![Some(0.1)], "one packing jammed at mu 0.1");
    assert_eq!(jobs.iter().filter(|j| j.real("mu") == Some(10.0)).count(), 4, "every packing, the FIRE one included");
    let zero = expand(&parse("f.yaml", &text.replace("MU", "0.0")).unwrap());
    assert_eq!(zero.iter().filter(|j| j.real("mu") == Some(0.1)).count(), 1, "mu 0 is the MD compression's, not FIRE's");
    let err = parse("f.yaml", &text.replace("MU", "0.01")).unwrap_err().to_string();
    assert!(err.contains("packings.preparation_mu") && err.contains("0, 0.1, 1"), "{err}");
}

/// A quasistatic run's increment is checked against its own final strain and first increment: paired, a
/// step larger than another run's final strain is fine; a run whose own step exceeds its final strain is not.
#[test]
fn paired_quasistatic_steps_are_checked_against_their_own_final_strains() {
    let text = "name: q
packing: { n: 150, alpha: 1.0, phi: 0.74, seed: 1 }
protocols:
  - kind: quasistatic
    law: { mu: [1.0e-3, 0.1] }
    first_strain: 1.0e-8
    strain_steps_per_decade: 5
    strain_step: [STEPS]
    final_strain: [1.5e-3, 0.15]
    pair: [mu, strain_step, final_strain]
";
    let jobs = expand(&parse("q.yaml", &text.replace("STEPS", "3.75e-5, 3.75e-3")).unwrap_or_else(|e| panic!("{e}")));
    assert_eq!(jobs.iter().filter(|j| j.kind() == JobKind::Quasistatic).count(), 2);
    let err = parse("q.yaml", &text.replace("STEPS", "3.75e-3, 3.75e-5")).unwrap_err().to_string();
    assert!(err.contains("protocols[0].strain_step") && err.contains("0.00375") && err.contains("0.0015"), "{err}");
}
