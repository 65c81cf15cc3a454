//! The `rodpack` command line.
//!
//! `info` (version, backends, adapters), `bench neighbour|step` (neighbour-list build time; particle-steps
//! per second on the CPU and GPU backends), `stability` (the stability suite) and
//! `campaign plan|run|status|report|slurm|schema`.
//! Tables go to stdout; logs (`RUST_LOG`, default `info`) go to stderr.

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use rodpack_engine::cpu::cpu_model;
use rodpack_engine::prelude::*;
use std::time::Instant;

#[derive(Parser, Debug)]
#[command(name = "rodpack", version, about = "Simulations of sheared frictional spherocylinder packings", args_override_self = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Version, and the backends and devices this build can use.
    Info,
    /// Benchmarks: neighbour builds (CPU), particle-steps per second (CPU and GPU).
    #[command(subcommand)]
    Bench(Bench),
    /// Campaign files: plan, run, status, report, slurm, schema.
    #[command(subcommand)]
    Campaign(CampaignCommand),
    /// The stability suite: stiff and extreme requests, each finishing within the energy bound or refused
    /// up front (crates/protocols/src/stability.rs, docs/stability.md).
    Stability {
        /// Size: K times the rods (where a case has a packing) and K times the steps of the test size.
        #[arg(long, default_value_t = 1)]
        scale: usize,
        /// Backend: cpu or gpu.
        #[arg(long, default_value = "cpu")]
        backend: String,
    },
}

#[derive(Subcommand, Debug)]
enum CampaignCommand {
    /// Check a campaign file, expand its grids and print the jobs with their estimated cost. Nothing is computed.
    Plan {
        file: std::path::PathBuf,
        /// The same as JSON, for scripts.
        #[arg(long)]
        json: bool,
        /// Store folder, over the file's `store`.
        #[arg(long)]
        store: Option<std::path::PathBuf>,
    },
    /// Run every job that is not done (packings first) on the chosen backend; resumes interrupted ramps.
    Run {
        file: std::path::PathBuf,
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
        store: Option<std::path::PathBuf>,
        /// Backend, over the file's `backend`: auto, cpu or gpu.
        #[arg(long)]
        backend: Option<String>,
        /// Debug: accept fixed time steps above the stability limit (to see an unstable run caught; never for results).
        #[arg(long)]
        debug_unchecked_time_step: bool,
    },
    /// Write an sbatch array script whose tasks each run one shard of the campaign.
    Slurm {
        file: std::path::PathBuf,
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
        file: std::path::PathBuf,
        #[arg(long)]
        json: bool,
        /// Store folder, over the file's `store`.
        #[arg(long)]
        store: Option<std::path::PathBuf>,
    },
    /// Cost beside error indicators for every finished job; for jobs that differ only in numerical settings,
    /// the error of each against the most accurate one. Writes report.csv, report.png and report.h5 (linked
    /// from campaign.h5 as `report`) into the store.
    Report {
        file: std::path::PathBuf,
        /// Store folder, over the file's `store`.
        #[arg(long)]
        store: Option<std::path::PathBuf>,
        /// Skip the PNG (no Python needed).
        #[arg(long)]
        no_plot: bool,
    },
    /// Print the JSON Schema of campaign files (as checked in at schemas/campaign.schema.json).
    Schema,
}

#[derive(Subcommand, Debug)]
enum Bench {
    /// Neighbour-list build time against N, at a dilute and a dense volume fraction per aspect ratio.
    Neighbour(NeighbourArgs),
    /// Particle-steps per second of a relaxed packing under steady frictional shear.
    Step(StepArgs),
}

#[derive(Args, Debug)]
struct NeighbourArgs {
    /// Aspect ratios.
    #[arg(long, value_delimiter = ',', default_value = "10,40")]
    alpha: Vec<f64>,
    /// Numbers of rods.
    #[arg(long, value_delimiter = ',', default_value = "500,1000,2000,4000,8000,16000")]
    n: Vec<usize>,
    /// Dense volume fraction for each alpha, in the same order (default: 0.3 for alpha 10, 0.1 for alpha 40).
    #[arg(long, value_delimiter = ',')]
    dense_phi: Vec<f64>,
    /// Worker threads (0: rayon's default, all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Timed builds per case; the median is reported.
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

#[derive(Args, Debug)]
struct StepArgs {
    /// Cases to run, by aspect ratio: 10 (N = 2048 at phi 0.40) and 40 (phi 0.10, the smallest N the box admits).
    #[arg(long, value_delimiter = ',', default_value = "10,40")]
    alpha: Vec<f64>,
    /// Thread counts to time (CPU backend).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
    /// Backends to time, in the same run: cpu, gpu.
    #[arg(long, value_delimiter = ',', default_value = "cpu")]
    backend: Vec<String>,
    /// Numbers of rods (for alpha 40, the smallest N the box admits is used when one is too small).
    #[arg(long, value_delimiter = ',', default_value = "2048")]
    n: Vec<usize>,
    /// Timed steps per thread count.
    #[arg(long, default_value_t = 2000)]
    steps: u64,
    /// Untimed steps under shear before the timed ones.
    #[arg(long, default_value_t = 200)]
    warmup: u64,
    /// FIRE iteration limit of the preparation.
    #[arg(long, default_value_t = 20000)]
    max_iterations: u64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// Neighbour-list skin used by every benchmark (the engine's default).
const SKIN: f64 = 0.3;

fn main() {
    // the Vulkan loader wants a private runtime folder and complains on every adapter probe without one
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        use std::os::unix::fs::MetadataExt;
        let uid = std::fs::metadata("/proc/self").map(|m| m.uid()).unwrap_or(0);
        let dir = std::env::temp_dir().join(format!("rodpack-runtime-{uid}"));
        if std::fs::create_dir_all(&dir).is_ok() {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
            std::env::set_var("XDG_RUNTIME_DIR", &dir);
        }
    }
    if let Err(e) = run() {
        // the whole chain of causes on one line, without a backtrace
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run() -> Result<()> {
    quiet_on_broken_pipe();
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr());
    tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).with_ansi(ansi).init();
    let cli = Cli::parse();
    match cli.command {
        Command::Info => info(),
        Command::Bench(Bench::Neighbour(a)) => bench_neighbour(&a),
        Command::Bench(Bench::Step(a)) => bench_step(&a),
        Command::Stability { scale, backend } => stability(scale, &backend),
        Command::Campaign(CampaignCommand::Plan { file, json, store }) => campaign_plan(&file, json, store),
        Command::Campaign(CampaignCommand::Run {
            file,
            threads,
            workers,
            jobs,
            checkpoint_seconds,
            shard,
            store,
            backend,
            debug_unchecked_time_step,
        }) => {
            let mut campaign = rodpack_campaign::load::load(&file)?;
            campaign.store_override = store;
            use rodpack_campaign::spec::BackendChoice as Spec;
            use rodpack_engine::backend::BackendChoice;
            let choice = match backend.as_deref() {
                None => match campaign.spec.backend {
                    Spec::Auto => BackendChoice::Auto,
                    Spec::Cpu => BackendChoice::Cpu,
                    Spec::Gpu => BackendChoice::Gpu,
                },
                Some("auto") => BackendChoice::Auto,
                Some("cpu") => BackendChoice::Cpu,
                Some("gpu") => BackendChoice::Gpu,
                Some(other) => bail!("--backend {other}: accepted are auto, cpu and gpu"),
            };
            if choice == BackendChoice::Gpu {
                // refuse up front, with the adapters that exist, rather than fail every job
                rodpack_engine::gpu::GpuDevice::open(None)?;
            }
            tracing::info!("backend: {:?} (resolves to {:?} here)", choice, choice.resolve());
            let shard = shard.map(|s| parse_shard(&s)).transpose()?;
            let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            let flag = stop.clone();
            ctrlc::set_handler(move || {
                if flag.swap(true, std::sync::atomic::Ordering::Relaxed) {
                    std::process::exit(130);
                }
                eprintln!("stopping after the next checkpoint (Ctrl-C again to stop at once; the last checkpoint is kept)");
            })?;
            let opts = rodpack_campaign::run::RunOptions {
                threads,
                workers,
                checkpoint_seconds,
                only: jobs,
                stop_after_samples: None,
                shard,
                progress: Some(progress_sink(rodpack_campaign::jobs::expand(&campaign.spec).len())),
                stop: Some(stop),
                backend: choice,
                unchecked_time_step: debug_unchecked_time_step,
            };
            let s = rodpack_campaign::run::run(&campaign, &opts, &|line| tracing::info!("{line}"))?;
            println!("{} done, {} already done, {} failed; store {}", s.done, s.skipped, s.failed, campaign.store().display());
            Ok(())
        }
        Command::Campaign(CampaignCommand::Status { file, json, store }) => {
            let mut campaign = rodpack_campaign::load::load(&file)?;
            campaign.store_override = store;
            let rows = rodpack_campaign::status::status(&campaign)?;
            if json {
                let v: Vec<_> = rows
                    .iter()
                    .map(|(j, s, d)| serde_json::json!({"id": j.id, "kind": j.kind, "status": s.as_str(), "diagnosis": d}))
                    .collect();
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                for (j, s, d) in &rows {
                    println!("{:<16} {:<12} {:<8} {}", j.id, j.kind.to_string(), s.as_str(), d);
                }
                let count = |x: &str| rows.iter().filter(|r| r.1.as_str() == x).count();
                println!(
                    "\n{} done, {} running, {} failed, {} pending",
                    count("done"),
                    count("running"),
                    count("failed"),
                    count("pending")
                );
            }
            Ok(())
        }
        Command::Campaign(CampaignCommand::Slurm { file, tasks, time, cpus }) => {
            let campaign = rodpack_campaign::load::load(&file)?;
            let packings = rodpack_campaign::jobs::expand(&campaign.spec)
                .iter()
                .filter(|j| j.kind == rodpack_campaign::jobs::JobKind::Packing)
                .count();
            let tasks = tasks.unwrap_or(packings).clamp(1, packings.max(1));
            let store = campaign.store();
            std::fs::create_dir_all(&store)?;
            let script = store.join("slurm.sh");
            let file_abs = std::fs::canonicalize(&file)?;
            let exe = std::env::current_exe()?;
            std::fs::write(
                &script,
                format!(
                    "#!/bin/bash\n#SBATCH --job-name=rodpack-{name}\n#SBATCH --array=0-{last}\n#SBATCH --cpus-per-task={cpus}\n#SBATCH --time={time}\n\
                     #SBATCH --output={store}/slurm-%A_%a.out\n\n# Written by `rodpack campaign slurm`: each task runs one shard (a packing and its jobs stay together).\n\
                     # Submit with `sbatch {script}`; run it again after a time limit and finished jobs are skipped.\n\
                     exec {exe} campaign run {file} --shard \"$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT\" --threads \"$SLURM_CPUS_PER_TASK\"\n",
                    name = campaign.spec.name,
                    last = tasks - 1,
                    store = std::fs::canonicalize(&store)?.display(),
                    script = script.display(),
                    exe = exe.display(),
                    file = file_abs.display(),
                ),
            )?;
            println!("{} ({} array tasks over {} packings)", script.display(), tasks, packings);
            Ok(())
        }
        Command::Campaign(CampaignCommand::Report { file, store, no_plot }) => campaign_report(&file, store, no_plot),
        Command::Campaign(CampaignCommand::Schema) => {
            print!("{}", rodpack_campaign::campaign_schema());
            Ok(())
        }
    }
}

/// Progress of running jobs: a bar per job on a terminal (samples, strain, steps per second, ETA);
/// elsewhere a log line per job at most every 30 s.
fn progress_sink(total_jobs: usize) -> rodpack_campaign::run::ProgressSink {
    use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex};
    if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        let multi = MultiProgress::new();
        let campaign = multi.add(ProgressBar::new(total_jobs as u64));
        campaign.set_style(
            ProgressStyle::with_template("{prefix:28} [{bar:30}] {pos}/{len} jobs finished here, {elapsed}")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        campaign.set_prefix("campaign");
        let bars: Mutex<HashMap<String, ProgressBar>> = Mutex::new(HashMap::new());
        let style = ProgressStyle::with_template("{prefix:28} [{bar:30}] {pos}/{len} samples {msg} ETA {eta}")
            .expect("a valid template")
            .progress_chars("=> ");
        Arc::new(move |p| {
            let mut bars = bars.lock().unwrap();
            if p.finished {
                if let Some(bar) = bars.remove(&p.id) {
                    bar.finish_and_clear();
                }
                campaign.inc(1);
                return;
            }
            let bar = bars.entry(p.id.clone()).or_insert_with(|| {
                let bar = multi.add(ProgressBar::new(p.samples_total as u64));
                bar.set_style(style.clone());
                bar.set_prefix(format!("{} {}", p.kind, p.id));
                bar
            });
            bar.set_length(p.samples_total as u64);
            bar.set_position(p.samples_done as u64);
            bar.set_message(format!("strain {:.3e}, {:.0} steps/s", p.strain, p.steps_per_second));
        })
    } else {
        let last: Mutex<HashMap<String, Instant>> = Mutex::new(HashMap::new());
        Arc::new(move |p| {
            if p.finished {
                return;
            }
            let mut last = last.lock().unwrap();
            let due = last.get(&p.id).is_none_or(|t| t.elapsed().as_secs_f64() >= 30.0) || p.samples_done == p.samples_total;
            if due {
                last.insert(p.id.clone(), Instant::now());
                tracing::info!(
                    "{} {}: sample {}/{}, strain {:.3e}, {:.0} steps/s",
                    p.kind,
                    p.id,
                    p.samples_done,
                    p.samples_total,
                    p.strain,
                    p.steps_per_second
                );
            }
        })
    }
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

fn campaign_plan(file: &std::path::Path, json: bool, store: Option<std::path::PathBuf>) -> Result<()> {
    let mut campaign = rodpack_campaign::load::load(file)?;
    campaign.store_override = store;
    let jobs = rodpack_campaign::jobs::expand(&campaign.spec);
    // statuses only where a store exists: plan computes and creates nothing
    let statuses = if campaign.store().join("jobs").exists() {
        rodpack_campaign::status::status(&campaign)?.into_iter().map(|(j, s, _)| (j.id, s.as_str().to_string())).collect()
    } else {
        Default::default()
    };
    let plan = rodpack_campaign::plan::plan(&jobs, rodpack_campaign::plan::calibrate(), &statuses);
    if json {
        println!("{}", serde_json::to_string_pretty(&plan)?);
    } else {
        println!("campaign {} ({}), store {}", campaign.spec.name, file.display(), campaign.store().display());
        print!("{}", plan.table());
    }
    Ok(())
}

fn stability(scale: usize, backend: &str) -> Result<()> {
    use rodpack_protocols::stability::{run_case, Outcome, BUDGET_BOUND, CASES};
    let gpu = match backend {
        "cpu" => false,
        "gpu" => {
            let g = rodpack_engine::gpu::GpuDevice::open(None)?;
            println!("gpu adapter: {} [{} {}]", g.adapter.name, g.adapter.backend, g.adapter.device_type);
            true
        }
        other => bail!("--backend {other}: accepted are cpu and gpu"),
    };
    print_machine();
    println!("stability suite at scale {scale} on the {backend} backend: a case passes when it finishes with |budget residual| <= {BUDGET_BOUND:e}");
    println!("(without a non-finite number) or is refused before its first step, as the case expects\n");
    println!(
        "{:<24} {:>7} {:>8} {:>8} {:>10} {:>9} {:>9} {:>8} {:>6}  what",
        "case", "expects", "outcome", "seconds", "residual", "overlap", "dt/limit", "strain", "pass"
    );
    let make = |c: Configuration| -> std::result::Result<Box<dyn Backend>, EngineError> {
        Ok(if gpu {
            Box::new(GpuBackend::new(c, ContactParameters::elastic(), GpuOptions::default())?)
        } else {
            Box::new(CpuBackend::new(c, ContactParameters::elastic(), CpuOptions::default())?)
        })
    };
    let mut failed = 0;
    for case in CASES {
        let t0 = Instant::now();
        let outcome = run_case(case, scale, &make);
        let seconds = t0.elapsed().as_secs_f64();
        let pass = outcome.passes(case.expect);
        failed += usize::from(!pass);
        let expects = format!("{:?}", case.expect).to_lowercase();
        match &outcome {
            Outcome::Finished { budget_residual, max_overlap_ratio, time_step_over_limit, final_strain, .. } => println!(
                "{:<24} {expects:>7} {:>8} {seconds:>8.2} {budget_residual:>10.2e} {max_overlap_ratio:>9.3} {time_step_over_limit:>9.3} {final_strain:>8.4} {:>6}  {}",
                case.name, "finished", if pass { "yes" } else { "NO" }, case.what
            ),
            Outcome::Refused(why) | Outcome::Failed(why) => {
                let word = if matches!(outcome, Outcome::Refused(_)) { "refused" } else { "failed" };
                println!("{:<24} {expects:>7} {word:>8} {seconds:>8.2} {:>10} {:>9} {:>9} {:>8} {:>6}  {}", case.name, "-", "-", "-", "-", if pass { "yes" } else { "NO" }, case.what);
                println!("{:<24}   why: {why}", "");
            }
        }
    }
    if failed > 0 {
        bail!("{failed} case(s) did not pass");
    }
    println!("\nall {} cases passed", CASES.len());
    Ok(())
}

fn campaign_report(file: &std::path::Path, store: Option<std::path::PathBuf>, no_plot: bool) -> Result<()> {
    use rodpack_campaign::report::{plot, Report};
    let mut campaign = rodpack_campaign::load::load(file)?;
    campaign.store_override = store;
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

/// `rodpack ... | head` closes stdout early: end quietly (as `cat` does, status 141) instead of panicking.
fn quiet_on_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let message =
            payload.downcast_ref::<String>().map(String::as_str).or_else(|| payload.downcast_ref::<&str>().copied()).unwrap_or("");
        if message.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info);
    }));
}

fn info() -> Result<()> {
    println!("rodpack {}", env!("CARGO_PKG_VERSION"));
    println!("backends:");
    println!("  cpu  f64 reference, rayon-parallel, deterministic");
    println!("       device:  {}", cpu_model());
    println!("       threads: {} (rayon default)", rayon::current_num_threads());
    println!("  gpu  f64 WGSL kernels through wgpu; needs an adapter with SHADER_F64");
    let adapters = rodpack_engine::gpu::adapters();
    if adapters.is_empty() {
        println!("       adapters: none found (for a software Vulkan adapter: apt-get install mesa-vulkan-drivers libvulkan1)");
    }
    for a in &adapters {
        println!(
            "       adapter: {} [{} {}] SHADER_F64 {}, {} storage buffers/stage, max binding {} MiB, workgroup x {}: {}",
            a.name,
            a.backend,
            a.device_type,
            if a.shader_f64 { "yes" } else { "no" },
            a.max_storage_buffers_per_stage,
            a.max_storage_buffer_binding_size >> 20,
            a.max_compute_workgroup_size_x,
            a.usable().err().map(|e| format!("not usable ({e})")).unwrap_or_else(|| "usable".into())
        );
    }
    println!("  auto resolves to: {:?}", rodpack_engine::backend::BackendChoice::Auto.resolve());
    Ok(())
}

fn print_machine() {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    println!("machine: {}, {} logical CPUs available, rayon default {} threads", cpu_model(), cores, rayon::current_num_threads());
}

/// CPU time that other processes used while a benchmark ran, from `/proc` (Linux; `None` elsewhere).
/// On a small machine a concurrent build or test run would otherwise silently slow the numbers down.
struct OtherLoad {
    start: Instant,
    busy: u64,
    own: u64,
}

impl OtherLoad {
    /// Clock ticks (USER_HZ, 100 per second on Linux) of all CPUs busy, and of this process.
    fn ticks() -> Option<(u64, u64)> {
        let stat = std::fs::read_to_string("/proc/stat").ok()?;
        let cpu: Vec<u64> = stat.lines().next()?.split_whitespace().skip(1).take(8).map(|v| v.parse().unwrap_or(0)).collect();
        let busy = cpu.iter().sum::<u64>() - cpu.get(3)? - cpu.get(4)?;
        let own = std::fs::read_to_string("/proc/self/stat").ok()?;
        let fields: Vec<u64> = own.rsplit_once(')')?.1.split_whitespace().skip(11).take(2).map(|v| v.parse().unwrap_or(0)).collect();
        Some((busy, fields.iter().sum()))
    }

    fn start() -> Option<Self> {
        let (busy, own) = Self::ticks()?;
        Some(OtherLoad { start: Instant::now(), busy, own })
    }

    /// Average number of cores kept busy by other processes since `start`.
    fn cores(&self) -> Option<f64> {
        let (busy, own) = Self::ticks()?;
        let other = (busy - self.busy).saturating_sub(own - self.own);
        Some(other as f64 / 100.0 / self.start.elapsed().as_secs_f64())
    }
}

fn fmt_other_load(load: &Option<OtherLoad>) -> String {
    match load.as_ref().and_then(OtherLoad::cores) {
        Some(c) => format!("{c:.2}"),
        None => "n/a".into(),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

/// Largest `phi`, rounded down to two significant digits, at which `random_configuration(n, alpha, phi)`
/// is accepted (the box rule), found by bisection against the engine itself.
fn largest_accepted_phi(n: usize, alpha: f64, seed: u64) -> Result<f64> {
    let ok = |phi: f64| random_configuration(n, alpha, phi, seed, SKIN).is_ok();
    let (mut lo, mut hi) = (1e-9, 0.999);
    if !ok(lo) {
        bail!("no volume fraction admits {n} rods of aspect ratio {alpha}");
    }
    if ok(hi) {
        return Ok(hi);
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if ok(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let unit = 10f64.powi(lo.log10().floor() as i32 - 1);
    let mut digits = (lo / unit).floor();
    let mut phi = digits * unit;
    while !ok(phi) && digits > 1.0 {
        digits -= 1.0;
        phi = digits * unit;
    }
    Ok(phi)
}

/// A volume fraction with at least two significant digits shown (`0.10`, `0.0063`).
fn fmt_phi(phi: f64) -> String {
    let decimals = (1 - phi.log10().floor() as i32).max(2) as usize;
    format!("{phi:.decimals$}")
}

fn default_dense_phi(alpha: f64) -> Option<f64> {
    if alpha == 10.0 {
        Some(0.3)
    } else if alpha == 40.0 {
        Some(0.1)
    } else {
        None
    }
}

fn bench_neighbour(a: &NeighbourArgs) -> Result<()> {
    if a.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    if !a.dense_phi.is_empty() && a.dense_phi.len() != a.alpha.len() {
        bail!("--dense-phi has {} values for {} values of --alpha", a.dense_phi.len(), a.alpha.len());
    }
    print_machine();
    let threads = if a.threads == 0 { rayon::current_num_threads() } else { a.threads };
    println!("bench neighbour: CPU backend, {threads} thread(s), skin {SKIN}, seed {}, median of {} builds", a.seed, a.repeats);
    println!("dilute phi: the largest phi (2 significant digits) at which N = 500 satisfies the box rule (edge >= 3 rod lengths)");
    println!();
    println!("{:>6} {:>8} {:>7} {:>9} {:>11} {:>13} {:>14}", "alpha", "phi", "N", "edge", "median_ms", "us/particle", "pairs/particle");
    let load = OtherLoad::start();
    for (k, &alpha) in a.alpha.iter().enumerate() {
        let dilute = largest_accepted_phi(500, alpha, a.seed)?;
        let dense = match a.dense_phi.get(k).copied().or_else(|| default_dense_phi(alpha)) {
            Some(p) => p,
            None => bail!("no default dense volume fraction for alpha = {alpha}; give --dense-phi"),
        };
        for phi in [dilute, dense] {
            let phi_s = fmt_phi(phi);
            for &n in &a.n {
                let configuration = match random_configuration(n, alpha, phi, a.seed, SKIN) {
                    Ok(c) => c,
                    Err(e) => {
                        println!("{alpha:>6} {phi_s:>8} {n:>7}   refused: {e}");
                        continue;
                    }
                };
                let edge = configuration.bx.lengths.x;
                let options = CpuOptions { threads: a.threads, skin: SKIN, ..Default::default() };
                let mut backend = CpuBackend::new(configuration, ContactParameters::elastic(), options)
                    .with_context(|| format!("alpha {alpha}, phi {phi}, N {n}"))?;
                let mut times = Vec::with_capacity(a.repeats);
                for _ in 0..a.repeats {
                    let t0 = Instant::now();
                    backend.rebuild_neighbour_list();
                    times.push(t0.elapsed().as_secs_f64());
                }
                let ms = median(times) * 1e3;
                let pairs = backend.neighbour_list().pair_count() as f64 / n as f64;
                println!("{alpha:>6} {phi_s:>8} {n:>7} {edge:>9.2} {ms:>11.3} {:>13.3} {pairs:>14.2}", ms * 1e3 / n as f64);
            }
        }
    }
    println!("other processes kept {} cores busy on average during this run (0.00: the machine was quiet)", fmt_other_load(&load));
    Ok(())
}

/// One case of the step benchmark.
struct StepCase {
    alpha: f64,
    phi: f64,
    n: usize,
    note: Option<String>,
}

/// The smallest N, a multiple of 64, that the box rule admits at `alpha, phi`.
fn smallest_fitting_n(alpha: f64, phi: f64, seed: u64, start: usize) -> Result<(usize, String)> {
    let mut n = start;
    let mut first_refusal = None;
    for _ in 0..20 {
        match random_configuration(n, alpha, phi, seed, SKIN) {
            Ok(_) => {
                let why = match first_refusal {
                    Some(msg) => format!("N = {start} refused ({msg}); using the smallest multiple of 64 that fits: N = {n}"),
                    None => format!("N = {n} fits"),
                };
                return Ok((n, why));
            }
            Err(e) => {
                let EngineError::BoxTooSmall { particles_needed, .. } = e else { return Err(e.into()) };
                first_refusal.get_or_insert_with(|| e.to_string());
                n = particles_needed.max(n + 1).div_ceil(64) * 64;
            }
        }
    }
    bail!("no N found that fits alpha {alpha} at phi {phi}")
}

fn bench_step(a: &StepArgs) -> Result<()> {
    if a.threads.is_empty() || a.threads.contains(&0) {
        bail!("--threads needs positive thread counts");
    }
    print_machine();
    for b in &a.backend {
        if b != "cpu" && b != "gpu" {
            bail!("--backend {b}: accepted are cpu and gpu");
        }
    }
    if a.backend.iter().any(|b| b == "gpu") {
        let gpu = rodpack_engine::gpu::GpuDevice::open(None)?;
        println!("gpu adapter: {} [{} {}], driver {}", gpu.adapter.name, gpu.adapter.backend, gpu.adapter.device_type, gpu.adapter.driver);
    }
    let mut cases = Vec::new();
    for &alpha in &a.alpha {
        for &n in &a.n {
            if alpha == 10.0 {
                cases.push(StepCase { alpha, phi: 0.40, n, note: None });
            } else if alpha == 40.0 {
                let (n, note) = smallest_fitting_n(alpha, 0.10, a.seed, n)?;
                cases.push(StepCase { alpha, phi: 0.10, n, note: Some(note) });
            } else {
                bail!("bench step has cases for alpha 10 and 40, not {alpha}");
            }
        }
    }
    let law = ContactParameters::standard(0.5);
    let rate = 1e-5;
    println!(
        "bench step: skin {SKIN}, seed {}, law standard(mu = 0.5) {:?}, drive steady rate {rate:e}, {} warm-up + {} timed steps",
        a.seed, law, a.warmup, a.steps
    );
    let fire = FireOptions { force_tolerance: 1e-6, max_iterations: a.max_iterations, ..Default::default() };
    for case in &cases {
        println!();
        println!("case alpha {} phi {} N {}", case.alpha, fmt_phi(case.phi), case.n);
        if let Some(note) = &case.note {
            println!("  {note}");
        }
        let configuration = random_configuration(case.n, case.alpha, case.phi, a.seed, SKIN)?;
        println!("  box edge {:.3}", configuration.bx.lengths.x);
        let prep_options = CpuOptions { threads: 0, skin: SKIN, ..Default::default() };
        let mut prep = CpuBackend::new(configuration.clone(), ContactParameters::elastic(), prep_options)?;
        tracing::info!(alpha = case.alpha, n = case.n, threads = prep.threads(), "FIRE preparation");
        let t0 = Instant::now();
        let report = prep.minimise(&fire);
        let fire_s = t0.elapsed().as_secs_f64();
        println!(
            "  FIRE (tolerance {:e}, max {} iterations, {} threads): {} iterations ({} neighbour builds) in {:.1} s, energy {:.6e}, max force {:.3e}, max torque/(l/2) {:.3e}: {}",
            fire.force_tolerance,
            fire.max_iterations,
            prep.threads(),
            report.iterations,
            prep.counters().neighbour_builds,
            fire_s,
            report.energy,
            report.max_force,
            report.max_torque_over_half_length,
            if report.converged {
                "converged".to_string()
            } else {
                format!("partially relaxed (not converged: {})", report.stop_reason.as_deref().unwrap_or("iteration limit"))
            }
        );
        let state = prep.export_state();
        drop(prep);
        println!(
            "  {:>7} {:>7} {:>12} {:>16} {:>15} {:>13} {:>13} {:>14}",
            "backend", "threads", "seconds", "particle-steps/s", "builds(timed)", "contacts/rod", "shear_stress", "host us/step"
        );
        let mut first_fingerprint: Option<String> = None;
        let mut identical = true;
        let mut runs: Vec<(&str, usize)> = Vec::new();
        for b in &a.backend {
            if b == "cpu" {
                runs.extend(a.threads.iter().map(|&t| ("cpu", t)));
            } else {
                runs.push(("gpu", 1));
            }
        }
        let mut reference: Option<(f64, f64)> = None;
        for &(kind, threads) in &runs {
            let options = CpuOptions { threads, skin: SKIN, ..Default::default() };
            let mut backend: Box<dyn Backend> = if kind == "gpu" {
                Box::new(GpuBackend::from_state(&state, GpuOptions { mirror: options, ..Default::default() })?)
            } else {
                Box::new(CpuBackend::from_state(&state, options)?)
            };
            backend.set_law(law)?;
            backend.set_drive(Drive::Steady { rate });
            backend.advance(a.warmup)?;
            let before = backend.counters();
            let host_before = backend.host_seconds();
            let load = OtherLoad::start();
            let t0 = Instant::now();
            backend.advance(a.steps)?;
            let seconds = t0.elapsed().as_secs_f64();
            let builds = backend.counters().neighbour_builds - before.neighbour_builds;
            let obs = backend.observe();
            let rate_ps = (case.n as f64 * a.steps as f64) / seconds;
            let host = backend
                .host_seconds()
                .map(|h| format!("{:.1}", (h - host_before.unwrap_or(0.0)) / a.steps as f64 * 1e6))
                .unwrap_or_else(|| "-".into());
            println!(
                "  {kind:>7} {threads:>7} {seconds:>12.3} {rate_ps:>16.4e} {builds:>15} {:>13.3} {:>13.5e} {host:>14} {:>10}",
                obs.contact_number,
                obs.shear_stress,
                fmt_other_load(&load)
            );
            match reference {
                None => reference = Some((rate_ps, obs.shear_stress)),
                Some((r0, s0)) => println!(
                    "  {:>7} speed {:.2}x the first row; shear stress differs from it by {:.1e} (relative)",
                    "",
                    rate_ps / r0,
                    ((obs.shear_stress - s0) / s0).abs()
                ),
            }
            if kind == "gpu" {
                continue;
            }
            // Bit-level fingerprint of the end state: the engine promises thread-count independence.
            let end = backend.export_state();
            let fingerprint = format!("{:?}{:?}{:?}", end.configuration.positions, end.velocities, end.angular_momenta);
            match &first_fingerprint {
                None => first_fingerprint = Some(fingerprint),
                Some(f) => identical &= *f == fingerprint,
            }
        }
        if a.threads.len() > 1 && a.backend.iter().any(|b| b == "cpu") {
            println!("  CPU end states bit-identical across thread counts: {}", if identical { "yes" } else { "NO" });
        }
        println!("  (other_load: cores kept busy by other processes during the timed steps; 0.00: the machine was quiet)");
    }
    Ok(())
}
