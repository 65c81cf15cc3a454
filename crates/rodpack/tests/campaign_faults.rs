//! Faults a campaign meets over days, each contained: an unreadable job file, an unknown `--jobs` id, a
//! rerun with nothing to do (it writes nothing, so it also works on a read-only store), and the status of
//! what is left.

use rodpack_campaign::calibration::CALIBRATION_VAR;
use rodpack_testkit::{counts, job_files, run_summary, state_counts, PINNED_CALIBRATION};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const EXE: &str = env!("CARGO_BIN_EXE_rodpack");

const TINY: &str = "name: tiny
store: store
backend: cpu
packing: { n: 150, alpha: 1.0, phi: 0.76, seed: 1, fire_tolerance: 1.0e-8 }
law: { mu: [0.1, inf] }
protocols:
  - { kind: ramp, strain_rate: 1.0e-3, final_strain: 0.002, sampling: { smallest_strain: 1.0e-4, per_decade: 2, linear: 3 } }
";

fn rodpack(args: &[&str]) -> Output {
    Command::new(EXE).args(args).env("RUST_LOG", "warn").env(CALIBRATION_VAR, PINNED_CALIBRATION).output().unwrap()
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// The jobs of `campaign status --json` by state.
fn states(file: &str) -> std::collections::BTreeMap<String, usize> {
    let status = rodpack(&["campaign", "status", file, "--json"]);
    assert!(status.status.success(), "{}", text(&status));
    state_counts(&status.stdout)
}

/// `campaign run --json`, which must succeed, and what it did.
fn run_json(args: &[&str]) -> rodpack_campaign::run::RunSummary {
    let run = rodpack(&[&["campaign", "run"], args, &["--json"]].concat());
    assert!(run.status.success(), "{}", text(&run));
    run_summary(&run.stdout)
}

fn ran(tag: &str) -> PathBuf {
    let file = rodpack_testkit::campaign_file(&format!("faults-{tag}"), TINY);
    let run = rodpack(&["campaign", "run", file.to_str().unwrap()]);
    assert!(run.status.success(), "{}", text(&run));
    file
}

fn ramp_ids(file: &Path) -> Vec<String> {
    let campaign = rodpack_campaign::load::load(file).unwrap();
    rodpack_campaign::jobs::expand(&campaign.spec).into_iter().filter(|j| j.depends_on.is_some()).map(|j| j.id).collect()
}

#[test]
fn an_unreadable_job_file_is_reported_set_aside_and_computed_again_while_the_others_stay() {
    let file = ran("corrupt");
    let f = file.to_str().unwrap();
    let store = file.parent().unwrap().join("store");
    let bad = &ramp_ids(&file)[0];
    let path = store.join("jobs").join(format!("{bad}.h5"));
    let others: Vec<(PathBuf, Vec<u8>)> =
        job_files(&store).into_iter().filter(|p| *p != path).map(|p| (p.clone(), std::fs::read(&p).unwrap())).collect();
    std::fs::write(&path, b"this is not HDF5").unwrap();
    // status and plan go on, naming the file and what to do
    let status = rodpack(&["campaign", "status", f]);
    let shown = text(&status);
    assert!(status.status.success(), "{shown}");
    let line = shown.lines().find(|l| l.starts_with(bad.as_str())).unwrap_or_else(|| panic!("{shown}"));
    assert!(line.contains("corrupt") && line.contains(&format!("{bad}.h5")) && line.contains("jobs/corrupt/"), "{line}");
    assert_eq!(states(f), counts(&[("done", 2), ("corrupt", 1)]), "{shown}");
    let plan = rodpack(&["campaign", "plan", f]);
    assert!(plan.status.success() && text(&plan).contains("corrupt"), "{}", text(&plan));
    // the report lists it, not leaves it out silently
    let report = rodpack(&["campaign", "report", f, "--no-plot"]);
    let listed = text(&report);
    let line = listed.lines().find(|l| l.starts_with(&format!("unreadable ramp {bad}"))).unwrap_or_else(|| panic!("{listed}"));
    assert!(report.status.success() && line.contains(&format!("{bad}.h5")) && line.contains("campaign run"), "{line}");
    // the run sets the file aside with why, computes that job again and leaves the others
    let run = run_json(&[f]);
    assert_eq!((run.done, run.already_done.len(), run.failed), (vec![bad.clone()], 2, vec![]), "{bad}");
    let aside = store.join("jobs").join("corrupt");
    assert_eq!(std::fs::read(aside.join(format!("{bad}.h5"))).unwrap(), b"this is not HDF5");
    assert!(std::fs::read_to_string(aside.join(format!("{bad}.reason"))).unwrap().contains("not a readable job file"));
    assert_eq!(states(f), counts(&[("done", 3)]));
    for (p, bytes) in others {
        assert_eq!(std::fs::read(&p).unwrap(), bytes, "{} was touched", p.display());
    }
}

#[test]
fn an_unknown_job_id_is_an_error_naming_it_and_the_closest_ids() {
    let file = rodpack_testkit::campaign_file("faults-unknown", TINY);
    let ids = ramp_ids(&file);
    // one character off the end of a real id
    let near = format!("{}0", &ids[0][..ids[0].len() - 1]);
    let near = if near == ids[0] { format!("{}1", &ids[0][..ids[0].len() - 1]) } else { near };
    let run = rodpack(&["campaign", "run", file.to_str().unwrap(), "--jobs", &near]);
    let said = text(&run);
    assert!(!run.status.success(), "{said}");
    assert!(said.contains(&near) && said.contains(&ids[0]) && said.contains("campaign status"), "{said}");
    assert!(!file.parent().unwrap().join("store").join("jobs").exists() || !said.contains("done;"), "nothing ran: {said}");
}

/// Name, length and modification time of every file under `dir`.
fn files(dir: &Path) -> Vec<(PathBuf, u64, std::time::SystemTime)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().filter_map(|e| e.ok()) {
        let m = e.metadata().unwrap();
        if m.is_dir() {
            out.extend(files(&e.path()));
        } else {
            out.push((e.path(), m.len(), m.modified().unwrap()));
        }
    }
    out.sort();
    out
}

#[test]
fn a_run_with_nothing_to_do_writes_nothing() {
    let file = ran("nothing");
    let store = file.parent().unwrap().join("store");
    let before = files(&store);
    std::thread::sleep(std::time::Duration::from_millis(20));
    let again = run_json(&[file.to_str().unwrap()]);
    assert!(again.done.is_empty() && again.already_done.len() == 3, "{again:?}");
    assert_eq!(files(&store), before, "a run with nothing to do changed the store");
}

/// `status`, `plan`, `report`, `figures` and `export` only read: a campaign never run has nothing to
/// show and gets no store; a `--store` (or export path) that does not exist is an error naming it, and
/// nothing is created there (a mistyped path read as an empty store would report everything pending).
#[test]
fn read_only_commands_create_no_store_and_a_missing_store_is_named() {
    let file = rodpack_testkit::campaign_file("faults-read-only", TINY);
    let f = file.to_str().unwrap();
    let dir = file.parent().unwrap();
    let (own, typo) = (dir.join("store"), dir.join("typo"));
    assert_eq!(states(f), counts(&[("pending", 3)]));
    let plan = rodpack(&["campaign", "plan", f]);
    assert!(plan.status.success(), "{}", text(&plan));
    for command in ["report", "figures"] {
        let out = rodpack(&["campaign", command, f]);
        assert!(!out.status.success() && text(&out).contains(own.to_str().unwrap()), "{command}: {}", text(&out));
    }
    assert!(!own.exists(), "a read-only command created {}", own.display());
    for command in ["status", "plan", "report", "figures"] {
        let out = rodpack(&["campaign", command, f, "--store", typo.to_str().unwrap()]);
        let said = text(&out);
        assert_eq!(out.status.code(), Some(1), "{command} --store typo: {said}");
        assert!(said.contains(&format!("--store {}: no such store folder", typo.display())), "{command}: {said}");
        assert!(!typo.exists(), "{command} --store created {}", typo.display());
    }
    let export = rodpack(&["export", typo.to_str().unwrap()]);
    assert!(!export.status.success() && text(&export).contains(typo.to_str().unwrap()), "{}", text(&export));
    assert!(!typo.exists() && !own.exists());
}

/// `run --jobs RAMP` on a campaign never run: the ramp's packing is part of it and runs first (not a
/// `waiting` and rc 0 with nothing done); the ramp is given by a unique beginning of its id, as `export
/// --jobs` takes it (the refusal of a beginning several ids share: `rodpack_campaign::ids`).
#[test]
fn a_ramp_asked_for_runs_its_packing_first_and_is_named_by_a_beginning_of_its_id() {
    let file = rodpack_testkit::campaign_file("faults-jobs", TINY);
    let f = file.to_str().unwrap();
    let campaign = rodpack_campaign::load::load(&file).unwrap();
    let jobs = rodpack_campaign::jobs::expand(&campaign.spec);
    let ramp = &ramp_ids(&file)[0];
    let unique = (1..=ramp.len()).map(|n| &ramp[..n]).find(|b| jobs.iter().filter(|j| j.id.starts_with(b)).count() == 1).unwrap();
    let run = run_json(&[f, "--jobs", unique]);
    let packing = jobs.iter().find(|j| j.id == *ramp).unwrap().depends_on.clone().unwrap();
    assert_eq!(run.done, [packing, ramp.clone()], "the packing, then the ramp: {run:?}");
    assert!(run.already_done.is_empty() && run.failed.is_empty(), "{run:?}");
    assert_eq!(states(f), counts(&[("done", 2), ("pending", 1)]));
}

/// A job file is not taken for the job its name gives: another job's file copied under this job's name,
/// and one whose `id` was made to match but whose parameters are the other job's, are each reported as
/// corrupt by `status`, set aside by the next run (as an unreadable file is) and computed again.
#[test]
fn a_job_file_under_another_jobs_name_is_set_aside_and_computed_again() {
    let file = ran("renamed");
    let f = file.to_str().unwrap();
    let store = file.parent().unwrap().join("store");
    let ramps = ramp_ids(&file);
    let (this, other) = (&ramps[0], &ramps[1]);
    let path = |id: &str| store.join("jobs").join(format!("{id}.h5"));
    for forge in ["copied", "id rewritten"] {
        std::fs::copy(path(other), path(this)).unwrap();
        if forge == "id rewritten" {
            let h5 = hdf5::File::open_rw(path(this)).unwrap();
            h5.delete_attr("id").unwrap();
            let id: hdf5::types::VarLenUnicode = this.parse().unwrap();
            h5.new_attr::<hdf5::types::VarLenUnicode>().shape(()).create("id").unwrap().write_scalar(&id).unwrap();
        }
        let status = rodpack(&["campaign", "status", f, "--json"]);
        let json: serde_json::Value = serde_json::from_slice(&status.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&status)));
        let row = json["jobs"].as_array().unwrap().iter().find(|j| j["id"] == this.as_str()).unwrap_or_else(|| panic!("{json}"));
        // corrupt, and the note says what the next run does with it
        assert!(row["state"] == "corrupt" && row["note"].as_str().unwrap().contains("jobs/corrupt/"), "{forge}: {row}");
        let run = run_json(&[f]);
        assert_eq!((&run.done, run.already_done.len()), (&vec![this.clone()], 2), "{forge}: {run:?}");
        let reason = std::fs::read_to_string(store.join("jobs/corrupt").join(format!("{this}.reason"))).unwrap();
        assert!(reason.contains(if forge == "copied" { "not job" } else { "parameters" }), "{forge}: {reason}");
        let f5 = hdf5::File::open(path(this)).unwrap();
        let canonical: hdf5::types::VarLenUnicode = f5.attr("canonical_parameters").unwrap().read_scalar().unwrap();
        assert_eq!(rodpack_campaign::jobs::short_hash(canonical.as_str()), *this, "{forge}: computed again as itself");
    }
}

/// The strings of dataset `name` of `campaign.h5`'s index.
fn index_strings(store: &Path, name: &str) -> Vec<String> {
    let f = hdf5::File::open(store.join("campaign.h5")).unwrap();
    let v: Vec<hdf5::types::VarLenUnicode> = f.dataset(&format!("index/{name}")).unwrap().read_raw().unwrap();
    v.iter().map(|s| s.as_str().to_string()).collect()
}

/// A store never loses sight of a finished job: the file edited (one `mu` dropped) and run again on its
/// store, then another campaign file run with `--store` of the first. The index lists every job file,
/// each with the campaign files (spec hashes) that asked for it; `status` of the edited file names the job
/// it no longer asks for; each run says what the store holds beyond its own jobs before it runs.
#[test]
fn a_store_never_loses_sight_of_a_finished_job() {
    let file = ran("shared");
    let (f, dir) = (file.to_str().unwrap(), file.parent().unwrap());
    let store = dir.join("store");
    let hash = |path: &Path| rodpack_campaign::jobs::short_hash(&std::fs::read_to_string(path).unwrap());
    let first = hash(&file);
    let dropped = ramp_ids(&file)[1].clone();
    let (kept, packing): (Vec<String>, String) = {
        let jobs = rodpack_campaign::jobs::expand(&rodpack_campaign::load::load(&file).unwrap().spec);
        (jobs.iter().map(|j| j.id.clone()).filter(|id| *id != dropped).collect(), jobs[0].id.clone())
    };
    std::fs::write(&file, TINY.replace("mu: [0.1, inf]", "mu: 0.1")).unwrap();
    let edited = hash(&file);
    assert_eq!(ramp_ids(&file), vec![ramp_ids_of_text(dir, TINY)[0].clone()], "the edited file keeps the first ramp");
    let run = rodpack(&["campaign", "run", f]);
    assert!(run.status.success(), "{}", text(&run));
    assert!(
        text(&run).contains("1 job files (1 done) that this campaign file") && text(&run).contains(&first),
        "said before it ran: {}",
        text(&run)
    );
    let (ids, asked) = (index_strings(&store, "id"), index_strings(&store, "campaigns"));
    assert_eq!(ids.len(), 3, "every job file is in the index: {ids:?}");
    let asked_of = |id: &str| asked[ids.iter().position(|i| i == id).unwrap_or_else(|| panic!("{id} not in {ids:?}"))].clone();
    assert_eq!(asked_of(&dropped), first);
    for id in &kept {
        assert_eq!(asked_of(id), format!("{first} {edited}"), "{id}");
    }
    assert_eq!(index_strings(&store, "status"), vec!["done"; 3]);
    let status = rodpack(&["campaign", "status", f, "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&status.stdout).unwrap();
    let others = json["not_asked"].as_array().unwrap();
    assert_eq!(others.len(), 1, "{json}");
    assert_eq!(others[0]["id"], dropped.as_str());
    assert_eq!(others[0]["state"], "done");
    assert_eq!(others[0]["parameters"]["mu"], "inf", "{}", others[0]);
    assert_eq!(others[0]["campaigns"], serde_json::json!([first]));
    assert_eq!(json["jobs"].as_array().unwrap().len(), 2);
    let table = text(&rodpack(&["campaign", "status", f]));
    assert!(table.contains("does not ask for") && table.lines().any(|l| l.starts_with(dropped.as_str()) && l.contains("done")), "{table}");
    // another campaign file on the same store: a slower ramp on the same packing
    let other = dir.join("other.yaml");
    std::fs::write(
        &other,
        TINY.replace("name: tiny", "name: other")
            .replace("strain_rate: 1.0e-3", "strain_rate: 5.0e-4")
            .replace("mu: [0.1, inf]", "mu: 0.1"),
    )
    .unwrap();
    let run = rodpack(&["campaign", "run", other.to_str().unwrap(), "--store", store.to_str().unwrap()]);
    assert!(run.status.success(), "{}", text(&run));
    let (ids, asked) = (index_strings(&store, "id"), index_strings(&store, "campaigns"));
    assert_eq!(ids.len(), 4, "{ids:?}");
    let third = hash(&other);
    // (oldest first, by the second; the three ran within seconds, so only the set is checked)
    let mut everyone: Vec<&str> = asked[ids.iter().position(|i| *i == packing).unwrap()].split(' ').collect();
    everyone.sort();
    let mut expected = vec![first.as_str(), edited.as_str(), third.as_str()];
    expected.sort();
    assert_eq!(everyone, expected, "the packing is everyone's");
    let h5 = hdf5::File::open(store.join("campaign.h5")).unwrap();
    let mut recorded = h5.group("campaigns").unwrap().member_names().unwrap();
    recorded.sort();
    assert_eq!(recorded, expected);
}

/// The ramp ids of a campaign text (written beside `dir`'s file under another name).
fn ramp_ids_of_text(dir: &Path, text: &str) -> Vec<String> {
    let path = dir.join("scratch.yaml");
    std::fs::write(&path, text).unwrap();
    let ids = ramp_ids(&path);
    std::fs::remove_file(&path).unwrap();
    ids
}

/// `time_step: 10` on a ramp (and `time_step_over_limit: 1.5`) is refused by every packing, so `plan` and
/// `run` refuse it before any packing is made, naming the key and the fix; the debug switch lets it through
/// to the run's own check (`an_unstable_request_is_caught_with_its_cause_and_the_other_jobs_finish`).
#[test]
fn a_time_step_no_packing_allows_is_refused_at_plan_naming_its_key() {
    for (rule, shown) in [("time_step: 10.0", "`time_step: 10`"), ("time_step_over_limit: 1.5", "`time_step_over_limit: 1.5`")] {
        let yaml = TINY.replace("final_strain: 0.002,", &format!("final_strain: 0.002, {rule},"));
        let file = rodpack_testkit::campaign_file("faults-step", &yaml);
        let f = file.to_str().unwrap();
        // slurm writes and submits nothing whose every task would refuse (no Slurm needed: it stops before sinfo)
        for command in ["plan", "run", "slurm"] {
            let out = rodpack(&["campaign", command, f]);
            let said = text(&out);
            assert_eq!(out.status.code(), Some(1), "{command} {rule}: {said}");
            assert!(
                said.contains(shown) && said.contains("refused by every packing") && said.contains("time_step_over_limit"),
                "{command}: {said}"
            );
        }
        let store = file.parent().unwrap().join("store");
        assert!(!store.join("jobs").exists() || job_files(&store).is_empty(), "{rule}: nothing ran");
        assert!(!store.join("slurm.sh").exists(), "{rule}: no array script written");
        let plan = rodpack(&["campaign", "plan", f, "--debug-unchecked-time-step", "--json"]);
        assert!(plan.status.success(), "{}", text(&plan));
        // a run of the packing alone (`--jobs`) is not refused for a ramp it does not run
        let plan: serde_json::Value = serde_json::from_slice(&plan.stdout).unwrap();
        let packing = plan["jobs"].as_array().unwrap().iter().find(|j| j["kind"] == "packing").unwrap()["id"].as_str().unwrap().to_string();
        let elsewhere = file.parent().unwrap().join("packing-only");
        let out = rodpack(&["campaign", "run", f, "--jobs", &packing, "--store", elsewhere.to_str().unwrap()]);
        assert!(out.status.success(), "{rule}: --jobs {packing}: {}", text(&out));
    }
    // a step some packing may allow is left to the run, which measures the packing's network
    let yaml = TINY.replace("final_strain: 0.002,", "final_strain: 0.002, time_step: 0.1,");
    let plan = rodpack(&["campaign", "plan", rodpack_testkit::campaign_file("faults-step-ok", &yaml).to_str().unwrap()]);
    assert!(plan.status.success(), "{}", text(&plan));
}
