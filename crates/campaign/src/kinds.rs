//! The protocol kinds, each one `protocol_kind!` definition: the block of the campaign file (`kind: ramp`,
//! ...), the job it expands to, and the job's parameters, from one list of keys ([`crate::kind`] says
//! what each shape of key makes).
//!
//! **A new field** of a kind is one line in its `keys` (with its doc comment, which is its description in the
//! schema) and its use in the kind's protocol spec below (`ramp_spec`, ...); then the schema is
//! regenerated (`rodpack campaign schema > schemas/campaign.schema.json`). A list names the
//! [`Setting`] it is an axis by (and `pair` zips by): a name no kind had yet is a new variant there. Its
//! checks, where it has any, go in [`crate::load`]. An `optional` key left out is no parameter, so the ids
//! of the jobs stored before it stand.
//!
//! **A new kind** is one definition here and one line in `protocol_grid!` (spec.rs: its name in the file,
//! its variant of [`ProtocolGrid`](crate::spec::ProtocolGrid), how its block is read); its job's variant of
//! [`JobSpec`](crate::job_spec::JobSpec) and [`JobKind`](crate::job_spec::JobKind); then the compiler names
//! every match that must take it, each the kind's own logic: its law (`ProtocolGrid::law`), its checks
//! (`load`), its jobs from a block (`jobs::shear_jobs`, which calls the generated `job`), its parameters and
//! packing (`JobSpec::parameters`, `Job::new`: one call each), its cost in the plan, and its run in the
//! executor. The schema is regenerated (`rodpack campaign schema`).

use crate::axes::{Axis, Choice};
use crate::grid::{LawGrid, OneOrMany, PackingChoice, Precision, SamplingSpec, Setting};
use crate::kind::{protocol_kind, Parameter, Parameters};
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::fire::FireOptions;
use rodpack_protocols::oscillate::OscillateSpec;
use rodpack_protocols::quasistatic::{LogSteps, QuasistaticSpec};
use rodpack_protocols::ramp::RampSpec;
use rodpack_protocols::sampling::{strains_per_decade, StrainSampling};
use rodpack_protocols::time_step_rule::TimeStepRule;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

protocol_kind! {
    /// `kind: ramp`: constant-rate start-up shear, for every law of the block.
    grid RampGrid;
    /// A ramp from the packing `packing` (its id).
    job RampJob;
    // Written by hand: the law (a grid of its own, one law in the job); `final_strain_per_mu`, which
    // derives the final strain from each friction where `final_strain` is left out; the sampling (its
    // parameters are its fields' names); the four time-step keys, whose values become one `TimeStepRule`
    // each (every value its own jobs); the snapshots, strains or a count per decade.
    grid {
        /// The contact law grid of this block, in place of the campaign's `law`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub law: Option<LawGrid>,
        /// `final_strain = factor * mu`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub final_strain_per_mu: Option<f64>,
        /// The strains it samples at (default: the protocol's).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub sampling: Option<SamplingSpec>,
        /// Fixed time steps (default: the law's default step). With `time_step_over_default`,
        /// `time_step_over_limit` and `time_step_per_period`, every value of the four keys makes its own jobs.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub time_step: Option<OneOrMany<f64>>,
        /// Time steps as fractions of the law's default step (`0.25`: a quarter of it).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub time_step_over_default: Option<OneOrMany<f64>>,
        /// Time steps as fractions of the stability limit of the law on the packing's contact network (`0.9`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub time_step_over_limit: Option<OneOrMany<f64>>,
        /// Time steps as steps per period of the stiffest mode of the packing's contact network (`32`), at most
        /// half its stability limit.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub time_step_per_period: Option<OneOrMany<f64>>,
        /// Strains at which the configuration and its contact network are kept in the job file
        /// (`snapshots/<k>/`, schemas/results.md), each at the sample step nearest it (added to the samples).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub snapshots: Option<Vec<f64>>,
        /// Snapshots at this many strains a decade, on the decades (`1`: `1e-4, 1e-3, ...`), from the smallest
        /// sampled strain to the final strain; instead of `snapshots`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub snapshots_per_decade: Option<u32>,
    }
    job {
        law: ContactParameters,
        /// `None`: the protocol's default sampling.
        sampling: Option<StrainSampling>,
        /// `None`: the law's default step. Settled when the run starts, on the packing's contact network.
        time_step: Option<TimeStepRule>,
        /// `None`: no snapshots.
        snapshots: Option<Snapshots>,
    }
    keys {
        /// `gammadot`.
        strain_rate: sweep(StrainRate),
        /// The final strain (or `final_strain_per_mu`: exactly one of the two).
        final_strain: sweep_or_derived(FinalStrain),
        /// `[lo, hi]`, the strains of the small-strain fits (modulus, side-contact modulus, displacements per
        /// strain); default: below the crossover and past the start-up transient (docs/observables.md).
        modulus_window: optional([f64; 2]),
    }
    parameters(job, p) {
        p.law(&job.law);
        if let Some(s) = job.sampling {
            p.real("smallest_strain", s.smallest_strain).whole("per_decade", s.per_decade as u64).whole("linear", s.linear as u64);
        }
        if let Some(rule) = job.time_step {
            let (key, v) = rule.key_and_value();
            p.real(key, v);
        }
        match &job.snapshots {
            Some(Snapshots::At(strains)) => {
                p.text("snapshots", strains.iter().map(|g| format!("{g:?}")).collect::<Vec<_>>().join(","));
            }
            Some(Snapshots::PerDecade(k)) => {
                p.whole("snapshots_per_decade", *k as u64);
            }
            None => {}
        }
    }
}

protocol_kind! {
    /// `kind: oscillate`: `gamma_0 sin(omega t)`, for every law of the block.
    grid OscillateGrid;
    /// An oscillation from the packing `packing`.
    job OscillateJob;
    // Written by hand: the law (a grid of its own, one law in the job).
    grid {
        /// The contact law grid of this block, in place of the campaign's `law`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub law: Option<LawGrid>,
    }
    job {
        law: ContactParameters,
    }
    keys {
        /// Strain amplitudes `gamma_0`.
        amplitude: sweep(Amplitude),
        /// The peak rate `gamma_0 omega`, which sets `omega` unless `omega` is given.
        strain_rate: sweep(StrainRate),
        /// The angular frequency (default `strain_rate / amplitude`).
        omega: optional(f64),
        /// Cycles, and samples in each.
        cycles: single(u32),
        samples_per_cycle: single(u32),
    }
    parameters(job, p) {
        p.law(&job.law);
    }
}

protocol_kind! {
    /// `kind: quasistatic`: shear at zero rate, strain increments each relaxed by FIRE; frictionless without
    /// a law of its own, frictional (the tangential springs carried) with one.
    grid QuasistaticGrid;
    /// Quasistatic strain steps from the packing `packing`, relaxed to `fire_tolerance` (the packing's):
    /// frictionless without a law, with its tangential springs carried under a frictional one.
    job QuasistaticJob;
    // Written by hand: the law (its own only, and none for the frictionless reference), and the FIRE
    // tolerance, which is the packing's.
    grid {
        /// A frictional law grid for this block (`mu > 0`: the tangential springs carried through every strain
        /// step and relaxation, the zero-rate limit of a ramp; the dashpots play no role at zero rate). Without
        /// it the block is the frictionless reference (the elastic law); the campaign's `law` is not applied here.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub law: Option<LawGrid>,
    }
    job {
        /// `None`: the frictionless reference (no law parameters, so its ids are those of the first stores).
        law: Option<ContactParameters>,
        fire_tolerance: f64,
    }
    keys {
        /// Strain steps (the equal increments; with `first_strain`, the linear targets beside the logarithmic ones).
        strain_step: sweep(StrainStep),
        final_strain: sweep(FinalStrain),
        /// Logarithmic increments from this strain (with `strain_steps_per_decade`): the targets
        /// `first_strain 10^(k / strain_steps_per_decade)` up to the final strain and every `strain_step`, as a
        /// ramp's log + linear samples; so one curve holds the small-strain modulus and the crossover.
        first_strain: optional_sweep(FirstStrain),
        /// Logarithmic increments per decade of strain (with `first_strain`).
        strain_steps_per_decade: optional(u32),
        /// Strain cycles between `+final_strain` and `-final_strain` after the start-up, each leg from a
        /// reversal on the start-up's schedule (so its reloading is resolved as the start-up is).
        cycles: optional(u32),
        /// Each increment relaxed to at most this fraction (0 to 1, e.g. 0.01) of the largest force its
        /// affine shift adds to a contact, `k_n |dgamma| (l + d)` (or the next increment's, where tighter),
        /// where that is below `fire_tolerance`; the start to the first increment's. Wanted where
        /// increments load contacts by less than 50 `fire_tolerance` (`campaign plan` notes each such
        /// block; at alpha 10 and `fire_tolerance: 1e-8`, increments below about `4e-8`): without it their
        /// residual is up to `fire_tolerance` over that load, and where the load is below the tolerance
        /// the curve is the affine one. A new rule: the jobs it is added to get new ids.
        relative_tolerance: optional(f64),
    }
    parameters(job, p) {
        if let Some(law) = &job.law {
            p.law(law);
        }
        p.real("fire_tolerance", job.fire_tolerance);
    }
}

/// The strains at which a ramp keeps its configuration.
#[derive(Clone, Debug, PartialEq)]
pub enum Snapshots {
    /// `snapshots`: these strains, ascending, each once.
    At(Vec<f64>),
    /// `snapshots_per_decade`: this many a decade from the smallest sampled strain to the final one.
    PerDecade(u32),
}

impl RampGrid {
    /// The four time-step keys with what the block gives for each, by [`TimeStepRule::KEYS`].
    pub fn time_step_keys(&self) -> [(&'static str, &Option<OneOrMany<f64>>); 4] {
        let [fixed, over_default, over_limit, per_period] = TimeStepRule::KEYS;
        [
            (fixed, &self.time_step),
            (over_default, &self.time_step_over_default),
            (over_limit, &self.time_step_over_limit),
            (per_period, &self.time_step_per_period),
        ]
    }

    /// Every time-step rule the block asks for, each value its own jobs (empty: the law's default step).
    pub fn time_step_rules(&self) -> Vec<TimeStepRule> {
        let rule: [fn(f64) -> TimeStepRule; 4] =
            [TimeStepRule::Fixed, TimeStepRule::OverDefault, TimeStepRule::OverLimit, TimeStepRule::PerPeriod];
        self.time_step_keys()
            .into_iter()
            .zip(rule)
            .flat_map(|((_, values), rule)| values.as_ref().map(OneOrMany::values).unwrap_or_default().into_iter().map(rule))
            .collect()
    }

    /// The snapshots of the block's ramps: its strains ascending, each once (so the order and repeats of
    /// the file make no other job), or its count per decade.
    pub fn snapshots(&self) -> Option<Snapshots> {
        match (&self.snapshots, self.snapshots_per_decade) {
            (Some(strains), _) => {
                let mut s = strains.clone();
                s.sort_by(f64::total_cmp);
                s.dedup();
                Some(Snapshots::At(s))
            }
            (None, Some(k)) => Some(Snapshots::PerDecade(k)),
            (None, None) => None,
        }
    }

    /// The smallest final strain of the block's ramps over the frictions of `law`.
    pub fn smallest_final_strain(&self, law: &LawGrid) -> f64 {
        law.mu.values().into_iter().flat_map(|mu| self.final_strains(mu.0)).fold(f64::INFINITY, f64::min)
    }

    /// The final strains of the block's ramps at friction `mu`.
    pub fn final_strains(&self, mu: f64) -> Vec<f64> {
        match (&self.final_strain, self.final_strain_per_mu) {
            (Some(f), _) => f.values(),
            (None, Some(k)) => vec![k * mu],
            (None, None) => vec![],
        }
    }
}

impl RampJob {
    /// The ramp this job runs; its step is settled when it starts (by [`RampJob::time_step`]).
    pub fn ramp_spec(&self) -> RampSpec {
        let spec = RampSpec::new(self.law, self.strain_rate, self.final_strain);
        RampSpec { sampling: self.sampling.unwrap_or(spec.sampling), modulus_window: self.modulus_window.map(|[lo, hi]| (lo, hi)), ..spec }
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
            // without first_strain: equal increments only
            log_steps: self
                .first_strain
                .zip(self.strain_steps_per_decade)
                .map(|(first_strain, per_decade)| LogSteps { first_strain, per_decade }),
            cycles: self.cycles,
            relative_tolerance: self.relative_tolerance,
        }
    }
}
