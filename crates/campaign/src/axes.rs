//! A protocol block's grid as axes: one per setting that takes a list ([`Setting`]: the law's `mu`, `c_t`,
//! `k_t`, the block's rates, strains and amplitudes), each with its values. Every combination of the
//! axes' values is one choice of settings, and so one job per packing (and time step), except that the
//! settings the block's `pair` names are zipped: their i-th values go together, so a rate per friction is
//! one list beside the other, not a product.
//!
//! The combinations come in the order the axes are listed, the last one varying fastest; a zipped group
//! stands where its first setting stands. That is the order the nested loops of the expansion had, so the
//! plan of a file without `pair` lists its jobs as it did.

use crate::grid::Setting;
use std::collections::BTreeMap;
use thiserror::Error;

/// A setting and the values a block gives it.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub setting: Setting,
    pub values: Vec<f64>,
}

/// One value of every axis of a block: the settings of its jobs from one packing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Choice(BTreeMap<Setting, f64>);

impl Choice {
    /// The value of `setting`; `None` where the block has no such axis (the law's default `c_t`, a ramp's
    /// `final_strain_per_mu`).
    pub fn get(&self, setting: Setting) -> Option<f64> {
        self.0.get(&setting).copied()
    }

    /// This choice with `setting` at `value`: a value a kind derives from the others (a ramp's
    /// `final_strain_per_mu` times the friction), as its list would give it.
    pub fn with(mut self, setting: Setting, value: f64) -> Self {
        self.0.insert(setting, value);
        self
    }
}

/// Why a block's `pair` cannot zip its settings.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum PairError {
    #[error("names {0} alone: pairing zips two settings or more (give `pair: [mu, strain_rate]`), or leave `pair` out")]
    Alone(Setting),
    #[error("names {0} twice")]
    Twice(Setting),
    #[error("{setting} is not a setting with values in this block (it has {has}): pair settings the block or its law gives")]
    NoSuchAxis { setting: Setting, has: String },
    #[error(
        "{first} has {first_values} values and {other} has {other_values}: paired settings take their i-th values together, \
         so give them lists of one length (or leave `pair` out to take every combination)"
    )]
    Lengths { first: Setting, first_values: usize, other: Setting, other_values: usize },
}

/// Every choice of one value per axis: the product of the axes, with the settings of `pair` zipped.
pub fn combinations(axes: &[Axis], pair: &[Setting]) -> Result<Vec<Choice>, PairError> {
    if let [alone] = pair {
        return Err(PairError::Alone(*alone));
    }
    for (k, setting) in pair.iter().enumerate() {
        if pair[..k].contains(setting) {
            return Err(PairError::Twice(*setting));
        }
        if !axes.iter().any(|a| a.setting == *setting) {
            let has = axes.iter().map(|a| a.setting.to_string()).collect::<Vec<_>>().join(", ");
            return Err(PairError::NoSuchAxis { setting: *setting, has });
        }
    }
    // the dimensions of the product: each axis alone, or the paired ones as one where the first stands
    let mut dimensions: Vec<Vec<&Axis>> = Vec::new();
    for axis in axes {
        if !pair.contains(&axis.setting) {
            dimensions.push(vec![axis]);
        } else if !dimensions.iter().any(|d| pair.contains(&d[0].setting)) {
            dimensions.push(axes.iter().filter(|a| pair.contains(&a.setting)).collect());
        }
    }
    for group in dimensions.iter().filter(|d| d.len() > 1) {
        if let Some(other) = group.iter().find(|a| a.values.len() != group[0].values.len()) {
            return Err(PairError::Lengths {
                first: group[0].setting,
                first_values: group[0].values.len(),
                other: other.setting,
                other_values: other.values.len(),
            });
        }
    }
    let lengths: Vec<usize> = dimensions.iter().map(|d| d[0].values.len()).collect();
    let count: usize = lengths.iter().product();
    let choices = (0..count)
        .map(|mut k| {
            let mut choice = Choice::default();
            // the last dimension fastest
            for (d, &len) in dimensions.iter().zip(&lengths).rev() {
                for axis in d {
                    choice.0.insert(axis.setting, axis.values[k % len]);
                }
                k /= len;
            }
            choice
        })
        .collect();
    Ok(choices)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axes(spec: &[(Setting, &[f64])]) -> Vec<Axis> {
        spec.iter().map(|(setting, values)| Axis { setting: *setting, values: values.to_vec() }).collect()
    }

    fn listed(choices: &[Choice], settings: &[Setting]) -> Vec<Vec<f64>> {
        choices.iter().map(|c| settings.iter().map(|s| c.get(*s).unwrap()).collect()).collect()
    }

    #[test]
    fn the_product_varies_the_last_axis_fastest() {
        let a = axes(&[(Setting::Mu, &[0.1, 1.0]), (Setting::StrainRate, &[1e-3, 1e-4, 1e-5])]);
        let c = combinations(&a, &[]).unwrap();
        assert_eq!(
            listed(&c, &[Setting::Mu, Setting::StrainRate]),
            [[0.1, 1e-3], [0.1, 1e-4], [0.1, 1e-5], [1.0, 1e-3], [1.0, 1e-4], [1.0, 1e-5]]
        );
    }

    #[test]
    fn paired_settings_go_together_and_the_rest_multiplies() {
        let a = axes(&[(Setting::Mu, &[0.1, 1.0]), (Setting::CT, &[0.05, 0.5]), (Setting::StrainRate, &[1e-3, 1e-4])]);
        let c = combinations(&a, &[Setting::StrainRate, Setting::Mu]).unwrap();
        assert_eq!(
            listed(&c, &[Setting::Mu, Setting::CT, Setting::StrainRate]),
            [[0.1, 0.05, 1e-3], [0.1, 0.5, 1e-3], [1.0, 0.05, 1e-4], [1.0, 0.5, 1e-4]]
        );
    }

    #[test]
    fn a_pair_that_cannot_zip_says_why() {
        let a = axes(&[(Setting::Mu, &[0.1, 1.0, 10.0]), (Setting::StrainRate, &[1e-3, 1e-4])]);
        assert_eq!(
            combinations(&a, &[Setting::Mu, Setting::StrainRate]),
            Err(PairError::Lengths { first: Setting::Mu, first_values: 3, other: Setting::StrainRate, other_values: 2 })
        );
        assert_eq!(combinations(&a, &[Setting::Mu]), Err(PairError::Alone(Setting::Mu)));
        assert_eq!(combinations(&a, &[Setting::Mu, Setting::Mu]), Err(PairError::Twice(Setting::Mu)));
        let err = combinations(&a, &[Setting::Mu, Setting::CT]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "c_t is not a setting with values in this block (it has mu, strain_rate): pair settings the block or its law gives"
        );
    }
}
