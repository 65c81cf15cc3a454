//! The host side of the device's neighbour list (the kernels are `shaders/neighbour.wgsl`): the full rows
//! an upload starts from, the rows' capacity and its growth after an overflow, the sub-segment grid of the
//! device's build, and the dispatches of a rebuild.

use super::buffers::DeviceState;
use super::kernels::{single, Pipelines};
use super::layout::{status, SCAN_BLOCK};
use super::GpuBackend;
use crate::error::EngineError;
use crate::neighbour::{Buckets, NeighbourList, SubSegmentGrid};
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

    /// Entries of `cells`: starts, the scan's block sums, members, and each piece's bucket.
    pub fn cells_len(&self, n: usize) -> usize {
        self.buckets + 1 + self.scan_blocks() + self.sub_total + n * self.sub_max
    }

    /// Entries of `subs`: the centres of every piece, and of the members.
    pub fn subs_len(&self, n: usize) -> usize {
        3 * (n * self.sub_max + self.sub_total)
    }
}

/// Every partner of each rod, both directions, ascending: the device's rows, from the CPU's half list.
pub(super) fn full_rows(list: &NeighbourList, n: usize) -> Vec<Vec<u32>> {
    let mut full: Vec<Vec<u32>> = vec![Vec::new(); n];
    for i in 0..n {
        for &j in list.row(i) {
            full[i].push(j);
            full[j as usize].push(i as u32);
        }
    }
    full
}

/// Slots per row for rows of up to `widest` partners: `widest` times `slack.0`, plus `slack.1`.
pub(super) fn with_slack(widest: usize, (factor, extra): (f64, usize)) -> usize {
    ((widest as f64 * factor).ceil() as usize).max(widest) + extra
}

/// Schedule a rebuild, then the build itself, dispatched indirectly: no work unless the schedule asked.
pub(super) fn encode_rebuild(pass: &mut wgpu::ComputePass<'_>, p: &Pipelines, d: &DeviceState) {
    pass.set_bind_group(1, &d.indirect_group, &[]);
    single(pass, &p.schedule_rebuild);
    let stages = [(&p.bin_count, 0), (&p.bin_scan_blocks, 12), (&p.bin_scan_apply, 12), (&p.bin_fill, 0), (&p.build, 0), (&p.commit, 0)];
    for (pipeline, offset) in stages {
        pass.set_pipeline(pipeline);
        pass.dispatch_workgroups_indirect(&d.indirect, offset);
    }
}

impl GpuBackend {
    /// Whether some row outgrew its capacity in the call that left `words`; if so, the next upload
    /// makes room.
    pub(super) fn overflowed(&mut self, words: &[u32]) -> bool {
        let widest = words[status::MAX_ROW] as usize;
        if widest > self.uploaded().row_capacity {
            self.min_row_capacity = with_slack(widest, self.options.row_slack);
            self.counters.table_grows += 1;
            true
        } else {
            false
        }
    }

    /// Add the device's builds since the last count to the counters.
    pub(super) fn count_builds(&mut self, words: &[u32]) {
        let d = self.device.as_mut().expect("a system uploaded to the device");
        self.counters.neighbour_builds += (words[status::BUILDS] - d.builds_seen) as u64;
        d.builds_seen = words[status::BUILDS];
    }

    /// The rows the device lists now (every partner of each rod, ascending), or `None` when the device
    /// holds no current state (tests compare them with the CPU's list).
    pub fn device_neighbour_rows(&self) -> Option<Vec<Vec<u32>>> {
        if !self.device_valid {
            return None;
        }
        let d = self.uploaded();
        let count: Vec<u32> = self.gpu.read(d.buffer("count"), d.n);
        let nbr: Vec<u32> = self.gpu.read(d.buffer("nbr"), d.n * d.row_capacity);
        let row = |i: usize| &nbr[i * d.row_capacity..i * d.row_capacity + (count[i] as usize).min(d.row_capacity)];
        Some((0..d.n).map(|i| row(i).to_vec()).collect())
    }
}

impl GpuBackend {
    /// Rebuild the device's list now from the device's positions (tests and benchmarks), and wait for it.
    pub fn rebuild_neighbour_list(&mut self) -> Result<(), EngineError> {
        self.sync_host();
        loop {
            if !self.device_valid {
                let skin = self.mirror.get_mut().mirror_settings().skin;
                self.upload(skin, false, 0)?;
            }
            let settings = self.mirror.get_mut().mirror_settings();
            let d = self.uploaded();
            let variant = super::kernels::Variant { law: settings.kind, shear: false, springs: d.springs, reference: d.reference };
            self.pipelines(variant);
            let params = super::layout::Params { rebuild_always: 1, ..self.base_params(&settings.law) };
            self.write_params(&[params]);
            let (p, d) = (&self.pipelines[&variant], self.uploaded());
            let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                pass.set_bind_group(0, &d.bind_group, &[0]);
                encode_rebuild(&mut pass, p, d);
            }
            self.gpu.queue.submit([encoder.finish()]);
            let words = self.read_status();
            if self.overflowed(&words) {
                self.device_valid = false;
                continue;
            }
            self.count_builds(&words);
            return Ok(());
        }
    }
}
