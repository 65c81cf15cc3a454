//! The report on a small synthetic study: four time steps, each half the one before, on one packing. The
//! finest is the reference; the error of the stress curve falls as the step falls, at the order of the
//! integrator (velocity Verlet: 2 for the conservative forces; 1 once the dashpots act, since they see the
//! half-step velocity, docs/accuracy.md); and the Pareto front marks exactly the members no other beats.
//! All on the CPU backend.

use rodpack_campaign::load::load;
use rodpack_campaign::report::Report;
use rodpack_campaign::run::run;
use rodpack_campaign::store::{Column, Store};
use rodpack_testkit::{campaign_file, on_cpu};

const STEPS: [f64; 4] = [0.02, 0.01, 0.005, 0.0025];

/// A ramp at four time steps (samples at whole multiples of every step's strain increment, so every member
/// samples the same strains), with the dashpots `c_n`, `c_t`; the report and the store.
fn study(tag: &str, c_n: f64, c_t: f64) -> (Report, Store) {
    let file = campaign_file(
        &format!("report-{tag}"),
        &format!(
            "name: study
store: store
packing: {{ n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }}
law: {{ mu: inf, c_n: {c_n}, c_t: {c_t} }}
protocols:
  - {{ kind: ramp, strain_rate: 1.0e-3, final_strain: 0.004, time_step: {STEPS:?},
      sampling: {{ smallest_strain: 1.0e-4, per_decade: 1, linear: 40 }} }}
"
        ),
    );
    let campaign = load(&file).unwrap();
    let summary = run(&campaign, &on_cpu(), &|_, _| {}).unwrap();
    assert_eq!(summary.failed.len(), 0);
    let jobs = rodpack_campaign::jobs::expand(&campaign.spec);
    let store = Store::open(&campaign.store()).unwrap();
    (Report::of_store(&jobs, &store), store)
}

/// `p` with `e1 / e2 = (h1^p - h^p) / (h2^p - h^p)`: the order of an error `C (h^p - h_ref^p)` measured
/// against a reference at step `h`.
fn observed_order(e1: f64, e2: f64, h1: f64, h2: f64, h: f64) -> f64 {
    let ratio = |p: f64| (h1.powf(p) - h.powf(p)) / (h2.powf(p) - h.powf(p));
    let (mut lo, mut hi) = (0.05, 6.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if ratio(mid) < e1 / e2 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The ramp group's members in the order of `STEPS`, with their stress-curve errors.
fn curve_errors(report: &Report) -> Vec<f64> {
    let group = report.groups.iter().find(|g| g.key["kind"] == "ramp").expect("a ramp group");
    assert_eq!(group.members.len(), STEPS.len());
    assert!(group.reference_is_finest);
    let mut rows: Vec<_> = group.members.iter().map(|&i| &report.rows[i]).collect();
    rows.sort_by(|a, b| b.data.cost["time_step"].total_cmp(&a.data.cost["time_step"]));
    assert_eq!(rows.iter().map(|r| r.data.cost["time_step"]).collect::<Vec<_>>(), STEPS);
    assert_eq!(report.rows[group.reference].id, rows[3].id, "the finest step is the reference");
    rows.iter().map(|r| r.errors["stress_curve"]).collect()
}

fn check_order(e: &[f64], expected: f64) {
    assert_eq!(e[3], 0.0);
    assert!(e[0] > e[1] && e[1] > e[2] && e[2] > 0.0, "errors must fall with the step: {e:?}");
    for k in 0..2 {
        let p = observed_order(e[k], e[k + 1], STEPS[k], STEPS[k + 1], STEPS[3]);
        println!("steps {} -> {}: errors {:.3e} -> {:.3e}, order {p:.2}", STEPS[k], STEPS[k + 1], e[k], e[k + 1]);
        assert!((p - expected).abs() < 0.4, "order {p:.2} between steps {} and {}, expected {expected}: {e:?}", STEPS[k], STEPS[k + 1]);
    }
}

fn check_pareto(report: &Report) {
    for g in &report.groups {
        let others: Vec<usize> = g.members.iter().copied().filter(|&i| i != g.reference).collect();
        for (name, _) in rodpack_campaign::report::ERRORS {
            for &i in &others {
                let (c, e) = (report.rows[i].total_wall_seconds, report.rows[i].errors[*name]);
                let beaten = others.iter().any(|&j| {
                    let (cj, ej) = (report.rows[j].total_wall_seconds, report.rows[j].errors[*name]);
                    cj <= c && ej <= e && (cj < c || ej < e)
                });
                let expected = c.is_finite() && e.is_finite() && !beaten;
                assert_eq!(report.rows[i].pareto[*name], expected, "{name} of {}", report.rows[i].id);
            }
            assert!(!report.rows[g.reference].pareto[*name]);
        }
    }
}

/// The settings keep their types from the job to the CSV and `report.h5`: the time steps as numbers, the
/// precision as text (it once went through a string and came out as `NaN`, and as `"f64"` in quotes).
fn check_typed_columns(report: &Report, store: &Store) {
    let columns = report.columns();
    let column = |name: &str| &columns.iter().find(|c| c.0 == name).unwrap_or_else(|| panic!("no column {name}")).1;
    let ramps: Vec<usize> = (0..report.rows.len()).filter(|&i| report.rows[i].kind.to_string() == "ramp").collect();
    let Column::Numbers(steps) = column("setting_time_step") else { panic!("setting_time_step is not numbers") };
    let mut ramp_steps: Vec<f64> = ramps.iter().map(|&i| steps[i]).collect();
    ramp_steps.sort_by(|a, b| b.total_cmp(a));
    assert_eq!(ramp_steps, STEPS);
    assert_eq!(column("setting_precision"), &Column::Text(vec!["f64".to_string(); report.rows.len()]));
    assert!(matches!(column("group"), Column::Counts(_)));
    // the CSV: the precision bare, the group a whole number
    let csv = report.csv();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let at = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for line in csv.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells[at("setting_precision")], "f64", "{line}");
        assert!(cells[at("group")].parse::<u64>().is_ok(), "{line}");
    }
    // report.h5, as h5py would read it
    report.write_h5(store).unwrap();
    let f = hdf5::File::open(store.root.join("report.h5")).unwrap();
    let precision: Vec<hdf5::types::VarLenUnicode> = f.dataset("setting_precision").unwrap().read_raw().unwrap();
    assert!(precision.iter().all(|p| p.as_str() == "f64"), "{precision:?}");
    let stored: Vec<f64> = f.dataset("setting_time_step").unwrap().read_raw().unwrap();
    assert_eq!(stored.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), steps.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
}

#[test]
fn undamped_study_errors_fall_at_second_order_and_the_front_is_right() {
    let (report, store) = study("undamped", 0.0, 0.0);
    check_order(&curve_errors(&report), 2.0);
    check_pareto(&report);
    let csv = report.csv();
    assert_eq!(csv.lines().count(), 1 + report.rows.len());
    assert!(csv.lines().next().unwrap().contains("error_stress_curve"));
    check_typed_columns(&report, &store);
}

#[test]
fn damped_study_errors_fall_at_first_order() {
    let (report, _) = study("damped", 0.5, 0.05);
    check_order(&curve_errors(&report), 1.0);
    check_pareto(&report);
}

/// A packing compressed far past contact (overlaps over a tenth of the diameter) is a done job with a
/// warning: in the runner's log, in the job's log file and in `indicators@warnings` of its file.
#[test]
fn a_job_past_a_bound_is_done_with_a_warning_in_its_log_and_its_file() {
    let file = campaign_file(
        "report-warn",
        "name: dense
store: store
packing: { n: 150, alpha: 1.0, phi: 0.85, seed: 1, fire_tolerance: 1.0e-6 }
law: { mu: 0.5 }
protocols:
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.001, sampling: { smallest_strain: 1.0e-4, per_decade: 2, linear: 3 } }
",
    );
    let campaign = load(&file).unwrap();
    let lines = std::sync::Mutex::new(Vec::new());
    let summary = run(&campaign, &on_cpu(), &|_, l| lines.lock().unwrap().push(l.to_string())).unwrap();
    assert_eq!((summary.done.len(), summary.failed.len()), (2, 0));
    let lines = lines.into_inner().unwrap();
    let warned: Vec<&String> = lines.iter().filter(|l| l.starts_with("ramp ") && l.contains("warning: largest overlap")).collect();
    assert_eq!(warned.len(), 1, "{lines:?}");
    let id = warned[0].split_whitespace().nth(1).unwrap().trim_end_matches(':').to_string();
    let store = campaign.store();
    assert!(std::fs::read_to_string(store.join("logs").join(format!("{id}.log"))).unwrap().contains("warning: largest overlap"));
    let f = hdf5::File::open(store.join("jobs").join(format!("{id}.h5"))).unwrap();
    let w: hdf5::types::VarLenUnicode = f.group("indicators").unwrap().attr("warnings").unwrap().read_scalar().unwrap();
    assert!(w.as_str().contains("largest overlap"), "{}", w.as_str());
    let report = Report::of_store(&rodpack_campaign::jobs::expand(&campaign.spec), &Store::open(&store).unwrap());
    assert!(report.table().contains("warning: largest overlap"));
}

/// A quasistatic run's increment is a numerical setting: frictional quasistatic runs that differ only in
/// `strain_step` are one group, the smallest increment is the reference, and the stress curve's error falls
/// with the increment (docs/accuracy.md, "Frictional quasistatic at alpha 10": about linearly).
#[test]
fn quasistatic_increments_form_a_front_with_the_finest_as_reference() {
    let steps = [2e-4, 1e-4, 5e-5];
    let file = campaign_file(
        "report-qs-increments",
        &format!(
            "name: qs
store: store
packing: {{ n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-9 }}
protocols:
  - {{ kind: quasistatic, strain_step: {steps:?}, final_strain: 2.0e-3, law: {{ mu: 1.0e-3 }} }}
"
        ),
    );
    let campaign = load(&file).unwrap();
    assert_eq!(run(&campaign, &on_cpu(), &|_, _| {}).unwrap().failed.len(), 0);
    let jobs = rodpack_campaign::jobs::expand(&campaign.spec);
    let report = Report::of_store(&jobs, &Store::open(&campaign.store()).unwrap());
    let group = report.groups.iter().find(|g| g.key["kind"] == "quasistatic").expect("one quasistatic group");
    assert_eq!(group.members.len(), 3, "{:?}", group.key);
    assert!(group.reference_is_finest && !group.key.contains_key("strain_step"), "{:?}", group.key);
    let step = |r: &rodpack_campaign::report::Row| r.settings["strain_step"].number().unwrap();
    let mut rows: Vec<_> = group.members.iter().map(|&i| &report.rows[i]).collect();
    rows.sort_by(|a, b| step(b).total_cmp(&step(a)));
    assert_eq!(rows.iter().map(|r| step(r)).collect::<Vec<_>>(), steps);
    assert_eq!(report.rows[group.reference].id, rows[2].id, "the smallest increment is the reference");
    let e: Vec<f64> = rows.iter().map(|r| r.errors["stress_curve"]).collect();
    println!("stress-curve errors against the increment 5e-5: {e:?}");
    assert!(e[0] > e[1] && e[1] > 0.0 && e[2] == 0.0, "the error falls with the increment: {e:?}");
}
