//! Campaigns on a real Slurm: a one-node cluster on localhost (`scripts/slurm-local`: munged, slurmctld and
//! slurmd of Debian's slurm-wlm) that each test starts and stops itself. `rodpack campaign slurm` writes
//! and submits the array; its tasks run the shards on one shared store. Checked: the store equals a local
//! run job by job; what the partition cannot give and a limit below a job's estimate are refused up front;
//! and the faults of a cluster (`scancel` of a task, a task at its time limit, a node going down under its
//! tasks) lose nothing and compute nothing twice once resubmitted (the per-job logs tell).
//!
//! The cluster runs wherever it can be installed and started (root, or sudo, with Debian's package archive:
//! CI). Where slurm-wlm and munge are missing and cannot be installed, a test says `SKIPPED` on the test
//! output (written past the harness's capture, so that it shows in `cargo test` without `--nocapture`)
//! and passes; `RODPACK_REQUIRE_SLURM=1` (set by `scripts/test`) makes that a failure. Any other failure
//! to start the cluster fails the test, with the daemons' logs.

use rodpack_campaign::jobs::{expand, Job, JobKind};
use rodpack_testkit::{counts, PINNED_CALIBRATION};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// `scripts/slurm-local`'s exit status when the packages are missing and cannot be installed here.
const CANNOT_INSTALL: i32 = 3;

/// One cluster for the tests of this binary at a time: a one-node cluster has the CPUs of this machine,
/// and tests sharing it would wait for each other's tasks.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// A running one-node Slurm, stopped on drop when this fixture started it (one that was already
/// running, say a developer's from `eval "$(scripts/slurm-local start)"`, is left to its owner).
struct Slurm {
    dir: PathBuf,
    conf: PathBuf,
    partition: String,
    started: bool,
    _one_at_a_time: MutexGuard<'static, ()>,
}

fn slurm_local() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/slurm-local")
}

/// The cluster's folder: `RODPACK_SLURM_DIR` where set, else one per checkout (so that two checkouts on
/// one machine test on two clusters), short enough for munge's socket path.
fn cluster_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("RODPACK_SLURM_DIR") {
        return dir.into();
    }
    // FNV-1a of the checkout's path: stable across runs and toolchains
    let hash = env!("CARGO_MANIFEST_DIR").bytes().fold(0xcbf29ce484222325u64, |h, b| (h ^ b as u64).wrapping_mul(0x100000001b3));
    std::env::temp_dir().join(format!("rodpack-slurm-test-{:08x}", hash as u32))
}

/// Say that `test` was skipped and why, on the real stderr: libtest captures `eprintln!`, not this.
fn say_skipped(test: &str, why: &str) {
    let _ = writeln!(std::io::stderr(), "{test}: SKIPPED, {why}");
}

impl Slurm {
    /// Start the cluster (or join the one running from the same folder) for `test`; None when it was
    /// skipped because Slurm cannot be installed here.
    fn start(test: &str) -> Option<Slurm> {
        let guard = ONE_AT_A_TIME.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let dir = cluster_dir();
        let began = Instant::now();
        let out = Command::new(slurm_local()).arg("start").arg(&dir).output().expect("scripts/slurm-local cannot be run");
        let stderr = String::from_utf8_lossy(&out.stderr);
        if out.status.code() == Some(CANNOT_INSTALL) {
            let why = format!("no Slurm here: {}", stderr.trim());
            assert!(std::env::var("RODPACK_REQUIRE_SLURM").as_deref() != Ok("1"), "{test}: {why}, but RODPACK_REQUIRE_SLURM=1");
            say_skipped(test, &why);
            return None;
        }
        assert!(out.status.success(), "scripts/slurm-local start {} failed ({}):\n{stderr}", dir.display(), out.status);
        // the environment it prints: `export NAME=value` lines
        let stdout = String::from_utf8_lossy(&out.stdout);
        let var = |name: &str| {
            stdout
                .lines()
                .find_map(|l| l.strip_prefix(&format!("export {name}=")))
                .unwrap_or_else(|| panic!("scripts/slurm-local start printed no {name}:\n{stdout}"))
                .to_string()
        };
        let slurm = Slurm {
            dir,
            conf: var("SLURM_CONF").into(),
            partition: var("RODPACK_SLURM_PARTITION"),
            started: var("RODPACK_SLURM_STARTED") == "yes",
            _one_at_a_time: guard,
        };
        eprintln!("{test}: Slurm ready in {:.1} s (started now: {})", began.elapsed().as_secs_f64(), slurm.started);
        Some(slurm)
    }

    /// A Slurm command (sbatch, squeue, scontrol, scancel, sinfo) for this cluster.
    fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    /// A Slurm command that must succeed. A controller too busy to answer (a loaded machine) is asked again,
    /// up to five times: that is the test machine's load, not what the test checks.
    fn run(&self, program: &str, args: &[&str]) -> Output {
        let busy = |stderr: &str| stderr.contains("timed out") || stderr.contains("Unable to contact slurm controller");
        for attempt in 1.. {
            let out = self.command(program).args(args).output().unwrap_or_else(|e| panic!("{program}: {e}"));
            let stderr = String::from_utf8_lossy(&out.stderr).to_string();
            if out.status.success() || !busy(&stderr) || attempt == 5 {
                assert!(out.status.success(), "{program} {args:?}: {}\n{stderr}", out.status);
                return out;
            }
            eprintln!("{program} {args:?}: the controller did not answer ({}); asking again", stderr.trim());
            std::thread::sleep(Duration::from_secs(2));
        }
        unreachable!()
    }

    /// `rodpack` on this cluster (`campaign slurm` asks sinfo and sbatch; `campaign status`, squeue), with
    /// its log at info (the tasks inherit it: their logs then show every sample), planning with the
    /// calibration given ([`PINNED_CALIBRATION`]), never the one a busy machine measured and cached.
    fn rodpack(&self, args: &[&str]) -> Output {
        Command::new(env!("CARGO_BIN_EXE_rodpack"))
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .env("RUST_LOG", "info")
            .env(rodpack_campaign::calibration::CALIBRATION_VAR, PINNED_CALIBRATION)
            .output()
            .unwrap()
    }

    /// The longest estimate among `file`'s jobs in whole minutes (rounded up), as `campaign plan --json`
    /// gives it at the calibration these tests pin: what `campaign slurm` checks a `--time` against.
    fn longest_estimate_minutes(&self, file: &Path) -> u64 {
        let out = self.rodpack(&["campaign", "plan", file.to_str().unwrap(), "--json"]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let plan: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(plan["calibration_particle_steps_per_second"].as_f64(), PINNED_CALIBRATION.parse().ok(), "the pinned calibration");
        let longest = plan["jobs"].as_array().unwrap().iter().filter_map(|j| j["estimated_seconds"].as_f64()).fold(0.0, f64::max);
        (longest / 60.0).ceil() as u64
    }

    /// `rodpack campaign slurm FILE ARGS --submit|--resubmit`: the array job's id, and what was printed.
    fn submit_campaign(&self, file: &Path, args: &[&str]) -> (u64, String) {
        let mut all = vec!["campaign", "slurm", file.to_str().unwrap()];
        all.extend_from_slice(args);
        let out = self.rodpack(&all);
        let text = String::from_utf8_lossy(&out.stdout).to_string();
        assert!(out.status.success(), "rodpack {all:?}: {}\n{text}{}", out.status, String::from_utf8_lossy(&out.stderr));
        let job = text
            .lines()
            .find_map(|l| l.strip_prefix("submitted job "))
            .and_then(|l| l.split_whitespace().next())
            .and_then(|id| id.parse().ok())
            .unwrap_or_else(|| panic!("rodpack {all:?} printed no job id:\n{text}"));
        (job, text)
    }

    /// The array tasks of `array` in the queue: task id, its own job id, state, restart count.
    fn queued_tasks(&self, array: u64) -> Vec<(u32, u64, String, u32)> {
        let out = self
            .command("squeue")
            .args(["-h", "-j", &array.to_string(), "-O", "ArrayTaskID:12,JobID:12,State:16,RestartCnt:8"])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter_map(|l| {
                let w: Vec<&str> = l.split_whitespace().collect();
                Some((w.first()?.parse().ok()?, w.get(1)?.parse().ok()?, w.get(2)?.to_string(), w.get(3)?.parse().ok()?))
            })
            .collect()
    }

    /// The one node of this cluster.
    fn node(&self) -> String {
        String::from_utf8_lossy(&self.run("sinfo", &["-h", "-N", "-o", "%N"]).stdout).trim().to_string()
    }

    /// Submit a batch script (`sbatch --parsable`), returning the job id.
    fn sbatch(&self, script: &Path, args: &[&str]) -> u64 {
        let mut all = vec!["--parsable", "--partition", &self.partition];
        all.extend_from_slice(args);
        let script = script.to_str().unwrap();
        all.push(script);
        let out = self.run("sbatch", &all);
        let text = String::from_utf8_lossy(&out.stdout);
        text.trim().split(';').next().unwrap().parse().unwrap_or_else(|_| panic!("sbatch printed {text:?}"))
    }

    /// Wait until no task of `job` is pending or running (squeue lists finished jobs no more).
    fn wait_finished(&self, job: u64, limit: Duration) {
        let began = Instant::now();
        loop {
            let out = self.run("squeue", &["--noheader", "--jobs", &job.to_string(), "--format", "%i %T"]);
            let left = String::from_utf8_lossy(&out.stdout).trim().to_string();
            if left.is_empty() {
                return;
            }
            assert!(began.elapsed() < limit, "job {job} not finished after {limit:?}:\n{left}\n{}", self.logs());
            std::thread::sleep(Duration::from_millis(250));
        }
    }

    /// The finished jobs of the job completion log (the cluster has no accounting database, so no sacct):
    /// one record per job, and so per array task.
    fn completions(&self) -> Vec<Completion> {
        let text = std::fs::read_to_string(self.dir.join("log/jobcomp.log")).unwrap_or_default();
        text.lines()
            .map(|line| {
                let field = |key: &str| {
                    line.split_whitespace().find_map(|kv| kv.strip_prefix(key).and_then(|v| v.strip_prefix('='))).unwrap_or("").to_string()
                };
                Completion {
                    array_job: field("ArrayJobId").parse().ok(),
                    array_task: field("ArrayTaskId").parse().ok(),
                    state: field("JobState"),
                }
            })
            .collect()
    }

    /// The end of the daemons' logs, for failure messages.
    fn logs(&self) -> String {
        let mut text = String::new();
        for name in ["slurmctld.log", "slurmd.log"] {
            let log = std::fs::read_to_string(self.dir.join("log").join(name)).unwrap_or_default();
            let lines: Vec<&str> = log.lines().collect();
            text += &format!("--- {name}\n{}\n", lines[lines.len().saturating_sub(15)..].join("\n"));
        }
        text
    }
}

impl Drop for Slurm {
    fn drop(&mut self) {
        if self.started {
            let _ = Command::new(slurm_local()).arg("stop").arg(&self.dir).status();
        }
    }
}

/// A finished job as the completion log records it.
#[derive(Debug)]
struct Completion {
    array_job: Option<u64>,
    array_task: Option<u32>,
    state: String,
}

/// Wait until `done` holds, at most `limit`; panics with `what` and `why()` then.
fn wait_until(what: &str, limit: Duration, mut done: impl FnMut() -> bool, why: impl Fn() -> String) {
    let began = Instant::now();
    while !done() {
        assert!(began.elapsed() < limit, "{what}: not within {limit:?}\n{}", why());
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// A fresh folder for one test's files.
fn workdir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rodpack-slurm-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn an_array_job_runs_every_task_once() {
    let Some(slurm) = Slurm::start("an_array_job_runs_every_task_once") else { return };
    let dir = workdir("array");
    let script = dir.join("array.sh");
    std::fs::write(
        &script,
        format!(
            "#!/bin/bash\n#SBATCH --array=0-3\n#SBATCH --cpus-per-task=1\n#SBATCH --time=0:02:00\n#SBATCH --output={dir}/task-%A_%a.out\n\
             echo \"$SLURM_ARRAY_JOB_ID $SLURM_ARRAY_TASK_ID $SLURM_ARRAY_TASK_COUNT\" >> {dir}/ran-$SLURM_ARRAY_TASK_ID\n",
            dir = dir.display()
        ),
    )
    .unwrap();
    let job = slurm.sbatch(&script, &[]);
    slurm.wait_finished(job, Duration::from_secs(300));

    for task in 0..4 {
        let ran = std::fs::read_to_string(dir.join(format!("ran-{task}")))
            .unwrap_or_else(|_| panic!("array task {task} of job {job} did not run:\n{}", slurm.logs()));
        assert_eq!(ran, format!("{job} {task} 4\n"), "task {task} ran other than once, or saw other ids");
    }
    let mut finished: Vec<(u32, String)> =
        slurm.completions().into_iter().filter(|c| c.array_job == Some(job)).map(|c| (c.array_task.unwrap(), c.state)).collect();
    finished.sort();
    let expected: Vec<(u32, String)> = (0..4).map(|t| (t, "COMPLETED".to_string())).collect();
    assert_eq!(finished, expected, "the completion log of job {job}");
    // kept when an assertion fails, for a look
    let _ = std::fs::remove_dir_all(&dir);
}

/// The campaign of the array test: four packings (one task each) with a short ramp each, on the CPU
/// backend (so that a machine with a GPU tests the same thing).
const ARRAY: &str = "name: array
store: store
backend: cpu
packing: { n: 120, alpha: 1.5, phi: 0.76, seed: [1, 2, 3, 4], fire_tolerance: 1.0e-8 }
law: { mu: 0.1 }
protocols:
  - { kind: ramp, strain_rate: 1.0e-4, final_strain: 0.01, sampling: { smallest_strain: 1.0e-5, per_decade: 3, linear: 8 } }
";

/// The campaign of the fault test: two packings with a ramp each that takes about a minute on one core of
/// the project's machine (plan estimate 45 s: a one-minute limit is accepted), and samples it every second.
/// Its second task must outlast the warning of a one-minute limit (within 30 s of its start), and its
/// first must still run when the test cancels it, just after that warning.
const FAULTS: &str = "name: faults
store: store
backend: cpu
packing: { n: 120, alpha: 1.5, phi: 0.76, seed: [1, 2], fire_tolerance: 1.0e-8 }
law: { mu: 0.1 }
protocols:
  - { kind: ramp, strain_rate: 1.0e-4, final_strain: 1.5, sampling: { smallest_strain: 1.0e-5, per_decade: 2, linear: 60 } }
";
/// The final strain of the ramps in [`FAULTS`]: long enough (about 75 s on an idle 2-core machine) that
/// each ramp still runs when its task is cancelled or warned of its one-minute limit (about 30 s in).
const FAULTS_FINAL_STRAIN: f64 = 1.5;

fn campaign(tag: &str, text: &str) -> PathBuf {
    rodpack_testkit::campaign_file(&format!("slurm-{tag}"), text)
}

fn jobs_of(file: &Path) -> Vec<Job> {
    expand(&rodpack_campaign::load::load(file).unwrap().spec)
}

fn job_log(store: &Path, id: &str) -> String {
    std::fs::read_to_string(store.join("logs").join(format!("{id}.log"))).unwrap_or_default()
}

/// Every job ran once: started from scratch exactly once, each further start from the checkpoint its
/// previous run stopped at (never from scratch again, never from an older checkpoint), and done once.
fn assert_computed_once(store: &Path, jobs: &[Job]) {
    for job in jobs {
        let log = job_log(store, &job.id);
        let events: Vec<&str> = log
            .lines()
            .filter_map(|l| l.split_once(": ").map(|(_, what)| what))
            // a packing's done line goes on with what FIRE reached (`done: FIRE converged after ...`)
            .map(|w| if w.starts_with("done: ") { "done" } else { w })
            .filter(|w| ["starting", "starting from its checkpoint", "stopped after a checkpoint", "done"].contains(w))
            .collect();
        let mut expected = vec!["starting"];
        for pair in events[1..events.len().saturating_sub(1)].chunks(2) {
            assert_eq!(pair, ["stopped after a checkpoint", "starting from its checkpoint"], "job {}: {log}", job.id);
            expected.extend_from_slice(pair);
        }
        expected.push("done");
        assert_eq!(events, expected, "job {} of {}: computed other than once:\n{log}", job.id, store.display());
    }
}

/// Seconds from the first `SIGNAL: stopping` line of a task log to the next `ramp ID: stopped after a
/// checkpoint` (the log's time stamps, `2026-12-15T11:26:53.698837Z`): what the stop cost.
fn stop_seconds(task_log: &str, ramp: &str, signal: &str) -> f64 {
    let seconds = |line: &str| {
        let time = line.split_whitespace().next().and_then(|t| t.split_once('T')).map(|(_, t)| t.trim_end_matches('Z'));
        let hms: Vec<f64> = time.map(|t| t.split(':').filter_map(|x| x.parse().ok()).collect()).unwrap_or_default();
        assert_eq!(hms.len(), 3, "no time stamp on {line:?}");
        hms[0] * 3600.0 + hms[1] * 60.0 + hms[2]
    };
    let lines: Vec<&str> = task_log.lines().collect();
    let warned = lines.iter().position(|l| l.contains(signal) && l.contains("stopping at the next sample"));
    let warned = warned.unwrap_or_else(|| panic!("no {signal} in the task log:\n{task_log}"));
    let stopped = lines[warned..]
        .iter()
        .find(|l| l.contains(&format!("ramp {ramp}: stopped after a checkpoint")))
        .unwrap_or_else(|| panic!("ramp {ramp} did not stop after the {signal}:\n{task_log}"));
    // a day boundary between the two
    (seconds(stopped) - seconds(lines[warned])).rem_euclid(86400.0)
}

/// Every series, packing array and result of every job file, as bits (cost, timing and indicators left
/// out: they hold wall times).
fn fingerprint(store: &Path) -> Vec<(String, Vec<u64>)> {
    let mut out = Vec::new();
    for path in rodpack_testkit::job_files(store) {
        let file = hdf5::File::open(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        for group in ["series", "packing"] {
            let Ok(g) = file.group(group) else { continue };
            for d in g.member_names().unwrap() {
                let v: Vec<f64> = g.dataset(&d).unwrap().read_raw().unwrap();
                out.push((format!("{name}/{group}/{d}"), v.into_iter().map(f64::to_bits).collect()));
            }
        }
        let results = file.group("results").unwrap();
        for a in results.attr_names().unwrap() {
            if let Ok(v) = results.attr(&a).unwrap().read_scalar::<f64>() {
                out.push((format!("{name}/results@{a}"), vec![v.to_bits()]));
            }
        }
    }
    out
}

/// The jobs of `file` by state (`campaign status --json`).
fn job_states(slurm: &Slurm, file: &Path) -> BTreeMap<String, usize> {
    rodpack_testkit::state_counts(&slurm.rodpack(&["campaign", "status", file.to_str().unwrap(), "--json"]).stdout)
}

/// The Slurm array task whose runner wrote job `id`'s record, as the record names it: `(array job, task,
/// restarts)` from `cost/slurm_array_job`, `slurm_array_task` and `slurm_restarts`.
fn ran_in(store: &Path, id: &str) -> Option<(u64, u64, u64)> {
    let file = hdf5::File::open(store.join("jobs").join(format!("{id}.h5"))).ok()?;
    let cost = file.group("cost").ok()?;
    let number = |k: &str| cost.attr(k).ok()?.read_scalar::<f64>().ok().map(|v| v as u64);
    Some((number("slurm_array_job")?, number("slurm_array_task")?, number("slurm_restarts")?))
}

fn status_text(slurm: &Slurm, file: &Path) -> String {
    String::from_utf8_lossy(&slurm.rodpack(&["campaign", "status", file.to_str().unwrap()]).stdout).to_string()
}

#[test]
fn a_campaign_array_gives_the_store_of_a_local_run_and_impossible_requests_are_refused() {
    let Some(slurm) = Slurm::start("a_campaign_array_gives_the_store_of_a_local_run") else { return };
    let began = Instant::now();
    let file = campaign("array", ARRAY);
    let dir = file.parent().unwrap();
    let store = dir.join("store");
    let refused = |args: &[&str], says: &[&str]| {
        let mut all = vec!["campaign", "slurm", file.to_str().unwrap()];
        all.extend_from_slice(args);
        let out = slurm.rodpack(&all);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "rodpack {all:?} should be refused:\n{}", String::from_utf8_lossy(&out.stdout));
        for s in says {
            assert!(err.contains(s), "rodpack {all:?}: the refusal should say {s:?}:\n{err}");
        }
    };
    // what this 2-CPU, one-GPU node cannot give is refused before anything is written or submitted
    let cpus = String::from_utf8_lossy(&slurm.run("sinfo", &["-h", "-N", "-o", "%c"]).stdout).trim().to_string();
    let too_many = (cpus.parse::<usize>().unwrap() + 1).to_string();
    refused(&["--cpus-per-task", &too_many, "--submit"], &["--cpus-per-task", &format!("at most {cpus} CPUs")]);
    refused(&["--cpus", &too_many], &["--cpus-per-task"]);
    refused(&["--partition", "nonesuch"], &["no such partition", &slurm.partition]);
    refused(&["--gres", "gpu:2"], &["--gres gpu:2", "at most 1"]);
    refused(&["--mem", "100T"], &["--mem 100T"]);
    refused(&["--sbatch", "--array=0-9"], &["--tasks"]);
    // what only the controller knows: sbatch --test-only
    refused(&["--sbatch", "--constraint=nonesuch"], &["sbatch refused", "Invalid feature"]);
    assert!(!store.join("slurm.sh").exists(), "a refused request writes no script");
    // a limit shorter than a job's estimate (a long ramp), with the estimate and the limit to ask for
    let long = campaign("long", &ARRAY.replace("final_strain: 0.01", "final_strain: 20"));
    assert!(slurm.longest_estimate_minutes(&long) > 1, "the long campaign must outlast a minute by its estimate");
    let out = slurm.rodpack(&["campaign", "slurm", long.to_str().unwrap(), "--time", "1"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("--time 00:01:00: shorter than the estimate of job") && err.contains("or more"), "{err}");

    // the array, with every option a cluster user sets; the same file run here meanwhile (a limit of ten
    // minutes: above the estimate, and far above what the tasks take)
    assert!(slurm.longest_estimate_minutes(&file) <= 10);
    let (array, printed) = slurm.submit_campaign(
        &file,
        &[
            "--tasks",
            "4",
            "--partition",
            &slurm.partition,
            "--time",
            "10",
            "--mem",
            "500M",
            "--account",
            "physics",
            "--sbatch",
            "--comment=rodpack-test",
            "--submit",
        ],
    );
    assert!(printed.contains("(4 array tasks over 4 packings)"), "{printed}");
    let local = dir.join("local");
    let here = slurm.rodpack(&["campaign", "run", file.to_str().unwrap(), "--store", local.to_str().unwrap(), "--threads", "1"]);
    assert!(here.status.success(), "{}", String::from_utf8_lossy(&here.stderr));
    slurm.wait_finished(array, Duration::from_secs(120));
    let job = String::from_utf8_lossy(&slurm.run("scontrol", &["show", "job", &format!("{array}_0")]).stdout).to_string();
    assert!(job.contains("Account=physics") && job.contains("Comment=rodpack-test"), "the directives reached Slurm:\n{job}");
    let mut finished: Vec<(u32, String)> =
        slurm.completions().into_iter().filter(|c| c.array_job == Some(array)).map(|c| (c.array_task.unwrap(), c.state)).collect();
    finished.sort();
    assert_eq!(finished, (0..4).map(|t| (t, "COMPLETED".to_string())).collect::<Vec<_>>(), "the completion log of job {array}");
    let jobs = jobs_of(&file);
    // each task ran its shard, a packing and its ramp, as the jobs' records say
    let shard_of = rodpack_campaign::run::shards(&jobs, 4);
    for task in 0..4 {
        let shard: Vec<&Job> = jobs.iter().zip(&shard_of).filter(|(_, &k)| k == task).map(|(j, _)| j).collect();
        assert_eq!(shard.len(), 2, "a packing and its ramp in shard {task}");
        for job in shard {
            assert_eq!(ran_in(&store, &job.id), Some((array, task as u64, 0)), "job {} of shard {task}", job.id);
        }
    }
    assert_eq!(job_states(&slurm, &file), counts(&[("done", 8)]));
    assert_computed_once(&store, &jobs);
    let expected = fingerprint(&local);
    let ramps_with_series = expected.iter().filter(|(k, _)| k.ends_with("/series/strain")).count();
    assert_eq!(ramps_with_series, 4, "every ramp has its series: {expected:?}");
    assert_eq!(fingerprint(&store), expected, "the array's store differs from the local run's");
    let again = slurm.rodpack(&["campaign", "slurm", file.to_str().unwrap(), "--tasks", "4", "--resubmit"]);
    assert!(String::from_utf8_lossy(&again.stdout).contains("nothing to resubmit"), "{}", String::from_utf8_lossy(&again.stdout));
    eprintln!("array of 4 tasks and the local run: {:.1} s", began.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(dir);
    let _ = std::fs::remove_dir_all(long.parent().unwrap());
}

#[test]
fn cancel_time_limit_and_node_failure_lose_nothing_and_a_resubmission_finishes_only_what_is_missing() {
    let Some(slurm) = Slurm::start("cancel_time_limit_and_node_failure") else { return };
    let began = Instant::now();
    let file = campaign("faults", FAULTS);
    let dir = file.parent().unwrap();
    let store = dir.join("store");
    let jobs = jobs_of(&file);
    let shard_of = rodpack_campaign::run::shards(&jobs, 2);
    let ramp = |shard: usize| jobs.iter().zip(&shard_of).find(|(j, &k)| j.kind() == JobKind::Ramp && k == shard).unwrap().0.id.clone();
    let (cancelled, limited) = (ramp(0), ramp(1));
    let log = |id: &str| job_log(&store, id);
    let task_log =
        |array: u64, task: u32| std::fs::read_to_string(store.join("slurm").join(format!("{array}_{task}.out"))).unwrap_or_default();
    let why = || format!("{}\n{}", status_text(&slurm, &file), slurm.logs());

    // 1. one-minute tasks (sbatch's --time over the script's, which is the plan's estimate at the pinned
    // calibration: what `campaign slurm` accepts), warned 30 s before the limit (checkpoints every 30 s);
    // task 1 runs into its limit, task 0 (with a longer one) is cancelled then
    let estimate = slurm.longest_estimate_minutes(&file).max(1).to_string();
    let written =
        slurm.rodpack(&["campaign", "slurm", file.to_str().unwrap(), "--tasks", "2", "--time", &estimate, "--checkpoint-seconds", "30"]);
    assert!(written.status.success(), "{}", String::from_utf8_lossy(&written.stderr));
    let first = slurm.sbatch(&store.join("slurm.sh"), &["--time=1"]);
    // task 0 gets a limit of its own, so that the warning of task 1's finds it running, to be cancelled
    slurm.run("scontrol", &["update", &format!("jobid={first}_0"), "timelimit=5"]);
    let script = std::fs::read_to_string(store.join("slurm.sh")).unwrap();
    assert!(script.contains("#SBATCH --signal=B:USR1@30\n") && script.contains("#SBATCH --open-mode=append\n"), "{script}");
    let sampled = format!("ramp {cancelled}: sample");
    wait_until("the ramp of task 0 runs", Duration::from_secs(90), || task_log(first, 0).contains(&sampled), why);
    std::thread::sleep(Duration::from_secs(2));
    // Slurm ids in the claims, and in the status
    let tasks = slurm.queued_tasks(first);
    let (_, job0, _, _) = *tasks.iter().find(|t| t.0 == 0).unwrap_or_else(|| panic!("task 0 of {first} is not queued: {tasks:?}"));
    let status = status_text(&slurm, &file);
    let claimed = status.lines().find(|l| l.starts_with(&cancelled)).unwrap_or("").to_string();
    assert!(
        claimed.contains("running") && claimed.contains(&format!("claimed by Slurm job {job0} (array task {first}_0) on node")),
        "{status}"
    );
    // cancelled once task 1 has its warning (or is gone): the ramp of task 0 has run as long meanwhile, and
    // the resubmission has that much less to do
    wait_until(
        "task 1 warned of its limit",
        Duration::from_secs(120),
        || task_log(first, 1).contains("SIGUSR1 (the time limit is near)") || !slurm.queued_tasks(first).iter().any(|t| t.0 == 1),
        why,
    );
    slurm.run("scancel", &[&format!("{first}_0")]);
    slurm.wait_finished(first, Duration::from_secs(120));
    let phase1 = began.elapsed();
    assert!(log(&cancelled).contains("stopped after a checkpoint"), "the cancelled ramp checkpointed on SIGTERM:\n{}", log(&cancelled));
    assert!(task_log(first, 0).contains("stopped by SIGTERM"), "{}", task_log(first, 0));
    let mut stops = vec![("scancel", stop_seconds(&task_log(first, 0), &cancelled, "SIGTERM"))];
    let limited_log = task_log(first, 1);
    assert!(
        limited_log.contains("SIGUSR1") && limited_log.contains("stopped by SIGUSR1"),
        "task 1 was warned of its limit and stopped:\n{limited_log}"
    );
    // the warning may come before the packing is done (then the ramp had not started): nothing to keep
    assert!(!log(&limited).contains("starting") || log(&limited).contains("stopped after a checkpoint"), "{}", log(&limited));
    if log(&limited).contains("starting") {
        stops.push(("time limit warning", stop_seconds(&limited_log, &limited, "SIGUSR1")));
    }
    let states: Vec<(u32, String)> =
        slurm.completions().into_iter().filter(|c| c.array_job == Some(first)).map(|c| (c.array_task.unwrap(), c.state)).collect();
    assert!(states.contains(&(0, "CANCELLED".into())) && states.iter().any(|(t, s)| *t == 1 && s != "COMPLETED"), "{states:?}");
    let expected = if log(&limited).contains("starting") {
        counts(&[("done", 2), ("interrupted", 2)])
    } else {
        counts(&[("done", 2), ("interrupted", 1), ("pending", 1)])
    };
    assert_eq!(job_states(&slurm, &file), expected, "{}", status_text(&slurm, &file));

    // 2. resubmitted with a longer limit: both shards again, each from its checkpoint; then the node goes
    // down under them: Slurm requeues the tasks (same job ids, restart count 1), which go on by themselves
    // (a limit far above the minute or so the rest takes, so that a busy machine does not reach it)
    assert!(slurm.longest_estimate_minutes(&file) <= 10);
    let (second, printed) = slurm.submit_campaign(&file, &["--tasks", "2", "--time", "10", "--checkpoint-seconds", "30", "--resubmit"]);
    assert!(printed.contains("(tasks 0,1)"), "{printed}");
    wait_until(
        "the cancelled ramp goes on from its checkpoint",
        Duration::from_secs(60),
        || log(&cancelled).contains("starting from its checkpoint"),
        why,
    );
    std::thread::sleep(Duration::from_secs(2));
    let node = slurm.node();
    slurm.run("scontrol", &["update", &format!("nodename={node}"), "state=down", "reason=rodpack-test"]);
    wait_until(
        "the task of the cancelled ramp requeued and running again",
        Duration::from_secs(90),
        || {
            slurm.queued_tasks(second).iter().any(|t| t.0 == 0 && t.2 == "RUNNING" && t.3 == 1)
                && log(&cancelled).matches("starting from its checkpoint").count() == 2
        },
        why,
    );
    // a claim of another host, from that task before its requeue, is stale; one from it now is live
    let other = campaign("claims", &FAULTS.replace("seed: [1, 2]", "seed: 3"));
    let packing = jobs_of(&other).into_iter().find(|j| j.kind() == JobKind::Packing).unwrap().id;
    let (_, job, _, _) = *slurm.queued_tasks(second).iter().find(|t| t.0 == 0).unwrap();
    let claim = other.parent().unwrap().join("store/jobs").join(format!("{packing}.claim"));
    std::fs::create_dir_all(claim.parent().unwrap()).unwrap();
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs();
    for (restarts, says) in [(0, "stale claim of Slurm job"), (1, "claimed by Slurm job")] {
        std::fs::write(
            &claim,
            format!("elsewhere 12345 {now} 1 slurm_job={job} restarts={restarts} array_job={second} array_task=0 node=elsewhere\n"),
        )
        .unwrap();
        let status = status_text(&slurm, &other);
        assert!(status.contains(says), "a claim of restart {restarts} while the task runs after restart 1: {status}");
    }
    slurm.wait_finished(second, Duration::from_secs(540));
    let states: Vec<(u32, String)> =
        slurm.completions().into_iter().filter(|c| c.array_job == Some(second)).map(|c| (c.array_task.unwrap(), c.state)).collect();
    assert!(states.contains(&(0, "NODE_FAIL".into())) && states.contains(&(0, "COMPLETED".into())), "{states:?}");
    // one log for both starts of the requeued task (--open-mode=append)
    let requeued = task_log(second, 0);
    assert!(requeued.contains("stopped by SIGTERM"), "{requeued}");
    // the requeued task (restart 1) finished the cancelled ramp; its packing was done by the first array
    assert_eq!(ran_in(&store, &cancelled), Some((second, 0, 1)), "{requeued}");
    let packing = jobs.iter().find(|j| j.id == cancelled).unwrap().depends_on.clone().unwrap();
    assert_eq!(ran_in(&store, &packing).map(|r| r.0), Some(first), "{requeued}");
    stops.push(("node failure", stop_seconds(&requeued, &cancelled, "SIGTERM")));
    // a stop loses at most one checkpoint interval: the checkpoint comes at the next sample, well within it
    for (what, seconds) in &stops {
        assert!(*seconds < 30.0, "{what}: the ramp stopped {seconds:.1} s after the signal, over the checkpoint interval of 30 s");
    }

    // 3. complete: every job done once, nothing left to submit
    assert_eq!(job_states(&slurm, &file), counts(&[("done", 4)]));
    assert_computed_once(&store, &jobs);
    for id in [&cancelled, &limited] {
        let f = hdf5::File::open(store.join("jobs").join(format!("{id}.h5"))).unwrap();
        let strain: Vec<f64> = f.dataset("series/strain").unwrap().read_raw().unwrap();
        // 60 linear samples and the logarithmic ones below them, the last at the final strain (to a step)
        assert!(
            strain.len() > 60 && (strain.last().unwrap() - FAULTS_FINAL_STRAIN).abs() < 1e-4,
            "ramp {id} sampled to its end: {strain:?}"
        );
    }
    let again = slurm.rodpack(&["campaign", "slurm", file.to_str().unwrap(), "--tasks", "2", "--resubmit"]);
    assert!(String::from_utf8_lossy(&again.stdout).contains("nothing to resubmit"), "{}", String::from_utf8_lossy(&again.stdout));
    let state = String::from_utf8_lossy(&slurm.run("sinfo", &["-h", "-N", "-o", "%t"]).stdout).trim().to_string();
    if state != "idle" {
        slurm.run("scontrol", &["update", &format!("nodename={node}"), "state=resume"]);
    }
    eprintln!(
        "faults: cancel and time limit {:.0} s, resubmission with a node failure {:.0} s; from signal to checkpoint: {stops:.1?} s",
        phase1.as_secs_f64(),
        (began.elapsed() - phase1).as_secs_f64()
    );
    let _ = std::fs::remove_dir_all(dir);
    let _ = std::fs::remove_dir_all(other.parent().unwrap());
}

/// A task whose job fails ends FAILED, not COMPLETED: the runner exits 2 when a job failed (the script
/// `exec`s it), so the cluster's records show what happened; its log names the failure.
#[test]
fn a_task_with_a_failed_job_is_failed_in_slurm() {
    let Some(slurm) = Slurm::start("a_task_with_a_failed_job_is_failed_in_slurm") else { return };
    // one of its ramps is refused for its time step, and so failed
    let file = campaign("failed", rodpack_testkit::ONE_UNSTABLE_RAMP);
    let store = file.parent().unwrap().join("store");
    let (array, _) = slurm.submit_campaign(&file, &["--tasks", "1", "--time", "10", "--submit"]);
    slurm.wait_finished(array, Duration::from_secs(300));
    let states: Vec<(u32, String)> =
        slurm.completions().into_iter().filter(|c| c.array_job == Some(array)).map(|c| (c.array_task.unwrap(), c.state)).collect();
    let log = std::fs::read_to_string(store.join("slurm").join(format!("{array}_0.out"))).unwrap_or_default();
    assert_eq!(states, [(0, "FAILED".to_string())], "{log}");
    assert!(log.contains("ERROR"), "the failure at error level: {log}");
    assert_eq!(job_states(&slurm, &file), counts(&[("done", 2), ("failed", 1)]), "{log}");
    for job in jobs_of(&file) {
        assert_eq!(ran_in(&store, &job.id), Some((array, 0, 0)), "job {}: {log}", job.id);
    }
    let _ = std::fs::remove_dir_all(file.parent().unwrap());
}
