//! Faults a campaign meets over days, each contained: an unreadable job file, an unknown `--jobs` id, a
//! rerun with nothing to do (it writes nothing, so it also works on a read-only store), and the status of
//! what is left.

use rodpack_testkit::job_files;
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
    Command::new(EXE).args(args).env("RUST_LOG", "warn").output().unwrap()
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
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
    assert!(shown.contains("2 done") && shown.contains("1 corrupt"), "{shown}");
    let plan = rodpack(&["campaign", "plan", f]);
    assert!(plan.status.success() && text(&plan).contains("corrupt"), "{}", text(&plan));
    // the run sets the file aside with why, computes that job again and leaves the others
    let run = rodpack(&["campaign", "run", f]);
    assert!(run.status.success(), "{}", text(&run));
    assert!(text(&run).contains("1 done, 2 already done"), "{}", text(&run));
    let aside = store.join("jobs").join("corrupt");
    assert_eq!(std::fs::read(aside.join(format!("{bad}.h5"))).unwrap(), b"this is not HDF5");
    assert!(std::fs::read_to_string(aside.join(format!("{bad}.reason"))).unwrap().contains("not a readable job file"));
    assert!(text(&rodpack(&["campaign", "status", f])).contains("3 done, 0 running, 0 interrupted, 0 failed, 0 pending"));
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
    let again = rodpack(&["campaign", "run", file.to_str().unwrap()]);
    assert!(again.status.success() && text(&again).contains("0 done, 3 already done"), "{}", text(&again));
    assert_eq!(files(&store), before, "a run with nothing to do changed the store");
}
