//! `rodpack campaign plan|run|status|report|figures|slurm|schema`: campaign files on the command line. The work is
//! in `rodpack-campaign`; here are the flags and what is printed.

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use rodpack_campaign::load::{load, Campaign};
use rodpack_campaign::slurm::{self, Gres, Memory, Resources, TimeLimit};
use rodpack_engine::select::BackendChoice;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::Arc;

#[derive(Subcommand, Debug)]
pub enum CampaignCommand {
    /// Check a campaign file, expand its grids and print the jobs with their estimated cost. Nothing is computed.
    Plan {
        /// The campaign file (YAML; `rodpack campaign schema` prints what it may hold).
        file: PathBuf,
        /// The same as JSON, for scripts.
        #[arg(long)]
        json: bool,
        /// Store folder, over the file's `store`.
        #[arg(long)]
        store: Option<PathBuf>,
        /// Debug: plan fixed time steps above every packing's stability limit, as `run` with the same switch runs them.
        #[arg(long)]
        debug_unchecked_time_step: bool,
    },
    /// Run every job that is not done (packings first; with --workers above 1, free workers take the shear
    /// jobs of made packings while a packing is being made) on the chosen backend; resumes interrupted runs.
    Run(RunArgs),
    /// Write STORE/slurm.sh, an sbatch array script whose tasks each run one shard of the campaign, checked
    /// against what the cluster's partition can give (where `sinfo` answers) and the plan's estimates;
    /// optionally submit it.
    Slurm(SlurmArgs),
    /// Every job with its varying parameters and state: pending, running (host, pid, progress and time left
    /// from its last checkpoint), interrupted, done (with its warnings), failed (why), corrupt (which file, what to do).
    Status {
        /// The campaign file (YAML; `rodpack campaign schema` prints what it may hold).
        file: PathBuf,
        /// The same as JSON, for scripts.
        #[arg(long)]
        json: bool,
        /// Store folder, over the file's `store`.
        #[arg(long)]
        store: Option<PathBuf>,
    },
    /// Cost beside error indicators for every finished job; for jobs that differ only in numerical settings,
    /// the error of each against the most accurate one. Writes report.csv, report.png and report.h5 (linked
    /// from campaign.h5 as `report`) into the store.
    Report {
        /// The campaign file (YAML; `rodpack campaign schema` prints what it may hold).
        file: PathBuf,
        /// Store folder, over the file's `store`.
        #[arg(long)]
        store: Option<PathBuf>,
        /// Skip the PNG (no Python needed).
        #[arg(long)]
        no_plot: bool,
    },
    /// Draw the paper's figures from whatever jobs the store holds: PNG, PDF and the data as CSV into
    /// `<store>/figures`, by the Python package (`python3 -m rodpack.figures`; `pip install ./python`).
    Figures {
        /// The campaign file (YAML; `rodpack campaign schema` prints what it may hold).
        file: PathBuf,
        /// Store folder, over the file's `store`.
        #[arg(long)]
        store: Option<PathBuf>,
        /// Folder for the figures (default `<store>/figures`).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print the JSON Schema of campaign files (as checked in at schemas/campaign.schema.json).
    Schema,
}

/// `rodpack campaign slurm`.
#[derive(Args, Debug)]
pub struct SlurmArgs {
    /// The campaign file (YAML; `rodpack campaign schema` prints what it may hold).
    file: PathBuf,
    /// Array tasks, each one shard (1 or more; default: one per packing, and never more than packings).
    #[arg(long, value_parser = at_least_one)]
    tasks: Option<usize>,
    /// Wall time per task, as sbatch takes it (90, 1:30:00, 2-00:00:00); refused when shorter than a job's estimate.
    #[arg(long, default_value = "24:00:00")]
    time: TimeLimit,
    /// CPUs per task: the task's runner threads.
    #[arg(long = "cpus-per-task", visible_alias = "cpus", default_value_t = slurm::DEFAULT_CPUS_PER_TASK)]
    cpus_per_task: usize,
    /// Partition (default: the cluster's default one).
    #[arg(long)]
    partition: Option<String>,
    /// A generic resource per task, such as gpu:1 (the campaign's backend says whether the GPU is used).
    #[arg(long)]
    gres: Option<Gres>,
    /// Memory per task, as sbatch takes it (4000 for megabytes, 4G).
    #[arg(long)]
    mem: Option<Memory>,
    /// Account charged for the tasks.
    #[arg(long)]
    account: Option<String>,
    /// A further `#SBATCH` line, such as --qos=long or --constraint=v100 (repeatable).
    #[arg(long = "sbatch", value_name = "OPTION", value_parser = slurm::extra_directive, allow_hyphen_values = true)]
    extra: Vec<String>,
    /// Wall seconds between the checkpoints of a ramp, an oscillation or a quasistatic run; the task is warned this long
    /// before its limit (USR1).
    #[arg(long, default_value_t = DEFAULT_CHECKPOINT_SECONDS)]
    checkpoint_seconds: f64,
    /// The tasks' `campaign run --batch`: on a GPU node, up to K ramps and oscillations of one packing as one
    /// batch of systems (K, or auto); the CPU runs every job alone.
    #[arg(long, default_value = "1", value_name = "K|auto")]
    batch: rodpack_campaign::run::BatchSize,
    /// Store folder, over the file's `store`.
    #[arg(long)]
    store: Option<PathBuf>,
    /// Submit the script (sbatch) and print the job id.
    #[arg(long)]
    submit: bool,
    /// Submit only the tasks whose shards have jobs not done and no live runner (after a time limit, a
    /// cancel, a failure).
    #[arg(long, conflicts_with = "submit")]
    resubmit: bool,
}

/// A count of 1 or more (`--workers`, `--tasks`): clap names the flag with the message.
fn at_least_one(s: &str) -> std::result::Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(0) => Err("0 would do nothing: give 1 or more".into()),
        Ok(n) => Ok(n),
        Err(_) => Err(format!("{s:?} is not a whole number: give 1 or more")),
    }
}

/// Wall seconds between the checkpoints of a ramp, an oscillation or a quasistatic run, by default.
const DEFAULT_CHECKPOINT_SECONDS: f64 = 120.0;

/// `rodpack campaign run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// The campaign file (YAML; `rodpack campaign schema` prints what it may hold).
    file: PathBuf,
    /// Threads in all (0: all cores), shared out between the workers.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Jobs run at the same time (1 or more).
    #[arg(long, default_value_t = 1, value_parser = at_least_one)]
    workers: usize,
    /// Run only these jobs: ids or unique beginnings of them, comma-separated (`campaign plan` lists them).
    /// A shear job's packing runs first where it is not done: it is part of the job.
    #[arg(long, value_delimiter = ',')]
    jobs: Vec<String>,
    /// Wall seconds between the checkpoints of a ramp, an oscillation or a quasistatic run (and on Ctrl-C).
    #[arg(long, default_value_t = DEFAULT_CHECKPOINT_SECONDS)]
    checkpoint_seconds: f64,
    /// `K/N`: run only shard K (from 0) of N; a packing and its jobs share a shard.
    #[arg(long)]
    shard: Option<String>,
    /// Store folder, over the file's `store`.
    #[arg(long)]
    store: Option<PathBuf>,
    /// Backend, over the file's `backend`: auto, cpu or gpu.
    #[arg(long)]
    backend: Option<BackendChoice>,
    /// Debug: accept fixed time steps above the stability limit (to see an unstable run caught; never for results).
    #[arg(long)]
    debug_unchecked_time_step: bool,
    /// On the GPU, run up to K ramps and oscillations of one packing as one batch of systems (one set of
    /// dispatches per step; each job's results are those it has alone): K, or auto for as many as the
    /// adapter's limits allow. A job that fails or finishes leaves the batch; the others go on. The CPU
    /// backend runs every job alone (as K = 1), saying so in the log.
    #[arg(long, default_value = "1", value_name = "K|auto")]
    batch: rodpack_campaign::run::BatchSize,
    /// Start again the jobs whose checkpoint another build wrote in a format this one does not read
    /// (without it they are left as their files hold them, counted as failed, for that build to finish).
    #[arg(long)]
    restart_unreadable: bool,
    /// At the end, what the run did as JSON on stdout, for scripts (instead of the line of counts): the ids
    /// done, already done, failed (with why), skipped (with why) and left to other runners, whether it
    /// was interrupted and by which signal, and the store.
    #[arg(long)]
    json: bool,
}

pub fn run(command: CampaignCommand) -> Result<()> {
    match command {
        CampaignCommand::Plan { file, json, store, debug_unchecked_time_step } => plan(&file, json, store, debug_unchecked_time_step),
        CampaignCommand::Run(args) => run_jobs(args),
        CampaignCommand::Status { file, json, store } => status(&file, json, store),
        CampaignCommand::Slurm(args) => slurm(args),
        CampaignCommand::Report { file, store, no_plot } => report(&file, store, no_plot),
        CampaignCommand::Figures { file, store, out } => figures(&file, store, out),
        CampaignCommand::Schema => {
            print!("{}", rodpack_campaign::campaign_schema());
            Ok(())
        }
    }
}

/// The campaign file, with `--store` over its `store`.
fn open(file: &Path, store: Option<PathBuf>) -> Result<Campaign> {
    let mut campaign = load(file)?;
    campaign.store_override = store;
    Ok(campaign)
}

/// The campaign file for a command that only reads its store (status, plan, report, figures), which
/// creates nothing: a `--store` that does not exist is an error naming it (a mistyped path would read as
/// a store where nothing has run), while the file's own store not existing yet means nothing has run.
fn open_to_read(file: &Path, store: Option<PathBuf>) -> Result<Campaign> {
    let campaign = open(file, store)?;
    if let Some(given) = campaign.store_override.as_ref().filter(|s| !s.is_dir()) {
        let own = Campaign { store_override: None, ..campaign.clone() }.store();
        bail!(
            "--store {}: no such store folder (nothing is created by this command); check the path, or leave --store out \
             to read the file's own store {} (`rodpack campaign run {} --store {}` makes a new one)",
            given.display(),
            own.display(),
            file.display(),
            given.display()
        );
    }
    Ok(campaign)
}

fn run_jobs(a: RunArgs) -> Result<()> {
    // first: until the handlers are in, SIGUSR1 and SIGTERM would end the process at once
    let stop = Arc::new(AtomicBool::new(false));
    let caught = stop_on_signals(stop.clone())?;
    let campaign = open(&a.file, a.store)?;
    let choice = a.backend.unwrap_or(campaign.spec.backend);
    // refuse up front, with the adapters that exist, rather than fail every job
    choice.check_available()?;
    tracing::info!("backend: {:?} (resolves to {:?} here)", choice, choice.resolve());
    let shard = a.shard.map(|s| parse_shard(&s)).transpose()?;
    let expansion = rodpack_campaign::jobs::expansion(&campaign.spec);
    // a job this machine cannot hold, or a step no packing allows, is refused before anything is allocated
    let plan = rodpack_campaign::plan::plan(&expansion, 1.0, &Default::default());
    let only = chosen_jobs(&a.jobs, &expansion.jobs, &a.file)?;
    refuse_what_cannot_run(&a.file, &expansion, &only, &plan, a.debug_unchecked_time_step)?;
    let jobs = expansion.jobs;
    let opts = rodpack_campaign::run::RunOptions {
        threads: a.threads,
        workers: a.workers,
        checkpoint_seconds: a.checkpoint_seconds,
        only,
        stop_after_samples: None,
        shard,
        progress: Some(crate::progress::sink(jobs.len())),
        stop: Some(stop.clone()),
        backend: choice,
        unchecked_time_step: a.debug_unchecked_time_step,
        batch: a.batch,
        restart_unreadable: a.restart_unreadable,
    };
    let s = rodpack_campaign::run::run(&campaign, &opts, &log_at_level)?;
    let signal = caught.load(Ordering::Relaxed);
    let stopped_by = (s.interrupted && signal != 0).then(|| signal_name(signal));
    if a.json {
        let mut summary = serde_json::to_value(&s)?;
        summary["store"] = campaign.store().display().to_string().into();
        summary["signal"] = stopped_by.into();
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{} done, {} already done, {} failed, {} skipped (packing below jamming); store {}",
            s.done.len(),
            s.already_done.len(),
            s.failed.len(),
            s.skipped.len(),
            campaign.store().display()
        );
        if let Some(name) = stopped_by {
            println!(
                "stopped by {name}: a running shear job or frictional packing kept its checkpoint, a packing starts over (a pressure search goes on from its checkpoint); run again (or resubmit) to finish"
            );
        }
    }
    if stopped_by.is_some() {
        std::process::exit(exit::INTERRUPTED + signal);
    }
    if !s.failed.is_empty() {
        let file = a.file.display();
        tracing::error!("{} jobs failed: `rodpack campaign status {file}` says why", s.failed.len());
        std::process::exit(exit::SOME_FAILED);
    }
    Ok(())
}

/// The exit status of `campaign run`, so that a batch system records what happened (a Slurm task that
/// ends with any but 0 is FAILED). Documented in the README and `schemas/results.md`. 0: nothing failed
/// and nothing was interrupted: every job the run could take is done (or skipped, its packing below
/// jamming); jobs held by another live runner are left to it.
pub mod exit {
    /// 1: refused, before any job ran (bad input, a missing backend, an unknown `--jobs` id) or when
    /// the store could not be written (the run stops; nothing finished is lost).
    pub const REFUSED: i32 = 1;
    /// 2: some jobs failed (each with its diagnosis in `campaign status`); the others ran.
    pub const SOME_FAILED: i32 = 2;
    /// 128 + the signal (130 Ctrl-C, 138 SIGUSR1, 143 SIGTERM): stopped by a signal after a checkpoint,
    /// as a shell reports a process the signal ended; the next run goes on from there.
    pub const INTERRUPTED: i32 = 128;
}

/// The runner's lines through `tracing`, at the level each has (failures at error, warnings at warn).
fn log_at_level(level: rodpack_campaign::run::Level, line: &str) {
    use rodpack_campaign::run::Level;
    match level {
        Level::ERROR => tracing::error!("{line}"),
        Level::WARN => tracing::warn!("{line}"),
        _ => tracing::info!("{line}"),
    }
}

/// The campaign's job ids that `--jobs` names (whole ids or unique beginnings); an error naming one that
/// names no job, or several.
fn chosen_jobs(wanted: &[String], jobs: &[rodpack_campaign::jobs::Job], file: &Path) -> Result<Vec<String>> {
    rodpack_campaign::ids::resolve(wanted, jobs.iter().map(|j| j.id.as_str())).map_err(|why| {
        let file = file.display();
        anyhow::anyhow!("--jobs {why} (every id of {file}: `rodpack campaign plan {file}` or `rodpack campaign status {file}`)")
    })
}

/// SIGINT (Ctrl-C), SIGTERM (scancel, a time limit) and SIGUSR1 (Slurm's warning before the limit, from
/// `--signal=B:USR1@N`) set `stop`: the running job checkpoints at its next sample and the run ends. A
/// second Ctrl-C ends it at once (the last checkpoint is kept); the other signals only repeat the request,
/// since Slurm sends SIGTERM after its warning and SIGKILL follows anyway. Returns the first signal caught
/// (0 until then).
fn stop_on_signals(stop: Arc<AtomicBool>) -> Result<Arc<AtomicI32>> {
    use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
    let caught = Arc::new(AtomicI32::new(0));
    let first = caught.clone();
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGUSR1]).context("installing the signal handlers")?;
    std::thread::spawn(move || {
        for signal in signals.forever() {
            if signal == SIGINT && stop.load(Ordering::Relaxed) {
                std::process::exit(128 + SIGINT);
            }
            stop.store(true, Ordering::Relaxed);
            let _ = first.compare_exchange(0, signal, Ordering::Relaxed, Ordering::Relaxed);
            // through the log, for its time stamp: the task log then shows how long the stop took
            match signal {
                SIGINT => tracing::warn!("stopping after the next checkpoint (Ctrl-C again to stop at once; the last checkpoint is kept)"),
                SIGUSR1 => tracing::warn!("SIGUSR1 (the time limit is near): stopping at the next sample, after a checkpoint"),
                _ => tracing::warn!("{}: stopping at the next sample, after a checkpoint (a packing's FIRE: at once)", signal_name(signal)),
            }
        }
    });
    Ok(caught)
}

fn signal_name(signal: i32) -> &'static str {
    use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
    match signal {
        SIGINT => "SIGINT",
        SIGTERM => "SIGTERM",
        SIGUSR1 => "SIGUSR1",
        _ => "a signal",
    }
}

fn status(file: &Path, json: bool, store: Option<PathBuf>) -> Result<()> {
    use rodpack_campaign::status::{statuses, summary};
    let campaign = open_to_read(file, store)?;
    let rows = statuses(&campaign)?;
    let others = rodpack_campaign::status::not_asked(&campaign);
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({"jobs": rows, "summary": summary(&rows), "not_asked": others}))?);
        return Ok(());
    }
    for r in &rows {
        let parameters = r.columns.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" ");
        let mut detail = Vec::new();
        if let Some(h) = &r.holder {
            detail.push(h.clone());
        }
        if let Some(p) = &r.progress {
            let eta = p.eta_seconds.map(|s| format!(", about {} left", rodpack_campaign::plan::human(s))).unwrap_or_default();
            detail.push(format!(
                "{:.0}% (sample {}/{}, strain {:.3e}) at the checkpoint of {}{eta}",
                100.0 * p.fraction,
                p.samples_done,
                p.samples_total,
                p.strain,
                p.checkpoint_at
            ));
        }
        if !r.warnings.is_empty() {
            detail.push(format!("warnings: {}", r.warnings.join("; ")));
        }
        if !r.note.is_empty() {
            detail.push(r.note.clone());
        }
        println!("{:<16} {:<11} {:<11} {:<28} {}", r.id, r.kind, r.state.as_str(), parameters, detail.join(" | "));
    }
    println!("\n{}", summary(&rows));
    if !others.is_empty() {
        println!("\nthe store also holds {} job files this file does not ask for (they stay; the index lists them):", others.len());
        for o in &others {
            let parameters = o.parameters.iter().map(|(k, v)| format!("{k}={}", v.plain())).collect::<Vec<_>>().join(" ");
            let asked = if o.campaigns.is_empty() {
                "asked for by a campaign file not recorded".to_string()
            } else {
                format!("asked for by {}", o.campaigns.join(", "))
            };
            println!("{:<16} {:<11} {:<11} {parameters} | {asked}", o.id, o.kind, o.state.as_str());
        }
    }
    Ok(())
}

fn slurm(a: SlurmArgs) -> Result<()> {
    use slurm::array::{make, ArrayRequest, Submit, Submitted};
    let campaign = open(&a.file, a.store)?;
    let request = ArrayRequest {
        tasks: a.tasks,
        resources: Resources {
            cpus_per_task: a.cpus_per_task,
            time: a.time,
            partition: a.partition,
            gres: a.gres,
            mem: a.mem,
            account: a.account,
            extra: a.extra,
        },
        checkpoint_seconds: a.checkpoint_seconds,
        batch: a.batch,
        exe: std::env::current_exe()?,
        submit: if a.resubmit {
            Submit::Missing
        } else if a.submit {
            Submit::All
        } else {
            Submit::No
        },
    };
    // an array whose every task would refuse its ramps is refused before anything is written or queued
    let expansion = rodpack_campaign::jobs::expansion(&campaign.spec);
    if let Some(why) = rodpack_campaign::plan::time_step_refused(&expansion.jobs, &[]) {
        bail!("{}: {why}", a.file.display());
    }
    if let Some(note) = rodpack_campaign::status::sharing_note(&campaign) {
        println!("{note}");
    }
    let array = make(&campaign, &request)?;
    match &array.partition {
        Some(name) => {
            let gres = request.resources.gres.as_ref().map(|g| format!(" and {g}")).unwrap_or_default();
            println!("partition {name}: a node can give {} CPUs per task{gres}", request.resources.cpus_per_task);
        }
        None => println!("no answer from sinfo here: the resources are not checked against the cluster"),
    }
    let (written, file) = (&array.written, a.file.display());
    println!("{} ({} array tasks over {} packings)", written.script.display(), written.tasks, written.packings);
    match array.submitted {
        Submitted::No => {}
        Submitted::NothingMissing => {
            println!("nothing to resubmit: every job is done or held by a live runner (`rodpack campaign status {file}`)")
        }
        Submitted::Job { job, only } => {
            let which = only
                .map(|s| format!("tasks {}", s.iter().map(usize::to_string).collect::<Vec<_>>().join(",")))
                .unwrap_or("all tasks".into());
            println!("submitted job {job} ({which}): `squeue -j {job}`, `rodpack campaign status {file}`");
        }
    }
    Ok(())
}

/// `K/N` with `0 <= K < N`.
fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let (k, n) = s.split_once('/').context("--shard takes K/N, for example 0/4")?;
    let (k, n): (usize, usize) = (k.trim().parse().context("shard K")?, n.trim().parse().context("shard N")?);
    if n == 0 || k >= n {
        bail!("--shard {s}: needs 0 <= K < N (shards count from 0, as Slurm array task ids from --array=0-(N-1))");
    }
    Ok((k, n))
}

/// Refuse, at `plan` and before a `run`, a campaign with a job that cannot run: one whose memory estimate
/// exceeds this machine's, or a ramp whose time step every packing refuses (unless `unchecked`, the debug
/// switch that lets such a step run).
fn refuse_what_cannot_run(
    file: &Path,
    expansion: &rodpack_campaign::jobs::Expansion,
    only: &[String],
    plan: &rodpack_campaign::plan::Plan,
    unchecked: bool,
) -> Result<()> {
    let memory = rodpack_campaign::plan::machine_memory().and_then(|m| plan.too_large_for(m));
    let step = if unchecked { None } else { rodpack_campaign::plan::time_step_refused(&expansion.jobs, only) };
    match memory.or(step) {
        Some(why) => bail!("{}: {why}", file.display()),
        None => Ok(()),
    }
}

fn plan(file: &Path, json: bool, store: Option<PathBuf>, unchecked: bool) -> Result<()> {
    let campaign = open_to_read(file, store)?;
    let expansion = rodpack_campaign::jobs::expansion(&campaign.spec);
    // statuses only where a store exists: plan computes and creates nothing
    let statuses = rodpack_campaign::status::by_id_where_stored(&campaign)?;
    let calibration = rodpack_campaign::calibration::calibration().map_err(anyhow::Error::msg)?;
    let plan = rodpack_campaign::plan::plan(&expansion, calibration.particle_steps_per_second, &statuses);
    refuse_what_cannot_run(file, &expansion, &[], &plan, unchecked)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&plan)?);
    } else {
        println!("campaign {} ({}), store {}", campaign.spec.name, file.display(), campaign.store().display());
        print!("{}", plan.table());
        println!("estimates at {:.3e} CPU particle-steps per second ({})", calibration.particle_steps_per_second, calibration.source);
        if let Some(note) = rodpack_campaign::status::sharing_note(&campaign) {
            println!("{note}");
        }
    }
    Ok(())
}

fn report(file: &Path, store: Option<PathBuf>, no_plot: bool) -> Result<()> {
    use rodpack_campaign::report::{plot, Report};
    let campaign = open_to_read(file, store)?;
    let root = campaign.store();
    if !root.join("jobs").exists() {
        bail!("{}: no store yet; run `rodpack campaign run {}` first", root.display(), file.display());
    }
    let jobs = rodpack_campaign::jobs::expand(&campaign.spec);
    let st = rodpack_campaign::store::Store::open(&root)?;
    let report = Report::of_store(&jobs, &st);
    println!("campaign {} ({}), store {}\n", campaign.spec.name, file.display(), root.display());
    print!("{}", report.table());
    let csv = root.join("report.csv");
    std::fs::write(&csv, report.csv()).with_context(|| format!("writing {}", csv.display()))?;
    report.write_h5(&st)?;
    st.rewrite_index(&campaign.spec.name, &campaign.text, &jobs.iter().map(|j| j.entry()).collect::<Vec<_>>())?;
    println!("\ntable as CSV: {}", csv.display());
    println!("the same numbers in {} (group `report`)", root.join("campaign.h5").display());
    let png = root.join("report.png");
    if no_plot {
        println!("no plot (--no-plot)");
    } else {
        match plot(&csv, &png) {
            Ok(()) => println!("plot of error against wall time: {}", png.display()),
            Err(why) => println!("no plot: {why}"),
        }
    }
    Ok(())
}

/// `rodpack campaign figures`: the figures are drawn in Python (python/rodpack/figures.py), one home for them.
fn figures(file: &Path, store: Option<PathBuf>, out: Option<PathBuf>) -> Result<()> {
    let campaign = open_to_read(file, store)?;
    let root = campaign.store();
    if !root.join("campaign.h5").exists() {
        bail!("{}: no store yet; run `rodpack campaign run {}` first", root.display(), file.display());
    }
    let out = out.unwrap_or_else(|| root.join("figures"));
    // the jobs this file asked for, where it has run on the store (a store shared with other files holds theirs too)
    let spec_hash = rodpack_campaign::jobs::short_hash(&campaign.text);
    let recorded = rodpack_campaign::store::Store::to_read(&root).campaigns().iter().any(|c| c.spec_hash == spec_hash);
    if !recorded {
        eprintln!("{}: this version of the file has not run on the store; the figures draw every job the store holds", file.display());
    }
    let run = std::process::Command::new("python3")
        .args(["-m", "rodpack.figures"])
        .arg(&root)
        .arg("--out")
        .arg(&out)
        .args(if recorded { vec!["--campaign".to_string(), spec_hash] } else { vec![] })
        .stdout(std::process::Stdio::inherit())
        .stderr(std::process::Stdio::piped())
        .output()
        .map_err(|e| anyhow::anyhow!("python3 not found ({e}): install Python 3, then the package with `pip install ./python`"))?;
    if !run.status.success() {
        let stderr = String::from_utf8_lossy(&run.stderr);
        eprint!("{stderr}");
        bail!("{}", figures_failure(&stderr));
    }
    Ok(())
}

/// What to tell the user when `python3 -m rodpack.figures` failed with this standard error.
fn figures_failure(stderr: &str) -> String {
    let last = stderr.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("").trim();
    if stderr.contains("No module named rodpack") || stderr.contains("No module named 'rodpack'") {
        "the Python package `rodpack` is not installed: run `pip install ./python` in the repository (scripts/setup does it), \
         or set PYTHONPATH to the repository's python/ folder"
            .to_string()
    } else if stderr.contains("No module named") {
        format!("{last}: the figures need numpy, h5py, matplotlib and pandas; `pip install ./python` installs them")
    } else {
        format!("python3 -m rodpack.figures failed: {last}")
    }
}

#[cfg(test)]
mod tests {
    use super::figures_failure;

    #[test]
    fn a_missing_package_or_dependency_is_named_with_the_fix() {
        let missing = "/usr/bin/python3: No module named rodpack.figures\n";
        assert!(figures_failure("/usr/bin/python3: Error while finding module specification for 'rodpack.figures' (ModuleNotFoundError: No module named 'rodpack')").contains("pip install ./python"));
        assert!(figures_failure(missing).contains("not installed"), "{}", figures_failure(missing));
        let pandas = "Traceback (most recent call last):\n  ...\nModuleNotFoundError: No module named 'pandas'\n";
        let why = figures_failure(pandas);
        assert!(why.contains("'pandas'") && why.contains("pip install ./python") && !why.contains("not installed"), "{why}");
        let other = figures_failure("Traceback ...\nValueError: bad store\n");
        assert_eq!(other, "python3 -m rodpack.figures failed: ValueError: bad store");
    }
}
