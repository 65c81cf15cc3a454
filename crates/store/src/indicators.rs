//! Names of the indicators a job file keeps (`jobs/<id>.h5:indicators/`, schemas/results.md) that readers
//! look up by name, and the names that stores written before gave them.

/// A shear run's time step over the stability limit measured on the packing's contact network (a ramp's at
/// its start, an oscillation's at its end), whichever rule chose the step: a measurement of what ran, warned
/// about above 1. Not the campaign key `time_step_over_limit` (`TimeStepRule::OverLimit`), which asks for
/// a step as a fraction of that limit (a ramp asked for `time_step_over_limit: 0.5` measures 0.5 here).
pub const TIME_STEP_OVER_NETWORK_LIMIT: &str = "time_step_over_network_limit";

/// Indicators as stores written before named them, and their names now (stored before the indicator
/// had a name of its own, `time_step_over_network_limit` was `time_step_over_limit`, the campaign key's).
/// Readers take the old name as the new: [`crate::Store::read_job_data`] here, `rodpack.Campaign` in the
/// Python package (`python/rodpack/store.py`, `RENAMED_INDICATORS`).
pub const RENAMED: &[(&str, &str)] = &[("time_step_over_limit", TIME_STEP_OVER_NETWORK_LIMIT)];

/// The name an indicator stored as `stored` has now.
pub fn current_name(stored: &str) -> &str {
    RENAMED.iter().find(|(old, _)| *old == stored).map_or(stored, |(_, new)| new)
}
