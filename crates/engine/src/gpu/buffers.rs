//! The buffers of one uploaded system, created from their host contents in the binding order of
//! `layout::STORAGE`, and the bind groups the kernels see them through.

use super::device::GpuDevice;
use super::kernels::Layouts;
use super::layout::{Params, STORAGE};
use super::neighbour::DeviceGrid;
use crate::error::EngineError;
use crate::vec3::Real;

/// What an upload puts into the storage buffers, in host memory (the buffers not named here start at zero).
pub(super) struct HostArrays {
    pub n: usize,
    pub row_capacity: usize,
    pub props: Vec<f64>,
    pub rod: Vec<f64>,
    pub ft: Vec<f64>,
    pub nbr: Vec<u32>,
    pub count: Vec<u32>,
    pub springs: Vec<f64>,
    pub refs: Vec<f64>,
    pub slots: Vec<f64>,
    pub scalars: Vec<f64>,
    pub status: Vec<u32>,
    /// Entries of FIRE's energy trace.
    pub trace_entries: usize,
    pub grid: DeviceGrid,
}

impl HostArrays {
    /// The initial bytes of the storage buffer `name`.
    fn contents(&self, name: &str) -> Vec<u8> {
        let bytes = |v: &[u8]| v.to_vec();
        let zeros = |values: usize, size: usize| vec![0u8; values * size];
        let g = &self.grid;
        match name {
            "props" => bytes(bytemuck::cast_slice(&self.props)),
            "rod" => bytes(bytemuck::cast_slice(&self.rod)),
            "ft" => bytes(bytemuck::cast_slice(&self.ft)),
            "y_crossings" => zeros(self.n, 4),
            // the rows being built start as copies of the listed ones
            "nbr" | "new_nbr" => bytes(bytemuck::cast_slice(&self.nbr)),
            "count" | "new_count" => bytes(bytemuck::cast_slice(&self.count)),
            "springs" | "new_springs" => bytes(bytemuck::cast_slice(&self.springs)),
            "refs" | "new_refs" => bytes(bytemuck::cast_slice(&self.refs)),
            "rowsum" => zeros(super::layout::ROWSUM_STRIDE * self.n, 8),
            "slots" => bytes(bytemuck::cast_slice(&self.slots)),
            "scalars" => bytes(bytemuck::cast_slice(&self.scalars)),
            "status" => bytes(bytemuck::cast_slice(&self.status)),
            "trace" => zeros(2 * self.trace_entries, 8),
            "cell_atomics" => zeros(2 * g.buckets, 4),
            "cells" => zeros(g.cells_len(self.n), 4),
            "subs" => zeros(g.subs_len(self.n), 8),
            other => unreachable!("no contents for the storage buffer {other}"),
        }
    }
}

/// The buffers of one uploaded system, and what they were set up with.
pub(super) struct DeviceState {
    pub n: usize,
    pub row_capacity: usize,
    pub springs: bool,
    pub reference: bool,
    /// The storage buffers of bind group 0, in the order of `layout::STORAGE`.
    storage: Vec<wgpu::Buffer>,
    /// The neighbour build's indirect dispatch arguments (bind group 1).
    pub indirect: wgpu::Buffer,
    /// One uniform block per step of a submit.
    pub params: wgpu::Buffer,
    pub params_entries: usize,
    pub bind_group: wgpu::BindGroup,
    pub indirect_group: wgpu::BindGroup,
    /// The skin the rows were listed with, and the largest centre distance of a listed pair.
    pub skin: Real,
    pub reach: Real,
    pub grid: DeviceGrid,
    /// Image counts at upload; the device counts crossings since.
    pub y_base: Vec<i64>,
    /// `status[BUILDS]` already added to the counters.
    pub builds_seen: u32,
}

/// How an upload sets a system up, besides the buffers' contents.
pub(super) struct Setup {
    pub springs: bool,
    pub reference: bool,
    pub skin: Real,
    pub reach: Real,
    pub y_base: Vec<i64>,
    pub params_entries: usize,
    pub params_stride: u64,
}

impl DeviceState {
    pub fn create(gpu: &GpuDevice, layouts: &Layouts, arrays: &HostArrays, setup: Setup) -> Result<Self, EngineError> {
        // a buffer past the adapter's limits would fail inside wgpu: refuse the system instead, naming it
        let limit = gpu.limits.max_storage_buffer_binding_size.min(gpu.limits.max_buffer_size);
        let contents: Vec<Vec<u8>> = STORAGE.iter().map(|b| arrays.contents(b.name)).collect();
        for (b, c) in STORAGE.iter().zip(&contents) {
            let bytes = c.len() as u64;
            if bytes > limit {
                return Err(EngineError::DeviceMemory(format!(
                    "its buffer `{}` needs {} MiB, above the adapter's largest storage binding of {} MiB ({} rods, {} slots per row)",
                    b.name,
                    bytes >> 20,
                    limit >> 20,
                    arrays.n,
                    arrays.row_capacity
                )));
            }
        }
        let storage: Vec<wgpu::Buffer> =
            STORAGE.iter().zip(&contents).map(|(b, c)| gpu.storage(b.name, c, wgpu::BufferUsages::empty())).collect();
        let indirect = gpu.storage("indirect", &[0u32, 1, 1, 0, 1, 1], wgpu::BufferUsages::INDIRECT);
        let params = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: setup.params_stride * setup.params_entries as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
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
        let bind_group =
            gpu.device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some("rodpack"), layout: &layouts.group0, entries: &entries });
        let indirect_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("indirect"),
            layout: &layouts.group1,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: indirect.as_entire_binding() }],
        });
        Ok(DeviceState {
            n: arrays.n,
            row_capacity: arrays.row_capacity,
            springs: setup.springs,
            reference: setup.reference,
            storage,
            indirect,
            params,
            params_entries: setup.params_entries,
            bind_group,
            indirect_group,
            skin: setup.skin,
            reach: setup.reach,
            grid: arrays.grid,
            y_base: setup.y_base,
            builds_seen: 0,
        })
    }

    /// The storage buffer `name` of `layout::STORAGE`.
    pub fn buffer(&self, name: &str) -> &wgpu::Buffer {
        let k = STORAGE.iter().position(|b| b.name == name).unwrap_or_else(|| panic!("no storage buffer {name}"));
        &self.storage[k]
    }
}
