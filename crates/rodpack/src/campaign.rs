//! `rodpack campaign plan|run|status|report|slurm|schema`: campaign files on the command line. The work is
//! in `rodpack-campaign`; here are the flags and what is printed.

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use rodpack_campaign::load::{load, Campaign};
use rodpack_engine::select::BackendChoice;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Subcommand, Debug)]
pub enum CampaignCommand {
    /// Check a campaign file, expand its grids and print the jobs with their estimated cost. Nothing is computed.
    Plan {
        file: PathBuf,
        /// The same as JSON, for scripts.
        #[arg(long)]
        json: bool,
        /// Store folder, over the file's `store`.
        #[arg(long)]
        store: Option<PathBuf>,
    },
    /// Run every job that is not done (packings first) on the chosen backend; resumes interrupted ramps.
    Run(RunArgs),
    /// Write an sbatch array script whose tasks each run one shard of the campaign.
    Slurm {
        file: PathBuf,
        /// Array tasks (default: one per packing).
        #[arg(long)]
        tasks: Option<usize>,
        /// Wall time per task, as sbatch takes it.
        #[arg(long, default_value = "24:00:00")]
        time: String,
        #[arg(long, default_value_t = 4)]
        cpus: usize,
    },
    /// Every job with its varying parameters and state: pending, running (host, pid, progress and time left
    /// from its last checkpoint), interrupted, done (with its warnings), failed (why), corrupt (which file, what to do).
    Status {
        file: PathBuf,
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
        file: PathBuf,
        /// Store folder, over the file's `store`.
        #[arg(long)]
        store: Option<PathBuf>,
        /// Skip the PNG (no Python needed).
        #[arg(long)]
        no_plot: bool,
    },
    /// Print the JSON Schema of campaign files (as checked in at schemas/campaign.schema.json).
    Schema,
}

/// `rodpack campaign run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    file: PathBuf,
    /// Threads in all (0: all cores), shared out between the workers.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Jobs run at the same time.
    #[arg(long, default_value_t = 1)]
    workers: usize,
    /// Run only these job ids.
    #[arg(long, value_delimiter = ',')]
    jobs: Vec<String>,
    /// Wall seconds between checkpoints of a ramp.
    #[arg(long, default_value_t = 120.0)]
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
}

pub fn run(command: CampaignCommand) -> Result<()> {
    match command {
        CampaignCommand::Plan { file, json, store } => plan(&file, json, store),
        CampaignCommand::Run(args) => run_jobs(args),
        CampaignCommand::Status { file, json, store } => status(&file, json, store),
        CampaignCommand::Slurm { file, tasks, time, cpus } => slurm(&file, tasks, &time, cpus),
        CampaignCommand::Report { file, store, no_plot } => report(&file, store, no_plot),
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

fn run_jobs(a: RunArgs) -> Result<()> {
    let campaign = open(&a.file, a.store)?;
    let choice = a.backend.unwrap_or(campaign.spec.backend);
    // refuse up front, with the adapters that exist, rather than fail every job
    choice.check_available()?;
    tracing::info!("backend: {:?} (resolves to {:?} here)", choice, choice.resolve());
    let shard = a.shard.map(|s| parse_shard(&s)).transpose()?;
    let jobs = rodpack_campaign::jobs::expand(&campaign.spec);
    check_job_ids(&a.jobs, &jobs, &a.file)?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::Relaxed) {
            std::process::exit(130);
        }
        eprintln!("stopping after the next checkpoint (Ctrl-C again to stop at once; the last checkpoint is kept)");
    })?;
    let opts = rodpack_campaign::run::RunOptions {
        threads: a.threads,
        workers: a.workers,
        checkpoint_seconds: a.checkpoint_seconds,
        only: a.jobs,
        stop_after_samples: None,
        shard,
        progress: Some(crate::progress::sink(jobs.len())),
        stop: Some(stop.clone()),
        backend: choice,
        unchecked_time_step: a.debug_unchecked_time_step,
    };
    let s = rodpack_campaign::run::run(&campaign, &opts, &|line| tracing::info!("{line}"))?;
    println!("{} done, {} already done, {} failed; store {}", s.done, s.skipped, s.failed, campaign.store().display());
    if s.interrupted || stop.load(Ordering::Relaxed) {
        // as a shell expects of a program stopped by Ctrl-C (128 + SIGINT)
        println!("interrupted: the jobs not finished keep their last checkpoint; run again to resume");
        std::process::exit(130);
    }
    Ok(())
}

/// Every `--jobs` id must be one of the campaign's; otherwise an error naming it, with the closest ids.
fn check_job_ids(wanted: &[String], jobs: &[rodpack_campaign::jobs::Job], file: &Path) -> Result<()> {
    for w in wanted {
        if jobs.iter().any(|j| &j.id == w) {
            continue;
        }
        // closest: the longest common beginning, then the most characters in common at the same places
        let score = |id: &str| {
            let prefix = id.chars().zip(w.chars()).take_while(|(a, b)| a == b).count();
            let same = id.chars().zip(w.chars()).filter(|(a, b)| a == b).count();
            (prefix, same)
        };
        let mut ids: Vec<&str> = jobs.iter().map(|j| j.id.as_str()).collect();
        ids.sort_by_key(|id| std::cmp::Reverse(score(id)));
        bail!(
            "--jobs {w}: no job of {} has this id; the closest are {} (every id: `rodpack campaign plan {}` or `rodpack campaign status {}`)",
            file.display(),
            ids.iter().take(3).copied().collect::<Vec<_>>().join(", "),
            file.display(),
            file.display()
        );
    }
    Ok(())
}

fn status(file: &Path, json: bool, store: Option<PathBuf>) -> Result<()> {
    use rodpack_campaign::status::{statuses, summary};
    let campaign = open(file, store)?;
    let rows = statuses(&campaign)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({"jobs": rows, "summary": summary(&rows)}))?);
        return Ok(());
    }
    for r in &rows {
        let parameters = r.parameters.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" ");
        let mut detail = Vec::new();
        if let Some(h) = &r.holder {
            detail.push(h.clone());
        }
        if let Some(p) = &r.progress {
            let eta = p.eta_seconds.map(|s| format!(", about {} left", human_seconds(s))).unwrap_or_default();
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
    Ok(())
}

/// `95 s`, `12 min`, `3.5 h`, `2.1 days`.
fn human_seconds(s: f64) -> String {
    match s {
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.0} min", s / 60.0),
        s if s < 172_800.0 => format!("{:.1} h", s / 3600.0),
        s => format!("{:.1} days", s / 86_400.0),
    }
}

fn slurm(file: &Path, tasks: Option<usize>, time: &str, cpus: usize) -> Result<()> {
    let campaign = load(file)?;
    let written = rodpack_campaign::slurm::write(&campaign, tasks, time, cpus, &std::env::current_exe()?)?;
    println!("{} ({} array tasks over {} packings)", written.script.display(), written.tasks, written.packings);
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

fn plan(file: &Path, json: bool, store: Option<PathBuf>) -> Result<()> {
    let campaign = open(file, store)?;
    let jobs = rodpack_campaign::jobs::expand(&campaign.spec);
    // statuses only where a store exists: plan computes and creates nothing
    let statuses = if campaign.store().join("jobs").exists() {
        rodpack_campaign::status::statuses(&campaign)?.into_iter().map(|s| (s.id, s.state.as_str().to_string())).collect()
    } else {
        Default::default()
    };
    let calibration = rodpack_campaign::calibration::calibration();
    let plan = rodpack_campaign::plan::plan(&jobs, calibration.particle_steps_per_second, &statuses);
    if json {
        println!("{}", serde_json::to_string_pretty(&plan)?);
    } else {
        println!("campaign {} ({}), store {}", campaign.spec.name, file.display(), campaign.store().display());
        print!("{}", plan.table());
        println!("estimates at {:.3e} CPU particle-steps per second ({})", calibration.particle_steps_per_second, calibration.source);
    }
    Ok(())
}

fn report(file: &Path, store: Option<PathBuf>, no_plot: bool) -> Result<()> {
    use rodpack_campaign::report::{plot, Report};
    let campaign = open(file, store)?;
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
    st.rewrite_index(&campaign.spec.name, &campaign.text, &jobs)?;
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
