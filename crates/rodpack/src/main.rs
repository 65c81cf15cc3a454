//! The `rodpack` command line.
//!
//! `info` (version, backends, adapters), `bench neighbour|step|prepare|modes` (neighbour-list build time;
//! particle-steps per second on the CPU and GPU backends; preparation; network modes), `stability` (the
//! stability suite) and
//! `campaign plan|run|status|report|figures|slurm|schema` and `export` (a job's configuration for OVITO and others).
//! Tables go to stdout; logs (`RUST_LOG`, default `info`) go to stderr.
//!
//! Each command family has its module: [`machine`] (`info`), [`bench`], [`stability`], [`campaign`]
//! (with [`progress`], what a user sees of running jobs), [`export`]. Each parses its flags and prints; the
//! work is the libraries': `rodpack-bench` measures (and hands over typed rows), `rodpack-campaign` plans,
//! runs (its summary names every job), reports and writes and submits Slurm arrays, `rodpack-protocols`
//! holds the stability suite.

mod bench;
mod campaign;
mod export;
mod machine;
mod progress;
mod stability;

use anyhow::Result;
use clap::{Parser, Subcommand};
use rodpack_engine::select::BackendChoice;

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
    /// Benchmarks: neighbour builds, particle-steps per second (CPU and GPU), preparation, network modes.
    #[command(subcommand)]
    Bench(bench::Bench),
    /// Campaign files: plan, run, status, report, figures, slurm, schema.
    #[command(subcommand)]
    Campaign(campaign::CampaignCommand),
    /// A job's configuration and contact network as extended XYZ or GSD (OVITO, ase, gsd).
    Export(export::ExportArgs),
    /// The stability suite: stiff and extreme requests, each finishing within the energy bound or refused
    /// up front (crates/protocols/src/stability.rs, docs/stability.md).
    Stability {
        /// Size: K times the rods (where a case has a packing) and K times the steps of the test size.
        #[arg(long, default_value_t = 1)]
        scale: usize,
        /// Backend: cpu or gpu.
        #[arg(long, default_value = "cpu")]
        backend: BackendChoice,
    },
}

fn main() {
    give_the_vulkan_loader_a_runtime_folder();
    if let Err(e) = run() {
        eprintln!("error: {}", one_line(&e));
        std::process::exit(campaign::exit::REFUSED);
    }
}

fn run() -> Result<()> {
    quiet_on_broken_pipe();
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr());
    tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).with_ansi(ansi).init();
    match Cli::parse().command {
        Command::Info => machine::info(),
        Command::Bench(b) => bench::run(&b),
        Command::Campaign(c) => campaign::run(c),
        Command::Export(a) => export::run(a),
        Command::Stability { scale, backend } => stability::run(scale, backend),
    }
}

/// The error and its chain of causes on one line, without a backtrace, each cause once: an error whose
/// message already holds its source's (thiserror's `{source}`) is not followed by that source again, so
/// an OS error is printed once, not as "(os error 2): ... (os error 2)".
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

/// The Vulkan loader wants a private runtime folder and complains on every adapter probe without one.
fn give_the_vulkan_loader_a_runtime_folder() {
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

#[cfg(test)]
mod tests {
    use super::one_line;

    #[test]
    fn an_os_error_is_printed_once_and_a_context_with_it() {
        let missing = rodpack_campaign::load::SpecError::Io { file: "typo.yaml".into(), source: std::io::Error::from_raw_os_error(2) };
        let line = one_line(&anyhow::Error::new(missing));
        assert_eq!(line.matches("(os error 2)").count(), 1, "{line}");
        assert!(line.starts_with("typo.yaml: cannot read: "), "{line}");
        let context = anyhow::Error::new(std::io::Error::from_raw_os_error(2)).context("writing report.csv");
        let line = one_line(&context);
        assert!(line.starts_with("writing report.csv: ") && line.contains("(os error 2)"), "{line}");
    }
}
