//! Accuracy against cost: what every finished job cost beside how far its numbers can be trusted, and, for
//! jobs that differ only in their numerical settings, the error of each against the most accurate one.
//!
//! * **Groups.** Two jobs are in one group when they have the same kind and the same parameters once the
//!   numerical settings ([`NUMERICAL_SETTINGS`]: time step, strain rate, a quasistatic run's increment,
//!   FIRE tolerance, precision) are
//!   left out (the backend is not a parameter: backends agree to their stated tolerances); a shear job's packing counts through the packing's own parameters, so ramps on
//!   packings relaxed to different FIRE tolerances are in one group.
//! * **Reference.** In each group, the member with the smallest strain rate (it changes the physics most:
//!   docs/accuracy.md), then the smallest quasistatic increment (`strain_step`: docs/accuracy.md,
//!   "Frictional quasistatic at alpha 10"), then the smallest time step (the one it ran with), then the tightest FIRE tolerance
//!   (then f64 before any other precision, should one return). When no member is
//!   finest in every setting, [`Group::reference_is_finest`] says so (design the study so that one is).
//! * **Errors** of each member against the reference: relative differences of the modulus, the crossover
//!   strain, the final contact number (ramps), the storage and loss moduli (oscillations); and the stress
//!   curve: `sqrt(int (sigma - sigma_ref)^2 dgamma / int sigma_ref^2 dgamma)` over the strains both cover,
//!   on the reference's samples (trapezoid weights) with the member's curve interpolated linearly.
//! * **Cost** of a member: its own wall seconds plus those of its packing (a coarser FIRE tolerance is
//!   cheaper in the packing job, not in the ramp). The Pareto front of each error against this cost
//!   ([`pareto_front`]) is taken over the members other than the reference (whose error is zero by definition).
//!
//! Output: [`Report::table`] for the terminal, and from one typed table ([`Report::columns`]) both
//! [`Report::csv`] and `report.h5` in the store (linked from `campaign.h5` as `report`; layout in
//! `schemas/results.md`); and a PNG drawn by `scripts/plot_report.py`.

use crate::jobs::{Job, JobKind, Value};
use crate::store::indicators::TIME_STEP_OVER_NETWORK_LIMIT;
use crate::store::{Column, JobData, Status, Store};
use std::collections::BTreeMap;

/// The parameters that change how a job is computed, not what is computed (a quasistatic run's increments,
/// `strain_step`, are its counterpart of a ramp's rate and step).
pub const NUMERICAL_SETTINGS: &[&str] = &[
    "time_step",
    "time_step_over_default",
    "time_step_over_limit",
    "time_step_per_period",
    "strain_rate",
    "strain_step",
    "fire_tolerance",
    "precision",
];

/// The error columns, in order: (name, the result it compares; `None` for the stress curve).
pub const ERRORS: &[(&str, Option<&str>)] = &[
    ("modulus", Some("modulus")),
    ("crossover_strain", Some("crossover_strain")),
    ("stress_curve", None),
    ("final_contact_number", Some("final_contact_number")),
    ("storage_modulus", Some("storage_modulus")),
    ("loss_modulus", Some("loss_modulus")),
];

/// The indicator columns (a store written before `time_step_over_network_limit` had its name is read with
/// it under this name: `store::indicators::RENAMED`).
pub const INDICATORS: &[&str] =
    &["energy_balance_relative", "max_overlap_ratio", TIME_STEP_OVER_NETWORK_LIMIT, "fire_residual", "momentum_per_particle"];

/// Which points are on the Pareto front of (cost, error), both to be small: those that no other point
/// matches or beats in both and beats in one. Points with a non-finite coordinate are never on it and beat none.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    points.iter().map(|p| ok(p) && !points.iter().any(|q| ok(q) && q.0 <= p.0 && q.1 <= p.1 && (q.0 < p.0 || q.1 < p.1))).collect()
}

/// `sqrt(int (y - y_ref)^2 dx / int y_ref^2 dx)` over the common range of `x` (both increasing), on the
/// reference's points with `y` interpolated linearly; `NaN` when fewer than two reference points fall in it.
pub fn relative_l2(x_ref: &[f64], y_ref: &[f64], x: &[f64], y: &[f64]) -> f64 {
    if x.len() < 2 || x_ref.len() < 2 {
        return f64::NAN;
    }
    let (lo, hi) = (x_ref[0].max(x[0]), x_ref[x_ref.len() - 1].min(x[x.len() - 1]));
    let pts: Vec<(f64, f64, f64)> = x_ref
        .iter()
        .zip(y_ref)
        .filter(|(xr, _)| **xr >= lo && **xr <= hi)
        .map(|(&xr, &yr)| {
            let k = x.partition_point(|&v| v < xr).clamp(1, x.len() - 1);
            let t = if x[k] > x[k - 1] { (xr - x[k - 1]) / (x[k] - x[k - 1]) } else { 0.0 };
            (xr, yr, y[k - 1] + t * (y[k] - y[k - 1]))
        })
        .collect();
    if pts.len() < 2 {
        return f64::NAN;
    }
    let (mut num, mut den) = (0.0, 0.0);
    for w in pts.windows(2) {
        let dx = w[1].0 - w[0].0;
        num += 0.5 * dx * ((w[0].2 - w[0].1).powi(2) + (w[1].2 - w[1].1).powi(2));
        den += 0.5 * dx * (w[0].1.powi(2) + w[1].1.powi(2));
    }
    (num / den).sqrt()
}

/// One row of the report.
#[derive(Clone, Debug)]
pub struct Row {
    pub id: String,
    pub kind: JobKind,
    pub group: usize,
    /// The numerical settings of the job and of its packing (`fire_tolerance`).
    pub settings: BTreeMap<String, Value>,
    /// The physical parameters that are numbers, of the job and its packing (`alpha`, `phi`, `mu`, `c_t`, ...).
    pub physics: BTreeMap<String, f64>,
    pub data: JobData,
    /// Own wall seconds plus the packing's.
    pub total_wall_seconds: f64,
    /// By [`ERRORS`] name; `NaN` where not applicable.
    pub errors: BTreeMap<String, f64>,
    pub pareto: BTreeMap<String, bool>,
}

#[derive(Clone, Debug)]
pub struct Group {
    /// The parameters the members share (the packing's as `packing.<name>`).
    pub key: BTreeMap<String, String>,
    pub members: Vec<usize>,
    pub reference: usize,
    /// Whether the reference is the finest member in every numerical setting that varies in the group.
    pub reference_is_finest: bool,
}

#[derive(Clone, Debug, Default)]
pub struct Report {
    pub rows: Vec<Row>,
    pub groups: Vec<Group>,
    /// Jobs that failed, with their diagnosis.
    pub failed: Vec<(String, JobKind, String)>,
    /// Jobs whose file cannot be read (or is another job's), with why and what to do.
    pub unreadable: Vec<(String, JobKind, String)>,
}

fn settings_of(job: &Job, packing: Option<&Job>) -> BTreeMap<String, Value> {
    let mut out = BTreeMap::new();
    for j in std::iter::once(job).chain(packing) {
        for (k, v) in &j.parameters() {
            if NUMERICAL_SETTINGS.contains(&k.as_str()) {
                out.entry(k.clone()).or_insert_with(|| v.clone());
            }
        }
    }
    out
}

fn group_key(job: &Job, packing: Option<&Job>) -> BTreeMap<String, String> {
    let mut key = BTreeMap::from([("kind".to_string(), job.kind().to_string())]);
    let physical = |j: &Job, prefix: &str, key: &mut BTreeMap<String, String>| {
        for (k, v) in &j.parameters() {
            if !NUMERICAL_SETTINGS.contains(&k.as_str()) && k != "packing" {
                key.insert(format!("{prefix}{k}"), v.to_string());
            }
        }
    };
    physical(job, "", &mut key);
    if let Some(p) = packing {
        physical(p, "packing.", &mut key);
    }
    key
}

/// The number parameters of a job and its packing that are not numerical settings (the job's own first).
fn physics_of(job: &Job, packing: Option<&Job>) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    for j in [Some(job), packing].into_iter().flatten() {
        for (k, v) in &j.parameters() {
            if let (false, Some(x)) = (NUMERICAL_SETTINGS.contains(&k.as_str()), v.number()) {
                out.entry(k.clone()).or_insert(x);
            }
        }
    }
    out
}

/// How fine a member's settings are, smaller first: strain rate, a quasistatic run's increment, time step,
/// FIRE tolerance, precision.
fn fineness(row: &Row, jobs: &BTreeMap<&str, (&Job, Option<&Job>)>) -> [f64; 5] {
    let (job, packing) = jobs[row.id.as_str()];
    let real = |k: &str| job.real(k).or_else(|| packing.and_then(|p| p.real(k))).unwrap_or(0.0);
    let dt = row.data.cost.get("time_step").copied().filter(|v| v.is_finite()).unwrap_or(0.0);
    let precision = if row.settings.get("precision").is_some_and(|p| p.plain() != "f64") { 1.0 } else { 0.0 };
    [real("strain_rate"), real("strain_step"), dt, real("fire_tolerance"), precision]
}

impl Report {
    /// The report of these jobs (in plan order) from what the store holds.
    pub fn build(jobs: &[Job], read: impl Fn(&str) -> Option<(Status, String, JobData)>) -> Report {
        let by_id: BTreeMap<&str, &Job> = jobs.iter().map(|j| (j.id.as_str(), j)).collect();
        let with_packing: BTreeMap<&str, (&Job, Option<&Job>)> =
            jobs.iter().map(|j| (j.id.as_str(), (j, j.depends_on.as_deref().and_then(|p| by_id.get(p).copied())))).collect();
        let mut report = Report::default();
        let mut packing_wall = BTreeMap::new();
        let mut keys: Vec<BTreeMap<String, String>> = Vec::new();
        for job in jobs {
            let Some((status, diagnosis, data)) = read(&job.id) else { continue };
            match status {
                Status::Failed => report.failed.push((job.id.clone(), job.kind(), diagnosis)),
                Status::Done => {
                    let packing = with_packing[job.id.as_str()].1;
                    let own = data.cost.get("wall_seconds").copied().unwrap_or(f64::NAN);
                    if job.kind() == JobKind::Packing {
                        packing_wall.insert(job.id.clone(), own);
                    }
                    let key = group_key(job, packing);
                    let group = keys.iter().position(|k| *k == key).unwrap_or_else(|| {
                        keys.push(key);
                        keys.len() - 1
                    });
                    let extra = job.depends_on.as_ref().and_then(|p| packing_wall.get(p)).copied().unwrap_or(0.0);
                    report.rows.push(Row {
                        id: job.id.clone(),
                        kind: job.kind(),
                        group,
                        settings: settings_of(job, packing),
                        physics: physics_of(job, packing),
                        data,
                        total_wall_seconds: own + extra,
                        errors: BTreeMap::new(),
                        pareto: BTreeMap::new(),
                    });
                }
                _ => {}
            }
        }
        for (g, key) in keys.into_iter().enumerate() {
            let members: Vec<usize> = (0..report.rows.len()).filter(|&i| report.rows[i].group == g).collect();
            let fine: Vec<[f64; 5]> = members.iter().map(|&i| fineness(&report.rows[i], &with_packing)).collect();
            let best = (0..members.len())
                .min_by(|&a, &b| {
                    fine[a].iter().zip(&fine[b]).map(|(x, y)| x.total_cmp(y)).find(|o| o.is_ne()).unwrap_or(std::cmp::Ordering::Equal)
                })
                .expect("a group has a member");
            let finest = (0..5).all(|k| fine.iter().all(|f| fine[best][k] <= f[k]));
            let reference = members[best];
            let r = report.rows[reference].data.clone();
            for &i in &members {
                let d = &report.rows[i].data;
                let mut errors = BTreeMap::new();
                for (name, result) in ERRORS {
                    let e = match result {
                        Some(k) => match (d.results.get(*k), r.results.get(*k)) {
                            (Some(x), Some(x_ref)) => ((x - x_ref) / x_ref).abs(),
                            _ => f64::NAN,
                        },
                        None => relative_l2(&r.strain, &r.shear_stress, &d.strain, &d.shear_stress),
                    };
                    errors.insert(name.to_string(), if i == reference && e.is_finite() { 0.0 } else { e });
                }
                report.rows[i].errors = errors;
            }
            let others: Vec<usize> = members.iter().copied().filter(|&i| i != reference).collect();
            for (name, _) in ERRORS {
                let pts: Vec<(f64, f64)> =
                    others.iter().map(|&i| (report.rows[i].total_wall_seconds, report.rows[i].errors[*name])).collect();
                for (&i, on) in others.iter().zip(pareto_front(&pts)) {
                    report.rows[i].pareto.insert(name.to_string(), on);
                }
                report.rows[reference].pareto.insert(name.to_string(), false);
            }
            report.groups.push(Group { key, members, reference, reference_is_finest: finest });
        }
        report
    }

    /// The report of a campaign's store.
    pub fn of_store(jobs: &[Job], store: &Store) -> Report {
        let mut report = Report::build(jobs, |id| store.read_job_data(id));
        let why = |j: &Job| store.read_status(&j.id).err().map(|e| (j.id.clone(), j.kind(), e.to_string()));
        report.unreadable = jobs.iter().filter_map(why).collect();
        report
    }

    /// Numerical settings that take more than one value in the group.
    fn varying(&self, g: &Group) -> Vec<String> {
        let mut keys: Vec<String> = g.members.iter().flat_map(|&i| self.rows[i].settings.keys().cloned()).collect();
        keys.sort();
        keys.dedup();
        keys.into_iter()
            .filter(|k| {
                let mut v: Vec<Option<&Value>> = g.members.iter().map(|&i| self.rows[i].settings.get(k)).collect();
                v.dedup();
                v.len() > 1
            })
            .collect()
    }

    /// The table a person reads: per group, the shared parameters, then one line per member
    /// (`*` marks the Pareto front of that error against the cost, `ref` the reference).
    pub fn table(&self) -> String {
        let mut out = String::new();
        let errors: Vec<&str> = ERRORS.iter().map(|e| e.0).collect();
        for (g, group) in self.groups.iter().enumerate() {
            let shared: Vec<String> = group.key.iter().map(|(k, v)| format!("{k}={v}")).collect();
            out.push_str(&format!("group {g}: {}\n", shared.join(" ")));
            if !group.reference_is_finest {
                out.push_str("  note: no member is finest in every setting; the reference is the one with the smallest strain rate, then time step, then FIRE tolerance\n");
            }
            let varying = self.varying(group);
            let used: Vec<&str> =
                errors.iter().copied().filter(|e| group.members.iter().any(|&i| self.rows[i].errors[*e].is_finite())).collect();
            out.push_str(&format!("  {:<16}", "id"));
            for k in &varying {
                out.push_str(&format!(" {:>13}", abbreviate(k)));
            }
            out.push_str(&format!(" {:>9} {:>10} {:>7} {:>9} {:>9} {:>7}", "wall_s", "psteps/s", "backend", "E_bal", "overlap", "dt/lim"));
            for e in &used {
                out.push_str(&format!(" {:>11}", format!("err_{}", abbreviate(e))));
            }
            out.push('\n');
            for &i in &group.members {
                let r = &self.rows[i];
                out.push_str(&format!("  {:<16}", r.id));
                for k in &varying {
                    out.push_str(&format!(" {:>13}", r.settings.get(k).map(Value::plain).as_deref().unwrap_or("-")));
                }
                let c = |k: &str| r.data.cost.get(k).copied().unwrap_or(f64::NAN);
                let ind = |k: &str| r.data.indicators.get(k).copied().unwrap_or(f64::NAN);
                out.push_str(&format!(
                    " {:>9.3} {:>10.3e} {:>7} {:>9.2e} {:>9.2e} {:>7.3}",
                    r.total_wall_seconds,
                    c("particle_steps_per_second"),
                    format!("{}/{}", r.data.cost_text.get("backend").map(String::as_str).unwrap_or("?"), short_precision(r)),
                    ind("energy_balance_relative"),
                    ind("max_overlap_ratio"),
                    ind(TIME_STEP_OVER_NETWORK_LIMIT),
                ));
                for e in &used {
                    let mark = if i == group.reference {
                        " ref"
                    } else if r.pareto.get(*e).copied().unwrap_or(false) {
                        "*"
                    } else {
                        ""
                    };
                    out.push_str(&format!(" {:>11}", format!("{:.2e}{mark}", r.errors[*e])));
                }
                if !r.data.warnings.is_empty() {
                    out.push_str(&format!("  warning: {}", r.data.warnings.replace('\n', "; ")));
                }
                out.push('\n');
            }
            out.push('\n');
        }
        for (id, kind, why) in &self.failed {
            out.push_str(&format!("failed {kind} {id}: {why}\n"));
        }
        for (id, kind, why) in &self.unreadable {
            out.push_str(&format!("unreadable {kind} {id}: {why}\n"));
        }
        out.push_str(
            "wall_s: the job's wall seconds plus its packing's; * Pareto front of that error against wall_s; ref: the reference\n",
        );
        out
    }

    /// The table of the CSV and of `report.h5`: one typed column per name, one entry per finished job.
    pub fn columns(&self) -> Vec<(String, Column)> {
        let rows = &self.rows;
        let numbers = |f: &dyn Fn(&Row) -> Option<f64>| Column::Numbers(rows.iter().map(|r| f(r).unwrap_or(f64::NAN)).collect());
        let text = |f: &dyn Fn(&Row) -> String| Column::Text(rows.iter().map(f).collect());
        let flags = |f: &dyn Fn(usize, &Row) -> bool| Column::Flags(rows.iter().enumerate().map(|(i, r)| f(i, r)).collect());
        let mut out: Vec<(String, Column)> = vec![
            ("group".into(), Column::Counts(rows.iter().map(|r| r.group as u64).collect())),
            ("id".into(), text(&|r| r.id.clone())),
            ("kind".into(), text(&|r| r.kind.to_string())),
            ("reference".into(), text(&|r| rows[self.groups[r.group].reference].id.clone())),
            ("is_reference".into(), flags(&|i, r| self.groups[r.group].reference == i)),
        ];
        let mut physics: Vec<&String> = rows.iter().flat_map(|r| r.physics.keys()).collect();
        physics.sort();
        physics.dedup();
        for k in physics {
            out.push((k.clone(), numbers(&|r| r.physics.get(k).copied())));
        }
        let mut settings: Vec<&String> = rows.iter().flat_map(|r| r.settings.keys()).collect();
        settings.sort();
        settings.dedup();
        for s in settings {
            let values: Vec<Option<&Value>> = rows.iter().map(|r| r.settings.get(s)).collect();
            let column = if values.iter().flatten().all(|v| v.number().is_some()) {
                Column::Numbers(values.iter().map(|v| v.and_then(Value::number).unwrap_or(f64::NAN)).collect())
            } else {
                Column::Text(values.iter().map(|v| v.map(Value::plain).unwrap_or_default()).collect())
            };
            out.push((format!("setting_{s}"), column));
        }
        let cost = |k: &'static str| move |r: &Row| r.data.cost.get(k).copied();
        let cost_text = |k: &'static str| move |r: &Row| r.data.cost_text.get(k).cloned().unwrap_or_default();
        out.push(("time_step".into(), numbers(&cost("time_step"))));
        out.push(("wall_seconds".into(), numbers(&cost("wall_seconds"))));
        out.push(("total_wall_seconds".into(), numbers(&|r| Some(r.total_wall_seconds))));
        out.push(("particle_steps_per_second".into(), numbers(&cost("particle_steps_per_second"))));
        out.push(("backend".into(), text(&cost_text("backend"))));
        out.push(("precision".into(), text(&cost_text("precision"))));
        out.extend(INDICATORS.iter().map(|k| (k.to_string(), numbers(&|r| r.data.indicators.get(*k).copied()))));
        out.extend(ERRORS.iter().map(|(e, _)| (format!("error_{e}"), numbers(&|r| r.errors.get(*e).copied()))));
        out.extend(ERRORS.iter().map(|(e, _)| (format!("pareto_{e}"), flags(&|_, r| r.pareto.get(*e).copied().unwrap_or(false)))));
        out.push(("warnings".into(), text(&|r| r.data.warnings.replace('\n', "; "))));
        out
    }

    /// One line per finished job, with a header (values with a comma or quote are quoted).
    pub fn csv(&self) -> String {
        let columns = self.columns();
        let quote = |s: &str| if s.contains([',', '"', '\n']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() };
        let line = |cells: Vec<String>| cells.iter().map(|s| quote(s)).collect::<Vec<_>>().join(",") + "\n";
        let mut out = line(columns.iter().map(|c| c.0.clone()).collect());
        for i in 0..self.rows.len() {
            out.push_str(&line(columns.iter().map(|(_, c)| csv_cell(c, i)).collect()));
        }
        out
    }

    /// `report.h5` in the store: [`Report::columns`] as they are.
    pub fn write_h5(&self, store: &Store) -> crate::store::Result<()> {
        store.write_report(&self.columns())
    }
}

/// Entry `i` of a column as the CSV writes it (numbers in exponent form, exact).
fn csv_cell(column: &Column, i: usize) -> String {
    match column {
        Column::Numbers(v) => format!("{:e}", v[i]),
        Column::Text(v) => v[i].clone(),
        Column::Flags(v) => v[i].to_string(),
        Column::Counts(v) => v[i].to_string(),
    }
}

fn short_precision(r: &Row) -> String {
    r.data.cost_text.get("precision").cloned().unwrap_or_else(|| "?".into())
}

fn abbreviate(k: &str) -> String {
    match k {
        "time_step_over_default" => "dt/default".into(),
        "time_step_over_limit" => "dt/limit".into(),
        "time_step_per_period" => "steps/T".into(),
        "crossover_strain" => "crossover".into(),
        "final_contact_number" => "z".into(),
        "stress_curve" => "curve".into(),
        "storage_modulus" => "G'".into(),
        "loss_modulus" => "G''".into(),
        "fire_tolerance" => "fire_tol".into(),
        other => other.to_string(),
    }
}

/// Draw `png` from `csv` with `scripts/plot_report.py` (built into the binary) and `python3` with matplotlib.
/// `Err` says why there is no plot; the table and the CSV do not depend on it.
pub fn plot(csv: &std::path::Path, png: &std::path::Path) -> Result<(), String> {
    use std::io::Write;
    let mut child = std::process::Command::new("python3")
        .arg("-")
        .arg(csv)
        .arg(png)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| format!("python3 not found ({e}); install Python 3 with matplotlib (scripts/setup) to get the plot"))?;
    child
        .stdin
        .take()
        .expect("piped stdin")
        .write_all(include_str!("../../../scripts/plot_report.py").as_bytes())
        .map_err(|e| format!("python3: {e}"))?;
    let out = child.wait_with_output().map_err(|e| format!("python3: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        let err = String::from_utf8_lossy(&out.stderr);
        let last = err.lines().last().unwrap_or("").to_string();
        if err.contains("No module named") {
            Err(format!("{last}; install matplotlib (scripts/setup) to get the plot"))
        } else {
            Err(format!("the plot script failed: {last}"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pareto_front_keeps_exactly_the_points_no_other_beats() {
        // (cost, error): 0 and 2 and 4 are on the front; 1 is beaten by 0, 3 by 2, 5 ties 2 in cost and loses
        let pts = [(1.0, 0.5), (2.0, 0.6), (3.0, 0.1), (4.0, 0.2), (5.0, 0.01), (3.0, 0.3)];
        assert_eq!(pareto_front(&pts), vec![true, false, true, false, true, false]);
        // an exact tie: neither beats the other
        assert_eq!(pareto_front(&[(1.0, 1.0), (1.0, 1.0)]), vec![true, true]);
        // non-finite points are off the front and beat nothing
        assert_eq!(pareto_front(&[(1.0, f64::NAN), (2.0, 1.0), (f64::INFINITY, 0.0)]), vec![false, true, false]);
        assert!(pareto_front(&[]).is_empty());
    }

    #[test]
    fn the_relative_l2_error_interpolates_over_the_common_strains() {
        let x: Vec<f64> = (0..=10).map(|k| k as f64 * 0.1).collect();
        let y: Vec<f64> = x.iter().map(|v| 2.0 * v).collect();
        // the same line sampled elsewhere and over a shorter range: no error
        let x2: Vec<f64> = (0..=7).map(|k| 0.05 + k as f64 * 0.1).collect();
        let y2: Vec<f64> = x2.iter().map(|v| 2.0 * v).collect();
        assert!(relative_l2(&x, &y, &x2, &y2) < 1e-12);
        // ten per cent too high everywhere
        let y3: Vec<f64> = y.iter().map(|v| 1.1 * v).collect();
        assert!((relative_l2(&x, &y, &x, &y3) - 0.1).abs() < 1e-12);
        // no overlap of the ranges
        assert!(relative_l2(&x, &y, &[2.0, 3.0], &[1.0, 1.0]).is_nan());
    }
}
