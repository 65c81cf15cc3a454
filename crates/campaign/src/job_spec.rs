//! What a job computes: one typed struct per kind, made by grid expansion ([`crate::jobs`]) and read by the
//! plan and the executor as it is. Its parameters as `key=value` pairs ([`JobSpec::parameters`]) are
//! derived from it, and are what the job's canonical text and id are made of (and the index's columns), so
//! the struct is the one place where a parameter is named. The shear jobs are made with their blocks, one
//! definition per kind ([`crate::kinds`]); the packing job is here.
//!
//! Keys added after the first stores stay out of the parameters at their defaults (`box_rule`, `start`,
//! `sampling`, `modulus_window`, the time-step rule, snapshots; a packing's `pressure`), so the jobs of existing stores keep their ids.

use crate::kind::Parameters;
use crate::spec::{PackingStart, Precision};
use rodpack_engine::boundary::BoxRule;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::fire::FireOptions;
use rodpack_protocols::frictional_prepare::{FrictionalPrepareSpec, JammingTarget};
use rodpack_protocols::prepare::{PrepareSpec, Start};
use rodpack_protocols::pressure_search::PressureTarget;
pub use rodpack_protocols::time_step_rule::TimeStepRule;
use rodpack_store::Value;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;

pub use crate::kinds::{OscillateJob, QuasistaticJob, RampJob, Snapshots};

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
    /// Jammed with friction under this law at this compression rate
    /// (`rodpack_protocols::frictional_prepare`); `None`: the frictionless preparation, and no parameters
    /// for it, so the ids of the frictionless packings stand.
    pub friction: Option<PackingFriction>,
}

/// A frictional preparation's law and compression rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackingFriction {
    pub law: ContactParameters,
    pub compression_rate: f64,
}

/// A packing's target pressure, in `k_n/d`, and its relative tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackingPressure {
    pub pressure: f64,
    pub relative_tolerance: f64,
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
                if let Some(f) = j.friction {
                    // not `mu`: a shear job's own law is `mu` in the analysts' table joined with its packing's
                    let l = f.law;
                    p.real("preparation_mu", l.mu)
                        .real("preparation_k_n", l.k_n)
                        .real("preparation_k_t", l.k_t)
                        .real("preparation_c_n", l.c_n)
                        .real("preparation_c_t", l.c_t)
                        .real("compression_rate", f.compression_rate);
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
            JobSpec::Ramp(j) => j.write_parameters(&mut p),
            JobSpec::Oscillate(j) => j.write_parameters(&mut p),
            JobSpec::Quasistatic(j) => j.write_parameters(&mut p),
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

    /// The frictional preparation this job runs, where it has a law: to `phi`, or to its target pressure,
    /// relaxed to its FIRE tolerance with the rods' own inertia (the frictional `quasistatic`'s relaxation:
    /// the inertia shapes the path the springs are stretched along).
    pub fn frictional_spec(&self) -> Option<FrictionalPrepareSpec> {
        let f = self.friction?;
        let target = match self.pressure {
            Some(t) => JammingTarget::Pressure { pressure: t.pressure, relative_tolerance: t.relative_tolerance },
            None => JammingTarget::VolumeFraction(self.phi),
        };
        let fire = FireOptions { force_tolerance: self.fire_tolerance, ..Default::default() };
        Some(FrictionalPrepareSpec {
            compression_rate: f.compression_rate,
            box_rule: self.box_rule,
            ..FrictionalPrepareSpec::new(f.law, target, fire)
        })
    }

    /// The SHA-256 of an imported packing's file (`None`: made from a seed).
    pub fn source_sha256(&self) -> Option<&str> {
        match &self.origin {
            PackingOrigin::Imported { sha256 } => Some(sha256),
            PackingOrigin::Seeded { .. } => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jobs::Job;
    use rodpack_protocols::sampling::StrainSampling;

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
            friction: None,
        });
        assert_eq!(job.parameters()["seed"], Value::Int(seed));
        assert_eq!(Job::new(job).canonical.lines().find(|l| l.starts_with("seed=")), Some("seed=9007199254740993"));
    }
}
