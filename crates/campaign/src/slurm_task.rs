//! The Slurm task a runner is, from the environment slurmd gives a job (`SLURM_JOB_ID`,
//! `SLURM_ARRAY_JOB_ID`, `SLURM_ARRAY_TASK_ID`, `SLURM_RESTART_COUNT`, `SLURMD_NODENAME`), as a claim
//! records it; and whether such a task still runs, from `squeue`: a job gone from the queue, or requeued
//! (pending again, or with a higher restart count: Slurm requeues a task whose node failed under the same
//! job id), no longer runs, whatever its node says.

use std::fmt;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SlurmTask {
    /// The job id of this task (each array task has one of its own).
    pub job: u64,
    pub array_job: Option<u64>,
    pub array_task: Option<u64>,
    /// How often Slurm requeued the job (0 at its first start).
    pub restarts: u64,
    pub node: Option<String>,
}

/// Whether a task still runs, as far as `squeue` tells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Liveness {
    Running,
    Ended,
    /// No `squeue` here, or no answer from the controller.
    Unknown,
}

/// The states of a job whose processes may still be at work (`squeue`'s long names).
const LIVE_STATES: [&str; 8] = ["RUNNING", "COMPLETING", "CONFIGURING", "SUSPENDED", "STOPPED", "SIGNALING", "STAGE_OUT", "RESIZING"];

impl SlurmTask {
    /// The task this process runs in; `None` outside a Slurm job.
    pub fn from_env() -> Option<SlurmTask> {
        SlurmTask::from_vars(|name| std::env::var(name).ok())
    }

    /// From the variables `var` gives (by their Slurm names).
    pub fn from_vars(var: impl Fn(&str) -> Option<String>) -> Option<SlurmTask> {
        let number = |name: &str| var(name).and_then(|v| v.trim().parse().ok());
        Some(SlurmTask {
            job: number("SLURM_JOB_ID")?,
            array_job: number("SLURM_ARRAY_JOB_ID"),
            array_task: number("SLURM_ARRAY_TASK_ID"),
            restarts: number("SLURM_RESTART_COUNT").unwrap_or(0),
            node: var("SLURMD_NODENAME").filter(|n| !n.is_empty() && !n.contains(char::is_whitespace)),
        })
    }

    /// As `key=value` words (one line of a claim file).
    pub fn words(&self) -> String {
        let mut w = format!("slurm_job={} restarts={}", self.job, self.restarts);
        if let (Some(job), Some(task)) = (self.array_job, self.array_task) {
            w += &format!(" array_job={job} array_task={task}");
        }
        if let Some(node) = &self.node {
            w += &format!(" node={node}");
        }
        w
    }

    /// From the `key=value` words of [`SlurmTask::words`] among others; `None` without `slurm_job`.
    pub fn from_words<'a>(words: impl Iterator<Item = &'a str>) -> Option<SlurmTask> {
        let pairs: Vec<(&str, &str)> = words.filter_map(|w| w.split_once('=')).collect();
        let get = |key: &str| pairs.iter().find(|(k, _)| *k == key).map(|(_, v)| *v);
        let number = |key: &str| get(key).and_then(|v| v.parse().ok());
        Some(SlurmTask {
            job: number("slurm_job")?,
            array_job: number("array_job"),
            array_task: number("array_task"),
            restarts: number("restarts").unwrap_or(0),
            node: get("node").map(str::to_string),
        })
    }

    /// Ask `squeue` whether this task still runs.
    pub fn liveness(&self) -> Liveness {
        let out = std::process::Command::new("squeue")
            .args(["-h", "-j", &self.job.to_string(), "-O", "State:40,RestartCnt:12"])
            .stdin(std::process::Stdio::null())
            .output();
        let Ok(out) = out else { return Liveness::Unknown };
        let stdout = String::from_utf8_lossy(&out.stdout);
        if out.status.success() {
            liveness_of(&stdout, self.restarts)
        } else if String::from_utf8_lossy(&out.stderr).contains("Invalid job id") {
            // purged from the controller (MinJobAge after its end)
            Liveness::Ended
        } else {
            Liveness::Unknown
        }
    }
}

/// What `squeue -h -j JOB -O State,RestartCnt` printed says of a task that started after `restarts`
/// requeues.
pub fn liveness_of(squeue: &str, restarts: u64) -> Liveness {
    let mut words = squeue.split_whitespace();
    let Some(state) = words.next() else { return Liveness::Ended };
    let now_restarts: u64 = words.next().and_then(|r| r.parse().ok()).unwrap_or(0);
    if LIVE_STATES.contains(&state) && now_restarts <= restarts {
        Liveness::Running
    } else {
        Liveness::Ended
    }
}

impl fmt::Display for SlurmTask {
    /// `Slurm job 45 (array task 42_3, restart 1) on node n1`
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "Slurm job {}", self.job)?;
        let mut about = Vec::new();
        if let (Some(job), Some(task)) = (self.array_job, self.array_task) {
            about.push(format!("array task {job}_{task}"));
        }
        if self.restarts > 0 {
            about.push(format!("restart {}", self.restarts));
        }
        if !about.is_empty() {
            write!(f, " ({})", about.join(", "))?;
        }
        if let Some(node) = &self.node {
            write!(f, " on node {node}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(vars: &[(&str, &str)]) -> Option<SlurmTask> {
        SlurmTask::from_vars(|name| vars.iter().find(|(k, _)| *k == name).map(|(_, v)| v.to_string()))
    }

    #[test]
    fn an_array_task_is_read_from_its_environment_and_round_trips_through_a_claim() {
        let task = env(&[
            ("SLURM_JOB_ID", "45"),
            ("SLURM_ARRAY_JOB_ID", "42"),
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_RESTART_COUNT", "1"),
            ("SLURMD_NODENAME", "n1"),
        ])
        .unwrap();
        assert_eq!(task, SlurmTask { job: 45, array_job: Some(42), array_task: Some(3), restarts: 1, node: Some("n1".into()) });
        assert_eq!(SlurmTask::from_words(task.words().split_whitespace()), Some(task.clone()));
        assert_eq!(task.to_string(), "Slurm job 45 (array task 42_3, restart 1) on node n1");
        // a plain job, first start
        let plain = env(&[("SLURM_JOB_ID", "7")]).unwrap();
        assert_eq!((plain.restarts, plain.array_task), (0, None));
        assert_eq!(plain.to_string(), "Slurm job 7");
        assert_eq!(SlurmTask::from_words(plain.words().split_whitespace()), Some(plain));
        assert_eq!(env(&[("SLURM_ARRAY_TASK_ID", "3")]), None, "outside a Slurm job");
        assert_eq!(SlurmTask::from_words("host 12 100 5".split_whitespace()), None, "a claim from before Slurm ids");
    }

    #[test]
    fn a_task_runs_while_squeue_shows_it_running_and_not_requeued() {
        assert_eq!(liveness_of("RUNNING      0\n", 0), Liveness::Running);
        assert_eq!(liveness_of("COMPLETING   1\n", 1), Liveness::Running, "its processes may still write");
        assert_eq!(liveness_of("", 0), Liveness::Ended, "gone from the queue");
        assert_eq!(liveness_of("PENDING      1\n", 0), Liveness::Ended, "requeued, waiting");
        assert_eq!(liveness_of("RUNNING      1\n", 0), Liveness::Ended, "requeued and started again: another process");
        assert_eq!(liveness_of("CANCELLED    0\n", 0), Liveness::Ended);
    }
}
