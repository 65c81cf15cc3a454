//! Pressure as a packing's target: the volume fraction is searched for at fixed `N` by affine rescaling of
//! a minimised packing (centres and box), each rescale followed by FIRE from the rescaled packing (a warm
//! start), until the pressure is within a relative tolerance of the target (O'Hern, Silbert, Liu and Nagel,
//! PRE 68, 011306 (2003), who find the jamming point the same way). This module is the search's rule: which
//! volume fraction to try next from the packings minimised so far ([`next_phi`]); the loop that rescales
//! and minimises is [`crate::prepare::prepare_packing`]'s.
//!
//! The rule rests on the harmonic contact law: above jamming the pressure grows linearly with the distance
//! to jamming, `p ~ B (phi - phi_J) / phi` with a bulk modulus `B` that stays finite at jamming, so the
//! line through two jammed packings predicts the target's `phi` (a secant, or regula falsi once the target
//! is bracketed). From a single jammed packing the distance to jamming is read off its overlaps: the
//! affine decompression that would open its mean contact, `phi_J ~ phi (1 - <delta/d_ij>)^3`. Below jamming
//! the pressure is zero and says only that the target lies at a larger `phi`. The steps are bracketed (the
//! densest packing below the target and the loosest above it), bisected when the secant leaves the bracket
//! or three packings in a row fall on one side, and at most [`MAX_EXTRAPOLATION`] in `phi` while the
//! target is not bracketed.

use rodpack_engine::fire::FireStopped;
use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};

/// The relative tolerance on the pressure when the campaign gives none: `|p / p_target - 1| <= 0.05`.
pub const DEFAULT_PRESSURE_TOLERANCE: Real = 0.05;
/// Rescales (each a minimisation) a search takes at most before it gives up.
pub const DEFAULT_MAX_RESCALES: usize = 30;
/// The largest relative change of `phi` in one rescale while the target is not bracketed.
pub const MAX_EXTRAPOLATION: Real = 0.1;
/// The first compression of a packing below jamming, relative in `phi`; it doubles at each further
/// packing below jamming (up to [`MAX_EXTRAPOLATION`]).
pub const FIRST_COMPRESSION: Real = 0.02;
/// A secant step closer than this fraction of the bracket to one of its ends is moved to it, so that the
/// bracket shrinks.
const BRACKET_MARGIN: Real = 0.01;
/// A bracket narrower than this, relative in `phi`, is a jump of the pressure (a rearrangement), not a
/// slope to follow: on a branch of slope `dp/dphi` about 0.07 (alpha 10 near jamming: the crossover
/// study's packings from 1e-5 to 1e-4) it spans `3e-8` in pressure, under 1 % of the lowest targets; that
/// study's search at 1e-4 closed in on such a jump from 4.8e-5 to 1.37e-4 for 20 rescales before this
/// stop. [`jump`] also asks the jump to be wider in pressure than the target's tolerance band.
pub const JUMP_WIDTH: Real = 1e-6;

/// The jamming points `(alpha, phi_J)` measured in this project, the starts of a search that is given no
/// `phi` ([`default_start_phi`]): bidisperse spheres (O'Hern et al. 2003), alpha 1 (docs/model-notes.md,
/// "prepare": jammed at 0.72, not at 0.70), alpha 2 (the straight-line fit of `tests/prepare_starts.rs`),
/// alpha 5, 10 and 20 (the brackets of docs/paper.md), alpha 40 (the paper's packing at 0.11). Guesses to
/// start from, not results: the jamming point moves with `N`, the seed and the protocol.
pub const JAMMING_POINTS: [(Real, Real); 7] =
    [(0.0, 0.64), (1.0, 0.70), (2.0, 0.68), (5.0, 0.565), (10.0, 0.41), (20.0, 0.229), (40.0, 0.11)];
/// A search without `phi` starts this far above the jamming point, relative in `phi`.
pub const DEFAULT_START_ABOVE_JAMMING: Real = 0.03;

/// Where a search starts when given no `phi`: [`DEFAULT_START_ABOVE_JAMMING`] above the jamming point
/// interpolated linearly in [`JAMMING_POINTS`] (beyond alpha 40, `phi_J alpha` held at its value there), to
/// three significant digits (so that a job's canonical text reads as a number a person would write).
pub fn default_start_phi(alpha: Real) -> Real {
    let (last_alpha, last_phi) = JAMMING_POINTS[JAMMING_POINTS.len() - 1];
    let phi_j = if alpha >= last_alpha {
        last_phi * last_alpha / alpha
    } else {
        let k = JAMMING_POINTS.iter().rposition(|&(a, _)| a <= alpha).unwrap_or(0);
        let ((a0, p0), (a1, p1)) = (JAMMING_POINTS[k], JAMMING_POINTS[k + 1]);
        p0 + (p1 - p0) * (alpha - a0) / (a1 - a0)
    };
    let phi = phi_j * (1.0 + DEFAULT_START_ABOVE_JAMMING);
    let scale = (10.0 as Real).powi(2 - phi.log10().floor() as i32);
    (phi * scale).round() / scale
}

/// A target pressure for a preparation (`PrepareSpec::pressure`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PressureTarget {
    /// The target pressure `p = tr(P)/3` of the relaxed packing, in `k_n / d`.
    pub pressure: Real,
    /// Reached when `|p / pressure - 1| <= relative_tolerance`.
    pub relative_tolerance: Real,
    /// Rescales allowed (each is a minimisation).
    pub max_rescales: usize,
}

impl PressureTarget {
    /// A target with the default tolerance and number of rescales.
    pub fn new(pressure: Real) -> Self {
        PressureTarget { pressure, relative_tolerance: DEFAULT_PRESSURE_TOLERANCE, max_rescales: DEFAULT_MAX_RESCALES }
    }

    /// Refused: a pressure that is not positive and finite, or below `floor`, the least pressure a packing
    /// counts as carrying load at (`prepare::pressure_floor`: a target below it could be met by a packing
    /// below jamming that FIRE has not finished deflating); a tolerance outside `(0, 1)`.
    pub fn check(&self, floor: Real) -> Result<(), String> {
        if !(self.pressure > 0.0 && self.pressure.is_finite()) {
            return Err(format!("pressure target {} must be positive and finite", self.pressure));
        }
        if self.pressure < floor {
            return Err(format!(
                "pressure target {:e} is below {floor:e}, the least pressure a relaxed packing counts as jammed at with this FIRE \
                     tolerance (max(1e-6 k_n, 100 fire_tolerance)): give a larger pressure or a smaller fire_tolerance",
                self.pressure
            ));
        }
        if !(self.relative_tolerance > 0.0 && self.relative_tolerance < 1.0) {
            return Err(format!("pressure tolerance {} must lie between 0 and 1", self.relative_tolerance));
        }
        Ok(())
    }

    /// Whether this packing meets the target.
    pub fn reached(&self, p: &SearchPoint) -> bool {
        p.carries_load && (p.pressure / self.pressure - 1.0).abs() <= self.relative_tolerance
    }
}

/// One minimised packing of a search.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchPoint {
    pub phi: Real,
    /// In `k_n / d`.
    pub pressure: Real,
    /// It carries load (`prepare::carries_load`); a packing that does not counts as pressure 0.
    pub carries_load: bool,
    /// Mean `delta / d_ij` over its contacts (0 without contacts).
    pub mean_overlap_ratio: Real,
    /// FIRE iterations of its minimisation (of the start's: the last one, at the start `phi`).
    #[serde(default)]
    pub fire_iterations: u64,
}

impl SearchPoint {
    /// The pressure the rule works with: 0 below jamming.
    fn load(&self) -> Real {
        if self.carries_load {
            self.pressure
        } else {
            0.0
        }
    }
}

/// What a search did, kept with the packing.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PressureSearch {
    /// The target pressure and its relative tolerance.
    pub target: Real,
    pub relative_tolerance: Real,
    /// The final packing meets the target.
    pub converged: bool,
    /// Every minimised packing in order: the start's, then one per rescale (the last is the packing).
    pub points: Vec<SearchPoint>,
    /// Why it stopped short of the target (`None` when converged).
    #[serde(default)]
    pub stop: Option<SearchStopped>,
    /// The `phi` of the packing each decompression started from when it was not the last one minimised:
    /// the loosest jammed packing above the target (one entry per such restart).
    #[serde(default)]
    pub restarts_from: Vec<Real>,
    /// The packing kept when the target was not reached and the last one minimised was not the nearest
    /// jammed packing to it: that packing's point (`None` otherwise; the packing is then the last point).
    #[serde(default)]
    pub kept: Option<SearchPoint>,
    /// The start's minimisation was taken from where a search of the same start kept it
    /// ([`crate::prepare::SearchKeeping::start`]): its iterations count in the first point, its wall time
    /// is that search's.
    #[serde(default)]
    pub shared_start: bool,
}

/// Why a pressure search stopped short of its target. Its `Display` is the reason in words, as the
/// packing's warning gives it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SearchStopped {
    /// The minimisation at `phi` did not converge, for this reason.
    FireNotConverged { phi: Real, stop: Option<FireStopped> },
    /// It took the most rescales allowed ([`PressureTarget::max_rescales`]).
    MaxRescales { rescales: usize },
    /// The next `phi` needs a box of `n` rods that breaks the box rule (the rule's own words in `reason`).
    BoxRule { phi: Real, n: usize, reason: String },
    /// The target lies in a jump of the pressure: the packings below and above it are less than
    /// [`JUMP_WIDTH`] apart in `phi` ([`jump`]).
    Jump { below: SearchPoint, above: SearchPoint },
}

impl std::fmt::Display for SearchStopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SearchStopped::FireNotConverged { phi, stop } => {
                write!(f, "FIRE did not converge at phi {phi:.6}: ")?;
                match stop {
                    Some(stop) => stop.fmt(f),
                    None => f.write_str("not converged"),
                }
            }
            SearchStopped::MaxRescales { rescales } => write!(f, "{rescales} rescales, the most allowed"),
            SearchStopped::BoxRule { phi, n, reason } => {
                write!(f, "the target needs phi {phi:.4} or more, where the box of {n} rods breaks the box rule ({reason}): give more rods")
            }
            SearchStopped::Jump { below, above } => write!(
                f,
                "the target lies in a jump of the pressure from {:.3e} at phi {:.7} to {:.3e} at phi {:.7} (a rearrangement): another seed, or \
                 more rods, or a wider pressure_tolerance",
                below.load(),
                below.phi,
                above.pressure,
                above.phi
            ),
        }
    }
}

impl PressureSearch {
    /// Rescales made (the minimisations after the start's).
    pub fn rescales(&self) -> usize {
        self.points.len().saturating_sub(1)
    }

    /// The search's end in words, for the packing it left at `phi` with this `pressure`: reached or not,
    /// and why not (the job's log line and the packing's warning both say it so).
    pub fn summary(&self, pressure: Real, phi: Real) -> String {
        let head = format!(
            "pressure target {:e} {}: pressure {pressure:.4e} at phi {phi:.6} after {} rescales",
            self.target,
            if self.converged { "reached" } else { "not reached" },
            self.rescales()
        );
        if self.converged {
            return head;
        }
        format!(
            "{head} ({}){}",
            self.stop.as_ref().map_or_else(|| "no reason given".to_string(), SearchStopped::to_string),
            if self.kept.is_some() { "; the packing is the loosest jammed one above the target, not the last minimised" } else { "" }
        )
    }

    /// The `phi` of every packing minimised, in order (`0.231000 -> 0.232100 -> ...`).
    pub fn path(&self) -> String {
        let phis: Vec<String> = self.points.iter().map(|q| format!("{:.6}", q.phi)).collect();
        phis.join(" -> ")
    }
}

/// The packings nearest the target in `phi` below it and above it, of those minimised so far.
fn bracket(target: Real, points: &[SearchPoint]) -> (Option<&SearchPoint>, Option<&SearchPoint>) {
    let by_phi = |a: &&SearchPoint, b: &&SearchPoint| a.phi.total_cmp(&b.phi);
    let lo = points.iter().filter(|q| q.load() < target).max_by(by_phi);
    let hi = points.iter().filter(|q| q.load() > target).min_by(by_phi);
    (lo, hi)
}

/// The packings below and above the target when the one above lies less than [`JUMP_WIDTH`] above the
/// one below in `phi` and their pressures differ by more than the target's band (`relative_tolerance` on
/// either side): the target lies in a jump of the pressure, which no rescale between them resolves. A
/// bracket the wrong way round (the packing above the target at the lower `phi`: two branches of a
/// path-dependent `p(phi)`) is none: the search bisects it.
pub fn jump(target: Real, relative_tolerance: Real, points: &[SearchPoint]) -> Option<(SearchPoint, SearchPoint)> {
    match bracket(target, points) {
        (Some(lo), Some(hi))
            if hi.phi >= lo.phi && hi.phi - lo.phi < JUMP_WIDTH * hi.phi && hi.pressure - lo.load() > 2.0 * relative_tolerance * target =>
        {
            Some((*lo, *hi))
        }
        _ => None,
    }
}

/// The volume fraction to try next for `target` (in `k_n / d`), from the packings minimised so far (at
/// least one); see the module page for the rule.
pub fn next_phi(target: Real, points: &[SearchPoint]) -> Real {
    let (lo, hi) = bracket(target, points);
    let estimate = secant(target, lo, hi, points);
    match (lo, hi) {
        (Some(lo), Some(hi)) => {
            let width = hi.phi - lo.phi;
            let one_sided = points.len() >= 3 && {
                let side = |q: &SearchPoint| q.load() < target;
                let last = &points[points.len() - 3..];
                last.iter().all(|q| side(q) == side(&last[0]))
            };
            match estimate {
                Some(e) if !one_sided && e > lo.phi && e < hi.phi => {
                    e.clamp(lo.phi + BRACKET_MARGIN * width, hi.phi - BRACKET_MARGIN * width)
                }
                _ => 0.5 * (lo.phi + hi.phi),
            }
        }
        // every packing above the target: decompress
        (None, Some(hi)) => {
            let e = estimate.filter(|e| *e < hi.phi).unwrap_or(hi.phi * (1.0 - FIRST_COMPRESSION));
            e.max(hi.phi * (1.0 - MAX_EXTRAPOLATION))
        }
        // every packing below the target: compress
        (Some(lo), None) => {
            let below = points.iter().filter(|q| !q.carries_load).count();
            let growth = (FIRST_COMPRESSION * (1u64 << below.saturating_sub(1).min(16)) as Real).min(MAX_EXTRAPOLATION);
            let e = estimate.filter(|e| *e > lo.phi).unwrap_or(lo.phi * (1.0 + growth));
            e.min(lo.phi * (1.0 + MAX_EXTRAPOLATION))
        }
        // every packing exactly at the target (not reached only through a tolerance of 0): stay
        (None, None) => points.last().map_or(Real::NAN, |q| q.phi),
    }
}

/// The `phi` of the target on the line `p = s (phi - phi_J)`: through the bracket's ends when both carry
/// load, else through the two jammed packings nearest the target in `log p`, else from the overlaps of
/// the one jammed packing; `None` below jamming or for a line that does not rise.
fn secant(target: Real, lo: Option<&SearchPoint>, hi: Option<&SearchPoint>, points: &[SearchPoint]) -> Option<Real> {
    let line = |a: &SearchPoint, b: &SearchPoint| {
        let slope = (b.pressure - a.pressure) / (b.phi - a.phi);
        (slope > 0.0 && slope.is_finite()).then(|| a.phi + (target - a.pressure) / slope)
    };
    if let (Some(lo), Some(hi)) = (lo, hi) {
        if lo.carries_load && hi.carries_load {
            return line(lo, hi);
        }
    }
    let mut jammed: Vec<&SearchPoint> = points.iter().filter(|q| q.carries_load && q.pressure > 0.0).collect();
    jammed.sort_by(|a, b| (a.pressure / target).ln().abs().total_cmp(&(b.pressure / target).ln().abs()));
    match jammed.as_slice() {
        [a, b, ..] if a.phi != b.phi => line(a, b).or_else(|| from_overlaps(target, a)),
        [a, ..] => from_overlaps(target, a),
        [] => None,
    }
}

/// From one jammed packing: its jamming point read off its mean overlap, `phi_J = phi (1 - <delta/d_ij>)^3`,
/// and the target's `phi` on the line from there through the packing.
fn from_overlaps(target: Real, a: &SearchPoint) -> Option<Real> {
    let eps = a.mean_overlap_ratio;
    if !(eps > 0.0 && eps < 1.0) {
        return None;
    }
    let phi_j = a.phi * (1.0 - eps).powi(3);
    Some(phi_j + (a.phi - phi_j) * target / a.pressure)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A search's stop reads as its reason did when it was a string (the packing's warning quotes it).
    #[test]
    fn a_search_stop_reads_as_its_reason_did() {
        let limit = rodpack_engine::fire::FireStopped::MaxIterations { iterations: 1000 };
        let words = |s: SearchStopped| s.to_string();
        assert_eq!(
            words(SearchStopped::FireNotConverged { phi: 0.7412345678, stop: Some(limit) }),
            "FIRE did not converge at phi 0.741235: reached 1000 iterations"
        );
        assert_eq!(
            words(SearchStopped::FireNotConverged { phi: 0.74, stop: None }),
            "FIRE did not converge at phi 0.740000: not converged"
        );
        assert_eq!(words(SearchStopped::MaxRescales { rescales: 30 }), "30 rescales, the most allowed");
        let at = |phi, pressure| SearchPoint { phi, pressure, carries_load: true, mean_overlap_ratio: 0.0, fire_iterations: 0 };
        assert_eq!(
            words(SearchStopped::Jump { below: at(0.4181061, 4.803e-5), above: at(0.4181064, 1.3638e-4) }),
            "the target lies in a jump of the pressure from 4.803e-5 at phi 0.4181061 to 1.364e-4 at phi 0.4181064 (a rearrangement): \
             another seed, or more rods, or a wider pressure_tolerance"
        );
        assert_eq!(
            words(SearchStopped::BoxRule { phi: 0.81234, n: 150, reason: "too small".into() }),
            "the target needs phi 0.8123 or more, where the box of 150 rods breaks the box rule (too small): give more rods"
        );
    }

    /// A packing on the line `p = s (phi - phi_J)` above jamming, whose mean overlap is the affine one
    /// times `affine` (below 1: the packing relaxes non-affinely).
    fn packing(phi: Real, s: Real, phi_j: Real, affine: Real) -> SearchPoint {
        let p = s * (phi - phi_j);
        let eps = if p > 0.0 { affine * (1.0 - (phi_j / phi).cbrt()) } else { 0.0 };
        SearchPoint { phi, pressure: p.max(1e-12), carries_load: p > 1e-6, mean_overlap_ratio: eps, fire_iterations: 0 }
    }

    /// Rescales `next_phi` needs from `phi0` to within 5 % of `target`, on the line (`None`: not in 40).
    fn rescales(target: Real, phi0: Real, s: Real, phi_j: Real, affine: Real) -> Option<usize> {
        let mut points = vec![packing(phi0, s, phi_j, affine)];
        let t = PressureTarget::new(target);
        for k in 0..40 {
            if t.reached(points.last().unwrap()) {
                return Some(k);
            }
            let phi = next_phi(target, &points);
            points.push(packing(phi, s, phi_j, affine));
        }
        None
    }

    #[test]
    fn on_the_harmonic_line_the_search_takes_a_few_rescales_from_either_side_of_jamming() {
        // alpha 20 in docs/paper.md: p rises by about 0.06 per 0.01 in phi above phi_J ~ 0.229
        let (s, phi_j) = (0.06 / 0.01, 0.229);
        let mut most = 0;
        for target in [1e-5, 1e-4, 1e-3] {
            for phi0 in [0.22, 0.23, 0.24, 0.26, 0.29] {
                for affine in [1.0, 0.5] {
                    let k = rescales(target, phi0, s, phi_j, affine);
                    assert!(k.is_some_and(|k| k <= 6), "target {target:e} from phi {phi0} (affine {affine}): {k:?} rescales");
                    most = most.max(k.unwrap());
                }
            }
        }
        eprintln!("at most {most} rescales");
    }

    #[test]
    fn an_exact_overlap_estimate_lands_on_the_target_in_one_rescale() {
        // affine overlaps: the one-packing estimate is the line itself (from within the extrapolation limit)
        let k = rescales(1e-4, 0.24, 6.0, 0.229, 1.0).unwrap();
        assert_eq!(k, 1);
    }

    #[test]
    fn the_steps_stay_inside_the_bracket_and_within_the_extrapolation_limit() {
        let below = SearchPoint { phi: 0.5, pressure: 1e-12, carries_load: false, mean_overlap_ratio: 0.0, fire_iterations: 0 };
        let next = next_phi(1e-4, &[below]);
        assert!((next / 0.5 - 1.0 - FIRST_COMPRESSION).abs() < 1e-12, "{next}");
        let far = SearchPoint { phi: 0.6, pressure: 1.0, carries_load: true, mean_overlap_ratio: 0.5, fire_iterations: 0 };
        let next = next_phi(1e-4, &[far]);
        assert!((next / 0.6 - 1.0 + MAX_EXTRAPOLATION).abs() < 1e-12, "a decompression is capped: {next}");
        let above = SearchPoint { phi: 0.52, pressure: 1e-2, carries_load: true, mean_overlap_ratio: 0.01, fire_iterations: 0 };
        let next = next_phi(1e-4, &[below, above]);
        assert!(next > 0.5 && next < 0.52, "{next}");
    }

    #[test]
    fn the_default_start_lies_just_above_the_measured_jamming_points() {
        assert_eq!([1.0, 5.0, 20.0, 40.0].map(default_start_phi), [0.721, 0.582, 0.236, 0.113]);
        // between the points, and beyond the last with phi_J alpha held
        assert!(default_start_phi(7.0) < 0.582 && default_start_phi(7.0) > 0.41);
        assert_eq!(default_start_phi(80.0), 0.0567);
    }

    #[test]
    fn targets_outside_the_physics_are_refused() {
        assert!(PressureTarget::new(-1e-4).check(1e-6).is_err());
        assert!(PressureTarget::new(Real::INFINITY).check(1e-6).is_err());
        let low = PressureTarget::new(1e-7).check(1e-6).unwrap_err();
        assert!(low.contains("below 1e-6"), "{low}");
        assert!(PressureTarget { relative_tolerance: 0.0, ..PressureTarget::new(1e-4) }.check(1e-6).is_err());
        assert!(PressureTarget::new(1e-4).check(1e-6).is_ok());
    }

    /// The crossover study's search at 1e-4 (seed 2, alpha 10): a bracket from 4.8e-5 to 1.37e-4 in
    /// pressure, closing on 0.418106 in phi, is a jump once under `JUMP_WIDTH` wide, not before; a wide
    /// bracket or a one-sided search is none.
    #[test]
    fn a_bracket_narrower_than_the_jump_width_is_a_jump() {
        let at = |phi, pressure| SearchPoint { phi, pressure, carries_load: true, mean_overlap_ratio: 0.0, fire_iterations: 0 };
        let start = [at(0.422, 4.97e-4), at(0.418093, 7.47e-5)];
        let with = |above: Real| [&start[..], &[at(0.418106, 4.803e-5), at(above, 1.3638e-4)]].concat();
        assert_eq!(jump(1e-4, 0.05, &with(0.418118)), None, "3e-5 apart: a slope to follow");
        let (below, above) = jump(1e-4, 0.05, &with(0.4181063)).expect("3e-7 apart: a jump");
        assert_eq!((below.phi, above.phi), (0.418106, 0.4181063));
        assert_eq!(jump(1e-4, 0.05, &start[..1]), None, "nothing below the target yet");
        // the same bracket for a target outside it: the bracket of that target is another
        assert_eq!(jump(1e-3, 0.05, &with(0.4181063)), None);
        // a bracket the wrong way round (7.47e-5 at 0.418093 below 4.80e-5 at 0.418106 in phi) is bisected
        assert_eq!(jump(6e-5, 0.05, &with(0.4181063)), None);
        // a step within the target's band is a slope, however narrow
        let band = [&start[..], &[at(0.418106, 0.99e-4), at(0.4181061, 1.01e-4)]].concat();
        assert_eq!(jump(1e-4, 0.05, &band), None);
    }
}
