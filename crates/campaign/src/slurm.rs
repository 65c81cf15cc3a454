//! The Slurm array script of a campaign (`rodpack campaign slurm`): one array task per shard, each task
//! running `rodpack campaign run FILE --shard K/N`, so that a packing and its jobs stay on one task and a
//! resubmission after a time limit or a failure runs only what is missing.
//!
//! Here are the typed resources a task asks for ([`Resources`]: CPUs, wall time, partition, GRES, memory,
//! account, extra directives) and the script's text; what a partition can give, from `sinfo`, in
//! [`partition`]; the whole of `campaign slurm` (checked, written, submitted) in [`array`]; the task a
//! runner is, from the environment Slurm gives it, and whether a job still runs, from `squeue`, in
//! [`crate::slurm_task`].
//!
//! A task ends before its limit without losing work: the script asks for `--signal=B:USR1@N` (N from the
//! checkpoint interval, [`warning_seconds`]), on which the runner checkpoints its job at the next sample
//! and exits; the SIGTERM of `scancel` or of the limit itself does the same.

pub mod array;
pub mod partition;

use crate::execute::BatchSize;
use crate::jobs::{expand, JobKind};
use crate::load::Campaign;
use crate::plan::Plan;
use crate::store::{Status, Store, StoreError};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// A wall-time limit, as sbatch takes it (`--time`): whole minutes, as Slurm keeps it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum TimeLimit {
    Minutes(u64),
    /// `0`, `UNLIMITED` or `infinite`: no limit (the partition's own may still apply).
    Unlimited,
}

impl TimeLimit {
    pub fn seconds(self) -> Option<u64> {
        match self {
            TimeLimit::Minutes(m) => Some(m * 60),
            TimeLimit::Unlimited => None,
        }
    }
}

impl FromStr for TimeLimit {
    type Err = String;

    /// sbatch's forms: `M`, `M:S`, `H:M:S`, `D-H`, `D-H:M`, `D-H:M:S`; seconds round up to the minute,
    /// as Slurm rounds them (`0:30` is one minute).
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        if t == "0" || ["unlimited", "infinite"].contains(&t.to_ascii_lowercase().as_str()) {
            return Ok(TimeLimit::Unlimited);
        }
        let bad = || format!("time limit {s:?}: sbatch takes M, M:S, H:M:S, D-H, D-H:M or D-H:M:S (for example 90, 1:30:00, 2-00:00:00)");
        let number = |x: &str| x.parse::<u64>().map_err(|_| bad());
        let (days, clock) = match t.split_once('-') {
            Some((d, rest)) => (number(d)?, Some(rest)),
            None => (0, None),
        };
        let seconds = match clock {
            // D-H, D-H:M, D-H:M:S
            Some(rest) => {
                let p: Vec<&str> = rest.split(':').collect();
                if p.len() > 3 {
                    return Err(bad());
                }
                let part = |i: usize| p.get(i).map_or(Ok(0), |x| number(x));
                part(0)? * 3600 + part(1)? * 60 + part(2)?
            }
            // M, M:S, H:M:S
            None => {
                let p: Vec<u64> = t.split(':').map(number).collect::<Result<_, _>>()?;
                match p[..] {
                    [m] => m * 60,
                    [m, s] => m * 60 + s,
                    [h, m, s] => h * 3600 + m * 60 + s,
                    _ => return Err(bad()),
                }
            }
        };
        match (days * 86400 + seconds).div_ceil(60) {
            0 => Err(format!("time limit {s:?} is zero; for no limit say UNLIMITED")),
            minutes => Ok(TimeLimit::Minutes(minutes)),
        }
    }
}

impl fmt::Display for TimeLimit {
    /// `HH:MM:SS`, or `D-HH:MM:SS` from a day on.
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self {
            TimeLimit::Unlimited => write!(f, "UNLIMITED"),
            TimeLimit::Minutes(m) => {
                let (days, hours, minutes) = (m / 1440, m % 1440 / 60, m % 60);
                if days > 0 {
                    write!(f, "{days}-{hours:02}:{minutes:02}:00")
                } else {
                    write!(f, "{hours:02}:{minutes:02}:00")
                }
            }
        }
    }
}

/// Memory per node, as sbatch takes it (`--mem`: megabytes, or a number with K, M, G or T).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Memory {
    /// `0` asks for all the memory of the node.
    pub megabytes: u64,
}

impl FromStr for Memory {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim().to_ascii_uppercase();
        let t = t.strip_suffix('B').unwrap_or(&t);
        let (digits, unit) = match t.find(|c: char| !c.is_ascii_digit()) {
            Some(i) => t.split_at(i),
            None => (t, "M"),
        };
        let bad = || format!("memory {s:?}: sbatch takes megabytes or a number with K, M, G or T (for example 4000 or 4G)");
        let n: u64 = digits.parse().map_err(|_| bad())?;
        let megabytes = match unit {
            "K" => n.div_ceil(1024),
            "M" => n,
            "G" => n * 1024,
            "T" => n * 1024 * 1024,
            _ => return Err(bad()),
        };
        Ok(Memory { megabytes })
    }
}

impl fmt::Display for Memory {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self.megabytes {
            0 => write!(f, "0"),
            m if m % (1024 * 1024) == 0 => write!(f, "{}T", m / (1024 * 1024)),
            m if m % 1024 == 0 => write!(f, "{}G", m / 1024),
            m => write!(f, "{m}M"),
        }
    }
}

/// A generic resource per node (`--gres`): `gpu:1`, `gpu:a100:2`, `gpu` (one).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Gres {
    pub name: String,
    /// The type, where asked for (`a100` in `gpu:a100:2`).
    pub kind: Option<String>,
    pub count: u64,
}

impl FromStr for Gres {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("gres {s:?}: takes NAME[:TYPE][:COUNT], for example gpu:1 or gpu:a100:2 (one resource)");
        let p: Vec<&str> = s.trim().split(':').collect();
        if p.iter().any(|x| x.is_empty() || x.contains([',', ' '])) {
            return Err(bad());
        }
        let count = |x: &str| x.parse::<u64>().ok().filter(|&c| c > 0);
        let (name, kind, n) = match p[..] {
            [name] => (name, None, 1),
            [name, x] => match count(x) {
                Some(n) => (name, None, n),
                None => (name, Some(x), 1),
            },
            [name, kind, x] => (name, Some(kind), count(x).ok_or_else(bad)?),
            _ => return Err(bad()),
        };
        Ok(Gres { name: name.to_string(), kind: kind.map(str::to_string), count: n })
    }
}

impl fmt::Display for Gres {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match &self.kind {
            Some(kind) => write!(f, "{}:{kind}:{}", self.name, self.count),
            None => write!(f, "{}:{}", self.name, self.count),
        }
    }
}

/// The sbatch options the script sets itself or takes from a flag of its own: an extra directive may
/// not set them (which flag sets it, or that rodpack does).
const OWN_OPTIONS: [(&str, &str); 11] = [
    ("array", "--tasks (the shards are fixed by the script)"),
    ("cpus-per-task", "--cpus-per-task"),
    ("time", "--time"),
    ("partition", "--partition"),
    ("gres", "--gres"),
    ("mem", "--mem"),
    ("account", "--account"),
    ("job-name", "rodpack (rodpack-<campaign name>)"),
    ("output", "rodpack (the tasks' logs go to STORE/slurm)"),
    ("open-mode", "rodpack (append, so that a requeued task keeps its log)"),
    ("signal", "rodpack (from --checkpoint-seconds)"),
];

/// An extra `#SBATCH` line, as given (`--constraint=v100` or `#SBATCH --constraint=v100`): one long
/// option, not one the script sets itself.
pub fn extra_directive(line: &str) -> Result<String, String> {
    let d = line.trim().strip_prefix("#SBATCH").unwrap_or(line.trim()).trim();
    if d.contains('\n') || !d.starts_with("--") || d.len() == 2 {
        return Err(format!("sbatch directive {line:?}: give one long option, for example --constraint=v100 or --qos=long"));
    }
    let key = d[2..].split(['=', ' ']).next().unwrap_or("");
    if let Some((_, by)) = OWN_OPTIONS.iter().find(|(k, _)| *k == key) {
        return Err(format!("sbatch directive {line:?}: --{key} is set by {by}"));
    }
    Ok(d.to_string())
}

/// What each array task asks Slurm for.
#[derive(Clone, Debug, PartialEq)]
pub struct Resources {
    /// CPUs per task, which the task's runner uses as its threads.
    pub cpus_per_task: usize,
    pub time: TimeLimit,
    /// The cluster's default partition where `None`.
    pub partition: Option<String>,
    pub gres: Option<Gres>,
    pub mem: Option<Memory>,
    pub account: Option<String>,
    /// Further directives (from [`extra_directive`]), in order.
    pub extra: Vec<String>,
}

/// One CPU per task: the array's tasks are the parallelism, and any node can give one.
pub const DEFAULT_CPUS_PER_TASK: usize = 1;

impl Default for Resources {
    fn default() -> Self {
        Resources {
            cpus_per_task: DEFAULT_CPUS_PER_TASK,
            time: TimeLimit::Minutes(24 * 60),
            partition: None,
            gres: None,
            mem: None,
            account: None,
            extra: Vec::new(),
        }
    }
}

/// Everything the script says, as typed values.
#[derive(Clone, Debug, PartialEq)]
pub struct SlurmOptions {
    /// The campaign's name (the Slurm job is `rodpack-<name>`).
    pub name: String,
    /// Array tasks, at least 1: task ids `0..tasks`, each the shard of the same number out of `tasks`.
    pub tasks: usize,
    pub resources: Resources,
    /// Wall seconds between a ramp's checkpoints (`campaign run --checkpoint-seconds`).
    pub checkpoint_seconds: f64,
    /// The tasks' `campaign run --batch` (left out of the script at 1, the runner's default).
    pub batch: BatchSize,
    /// Store folder (absolute): the tasks run on it, and their logs go to its `slurm/`.
    pub store: PathBuf,
    /// Where the script is written (named in its comment, for `sbatch`).
    pub script: PathBuf,
    /// The `rodpack` executable the tasks run (absolute).
    pub exe: PathBuf,
    /// The campaign file (absolute).
    pub campaign_file: PathBuf,
}

/// How long before its limit a task is warned (`--signal=B:USR1@N`): one checkpoint interval, so that a
/// job whose samples come at least once an interval reaches a sample, and checkpoints, before the limit
/// (Slurm sends it up to a minute early); at most half the limit, so that a short task still works.
pub fn warning_seconds(checkpoint_seconds: f64, time: TimeLimit) -> u64 {
    // Slurm takes 0..=65535
    let n = (checkpoint_seconds.max(0.0).ceil() as u64).clamp(1, 65535);
    time.seconds().map_or(n, |limit| n.min(limit / 2).max(1))
}

/// The task log pattern: `STORE/slurm/JOB_TASK.out` (array job id, task id).
pub fn task_log_pattern(store: &Path) -> PathBuf {
    store.join("slurm").join("%A_%a.out")
}

/// The text of the sbatch script: the directives, then a single `exec` of the runner on this task's shard
/// (`exec`, so that the runner is the batch shell and gets the warning signal itself).
pub fn script(o: &SlurmOptions) -> String {
    let r = &o.resources;
    let mut directives = vec![
        format!("--job-name=rodpack-{}", o.name),
        format!("--array=0-{}", o.tasks.max(1) - 1),
        format!("--cpus-per-task={}", r.cpus_per_task),
        format!("--time={}", r.time),
    ];
    directives.extend(r.partition.iter().map(|p| format!("--partition={p}")));
    directives.extend(r.gres.iter().map(|g| format!("--gres={g}")));
    directives.extend(r.mem.iter().map(|m| format!("--mem={m}")));
    directives.extend(r.account.iter().map(|a| format!("--account={a}")));
    directives.extend([
        format!("--output={}", task_log_pattern(&o.store).display()),
        // a requeued task (node failure) writes to the same file: without append it would empty it
        "--open-mode=append".to_string(),
        format!("--signal=B:USR1@{}", warning_seconds(o.checkpoint_seconds, r.time)),
    ]);
    directives.extend(r.extra.iter().cloned());
    let mut text = String::from("#!/bin/bash\n");
    for d in &directives {
        text += &format!("#SBATCH {d}\n");
    }
    text += &format!(
        "\n\
         # Written by `rodpack campaign slurm`: each task runs one shard (a packing and its jobs stay together)\n\
         # and checkpoints its ramp on USR1 (the warning before the limit), on SIGTERM (scancel, the limit) and\n\
         # every {checkpoint} s. Submit with `sbatch {script}`; submit it again (or `rodpack campaign slurm FILE\n\
         # --resubmit`) after a time limit or a failure and only what is missing runs.\n\
         exec {exe} campaign run {file} --store {store} --shard \"$SLURM_ARRAY_TASK_ID/{tasks}\" --threads \"$SLURM_CPUS_PER_TASK\" --checkpoint-seconds {checkpoint}{batch}\n",
        checkpoint = o.checkpoint_seconds,
        batch = if o.batch == BatchSize::Fixed(1) { String::new() } else { format!(" --batch {}", o.batch) },
        script = o.script.display(),
        exe = o.exe.display(),
        file = o.campaign_file.display(),
        store = o.store.display(),
        tasks = o.tasks.max(1),
    );
    text
}

/// Array tasks for `packings` packings: the request (default one per packing), between 1 and the number of
/// packings (a shard holds whole packings, so more tasks would idle).
pub fn array_tasks(requested: Option<usize>, packings: usize) -> usize {
    requested.unwrap_or(packings).clamp(1, packings.max(1))
}

/// The job a task must be able to finish within its limit that takes longest by the plan's estimate,
/// when the limit is shorter than that estimate (jobs done already do not count).
pub fn too_long_for(time: TimeLimit, plan: &Plan) -> Option<&crate::plan::PlannedJob> {
    let limit = time.seconds()? as f64;
    plan.jobs
        .iter()
        .filter(|j| j.status != Status::Done.as_str())
        .max_by(|a, b| a.estimated_seconds.total_cmp(&b.estimated_seconds))
        .filter(|j| j.estimated_seconds > limit)
}

/// The shards that still have work for a task out of `tasks`: a job not done, and no job of theirs held
/// by a live runner (that runner goes on with its shard).
pub fn shards_to_submit(campaign: &Campaign, tasks: usize) -> Result<Vec<usize>, StoreError> {
    let store = Store::open(&campaign.store())?;
    let jobs = expand(&campaign.spec);
    let (mut missing, mut held) = (Vec::new(), Vec::new());
    for (job, shard) in jobs.iter().zip(crate::run::shards(&jobs, tasks)) {
        if store.read_status(&job.id)?.0 == Status::Done {
            continue;
        }
        missing.push(shard);
        if crate::claim::holder(&store.jobs_dir(), &job.id).is_some_and(|h| !h.is_stale()) {
            held.push(shard);
        }
    }
    missing.retain(|k| !held.contains(k));
    missing.sort_unstable();
    missing.dedup();
    Ok(missing)
}

/// What [`write`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    pub script: PathBuf,
    pub tasks: usize,
    pub packings: usize,
}

/// Write `slurm.sh` into the campaign's store (created if needed, with `slurm/` for the tasks' logs) for
/// tasks running `exe`.
pub fn write(
    campaign: &Campaign,
    tasks: Option<usize>,
    resources: &Resources,
    checkpoint_seconds: f64,
    batch: BatchSize,
    exe: &Path,
) -> std::io::Result<Written> {
    let packings = expand(&campaign.spec).iter().filter(|j| j.kind() == JobKind::Packing).count();
    let tasks = array_tasks(tasks, packings);
    let store = campaign.store();
    // Slurm does not create the folder of --output: a task without it fails before it starts
    std::fs::create_dir_all(store.join("slurm"))?;
    let store = std::fs::canonicalize(&store)?;
    let path = store.join("slurm.sh");
    let options = SlurmOptions {
        name: campaign.spec.name.clone(),
        tasks,
        resources: resources.clone(),
        checkpoint_seconds,
        batch,
        store,
        script: path.clone(),
        exe: exe.to_path_buf(),
        campaign_file: std::fs::canonicalize(&campaign.path)?,
    };
    std::fs::write(&path, script(&options))?;
    Ok(Written { script: path, tasks, packings })
}

/// `sbatch ARGS SCRIPT`: what it printed on stdout, or why it refused (its stderr).
fn sbatch(args: &[String], script: &Path) -> Result<String, String> {
    let out = std::process::Command::new("sbatch")
        .args(args)
        .arg(script)
        .output()
        .map_err(|e| format!("sbatch cannot be run here ({e}): submit {} on the cluster", script.display()))?;
    if !out.status.success() {
        return Err(format!("sbatch refused {}: {}", script.display(), String::from_utf8_lossy(&out.stderr).trim()));
    }
    Ok(String::from_utf8_lossy(&out.stdout).to_string())
}

/// Ask the controller whether it would take `script` (`sbatch --test-only`: nothing is submitted); it
/// knows what `sinfo` does not say (accounts, QOS, limits of the cluster's own).
pub fn test_only(script: &Path) -> Result<(), String> {
    sbatch(&["--test-only".into()], script).map(|_| ())
}

/// Submit `script` (`sbatch --parsable`), only the array tasks `only` where given; returns the job id.
pub fn submit(script: &Path, only: Option<&[usize]>) -> Result<u64, String> {
    let mut args = vec!["--parsable".to_string()];
    if let Some(tasks) = only {
        // over the script's --array: the shard count stays the script's own
        args.push(format!("--array={}", tasks.iter().map(usize::to_string).collect::<Vec<_>>().join(",")));
    }
    let stdout = sbatch(&args, script)?;
    // `JOBID` or `JOBID;CLUSTER`
    stdout.trim().split(';').next().and_then(|id| id.parse().ok()).ok_or_else(|| format!("sbatch printed {stdout:?}, not a job id"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> SlurmOptions {
        SlurmOptions {
            name: "demo".into(),
            tasks: 3,
            resources: Resources { cpus_per_task: 8, time: "02:00:00".parse().unwrap(), ..Default::default() },
            checkpoint_seconds: 120.0,
            batch: BatchSize::Fixed(1),
            store: "/data/runs/demo".into(),
            script: "/data/runs/demo/slurm.sh".into(),
            exe: "/opt/bin/rodpack".into(),
            campaign_file: "/data/demo.yaml".into(),
        }
    }

    fn directive<'a>(text: &'a str, key: &str) -> Vec<&'a str> {
        text.lines().filter_map(|l| l.strip_prefix("#SBATCH ")).filter_map(|d| d.strip_prefix(&format!("--{key}="))).collect()
    }

    #[test]
    fn the_directives_carry_the_array_size_cpus_time_logs_and_warning() {
        let text = script(&options());
        assert!(text.starts_with("#!/bin/bash\n"));
        assert_eq!(directive(&text, "job-name"), ["rodpack-demo"]);
        assert_eq!(directive(&text, "array"), ["0-2"], "three tasks are ids 0, 1 and 2");
        assert_eq!(directive(&text, "cpus-per-task"), ["8"]);
        assert_eq!(directive(&text, "time"), ["02:00:00"]);
        assert_eq!(directive(&text, "output"), ["/data/runs/demo/slurm/%A_%a.out"]);
        assert_eq!(directive(&text, "open-mode"), ["append"]);
        assert_eq!(directive(&text, "signal"), ["B:USR1@120"], "warned one checkpoint interval before the limit");
        for absent in ["partition", "gres", "mem", "account"] {
            assert!(directive(&text, absent).is_empty(), "--{absent} only where asked for:\n{text}");
        }
        assert!(text.contains("sbatch /data/runs/demo/slurm.sh"), "{text}");
    }

    /// The tasks run `campaign run` with the batch size asked for; at 1 (the runner's default) the script
    /// does not say it.
    #[test]
    fn the_tasks_run_with_the_batch_size_asked_for() {
        let exec = |batch| {
            let text = script(&SlurmOptions { batch, ..options() });
            text.lines().find(|l| l.starts_with("exec ")).unwrap().to_string()
        };
        assert!(exec(BatchSize::Auto).ends_with(" --batch auto"), "{}", exec(BatchSize::Auto));
        assert!(exec(BatchSize::Fixed(8)).ends_with(" --batch 8"), "{}", exec(BatchSize::Fixed(8)));
        assert!(!exec(BatchSize::Fixed(1)).contains("--batch"), "{}", exec(BatchSize::Fixed(1)));
        // what the script says, the runner takes
        assert_eq!("auto".parse::<BatchSize>(), Ok(BatchSize::Auto));
        assert_eq!(BatchSize::Fixed(8).to_string().parse::<BatchSize>(), Ok(BatchSize::Fixed(8)));
    }

    #[test]
    fn the_resources_asked_for_become_directives_in_their_sbatch_form() {
        let resources = Resources {
            cpus_per_task: 2,
            time: "1-12".parse().unwrap(),
            partition: Some("gpu".into()),
            gres: Some("gpu:1".parse().unwrap()),
            mem: Some("16G".parse().unwrap()),
            account: Some("physics".into()),
            extra: vec![extra_directive("#SBATCH --constraint=v100").unwrap(), extra_directive("--qos=long").unwrap()],
        };
        let text = script(&SlurmOptions { resources, ..options() });
        assert_eq!(directive(&text, "time"), ["1-12:00:00"]);
        assert_eq!(directive(&text, "partition"), ["gpu"]);
        assert_eq!(directive(&text, "gres"), ["gpu:1"]);
        assert_eq!(directive(&text, "mem"), ["16G"]);
        assert_eq!(directive(&text, "account"), ["physics"]);
        assert_eq!(directive(&text, "constraint"), ["v100"]);
        assert_eq!(directive(&text, "qos"), ["long"]);
    }

    #[test]
    fn the_one_command_runs_this_tasks_shard_of_all_with_its_cpus_after_every_directive() {
        let text = script(&options());
        let lines: Vec<&str> = text.lines().collect();
        let commands: Vec<&&str> = lines.iter().filter(|l| !l.starts_with('#') && !l.trim().is_empty()).collect();
        // the shard count is the script's, not SLURM_ARRAY_TASK_COUNT: a resubmission of some tasks
        // (--array=1,2) still runs shards 1 and 2 of 3
        assert_eq!(
            commands,
            [&"exec /opt/bin/rodpack campaign run /data/demo.yaml --store /data/runs/demo --shard \"$SLURM_ARRAY_TASK_ID/3\" \
                --threads \"$SLURM_CPUS_PER_TASK\" --checkpoint-seconds 120"]
        );
        let first_command = lines.iter().position(|l| l.starts_with("exec ")).unwrap();
        assert!(
            lines.iter().rposition(|l| l.starts_with("#SBATCH")).unwrap() < first_command,
            "sbatch reads directives before the first command"
        );
    }

    #[test]
    fn one_task_per_packing_by_default_and_never_more_tasks_than_packings() {
        assert_eq!(array_tasks(None, 4), 4);
        assert_eq!(array_tasks(Some(2), 4), 2);
        assert_eq!(array_tasks(Some(9), 4), 4);
        assert_eq!(array_tasks(Some(0), 4), 1);
        assert_eq!(array_tasks(None, 0), 1);
        assert_eq!(directive(&script(&SlurmOptions { tasks: 1, ..options() }), "array"), ["0-0"]);
    }

    #[test]
    fn time_limits_parse_in_every_sbatch_form_to_whole_minutes() {
        let minutes = |s: &str| s.parse::<TimeLimit>().unwrap();
        assert_eq!(minutes("90"), TimeLimit::Minutes(90));
        assert_eq!(minutes("1:30"), TimeLimit::Minutes(2), "90 s round up to 2 min, as Slurm rounds");
        assert_eq!(minutes("0:30"), TimeLimit::Minutes(1));
        assert_eq!(minutes("2:00:00"), TimeLimit::Minutes(120));
        assert_eq!(minutes("1-0"), TimeLimit::Minutes(1440));
        assert_eq!(minutes("1-2:30"), TimeLimit::Minutes(1440 + 150));
        assert_eq!(minutes("1-2:30:01"), TimeLimit::Minutes(1440 + 151));
        for none in ["0", "UNLIMITED", "infinite"] {
            assert_eq!(minutes(none), TimeLimit::Unlimited);
        }
        for bad in ["", "1h", "1:2:3:4", "-1", "1-2:3:4:5", "0:00"] {
            assert!(bad.parse::<TimeLimit>().is_err(), "{bad:?} should be refused");
        }
        assert_eq!(minutes("1").to_string(), "00:01:00");
        assert_eq!(minutes("36:00:00").to_string(), "1-12:00:00");
        assert_eq!(minutes("36:00:00").seconds(), Some(36 * 3600));
    }

    #[test]
    fn memory_and_gres_parse_as_sbatch_takes_them() {
        let mb = |s: &str| s.parse::<Memory>().unwrap().megabytes;
        assert_eq!((mb("4000"), mb("4G"), mb("4gb"), mb("2048K"), mb("1T")), (4000, 4096, 4096, 2, 1 << 20));
        assert_eq!(Memory { megabytes: 4096 }.to_string(), "4G");
        assert_eq!(Memory { megabytes: 1500 }.to_string(), "1500M");
        assert!("4X".parse::<Memory>().is_err() && "G".parse::<Memory>().is_err());
        let gres = |s: &str| s.parse::<Gres>().unwrap();
        assert_eq!(gres("gpu:2"), Gres { name: "gpu".into(), kind: None, count: 2 });
        assert_eq!(gres("gpu"), Gres { name: "gpu".into(), kind: None, count: 1 });
        assert_eq!(gres("gpu:a100:2"), Gres { name: "gpu".into(), kind: Some("a100".into()), count: 2 });
        assert_eq!(gres("gpu:a100").to_string(), "gpu:a100:1");
        for bad in ["", "gpu:", "gpu:a100:0", "gpu:1,mps:10", "a:b:c:d"] {
            assert!(bad.parse::<Gres>().is_err(), "{bad:?} should be refused");
        }
    }

    #[test]
    fn extra_directives_are_one_option_and_not_one_the_script_sets() {
        assert_eq!(extra_directive("#SBATCH --qos=long").unwrap(), "--qos=long");
        assert_eq!(extra_directive("  --exclusive ").unwrap(), "--exclusive");
        let refused = extra_directive("--array=0-9").unwrap_err();
        assert!(refused.contains("--tasks"), "{refused}");
        assert!(extra_directive("--time 10").unwrap_err().contains("--time"));
        assert!(extra_directive("-c 4").is_err() && extra_directive("qos=long").is_err() && extra_directive("--a\n--b").is_err());
    }

    #[test]
    fn the_warning_is_one_checkpoint_interval_before_the_limit_and_at_most_half_of_it() {
        let limit = |s: &str| s.parse::<TimeLimit>().unwrap();
        assert_eq!(warning_seconds(120.0, limit("24:00:00")), 120);
        assert_eq!(warning_seconds(4.5, limit("24:00:00")), 5);
        assert_eq!(warning_seconds(0.0, limit("24:00:00")), 1, "Slurm takes no 0");
        assert_eq!(warning_seconds(120.0, limit("1")), 30, "a one-minute task is warned half way");
        assert_eq!(warning_seconds(1e9, TimeLimit::Unlimited), 65535);
    }
}
