//! The time step a shear run asks for, as a rule, and its resolution on a backend when the run starts: the
//! law's default step, a fixed step, or a step relative to the default, to the stability limit, or to the
//! period of the stiffest mode of the packing's contact network ([`rodpack_engine::network_modes`]). The
//! network is measured once per start, and the measured limit is what the step is checked against and what
//! the run's indicator `time_step_over_network_limit` ([`crate::record::ErrorIndicators`]: the step that ran
//! over that limit, whichever rule chose it) is measured by; the key `time_step_over_limit` is a rule, asked for.

use crate::record::ProtocolError;
use rodpack_engine::backend::Backend;
use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};

/// The time step a run asks for (none: the law's default step).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum TimeStepRule {
    /// `time_step`: this step.
    Fixed(Real),
    /// `time_step_over_default`: a fraction of the law's default step.
    OverDefault(Real),
    /// `time_step_over_limit`: a fraction of the stability limit (of the contact network when a run starts,
    /// of two bodies in a plan's estimate).
    OverLimit(Real),
    /// `time_step_per_period`: this many steps per period of the stiffest mode, and never more than half the
    /// stability limit (where the dashpots bound the step rather than the springs).
    PerPeriod(Real),
}

impl TimeStepRule {
    /// The names of the rules, as campaign files and job parameters write them, in the order of the variants.
    pub const KEYS: [&'static str; 4] = ["time_step", "time_step_over_default", "time_step_over_limit", "time_step_per_period"];

    /// The rule's name (one of [`TimeStepRule::KEYS`]) and its number.
    pub fn key_and_value(self) -> (&'static str, Real) {
        match self {
            TimeStepRule::Fixed(v) => (Self::KEYS[0], v),
            TimeStepRule::OverDefault(v) => (Self::KEYS[1], v),
            TimeStepRule::OverLimit(v) => (Self::KEYS[2], v),
            TimeStepRule::PerPeriod(v) => (Self::KEYS[3], v),
        }
    }

    /// The step of this rule, for a law whose default step is `default`, whose stability limit is `limit` and
    /// whose stiffest mode has the period `period`.
    pub fn step(self, default: Real, limit: Real, period: Real) -> Real {
        match self {
            TimeStepRule::Fixed(dt) => dt,
            TimeStepRule::OverDefault(f) => f * default,
            TimeStepRule::OverLimit(f) => f * limit,
            TimeStepRule::PerPeriod(steps) => (period / steps).min(0.5 * limit),
        }
    }
}

/// Whether every run with this rule is refused when it starts, whatever its packing: the step is above the
/// default (never refused) and above `largest_network_limit` ([`rodpack_engine::time_step::largest_network_limit`])
/// for a fixed step or one relative to the default, or above the measured limit itself (`time_step_over_limit`
/// above 1). `time_step_per_period` stays under half the limit, so it never is.
pub fn refused_on_every_packing(rule: TimeStepRule, default: Real, largest_network_limit: Real) -> bool {
    match rule {
        TimeStepRule::Fixed(dt) => dt > default && dt > largest_network_limit,
        TimeStepRule::OverDefault(f) => f > 1.0 && f * default > largest_network_limit,
        TimeStepRule::OverLimit(f) => f > 1.0,
        TimeStepRule::PerPeriod(_) => false,
    }
}

/// The step a run starts with, and the stability limit of the network it was checked against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChosenStep {
    pub time_step: Real,
    pub stability_limit: Real,
}

/// Set the backend's step by `rule` (none: the law's default step) under its current law, measuring the
/// contact network once; a step above the measured limit is refused (the default step never is).
pub fn choose_time_step(backend: &mut dyn Backend, rule: Option<TimeStepRule>) -> Result<ChosenStep, ProtocolError> {
    backend.use_default_time_step();
    let modes = backend.network_modes();
    let stability_limit = modes.stability_limit();
    if let Some(rule) = rule {
        let dt = rule.step(backend.time_step(), stability_limit, modes.stiffest_period());
        backend.set_time_step_under(dt, stability_limit)?;
    }
    Ok(ChosenStep { time_step: backend.time_step(), stability_limit })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_rule_gives_its_step_and_per_period_stays_under_half_the_limit() {
        assert_eq!(TimeStepRule::Fixed(0.01).step(1.0, 0.5, 2.0), 0.01);
        assert_eq!(TimeStepRule::OverDefault(0.5).step(1.0, 0.5, 2.0), 0.5);
        assert_eq!(TimeStepRule::OverLimit(0.9).step(1.0, 0.5, 2.0), 0.45);
        assert_eq!(TimeStepRule::PerPeriod(40.0).step(1.0, 0.5, 2.0), 0.05);
        // a dashpot-bound law: half the limit
        assert_eq!(TimeStepRule::PerPeriod(40.0).step(1.0, 0.06, 2.0), 0.03);
    }

    #[test]
    fn a_step_is_refused_on_every_packing_only_above_the_largest_limit_any_network_has() {
        let (default, largest) = (0.01, 0.14);
        assert!(refused_on_every_packing(TimeStepRule::Fixed(0.2), default, largest));
        assert!(!refused_on_every_packing(TimeStepRule::Fixed(0.1), default, largest), "a packing may allow it");
        assert!(!refused_on_every_packing(TimeStepRule::Fixed(0.005), default, 0.001), "the default and below always run");
        assert!(refused_on_every_packing(TimeStepRule::OverDefault(15.0), default, largest));
        assert!(!refused_on_every_packing(TimeStepRule::OverDefault(13.0), default, largest));
        assert!(refused_on_every_packing(TimeStepRule::OverLimit(1.01), default, largest));
        assert!(!refused_on_every_packing(TimeStepRule::OverLimit(1.0), default, largest));
        assert!(!refused_on_every_packing(TimeStepRule::PerPeriod(0.1), default, largest));
    }
}
