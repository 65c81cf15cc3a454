//! The Slurm array script of a campaign (`rodpack campaign slurm`): one array task per shard, each task
//! running `rodpack campaign run FILE --shard K/N`, so that a packing and its jobs stay on one task and a
//! resubmission after a time limit skips the finished jobs.

use crate::jobs::{expand, JobKind};
use crate::load::Campaign;
use std::path::{Path, PathBuf};

/// Everything the script says, as typed values.
#[derive(Clone, Debug, PartialEq)]
pub struct SlurmOptions {
    /// The campaign's name (the Slurm job is `rodpack-<name>`).
    pub name: String,
    /// Array tasks, at least 1: task ids `0..tasks`, each the shard of the same number.
    pub tasks: usize,
    /// CPUs per task, which the task's runner uses as its threads.
    pub cpus: usize,
    /// Wall time per task, as sbatch takes it (`24:00:00`).
    pub time: String,
    /// Store folder (absolute): the tasks' output files go there.
    pub store: PathBuf,
    /// Where the script is written (named in its comment, for `sbatch`).
    pub script: PathBuf,
    /// The `rodpack` executable the tasks run (absolute).
    pub exe: PathBuf,
    /// The campaign file (absolute).
    pub campaign_file: PathBuf,
}

/// The text of the sbatch script: the directives, then a single `exec` of the runner on this task's shard.
pub fn script(o: &SlurmOptions) -> String {
    format!(
        "#!/bin/bash\n\
         #SBATCH --job-name=rodpack-{name}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --time={time}\n\
         #SBATCH --output={store}/slurm-%A_%a.out\n\
         \n\
         # Written by `rodpack campaign slurm`: each task runs one shard (a packing and its jobs stay together).\n\
         # Submit with `sbatch {script}`; run it again after a time limit and finished jobs are skipped.\n\
         exec {exe} campaign run {file} --shard \"$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT\" --threads \"$SLURM_CPUS_PER_TASK\"\n",
        name = o.name,
        last = o.tasks.max(1) - 1,
        cpus = o.cpus,
        time = o.time,
        store = o.store.display(),
        script = o.script.display(),
        exe = o.exe.display(),
        file = o.campaign_file.display(),
    )
}

/// Array tasks for `packings` packings: the request (default one per packing), between 1 and the number of
/// packings (a shard holds whole packings, so more tasks would idle).
pub fn array_tasks(requested: Option<usize>, packings: usize) -> usize {
    requested.unwrap_or(packings).clamp(1, packings.max(1))
}

/// What [`write`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    pub script: PathBuf,
    pub tasks: usize,
    pub packings: usize,
}

/// Write `slurm.sh` into the campaign's store (created if needed) for tasks running `exe`.
pub fn write(campaign: &Campaign, tasks: Option<usize>, time: &str, cpus: usize, exe: &Path) -> std::io::Result<Written> {
    let packings = expand(&campaign.spec).iter().filter(|j| j.kind == JobKind::Packing).count();
    let tasks = array_tasks(tasks, packings);
    let store = campaign.store();
    std::fs::create_dir_all(&store)?;
    let path = store.join("slurm.sh");
    let options = SlurmOptions {
        name: campaign.spec.name.clone(),
        tasks,
        cpus,
        time: time.to_string(),
        store: std::fs::canonicalize(&store)?,
        script: path.clone(),
        exe: exe.to_path_buf(),
        campaign_file: std::fs::canonicalize(&campaign.path)?,
    };
    std::fs::write(&path, script(&options))?;
    Ok(Written { script: path, tasks, packings })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> SlurmOptions {
        SlurmOptions {
            name: "demo".into(),
            tasks: 3,
            cpus: 8,
            time: "02:00:00".into(),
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
    fn the_directives_carry_the_array_size_cpus_time_and_output() {
        let text = script(&options());
        assert!(text.starts_with("#!/bin/bash\n"));
        assert_eq!(directive(&text, "job-name"), ["rodpack-demo"]);
        assert_eq!(directive(&text, "array"), ["0-2"], "three tasks are ids 0, 1 and 2");
        assert_eq!(directive(&text, "cpus-per-task"), ["8"]);
        assert_eq!(directive(&text, "time"), ["02:00:00"]);
        assert_eq!(directive(&text, "output"), ["/data/runs/demo/slurm-%A_%a.out"]);
        assert!(text.contains("sbatch /data/runs/demo/slurm.sh"), "{text}");
    }

    #[test]
    fn the_one_command_runs_this_tasks_shard_with_its_cpus_after_every_directive() {
        let text = script(&options());
        let lines: Vec<&str> = text.lines().collect();
        let commands: Vec<&&str> = lines.iter().filter(|l| !l.starts_with('#') && !l.trim().is_empty()).collect();
        assert_eq!(
            commands,
            [&"exec /opt/bin/rodpack campaign run /data/demo.yaml --shard \"$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT\" --threads \"$SLURM_CPUS_PER_TASK\""]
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
}
