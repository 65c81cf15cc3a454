//! Reading a campaign file: YAML errors with file, line and column; then the checks that need the
//! physics (a packing the engine can make, a final strain for every ramp), naming the key and its line.

use crate::spec::{CampaignSpec, ProtocolGrid};
use rodpack_engine::packing::random_configuration;
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum SpecError {
    #[error("{file}: cannot read: {source}")]
    Io { file: String, source: std::io::Error },
    #[error("{file}:{line}:{column}: {message}")]
    Invalid { file: String, line: usize, column: usize, message: String },
}

/// A campaign file, read and checked.
#[derive(Clone, Debug)]
pub struct Campaign {
    pub path: PathBuf,
    pub text: String,
    pub spec: CampaignSpec,
    /// `--store DIR` from the command line, over the file's `store`.
    pub store_override: Option<PathBuf>,
}

impl Campaign {
    /// The store folder: `store` relative to the file's folder, or `runs/<name>` beside the file.
    pub fn store(&self) -> PathBuf {
        if let Some(s) = &self.store_override {
            return s.clone();
        }
        let dir = self.path.parent().unwrap_or(Path::new("."));
        dir.join(self.spec.store.clone().unwrap_or_else(|| format!("runs/{}", self.spec.name)))
    }
}

pub fn load(path: &Path) -> Result<Campaign, SpecError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SpecError::Io { file: file.clone(), source })?;
    let spec = parse(&file, &text)?;
    Ok(Campaign { path: path.to_path_buf(), text, spec, store_override: None })
}

/// Parse and check the text of a campaign file (`file` names it in errors).
pub fn parse(file: &str, text: &str) -> Result<CampaignSpec, SpecError> {
    let spec: CampaignSpec = serde_yaml::from_str(text).map_err(|e| {
        let (line, column) = e.location().map(|l| (l.line(), l.column())).unwrap_or((0, 0));
        SpecError::Invalid { file: file.to_string(), line, column, message: e.to_string() }
    })?;
    check(file, text, &spec)?;
    Ok(spec)
}

/// Line and column of the first `key:` in the text, for errors found after parsing.
fn locate(text: &str, key: &str) -> (usize, usize) {
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start().trim_start_matches("- ");
        if trimmed.starts_with(&format!("{key}:")) {
            return (i + 1, line.len() - trimmed.len() + 1);
        }
    }
    (0, 0)
}

fn check(file: &str, text: &str, spec: &CampaignSpec) -> Result<(), SpecError> {
    let fail = |key: &str, message: String| {
        let (line, column) = locate(text, key);
        Err(SpecError::Invalid { file: file.to_string(), line, column, message: format!("{key}: {message}") })
    };
    let p = &spec.packing;
    for &n in &p.n.values() {
        for &alpha in &p.alpha.values() {
            for &phi in &p.phi.values() {
                if let Err(e) = random_configuration(n, alpha, phi, 0, 0.3) {
                    return fail("phi", format!("phi = {phi} with n = {n}, alpha = {alpha} is not a packing this code can make: {e}"));
                }
            }
        }
    }
    for t in p.fire_tolerance.iter().flat_map(|t| t.values()) {
        if !(t > 0.0) {
            return fail("fire_tolerance", format!("{t} must be positive"));
        }
    }
    for mu in spec.law.mu.values() {
        if mu.0.is_nan() || mu.0 < 0.0 {
            return fail("mu", format!("{} must be non-negative (inf is accepted)", mu.0));
        }
    }
    for c in spec.law.c_t.iter().flat_map(|c| c.values()) {
        if !(c >= 0.0 && c.is_finite()) {
            return fail("c_t", format!("{c} must be non-negative and finite"));
        }
    }
    for k in spec.law.k_t.iter().flat_map(|k| k.values()) {
        if !(k >= 0.0 && k.is_finite()) {
            return fail("k_t", format!("{k} must be non-negative and finite"));
        }
    }
    if spec.protocols.is_empty() {
        return fail("protocols", "the list is empty: give at least one of ramp, oscillate, quasistatic".into());
    }
    for protocol in &spec.protocols {
        match protocol {
            ProtocolGrid::Ramp {
                strain_rate,
                final_strain,
                final_strain_per_mu,
                time_step,
                time_step_over_default,
                time_step_over_limit,
                ..
            } => {
                for r in strain_rate.values() {
                    if !(r > 0.0 && r.is_finite()) {
                        return fail("strain_rate", format!("{r} must be positive"));
                    }
                }
                for (key, values) in [
                    ("time_step", time_step),
                    ("time_step_over_default", time_step_over_default),
                    ("time_step_over_limit", time_step_over_limit),
                ] {
                    if let Some(v) = values.iter().flat_map(|v| v.values()).find(|v| !(*v > 0.0 && v.is_finite())) {
                        return fail(
                            key,
                            format!("{v} must be positive (a step above the stability limit is refused when the job starts)"),
                        );
                    }
                }
                match (final_strain, final_strain_per_mu) {
                    (Some(_), Some(_)) | (None, None) => {
                        return fail("final_strain", "a ramp needs exactly one of final_strain and final_strain_per_mu".into())
                    }
                    (None, Some(k)) => {
                        for mu in spec.law.mu.values() {
                            if !(k * mu.0 > 0.0 && (k * mu.0).is_finite()) {
                                return fail(
                                    "final_strain_per_mu",
                                    format!("{k} x mu = {} is not a final strain: use final_strain for mu = 0 or inf", mu.0),
                                );
                            }
                        }
                    }
                    (Some(f), None) => {
                        for f in f.values() {
                            if !(f > 0.0 && f.is_finite()) {
                                return fail("final_strain", format!("{f} must be positive"));
                            }
                        }
                    }
                }
            }
            ProtocolGrid::Oscillate { amplitude, strain_rate, cycles, samples_per_cycle, .. } => {
                if amplitude.values().iter().chain(strain_rate.values().iter()).any(|v| !(*v > 0.0 && v.is_finite())) {
                    return fail("amplitude", "amplitudes and strain rates must be positive".into());
                }
                if *cycles == 0 || *samples_per_cycle < 4 {
                    return fail("cycles", "needs cycles >= 1 and samples_per_cycle >= 4".into());
                }
            }
            ProtocolGrid::Quasistatic { strain_step, final_strain } => {
                if strain_step.values().iter().any(|s| !(*s > 0.0 && s <= final_strain)) {
                    return fail("strain_step", format!("needs 0 < strain_step <= final_strain = {final_strain}"));
                }
            }
        }
    }
    Ok(())
}
