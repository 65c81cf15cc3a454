//! What a job computes: one typed struct per kind, made by grid expansion ([`crate::jobs`]) and read by the
//! plan and the executor as it is. Its parameters as `key=value` pairs ([`JobSpec::parameters`]) are
//! derived from it, and are what the job's canonical text and id are made of (and the index's columns), so
//! the struct is the one place where a parameter is named.
//!
//! Keys added after the first stores stay out of the parameters at their defaults (`box_rule`, `start`,
//! `sampling`, `modulus_window`, the time-step rule, snapshots; a packing's `pressure`), so the jobs of existing stores keep their ids.

use crate::spec::{PackingStart, Precision};
use rodpack_engine::boundary::BoxRule;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::fire::FireOptions;
use rodpack_protocols::oscillate::OscillateSpec;
use rodpack_protocols::prepare::{PrepareSpec, Start};
use rodpack_protocols::pressure_search::PressureTarget;
use rodpack_protocols::quasistatic::{LogSteps, QuasistaticSpec};
use rodpack_protocols::ramp::RampSpec;
use rodpack_protocols::sampling::{strains_per_decade, StrainSampling};
pub use rodpack_protocols::time_step_rule::TimeStepRule;
use rodpack_store::Value;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;

/// What a job does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum JobKind {
    Packing,
    Ramp,
    Oscillate,
    Quasistatic,
}

impl fmt::Display for JobKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            JobKind::Packing => "packing",
            JobKind::Ramp => "ramp",
            JobKind::Oscillate => "oscillate",
            JobKind::Quasistatic => "quasistatic",
        })
    }
}

/// A job's protocol and its settings.
#[derive(Clone, Debug, PartialEq)]
pub enum JobSpec {
    Packing(PackingJob),
    Ramp(RampJob),
    Oscillate(OscillateJob),
    Quasistatic(QuasistaticJob),
}

/// Where a packing's FIRE starts.
#[derive(Clone, Debug, PartialEq)]
pub enum PackingOrigin {
    /// From a start made from `seed` (random, or compressed).
    Seeded { seed: u64, start: PackingStart },
    /// From the configuration of a file made elsewhere, by the SHA-256 of the file (`source_sha256`).
    Imported { sha256: String },
}

/// The name of an imported packing's parameter that holds its file's SHA-256.
pub const SOURCE_SHA256: &str = "source_sha256";

/// A packing relaxed by FIRE, its box checked by `box_rule`.
#[derive(Clone, Debug, PartialEq)]
pub struct PackingJob {
    pub n: usize,
    pub alpha: f64,
    pub phi: f64,
    pub origin: PackingOrigin,
    pub fire_tolerance: f64,
    pub box_rule: BoxRule,
    pub precision: Precision,
    /// A target pressure (`phi` is then the search's start); `None`: the packing at `phi`, and no
    /// parameters for it, so the ids of packings without one stand.
    pub pressure: Option<PackingPressure>,
}

/// A packing's target pressure, in `k_n/d`, and its relative tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackingPressure {
    pub pressure: f64,
    pub relative_tolerance: f64,
}

/// A ramp from the packing `packing` (its id).
#[derive(Clone, Debug, PartialEq)]
pub struct RampJob {
    pub packing: String,
    pub precision: Precision,
    pub law: ContactParameters,
    pub strain_rate: f64,
    pub final_strain: f64,
    /// `None`: the protocol's default sampling.
    pub sampling: Option<StrainSampling>,
    /// `None`: the law's default step. Settled when the run starts, on the packing's contact network.
    pub time_step: Option<TimeStepRule>,
    /// `None`: the protocol's default window.
    pub modulus_window: Option<(f64, f64)>,
    /// `None`: no snapshots.
    pub snapshots: Option<Snapshots>,
}

/// The strains at which a ramp keeps its configuration.
#[derive(Clone, Debug, PartialEq)]
pub enum Snapshots {
    /// `snapshots`: these strains, ascending, each once.
    At(Vec<f64>),
    /// `snapshots_per_decade`: this many a decade from the smallest sampled strain to the final one.
    PerDecade(u32),
}

/// An oscillation from the packing `packing`.
#[derive(Clone, Debug, PartialEq)]
pub struct OscillateJob {
    pub packing: String,
    pub precision: Precision,
    pub law: ContactParameters,
    pub amplitude: f64,
    pub strain_rate: f64,
    pub omega: Option<f64>,
    pub cycles: u32,
    pub samples_per_cycle: u32,
}

/// Quasistatic strain steps from the packing `packing`, relaxed to `fire_tolerance` (the packing's):
/// frictionless without a law, with its tangential springs carried under a frictional one.
#[derive(Clone, Debug, PartialEq)]
pub struct QuasistaticJob {
    pub packing: String,
    pub precision: Precision,
    /// `None`: the frictionless reference (no law parameters, so its ids are those of the first stores).
    pub law: Option<ContactParameters>,
    pub strain_step: f64,
    pub final_strain: f64,
    pub fire_tolerance: f64,
    /// Logarithmic increments (`None`: equal ones, and no parameters for them, so older ids stand).
    pub log_steps: Option<LogSteps>,
    /// Strain cycles after the start-up (`None`: none, and no parameter).
    pub cycles: Option<u32>,
}

/// A job's parameters as they are written: the canonical text, the index's columns, the job file.
#[derive(Default)]
struct Parameters(BTreeMap<String, Value>);

impl Parameters {
    fn real(&mut self, key: &str, v: f64) -> &mut Self {
        self.0.insert(key.to_string(), Value::Real(v));
        self
    }
    fn whole(&mut self, key: &str, v: u64) -> &mut Self {
        self.0.insert(key.to_string(), Value::Int(v));
        self
    }
    fn text(&mut self, key: &str, v: impl Into<String>) -> &mut Self {
        self.0.insert(key.to_string(), Value::Text(v.into()));
        self
    }
    fn precision(&mut self, p: Precision) -> &mut Self {
        self.text("precision", format!("{p:?}").to_lowercase())
    }
    /// Every coefficient of a shear job's law is a parameter of its own.
    fn law(&mut self, law: &ContactParameters) -> &mut Self {
        self.real("k_n", law.k_n).real("k_t", law.k_t).real("c_n", law.c_n).real("c_t", law.c_t).real("mu", law.mu)
    }
}

impl JobSpec {
    pub fn kind(&self) -> JobKind {
        match self {
            JobSpec::Packing(_) => JobKind::Packing,
            JobSpec::Ramp(_) => JobKind::Ramp,
            JobSpec::Oscillate(_) => JobKind::Oscillate,
            JobSpec::Quasistatic(_) => JobKind::Quasistatic,
        }
    }

    /// The parameters that make the job's identity, by name.
    pub fn parameters(&self) -> BTreeMap<String, Value> {
        let mut p = Parameters::default();
        match self {
            JobSpec::Packing(j) => {
                p.whole("n", j.n as u64).real("alpha", j.alpha).real("phi", j.phi).real("fire_tolerance", j.fire_tolerance);
                p.precision(j.precision);
                if j.box_rule != BoxRule::default() {
                    p.text("box_rule", j.box_rule.as_str());
                }
                if let Some(t) = j.pressure {
                    // not `pressure`: that is the packing's result, and a parameter of the same name would
                    // rename the result's column (`result_pressure`) in the analysts' table
                    p.real("pressure_target", t.pressure).real("pressure_tolerance", t.relative_tolerance);
                }
                match &j.origin {
                    PackingOrigin::Seeded { seed, start } => {
                        p.whole("seed", *seed);
                        if *start == PackingStart::Compress {
                            p.text("start", "compress");
                        }
                    }
                    PackingOrigin::Imported { sha256 } => {
                        p.text(SOURCE_SHA256, sha256.clone());
                    }
                }
            }
            JobSpec::Ramp(j) => {
                p.text("packing", j.packing.clone()).precision(j.precision).law(&j.law);
                p.real("strain_rate", j.strain_rate).real("final_strain", j.final_strain);
                if let Some(s) = j.sampling {
                    p.real("smallest_strain", s.smallest_strain).whole("per_decade", s.per_decade as u64).whole("linear", s.linear as u64);
                }
                if let Some(rule) = j.time_step {
                    let (key, v) = rule.key_and_value();
                    p.real(key, v);
                }
                if let Some((lo, hi)) = j.modulus_window {
                    p.real("modulus_window_lo", lo).real("modulus_window_hi", hi);
                }
                match &j.snapshots {
                    Some(Snapshots::At(strains)) => {
                        p.text("snapshots", strains.iter().map(|g| format!("{g:?}")).collect::<Vec<_>>().join(","));
                    }
                    Some(Snapshots::PerDecade(k)) => {
                        p.whole("snapshots_per_decade", *k as u64);
                    }
                    None => {}
                }
            }
            JobSpec::Oscillate(j) => {
                p.text("packing", j.packing.clone()).precision(j.precision).law(&j.law);
                p.real("amplitude", j.amplitude).real("strain_rate", j.strain_rate);
                p.whole("cycles", j.cycles as u64).whole("samples_per_cycle", j.samples_per_cycle as u64);
                if let Some(w) = j.omega {
                    p.real("omega", w);
                }
            }
            JobSpec::Quasistatic(j) => {
                p.text("packing", j.packing.clone()).precision(j.precision);
                if let Some(law) = &j.law {
                    p.law(law);
                }
                p.real("strain_step", j.strain_step).real("final_strain", j.final_strain).real("fire_tolerance", j.fire_tolerance);
                if let Some(l) = j.log_steps {
                    p.real("first_strain", l.first_strain).whole("strain_steps_per_decade", l.per_decade as u64);
                }
                if let Some(c) = j.cycles {
                    p.whole("cycles", c as u64);
                }
            }
        }
        p.0
    }

    /// The packing job, if this is one.
    pub fn packing(&self) -> Option<&PackingJob> {
        match self {
            JobSpec::Packing(p) => Some(p),
            _ => None,
        }
    }
}

impl PackingJob {
    /// The preparation this job runs (`seed` and `start` unused for an imported packing, which FIRE relaxes
    /// from its file's configuration).
    pub fn prepare_spec(&self) -> PrepareSpec {
        let (seed, start) = match self.origin {
            PackingOrigin::Seeded { seed, start: PackingStart::Random } => (seed, Start::Random),
            PackingOrigin::Seeded { seed, start: PackingStart::Compress } => (seed, Start::default_compression()),
            PackingOrigin::Imported { .. } => (0, Start::Random),
        };
        PrepareSpec {
            fire: FireOptions { force_tolerance: self.fire_tolerance, ..FireOptions::preparation() },
            start,
            box_rule: self.box_rule,
            pressure: self.pressure.map(|t| PressureTarget { relative_tolerance: t.relative_tolerance, ..PressureTarget::new(t.pressure) }),
            ..PrepareSpec::new(self.n, self.alpha, self.phi, seed)
        }
    }

    /// The SHA-256 of an imported packing's file (`None`: made from a seed).
    pub fn source_sha256(&self) -> Option<&str> {
        match &self.origin {
            PackingOrigin::Imported { sha256 } => Some(sha256),
            PackingOrigin::Seeded { .. } => None,
        }
    }
}

impl RampJob {
    /// The ramp this job runs; its step is settled when it starts (by [`RampJob::time_step`]).
    pub fn ramp_spec(&self) -> RampSpec {
        let spec = RampSpec::new(self.law, self.strain_rate, self.final_strain);
        RampSpec { sampling: self.sampling.unwrap_or(spec.sampling), modulus_window: self.modulus_window, ..spec }
    }

    /// The strains (ascending, from the start of the ramp) at which the configuration is kept.
    pub fn snapshot_strains(&self) -> Vec<f64> {
        match &self.snapshots {
            None => Vec::new(),
            Some(Snapshots::At(strains)) => strains.clone(),
            Some(Snapshots::PerDecade(k)) => strains_per_decade(self.ramp_spec().sampling.smallest_strain, self.final_strain, *k),
        }
    }
}

impl OscillateJob {
    pub fn oscillate_spec(&self) -> OscillateSpec {
        OscillateSpec {
            law: self.law,
            amplitude: self.amplitude,
            strain_rate: self.strain_rate,
            omega: self.omega,
            cycles: self.cycles,
            samples_per_cycle: self.samples_per_cycle,
            time_step: None,
        }
    }
}

impl QuasistaticJob {
    pub fn quasistatic_spec(&self) -> QuasistaticSpec {
        QuasistaticSpec {
            strain_step: self.strain_step,
            final_strain: self.final_strain,
            fire: FireOptions { force_tolerance: self.fire_tolerance, ..Default::default() },
            modulus_window: None,
            law: self.law,
            log_steps: self.log_steps,
            cycles: self.cycles,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jobs::Job;

    fn ramp(extra: &str) -> Job {
        let text = format!(
            "name: t\npacking: {{ n: 150, alpha: 1.0, phi: 0.76, seed: 1 }}\nlaw: {{ mu: 0.5 }}\nprotocols:\n  - {{ kind: ramp, strain_rate: 1e-3, final_strain: 0.01{extra} }}\n"
        );
        crate::jobs::expand(&crate::load::parse("t.yaml", &text).unwrap()).pop().unwrap()
    }

    fn ramp_job(extra: &str) -> RampJob {
        match ramp(extra).spec {
            JobSpec::Ramp(r) => r,
            other => panic!("not a ramp: {other:?}"),
        }
    }

    #[test]
    fn a_ramp_reads_its_law_rate_and_default_sampling() {
        let r = ramp_job("");
        let spec = r.ramp_spec();
        assert!(r.snapshot_strains().is_empty());
        assert_eq!((spec.strain_rate, spec.final_strain, spec.law.mu, spec.law.k_n), (1e-3, 0.01, 0.5, 1.0));
        assert_eq!(spec.sampling, StrainSampling::default());
        assert_eq!((spec.time_step, r.time_step), (None, None));
        assert_eq!(ramp_job(", time_step_over_limit: 0.9").time_step, Some(TimeStepRule::OverLimit(0.9)));
        assert_eq!(ramp_job(", time_step_per_period: 40").time_step, Some(TimeStepRule::PerPeriod(40.0)));
        let windowed = ramp_job(", modulus_window: [1e-5, 1e-4]");
        assert_eq!(windowed.ramp_spec().modulus_window, Some((1e-5, 1e-4)));
        // the rule and the window are parameters of the job, by their keys
        let p = JobSpec::Ramp(windowed).parameters();
        assert_eq!((p.get("modulus_window_lo"), p.get("modulus_window_hi")), (Some(&Value::Real(1e-5)), Some(&Value::Real(1e-4))));
        assert_eq!(JobSpec::Ramp(ramp_job(", time_step_over_limit: 0.9")).parameters()["time_step_over_limit"], Value::Real(0.9));
    }

    #[test]
    fn snapshots_are_read_as_strains_or_per_decade() {
        let listed = ramp_job(", snapshots: [0.001, 0.0001, 0.001]");
        // ascending, each once: the order and repeats of the file do not make another job
        assert_eq!(listed.snapshot_strains(), [1e-4, 1e-3]);
        assert_eq!(JobSpec::Ramp(listed).parameters()["snapshots"], Value::Text("0.0001,0.001".into()));
        // the default sampling starts at 1e-6; the ramp ends at 0.01
        assert_eq!(ramp_job(", snapshots_per_decade: 1").snapshot_strains(), [1e-6, 1e-5, 1e-4, 1e-3, 1e-2]);
    }

    #[test]
    fn a_packing_starts_at_random_unless_it_asks_for_compression() {
        let read = |start: &str| {
            let text = format!("name: t\npacking: {{ n: 150, alpha: 1.0, phi: 0.76, seed: 1{start} }}\n");
            let job = crate::jobs::expand(&crate::load::parse("t.yaml", &text).unwrap()).remove(0);
            let JobSpec::Packing(p) = &job.spec else { panic!("not a packing") };
            (job.id.clone(), p.prepare_spec().start)
        };
        let (plain, start) = read("");
        assert_eq!(start, Start::Random);
        // naming the default changes no id; another start is another job
        assert_eq!(read(", start: random"), (plain.clone(), Start::Random));
        let (compressed, start) = read(", start: compress");
        assert_eq!(start, Start::default_compression());
        assert_ne!(compressed, plain);
    }

    #[test]
    fn whole_numbers_are_written_exactly() {
        // a seed above 2^53 is not rounded through f64
        let seed = (1u64 << 53) + 1;
        let job = JobSpec::Packing(PackingJob {
            n: 150,
            alpha: 1.0,
            phi: 0.7,
            origin: PackingOrigin::Seeded { seed, start: PackingStart::Random },
            fire_tolerance: 1e-10,
            box_rule: BoxRule::default(),
            precision: Precision::F64,
            pressure: None,
        });
        assert_eq!(job.parameters()["seed"], Value::Int(seed));
        assert_eq!(Job::new(job).canonical.lines().find(|l| l.starts_with("seed=")), Some("seed=9007199254740993"));
    }
}
