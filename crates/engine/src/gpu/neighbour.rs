//! The host side of the device's neighbour list (the kernels are `shaders/neighbour.wgsl`): the full rows
//! an upload starts from, the rows' capacity and its growth after an overflow, the cell grid of the
//! device's build, and the dispatches of a rebuild.

use super::buffers::DeviceState;
use super::kernels::{single, Pipelines};
use super::layout::status;
use super::GpuBackend;
use crate::neighbour::NeighbourList;
use crate::vec3::{Real, Vec3};

/// Centre cells at least as wide as the largest centre distance of a listed pair (`reach`), so that a
/// rod's partners are in the 27 cells around it.
#[derive(Clone, Copy, Debug)]
pub(super) struct CellGrid {
    /// Cells along x, y, z.
    pub cells: [u32; 3],
    /// Their widths.
    pub width: [f64; 3],
}

impl CellGrid {
    pub fn covering(lengths: Vec3, reach: Real) -> Self {
        let l = [lengths.x, lengths.y, lengths.z];
        let cells = l.map(|e| ((e / reach).floor() as u32).max(1));
        CellGrid { cells, width: [l[0] / cells[0] as f64, l[1] / cells[1] as f64, l[2] / cells[2] as f64] }
    }

    pub fn total(&self) -> usize {
        self.cells.iter().map(|&k| k as usize).product()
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
    for (pipeline, offset) in [(&p.bin_count, 0), (&p.bin_scan, 12), (&p.bin_fill, 0), (&p.build, 0), (&p.commit, 0)] {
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
