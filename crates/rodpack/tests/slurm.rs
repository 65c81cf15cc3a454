//! Campaigns on a real Slurm: a one-node cluster on localhost (`scripts/slurm-local`: munged, slurmctld and
//! slurmd of Debian's slurm-wlm) that each test starts and stops itself.
//!
//! The cluster runs wherever it can be installed and started (root, or sudo, with Debian's package archive:
//! CI). Where slurm-wlm and munge are missing and cannot be installed, a test says `SKIPPED` on the test
//! output (written past the harness's capture, so that it shows in `cargo test` without `--nocapture`)
//! and passes; `RODPACK_REQUIRE_SLURM=1` (set by `scripts/test`) makes that a failure. Any other failure
//! to start the cluster fails the test, with the daemons' logs.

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

    fn run(&self, program: &str, args: &[&str]) -> Output {
        let out = self.command(program).args(args).output().unwrap_or_else(|e| panic!("{program}: {e}"));
        assert!(out.status.success(), "{program} {args:?}: {}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
        out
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
    slurm.wait_finished(job, Duration::from_secs(60));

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
