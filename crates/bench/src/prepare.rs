//! `rodpack bench prepare`: wall time, CPU time, FIRE iterations and neighbour builds to a converged
//! frictionless packing, and the packing reached (`z`, pressure, rattlers), by the preparation protocol
//! the campaigns run (`rodpack_protocols::prepare::prepare_packing`).

use crate::other_load::OtherLoad;
use crate::Emit;
use anyhow::{bail, Context, Result};
use clap::Args;
use rodpack_engine::boundary::BoxRule;
use rodpack_engine::packing::smallest_admitted_even_n;
use rodpack_engine::prelude::*;
use rodpack_engine::select::backend_from_state;
use rodpack_protocols::prepare::{prepare_packing, PrepareResult, PrepareSpec, Start};
use rodpack_protocols::pressure_search::PressureTarget;
use std::time::Instant;

#[derive(Args, Debug, Clone)]
pub struct PrepareArgs {
    /// Cases as ALPHA:PHI (N: `--n` for alpha up to 10, else the smallest N the box rule admits).
    #[arg(long, value_delimiter = ',', default_value = "10:0.44,10:0.48,40:0.11,40:0.14")]
    pub case: Vec<String>,
    /// Number of rods where the box admits it; otherwise the smallest even N the box rule admits (what a
    /// campaign's `n: auto` takes).
    #[arg(long, default_value_t = 2300)]
    pub n: usize,
    /// The rods the box edge is checked against: longest_rods (the default) or small_rods.
    #[arg(long, default_value = "longest_rods")]
    pub box_rule: BoxRule,
    /// FIRE force tolerances (each a separate preparation).
    #[arg(long, value_delimiter = ',', default_value = "1e-6,1e-9")]
    pub tolerance: Vec<f64>,
    /// Start protocols: random (FIRE from uniformly random rods at the final phi: the campaigns' default),
    /// compress (random sequential addition at a low phi, then compression in steps with FIRE between them).
    #[arg(long, value_delimiter = ',', default_value = "random")]
    pub start: Vec<StartChoice>,
    /// Seeds (each a separate preparation).
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub seed: Vec<u64>,
    /// Wall seconds allowed per preparation; a case past it is reported as not converged, with its residual.
    #[arg(long, default_value_t = 1500.0)]
    pub time_limit: f64,
    /// Worker threads of the CPU backend (0: rayon's default, all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Backend: cpu or gpu.
    #[arg(long, default_value = "cpu")]
    pub backend: BackendChoice,
    /// The CPU pair pass's kernel: lanes or scalar (the same bits; to time one against the other).
    #[arg(long, default_value = "lanes")]
    pub kernel: crate::KernelChoice,
    /// FIRE settings other than the defaults, as KEY=VALUE (dt_start, dt_max, n_delay, f_inc, f_dec,
    /// alpha_start, f_alpha, skin, max_iterations, rotational_inertia, stall_iterations), to compare them.
    #[arg(long, value_delimiter = ',')]
    pub fire: Vec<String>,
    /// Report FIRE's progress (at most one line every this many seconds; 0: never).
    #[arg(long, default_value_t = 0.0)]
    pub trace_seconds: f64,
    /// Target pressures in `k_n/d` (each a separate preparation: a pressure search from the case's `phi`,
    /// as a campaign's `packing: { pressure: ... }`; default: the packing at the case's `phi`).
    #[arg(long, value_delimiter = ',')]
    pub pressure: Vec<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum StartChoice {
    Random,
    Compress,
}

impl StartChoice {
    pub fn start(self) -> Start {
        match self {
            StartChoice::Random => Start::Random,
            StartChoice::Compress => Start::default_compression(),
        }
    }
}

/// What the preparation benchmark finds, in order: the start, then per preparation its FIRE progress
/// (with `--trace-seconds`) and its row.
#[derive(Clone, Debug, PartialEq)]
pub enum PrepareLine {
    /// The settings are accepted; nothing is prepared yet.
    Start {
        /// Worker threads of the CPU backend.
        threads: usize,
        skin: f64,
    },
    /// Where a preparation's FIRE stands (`--trace-seconds`).
    Trace(Trace),
    Row(PrepareRow),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// Wall seconds since the preparation began.
    pub seconds: f64,
    pub protocol: &'static str,
    pub fire: FireProgress,
}

/// One preparation: its case and settings, its cost, and the packing it reached.
#[derive(Clone, Debug, PartialEq)]
pub struct PrepareRow {
    pub alpha: f64,
    pub phi: f64,
    pub n: usize,
    pub start: StartChoice,
    pub seed: u64,
    pub tolerance: f64,
    /// Wall seconds.
    pub seconds: f64,
    /// CPU seconds of this process (`None`: no `/proc`).
    pub cpu_seconds: Option<f64>,
    /// Cores kept busy by other processes meanwhile (`None`: no `/proc`).
    pub other_load: Option<f64>,
    pub neighbour_builds: u64,
    pub result: PrepareResult,
}

impl PrepareRow {
    /// The largest of FIRE's force and torque residuals at the end.
    pub fn residual(&self) -> f64 {
        self.result.fire.max_force.max(self.result.fire.max_torque_over_half_length)
    }
}

/// The default FIRE options with the `--fire` settings.
fn fire_options(settings: &[String]) -> Result<FireOptions> {
    let mut o = FireOptions::preparation();
    for s in settings {
        let (k, v) = s.split_once('=').with_context(|| format!("--fire {s}: expected KEY=VALUE, e.g. dt_max=1.0"))?;
        let x: f64 = v.trim().parse().with_context(|| format!("--fire {s}: {v:?} is not a number"))?;
        match k.trim() {
            "dt_start" => o.dt_start = x,
            "dt_max" => o.dt_max = x,
            "n_delay" => o.n_delay = x as u32,
            "f_inc" => o.f_inc = x,
            "f_dec" => o.f_dec = x,
            "alpha_start" => o.alpha_start = x,
            "f_alpha" => o.f_alpha = x,
            "skin" => o.skin = Some(x),
            "max_iterations" => o.max_iterations = x as u64,
            "rotational_inertia" => o.rotational_inertia = x,
            "stall_iterations" => o.stall_iterations = x as u64,
            other => bail!("--fire {s}: `{other}` is not a setting (dt_start, dt_max, n_delay, f_inc, f_dec, alpha_start, f_alpha, skin, max_iterations, rotational_inertia, stall_iterations)"),
        }
    }
    Ok(o)
}

fn parse_case(s: &str) -> Result<(f64, f64)> {
    let (a, p) = s.split_once(':').with_context(|| format!("--case {s}: expected ALPHA:PHI, e.g. 10:0.44"))?;
    let alpha = a.trim().parse().with_context(|| format!("--case {s}: alpha {a:?} is not a number"))?;
    let phi = p.trim().parse().with_context(|| format!("--case {s}: phi {p:?} is not a number"))?;
    Ok((alpha, phi))
}

/// Prepare every case, seed, start and tolerance of `a`, each row to `emit` as it is done.
pub fn run(a: &PrepareArgs, emit: Emit<PrepareLine>) -> Result<()> {
    if a.tolerance.is_empty() || a.tolerance.iter().any(|t| !(*t > 0.0)) {
        bail!("--tolerance needs positive values");
    }
    if !(a.time_limit > 0.0) {
        bail!("--time-limit must be positive seconds");
    }
    if a.backend == BackendChoice::Auto {
        bail!("--backend auto: accepted are cpu and gpu");
    }
    let skin = DEFAULT_SKIN;
    let fire_base = fire_options(&a.fire)?;
    emit(PrepareLine::Start { threads: crate::cpu_threads(a.threads), skin })?;
    let cpu = CpuOptions {
        threads: a.threads,
        numerics: NumericsOptions { skin, box_rule: a.box_rule, ..Default::default() },
        pair_kernel: a.kernel.into(),
    };
    for case in &a.case {
        let (alpha, phi) = parse_case(case)?;
        let n = smallest_admitted_even_n(alpha, phi, skin, a.box_rule, a.n)?;
        for &seed in &a.seed {
            for &start in &a.start {
                for &tolerance in &a.tolerance {
                    let targets: Vec<Option<PressureTarget>> =
                        if a.pressure.is_empty() { vec![None] } else { a.pressure.iter().map(|&p| Some(PressureTarget::new(p))).collect() };
                    for pressure in targets {
                        let fire = FireOptions { force_tolerance: tolerance, max_seconds: Some(a.time_limit), ..fire_base };
                        let spec = PrepareSpec {
                            fire,
                            start: start.start(),
                            box_rule: a.box_rule,
                            pressure,
                            ..PrepareSpec::new(n, alpha, phi, seed)
                        };
                        let row = prepare_one(a, &spec, start, cpu, emit)?;
                        emit(PrepareLine::Row(row))?;
                    }
                }
            }
        }
    }
    Ok(())
}

/// One preparation by `spec` (from `start`) on `a.backend`, timed, with its FIRE progress to `emit`
/// every `--trace-seconds`.
fn prepare_one(a: &PrepareArgs, spec: &PrepareSpec, start: StartChoice, cpu: CpuOptions, emit: Emit<PrepareLine>) -> Result<PrepareRow> {
    let initial = spec.initial_configuration()?;
    let load = OtherLoad::start();
    let t0 = Instant::now();
    let start_state = CpuBackend::new(initial, ContactParameters::elastic(), cpu)?.export_state();
    let mut b = backend_from_state(a.backend, &start_state, cpu)?;
    let builds0 = b.counters().neighbour_builds;
    let mut last_trace = None::<Instant>;
    let mut emitted = Ok(());
    let result = prepare_packing(&mut *b, spec, &mut |p| {
        let Some(fire) = p.minimisation else { return };
        if a.trace_seconds > 0.0 && emitted.is_ok() && last_trace.is_none_or(|t| t.elapsed().as_secs_f64() >= a.trace_seconds) {
            last_trace = Some(Instant::now());
            emitted = emit(PrepareLine::Trace(Trace { seconds: t0.elapsed().as_secs_f64(), protocol: p.protocol, fire }));
        }
    })?;
    emitted?;
    let seconds = t0.elapsed().as_secs_f64();
    Ok(PrepareRow {
        alpha: spec.alpha,
        phi: spec.phi,
        n: spec.n,
        start,
        seed: spec.seed,
        tolerance: spec.fire.force_tolerance,
        seconds,
        cpu_seconds: load.as_ref().and_then(OtherLoad::own_seconds),
        other_load: load.as_ref().and_then(OtherLoad::cores),
        neighbour_builds: b.counters().neighbour_builds - builds0,
        result,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `--pressure` makes one pressure search a target from the case's `phi`, each a row whose packing
    /// meets its target; without it the row is the packing at `phi`.
    #[test]
    fn each_target_pressure_is_a_search_of_its_own() {
        let args = |pressure: Vec<f64>| PrepareArgs {
            case: vec!["2:0.74".into()],
            n: 150,
            box_rule: BoxRule::LongestRods,
            tolerance: vec![1e-7],
            start: vec![StartChoice::Random],
            seed: vec![1],
            time_limit: 600.0,
            threads: 1,
            backend: BackendChoice::Cpu,
            kernel: crate::KernelChoice::Lanes,
            fire: vec![],
            trace_seconds: 0.0,
            pressure,
        };
        let rows = |a: &PrepareArgs| {
            let mut rows = Vec::new();
            run(a, &mut |line| {
                if let PrepareLine::Row(r) = line {
                    rows.push(r);
                }
                Ok(())
            })
            .unwrap();
            rows
        };
        let searched = rows(&args(vec![1e-3, 3e-4]));
        assert_eq!(searched.len(), 2);
        for (row, target) in searched.iter().zip([1e-3, 3e-4]) {
            let s = row.result.pressure_search.as_ref().expect("a search");
            assert!(s.converged && (s.target, row.phi) == (target, 0.74), "{s:?}");
            assert!((row.result.pressure / target - 1.0).abs() <= s.relative_tolerance, "{} against {target}", row.result.pressure);
        }
        let plain = rows(&args(vec![]));
        assert!(plain.len() == 1 && plain[0].result.pressure_search.is_none() && (plain[0].result.volume_fraction() - 0.74).abs() < 1e-12);
    }
}
