//! The double-precision CPU reference backend (rayon-parallel, deterministic).
//!
//! Every floating-point sum has a fixed order whatever the number of threads: each pair `(i, j)`, `i < j`,
//! is evaluated once into its slot of the neighbour table; each particle then gathers its force as the sum
//! over its own row followed by the sum over the slots where it is the partner (both in ascending order),
//! skipping pairs that are not in contact. Totals are sums over particles in index order. The results
//! therefore do not depend on the thread count, nor on which non-touching pairs the list happens to hold
//! (so the rebuild schedule and a restart from a checkpoint change nothing).
//!
//! Equations of motion: `m du/dt = sum F` for the peculiar velocity, with no SLLOD term; the centres move
//! as `dR = u dt + (gamma(t+dt) - gamma(t)) y x`, and contacts see the streaming term `gammadot D_y x`.
//! (The SLLOD term `-m gammadot u_y x` is of order `gammadot u` and negligible at the strain rates this
//! code is for; leaving it out keeps the energy budget to the contact stress alone.)
//!
//! Velocity Verlet: half kick (`u`, `L`), drift (centres; axes rotated about `w` by `|w| dt`, renormalised),
//! neighbour check, forces (dashpots and spring increments with these half-step velocities), half kick.
//!
//! The pair pass (`forces`) evaluates a row's partners four at a time in SIMD lanes (`lanes`,
//! `pair_lanes`; AVX2 where the CPU has it), operation for operation the scalar `evaluate_pair`, so the
//! bits are those of the scalar pass ([`PairKernel`] picks either; `rodpack bench pairs --kernel` times
//! them). A pair off the common path (nearly parallel, crossing) is evaluated alone.

/// Run `$body` with the type `$L` bound to the compile-time law of `$kind`.
macro_rules! dispatch_law {
    ($kind:expr, $L:ident => $body:expr) => {
        match $kind {
            LawKind::Elastic => {
                type $L = Elastic;
                $body
            }
            LawKind::ViscousTangential => {
                type $L = ViscousTangential;
                $body
            }
            LawKind::CappedSpring => {
                type $L = CappedSpring;
                $body
            }
            LawKind::UncappedSpring => {
                type $L = UncappedSpring;
                $body
            }
        }
    };
}

mod forces;
mod lanes;
mod minimise;
mod observe;
mod pair_lanes;
mod state_io;
pub use forces::PairCounts;

use crate::backend::{Backend, BackendInfo, ForceSnapshot, WorkCounters};
use crate::boundary::{check_box, LeesEdwardsBox};
use crate::contact::{Body, CappedSpring, ContactLaw, ContactParameters, Elastic, LawKind, PairResult, UncappedSpring, ViscousTangential};
use crate::drive::Drive;
use crate::error::{EngineError, LikelyCause};
use crate::fire::{FireHooks, FireOptions, FireReport};
use crate::history::ContactHistory;
use crate::isotropic_strain::{affine_spring_increment, scaled_cubic_box};
use crate::neighbour::{max_listed_centre_distance, NeighbourList, Segment};
use crate::network_modes::{network_modes_of_state, NetworkModes};
use crate::numerics::{NumericsOptions, MAX_STEP_MOTION};
use crate::observables::Observables;
use crate::particle::{Inertia, Shape};
use crate::state::{Configuration, EnergyAccumulators, SystemState, TimeStepChoice};
use crate::time_step::{check_requested_step, default_time_step};
use crate::vec3::{Real, Vec3};
use rayon::prelude::*;

/// Steps between the checks of [`CpuBackend::check_motion`] (and one at the end of every `advance`).
const MOTION_CHECK_INTERVAL: u64 = 16;
/// Options of the CPU backend: its threads, and the numerics every backend shares.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CpuOptions {
    /// Worker threads; 0 takes rayon's default (all cores).
    pub threads: usize,
    /// The skin, the rebuild policy, the time-step check and the box rule ([`NumericsOptions`]).
    pub numerics: NumericsOptions,
    /// How the pair pass evaluates its pairs (the same bits either way).
    pub pair_kernel: PairKernel,
}

/// How the CPU pair pass evaluates a row's pairs. Both give the same bits; the scalar one is the reference
/// the lanes are tested and timed against (`rodpack bench pairs --kernel`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum PairKernel {
    /// Several pairs at once, in SIMD lanes (AVX2 where the CPU has it).
    #[default]
    Lanes,
    /// One pair at a time.
    Scalar,
}

/// Fixed properties of one rod.
#[derive(Clone, Copy, Debug)]
struct RodProps {
    shape: Shape,
    half_length: Real,
    inertia: Inertia,
}

/// Dynamic state of one rod.
#[derive(Clone, Copy, Debug)]
struct RodState {
    position: Vec3,
    axis: Vec3,
    velocity: Vec3,
    angular_momentum: Vec3,
    y_images: i64,
    /// Peculiar displacement since the last neighbour build.
    drift: Vec3,
    axis_at_build: Vec3,
}

/// Per-row partial sums of one force evaluation, added over particles in index order (kept in the rows'
/// memory order, see `neighbour`).
#[derive(Clone, Copy, Debug, Default)]
struct RowSums {
    virial_xy: Real,
    viscous_power: Real,
    coulomb_loss: Real,
    elastic_energy: Real,
    max_overlap_ratio: Real,
    /// The row's own forces and torques on i, in slot order; after the gather, the particle's totals.
    force: Vec3,
    torque: Vec3,
}

/// What [`RowSums`] reads of one contact.
#[derive(Clone, Copy)]
struct ContactParts {
    force: Vec3,
    torque_i: Vec3,
    separation_y: Real,
    overlap: Real,
    viscous_power: Real,
    coulomb_loss: Real,
}

impl RowSums {
    /// Add one contact (in the order of its row).
    #[inline]
    fn add(&mut self, r: &PairResult, k_n: Real, d_ij: Real) {
        self.add_parts(
            ContactParts {
                force: r.force,
                torque_i: r.torque_i,
                separation_y: r.separation.y,
                overlap: r.overlap,
                viscous_power: r.viscous_power,
                coulomb_loss: r.coulomb_loss,
            },
            k_n,
            d_ij,
        )
    }

    /// [`Self::add`] from the parts of a contact the sums read.
    #[inline(always)]
    fn add_parts(&mut self, c: ContactParts, k_n: Real, d_ij: Real) {
        self.virial_xy += c.force.x * c.separation_y;
        self.viscous_power += c.viscous_power;
        self.coulomb_loss += c.coulomb_loss;
        self.elastic_energy += 0.5 * k_n * c.overlap * c.overlap;
        self.max_overlap_ratio = self.max_overlap_ratio.max(c.overlap / d_ij);
        self.force += c.force;
        self.torque += c.torque_i;
    }
}

/// The double-precision reference backend (see the module's documentation).
pub struct CpuBackend {
    pool: rayon::ThreadPool,
    options: CpuOptions,
    props: Vec<RodProps>,
    rods: Vec<RodState>,
    force: Vec<Vec3>,
    torque: Vec<Vec3>,
    /// The rods as the pair pass reads them, packed (angular velocities only for damped laws).
    bodies: Vec<Body>,
    bx: LeesEdwardsBox,
    law: ContactParameters,
    kind: LawKind,
    drive: Drive,
    time_step: TimeStepChoice,
    dt: Real,
    time: Real,
    step: u64,
    list: NeighbourList,
    history: ContactHistory,
    results: Vec<PairResult>,
    row_sums: Vec<RowSums>,
    /// Totals of the last force evaluation.
    totals: RowSums,
    strain_at_build: Real,
    /// The ratio the box edge was scaled by since the build ([`Backend::scale_box`]).
    scale_since_build: Real,
    /// Bound on `|D_y|` of a listed pair, for the strain part of the rebuild rule.
    listed_reach: Real,
    energy: EnergyAccumulators,
    reference_y: Vec<Real>,
    counters: WorkCounters,
}

impl CpuBackend {
    /// A backend holding `configuration` at rest under `law`, with the skin of `options`.
    pub fn new(configuration: Configuration, law: ContactParameters, options: CpuOptions) -> Result<Self, EngineError> {
        let state = SystemState::at_rest(configuration, law, options.numerics.skin);
        Self::from_state(&state, options)
    }

    /// A backend continuing from an exported state (a checkpoint). The state's skin is used;
    /// `options` gives the threads and the rebuild policy.
    pub fn from_state(state: &SystemState, options: CpuOptions) -> Result<Self, EngineError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(options.threads)
            .build()
            .map_err(|e| EngineError::InvalidInput(format!("cannot start {} threads: {e}", options.threads)))?;
        let mut backend = CpuBackend {
            pool,
            options,
            props: Vec::new(),
            rods: Vec::new(),
            force: Vec::new(),
            torque: Vec::new(),
            bodies: Vec::new(),
            bx: state.configuration.bx,
            law: state.law,
            kind: LawKind::Elastic,
            drive: Drive::Rest,
            time_step: TimeStepChoice::Default,
            dt: 0.0,
            time: 0.0,
            step: 0,
            list: NeighbourList::default(),
            history: ContactHistory::default(),
            results: Vec::new(),
            row_sums: Vec::new(),
            totals: RowSums::default(),
            strain_at_build: 0.0,
            scale_since_build: 1.0,
            listed_reach: 0.0,
            energy: EnergyAccumulators::default(),
            reference_y: Vec::new(),
            counters: WorkCounters::default(),
        };
        backend.import_state(state)?;
        Ok(backend)
    }

    /// Threads the backend's pool runs.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// The neighbour table (tests, benchmarks).
    pub fn neighbour_list(&self) -> &NeighbourList {
        &self.list
    }

    /// The contact history (tests: a frictionless scene allocates none).
    pub fn history(&self) -> &ContactHistory {
        &self.history
    }

    /// Rebuild the neighbour list now (benchmarks).
    pub fn rebuild_neighbour_list(&mut self) {
        self.rebuild();
    }

    pub(crate) fn shapes(&self) -> Vec<Shape> {
        self.props.iter().map(|p| p.shape).collect()
    }

    fn segments(&self) -> Vec<Segment> {
        self.rods
            .iter()
            .zip(&self.props)
            .map(|(r, p)| Segment { centre: r.position, axis: r.axis, half_length: p.half_length, diameter: p.shape.diameter })
            .collect()
    }

    fn rebuild(&mut self) {
        let segments = self.segments();
        let old = std::mem::take(&mut self.list);
        let mut new = NeighbourList { capacity: old.capacity, grow_count: old.grow_count, ..Default::default() };
        self.pool.install(|| new.build(&self.bx, &segments, self.options.numerics.skin));
        self.history.carry(&old, &new);
        self.list = new;
        let slots = self.list.slots();
        self.results.clear();
        self.results.resize(slots, PairResult::default());
        self.row_sums.resize(self.rods.len(), RowSums::default());
        for r in &mut self.rods {
            r.drift = Vec3::ZERO;
            r.axis_at_build = r.axis;
        }
        self.strain_at_build = self.bx.strain;
        self.scale_since_build = 1.0;
        self.listed_reach = max_listed_centre_distance(&segments, self.options.numerics.skin);
        self.counters.neighbour_builds += 1;
        self.counters.table_grows = self.list.grow_count;
    }

    /// Rebuild when some listed pair may have come closer than `skin` beyond the list's cut-off:
    /// `2 max_i (|drift_i| + (l_i/2)|n_i - n_i(build)|) + (|dgamma| + |1 - s|) (reach + skin) >= skin`, `s`
    /// the ratio the box was scaled by since the build. A pair left out of the table was farther than the
    /// cut-off at the build; one that touches now is within `reach`, so the scaling alone brought it
    /// closer by `(1 - s) D / s` with `D < reach`: under `skin` while `(1 - s)(reach + skin) < skin`, the
    /// margin covering the drifts too (shrunk by later scalings, grown by `s` under an expansion).
    fn rebuild_if_needed(&mut self) {
        let moved = if self.options.numerics.rebuild_every_step {
            Real::INFINITY
        } else {
            let rods = &self.rods;
            let props = &self.props;
            self.pool.install(|| rods.par_iter().zip(props.par_iter()).map(|(r, p)| motion_since_build(r, p)).reduce(|| 0.0, Real::max))
        };
        self.rebuild_if_moved(moved);
    }

    /// The rule of [`Self::rebuild_if_needed`] with `moved = max_i (|drift_i| + (l_i/2)|n_i - n_i(build)|)`.
    fn rebuild_if_moved(&mut self, moved: Real) {
        let moved = if self.options.numerics.rebuild_every_step { Real::INFINITY } else { moved };
        let skin = self.options.numerics.skin;
        let strained = ((self.bx.strain - self.strain_at_build).abs() + (1.0 - self.scale_since_build).abs()) * (self.listed_reach + skin);
        if 2.0 * moved + strained >= skin {
            self.rebuild();
        }
    }

    fn update_time_step(&mut self) {
        self.dt = match self.time_step {
            TimeStepChoice::Default => default_time_step(&self.law, &self.shapes()),
            TimeStepChoice::Fixed(dt) => dt,
        };
    }

    /// A requested step against the limit of the current contact network (`time_step::check_requested_step`).
    fn check_time_step(&self, dt: Real, law: &ContactParameters) -> Result<(), EngineError> {
        check_requested_step(
            dt,
            law,
            &self.shapes(),
            || network_modes_of_state(&self.state(), law).stability_limit(),
            self.options.numerics.unchecked_time_step,
        )
    }

    /// Evaluate the current law at the current state without stretching the springs (after a law switch,
    /// a minimisation or an affine step).
    pub(crate) fn refresh_forces(&mut self) {
        let shear = !self.drive.is_rest();
        dispatch_law!(self.kind, L => if shear { self.evaluate_forces::<L, true>(0.0) } else { self.evaluate_forces::<L, false>(0.0) });
    }

    fn run_steps<L: ContactLaw, const SHEAR: bool>(&mut self, steps: u64) -> Result<(), EngineError> {
        for k in 0..steps {
            self.verlet_step::<L, SHEAR>();
            if self.totals.max_overlap_ratio > 1.0 || !self.totals.virial_xy.is_finite() {
                return Err(self.diagnose_instability());
            }
            if k % MOTION_CHECK_INTERVAL == MOTION_CHECK_INTERVAL - 1 {
                self.check_motion()?;
            }
        }
        self.check_motion()?;
        if let Some(i) =
            self.rods.iter().position(|r| !(r.position.is_finite() && r.velocity.is_finite() && r.angular_momentum.is_finite()))
        {
            return Err(EngineError::non_finite_state(self.step, i, self.likely_cause()));
        }
        Ok(())
    }

    /// Stop a run in which some rod moves more than [`MAX_STEP_MOTION`] of its radius, or turns more than
    /// that many radians, in one step: no healthy run comes near it (contacts would be jumped over), and an
    /// unstable one crosses it a few steps after the instability starts, long before a number overflows.
    fn check_motion(&self) -> Result<(), EngineError> {
        let dt = self.dt;
        let worst = self
            .rods
            .iter()
            .zip(&self.props)
            .enumerate()
            .map(|(i, (r, p))| {
                let w = p.inertia.angular_velocity(r.angular_momentum, r.axis);
                (i, (r.velocity.norm() * dt / (0.5 * p.shape.diameter)).max(w.norm() * dt))
            })
            .fold((0, 0.0), |a, b| if b.1 > a.1 || b.1.is_nan() { b } else { a });
        if worst.1 > MAX_STEP_MOTION || worst.1.is_nan() {
            return Err(EngineError::moved_too_far(self.step, worst.0, worst.1, self.likely_cause()));
        }
        Ok(())
    }

    /// The time step against the limit of the current contact network: what an instability's message
    /// names as its likely cause.
    pub(crate) fn likely_cause(&self) -> LikelyCause {
        LikelyCause {
            dt: self.dt,
            limit: self.stability_limit(),
            default_dt: default_time_step(&self.law, &self.shapes()),
            strain_rate: self.drive.rate_at(self.time),
        }
    }

    fn diagnose_instability(&self) -> EngineError {
        let rows = self.list.rank.iter().map(|&p| &self.row_sums[p as usize]);
        let (particle, ratio) = rows.enumerate().fold((0, 0.0), |(bi, bv), (i, s)| {
            if s.max_overlap_ratio > bv || s.max_overlap_ratio.is_nan() {
                (i, s.max_overlap_ratio)
            } else {
                (bi, bv)
            }
        });
        EngineError::backbones_crossing(self.step, particle, ratio, self.likely_cause())
    }

    fn verlet_step<L: ContactLaw, const SHEAR: bool>(&mut self) {
        let dt = self.dt;
        let half = 0.5 * dt;
        let g0 = self.bx.strain;
        let g1 = if SHEAR { self.drive.strain_after(g0, self.time, dt) } else { g0 };
        let dg = g1 - g0;
        let new_box = LeesEdwardsBox { strain: g1, ..self.bx };
        // first half kick and drift, measuring the motion since the last neighbour build on the way
        let moved = {
            let (rods, props, force, torque) = (&mut self.rods, &self.props, &self.force, &self.torque);
            self.pool.install(|| {
                rods.par_iter_mut()
                    .zip(props.par_iter())
                    .zip(force.par_iter().zip(torque.par_iter()))
                    .map(|((r, p), (f, t))| {
                        r.velocity += *f * (half / p.shape.mass);
                        r.angular_momentum += *t * half;
                        let mut x = r.position + r.velocity * dt;
                        if SHEAR {
                            x.x += dg * r.position.y;
                        }
                        r.drift += r.velocity * dt;
                        rotate_axis(r, p, dt);
                        let w = new_box.wrap(x);
                        r.position = w.position;
                        r.y_images += w.y_images;
                        motion_since_build(r, p)
                    })
                    .reduce(|| 0.0, Real::max)
            })
        };
        self.bx = new_box;
        self.time += dt;
        self.step += 1;
        self.counters.steps += 1;
        self.rebuild_if_moved(moved);
        let virial_before = self.totals.virial_xy;
        // packed after the rebuild, whose layout they follow
        self.fill_bodies::<L>();
        self.pair_pass::<L, SHEAR>(dt);
        self.gather_and_kick(half);
        // V sigma = -sum F^x D^y; trapezoid in strain
        self.energy.work -= 0.5 * (virial_before + self.totals.virial_xy) * dg;
        self.energy.viscous_dissipation += self.totals.viscous_power * dt;
        self.energy.coulomb_dissipation += self.totals.coulomb_loss;
    }
}

/// How far any point of the backbone may have moved since the last neighbour build (peculiar motion).
#[inline]
fn motion_since_build(r: &RodState, p: &RodProps) -> Real {
    r.drift.norm() + p.half_length * (r.axis - r.axis_at_build).norm()
}

/// Turn the axis about the angular velocity `w = L_par/I_par + L_perp/I_perp` by `|w| dt`. The part of `w`
/// along the axis does not move it, so `L.n` and the rotational energy of a free rod are kept exactly.
#[inline]
fn rotate_axis(r: &mut RodState, p: &RodProps, dt: Real) {
    let w = p.inertia.angular_velocity(r.angular_momentum, r.axis);
    let wn = w.norm();
    if wn > 0.0 {
        r.axis = r.axis.rotated(w / wn, wn * dt).normalized();
    }
}

impl Backend for CpuBackend {
    fn info(&self) -> BackendInfo {
        BackendInfo { name: "cpu".into(), device: cpu_model(), precision: "f64".into(), threads: self.threads() }
    }

    fn particle_count(&self) -> usize {
        self.rods.len()
    }

    fn law(&self) -> ContactParameters {
        self.law
    }

    fn set_law(&mut self, law: ContactParameters) -> Result<(), EngineError> {
        let kind = law.kind().map_err(EngineError::InvalidLaw)?;
        if let TimeStepChoice::Fixed(dt) = self.time_step {
            self.check_time_step(dt, &law)?;
        }
        self.law = law;
        self.kind = kind;
        self.history.set_springs(kind.has_spring(), self.list.slots());
        self.update_time_step();
        self.refresh_forces();
        Ok(())
    }

    fn drive(&self) -> Drive {
        self.drive
    }

    fn set_drive(&mut self, drive: Drive) {
        self.drive = drive;
    }

    fn time_step(&self) -> Real {
        self.dt
    }

    fn set_time_step(&mut self, dt: Real) -> Result<(), EngineError> {
        self.check_time_step(dt, &self.law)?;
        self.time_step = TimeStepChoice::Fixed(dt);
        self.update_time_step();
        Ok(())
    }

    fn set_time_step_under(&mut self, dt: Real, limit: Real) -> Result<(), EngineError> {
        check_requested_step(dt, &self.law, &self.shapes(), || limit, self.options.numerics.unchecked_time_step)?;
        self.time_step = TimeStepChoice::Fixed(dt);
        self.update_time_step();
        Ok(())
    }

    fn use_default_time_step(&mut self) {
        self.time_step = TimeStepChoice::Default;
        self.update_time_step();
    }

    fn network_modes(&self) -> NetworkModes {
        network_modes_of_state(&self.state(), &self.law)
    }

    fn advance(&mut self, steps: u64) -> Result<(), EngineError> {
        let shear = !self.drive.is_rest();
        dispatch_law!(self.kind, L => if shear { self.run_steps::<L, true>(steps) } else { self.run_steps::<L, false>(steps) })
    }

    fn apply_affine_strain(&mut self, d_gamma: Real) {
        let new_box = LeesEdwardsBox { strain: self.bx.strain + d_gamma, ..self.bx };
        for r in &mut self.rods {
            let mut x = r.position;
            x.x += d_gamma * r.position.y;
            let w = new_box.wrap(x);
            r.position = w.position;
            r.y_images += w.y_images;
        }
        self.bx = new_box;
        self.rebuild_if_needed();
        let virial_before = self.totals.virial_xy;
        match self.kind {
            // the springs advance by the relative displacement of the contact points the shift makes
            LawKind::CappedSpring => self.without_dashpots(|b| b.advance_springs_affinely::<CappedSpring>(d_gamma)),
            LawKind::UncappedSpring => self.without_dashpots(|b| b.advance_springs_affinely::<UncappedSpring>(d_gamma)),
            _ => self.refresh_forces(),
        }
        self.energy.work -= 0.5 * (virial_before + self.totals.virial_xy) * d_gamma;
    }

    /// In place: the springs of the contacts in the table advanced ([`affine_spring_increment`], as
    /// [`crate::isotropic_strain::scale_to_cubic_box`] does to an exported state), the centres and the box scaled, the table kept
    /// until the rebuild rule asks for a new one ([`Self::rebuild_if_needed`]), the forces evaluated.
    fn scale_box(&mut self, edge: Real) -> Result<(), EngineError> {
        let bx = scaled_cubic_box(&self.bx, edge)?;
        check_box(&bx, &self.shapes(), self.options.numerics.skin, self.options.numerics.box_rule)?;
        let ratio = edge / self.bx.lengths.x;
        if self.history.has_springs() {
            let offset = self.bx.lees_edwards_offset();
            for i in 0..self.rods.len() {
                for (k, &j) in self.list.row(i).iter().enumerate() {
                    let slot = self.list.slot(i, k);
                    if self.results[slot].in_contact {
                        if let Some(d) =
                            affine_spring_increment(&self.bx, offset, &self.body_at_rest(i), &self.body_at_rest(j as usize), ratio)
                        {
                            self.history.springs[slot] += d;
                        }
                    }
                }
            }
        }
        // a centre that rounds onto the far face is wrapped, its image count kept, as a shear step does
        for r in &mut self.rods {
            let w = bx.wrap(r.position * ratio);
            r.position = w.position;
            r.y_images += w.y_images;
        }
        self.bx = bx;
        self.scale_since_build *= ratio;
        self.rebuild_if_needed();
        self.refresh_forces();
        Ok(())
    }

    fn minimise_with(&mut self, options: &FireOptions, hooks: FireHooks) -> Result<FireReport, EngineError> {
        self.fire(options, hooks)
    }

    fn resumes_minimisations(&self) -> bool {
        true
    }

    fn observe(&self) -> Observables {
        self.observables()
    }

    fn mark_reference(&mut self) {
        self.set_reference();
    }

    fn export_state(&self) -> SystemState {
        self.state()
    }

    fn import_state(&mut self, state: &SystemState) -> Result<(), EngineError> {
        self.load_state(state)
    }

    fn forces(&self) -> ForceSnapshot {
        ForceSnapshot { forces: self.force.clone(), torques: self.torque.clone() }
    }

    fn counters(&self) -> WorkCounters {
        self.counters
    }
}

/// The processor's name from /proc/cpuinfo where there is one.
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split(':').nth(1)).map(|m| m.trim().to_string()))
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}
