//! The buffers of a batch of systems (one region per system in each, in the binding order of
//! `layout::STORAGE`, each named by its [`Buffer`] variant), their sizes, the bind groups the kernels see them through, and the host's writes
//! and reads of one system's region. They are made once per batch and kept: only a row overflow (more
//! slots per row), a wider cell grid, a longer FIRE trace or a larger import make new ones.

use super::device::GpuDevice;
use super::kernels::Layouts;
use super::layout::{obs, scalar, status, Buffer, Params, ROD_STRIDE, ROWSUM_STRIDE, SLOT_STRIDE, STAGED_STRIDE, STORAGE};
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
    /// No room for a cell list yet: the grid makes it (`DeviceGrid::fit`).
    pub fn new(systems: usize, n: usize, row_capacity: usize) -> Self {
        Sizes { systems, n, row_capacity, atomics: 0, cells: 0, subs: 0, trace: 2, staged: 1 }
    }

    pub fn slots(&self) -> usize {
        self.systems * self.n * self.row_capacity
    }

    /// Entries of buffer `b` (of its element type) for all systems.
    pub fn entries(&self, b: Buffer) -> usize {
        let (k, n) = (self.systems, self.systems * self.n);
        match b {
            Buffer::Props => 5 * n,
            Buffer::Rod => ROD_STRIDE * n,
            Buffer::ForceTorque => 6 * n,
            Buffer::YImages | Buffer::Count | Buffer::NewCount | Buffer::ReferenceY => n,
            Buffer::RowSums => ROWSUM_STRIDE * n,
            Buffer::Scalars => scalar::LEN * k,
            Buffer::Status => status::LEN * k,
            Buffer::Trace => 2 * self.trace * k,
            Buffer::CellAtomics => self.atomics * k,
            Buffer::Cells => self.cells * k,
            Buffer::Subs => self.subs * k,
            Buffer::Observed => obs::LEN * n,
            Buffer::Staging => STAGED_STRIDE * self.staged,
            Buffer::Neighbours
            | Buffer::NewNeighbours
            | Buffer::References
            | Buffer::NewReferences
            | Buffer::Springs
            | Buffer::NewSprings
            | Buffer::Slots => row_entries(b).expect("a buffer of rows has entries per slot") * self.slots(),
        }
    }

    /// Bytes of buffer `b`.
    pub fn bytes(&self, b: Buffer) -> u64 {
        (self.entries(b) * b.element_bytes()) as u64
    }

    /// Bytes of every buffer (for choosing a batch size from the device's memory).
    pub fn total_bytes(&self) -> u64 {
        STORAGE.iter().map(|&b| self.bytes(b)).sum()
    }

    /// The buffers whose size changed from `old`.
    fn changed(&self, old: &Sizes) -> Vec<Buffer> {
        STORAGE.iter().copied().filter(|&b| self.bytes(b) != old.bytes(b)).collect()
    }
}

/// Entries per slot of a buffer laid out in rows of slots (`None` for the others): what a row capacity
/// change moves.
pub(super) fn row_entries(b: Buffer) -> Option<usize> {
    match b {
        Buffer::Neighbours | Buffer::NewNeighbours | Buffer::References | Buffer::NewReferences => Some(1),
        Buffer::Springs | Buffer::NewSprings => Some(3),
        Buffer::Slots => Some(SLOT_STRIDE),
        _ => None,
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
        let storage: Vec<wgpu::Buffer> = STORAGE.iter().map(|&b| gpu.zeroed(b.name(), sizes.bytes(b))).collect();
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
    /// (old buffer, new buffer, which), the others kept; the bind groups follow.
    pub fn resize(
        &mut self,
        gpu: &GpuDevice,
        layouts: &Layouts,
        sizes: Sizes,
        mut carry: impl FnMut(&wgpu::Buffer, &wgpu::Buffer, Buffer),
    ) -> Result<(), EngineError> {
        check_limits(gpu, &sizes)?;
        for b in sizes.changed(&self.sizes) {
            let new = gpu.zeroed(b.name(), sizes.bytes(b));
            carry(&self.storage[b as usize], &new, b);
            self.storage[b as usize] = new;
        }
        self.sizes = sizes;
        let block = (std::mem::size_of::<Params>() * sizes.systems) as u64;
        (self.bind_group, self.indirect_group) = bind_groups(gpu, layouts, &self.storage, &self.params, block, &self.indirect);
        Ok(())
    }

    /// The device's buffer `b`.
    pub fn buffer(&self, b: Buffer) -> &wgpu::Buffer {
        &self.storage[b as usize]
    }

    /// Entries of `b` per system (its regions are this long, one after the other).
    pub fn per_system(&self, b: Buffer) -> usize {
        self.sizes.entries(b) / self.sizes.systems
    }

    /// Write `data` into system `k`'s region of `b`, from entry `at` of the region.
    pub fn write<T: bytemuck::Pod>(&self, gpu: &GpuDevice, b: Buffer, k: usize, at: usize, data: &[T]) {
        if data.is_empty() {
            return;
        }
        let offset = ((self.per_system(b) * k + at) * std::mem::size_of::<T>()) as u64;
        gpu.queue.write_buffer(self.buffer(b), offset, bytemuck::cast_slice(data));
    }

    /// Read `len` entries of system `k`'s region of `b` from entry `at` (waits for the device).
    pub fn read<T: bytemuck::Pod>(&self, gpu: &GpuDevice, b: Buffer, k: usize, at: usize, len: usize) -> Vec<T> {
        let size = std::mem::size_of::<T>();
        gpu.read_range(self.buffer(b), ((self.per_system(b) * k + at) * size) as u64, len * size)
    }

    /// Zero system `k`'s region of `b` (on the queue, before the next submit's work).
    pub fn clear(&self, gpu: &GpuDevice, b: Buffer, k: usize) {
        let per = (self.per_system(b) * b.element_bytes()) as u64;
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        encoder.clear_buffer(self.buffer(b), per * k as u64, Some(per));
        gpu.queue.submit([encoder.finish()]);
    }
}

/// The most systems of these sizes one batch can hold within the adapter's largest storage binding, with
/// room for the rows to double (a denser contact network under shear grows them). wgpu reports no memory
/// size, so the binding limit is the bound it knows; the device's memory may be the tighter one.
pub(super) fn systems_that_fit(gpu: &GpuDevice, sizes: &Sizes) -> usize {
    let limit = gpu.limits.max_storage_buffer_binding_size.min(gpu.limits.max_buffer_size);
    let one = Sizes { systems: 1, row_capacity: 2 * sizes.row_capacity, ..*sizes };
    let two = Sizes { systems: 2, ..one };
    STORAGE
        .iter()
        .map(|&b| two.bytes(b) - one.bytes(b))
        .filter(|&per_system| per_system > 0)
        .map(|per_system| (limit / per_system) as usize)
        .min()
        .unwrap_or(usize::MAX)
        .max(1)
}

/// A buffer past the adapter's limits would fail inside wgpu: refuse the system instead, naming it.
fn check_limits(gpu: &GpuDevice, sizes: &Sizes) -> Result<(), EngineError> {
    let limit = gpu.limits.max_storage_buffer_binding_size.min(gpu.limits.max_buffer_size);
    for &b in STORAGE {
        let bytes = sizes.bytes(b);
        if bytes > limit {
            return Err(EngineError::DeviceMemory(format!(
                "its buffer `{}` needs {} MiB, above the adapter's largest storage binding of {} MiB ({} system(s) of {} rods, {} slots per row)",
                b.name(),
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
    for (&b, buffer) in STORAGE.iter().zip(storage) {
        entries.push(wgpu::BindGroupEntry { binding: b.binding(), resource: buffer.as_entire_binding() });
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The buffers laid out in rows are those whose size follows the row capacity, by their entries per
    /// slot; the others do not change with it (a resize carries exactly the rows' buffers row by row).
    #[test]
    fn the_buffers_of_rows_are_those_that_grow_with_the_row_capacity() {
        let sizes = |row_capacity| Sizes { systems: 3, n: 10, row_capacity, atomics: 7, cells: 11, subs: 13, trace: 2, staged: 5 };
        let (narrow, wide) = (sizes(4), sizes(9));
        for &b in STORAGE {
            match row_entries(b) {
                Some(per_slot) => {
                    assert_eq!(narrow.entries(b), per_slot * narrow.slots(), "{b:?}");
                    assert_eq!(wide.entries(b), per_slot * wide.slots(), "{b:?}");
                }
                None => assert_eq!(narrow.entries(b), wide.entries(b), "{b:?}"),
            }
        }
    }
}
