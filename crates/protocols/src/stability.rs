//! The stability suite: stiff and extreme requests that must either run to the end without a non-finite
//! number and with the energy budget closed to [`BUDGET_BOUND`], or be refused before the first step with a
//! message that says why. Each case states which of the two it expects; [`run_case`] records which happened.
//!
//! The budget residual of a case is `|W - dE_pot - dE_kin - D_visc - D_coulomb|` over `max(|W|, E_0)`, `E_0`
//! the potential and kinetic energy at the start of the dynamics (a case released from overlaps does no work;
//! a sheared one starts near rest). Cases are sized by `scale`: `1` for the tests (a second or two each),
//! larger for `rodpack stability --scale K` (K times the rods where the case has a packing, K times the steps).
//!
//! Written against the [`Backend`] trait: a backend factory is passed in, so the suite runs on every backend.

use crate::record::{momentum_per_particle, WARN_MOMENTUM_PER_PARTICLE};
use rodpack_engine::backend::Backend;
use rodpack_engine::boundary::LeesEdwardsBox;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::drive::Drive;
use rodpack_engine::error::EngineError;
use rodpack_engine::fire::FireOptions;
use rodpack_engine::neighbour::DEFAULT_SKIN;
use rodpack_engine::packing::random_configuration;
use rodpack_engine::particle::Shape;
use rodpack_engine::state::Configuration;
use rodpack_engine::vec3::{Real, Vec3};

/// Largest budget residual a finished case may have (docs/stability.md: the measured residuals and the margin).
pub const BUDGET_BOUND: Real = 1e-2;

/// What a case should do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Expect {
    Finish,
    Refuse,
}

/// How the dynamics' time step is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step {
    Default,
    OverLimit(Real),
}

/// One request: a configuration, whether to relax it first, a law, a step, a drive and a number of steps.
pub struct Setup {
    pub configuration: Result<Configuration, EngineError>,
    /// FIRE before the dynamics (elastic law), as a packing is prepared.
    pub relax: Option<FireOptions>,
    pub law: ContactParameters,
    pub step: Step,
    /// Steady strain rate (`0`: at rest).
    pub rate: Real,
    pub steps: u64,
}

pub struct Case {
    pub name: &'static str,
    pub what: &'static str,
    pub expect: Expect,
    pub setup: fn(usize) -> Setup,
}

/// What happened.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    Finished {
        steps: u64,
        /// See the module page.
        budget_residual: Real,
        max_overlap_ratio: Real,
        momentum_per_particle: Real,
        time_step_over_network_limit: Real,
        final_strain: Real,
        contacts: usize,
    },
    /// Refused before the first step, with the reason.
    Refused(String),
    /// Stopped during the run (blow-up, non-finite number), with the diagnosis.
    Failed(String),
}

impl Outcome {
    /// Whether the outcome is what the case expects, within the bounds.
    pub fn passes(&self, expect: Expect) -> bool {
        match (self, expect) {
            (Outcome::Finished { budget_residual, max_overlap_ratio, momentum_per_particle, .. }, Expect::Finish) => {
                budget_residual.is_finite()
                    && *budget_residual <= BUDGET_BOUND
                    && max_overlap_ratio.is_finite()
                    && *momentum_per_particle <= WARN_MOMENTUM_PER_PARTICLE
            }
            (Outcome::Refused(why), Expect::Refuse) => !why.is_empty(),
            _ => false,
        }
    }
}

/// Run one case, building its backend with `make` (from a configuration, under the elastic law).
pub fn run_case(case: &Case, scale: usize, make: &dyn Fn(Configuration) -> Result<Box<dyn Backend>, EngineError>) -> Outcome {
    let s = (case.setup)(scale.max(1));
    let refused = |e: EngineError| Outcome::Refused(e.to_string());
    let configuration = match s.configuration {
        Ok(c) => c,
        Err(e) => return refused(e),
    };
    let mut b = match make(configuration) {
        Ok(b) => b,
        Err(e) => return refused(e),
    };
    if let Some(Err(e)) = s.relax.as_ref().map(|fire| b.minimise(fire)) {
        return refused(e);
    }
    if let Err(e) = b.set_law(s.law) {
        return refused(e);
    }
    match s.step {
        Step::Default => b.use_default_time_step(),
        Step::OverLimit(f) => {
            let dt = f * b.stability_limit();
            if let Err(e) = b.set_time_step(dt) {
                return refused(e);
            }
        }
    }
    b.mark_reference();
    let start = b.observe();
    let e0 = start.energies.potential() + start.energies.kinetic();
    b.set_drive(if s.rate > 0.0 { Drive::Steady { rate: s.rate } } else { Drive::Rest });
    let mut samples = vec![start];
    let chunks = 20;
    for k in 0..chunks {
        let n = s.steps * (k + 1) / chunks - s.steps * k / chunks;
        if let Err(e) = b.advance(n) {
            return Outcome::Failed(e.to_string());
        }
        samples.push(b.observe());
    }
    let last = samples.last().expect("samples").clone();
    let e = &last.energies;
    Outcome::Finished {
        steps: s.steps,
        budget_residual: e.balance_residual.abs() / e.work.abs().max(e0),
        max_overlap_ratio: samples.iter().map(|o| o.max_overlap_ratio).fold(0.0, Real::max),
        momentum_per_particle: momentum_per_particle(&samples, b.particle_count()),
        time_step_over_network_limit: b.time_step() / b.stability_limit(),
        final_strain: last.strain,
        contacts: last.contacts,
    }
}

fn fire() -> Option<FireOptions> {
    Some(FireOptions { force_tolerance: 1e-8, max_iterations: 100_000, ..Default::default() })
}

/// A random packing of `150 scale` rods (relaxed by the case).
fn packing(alpha: Real, phi: Real, scale: usize) -> Result<Configuration, EngineError> {
    random_configuration(150 * scale, alpha, phi, 3, DEFAULT_SKIN)
}

/// A jammed packing of short rods sheared at `rate` under `law`, the workhorse of the law cases.
fn sheared(law: ContactParameters, scale: usize) -> Setup {
    Setup { configuration: packing(2.0, 0.7, scale), relax: fire(), law, step: Step::Default, rate: 1e-3, steps: 4000 * scale as u64 }
}

/// Two rods of aspect ratio 4 in a box of 30 at `strain`, `j` at `r_j`, `i` at `r_j + d` wrapped into the box.
fn pair(r_j: Vec3, d: Vec3, axis_i: Vec3, axis_j: Vec3, strain: Real) -> Configuration {
    let shape = Shape::with_aspect_ratio(1.0, 4.0);
    let mut bx = LeesEdwardsBox::cubic(30.0);
    bx.strain = strain;
    Configuration { bx, shapes: vec![shape, shape], positions: vec![bx.wrap(r_j + d).position, r_j], axes: vec![axis_i, axis_j] }
}

/// A pair released at rest under shear at `1e-2` with the standard law at `mu = 0.5`.
fn sheared_pair(c: Configuration, scale: usize) -> Setup {
    Setup { configuration: Ok(c), relax: None, law: standard(0.5), step: Step::Default, rate: 1e-2, steps: 2000 * scale as u64 }
}

const CENTRE: Vec3 = Vec3 { x: 15.0, y: 15.0, z: 15.0 };

/// Sixteen rods of aspect ratio 80 thrown into a region of 12 around the centre of a box of 340 (three
/// rod lengths): a tangle of long crossing rods, with lever arms 40 times their radius.
fn tangle(scale: usize) -> Configuration {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let n = 16 * scale;
    let shapes: Vec<Shape> = (0..n).map(|k| Shape::with_aspect_ratio(if k % 2 == 0 { 1.0 } else { 1.4 }, 80.0)).collect();
    let edge = 340.0;
    let positions = (0..n)
        .map(|_| {
            Vec3::new(edge / 2.0, edge / 2.0, edge / 2.0)
                + Vec3::new(rng.gen_range(-6.0..6.0), rng.gen_range(-6.0..6.0), rng.gen_range(-6.0..6.0))
        })
        .collect();
    let axes =
        (0..n).map(|_| Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)).normalized()).collect();
    Configuration { bx: LeesEdwardsBox::cubic(edge), shapes, positions, axes }
}

fn standard(mu: Real) -> ContactParameters {
    ContactParameters::standard(mu)
}

/// The suite.
pub const CASES: &[Case] = &[
    Case {
        name: "alpha_1",
        what: "short rods (alpha = 1, nearly spheres), jammed, sheared at mu = 0.5",
        expect: Expect::Finish,
        setup: |s| Setup { configuration: packing(1.0, 0.76, s), ..sheared(standard(0.5), s) },
    },
    Case {
        name: "alpha_80_tangle",
        what: "16 rods of alpha = 80 thrown together (heavy crossings), relaxed, sheared at mu = 0.5",
        expect: Expect::Finish,
        setup: |s| Setup {
            configuration: Ok(tangle(s)),
            relax: fire(),
            law: standard(0.5),
            step: Step::Default,
            rate: 1e-3,
            steps: 4000 * s as u64,
        },
    },
    Case {
        name: "alpha_80_random_dense",
        what: "random packing of 150 rods of alpha = 80 at phi = 0.1: box under three rod lengths",
        expect: Expect::Refuse,
        setup: |s| Setup { configuration: packing(80.0, 0.1, s), ..sheared(standard(0.5), s) },
    },
    Case {
        name: "mu_1e-7",
        what: "friction 1e-7: every contact slides at once",
        expect: Expect::Finish,
        setup: |s| sheared(standard(1e-7), s),
    },
    Case {
        name: "mu_inf",
        what: "infinite friction: springs never capped",
        expect: Expect::Finish,
        setup: |s| sheared(standard(Real::INFINITY), s),
    },
    Case {
        name: "c_t_0",
        what: "no tangential damping (c_t = 0)",
        expect: Expect::Finish,
        setup: |s| sheared(ContactParameters { c_t: 0.0, ..standard(0.5) }, s),
    },
    Case {
        name: "c_t_c_n",
        what: "tangential damping equal to the normal one (c_t = c_n)",
        expect: Expect::Finish,
        setup: |s| sheared(ContactParameters { c_t: 0.5, ..standard(0.5) }, s),
    },
    Case {
        name: "c_t_4c_n",
        what: "tangential damping four times the normal one (c_t = 4 c_n)",
        expect: Expect::Finish,
        setup: |s| sheared(ContactParameters { c_t: 2.0, ..standard(0.5) }, s),
    },
    Case {
        name: "k_t_k_n",
        what: "tangential spring as stiff as the normal one (k_t = k_n)",
        expect: Expect::Finish,
        setup: |s| sheared(ContactParameters { k_t: 1.0, ..standard(0.5) }, s),
    },
    Case {
        name: "dt_0.9_limit",
        what: "time step at 0.9 of its stability limit",
        expect: Expect::Finish,
        setup: |s| Setup { step: Step::OverLimit(0.9), ..sheared(standard(0.5), s) },
    },
    Case {
        name: "dt_1.1_limit",
        what: "time step at 1.1 of its stability limit",
        expect: Expect::Refuse,
        setup: |s| Setup { step: Step::OverLimit(1.1), ..sheared(standard(0.5), s) },
    },
    Case {
        name: "overlapping_start",
        what: "dynamics straight from random positions at phi = 0.8 (heavy overlaps, no FIRE), at rest",
        expect: Expect::Finish,
        setup: |s| Setup {
            configuration: packing(2.0, 0.8, s),
            relax: None,
            law: standard(0.5),
            step: Step::Default,
            rate: 0.0,
            steps: 4000 * s as u64,
        },
    },
    Case {
        name: "exactly_parallel",
        what: "two exactly parallel rods side by side, overlapping, sheared",
        expect: Expect::Finish,
        setup: |s| sheared_pair(pair(CENTRE, Vec3::new(0.3, 0.9, 0.0), Vec3::X, Vec3::X, 0.0), s),
    },
    Case {
        name: "exactly_crossing",
        what: "two rods whose backbones cross exactly (r = 0), released under shear",
        expect: Expect::Finish,
        setup: |s| sheared_pair(pair(CENTRE, Vec3::ZERO, Vec3::X, Vec3::Z, 0.0), s),
    },
    Case {
        name: "straddling_at_strain_13",
        what: "a pair across the y faces at strain 13.37 (offset wrapped 13 times), sheared",
        expect: Expect::Finish,
        setup: |s| {
            sheared_pair(
                pair(Vec3::new(10.0, 29.5, 12.0), Vec3::new(0.2, 0.97, 0.1), Vec3::X, Vec3::new(0.1, 0.2, 1.0).normalized(), 13.37),
                s,
            )
        },
    },
    Case {
        name: "strain_past_2",
        what: "a jammed packing sheared to a strain past 2 (many pairs across wrapped offsets)",
        expect: Expect::Finish,
        setup: |s| Setup { rate: 2e-2, steps: 6000 * s as u64, ..sheared(standard(0.5), s) },
    },
    Case {
        name: "wrap_tiny_increments",
        what: "the offset wraps (strain 1) during a run at strain increments of about 1e-7 per step",
        expect: Expect::Finish,
        setup: |s| {
            let configuration = packing(2.0, 0.7, s).map(|mut c| {
                c.bx.strain = 1.0 - 5e-4;
                c
            });
            Setup { configuration, relax: fire(), law: standard(0.5), step: Step::Default, rate: 5e-6, steps: 8000 * s as u64 }
        },
    },
];
