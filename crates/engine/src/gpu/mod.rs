//! The GPU backend: WGSL compute kernels through wgpu, in f64.
//!
//! **What runs where.** The device runs the loops: velocity-Verlet steps (forces and torques with the
//! tangential history, integration with rotations and Lees-Edwards streaming, the energy budget), the
//! neighbour-list rebuilds (decided on the device, dispatched indirectly, history carried by partner id)
//! and FIRE 2.0 with its scalar control. Everything that happens once per sample or per protocol phase
//! (observables, checkpoints, law switches, the reference state, affine steps) is done by a host *mirror*:
//! a [`CpuBackend`] that holds the same state whenever the host is asked for it. So the definitions of
//! every observable are the reference's own, and a state moves between the two sides through the same
//! [`SystemState`] a checkpoint uses. The mirror is reached through the `Backend` trait and the narrow
//! interface of `cpu/mirror.rs` only.
//!
//! **The host loop.** A call to `advance(k)` writes one uniform block per step (strain, strain rate and
//! Lees-Edwards offset, all computed on the host, where f64 `sin` exists), encodes up to
//! `steps_per_submit` steps per submit (7 dispatches each), and reads back only a few status words at the
//! end of the call. FIRE is submitted in chunks of iterations; every kernel is a no-op once the device's
//! control has stopped, so the iteration count is exact.
//!
//! **Determinism.** No floating-point atomics. Each pair is evaluated in canonical order (lower index
//! first) by both of its particles, and each particle sums its partners above it, then below it, in
//! ascending order: the order of the CPU reference. Reductions over particles are fixed trees in one
//! workgroup. A run is bit-reproducible on one device; against the CPU it differs by round-off (the trees,
//! and the series for `sin`/`cos`, which naga lacks in f64).
//!
//! **Capacity.** Rows have a fixed capacity (1.5 times the fullest row at upload, plus 8: `row_slack`). A
//! build that finds more partners records the need; the call is then redone from its starting state with a
//! larger capacity (the results do not depend on it), so nothing is ever truncated.
//!
//! **Files**, named after their CPU twins where they have one: `state_io.rs` (upload to and download from
//! the device), `advance.rs` (the step loop; the CPU's is in `cpu/mod.rs`), `minimise.rs` (FIRE),
//! `neighbour.rs` (the host side of the device's list: rows, capacity, cell grid, the build's dispatch),
//! `buffers.rs` (one uploaded system's buffers and bind groups), `layout.rs` (what host and kernels agree
//! on: the uniform block, the bindings, strides and indices), `kernels.rs` (the per-scene shader source and
//! pipelines), `device.rs` (adapters), and `shaders/` (the WGSL, one file per part of the step).

mod advance;
mod buffers;
mod device;
mod kernels;
mod layout;
mod minimise;
mod neighbour;
mod state_io;

pub use device::{adapter_for_test, adapters, gpu_test_gate, usable_adapter, AdapterReport, GpuDevice, GpuTestGate};

use crate::backend::{Backend, BackendInfo, ForceSnapshot, WorkCounters};
use crate::boundary::LeesEdwardsBox;
use crate::contact::ContactParameters;
use crate::cpu::{CpuBackend, CpuOptions};
use crate::drive::Drive;
use crate::error::EngineError;
use crate::fire::{FireOptions, FireProgress, FireReport};
use crate::observables::Observables;
use crate::particle::Shape;
use crate::state::{Configuration, SystemState};
use crate::vec3::Real;
use buffers::DeviceState;
use kernels::{Layouts, Pipelines, Variant};
use layout::{status, Params};
use std::cell::{Cell, RefCell};
use std::collections::HashMap;

/// Options of the GPU backend.
#[derive(Clone, Debug, PartialEq)]
pub struct GpuOptions {
    /// Use the first usable adapter whose name contains this; `None`: the preferred one.
    pub adapter: Option<String>,
    /// Options of the host mirror: its threads, and the skin, rebuild rule and time-step check, which the
    /// device follows too (a backend continuing from a state takes the state's skin).
    pub mirror: CpuOptions,
    /// Steps encoded per submit.
    pub steps_per_submit: u32,
    /// FIRE iterations per submit (the convergence flag is read back after each).
    pub fire_iterations_per_submit: u32,
    /// Row capacity at upload: the fullest row times `.0`, plus `.1` (tests use `(1.0, 0)` to force
    /// overflows).
    pub row_slack: (f64, usize),
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            adapter: None,
            mirror: CpuOptions::default(),
            steps_per_submit: 256,
            fire_iterations_per_submit: 200,
            row_slack: (1.5, 8),
        }
    }
}

/// The GPU backend (see the module's documentation): the device holds the state while it runs, the host
/// mirror whenever the host is asked for it.
pub struct GpuBackend {
    gpu: GpuDevice,
    layouts: Layouts,
    pipelines: HashMap<Variant, Pipelines>,
    options: GpuOptions,
    /// The host side: law, drive, time step and the rare operations; current when `host_valid`.
    mirror: RefCell<CpuBackend>,
    host_valid: Cell<bool>,
    /// The uploaded system; current when `device_valid`.
    device: Option<DeviceState>,
    device_valid: bool,
    shapes: Vec<Shape>,
    /// Time, step and strain (current whichever side holds the state).
    time: Real,
    step: u64,
    strain: Real,
    /// Smallest row capacity to use (raised after an overflow).
    min_row_capacity: usize,
    /// Bytes between the uniform blocks of consecutive steps.
    params_stride: u64,
    counters: WorkCounters,
    /// Wall seconds the host spent computing uniform blocks and encoding steps (not submitting or waiting).
    host_seconds: Real,
}

impl GpuBackend {
    /// A backend holding `configuration` at rest under `law`.
    pub fn new(configuration: Configuration, law: ContactParameters, options: GpuOptions) -> Result<Self, EngineError> {
        let mirror = CpuBackend::new(configuration, law, options.mirror)?;
        Self::with_mirror(mirror, options)
    }

    /// A backend continuing from an exported state (a checkpoint).
    pub fn from_state(state: &SystemState, options: GpuOptions) -> Result<Self, EngineError> {
        let mirror = CpuBackend::from_state(state, options.mirror)?;
        Self::with_mirror(mirror, options)
    }

    fn with_mirror(mirror: CpuBackend, options: GpuOptions) -> Result<Self, EngineError> {
        let gpu = GpuDevice::open(options.adapter.as_deref())?;
        let layouts = kernels::layouts(&gpu);
        let params_stride = (std::mem::size_of::<Params>() as u64).next_multiple_of(gpu.limits.min_uniform_buffer_offset_alignment as u64);
        let mut backend = GpuBackend {
            gpu,
            layouts,
            pipelines: HashMap::new(),
            options,
            mirror: RefCell::new(mirror),
            host_valid: Cell::new(true),
            device: None,
            device_valid: false,
            shapes: Vec::new(),
            time: 0.0,
            step: 0,
            strain: 0.0,
            min_row_capacity: 0,
            params_stride,
            counters: WorkCounters::default(),
            host_seconds: 0.0,
        };
        backend.after_host_change();
        Ok(backend)
    }

    /// The adapter this backend runs on.
    pub fn adapter(&self) -> &AdapterReport {
        &self.gpu.adapter
    }

    /// The host mirror changed: take time, step and strain from it; the device copy is stale.
    fn after_host_change(&mut self) {
        let m = self.mirror.get_mut();
        let settings = m.mirror_settings();
        self.time = settings.time;
        self.step = settings.step;
        self.strain = settings.bx.strain;
        self.shapes = m.shapes();
        self.host_valid.set(true);
        self.device_valid = false;
    }

    /// Make the mirror current (a read-back when the device ran last).
    fn sync_host(&self) {
        if !self.host_valid.get() {
            self.download(false).expect("a state from the device imports into the mirror");
            self.host_valid.set(true);
        }
    }

    fn mirror_mut(&mut self) -> &mut CpuBackend {
        self.sync_host();
        self.mirror.get_mut()
    }

    /// The uploaded system (every caller runs after an upload).
    fn uploaded(&self) -> &DeviceState {
        self.device.as_ref().expect("a system uploaded to the device")
    }

    fn pipelines(&mut self, v: Variant) -> &Pipelines {
        let (gpu, layouts) = (&self.gpu, &self.layouts);
        self.pipelines.entry(v).or_insert_with(|| Pipelines::new(gpu, layouts, v))
    }

    /// Write uniform blocks from the first entry on, one per step.
    fn write_params(&self, params: &[Params]) {
        let stride = self.params_stride as usize;
        let mut bytes = vec![0u8; stride * params.len()];
        for (k, p) in params.iter().enumerate() {
            bytes[k * stride..k * stride + std::mem::size_of::<Params>()].copy_from_slice(bytemuck::bytes_of(p));
        }
        self.gpu.queue.write_buffer(&self.uploaded().params, 0, &bytes);
    }

    /// The fixed part of every uniform block.
    fn base_params(&self, law: &ContactParameters) -> Params {
        let d = self.uploaded();
        let settings = self.mirror.borrow().mirror_settings();
        let l = settings.bx.lengths;
        let bx = LeesEdwardsBox { lengths: l, strain: self.strain };
        Params {
            lx: l.x,
            ly: l.y,
            lz: l.z,
            offset: bx.lees_edwards_offset(),
            strain: self.strain,
            k_n: law.k_n,
            k_t: law.k_t,
            c_n: law.c_n,
            c_t: law.c_t,
            mu: law.mu,
            skin: d.skin,
            reach: d.reach,
            n: d.n as u32,
            row_capacity: d.row_capacity as u32,
            rebuild_always: settings.rebuild_every_step as u32,
            ncx: d.grid.cells[0],
            ncy: d.grid.cells[1],
            ncz: d.grid.cells[2],
            cwx: d.grid.width[0],
            cwy: d.grid.width[1],
            cwz: d.grid.width[2],
            ..Default::default()
        }
    }

    /// The device's status words (waits for the device).
    fn read_status(&self) -> Vec<u32> {
        self.gpu.read(self.uploaded().buffer("status"), status::LEN)
    }
}

impl Backend for GpuBackend {
    fn info(&self) -> BackendInfo {
        let a = &self.gpu.adapter;
        BackendInfo {
            name: "gpu".into(),
            device: format!("{} ({} {})", a.name, a.backend, a.device_type),
            precision: "f64".into(),
            threads: self.mirror.borrow().threads(),
        }
    }

    fn particle_count(&self) -> usize {
        self.shapes.len()
    }

    fn law(&self) -> ContactParameters {
        self.mirror.borrow().law()
    }

    fn set_law(&mut self, law: ContactParameters) -> Result<(), EngineError> {
        self.mirror_mut().set_law(law)?;
        self.after_host_change();
        Ok(())
    }

    fn drive(&self) -> Drive {
        self.mirror.borrow().drive()
    }

    fn set_drive(&mut self, drive: Drive) {
        // the drive lives on the host only: the device state stays valid
        self.mirror.get_mut().set_drive(drive);
    }

    fn time_step(&self) -> Real {
        self.mirror.borrow().time_step()
    }

    fn set_time_step(&mut self, dt: Real) -> Result<(), EngineError> {
        // the limit depends on the contacts: the mirror must hold the current ones
        self.mirror_mut().set_time_step(dt)
    }

    fn use_default_time_step(&mut self) {
        self.mirror.get_mut().use_default_time_step();
    }

    fn stability_limit(&self) -> Real {
        self.sync_host();
        self.mirror.borrow().stability_limit()
    }

    fn advance(&mut self, steps: u64) -> Result<(), EngineError> {
        if steps == 0 {
            return Ok(());
        }
        self.sync_host();
        loop {
            if self.run_steps(steps)? {
                return Ok(());
            }
            // overflow: redo from the (valid) mirror with more room per row
            self.device_valid = false;
        }
    }

    fn apply_affine_strain(&mut self, d_gamma: Real) {
        self.mirror_mut().apply_affine_strain(d_gamma);
        self.after_host_change();
    }

    fn minimise_with_progress(&mut self, options: &FireOptions, progress: &mut dyn FnMut(&FireProgress)) -> FireReport {
        self.sync_host();
        loop {
            match self.run_fire(options, progress) {
                Ok(Some(report)) => return report,
                Ok(None) => continue,
                Err(e) => return FireReport { stop_reason: Some(format!("{e}")), ..Default::default() },
            }
        }
    }

    fn observe(&self) -> Observables {
        self.sync_host();
        self.mirror.borrow().observe()
    }

    fn mark_reference(&mut self) {
        self.mirror_mut().mark_reference();
        self.after_host_change();
    }

    fn export_state(&self) -> SystemState {
        self.sync_host();
        self.mirror.borrow().export_state()
    }

    fn import_state(&mut self, state: &SystemState) -> Result<(), EngineError> {
        self.mirror.get_mut().import_state(state)?;
        self.after_host_change();
        Ok(())
    }

    fn forces(&self) -> ForceSnapshot {
        self.sync_host();
        self.mirror.borrow().forces()
    }

    fn counters(&self) -> WorkCounters {
        self.counters
    }

    fn host_seconds(&self) -> Option<Real> {
        Some(self.host_seconds)
    }
}
