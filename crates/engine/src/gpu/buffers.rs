//! The buffers of a batch of systems (one region per system in each, in the binding order of
//! `layout::STORAGE`), their sizes, the bind groups the kernels see them through, and the host's writes
//! and reads of one system's region. They are made once per batch and kept: only a row overflow (more
//! slots per row), a wider cell grid, a longer FIRE trace or a larger import make new ones.

use super::device::GpuDevice;
use super::kernels::Layouts;
use super::layout::{scalar, status, Params, ROD_STRIDE, ROWSUM_STRIDE, SLOT_STRIDE, STAGED_STRIDE, STORAGE};
use super::neighbour::DeviceGrid;
use crate::error::EngineError;

/// How large each system's regions are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Sizes {
    /// Systems, and rods in each.
    pub systems: usize,
    pub n: usize,
    /// Slots per row.
    pub row_capacity: usize,
    /// The cell list's regions (for the grid of the smallest skin the systems use).
    pub atomics: usize,
    pub cells: usize,
    pub subs: usize,
    /// FIRE trace entries per system, and staged contacts of an import.
    pub trace: usize,
    pub staged: usize,
}

impl Sizes {
    pub fn new(systems: usize, n: usize, row_capacity: usize, grid: &DeviceGrid) -> Self {
        let mut s = Sizes { systems, n, row_capacity, atomics: 0, cells: 0, subs: 0, trace: 2, staged: 1 };
        s.fit_grid(grid);
        s
    }

    /// Room for this grid's cell list (kept if there is already enough).
    pub fn fit_grid(&mut self, grid: &DeviceGrid) {
        self.atomics = self.atomics.max(2 * grid.buckets);
        self.cells = self.cells.max(grid.cells_len(self.n));
        self.subs = self.subs.max(grid.subs_len(self.n));
    }

    pub fn slots(&self) -> usize {
        self.systems * self.n * self.row_capacity
    }

    /// Entries of the storage buffer `name` (of its element type) for all systems.
    pub fn entries(&self, name: &str) -> usize {
        let (k, n) = (self.systems, self.systems * self.n);
        match name {
            "props" => 5 * n,
            "rod" => ROD_STRIDE * n,
            "ft" => 6 * n,
            "y_images" | "count" | "new_count" | "ref_y" => n,
            "nbr" | "new_nbr" | "refs" | "new_refs" => self.slots(),
            "springs" | "new_springs" => 3 * self.slots(),
            "rowsum" => ROWSUM_STRIDE * n,
            "slots" => SLOT_STRIDE * self.slots(),
            "scalars" => scalar::LEN * k,
            "status" => status::LEN * k,
            "trace" => 2 * self.trace * k,
            "cell_atomics" => self.atomics * k,
            "cells" => self.cells * k,
            "subs" => self.subs * k,
            "obs" => super::layout::obs::LEN * n,
            "staging" => STAGED_STRIDE * self.staged,
            other => unreachable!("no storage buffer {other}"),
        }
    }

    /// Bytes of the storage buffer `name`.
    pub fn bytes(&self, name: &str) -> u64 {
        let element = STORAGE.iter().find(|b| b.name == name).map_or(8, |b| if b.element == "f64" { 8 } else { 4 });
        (self.entries(name) * element) as u64
    }

    /// Bytes of every buffer (for choosing a batch size from the device's memory).
    pub fn total_bytes(&self) -> u64 {
        STORAGE.iter().map(|b| self.bytes(b.name)).sum()
    }

    /// The buffers of `STORAGE` whose size changed from `old`.
    fn changed(&self, old: &Sizes) -> Vec<&'static str> {
        STORAGE.iter().filter(|b| self.bytes(b.name) != old.bytes(b.name)).map(|b| b.name).collect()
    }
}

/// The buffers of a batch, and the bind groups over them.
pub(super) struct DeviceBuffers {
    pub sizes: Sizes,
    /// The storage buffers of bind group 0, in the order of `layout::STORAGE`.
    storage: Vec<wgpu::Buffer>,
    /// The neighbour build's indirect dispatch arguments (bind group 1): x of [per rod | per scan block],
    /// y the systems.
    pub indirect: wgpu::Buffer,
    /// The systems' uniform blocks, one set per step of a submit.
    pub params: wgpu::Buffer,
    /// Bytes between the sets of consecutive steps, and the sets.
    pub params_stride: u64,
    pub params_entries: usize,
    pub bind_group: wgpu::BindGroup,
    pub indirect_group: wgpu::BindGroup,
}

impl DeviceBuffers {
    /// Zeroed buffers of these sizes (refused when one is past the adapter's limits).
    pub fn create(gpu: &GpuDevice, layouts: &Layouts, sizes: Sizes, params_entries: usize) -> Result<Self, EngineError> {
        check_limits(gpu, &sizes)?;
        let storage: Vec<wgpu::Buffer> = STORAGE.iter().map(|b| gpu.zeroed(b.name, sizes.bytes(b.name))).collect();
        let indirect = gpu.storage("indirect", &[0u32, sizes.systems as u32, 1, 0, sizes.systems as u32, 1], wgpu::BufferUsages::INDIRECT);
        let block = (std::mem::size_of::<Params>() * sizes.systems) as u64;
        let params_stride = block.next_multiple_of(gpu.limits.min_storage_buffer_offset_alignment as u64);
        let params = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: params_stride * params_entries as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let (bind_group, indirect_group) = bind_groups(gpu, layouts, &storage, &params, block, &indirect);
        Ok(DeviceBuffers { sizes, storage, indirect, params, params_stride, params_entries, bind_group, indirect_group })
    }

    /// New sizes: the buffers whose size changed are made anew and their contents carried over by `carry`
    /// (old buffer, new buffer, name), the others kept; the bind groups follow.
    pub fn resize(
        &mut self,
        gpu: &GpuDevice,
        layouts: &Layouts,
        sizes: Sizes,
        mut carry: impl FnMut(&wgpu::Buffer, &wgpu::Buffer, &str),
    ) -> Result<(), EngineError> {
        check_limits(gpu, &sizes)?;
        for name in sizes.changed(&self.sizes) {
            let k = index(name);
            let new = gpu.zeroed(name, sizes.bytes(name));
            carry(&self.storage[k], &new, name);
            self.storage[k] = new;
        }
        self.sizes = sizes;
        let block = (std::mem::size_of::<Params>() * sizes.systems) as u64;
        (self.bind_group, self.indirect_group) = bind_groups(gpu, layouts, &self.storage, &self.params, block, &self.indirect);
        Ok(())
    }

    /// The storage buffer `name` of `layout::STORAGE`.
    pub fn buffer(&self, name: &str) -> &wgpu::Buffer {
        &self.storage[index(name)]
    }

    /// Entries of `name` per system (its regions are this long, one after the other).
    pub fn per_system(&self, name: &str) -> usize {
        self.sizes.entries(name) / self.sizes.systems
    }

    /// Write `data` into system `k`'s region of `name`, from entry `at` of the region.
    pub fn write<T: bytemuck::Pod>(&self, gpu: &GpuDevice, name: &str, k: usize, at: usize, data: &[T]) {
        if data.is_empty() {
            return;
        }
        let offset = ((self.per_system(name) * k + at) * std::mem::size_of::<T>()) as u64;
        gpu.queue.write_buffer(self.buffer(name), offset, bytemuck::cast_slice(data));
    }

    /// Read `len` entries of system `k`'s region of `name` from entry `at` (waits for the device).
    pub fn read<T: bytemuck::Pod>(&self, gpu: &GpuDevice, name: &str, k: usize, at: usize, len: usize) -> Vec<T> {
        let size = std::mem::size_of::<T>();
        gpu.read_range(self.buffer(name), ((self.per_system(name) * k + at) * size) as u64, len * size)
    }

    /// Zero system `k`'s region of `name` (on the queue, before the next submit's work).
    pub fn clear(&self, gpu: &GpuDevice, name: &str, k: usize) {
        let element = self.sizes.bytes(name) / self.sizes.entries(name).max(1) as u64;
        let per = self.per_system(name) as u64 * element;
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        encoder.clear_buffer(self.buffer(name), per * k as u64, Some(per));
        gpu.queue.submit([encoder.finish()]);
    }
}

fn index(name: &str) -> usize {
    STORAGE.iter().position(|b| b.name == name).unwrap_or_else(|| panic!("no storage buffer {name}"))
}

/// A buffer past the adapter's limits would fail inside wgpu: refuse the system instead, naming it.
fn check_limits(gpu: &GpuDevice, sizes: &Sizes) -> Result<(), EngineError> {
    let limit = gpu.limits.max_storage_buffer_binding_size.min(gpu.limits.max_buffer_size);
    for b in &STORAGE {
        let bytes = sizes.bytes(b.name);
        if bytes > limit {
            return Err(EngineError::DeviceMemory(format!(
                "its buffer `{}` needs {} MiB, above the adapter's largest storage binding of {} MiB ({} system(s) of {} rods, {} slots per row)",
                b.name,
                bytes >> 20,
                limit >> 20,
                sizes.systems,
                sizes.n,
                sizes.row_capacity
            )));
        }
    }
    Ok(())
}

fn bind_groups(
    gpu: &GpuDevice,
    layouts: &Layouts,
    storage: &[wgpu::Buffer],
    params: &wgpu::Buffer,
    block: u64,
    indirect: &wgpu::Buffer,
) -> (wgpu::BindGroup, wgpu::BindGroup) {
    let mut entries = vec![wgpu::BindGroupEntry {
        binding: 0,
        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding { buffer: params, offset: 0, size: std::num::NonZeroU64::new(block) }),
    }];
    for (k, b) in storage.iter().enumerate() {
        entries.push(wgpu::BindGroupEntry { binding: k as u32 + 1, resource: b.as_entire_binding() });
    }
    let group0 =
        gpu.device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some("rodpack"), layout: &layouts.group0, entries: &entries });
    let group1 = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("indirect"),
        layout: &layouts.group1,
        entries: &[wgpu::BindGroupEntry { binding: 0, resource: indirect.as_entire_binding() }],
    });
    (group0, group1)
}
