//! The GPU backend: WGSL compute kernels through wgpu, in f64.
//!
//! **What runs where.** The device runs the loops: velocity-Verlet steps (forces and torques with the
//! tangential history, integration with rotations and Lees-Edwards streaming, the energy budget), the
//! neighbour-list rebuilds (decided on the device, dispatched indirectly, history carried by partner id)
//! and FIRE 2.0 with its scalar control. Everything that happens once per sample or per protocol phase
//! (observables, checkpoints, law switches, the reference state, affine steps) is done by a host *mirror*:
//! a [`CpuBackend`] that holds the same state whenever the host is asked for it. So the definitions of
//! every observable are the reference's own, and a state moves between the two sides through the same
//! [`SystemState`] a checkpoint uses.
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
//! **Capacity.** Rows have a fixed capacity (1.5 times the fullest row at upload, plus 8: `row_slack`). A build that
//! finds more partners records the need; the call is then redone from its starting state with a larger
//! capacity (the results do not depend on it), so nothing is ever truncated.

mod device;
mod kernels;

pub use device::{adapter_for_test, adapters, usable_adapter, AdapterReport, GpuDevice};

use crate::backend::{Backend, BackendInfo, ForceSnapshot, WorkCounters};
use crate::boundary::LeesEdwardsBox;
use crate::contact::{ContactParameters, LawKind};
use crate::cpu::{CpuBackend, CpuOptions};
use crate::drive::Drive;
use crate::error::EngineError;
use crate::fire::{FireOptions, FireProgress, FireReport};
use crate::neighbour::{max_listed_centre_distance, NeighbourList, Segment};
use crate::observables::Observables;
use crate::particle::Shape;
use crate::state::{Configuration, ContactEntry, EnergyAccumulators, SystemState};
use crate::time_step::stability_limit;
use crate::vec3::{Real, Vec3};
use kernels::{ctl, cu, Layouts, Params, Pipelines, Variant, REDUCE_WG, RS, RW, SW, WG};
use std::cell::{Cell, RefCell};
use std::collections::HashMap;

/// Options of the GPU backend.
#[derive(Clone, Debug, PartialEq)]
pub struct GpuOptions {
    /// Use the first usable adapter whose name contains this; `None`: the preferred one.
    pub adapter: Option<String>,
    /// Skin, rebuild policy, and the threads of the host mirror.
    pub cpu: CpuOptions,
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
            cpu: CpuOptions::default(),
            steps_per_submit: 256,
            fire_iterations_per_submit: 200,
            row_slack: (1.5, 8),
        }
    }
}

/// The buffers of one uploaded system.
struct DeviceState {
    n: usize,
    cap: usize,
    springs: bool,
    reference: bool,
    rod: wgpu::Buffer,
    yimg: wgpu::Buffer,
    nbr: wgpu::Buffer,
    count: wgpu::Buffer,
    springs_buf: wgpu::Buffer,
    refs: wgpu::Buffer,
    slots: wgpu::Buffer,
    ctl: wgpu::Buffer,
    ctlu: wgpu::Buffer,
    indirect: wgpu::Buffer,
    trace: wgpu::Buffer,
    params: wgpu::Buffer,
    params_entries: usize,
    bind_group: wgpu::BindGroup,
    indirect_group: wgpu::BindGroup,
    /// The skin the rows were listed with, and the largest centre distance of a listed pair.
    skin: Real,
    reach: Real,
    /// The neighbour build's cell grid: cells and widths along x, y, z.
    grid: ([u32; 3], [f64; 3]),
    /// Image counts at upload; the device counts crossings since.
    y_base: Vec<i64>,
    /// `ctlu[BUILDS]` already added to the counters.
    builds_seen: u32,
}

pub struct GpuBackend {
    gpu: GpuDevice,
    layouts: Layouts,
    pipelines: HashMap<Variant, Pipelines>,
    options: GpuOptions,
    /// The host side: law, drive, time step and the rare operations; current when `host_valid`.
    mirror: RefCell<CpuBackend>,
    host_valid: Cell<bool>,
    dev: Option<DeviceState>,
    device_valid: bool,
    shapes: Vec<Shape>,
    /// Time, step and strain (current whichever side holds the state).
    time: Real,
    step: u64,
    strain: Real,
    /// Smallest row capacity to use (raised after an overflow).
    min_cap: usize,
    stride: u64,
    counters: WorkCounters,
    /// Wall seconds the host spent computing uniform blocks and encoding steps (not submitting or waiting).
    host_seconds: Real,
}

impl GpuBackend {
    /// A backend holding `configuration` at rest under `law`.
    pub fn new(configuration: Configuration, law: ContactParameters, options: GpuOptions) -> Result<Self, EngineError> {
        let mirror = CpuBackend::new(configuration, law, options.cpu)?;
        Self::with_mirror(mirror, options)
    }

    /// A backend continuing from an exported state (a checkpoint).
    pub fn from_state(state: &SystemState, options: GpuOptions) -> Result<Self, EngineError> {
        let mirror = CpuBackend::from_state(state, options.cpu)?;
        Self::with_mirror(mirror, options)
    }

    fn with_mirror(mirror: CpuBackend, options: GpuOptions) -> Result<Self, EngineError> {
        let gpu = GpuDevice::open(options.adapter.as_deref())?;
        let layouts = kernels::layouts(&gpu);
        let stride = (std::mem::size_of::<Params>() as u64).next_multiple_of(gpu.limits.min_uniform_buffer_offset_alignment as u64);
        let mut backend = GpuBackend {
            gpu,
            layouts,
            pipelines: HashMap::new(),
            options,
            mirror: RefCell::new(mirror),
            host_valid: Cell::new(true),
            dev: None,
            device_valid: false,
            shapes: Vec::new(),
            time: 0.0,
            step: 0,
            strain: 0.0,
            min_cap: 0,
            stride,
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
        self.time = m.time;
        self.step = m.step;
        self.strain = m.bx.strain;
        self.shapes = m.export_shapes();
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

    fn pipelines(&mut self, v: Variant) -> &Pipelines {
        let (gpu, layouts) = (&self.gpu, &self.layouts);
        self.pipelines.entry(v).or_insert_with(|| Pipelines::new(gpu, layouts, v))
    }

    /// Copy the mirror's state to the device, listing pairs within `skin`. `at_rest` zeroes the velocities.
    fn upload(&mut self, skin: Real, at_rest: bool, trace_entries: usize) -> Result<(), EngineError> {
        let m = self.mirror.get_mut();
        let st = m.export_state();
        let forces = m.forces();
        let c = &st.configuration;
        let n = c.len();
        let segments: Vec<Segment> = (0..n)
            .map(|i| Segment {
                centre: c.positions[i],
                axis: c.axes[i],
                half_length: 0.5 * c.shapes[i].length,
                diameter: c.shapes[i].diameter,
            })
            .collect();
        let mut list = NeighbourList::default();
        list.build(&c.bx, &segments, skin);
        let mut full: Vec<Vec<u32>> = vec![Vec::new(); n];
        for i in 0..n {
            for &j in list.row(i) {
                full[i].push(j);
                full[j as usize].push(i as u32);
            }
        }
        let widest = full.iter().map(Vec::len).max().unwrap_or(0);
        let (factor, extra) = self.options.row_slack;
        let cap = (((widest as f64 * factor).ceil() as usize).max(widest) + extra).max(self.min_cap).max(1);
        let mut nbr = vec![0u32; n * cap];
        let count: Vec<u32> = full.iter().map(|r| r.len() as u32).collect();
        for (i, row) in full.iter().enumerate() {
            nbr[i * cap..i * cap + row.len()].copy_from_slice(row);
        }
        let mut springs = vec![0.0f64; if st.has_springs { 3 * n * cap } else { 0 }];
        let mut refs = vec![-1.0f64; if st.has_reference { n * cap } else { 0 }];
        // the last evaluation of every contact, in its canonical slot (as a step records it)
        let mut slots = vec![0.0f64; SW * n * cap];
        for e in &st.contacts {
            for (a, b) in [(e.i, e.j), (e.j, e.i)] {
                let k = full[a as usize].binary_search(&b).map_err(|_| {
                    EngineError::StateMismatch(format!("contact ({}, {}) is farther apart than the neighbour cut-off", e.i, e.j))
                })?;
                let s = a as usize * cap + k;
                if st.has_springs {
                    springs[3 * s..3 * s + 3].copy_from_slice(&[e.spring.x, e.spring.y, e.spring.z]);
                }
                if st.has_reference && !e.reference_overlap.is_nan() {
                    refs[s] = e.reference_overlap;
                }
                if a == e.i && e.in_contact {
                    let o = SW * s;
                    for (v, x) in [e.force, e.tangential_force, e.torque_i, e.torque_j].iter().enumerate() {
                        slots[o + 3 * v..o + 3 * v + 3].copy_from_slice(&[x.x, x.y, x.z]);
                    }
                    slots[o + 12] = (1 + 2 * e.sliding as u32) as f64;
                }
            }
        }
        let mut props = Vec::with_capacity(5 * n);
        for s in &c.shapes {
            let inertia = s.inertia();
            props.extend_from_slice(&[0.5 * s.length, s.diameter, s.mass, inertia.parallel, inertia.perpendicular]);
        }
        let mut rod = vec![0.0f64; RS * n];
        let mut ft = vec![0.0f64; 6 * n];
        for i in 0..n {
            let (u, l) = if at_rest { (Vec3::ZERO, Vec3::ZERO) } else { (st.velocities[i], st.angular_momenta[i]) };
            let r = &mut rod[RS * i..RS * (i + 1)];
            for (k, v) in [c.positions[i], c.axes[i], u, l, Vec3::ZERO, c.axes[i]].iter().enumerate() {
                r[3 * k..3 * k + 3].copy_from_slice(&[v.x, v.y, v.z]);
            }
            let (f, t) = (forces.forces[i], forces.torques[i]);
            ft[6 * i..6 * i + 6].copy_from_slice(&[f.x, f.y, f.z, t.x, t.y, t.z]);
        }
        let mut ctl_init = vec![0.0f64; ctl::LEN];
        ctl_init[ctl::WORK] = st.energy.work;
        ctl_init[ctl::VISCOUS] = st.energy.viscous_dissipation;
        ctl_init[ctl::COULOMB] = st.energy.coulomb_dissipation;
        ctl_init[ctl::STRAIN_AT_BUILD] = c.bx.strain;
        let ctlu_init = initial_status();

        let g = &self.gpu;
        let none = wgpu::BufferUsages::empty();
        let props_buf = g.storage("props", &props, none);
        let rod_buf = g.storage("rod", &rod, none);
        let ft_buf = g.storage("ft", &ft, none);
        let yimg = g.storage("yimg", &vec![0i32; n], none);
        let nbr_buf = g.storage("nbr", &nbr, none);
        let count_buf = g.storage("count", &count, none);
        let springs_buf = g.storage("springs", &springs, none);
        let refs_buf = g.storage("refs", &refs, none);
        let new_nbr = g.storage("new_nbr", &nbr, none);
        let new_count = g.storage("new_count", &count, none);
        let new_springs = g.storage("new_springs", &springs, none);
        let new_refs = g.storage("new_refs", &refs, none);
        let rowsum = g.storage("rowsum", &vec![0.0f64; RW * n], none);
        let slots = g.storage("slots", &slots, none);
        let ctl_buf = g.storage("ctl", &ctl_init, none);
        let ctlu_buf = g.storage("ctlu", &ctlu_init, none);
        let indirect = g.storage("indirect", &[0u32, 1, 1, 0, 1, 1], wgpu::BufferUsages::INDIRECT);
        let trace = g.storage("trace", &vec![0.0f64; 2 * trace_entries], none);
        // centre cells at least as wide as the largest centre distance of a listed pair
        let reach = max_listed_centre_distance(&segments, skin);
        let l = [c.bx.lengths.x, c.bx.lengths.y, c.bx.lengths.z];
        let cells_along = l.map(|e| ((e / reach).floor() as u32).max(1));
        let grid = (cells_along, [l[0] / cells_along[0] as f64, l[1] / cells_along[1] as f64, l[2] / cells_along[2] as f64]);
        let cell_total = cells_along.iter().map(|&k| k as usize).product::<usize>();
        let cell_atomics = g.storage("cell atomics", &vec![0u32; 2 * cell_total], none);
        let cells = g.storage("cells", &vec![0u32; cell_total + 1 + n], none);
        let params_entries = self.options.steps_per_submit.max(2) as usize;
        let params = g.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: self.stride * params_entries as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let storage = [
            &props_buf,
            &rod_buf,
            &ft_buf,
            &yimg,
            &nbr_buf,
            &count_buf,
            &springs_buf,
            &refs_buf,
            &new_nbr,
            &new_count,
            &new_springs,
            &new_refs,
            &rowsum,
            &slots,
            &ctl_buf,
            &ctlu_buf,
            &trace,
            &cell_atomics,
            &cells,
        ];
        let mut entries = vec![wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &params,
                offset: 0,
                size: std::num::NonZeroU64::new(std::mem::size_of::<Params>() as u64),
            }),
        }];
        for (k, b) in storage.iter().enumerate() {
            entries.push(wgpu::BindGroupEntry { binding: k as u32 + 1, resource: b.as_entire_binding() });
        }
        let bind_group = g.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("rodpack"),
            layout: &self.layouts.group0,
            entries: &entries,
        });
        let indirect_group = g.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("indirect"),
            layout: &self.layouts.group1,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: indirect.as_entire_binding() }],
        });
        self.dev = Some(DeviceState {
            n,
            cap,
            springs: st.has_springs,
            reference: st.has_reference,
            rod: rod_buf,

            yimg,
            nbr: nbr_buf,
            count: count_buf,
            springs_buf,
            refs: refs_buf,
            slots,
            ctl: ctl_buf,
            ctlu: ctlu_buf,
            indirect,
            trace,
            params,
            params_entries,
            bind_group,
            indirect_group,
            skin,
            reach,
            grid,
            y_base: st.y_images.clone(),
            builds_seen: 0,
        });
        self.device_valid = true;
        self.counters.neighbour_builds += 1;
        self.resume_virial(st.law.kind().map_err(EngineError::InvalidLaw)?);
        Ok(())
    }

    /// The total virial of the uploaded contacts, reduced on the device (see `resume_rows`).
    fn resume_virial(&mut self, law: LawKind) {
        let d = self.dev.as_ref().expect("device state");
        let variant = Variant { law, shear: false, springs: d.springs, reference: d.reference };
        let n = d.n as u32;
        let params = self.base_params(&self.mirror.borrow().law);
        self.write_params(&[params]);
        self.pipelines(variant);
        let (p, d) = (&self.pipelines[&variant], self.dev.as_ref().expect("device state"));
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_bind_group(0, &d.bind_group, &[0]);
            per_particle(&mut pass, &p.resume_rows, n);
            single(&mut pass, &p.totals);
        }
        self.gpu.queue.submit([encoder.finish()]);
    }

    /// Rebuild the mirror from the device (after `at_rest`: FIRE, so velocities are zero).
    fn download(&self, at_rest: bool) -> Result<(), EngineError> {
        let d = self.dev.as_ref().expect("a device state to download");
        let g = &self.gpu;
        let n = d.n;
        let rod: Vec<f64> = g.read(&d.rod, RS * n);
        let yimg: Vec<i32> = g.read(&d.yimg, n);
        let count: Vec<u32> = g.read(&d.count, n);
        let nbr: Vec<u32> = g.read(&d.nbr, n * d.cap);
        let springs: Vec<f64> = if d.springs { g.read(&d.springs_buf, 3 * n * d.cap) } else { Vec::new() };
        let refs: Vec<f64> = if d.reference { g.read(&d.refs, n * d.cap) } else { Vec::new() };
        let slots: Vec<f64> = g.read(&d.slots, SW * n * d.cap);
        let control: Vec<f64> = g.read(&d.ctl, ctl::LEN);
        let v3 = |b: &[f64], o: usize| Vec3::new(b[o], b[o + 1], b[o + 2]);
        let mut contacts = Vec::new();
        for i in 0..n {
            for k in 0..(count[i] as usize).min(d.cap) {
                let j = nbr[i * d.cap + k] as usize;
                let s = i * d.cap + k;
                let flags = slots[SW * s + 12] as u32;
                if j <= i || flags & 1 == 0 {
                    continue;
                }
                let o = SW * s;
                contacts.push(ContactEntry {
                    i: i as u32,
                    j: j as u32,
                    spring: if d.springs { v3(&springs, 3 * s) } else { Vec3::ZERO },
                    reference_overlap: if d.reference && refs[s] >= 0.0 { refs[s] } else { Real::NAN },
                    force: v3(&slots, o),
                    tangential_force: v3(&slots, o + 3),
                    torque_i: v3(&slots, o + 6),
                    torque_j: v3(&slots, o + 9),
                    sliding: flags & 2 != 0,
                    in_contact: true,
                });
            }
        }
        let mut m = self.mirror.borrow_mut();
        let at = |k: usize| (0..n).map(|i| if at_rest && k >= 2 { Vec3::ZERO } else { v3(&rod, RS * i + 3 * k) }).collect::<Vec<_>>();
        let state = SystemState {
            configuration: Configuration {
                bx: LeesEdwardsBox { lengths: m.bx.lengths, strain: self.strain },
                shapes: self.shapes.clone(),
                positions: at(0),
                axes: at(1),
            },
            velocities: at(2),
            angular_momenta: at(3),
            y_images: d.y_base.iter().zip(&yimg).map(|(&b, &y)| b + y as i64).collect(),
            time: self.time,
            step: self.step,
            law: m.law,
            drive: m.drive,
            time_step: m.time_step,
            skin: m.options.skin,
            contacts,
            has_springs: d.springs,
            has_reference: d.reference,
            energy: EnergyAccumulators {
                work: control[ctl::WORK],
                viscous_dissipation: control[ctl::VISCOUS],
                coulomb_dissipation: control[ctl::COULOMB],
                ..m.energy
            },
            reference_y: m.reference_y.clone(),
        };
        m.import_state(&state)
    }

    fn write_params(&self, params: &[Params]) {
        let d = self.dev.as_ref().expect("device state");
        let mut bytes = vec![0u8; self.stride as usize * params.len()];
        for (k, p) in params.iter().enumerate() {
            let o = k * self.stride as usize;
            bytes[o..o + std::mem::size_of::<Params>()].copy_from_slice(bytemuck::bytes_of(p));
        }
        self.gpu.queue.write_buffer(&d.params, 0, &bytes);
    }

    /// The fixed part of every uniform block.
    fn base_params(&self, law: &ContactParameters) -> Params {
        let d = self.dev.as_ref().expect("device state");
        let l = self.mirror.borrow().bx.lengths;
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
            cap: d.cap as u32,
            rebuild_always: self.options.cpu.rebuild_every_step as u32,
            ncx: d.grid.0[0],
            ncy: d.grid.0[1],
            ncz: d.grid.0[2],
            cwx: d.grid.1[0],
            cwy: d.grid.1[1],
            cwz: d.grid.1[2],
            ..Default::default()
        }
    }

    fn status(&self) -> Vec<u32> {
        let d = self.dev.as_ref().expect("device state");
        self.gpu.read(&d.ctlu, cu::LEN)
    }

    fn overflowed(&mut self, status: &[u32]) -> bool {
        let d = self.dev.as_ref().expect("device state");
        if status[cu::MAX_ROW] as usize > d.cap {
            let (factor, extra) = self.options.row_slack;
            self.min_cap = (status[cu::MAX_ROW] as f64 * factor).ceil() as usize + extra;
            self.counters.table_grows += 1;
            true
        } else {
            false
        }
    }

    fn count_builds(&mut self, status: &[u32]) {
        let d = self.dev.as_mut().expect("device state");
        self.counters.neighbour_builds += (status[cu::BUILDS] - d.builds_seen) as u64;
        d.builds_seen = status[cu::BUILDS];
    }

    /// One dynamics call on the device, from the mirror's state; `Ok(false)` on a row overflow.
    fn run_steps(&mut self, steps: u64) -> Result<bool, EngineError> {
        let (law, drive, dt, kind, skin, reference) = {
            let m = self.mirror.get_mut();
            (m.law, m.drive, m.dt, m.law.kind().map_err(EngineError::InvalidLaw)?, m.options.skin, m.history.has_reference())
        };
        if !self.device_valid {
            self.upload(skin, false, 0)?;
        }
        let shear = !drive.is_rest();
        let d = self.dev.as_ref().expect("device state");
        let variant = Variant { law: kind, shear, springs: d.springs, reference };
        let (n, per_submit) = (d.n as u32, d.params_entries as u64);
        self.pipelines(variant);
        let base = self.base_params(&law);
        let lengths = self.mirror.borrow().bx.lengths;
        let (start_time, start_step, start_strain) = (self.time, self.step, self.strain);
        let (mut t, mut g0) = (self.time, self.strain);
        let mut done = 0u64;
        let mut history: Vec<(Real, Real)> = Vec::new();
        while done < steps {
            let host_start = std::time::Instant::now();
            let chunk = (steps - done).min(per_submit);
            let mut params = Vec::with_capacity(chunk as usize);
            for k in 0..chunk {
                let g1 = if shear { drive.strain_after(g0, t, dt) } else { g0 };
                let t1 = t + dt;
                params.push(Params {
                    offset: LeesEdwardsBox { lengths, strain: g1 }.lees_edwards_offset(),
                    dt,
                    half_dt: 0.5 * dt,
                    dg: g1 - g0,
                    rate: if shear { drive.rate_at(t1) } else { 0.0 },
                    spring_dt: dt,
                    strain: g1,
                    record: (done + k + 1 == steps) as u32,
                    step: (done + k) as u32,
                    ..base
                });
                history.push((t1, g1));
                (t, g0) = (t1, g1);
            }
            self.write_params(&params);
            let p = &self.pipelines[&variant];
            let d = self.dev.as_ref().expect("device state");
            let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                for k in 0..chunk {
                    pass.set_bind_group(0, &d.bind_group, &[(k * self.stride) as u32]);
                    per_particle(&mut pass, &p.kick_drift, n);
                    decide(&mut pass, &p.decide, d);
                    rebuild(&mut pass, p, d);
                    per_particle(&mut pass, &p.forces, n);
                    single(&mut pass, &p.totals);
                    per_particle(&mut pass, &p.kick, n);
                }
            }
            let commands = encoder.finish();
            // the host's own cost: the uniform blocks and the encoding (a software adapter such as
            // lavapipe runs the work inside submit, which is device time)
            self.host_seconds += host_start.elapsed().as_secs_f64();
            self.gpu.queue.submit([commands]);
            done += chunk;
        }
        let status = self.status();
        if self.overflowed(&status) {
            (self.time, self.step, self.strain) = (start_time, start_step, start_strain);
            return Ok(false);
        }
        self.count_builds(&status);
        self.host_valid.set(false);
        let failed = status[cu::UNSTABLE_STEP];
        let last = if failed != 0 { failed as u64 } else { steps };
        (self.time, self.strain) = history[last as usize - 1];
        self.step = start_step + last;
        self.counters.steps += last;
        if failed != 0 {
            let ratio: Vec<f64> = self.gpu.read(&self.dev.as_ref().expect("device state").ctl, ctl::LEN);
            if status[cu::MOTION_PARTICLE] != u32::MAX {
                return Err(EngineError::Unstable {
                    step: self.step,
                    particle: status[cu::MOTION_PARTICLE] as usize,
                    what: format!("a rod moved {:.3e} of its radius (or radians) in one step", ratio[ctl::MOTION]),
                    cause: self.mirror.borrow().likely_cause(),
                });
            }
            return Err(EngineError::Unstable {
                step: self.step,
                particle: status[cu::BAD_PARTICLE].min(n.saturating_sub(1)) as usize,
                what: format!(
                    "overlap {:.3} of the contact diameter (backbones crossing) or a non-finite stress",
                    ratio[ctl::UNSTABLE_RATIO]
                ),
                cause: self.mirror.borrow().likely_cause(),
            });
        }
        if status[cu::NONFINITE_PARTICLE] != u32::MAX {
            return Err(EngineError::Unstable {
                step: self.step,
                particle: status[cu::NONFINITE_PARTICLE] as usize,
                what: "non-finite position or velocity".into(),
                cause: self.mirror.borrow().likely_cause(),
            });
        }
        Ok(true)
    }

    /// FIRE on the device from the mirror's state; `Ok(None)` on a row overflow.
    fn run_fire(&mut self, o: &FireOptions, progress: &mut dyn FnMut(&FireProgress)) -> Result<Option<FireReport>, EngineError> {
        let (law, skin, springs) = {
            let m = self.mirror.get_mut();
            (m.law, o.skin.unwrap_or(m.options.skin.max(1.0)), m.history.has_springs())
        };
        let dt_unit = stability_limit(&ContactParameters::elastic(), &self.shapes);
        let trace_entries = o.max_iterations.checked_div(o.trace_every).map_or(0, |k| (k + 2) as usize);
        self.upload(skin, true, trace_entries)?;
        let d = self.dev.as_ref().expect("device state");
        let reference = d.reference;
        let variant = Variant { law: LawKind::Elastic, shear: false, springs, reference };
        let n = d.n as u32;
        self.pipelines(variant);
        let base = Params {
            fire_tol: o.force_tolerance,
            fire_dt_max: o.dt_max * dt_unit,
            fire_dt_min: o.dt_min * dt_unit,
            fire_f_inc: o.f_inc,
            fire_f_dec: o.f_dec,
            fire_alpha_start: o.alpha_start,
            fire_f_alpha: o.f_alpha,
            n_delay: o.n_delay,
            n_negative_max: o.n_negative_max,
            trace_every: o.trace_every.min(u32::MAX as u64) as u32,
            max_iterations: o.max_iterations.min(u32::MAX as u64 - 1) as u32,
            ..self.base_params(&law)
        };
        self.write_params(&[base, Params { record: 1, ..base }]);
        {
            // the control's starting step and mixing (adjacent entries of ctl)
            debug_assert_eq!(ctl::FIRE_ALPHA, ctl::FIRE_DT + 1);
            let d = self.dev.as_ref().expect("device state");
            let start = [o.dt_start * dt_unit, o.alpha_start];
            self.gpu.queue.write_buffer(&d.ctl, (ctl::FIRE_DT * 8) as u64, bytemuck::cast_slice(&start));
        }
        let stride = self.stride as u32;
        let encode = |backend: &GpuBackend, iterations: u32, first: bool| {
            let p = &backend.pipelines[&variant];
            let d = backend.dev.as_ref().expect("device state");
            let mut encoder = backend.gpu.device.create_command_encoder(&Default::default());
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                pass.set_bind_group(0, &d.bind_group, &[0]);
                if first {
                    per_particle(&mut pass, &p.forces, n);
                }
                for _ in 0..iterations {
                    single(&mut pass, &p.fire_check);
                    per_particle(&mut pass, &p.fire_power, n);
                    single(&mut pass, &p.fire_control);
                    per_particle(&mut pass, &p.fire_kick, n);
                    single(&mut pass, &p.fire_mix);
                    per_particle(&mut pass, &p.fire_move, n);
                    decide(&mut pass, &p.decide, d);
                    rebuild(&mut pass, p, d);
                    per_particle(&mut pass, &p.forces, n);
                }
                if iterations == 0 {
                    // the final evaluation, recorded for the download
                    pass.set_bind_group(0, &d.bind_group, &[stride]);
                    per_particle(&mut pass, &p.forces, n);
                }
            }
            backend.gpu.queue.submit([encoder.finish()]);
        };
        let mut first = true;
        let mut chunk = self.options.fire_iterations_per_submit.max(1) / 4 + 1;
        let mut next_progress = 0u64;
        let status = loop {
            encode(self, chunk, first);
            first = false;
            let status = self.status();
            if status[cu::FIRE_DONE] != 0 || status[cu::MAX_ROW] as usize > self.dev.as_ref().expect("device state").cap {
                break status;
            }
            let iteration = status[cu::FIRE_ITERATION] as u64;
            if o.progress_every > 0 && iteration >= next_progress {
                // the residuals of the last convergence check, one iteration behind the state
                let control: Vec<f64> = self.gpu.read(&self.dev.as_ref().expect("device state").ctl, ctl::LEN);
                progress(&FireProgress {
                    iteration,
                    max_force: control[ctl::MAX_FORCE],
                    max_torque_over_half_length: control[ctl::MAX_TORQUE],
                    force_tolerance: o.force_tolerance,
                    energy: control[ctl::ENERGY],
                });
                next_progress = (iteration / o.progress_every + 1) * o.progress_every;
            }
            chunk = (chunk * 2).min(self.options.fire_iterations_per_submit.max(1));
        };
        if self.overflowed(&status) {
            return Ok(None);
        }
        self.count_builds(&status);
        // clear the stop flag so that the recorded evaluation runs
        {
            let d = self.dev.as_ref().expect("device state");
            self.gpu.queue.write_buffer(&d.ctlu, (cu::FIRE_DONE * 4) as u64, bytemuck::bytes_of(&0u32));
        }
        encode(self, 0, false);
        let d = self.dev.as_ref().expect("device state");
        let control: Vec<f64> = self.gpu.read(&d.ctl, ctl::LEN);
        let trace: Vec<f64> = self.gpu.read(&d.trace, 2 * status[cu::TRACE_LEN] as usize);
        let iterations = status[cu::FIRE_ITERATION] as u64;
        self.counters.steps += iterations;
        let mut report = FireReport {
            converged: status[cu::FIRE_DONE] == kernels::FIRE_CONVERGED,
            iterations,
            energy: control[ctl::ENERGY],
            max_force: control[ctl::MAX_FORCE],
            max_torque_over_half_length: control[ctl::MAX_TORQUE],
            energy_trace: trace.chunks(2).map(|c| (c[0] as u64, c[1])).collect(),
            uphill_steps: status[cu::FIRE_UPHILL] as u64,
            final_dt: control[ctl::FIRE_DT] / dt_unit,
            stop_reason: match status[cu::FIRE_DONE] {
                kernels::FIRE_MAX_ITERATIONS => Some(format!("reached {} iterations", o.max_iterations)),
                kernels::FIRE_NONFINITE => Some("non-finite force".into()),
                kernels::FIRE_UPHILL => Some(format!("more than {} consecutive uphill steps", o.n_negative_max)),
                _ => None,
            },
        };
        if report.energy_trace.last().map(|e| e.0) != Some(iterations) {
            report.energy_trace.push((iterations, report.energy));
        }
        self.download(true)?;
        let m = self.mirror.get_mut();
        m.refresh_forces();
        self.host_valid.set(true);
        self.device_valid = false;
        Ok(Some(report))
    }
}

fn initial_status() -> Vec<u32> {
    let mut s = vec![0u32; cu::LEN];
    s[cu::NONFINITE_PARTICLE] = u32::MAX;
    s[cu::BAD_PARTICLE] = u32::MAX;
    s[cu::MOTION_PARTICLE] = u32::MAX;
    s
}

fn per_particle(pass: &mut wgpu::ComputePass<'_>, pipeline: &wgpu::ComputePipeline, n: u32) {
    pass.set_pipeline(pipeline);
    pass.dispatch_workgroups(n.div_ceil(WG), 1, 1);
}

/// The neighbour build, dispatched indirectly: no work unless `decide` asked for it.
fn rebuild(pass: &mut wgpu::ComputePass<'_>, p: &Pipelines, d: &DeviceState) {
    for (pipeline, offset) in [(&p.bin_count, 0), (&p.bin_scan, 12), (&p.bin_fill, 0), (&p.build, 0), (&p.commit, 0)] {
        pass.set_pipeline(pipeline);
        pass.dispatch_workgroups_indirect(&d.indirect, offset);
    }
}

fn decide(pass: &mut wgpu::ComputePass<'_>, pipeline: &wgpu::ComputePipeline, d: &DeviceState) {
    pass.set_bind_group(1, &d.indirect_group, &[]);
    single(pass, pipeline);
}

fn single(pass: &mut wgpu::ComputePass<'_>, pipeline: &wgpu::ComputePipeline) {
    debug_assert!(REDUCE_WG.is_power_of_two());
    pass.set_pipeline(pipeline);
    pass.dispatch_workgroups(1, 1, 1);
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
        self.mirror.borrow().law
    }

    fn set_law(&mut self, law: ContactParameters) -> Result<(), EngineError> {
        self.mirror_mut().set_law(law)?;
        self.after_host_change();
        Ok(())
    }

    fn drive(&self) -> Drive {
        self.mirror.borrow().drive
    }

    fn set_drive(&mut self, drive: Drive) {
        // the drive lives on the host only: the device state stays valid
        self.mirror.get_mut().set_drive(drive);
    }

    fn time_step(&self) -> Real {
        self.mirror.borrow().dt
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
