//! The host side of the device's neighbour list (the kernels are `shaders/neighbour.wgsl`): the
//! sub-segment grid of the device's build, the build's dispatches, the rows' capacity and its growth after
//! an overflow, and a build on its own (tests, benchmarks).

use super::buffers::{row_entries, Sizes};
use super::layout::{status, Buffer, SCAN_BLOCK};
use super::{Encoder, Systems};
use crate::error::EngineError;
use crate::neighbour::{Buckets, SubSegmentGrid};
use crate::particle::Shape;
use crate::vec3::{Real, Vec3};

/// The device's build: the CPU's sub-segment grid ([`SubSegmentGrid`]), its buckets, and the sizes of the
/// cell list's buffers.
#[derive(Clone, Copy, Debug)]
pub(super) struct DeviceGrid {
    pub sub: SubSegmentGrid,
    /// Buckets, and the bits of their hash (0: one bucket per cell).
    pub buckets: usize,
    pub hash_bits: u32,
    /// Most pieces of one rod, and pieces in all.
    pub sub_max: usize,
    pub sub_total: usize,
}

impl DeviceGrid {
    pub fn new(lengths: Vec3, shapes: &[Shape], skin: Real) -> Result<Self, EngineError> {
        let sub = SubSegmentGrid::new(lengths, shapes.iter().map(|s| (0.5 * s.length, s.diameter)), skin);
        let pieces = shapes.iter().map(|s| sub.pieces(0.5 * s.length));
        let (sub_max, sub_total) = pieces.fold((1, 0), |(m, t), k| (m.max(k), t + k));
        let cells = sub.total_cells();
        if cells > u32::MAX as usize {
            return Err(EngineError::InvalidInput(format!(
                "the device's neighbour grid would have {cells} cells, more than a u32 indexes: the box is too dilute for the GPU backend"
            )));
        }
        let buckets = Buckets::new(cells, sub_total);
        Ok(DeviceGrid { sub, buckets: buckets.len(), hash_bits: buckets.hashed.unwrap_or(0), sub_max, sub_total })
    }

    /// Workgroups of the cell scan.
    pub fn scan_blocks(&self) -> usize {
        self.buckets.div_ceil(SCAN_BLOCK as usize)
    }

    /// Entries of a system's region of `cells`: starts, the scan's block sums, members, each piece's bucket.
    pub fn cells_len(&self, n: usize) -> usize {
        self.buckets + 1 + self.scan_blocks() + self.sub_total + n * self.sub_max
    }

    /// Entries of a system's region of `subs`: the centres of every piece, and of the members.
    pub fn subs_len(&self, n: usize) -> usize {
        3 * (n * self.sub_max + self.sub_total)
    }

    /// Room in `sizes` for this grid's cell list (kept if there is already enough).
    pub fn fit(&self, sizes: &mut Sizes) {
        sizes.atomics = sizes.atomics.max(2 * self.buckets);
        sizes.cells = sizes.cells.max(self.cells_len(sizes.n));
        sizes.subs = sizes.subs.max(self.subs_len(sizes.n));
    }
}

/// Slots per row for rows of up to `widest` partners: `widest` times `slack.0`, plus `slack.1`.
pub(super) fn with_slack(widest: usize, (factor, extra): (f64, usize)) -> usize {
    ((widest as f64 * factor).ceil() as usize).max(widest).max(1) + extra
}

impl Encoder<'_> {
    /// Schedule a rebuild, then the build itself, dispatched indirectly: no work unless a system asked.
    /// The kernel before it cleared the indirect arguments.
    pub fn rebuild(&self, pass: &mut wgpu::ComputePass<'_>) {
        self.per_system(pass, &self.p.schedule_rebuild);
        let p = self.p;
        let stages =
            [(&p.bin_count, 0), (&p.bin_scan_blocks, 12), (&p.bin_scan_apply, 12), (&p.bin_fill, 0), (&p.build, 0), (&p.commit, 0)];
        for (pipeline, offset) in stages {
            pass.set_pipeline(pipeline);
            pass.dispatch_workgroups_indirect(&self.b.indirect, offset);
        }
    }

    /// A rebuild on its own (after no kernel of a step): clear the indirect arguments first.
    pub fn rebuild_alone(&self, pass: &mut wgpu::ComputePass<'_>) {
        pass.set_pipeline(&self.p.clear_indirect);
        pass.dispatch_workgroups(1, 1, 1);
        self.rebuild(pass);
    }
}

impl Systems {
    /// After a call: make room when some system's rows outgrew the capacity (`true` then). `in_run`: the
    /// overflow happened in a run (counted as a table grow), not while sizing an import.
    pub(super) fn grow_rows_if_needed(&mut self, words: &[[u32; status::LEN]], in_run: bool) -> Result<bool, EngineError> {
        let widest = words.iter().filter(|w| w[status::OVERFLOW_STEP] != 0).map(|w| w[status::MAX_ROW] as usize).max();
        let Some(widest) = widest else { return Ok(false) };
        let capacity = with_slack(widest, self.options.row_slack).max(self.buffers.sizes.row_capacity + 1);
        self.resize(Sizes { row_capacity: capacity, ..self.buffers.sizes })?;
        if in_run {
            self.table_grows += 1;
        }
        Ok(true)
    }

    /// New buffer sizes, every system's rows carried into the new capacity (the rest of a buffer whose
    /// size changed starts at zero, and is rebuilt before it is read).
    pub(super) fn resize(&mut self, sizes: Sizes) -> Result<(), EngineError> {
        let old = self.buffers.sizes;
        let gpu = &self.gpu;
        self.buffers.resize(gpu, &self.layouts, sizes, |from, to, b| {
            let Some(per_slot) = row_entries(b) else { return };
            if old.row_capacity == sizes.row_capacity {
                return;
            }
            // row by row: old rows of `old.row_capacity` slots into rows of `sizes.row_capacity`
            let width = (per_slot * old.row_capacity * b.element_bytes()) as u64;
            let mut encoder = gpu.device.create_command_encoder(&Default::default());
            for row in 0..(old.systems * old.n) as u64 {
                let to_at = row * (per_slot * sizes.row_capacity * b.element_bytes()) as u64;
                encoder.copy_buffer_to_buffer(from, row * width, to, to_at, width);
            }
            gpu.queue.submit([encoder.finish()]);
        })?;
        for h in &mut self.hosts {
            h.touched();
        }
        Ok(())
    }

    /// Make the cell list's regions large enough for `grid`.
    pub(super) fn fit_grid(&mut self, grid: &DeviceGrid) -> Result<(), EngineError> {
        let mut sizes = self.buffers.sizes;
        grid.fit(&mut sizes);
        if sizes != self.buffers.sizes {
            self.resize(sizes)?;
        }
        Ok(())
    }

    /// Rebuild system `k`'s list now, at its skin, and wait (growing the rows as needed).
    pub(super) fn forced_rebuild(&mut self, k: usize) -> Result<(), EngineError> {
        loop {
            let skin = self.hosts[k].numerics.skin;
            let grid = self.grid(skin)?;
            self.fit_grid(&grid)?;
            let params = super::Params { rebuild_always: 1, ..self.base_params(k, skin, &grid) };
            self.write_params(&self.blocks_for(&[(k, params)]));
            self.reset_status(k);
            self.submit(|pass, e| {
                e.bind(pass, 0);
                e.rebuild_alone(pass);
            });
            let words = self.read_status();
            if self.grow_rows_if_needed(&words, false)? {
                continue;
            }
            self.count_builds(&words);
            return Ok(());
        }
    }

    /// The rows of system `k` (every partner of each rod, ascending, local indices).
    pub(super) fn neighbour_rows(&self, k: usize) -> Vec<Vec<u32>> {
        let (n, cap, b) = (self.n(), self.buffers.sizes.row_capacity, &self.buffers);
        let count: Vec<u32> = b.read(&self.gpu, Buffer::Count, k, 0, n);
        let nbr: Vec<u32> = b.read(&self.gpu, Buffer::Neighbours, k, 0, n * cap);
        let first = (k * n) as u32;
        (0..n).map(|i| nbr[i * cap..i * cap + (count[i] as usize).min(cap)].iter().map(|&j| j - first).collect()).collect()
    }
}
