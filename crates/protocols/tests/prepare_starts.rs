//! The preparations' ensemble: whether two ways of preparing give the same kind of packing (a converged
//! FIRE minimum at the requested volume fraction, with the same contact number without rattlers,
//! pressure and jamming point within the seed-to-seed spread). Compared: FIRE with the preparation's
//! rotational inertia against the rods' own (they agree); the two starts, `Start::Random` and
//! `Start::Compress` (they do not: compression gives more contacts and more pressure, the measured
//! difference's sign is tested; slow, `scripts/test --long`). And the random start through
//! `prepare_packing` is the old `prepare`, to the bit.

use rodpack_engine::fire::FireStopped;
use rodpack_engine::prelude::*;
use rodpack_protocols::prepare::{prepare, prepare_packing, prepare_packing_with, PrepareResult, PrepareSpec, Start};

const N: usize = 150;
const ALPHA: Real = 2.0;
const TOLERANCE: Real = 1e-9;
const SEEDS: [u64; 4] = [1, 2, 3, 4];
/// Above the jamming point of alpha 2 (about 0.70 at this N).
const PHIS: [Real; 3] = [0.74, 0.77, 0.80];

fn spec(phi: Real, seed: u64, start: Start) -> PrepareSpec {
    let s = PrepareSpec::new(N, ALPHA, phi, seed);
    PrepareSpec { start, fire: FireOptions { force_tolerance: TOLERANCE, ..s.fire }, ..s }
}

fn prepared(spec: &PrepareSpec) -> PrepareResult {
    let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
    prepare_packing(&mut b, spec, &mut |_| {}).unwrap()
}

fn mean_and_error(x: &[Real]) -> (Real, Real) {
    let n = x.len() as Real;
    let m = x.iter().sum::<Real>() / n;
    let var = x.iter().map(|v| (v - m) * (v - m)).sum::<Real>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// The jamming point of `p = a (phi - phi_J)` fitted by least squares to `(phi, p)`.
fn jamming_point(points: &[(Real, Real)]) -> Real {
    let n = points.len() as Real;
    let (mx, my) = (points.iter().map(|p| p.0).sum::<Real>() / n, points.iter().map(|p| p.1).sum::<Real>() / n);
    let sxy: Real = points.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: Real = points.iter().map(|(x, _)| (x - mx) * (x - mx)).sum();
    mx - my / (sxy / sxx)
}

/// A preparation asked to stop (a signal to `campaign run`) ends without a packing and says so, from
/// either start: a compression takes no further step and its final minimisation does not run.
#[test]
fn an_interrupted_preparation_is_no_packing_and_says_so() {
    let stop = std::sync::atomic::AtomicBool::new(true);
    for start in [Start::Random, Start::default_compression()] {
        let spec = spec(0.77, 1, start);
        let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
        let r = prepare_packing_with(&mut b, &spec, &mut |_| {}, Some(&stop)).unwrap();
        assert!(r.fire.interrupted() && !r.fire.converged, "{start:?}: {:?}", r.fire);
        assert_eq!(r.fire.stop, Some(FireStopped::Interrupted));
        if let Start::Compress(_) = start {
            assert!(r.compression_steps <= 1, "{} compression steps after the stop", r.compression_steps);
        }
    }
}

#[test]
fn the_random_start_through_prepare_packing_is_the_old_prepare() {
    let s = spec(0.77, 2, Start::Random);
    let mut b = CpuBackend::new(s.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
    let old = prepare(&mut b, &s.fire).unwrap();
    let new = prepared(&s);
    assert_eq!(format!("{:?}", old.state), format!("{:?}", new.state));
    assert_eq!((old.fire.iterations, new.compression_steps), (new.fire.iterations, 0));
}

/// Per phi of [`PHIS`], `(phi, z without rattlers, pressure)` as means and standard errors over [`SEEDS`],
/// and the pressure fit's `phi_J`, of the packings of `spec_of(phi, seed)`.
struct Ensemble {
    rows: Vec<(Real, (Real, Real), (Real, Real))>,
    phi_j: Real,
}

fn ensemble(what: &str, spec_of: impl Fn(Real, u64) -> PrepareSpec) -> Ensemble {
    let (mut rows, mut points) = (Vec::new(), Vec::new());
    for &phi in &PHIS {
        let runs: Vec<PrepareResult> = SEEDS.iter().map(|&seed| prepared(&spec_of(phi, seed))).collect();
        for (r, &seed) in runs.iter().zip(&SEEDS) {
            assert!(r.fire.converged && r.jammed, "{what} phi {phi}: {:?}", r.fire);
            // the final box is the random start's, to the bit
            let random_box = spec(phi, seed, Start::Random).initial_configuration().unwrap().bx;
            assert_eq!(r.state.configuration.bx, random_box);
            points.push((phi, r.pressure));
        }
        let z = mean_and_error(&runs.iter().map(|r| r.contact_number_without_rattlers).collect::<Vec<_>>());
        let p = mean_and_error(&runs.iter().map(|r| r.pressure).collect::<Vec<_>>());
        let iterations = mean_and_error(&runs.iter().map(|r| r.cost.steps as Real).collect::<Vec<_>>());
        eprintln!(
            "{what} phi {phi}: z_nr {:.3} +- {:.3}, p {:.4e} +- {:.1e}, FIRE iterations {:.0} +- {:.0}",
            z.0, z.1, p.0, p.1, iterations.0, iterations.1
        );
        rows.push((phi, z, p));
    }
    let phi_j = jamming_point(&points);
    eprintln!("{what}: phi_J {phi_j:.4} (alpha phi_J {:.3})", ALPHA * phi_j);
    Ensemble { rows, phi_j }
}

/// `z` without rattlers and the pressure agree within 4 standard errors (plus 2 %) at each phi, and
/// `phi_J` within 0.01.
fn assert_same_ensemble(a: &Ensemble, b: &Ensemble) {
    for (r, c) in a.rows.iter().zip(&b.rows) {
        for (what, x, y) in [("z without rattlers", r.1, c.1), ("pressure", r.2, c.2)] {
            let sigma = (x.1 * x.1 + y.1 * y.1).sqrt();
            assert!((x.0 - y.0).abs() < 4.0 * sigma + 0.02 * x.0.abs(), "phi {}: {what} {:?} vs {:?}", r.0, x, y);
        }
    }
    assert!((a.phi_j - b.phi_j).abs() < 0.01, "phi_J: {} vs {}", a.phi_j, b.phi_j);
}

/// The preparation's FIRE inertia (`FireOptions::preparation`) finds the packings of the rods' own: FIRE
/// minima both, of the same ensemble. Measured (docs/model-notes.md): see the numbers printed with
/// `--nocapture`.
#[test]
fn the_preparation_inertia_and_the_rods_own_reach_the_same_packings() {
    let own = ensemble("rods' own inertia", |phi, seed| {
        let s = spec(phi, seed, Start::Random);
        PrepareSpec { fire: FireOptions { rotational_inertia: 1.0, ..s.fire }, ..s }
    });
    let preparation = ensemble("preparation inertia", |phi, seed| spec(phi, seed, Start::Random));
    assert_same_ensemble(&own, &preparation);
}

/// The two starts are not one ensemble (docs/model-notes.md): compression reaches packings with more
/// contacts and more pressure at the same phi. Measured (`--ignored --nocapture`, at the commit after
/// `5636f77`): `z` without rattlers higher by 0.28, 0.29 and 0.44 at phi 0.74, 0.77 and 0.80 (2.8, 2.1 and
/// 4.4 standard errors of the difference), the pressure by 8, 10 and 11 % (1.9, 2.0 and 4.5 standard
/// errors); over the three phis, 5.1 and 4.6 standard errors; with the random sequential addition's older stream and the rods' own FIRE inertia
/// (docs/model-notes.md) the same signs at 2 to 5 standard errors. Tested: the sign at every phi, and the mean difference over the phis at more than 2 of its
/// standard errors. About a minute.
#[test]
#[ignore = "slow (about a minute): scripts/test --long"]
fn compression_reaches_more_contacts_and_more_pressure_than_the_random_start() {
    let random = ensemble("random", |phi, seed| spec(phi, seed, Start::Random));
    let compress = ensemble("compress", |phi, seed| spec(phi, seed, Start::default_compression()));
    let z = |e: &Ensemble| e.rows.iter().map(|r| r.1).collect::<Vec<_>>();
    let p = |e: &Ensemble| e.rows.iter().map(|r| r.2).collect::<Vec<_>>();
    assert_higher("z without rattlers", &z(&random), &z(&compress));
    assert_higher("pressure", &p(&random), &p(&compress));
}

/// `higher` (mean and standard error per phi of [`PHIS`]) above `lower` at every phi, and on average over
/// the phis by more than 2 standard errors of that average.
fn assert_higher(what: &str, lower: &[(Real, Real)], higher: &[(Real, Real)]) {
    let differences: Vec<(Real, Real)> = lower.iter().zip(higher).map(|(x, y)| (y.0 - x.0, x.1.hypot(y.1))).collect();
    for (phi, (d, sigma)) in PHIS.iter().zip(&differences) {
        eprintln!("phi {phi}: {what} compress - random {d:.4e} ({:.1} standard errors)", d / sigma);
        assert!(*d > 0.0, "phi {phi}: {what} lower after compression by {d:e} (standard error {sigma:e})");
    }
    let k = differences.len() as Real;
    let mean = differences.iter().map(|d| d.0).sum::<Real>() / k;
    let error = differences.iter().map(|d| d.1 * d.1).sum::<Real>().sqrt() / k;
    assert!(mean > 2.0 * error, "{what}: mean difference {mean:e}, standard error {error:e}");
}
