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
    /// Done, running, failed (with the diagnosis) and pending jobs.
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
        progress: Some(crate::progress::sink(rodpack_campaign::jobs::expand(&campaign.spec).len())),
        stop: Some(stop),
        backend: choice,
        unchecked_time_step: a.debug_unchecked_time_step,
    };
    let s = rodpack_campaign::run::run(&campaign, &opts, &|line| tracing::info!("{line}"))?;
    println!(
        "{} done, {} already done, {} skipped (packing below jamming), {} failed; store {}",
        s.done,
        s.already_done,
        s.below_jamming,
        s.failed,
        campaign.store().display()
    );
    Ok(())
}

fn status(file: &Path, json: bool, store: Option<PathBuf>) -> Result<()> {
    let campaign = open(file, store)?;
    let rows = rodpack_campaign::status::status(&campaign)?;
    if json {
        let v: Vec<_> =
            rows.iter().map(|(j, s, d)| serde_json::json!({"id": j.id, "kind": j.kind, "status": s.as_str(), "diagnosis": d})).collect();
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        for (j, s, d) in &rows {
            println!("{:<16} {:<12} {:<8} {}", j.id, j.kind.to_string(), s.as_str(), d);
        }
        let count = |x: &str| rows.iter().filter(|r| r.1.as_str() == x).count();
        println!(
            "\n{} done, {} running, {} failed, {} skipped, {} pending",
            count("done"),
            count("running"),
            count("failed"),
            count("skipped"),
            count("pending")
        );
    }
    Ok(())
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
    let expansion = rodpack_campaign::jobs::expansion(&campaign.spec);
    // statuses only where a store exists: plan computes and creates nothing
    let statuses = if campaign.store().join("jobs").exists() {
        rodpack_campaign::status::status(&campaign)?.into_iter().map(|(j, s, why)| (j.id, (s, why))).collect()
    } else {
        Default::default()
    };
    let plan = rodpack_campaign::plan::plan(&expansion, rodpack_campaign::plan::calibrate(), &statuses);
    if json {
        println!("{}", serde_json::to_string_pretty(&plan)?);
    } else {
        println!("campaign {} ({}), store {}", campaign.spec.name, file.display(), campaign.store().display());
        print!("{}", plan.table());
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
