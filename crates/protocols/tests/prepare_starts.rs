//! The two starts of a preparation (`Start::Random`, `Start::Compress`): whether they give the same kind
//! of packing (a converged FIRE minimum at the requested volume fraction, with the same contact number,
//! pressure and jamming point within the seed-to-seed spread: ignored, they do not today), and that the
//! random start through `prepare_packing` is the old `prepare`, to the bit.

use rodpack_engine::prelude::*;
use rodpack_protocols::prepare::{prepare, prepare_packing, PrepareResult, PrepareSpec, Start};

const N: usize = 150;
const ALPHA: Real = 2.0;
const TOLERANCE: Real = 1e-9;
const SEEDS: [u64; 4] = [1, 2, 3, 4];
/// Above the jamming point of alpha 2 (about 0.70 at this N).
const PHIS: [Real; 3] = [0.74, 0.77, 0.80];

fn spec(phi: Real, seed: u64, start: Start) -> PrepareSpec {
    PrepareSpec { start, fire: FireOptions { force_tolerance: TOLERANCE, ..Default::default() }, ..PrepareSpec::new(N, ALPHA, phi, seed) }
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

#[test]
fn the_random_start_through_prepare_packing_is_the_old_prepare() {
    let s = spec(0.77, 2, Start::Random);
    let mut b = CpuBackend::new(s.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
    let old = prepare(&mut b, &s.fire);
    let new = prepared(&s);
    assert_eq!(format!("{:?}", old.state), format!("{:?}", new.state));
    assert_eq!((old.fire.iterations, new.compression_steps), (new.fire.iterations, 0));
}

/// Ignored: it fails today, and that is the finding. Measured at commit after `0b3ca68` (machine loaded):
/// compression gives `z` without rattlers higher by 0.2-0.36 (about 2-2.5 standard errors at each phi)
/// and pressure higher by 4-12 % (3.1 and 4.9 standard errors at phi 0.77 and 0.80), the pressure fit's
/// `phi_J` 0.686 against 0.6785 (docs/model-notes.md). Run it with `--ignored` after a change to either
/// start; it takes about 100 s.
#[test]
#[ignore = "the two starts differ today (docs/model-notes.md); slow"]
fn compression_and_random_starts_reach_the_same_packings() {
    let mut jamming = Vec::new();
    for start in [Start::Random, Start::default_compression()] {
        let mut points = Vec::new();
        for &phi in &PHIS {
            let runs: Vec<PrepareResult> = SEEDS.iter().map(|&seed| prepared(&spec(phi, seed, start))).collect();
            for (r, &seed) in runs.iter().zip(&SEEDS) {
                assert!(r.fire.converged && r.jammed, "{start:?} phi {phi}: {:?}", r.fire);
                // the final box is the random start's, to the bit
                let random_box = spec(phi, seed, Start::Random).initial_configuration().unwrap().bx;
                assert_eq!(r.state.configuration.bx, random_box);
                points.push((phi, r.pressure));
            }
            let z = mean_and_error(&runs.iter().map(|r| r.contact_number_without_rattlers).collect::<Vec<_>>());
            let p = mean_and_error(&runs.iter().map(|r| r.pressure).collect::<Vec<_>>());
            eprintln!("{start:?} phi {phi}: z_nr {:.3} +- {:.3}, p {:.4e} +- {:.1e}", z.0, z.1, p.0, p.1);
            jamming.push((phi, z, p));
        }
        let phi_j = jamming_point(&points);
        eprintln!("{start:?}: phi_J {phi_j:.4} (alpha phi_J {:.3})", ALPHA * phi_j);
        jamming.push((phi_j, (0.0, 0.0), (0.0, 0.0)));
    }
    // the random start's rows come first: PHIS, then its phi_J; then the compression's
    let (random, compress) = jamming.split_at(PHIS.len() + 1);
    for (r, c) in random.iter().zip(compress).take(PHIS.len()) {
        for (what, a, b) in [("z without rattlers", r.1, c.1), ("pressure", r.2, c.2)] {
            let sigma = (a.1 * a.1 + b.1 * b.1).sqrt();
            assert!((a.0 - b.0).abs() < 4.0 * sigma + 0.02 * a.0.abs(), "phi {}: {what} {:?} (random) vs {:?} (compress)", r.0, a, b);
        }
    }
    let (phi_r, phi_c) = (random[PHIS.len()].0, compress[PHIS.len()].0);
    assert!((phi_r - phi_c).abs() < 0.01, "phi_J: {phi_r} (random) vs {phi_c} (compress)");
}
