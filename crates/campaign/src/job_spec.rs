//! What a job computes, as the protocols' own specs: parsed once from the job's `key=value` parameters
//! (which stay its identity: [`crate::jobs`] makes the id and the canonical text from them), so the runner
//! and the plan read typed fields, and a job whose parameters do not fit its kind is refused with the key.

use crate::import::SOURCE_SHA256;
use crate::jobs::{Job, JobKind, Value};
use rodpack_engine::boundary::BoxRule;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::fire::FireOptions;
use rodpack_protocols::oscillate::OscillateSpec;
use rodpack_protocols::prepare::{PrepareSpec, Start};
use rodpack_protocols::quasistatic::QuasistaticSpec;
use rodpack_protocols::ramp::RampSpec;
use rodpack_protocols::sampling::{strains_per_decade, StrainSampling};

/// A job's protocol and its settings.
#[derive(Clone, Debug, PartialEq)]
pub enum JobSpec {
    /// A packing relaxed by FIRE (`fire` holds the job's tolerance, `box_rule` the rule its box is
    /// checked by): from its start, or, with `source` (the SHA-256 of its file), from an imported
    /// configuration (`spec.seed` and `spec.start` unused then).
    Packing {
        spec: PrepareSpec,
        source: Option<String>,
    },
    /// A ramp; its `time_step` is `None` here and is settled when it starts, by `time_step` (its default
    /// step and stability limit depend on the packing's contacts, which only the backend knows).
    Ramp {
        spec: RampSpec,
        time_step: Option<TimeStepRule>,
        /// Strains (ascending, from the start of the ramp) at which the configuration is kept: those of
        /// `snapshots`, or of `snapshots_per_decade` from the smallest sampled strain to the final one.
        snapshots: Vec<f64>,
    },
    Oscillate(OscillateSpec),
    Quasistatic(QuasistaticSpec),
}

/// The fixed time step a ramp asks for (none: the law's default step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeStepRule {
    /// `time_step`.
    Fixed(f64),
    /// `time_step_over_default`: a fraction of the law's default step.
    OverDefault(f64),
    /// `time_step_over_limit`: a fraction of the stability limit (of the contact network in the runner,
    /// of two bodies in the plan).
    OverLimit(f64),
    /// `time_step_per_period`: this many steps per period of the stiffest mode (of the contact network in
    /// the runner, of two bodies in the plan), and never more than half the stability limit (where the
    /// dashpots bound the step rather than the springs).
    PerPeriod(f64),
}

impl TimeStepRule {
    /// The step of this rule, for a law whose default step is `default`, whose stability limit is `limit` and
    /// whose stiffest mode has the period `period`.
    pub fn step(self, default: f64, limit: f64, period: f64) -> f64 {
        match self {
            TimeStepRule::Fixed(dt) => dt,
            TimeStepRule::OverDefault(f) => f * default,
            TimeStepRule::OverLimit(f) => f * limit,
            TimeStepRule::PerPeriod(steps) => (period / steps).min(0.5 * limit),
        }
    }
}

/// A job whose parameters do not make a spec of its kind (a store written by another version, or a
/// grid key the parser does not know yet).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{kind} {id}: parameter `{key}` {problem}; rerun `rodpack campaign plan` with this version to see the jobs it makes")]
pub struct JobSpecError {
    pub id: String,
    pub kind: JobKind,
    pub key: String,
    pub problem: String,
}

/// Typed reads of a job's parameters.
struct Parameters<'a>(&'a Job);

impl Parameters<'_> {
    fn error(&self, key: &str, problem: impl Into<String>) -> JobSpecError {
        JobSpecError { id: self.0.id.clone(), kind: self.0.kind, key: key.to_string(), problem: problem.into() }
    }

    fn optional_real(&self, key: &str) -> Result<Option<f64>, JobSpecError> {
        match self.0.parameters.get(key) {
            None => Ok(None),
            Some(v) => v.number().map(Some).ok_or_else(|| self.error(key, format!("= {v} is text, not a number"))),
        }
    }

    fn real(&self, key: &str) -> Result<f64, JobSpecError> {
        self.optional_real(key)?.ok_or_else(|| self.error(key, format!("is missing (a {} job needs it)", self.0.kind)))
    }

    fn optional_whole<T: TryFrom<u64>>(&self, key: &str) -> Result<Option<T>, JobSpecError> {
        match self.0.parameters.get(key) {
            None => Ok(None),
            Some(Value::Int(v)) => T::try_from(*v).map(Some).map_err(|_| self.error(key, format!("= {v} is too large"))),
            Some(other) => Err(self.error(key, format!("= {other} is not a whole number"))),
        }
    }

    fn whole<T: TryFrom<u64>>(&self, key: &str) -> Result<T, JobSpecError> {
        self.optional_whole(key)?.ok_or_else(|| self.error(key, format!("is missing (a {} job needs it)", self.0.kind)))
    }

    fn text(&self, key: &str) -> Result<Option<String>, JobSpecError> {
        match self.0.parameters.get(key) {
            None => Ok(None),
            Some(Value::Text(t)) => Ok(Some(t.clone())),
            Some(other) => Err(self.error(key, format!("= {other} is not text"))),
        }
    }

    /// The frictional law of a shear job (every coefficient is a parameter of its own).
    fn law(&self) -> Result<ContactParameters, JobSpecError> {
        Ok(ContactParameters {
            k_n: self.real("k_n")?,
            k_t: self.real("k_t")?,
            c_n: self.real("c_n")?,
            c_t: self.real("c_t")?,
            mu: self.real("mu")?,
        })
    }

    /// A packing's start: `random` unless the job names another.
    fn start(&self) -> Result<Start, JobSpecError> {
        match self.0.parameters.get("start") {
            None => Ok(Start::Random),
            Some(Value::Text(t)) if t == "random" => Ok(Start::Random),
            Some(Value::Text(t)) if t == "compress" => Ok(Start::default_compression()),
            Some(other) => Err(self.error("start", format!("= {other} is not a start (random or compress)"))),
        }
    }

    fn fire(&self) -> Result<FireOptions, JobSpecError> {
        Ok(FireOptions { force_tolerance: self.real("fire_tolerance")?, ..Default::default() })
    }

    /// A ramp's sampling: all three keys or none (the protocol's default).
    fn sampling(&self) -> Result<Option<StrainSampling>, JobSpecError> {
        let (s, p, l) = (self.optional_real("smallest_strain")?, self.optional_whole("per_decade")?, self.optional_whole("linear")?);
        match (s, p, l) {
            (Some(smallest_strain), Some(per_decade), Some(linear)) => Ok(Some(StrainSampling { smallest_strain, per_decade, linear })),
            (None, None, None) => Ok(None),
            _ => Err(self.error("smallest_strain", "comes without all of smallest_strain, per_decade and linear")),
        }
    }

    /// A ramp's modulus window: both ends or neither (the protocol's default).
    fn modulus_window(&self) -> Result<Option<(f64, f64)>, JobSpecError> {
        match (self.optional_real("modulus_window_lo")?, self.optional_real("modulus_window_hi")?) {
            (Some(lo), Some(hi)) => Ok(Some((lo, hi))),
            (None, None) => Ok(None),
            _ => Err(self.error("modulus_window_lo", "comes without modulus_window_hi, or the other way round")),
        }
    }

    /// The box rule of a packing (the default where the parameter is absent).
    fn box_rule(&self) -> Result<BoxRule, JobSpecError> {
        match self.0.parameters.get("box_rule") {
            None => Ok(BoxRule::default()),
            Some(Value::Text(t)) => t.parse().map_err(|e: String| self.error("box_rule", e)),
            Some(other) => Err(self.error("box_rule", format!("= {other} is not a rule's name"))),
        }
    }

    /// A ramp's snapshot strains (none without `snapshots` or `snapshots_per_decade`).
    fn snapshots(&self, spec: &RampSpec) -> Result<Vec<f64>, JobSpecError> {
        let per_decade = self.optional_whole::<u32>("snapshots_per_decade")?;
        match (self.0.parameters.get("snapshots"), per_decade) {
            (Some(_), Some(_)) => Err(self.error("snapshots_per_decade", "comes with snapshots")),
            (None, Some(k)) => Ok(strains_per_decade(spec.sampling.smallest_strain, spec.final_strain, k)),
            (None, None) => Ok(Vec::new()),
            (Some(Value::Text(list)), None) => list
                .split(',')
                .map(|g| g.trim().parse::<f64>().map_err(|_| self.error("snapshots", format!("= {list:?} is not a list of strains"))))
                .collect(),
            (Some(other), None) => Err(self.error("snapshots", format!("= {other} is not a list of strains"))),
        }
    }

    fn time_step(&self) -> Result<Option<TimeStepRule>, JobSpecError> {
        let rules = [
            self.optional_real("time_step")?.map(TimeStepRule::Fixed),
            self.optional_real("time_step_over_default")?.map(TimeStepRule::OverDefault),
            self.optional_real("time_step_over_limit")?.map(TimeStepRule::OverLimit),
            self.optional_real("time_step_per_period")?.map(TimeStepRule::PerPeriod),
        ];
        let mut given = rules.into_iter().flatten();
        let first = given.next();
        if given.next().is_some() {
            return Err(self.error(
                "time_step",
                "is given more than once (time_step, time_step_over_default, time_step_over_limit, time_step_per_period)",
            ));
        }
        Ok(first)
    }
}

impl JobSpec {
    /// The box rule that the backends of `packing`'s jobs check its box against (`packing` a packing job;
    /// the default for any other).
    pub fn box_rule(packing: &Job) -> Result<BoxRule, JobSpecError> {
        Parameters(packing).box_rule()
    }

    /// The spec of `job`, or the parameter that is missing or of the wrong type.
    pub fn of(job: &Job) -> Result<JobSpec, JobSpecError> {
        let p = Parameters(job);
        Ok(match job.kind {
            JobKind::Packing => {
                let source = p.text(SOURCE_SHA256)?;
                // an imported packing has no random start to seed
                let seed = if source.is_some() { 0 } else { p.whole("seed")? };
                JobSpec::Packing {
                    spec: PrepareSpec {
                        fire: FireOptions { force_tolerance: p.real("fire_tolerance")?, ..FireOptions::preparation() },
                        start: p.start()?,
                        box_rule: p.box_rule()?,
                        ..PrepareSpec::new(p.whole("n")?, p.real("alpha")?, p.real("phi")?, seed)
                    },
                    source,
                }
            }
            JobKind::Ramp => {
                let spec = RampSpec::new(p.law()?, p.real("strain_rate")?, p.real("final_strain")?);
                let spec = RampSpec { sampling: p.sampling()?.unwrap_or(spec.sampling), modulus_window: p.modulus_window()?, ..spec };
                JobSpec::Ramp { snapshots: p.snapshots(&spec)?, spec, time_step: p.time_step()? }
            }
            JobKind::Oscillate => JobSpec::Oscillate(OscillateSpec {
                law: p.law()?,
                amplitude: p.real("amplitude")?,
                strain_rate: p.real("strain_rate")?,
                omega: p.optional_real("omega")?,
                cycles: p.whole("cycles")?,
                samples_per_cycle: p.whole("samples_per_cycle")?,
                time_step: None,
            }),
            JobKind::Quasistatic => JobSpec::Quasistatic(QuasistaticSpec {
                strain_step: p.real("strain_step")?,
                final_strain: p.real("final_strain")?,
                fire: p.fire()?,
                modulus_window: None,
            }),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn ramp(extra: &[(&str, Value)]) -> Job {
        let text = "name: t\npacking: { n: 150, alpha: 1.0, phi: 0.76, seed: 1 }\nlaw: { mu: 0.5 }\nprotocols:\n  - { kind: ramp, strain_rate: 1e-3, final_strain: 0.01 }\n";
        let mut job = crate::jobs::expand(&crate::load::parse("t.yaml", text).unwrap()).pop().unwrap();
        job.parameters.extend(extra.iter().map(|(k, v)| (k.to_string(), v.clone())));
        job
    }

    #[test]
    fn a_ramp_reads_its_law_rate_and_default_sampling() {
        let JobSpec::Ramp { spec, time_step, snapshots } = JobSpec::of(&ramp(&[])).unwrap() else { panic!("not a ramp") };
        assert!(snapshots.is_empty());
        assert_eq!((spec.strain_rate, spec.final_strain, spec.law.mu, spec.law.k_n), (1e-3, 0.01, 0.5, 1.0));
        assert_eq!(spec.sampling, StrainSampling::default());
        assert_eq!((spec.time_step, time_step), (None, None));
        let with = ramp(&[("time_step_over_limit", Value::Real(0.9))]);
        let JobSpec::Ramp { time_step: Some(rule), .. } = JobSpec::of(&with).unwrap() else { panic!("no rule") };
        assert_eq!(rule, TimeStepRule::OverLimit(0.9));
        assert_eq!(rule.step(1.0, 0.5, 2.0), 0.45);
        let with = ramp(&[("time_step_per_period", Value::Real(40.0))]);
        let JobSpec::Ramp { time_step: Some(rule), .. } = JobSpec::of(&with).unwrap() else { panic!("no rule") };
        assert_eq!(rule, TimeStepRule::PerPeriod(40.0));
        assert_eq!(rule.step(1.0, 0.5, 2.0), 0.05);
        // a dashpot-bound law: half the limit
        assert_eq!(rule.step(1.0, 0.06, 2.0), 0.03);
        let windowed = ramp(&[("modulus_window_lo", Value::Real(1e-5)), ("modulus_window_hi", Value::Real(1e-4))]);
        let JobSpec::Ramp { spec, .. } = JobSpec::of(&windowed).unwrap() else { panic!("not a ramp") };
        assert_eq!(spec.modulus_window, Some((1e-5, 1e-4)));
        let half = ramp(&[("modulus_window_hi", Value::Real(1e-4))]);
        assert_eq!(JobSpec::of(&half).unwrap_err().key, "modulus_window_lo");
    }

    #[test]
    fn snapshots_are_read_as_strains_or_per_decade() {
        let listed = ramp(&[("snapshots", Value::Text("0.0001,0.001".into()))]);
        let JobSpec::Ramp { snapshots, .. } = JobSpec::of(&listed).unwrap() else { panic!("not a ramp") };
        assert_eq!(snapshots, [1e-4, 1e-3]);
        // the default sampling starts at 1e-6; the ramp ends at 0.01
        let per_decade = ramp(&[("snapshots_per_decade", Value::Int(1))]);
        let JobSpec::Ramp { snapshots, .. } = JobSpec::of(&per_decade).unwrap() else { panic!("not a ramp") };
        assert_eq!(snapshots, [1e-6, 1e-5, 1e-4, 1e-3, 1e-2]);
        let bad = ramp(&[("snapshots", Value::Text("0.0001,lots".into()))]);
        assert_eq!(JobSpec::of(&bad).unwrap_err().key, "snapshots");
    }

    #[test]
    fn a_missing_or_mistyped_parameter_is_named() {
        let mut job = ramp(&[]);
        job.parameters.remove("strain_rate");
        let e = JobSpec::of(&job).unwrap_err();
        assert_eq!(e.key, "strain_rate");
        assert!(e.to_string().contains(&format!("ramp {}: parameter `strain_rate` is missing", job.id)), "{e}");
        let e = JobSpec::of(&ramp(&[("per_decade", Value::Int(3))])).unwrap_err();
        assert!(e.problem.contains("without all of"), "{e}");
        let e = JobSpec::of(&ramp(&[("time_step", Value::Real(0.01)), ("time_step_over_default", Value::Real(0.5))])).unwrap_err();
        assert_eq!(e.key, "time_step");
        let e = JobSpec::of(&ramp(&[("mu", Value::Text("lots".into()))])).unwrap_err();
        assert!(e.problem.contains("is text, not a number"), "{e}");
    }

    fn packing(start: &str) -> Vec<Job> {
        let text = format!("name: t\npacking: {{ n: 150, alpha: 1.0, phi: 0.76, seed: 1{start} }}\nlaw: {{ mu: 0.5 }}\nprotocols:\n  - {{ kind: ramp, strain_rate: 1e-3, final_strain: 0.01 }}\n");
        crate::jobs::expand(&crate::load::parse("t.yaml", &text).unwrap())
    }

    #[test]
    fn a_packing_starts_at_random_unless_it_asks_for_compression() {
        let read = |jobs: Vec<Job>| {
            let JobSpec::Packing { spec, .. } = JobSpec::of(&jobs[0]).unwrap() else { panic!("not a packing") };
            (jobs[0].id.clone(), spec.start)
        };
        let (plain, start) = read(packing(""));
        assert_eq!(start, Start::Random);
        // naming the default changes no id; another start is another job
        assert_eq!(read(packing(", start: random")), (plain.clone(), Start::Random));
        let (compressed, start) = read(packing(", start: compress"));
        assert_eq!(start, Start::default_compression());
        assert_ne!(compressed, plain);
        let mut job = packing("").remove(0);
        job.parameters.insert("start".into(), Value::Text("gently".into()));
        let e = JobSpec::of(&job).unwrap_err();
        assert!(e.key == "start" && e.problem.contains("random or compress"), "{e}");
    }

    #[test]
    fn whole_numbers_are_read_exactly() {
        let job = Job { parameters: BTreeMap::new(), ..ramp(&[]) };
        let p = Parameters(&job);
        assert!(p.whole::<u32>("cycles").is_err());
        // a seed above 2^53 is not rounded through f64
        let big = Job { parameters: BTreeMap::from([("seed".to_string(), Value::Int((1 << 53) + 1))]), ..job.clone() };
        assert_eq!(Parameters(&big).whole::<u64>("seed").unwrap(), (1 << 53) + 1);
        let wide = Job { parameters: BTreeMap::from([("cycles".to_string(), Value::Int(1 << 40))]), ..job };
        assert!(Parameters(&wide).whole::<u32>("cycles").unwrap_err().problem.contains("too large"));
    }
}
