//! A packing made elsewhere (`packing: { from: FILE }`): an extended XYZ or a GSD that `rodpack export`
//! wrote, or another store's packing job file (`STORE/jobs/<id>.h5`).
//!
//! The file is read when the campaign file is loaded: its SHA-256 becomes the packing's `source_sha256`
//! parameter (so a changed file is a new job, the same file the same job), and what it holds is checked
//! against the model (diameters 1 and 1.4, half and half; one aspect ratio; no shear) and against the
//! campaign's keys where they are given ([`check`], naming the key, both values and the fix). When the
//! job runs, the file is read again (and refused if its hash changed) and FIRE relaxes it from rest
//! ([`start_state`]). A job file gives its whole engine state, to the bit; an XYZ or GSD frame its
//! positions, axes and box, the rods remade from the model at the job's `alpha` (GSD positions,
//! orientations and box are `float32`). A sheared frame (strain or cell tilt not zero) is refused: see
//! docs/model-notes.md.

use crate::spec::{BoxRule, ImportedPacking, PackingGrid, RodCount};
use crate::store::{read_job_file, Status, StoreError};
use rodpack_engine::backend::Backend;
use rodpack_engine::boundary::check_box;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::cpu::{CpuBackend, CpuOptions};
use rodpack_engine::error::EngineError;
use rodpack_engine::neighbour::DEFAULT_SKIN;
use rodpack_engine::particle::{Shape, LARGE_DIAMETER, SMALL_DIAMETER};
use rodpack_engine::state::{Configuration, SystemState};
use rodpack_engine::vec3::Vec3;
use rodpack_export::ExportError;
use std::path::{Path, PathBuf};

/// How far (relative) a diameter, a rod's length over its diameter or the volume fraction of a file may
/// lie from the model's or the campaign's: above the rounding of a GSD's `float32` box (a few `1e-7` in
/// phi), far below any difference between packings a campaign means.
pub const RELATIVE_TOLERANCE: f64 = 1e-6;

/// Why a source file is refused, with what it is about: when the campaign file is loaded (the loader
/// names the key `from`) or when its job starts ([`start_state`], carried in the job's error). Its
/// `Display` is the message users see.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// There is no file at `path`.
    #[error("cannot read {}: {error}", path.display())]
    Missing { path: PathBuf, error: std::io::Error },
    /// The file is there but cannot be read.
    #[error("cannot read {}: {error}", path.display())]
    Unreadable { path: PathBuf, error: std::io::Error },
    /// Neither HDF5 nor GSD, and not text.
    #[error("{} is neither a job file (HDF5), a GSD file nor an extended XYZ text", path.display())]
    UnknownFormat { path: PathBuf },
    /// Its SHA-256 is `sha256` now, not the job's `expected`.
    #[error(
        "{} changed since the campaign file was read (SHA-256 {}..., the job's {}...): run the campaign again (the changed file \
         is a new job)",
        path.display(),
        &sha256[..12.min(sha256.len())],
        &expected[..12.min(expected.len())]
    )]
    Changed { path: PathBuf, sha256: String, expected: String },
    /// An HDF5 file the store cannot open as a job file (the store's error names the path).
    #[error("{error}")]
    JobFile { path: PathBuf, error: StoreError },
    /// An HDF5 file without a job's kind.
    #[error("{} is not a job file of a rodpack store: give a packing job's file (STORE/jobs/<id>.h5 of a packing)", path.display())]
    NotAJobFile { path: PathBuf },
    /// Another kind of job's file.
    #[error("{} is a {kind} job's file: give a packing job's file (STORE/jobs/<id>.h5 of a packing)", path.display())]
    NotAPacking { path: PathBuf, kind: String },
    /// A packing job's file whose job is not done.
    #[error("{}: the packing is {}, not done: run its campaign first", path.display(), status.as_str())]
    PackingNotDone { path: PathBuf, status: Status },
    /// A done packing job's file without its state.
    #[error("{}: the packing keeps no state", path.display())]
    NoState { path: PathBuf },
    /// A packing job's state that does not decode.
    #[error("{}: unreadable state ({error})", path.display())]
    UnreadableState { path: PathBuf, error: crate::kept::KeptError },
    /// A GSD or XYZ file that does not read as a frame of rods.
    #[error("{}: {error}", path.display())]
    Frame { path: PathBuf, error: ExportError },
    /// A frame with shear (strain or cell tilt not zero).
    #[error(
        "{} holds a sheared configuration (strain {strain}, cell tilt {tilt}): a packing starts unsheared. Export the packing \
         itself (`rodpack export STORE/jobs/<packing id>.h5`), not a shear job's state",
        path.display()
    )]
    Sheared { path: PathBuf, strain: f64, tilt: f64 },
    /// A frame's rods, remade from the model, that the engine refuses.
    #[error("{0}")]
    Engine(EngineError),
}

/// How a file's rods are not the model's mixture ([`describe`]). Its `Display` is the message users see
/// (after the file's path).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NotTheModel {
    #[error("it holds {n} rods: a packing needs at least 2")]
    TooFewRods { n: usize },
    #[error(
        "rod {rod} has diameter {diameter}: the model's rods have diameters {SMALL_DIAMETER} and {LARGE_DIAMETER} (MODEL.md), lengths \
         in the small diameter"
    )]
    Diameter { rod: usize, diameter: f64 },
    #[error(
        "it holds {large} rods of diameter {LARGE_DIAMETER} and {small} of diameter {SMALL_DIAMETER}: the model's mixture is half and \
         half ({} of diameter {LARGE_DIAMETER})",
        (large + small) / 2
    )]
    Mixture { large: usize, small: usize },
    #[error(
        "rods of more than one aspect ratio: rod {rod} has length {length} and diameter {diameter} (aspect ratio {}), others {alpha}: \
         the model's rods share one",
        length / diameter
    )]
    AspectRatios { rod: usize, length: f64, diameter: f64, alpha: f64 },
}

/// What a source file holds.
#[derive(Clone, Debug)]
pub enum Source {
    /// A finished packing job's engine state.
    Job(Box<SystemState>),
    /// An XYZ or GSD frame, its rods as the file gives them.
    Frame(Configuration),
}

impl Source {
    pub fn configuration(&self) -> &Configuration {
        match self {
            Source::Job(s) => &s.configuration,
            Source::Frame(c) => c,
        }
    }
}

/// The first bytes of an HDF5 file.
const HDF5_SIGNATURE: &[u8] = b"\x89HDF\r\n\x1a\n";

/// The file at `path`: the SHA-256 of its bytes and what it holds. Refused, saying why: a file that cannot
/// be read, one of another format, a sheared frame, a job file that is not a finished packing.
pub fn read(path: &Path) -> Result<(String, Source), ImportError> {
    let bytes = std::fs::read(path).map_err(|error| match error.kind() {
        std::io::ErrorKind::NotFound => ImportError::Missing { path: path.into(), error },
        _ => ImportError::Unreadable { path: path.into(), error },
    })?;
    let sha256 = crate::jobs::hex_sha256(&bytes);
    let source = if bytes.starts_with(HDF5_SIGNATURE) {
        job_state(path)?
    } else if rodpack_export::gsd::is_gsd(&bytes) {
        frame(rodpack_export::gsd::read_frame(&bytes), path)?
    } else {
        let text = std::str::from_utf8(&bytes).map_err(|_| ImportError::UnknownFormat { path: path.into() })?;
        frame(rodpack_export::xyz::read_rods(text), path)?
    };
    Ok((sha256, source))
}

/// A packing job file's state.
fn job_state(path: &Path) -> Result<Source, ImportError> {
    let (kind, status, bytes) = read_job_file(path).map_err(|error| ImportError::JobFile { path: path.into(), error })?;
    if kind.is_empty() {
        return Err(ImportError::NotAJobFile { path: path.into() });
    }
    if kind != "packing" {
        return Err(ImportError::NotAPacking { path: path.into(), kind });
    }
    if status != Status::Done {
        return Err(ImportError::PackingNotDone { path: path.into(), status });
    }
    let bytes = bytes.ok_or_else(|| ImportError::NoState { path: path.into() })?;
    let state =
        crate::kept::decode::<()>(&bytes).map(|s| s.0).map_err(|error| ImportError::UnreadableState { path: path.into(), error })?;
    Ok(Source::Job(Box::new(state)))
}

/// An exported frame's rods, refused when sheared.
fn frame(read: rodpack_export::Result<rodpack_export::Frame>, path: &Path) -> Result<Source, ImportError> {
    let frame_error = |error| ImportError::Frame { path: path.into(), error };
    let f = read.map_err(frame_error)?;
    if f.strain != 0.0 || f.tilt != 0.0 {
        return Err(ImportError::Sheared { path: path.into(), strain: f.strain, tilt: f.tilt });
    }
    f.configuration().map(Source::Frame).map_err(frame_error)
}

/// What the rods of a file are: their number, aspect ratio and volume fraction (the rods remade by
/// [`model_shapes`]). Refused, saying how, when they are not the model's mixture.
pub fn describe(c: &Configuration) -> Result<(usize, f64, f64), NotTheModel> {
    let n = c.len();
    if n < 2 {
        return Err(NotTheModel::TooFewRods { n });
    }
    let close = |a: f64, b: f64| (a - b).abs() <= RELATIVE_TOLERANCE * b.abs().max(1.0);
    let mut large = 0;
    for (k, s) in c.shapes.iter().enumerate() {
        if close(s.diameter, LARGE_DIAMETER) {
            large += 1;
        } else if !close(s.diameter, SMALL_DIAMETER) {
            return Err(NotTheModel::Diameter { rod: k, diameter: s.diameter });
        }
    }
    if large != n / 2 {
        return Err(NotTheModel::Mixture { large, small: n - large });
    }
    // a small rod's length is alpha itself (l = alpha d), exactly as rodpack writes it
    let first = c.shapes.iter().find(|s| model_diameter(s.diameter) == SMALL_DIAMETER).unwrap_or(&c.shapes[0]);
    let alpha = first.length / model_diameter(first.diameter);
    if let Some((k, s)) = c.shapes.iter().enumerate().find(|(_, s)| !close(s.length / s.diameter, alpha)) {
        return Err(NotTheModel::AspectRatios { rod: k, length: s.length, diameter: s.diameter, alpha });
    }
    let shapes = model_shapes(c, alpha);
    let phi = shapes.iter().map(Shape::volume).sum::<f64>() / c.bx.volume();
    // to 12 significant digits: the box made from phi (an edge `(V/phi)^(1/3)`) gives it back only to a few
    // ulps, 0.7599999999999999 for 0.76, and analysis groups packings by their phi
    let phi: f64 = format!("{phi:.11e}").parse().expect("a number reads back");
    Ok((n, alpha, phi))
}

/// The rods of `c` remade from the model at `alpha`: diameter 1 or 1.4 as each is nearest, `l = alpha d`,
/// unit mass (what a file rounds, such as a GSD's `float32` values, made exact again).
pub fn model_shapes(c: &Configuration, alpha: f64) -> Vec<Shape> {
    c.shapes.iter().map(|s| Shape::with_aspect_ratio(model_diameter(s.diameter), alpha)).collect()
}

/// The model's diameter nearest `d`: 1 or 1.4.
fn model_diameter(d: f64) -> f64 {
    if d > 0.5 * (SMALL_DIAMETER + LARGE_DIAMETER) {
        LARGE_DIAMETER
    } else {
        SMALL_DIAMETER
    }
}

/// One given value of a grid key, or `None` when left out; refused for a list.
fn single<T: Clone>(key: &str, values: Vec<T>, what: &str) -> Result<Option<T>, (String, String)> {
    match values.len() {
        0 => Ok(None),
        1 => Ok(values.into_iter().next()),
        _ => Err((key.to_string(), format!("an imported packing has one {what}: give one value, or leave {key} out to take the file's"))),
    }
}

/// The keys of grid `g` that an import refuses before its file is read, as `(key, message)`.
pub fn refused_keys(g: &PackingGrid) -> Option<(String, String)> {
    let refuse = |key: &str, why: &str| Some((key.to_string(), why.to_string()));
    if g.seed.is_some() {
        return refuse("seed", "an imported packing has no random start: leave seed out");
    }
    if g.start.is_some() {
        return refuse("start", "an imported packing starts from its file: leave start out");
    }
    if g.pressure.is_some() {
        return refuse(
            "pressure",
            "an imported packing is relaxed at its file's phi, and a target pressure would rescale it: leave pressure out (a packing \
             at a target pressure is prepared from a seed: n, alpha, seed and pressure)",
        );
    }
    if g.law.is_some() || g.compression_rate.is_some() {
        return refuse(
            if g.law.is_some() { "law" } else { "compression_rate" },
            "a packing made elsewhere is relaxed as it is, and one jammed with friction is compressed from a seed: leave law out (or from)",
        );
    }
    if g.pressure_tolerance.is_some() {
        return refuse("pressure_tolerance", "applies to target pressures, which an imported packing has none of: leave it out");
    }
    if g.n_min.is_some() {
        return refuse("n_min", "applies to n: auto only, and an imported packing has the file's rods: leave n_min out");
    }
    if g.counts().contains(&RodCount::Auto) {
        return refuse("n", "auto does not apply to an imported packing: give the file's number of rods, or leave n out");
    }
    None
}

/// Check the file's rods against the keys the grid gives and its box against the box rule; returns the
/// import with the campaign's values where given, else the file's. An error is `(key, message)`: the
/// message names the value in the file, the value in the campaign, and the fix.
pub fn check(g: &PackingGrid, path: PathBuf, sha256: String, c: &Configuration) -> Result<ImportedPacking, (String, String)> {
    let (file_n, file_alpha, file_phi) = describe(c).map_err(|e| ("from".to_string(), format!("{}: {e}", path.display())))?;
    let n = single("n", g.counts(), "number of rods")?.map(|n| match n {
        RodCount::Given(n) => n,
        RodCount::Auto => unreachable!("refused before"),
    });
    if let Some(n) = n.filter(|&n| n != file_n) {
        return Err(("n".into(), format!("the file has {file_n} rods, the campaign says {n}: drop n or set it to {file_n}")));
    }
    let differs = |a: f64, b: f64| (a - b).abs() > RELATIVE_TOLERANCE * b.abs();
    let alpha = single("alpha", g.alphas(), "aspect ratio")?;
    if let Some(a) = alpha.filter(|&a| differs(a, file_alpha)) {
        return Err((
            "alpha".into(),
            format!("the file has rods of aspect ratio {file_alpha:?}, the campaign says {a:?}: drop alpha or set it to {file_alpha:?}"),
        ));
    }
    let phi = single("phi", g.phis(), "volume fraction")?;
    if let Some(p) = phi.filter(|&p| differs(p, file_phi)) {
        return Err((
            "phi".into(),
            format!(
                "the file's rods fill {file_phi:?} of its box, the campaign says {p:?}: drop phi or set it to {file_phi:?} \
                 (within a relative {RELATIVE_TOLERANCE:e})"
            ),
        ));
    }
    let alpha = alpha.unwrap_or(file_alpha);
    let shapes = model_shapes(c, alpha);
    if let Err(e) = check_box(&c.bx, &shapes, DEFAULT_SKIN, g.box_rule) {
        let other = BoxRule::ALL.into_iter().find(|r| *r != g.box_rule && check_box(&c.bx, &shapes, DEFAULT_SKIN, *r).is_ok());
        let fix = match other {
            Some(r) => format!("set box_rule: {} or import a larger packing", r.as_str()),
            None => "import a larger packing".to_string(),
        };
        return Err((
            "box_rule".into(),
            format!(
                "the file's box {:.3} x {:.3} x {:.3} does not hold its rods under box_rule {}: {e}; {fix}",
                c.bx.lengths.x,
                c.bx.lengths.y,
                c.bx.lengths.z,
                g.box_rule.as_str()
            ),
        ));
    }
    Ok(ImportedPacking { path, sha256, n: file_n, alpha, phi: phi.unwrap_or(file_phi) })
}

/// The state an imported packing job relaxes from, at rest: the file read again (refused if its hash is no
/// longer `sha256`), a job file's state as it is, a frame's rods remade at `alpha` on the CPU under
/// `options` (its box checked by their box rule).
pub fn start_state(path: &Path, sha256: &str, alpha: f64, options: CpuOptions) -> Result<SystemState, ImportError> {
    let (now, source) = read(path)?;
    if now != sha256 {
        return Err(ImportError::Changed { path: path.into(), sha256: now, expected: sha256.to_string() });
    }
    let mut state = match source {
        Source::Job(state) => *state,
        Source::Frame(c) => {
            let c = Configuration { shapes: model_shapes(&c, alpha), ..c };
            CpuBackend::new(c, ContactParameters::elastic(), options).map_err(ImportError::Engine)?.export_state()
        }
    };
    for v in state.velocities.iter_mut().chain(state.angular_momenta.iter_mut()) {
        *v = Vec3::ZERO;
    }
    Ok(state)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The refusals read as they did when they were strings (the loader quotes them after the path).
    #[test]
    fn a_file_that_is_not_the_model_is_worded_as_before() {
        let words: Vec<String> = [
            NotTheModel::TooFewRods { n: 1 },
            NotTheModel::Diameter { rod: 7, diameter: 2.0 },
            NotTheModel::Mixture { large: 70, small: 80 },
            NotTheModel::AspectRatios { rod: 3, length: 6.0, diameter: 1.0, alpha: 5.0 },
        ]
        .iter()
        .map(ToString::to_string)
        .collect();
        assert_eq!(
            words,
            [
                "it holds 1 rods: a packing needs at least 2",
                "rod 7 has diameter 2: the model's rods have diameters 1 and 1.4 (MODEL.md), lengths in the small diameter",
                "it holds 70 rods of diameter 1.4 and 80 of diameter 1: the model's mixture is half and half (75 of diameter 1.4)",
                "rods of more than one aspect ratio: rod 3 has length 6 and diameter 1 (aspect ratio 6), others 5: the model's rods share one",
            ]
        );
        let path = PathBuf::from("/data/s.xyz");
        let sheared = ImportError::Sheared { path: path.clone(), strain: 0.01, tilt: 0.0 };
        assert_eq!(
            sheared.to_string(),
            "/data/s.xyz holds a sheared configuration (strain 0.01, cell tilt 0): a packing starts unsheared. Export the packing itself \
             (`rodpack export STORE/jobs/<packing id>.h5`), not a shear job's state"
        );
        let not_a_packing = ImportError::NotAPacking { path: path.clone(), kind: "ramp".into() };
        assert_eq!(
            not_a_packing.to_string(),
            "/data/s.xyz is a ramp job's file: give a packing job's file (STORE/jobs/<id>.h5 of a packing)"
        );
        let not_a_job = ImportError::NotAJobFile { path: path.clone() };
        assert_eq!(
            not_a_job.to_string(),
            "/data/s.xyz is not a job file of a rodpack store: give a packing job's file (STORE/jobs/<id>.h5 of a packing)"
        );
        let not_done = ImportError::PackingNotDone { path, status: Status::Failed };
        assert_eq!(not_done.to_string(), "/data/s.xyz: the packing is failed, not done: run its campaign first");
    }
}
