//! The GPU backend: WGSL compute kernels through wgpu, in f64.
//!
//! **What runs where.** The device holds every system's state and runs everything that touches it: the
//! velocity-Verlet steps (forces and torques with the tangential history, integration with rotations and
//! Lees-Edwards streaming, the energy budget), the neighbour-list builds (decided on the device, dispatched
//! indirectly, history carried by partner id), FIRE 2.0 with its scalar control, the observables of a
//! sample (reduced on the device: a sample reads back a few hundred bytes), the reference point, law
//! switches, the affine step of the quasistatic protocol, and an import's contacts. The host keeps the law,
//! the drive, the time step and the clock of each system (`system.rs`), computes each step's strain (the
//! oscillatory drive needs `sin`), and reads the full state back for a checkpoint (`export_state`), for
//! `forces` (tests), and for every measurement of the contact network's modes, which runs on the host
//! (`network_modes`: a fixed step above the default, an instability's diagnosis, and when a caller asks).
//!
//! **Batches.** The buffers hold `K` systems of the same packing (same rods, same box), one after the other
//! ([`GpuBatch`]); every kernel runs all of them in one dispatch, each with its own uniform block, status
//! words and reductions. A system of a batch is a [`GpuBackend`], so the protocols run on it unchanged; a
//! backend made alone is a batch of one. A system that fails, or sits a call out, leaves the others running.
//!
//! **The host loop.** `advance(k)` writes one uniform block per system per step, encodes up to
//! `steps_per_submit` steps per submit (`advance.rs`), and reads back the status words once, at the end of
//! the call. FIRE is submitted in chunks of iterations; every kernel is a no-op once a system's control has
//! stopped, so the iteration count is exact.
//!
//! **Determinism.** No floating-point atomics. Each pair is evaluated in canonical order (lower index
//! first) by both of its particles, and each particle sums its partners above it, then below it, in
//! ascending order: the order of the CPU reference. Reductions over particles are fixed trees in one
//! workgroup per system. A run is bit-reproducible on one device, alone or in a batch, and whatever the
//! calls it is cut into; against the CPU it differs by round-off (the trees, and the series for
//! `sin`/`cos`, which naga lacks in f64).
//!
//! **Capacity.** Rows have a fixed capacity (1.5 times the fullest row, plus 8: `row_slack`). A build that
//! finds a longer row stops its system at that step; the host makes room and resumes the step (the results
//! do not depend on the capacity), so nothing is ever truncated.
//!
//! **Files**, named after their CPU twins where they have one: `system.rs` (what the host keeps of a
//! system), `state_io.rs` (import and export), `advance.rs` (the step loop), `forces.rs` (evaluations at
//! fixed state: law switches, affine steps), `observe.rs` (observables and the reference point),
//! `minimise.rs` (FIRE), `neighbour.rs` (the device's list: grid, capacity, the build's dispatches),
//! `batch.rs` (several systems), `buffers.rs` (the batch's buffers and bind groups), `layout.rs` (what host
//! and kernels agree on), `kernels.rs` (the shader source and pipelines), `device.rs` (adapters), and
//! `shaders/` (the WGSL, one file per part of the step).

mod advance;
mod batch;
mod buffers;
mod device;
mod forces;
mod kernels;
mod layout;
mod minimise;
mod neighbour;
mod observe;
mod state_io;
mod system;

pub use batch::GpuBatch;
pub use device::{adapters, gpu_test_gate, usable_adapter, AdapterReport, DeviceKind, GpuDevice, GpuTestGate};

use crate::backend::{Backend, BackendInfo, ForceSnapshot, WorkCounters};
use crate::boundary::LeesEdwardsBox;
use crate::contact::ContactParameters;
use crate::drive::Drive;
use crate::error::{EngineError, LikelyCause};
use crate::fire::{FireHooks, FireOptions, FireReport};
use crate::network_modes::{network_modes_of_state, NetworkModes};
use crate::numerics::NumericsOptions;
use crate::observables::Observables;
use crate::particle::Shape;
use crate::state::{Configuration, SystemState, TimeStepChoice};
use crate::time_step::{check_requested_step, default_time_step};
use crate::vec3::{Real, Vec3};
use buffers::DeviceBuffers;
use kernels::{Layouts, Pipelines};
use layout::{status, totals_mode, Buffer, Params};
use neighbour::DeviceGrid;
use std::cell::RefCell;
use std::rc::Rc;
use system::SystemHost;

/// Options of the GPU backend.
#[derive(Clone, Debug, PartialEq)]
pub struct GpuOptions {
    /// Use the first usable adapter whose name contains this; `None`: the preferred one.
    pub adapter: Option<String>,
    /// The numerics every backend shares: the skin, the rebuild rule, the time-step check and the box rule
    /// (a backend continuing from a state takes the state's skin).
    pub numerics: NumericsOptions,
    /// Steps encoded per submit.
    pub steps_per_submit: u32,
    /// FIRE iterations per submit (the convergence flag is read back after each).
    pub fire_iterations_per_submit: u32,
    /// Row capacity: the fullest row times `.0`, plus `.1` (tests use `(1.0, 0)` to force overflows).
    pub row_slack: (f64, usize),
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            adapter: None,
            numerics: NumericsOptions::default(),
            steps_per_submit: 256,
            fire_iterations_per_submit: 200,
            row_slack: (1.5, 8),
        }
    }
}

/// The device, its buffers and pipelines, and the host's side of every system in them (see the module's
/// documentation).
pub(crate) struct Systems {
    gpu: GpuDevice,
    layouts: Layouts,
    pipelines: Pipelines,
    options: GpuOptions,
    buffers: DeviceBuffers,
    hosts: Vec<SystemHost>,
    /// The rods and the box every system shares.
    shapes: Vec<Shape>,
    lengths: Vec3,
    /// Row-capacity grows after an overflow in a run.
    table_grows: u32,
}

/// Status words before any step: no instability, no particle flagged (`BUILDS` is left alone).
fn fresh_status() -> [u32; status::LEN] {
    let mut s = [0u32; status::LEN];
    s[status::NONFINITE_PARTICLE] = u32::MAX;
    s[status::BAD_PARTICLE] = u32::MAX;
    s[status::MOTION_PARTICLE] = u32::MAX;
    s
}

impl Systems {
    /// A batch holding these states (one system each; the same rods in the same box).
    fn new(states: &[SystemState], options: GpuOptions) -> Result<Self, EngineError> {
        let first = states.first().ok_or_else(|| EngineError::InvalidInput("a batch needs at least one system".into()))?;
        let c = &first.configuration;
        for (k, s) in states.iter().enumerate() {
            let ck = &s.configuration;
            if ck.shapes != c.shapes || ck.bx.lengths != c.bx.lengths || s.skin != first.skin {
                return Err(EngineError::InvalidInput(format!(
                    "system {k} of a batch has other rods, another box or another skin than system 0: a batch holds systems of one packing"
                )));
            }
        }
        let gpu = GpuDevice::open(options.adapter.as_deref())?;
        let layouts = kernels::layouts(&gpu);
        let pipelines = Pipelines::new(&gpu, &layouts);
        let grid = DeviceGrid::new(c.bx.lengths, &c.shapes, first.skin)?;
        let row_capacity = neighbour::with_slack(8, options.row_slack);
        let mut sizes = buffers::Sizes::new(states.len(), c.len(), row_capacity);
        grid.fit(&mut sizes);
        let buffers = DeviceBuffers::create(&gpu, &layouts, sizes, options.steps_per_submit.max(minimise::BLOCKS as u32) as usize)?;
        let mut systems = Systems {
            gpu,
            layouts,
            pipelines,
            buffers,
            hosts: Vec::with_capacity(states.len()),
            shapes: c.shapes.clone(),
            lengths: c.bx.lengths,
            table_grows: 0,
            options,
        };
        let props: Vec<f64> = systems
            .shapes
            .iter()
            .flat_map(|s| {
                let inertia = s.inertia();
                [0.5 * s.length, s.diameter, s.mass, inertia.parallel, inertia.perpendicular]
            })
            .collect();
        for (k, s) in states.iter().enumerate() {
            systems.buffers.write(&systems.gpu, Buffer::Props, k, 0, &props);
            systems.hosts.push(SystemHost {
                law: s.law,
                kind: s.law.kind().map_err(EngineError::InvalidLaw)?,
                drive: s.drive,
                time_step: s.time_step,
                dt: 0.0,
                time: s.time,
                step: s.step,
                strain: s.configuration.bx.strain,
                numerics: NumericsOptions { skin: s.skin, ..systems.options.numerics },
                has_springs: false,
                has_reference: false,
                has_reference_y: false,
                counters: WorkCounters::default(),
                builds_seen: 0,
                host_seconds: 0.0,
                observed: None,
            });
            systems.import_state(k, s)?;
        }
        Ok(systems)
    }

    fn n(&self) -> usize {
        self.buffers.sizes.n
    }

    fn systems(&self) -> usize {
        self.buffers.sizes.systems
    }

    /// The box of system `k` at its strain.
    fn box_of(&self, k: usize) -> LeesEdwardsBox {
        LeesEdwardsBox { lengths: self.lengths, strain: self.hosts[k].strain }
    }

    fn grid(&self, skin: Real) -> Result<DeviceGrid, EngineError> {
        DeviceGrid::new(self.lengths, &self.shapes, skin)
    }

    /// The uniform block of system `k` at rest at its current state, listing pairs within `skin` with
    /// `grid`, under its law; the per-step and per-call fields are the callers'.
    fn base_params(&self, k: usize, skin: Real, grid: &DeviceGrid) -> Params {
        let h = &self.hosts[k];
        let (damped, spring, cap) = law_terms(h.kind);
        let bx = self.box_of(k);
        let sizes = &self.buffers.sizes;
        let reach = 2.0 * self.shapes.iter().fold(0.0 as Real, |m, s| m.max(0.5 * s.length))
            + self.shapes.iter().fold(0.0 as Real, |m, s| m.max(s.diameter))
            + skin;
        let law = &h.law;
        Params {
            lx: bx.lengths.x,
            ly: bx.lengths.y,
            lz: bx.lengths.z,
            offset: bx.lees_edwards_offset(),
            volume: bx.volume(),
            strain: h.strain,
            k_n: law.k_n,
            k_t: law.k_t,
            c_n: law.c_n,
            c_t: law.c_t,
            mu: law.mu,
            skin,
            reach,
            sub_target: grid.sub.target,
            cutoff: grid.sub.cutoff,
            cwx: grid.sub.width[0],
            cwy: grid.sub.width[1],
            cwz: grid.sub.width[2],
            n: sizes.n as u32,
            systems: sizes.systems as u32,
            row_capacity: sizes.row_capacity as u32,
            live: 1,
            damped: damped as u32,
            spring: spring as u32,
            cap: cap as u32,
            shear: !h.drive.is_rest() as u32,
            history: h.has_springs as u32,
            reference: h.has_reference as u32,
            reference_y: h.has_reference_y as u32,
            mode: totals_mode::REFRESH,
            rebuild_always: h.numerics.rebuild_every_step as u32,
            ncx: grid.sub.cells[0] as u32,
            ncy: grid.sub.cells[1] as u32,
            ncz: grid.sub.cells[2] as u32,
            buckets: grid.buckets as u32,
            hash_bits: grid.hash_bits,
            sub_max: grid.sub_max as u32,
            sub_total: grid.sub_total as u32,
            scan_blocks: grid.scan_blocks() as u32,
            atomics_stride: sizes.atomics as u32,
            cells_stride: sizes.cells as u32,
            subs_stride: sizes.subs as u32,
            trace_stride: 2 * sizes.trace as u32,
            ..Default::default()
        }
    }

    /// System `k`'s uniform block for an evaluation at fixed state (a law switch, an import, an affine
    /// step), recorded: the state's velocities, no spring stretch, the drive's rate.
    fn refresh_params(&self, k: usize) -> Result<Params, EngineError> {
        let h = &self.hosts[k];
        let grid = self.grid(h.numerics.skin)?;
        let shear = !h.drive.is_rest();
        Ok(Params { rate: if shear { h.drive.rate_at(h.time) } else { 0.0 }, record: 1, ..self.base_params(k, h.numerics.skin, &grid) })
    }

    /// One set of blocks per step: `blocks[k]` for the listed systems, the others sitting out.
    fn blocks_for(&self, listed: &[(usize, Params)]) -> Vec<Params> {
        let mut blocks = vec![Params { live: 0, n: self.n() as u32, systems: self.systems() as u32, ..Default::default() }; self.systems()];
        for &(k, p) in listed {
            blocks[k] = p;
        }
        blocks
    }

    /// Write the uniform blocks (`steps` sets of one block per system) from the first entry on.
    fn write_params(&self, blocks: &[Params]) {
        let b = &self.buffers;
        let per = self.systems();
        let size = std::mem::size_of::<Params>() * per;
        let sets = blocks.len() / per;
        assert!(sets <= b.params_entries, "{sets} sets of uniform blocks for {} entries", b.params_entries);
        let mut bytes = vec![0u8; b.params_stride as usize * sets];
        for (s, set) in blocks.chunks(per).enumerate() {
            let at = s * b.params_stride as usize;
            bytes[at..at + size].copy_from_slice(bytemuck::cast_slice(set));
        }
        self.gpu.queue.write_buffer(&b.params, 0, &bytes);
    }

    /// Reset the status words of system `k` (all but the build count) before a call.
    fn reset_status(&self, k: usize) {
        let words = fresh_status();
        self.buffers.write(&self.gpu, Buffer::Status, k, 1, &words[1..]);
    }

    /// The status words of every system (waits for the device).
    fn read_status(&self) -> Vec<[u32; status::LEN]> {
        let all: Vec<u32> = self.gpu.read(self.buffers.buffer(Buffer::Status), status::LEN * self.systems());
        all.chunks(status::LEN).map(|c| c.try_into().expect("a system's status words")).collect()
    }

    /// Encode and submit one compute pass over the uniform blocks already written.
    fn submit(&self, encode: impl FnOnce(&mut wgpu::ComputePass<'_>, &Encoder<'_>)) {
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            encode(&mut pass, &Encoder { p: &self.pipelines, b: &self.buffers });
        }
        self.gpu.queue.submit([encoder.finish()]);
    }

    /// Add the device's builds since the last count to each system's counters.
    fn count_builds(&mut self, words: &[[u32; status::LEN]]) {
        for (h, w) in self.hosts.iter_mut().zip(words) {
            h.counters.neighbour_builds += (w[status::BUILDS] - h.builds_seen) as u64;
            h.builds_seen = w[status::BUILDS];
        }
    }

    /// A requested step against the limit of system `k`'s contact network (`time_step::check_requested_step`).
    fn check_time_step(&mut self, k: usize, dt: Real, law: &ContactParameters) -> Result<(), EngineError> {
        let unchecked = self.hosts[k].numerics.unchecked_time_step;
        let shapes = self.shapes.clone();
        check_requested_step(dt, law, &shapes, || network_modes_of_state(&self.export_state(k), law).stability_limit(), unchecked)
    }

    /// The stiffest modes of system `k`'s law and current contact network.
    fn network_modes(&mut self, k: usize) -> NetworkModes {
        let law = self.hosts[k].law;
        network_modes_of_state(&self.export_state(k), &law)
    }

    fn stability_limit(&mut self, k: usize) -> Real {
        self.network_modes(k).stability_limit()
    }

    /// What an instability of system `k` names as its likely cause.
    fn likely_cause(&mut self, k: usize) -> LikelyCause {
        let limit = self.stability_limit(k);
        let h = &self.hosts[k];
        LikelyCause { dt: h.dt, limit, default_dt: default_time_step(&h.law, &self.shapes), strain_rate: h.drive.rate_at(h.time) }
    }

    fn set_time_step(&mut self, k: usize, dt: Real) -> Result<(), EngineError> {
        let law = self.hosts[k].law;
        self.check_time_step(k, dt, &law)?;
        self.fix_time_step(k, dt);
        Ok(())
    }

    /// [`Backend::set_time_step_under`] for system `k`.
    fn set_time_step_under(&mut self, k: usize, dt: Real, limit: Real) -> Result<(), EngineError> {
        let (law, unchecked) = (self.hosts[k].law, self.hosts[k].numerics.unchecked_time_step);
        check_requested_step(dt, &law, &self.shapes, || limit, unchecked)?;
        self.fix_time_step(k, dt);
        Ok(())
    }

    fn fix_time_step(&mut self, k: usize, dt: Real) {
        self.hosts[k].time_step = TimeStepChoice::Fixed(dt);
        self.hosts[k].update_time_step(&self.shapes);
    }
}

/// The terms of a law: dashpots, a tangential spring, the Coulomb cap.
fn law_terms(kind: crate::contact::LawKind) -> (bool, bool, bool) {
    use crate::contact::LawKind;
    match kind {
        LawKind::Elastic => (false, false, false),
        LawKind::ViscousTangential => (true, false, false),
        LawKind::CappedSpring => (true, true, true),
        LawKind::UncappedSpring => (true, true, false),
    }
}

/// The pipelines and buffers a compute pass encodes with, and the dispatch sequences the calls share.
struct Encoder<'a> {
    p: &'a Pipelines,
    b: &'a DeviceBuffers,
}

impl Encoder<'_> {
    /// Bind the uniform blocks of step `set` (and the indirect arguments).
    fn bind(&self, pass: &mut wgpu::ComputePass<'_>, set: usize) {
        pass.set_bind_group(0, &self.b.bind_group, &[(set as u64 * self.b.params_stride) as u32]);
        pass.set_bind_group(1, &self.b.indirect_group, &[]);
    }

    fn per_particle(&self, pass: &mut wgpu::ComputePass<'_>, pipeline: &wgpu::ComputePipeline) {
        kernels::per_particle(pass, pipeline, self.b.sizes.n, self.b.sizes.systems);
    }

    fn per_system(&self, pass: &mut wgpu::ComputePass<'_>, pipeline: &wgpu::ComputePipeline) {
        kernels::per_system(pass, pipeline, self.b.sizes.systems);
    }

    /// An evaluation and its totals (the uniform blocks say which kind).
    fn evaluate(&self, pass: &mut wgpu::ComputePass<'_>) {
        self.per_particle(pass, &self.p.forces);
        self.per_system(pass, &self.p.totals);
    }

    /// One velocity-Verlet step.
    fn step(&self, pass: &mut wgpu::ComputePass<'_>) {
        self.per_particle(pass, &self.p.kick_drift);
        self.rebuild(pass);
        self.evaluate(pass);
    }
}

/// One system on the device, alone or one of a [`GpuBatch`]: the GPU backend.
pub struct GpuBackend {
    systems: Rc<RefCell<Systems>>,
    index: usize,
}

impl GpuBackend {
    /// A backend holding `configuration` at rest under `law`.
    pub fn new(configuration: Configuration, law: ContactParameters, options: GpuOptions) -> Result<Self, EngineError> {
        let state = SystemState::at_rest(configuration, law, options.numerics.skin);
        Self::from_state(&state, options)
    }

    /// A backend continuing from an exported state (a checkpoint).
    pub fn from_state(state: &SystemState, options: GpuOptions) -> Result<Self, EngineError> {
        let systems = Systems::new(std::slice::from_ref(state), options)?;
        Ok(GpuBackend { systems: Rc::new(RefCell::new(systems)), index: 0 })
    }

    /// The adapter this backend runs on.
    pub fn adapter(&self) -> AdapterReport {
        self.systems.borrow().gpu.adapter.clone()
    }

    /// This system's index in its batch.
    pub fn index(&self) -> usize {
        self.index
    }

    /// The rows the device lists now (every partner of each rod, ascending; tests compare them with the
    /// CPU's list).
    pub fn device_neighbour_rows(&self) -> Vec<Vec<u32>> {
        self.systems.borrow().neighbour_rows(self.index)
    }

    /// Rebuild the device's list now from the device's positions (tests and benchmarks), and wait for it.
    pub fn rebuild_neighbour_list(&mut self) -> Result<(), EngineError> {
        self.systems.borrow_mut().forced_rebuild(self.index)
    }

    fn with<T>(&self, f: impl FnOnce(&mut Systems, usize) -> T) -> T {
        f(&mut self.systems.borrow_mut(), self.index)
    }

    fn host<T>(&self, f: impl FnOnce(&SystemHost) -> T) -> T {
        f(&self.systems.borrow().hosts[self.index])
    }
}

impl Backend for GpuBackend {
    fn info(&self) -> BackendInfo {
        let a = self.adapter();
        BackendInfo {
            name: "gpu".into(),
            device: format!("{} ({} {})", a.name, a.backend, a.device_type),
            precision: "f64".into(),
            threads: 1,
        }
    }

    fn particle_count(&self) -> usize {
        self.systems.borrow().n()
    }

    fn law(&self) -> ContactParameters {
        self.host(|h| h.law)
    }

    fn set_law(&mut self, law: ContactParameters) -> Result<(), EngineError> {
        self.with(|s, k| s.set_law(k, law))
    }

    fn drive(&self) -> Drive {
        self.host(|h| h.drive)
    }

    fn set_drive(&mut self, drive: Drive) {
        // the drive lives on the host: the state does not change (the observation's strain rate does)
        self.with(|s, k| {
            s.hosts[k].drive = drive;
            s.hosts[k].touched();
        })
    }

    fn time_step(&self) -> Real {
        self.host(|h| h.dt)
    }

    fn set_time_step(&mut self, dt: Real) -> Result<(), EngineError> {
        self.with(|s, k| s.set_time_step(k, dt))
    }

    fn set_time_step_under(&mut self, dt: Real, limit: Real) -> Result<(), EngineError> {
        self.with(|s, k| s.set_time_step_under(k, dt, limit))
    }

    fn use_default_time_step(&mut self) {
        self.with(|s, k| {
            s.hosts[k].time_step = TimeStepChoice::Default;
            let shapes = s.shapes.clone();
            s.hosts[k].update_time_step(&shapes);
        })
    }

    fn network_modes(&self) -> NetworkModes {
        self.with(|s, k| s.network_modes(k))
    }

    fn advance(&mut self, steps: u64) -> Result<(), EngineError> {
        self.with(|s, k| s.advance(&[(k, steps)]).remove(0))
    }

    fn apply_affine_strain(&mut self, d_gamma: Real) {
        self.with(|s, k| s.apply_affine_strain(k, d_gamma)).expect("an affine step on the device")
    }

    fn scale_box(&mut self, _edge: Real) -> Result<(), EngineError> {
        Err(EngineError::NotOnThisBackend(
            "the GPU backend keeps its box (its cell grid, and a batch's systems, share it): an isotropic compression runs on the CPU backend",
        ))
    }

    fn minimise_with(&mut self, options: &FireOptions, hooks: FireHooks) -> Result<FireReport, EngineError> {
        self.with(|s, k| s.minimise(k, options, hooks))
    }

    fn observe(&self) -> Observables {
        self.with(|s, k| s.observe(k))
    }

    fn mark_reference(&mut self) {
        self.with(|s, k| s.mark_reference(k))
    }

    fn export_state(&self) -> SystemState {
        self.with(|s, k| s.export_state(k))
    }

    fn import_state(&mut self, state: &SystemState) -> Result<(), EngineError> {
        self.with(|s, k| s.import_state(k, state))
    }

    fn forces(&self) -> ForceSnapshot {
        self.with(|s, k| s.forces(k))
    }

    fn counters(&self) -> WorkCounters {
        self.with(|s, k| WorkCounters { table_grows: s.table_grows, ..s.hosts[k].counters })
    }

    fn host_seconds(&self) -> Option<Real> {
        Some(self.host(|h| h.host_seconds))
    }
}
