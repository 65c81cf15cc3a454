//! Verlet neighbour list of rod pairs, built in O(N) by binning sub-segments of each rod.
//!
//! A pair `(i, j)` is listed when the distance of the backbones is below `d_ij + skin`. Long rods
//! would make cells sized by whole rods hold most of the box, so each rod is cut into sub-segments no
//! longer than about `d_max + skin`; their centres are binned in cells of edge
//! `rc = d_max + skin + 2 h_sub` (any two backbones closer than `d_ij + skin` have two sub-segment centres
//! closer than `rc`). A rod's candidates are the sub-segments in the union of the 27 neighbour cells of its
//! own sub-segments (the cells across a y face are found through the Lees-Edwards offset), each read once
//! and kept within `d_max + skin + h_sub` of its backbone; the partners they belong to are then checked on
//! the exact backbone distance.
//!
//! The list is a fixed-capacity table: row `i` holds the partners `j > i` in ascending order in slots
//! `rank[i] * capacity ..`, where the rows are laid out in the Morton order of the rods' cells (refreshed
//! at every build), so that rows of rods near in space are near in memory and a rod's partners' rows are
//! near its own. The layout is memory only: every sum still runs in particle order. The contact history
//! lives in the same slots (see `crate::history`). A row that would not fit grows the capacity for every
//! row and the build is redone: nothing is truncated.
//! A reverse index lists, for every particle, the slots where it is the partner, in ascending order of
//! the row's particle, so that gathering forces is a fixed-order sum.

use crate::boundary::LeesEdwardsBox;
use crate::geometry::closest_points_segment_segment;
use crate::vec3::{Real, Vec3};
use rayon::prelude::*;

/// The neighbour-list skin every backend and protocol uses unless told otherwise: the extra backbone
/// distance, in diameters of the small rods, listed beyond contact (the results do not depend on it).
pub const DEFAULT_SKIN: Real = 0.3;

/// One particle's shape and pose, as the list needs it.
#[derive(Clone, Copy, Debug)]
pub struct Segment {
    pub centre: Vec3,
    pub axis: Vec3,
    pub half_length: Real,
    pub diameter: Real,
}

#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    /// Slots per row.
    pub capacity: usize,
    /// Number of partners in each row.
    pub count: Vec<u32>,
    /// `partner[rank[i] * capacity + k]`: the k-th partner of i (ascending, all `> i`); `u32::MAX` in unused
    /// slots.
    pub partner: Vec<u32>,
    /// `order[p]`: the particle whose row is the p-th in memory (Morton order of the cells at the build).
    pub order: Vec<u32>,
    /// `rank[i]`: where row i is in memory (`order[rank[i]] = i`).
    pub rank: Vec<u32>,
    /// Reverse index: for particle j, `reverse_slots[reverse_offsets[j]..reverse_offsets[j + 1]]` are the
    /// slots whose partner is j, in ascending order.
    pub reverse_offsets: Vec<u32>,
    pub reverse_slots: Vec<u32>,
    /// Number of times the capacity was grown (overflow detected and handled).
    pub grow_count: u32,
}

/// The cell grid of a build and the sub-segments binned in it: each rod is cut into
/// [`pieces`](SubSegmentGrid::pieces) of length at most `target = d_max + skin`, and their centres are
/// binned in cells at least `cutoff = target + 2 h_sub` wide (`h_sub`: the longest half piece). Fewer than
/// three cells along an axis would make neighbour cells repeat: that axis is one cell. The GPU backend
/// bins the same sub-segments on the device (`gpu/neighbour.rs`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SubSegmentGrid {
    pub cells: [usize; 3],
    pub width: [Real; 3],
    pub cutoff: Real,
    /// The longest piece.
    pub target: Real,
}

impl SubSegmentGrid {
    /// The grid for rods of these `(half length, diameter)` in a box of these edges.
    pub(crate) fn new(lengths: Vec3, rods: impl Iterator<Item = (Real, Real)> + Clone, skin: Real) -> Self {
        let d_max = rods.clone().map(|(_, d)| d).fold(0.0, Real::max);
        // sub-segments of length at most d_max + skin
        let target = d_max + skin;
        let h_sub_max = rods.map(|(h, _)| h / pieces(h, target) as Real).fold(0.0, Real::max);
        let cutoff = d_max + skin + 2.0 * h_sub_max;
        let l = [lengths.x, lengths.y, lengths.z];
        let mut cells = [1usize; 3];
        let mut width = l;
        for a in 0..3 {
            let c = (l[a] / cutoff).floor() as usize;
            // fewer than three cells would make neighbour cells repeat: search the whole direction instead
            if c >= 3 {
                cells[a] = c;
                width[a] = l[a] / cells[a] as Real;
            }
        }
        SubSegmentGrid { cells, width, cutoff, target }
    }

    /// How many pieces a rod of half length `h` is cut into.
    pub(crate) fn pieces(&self, h: Real) -> usize {
        pieces(h, self.target)
    }

    #[cfg(feature = "gpu")]
    pub(crate) fn total_cells(&self) -> usize {
        self.cells.iter().product()
    }
}

fn pieces(h: Real, target: Real) -> usize {
    (2.0 * h / target).ceil().max(1.0) as usize
}

impl NeighbourList {
    pub fn slots(&self) -> usize {
        self.count.len() * self.capacity
    }

    pub fn pair_count(&self) -> usize {
        self.count.iter().map(|&c| c as usize).sum()
    }

    /// The first slot of row i.
    #[inline]
    pub fn row_start(&self, i: usize) -> usize {
        self.rank[i] as usize * self.capacity
    }

    /// The slot of the k-th partner of i.
    #[inline]
    pub fn slot(&self, i: usize, k: usize) -> usize {
        self.row_start(i) + k
    }

    /// The partners of row i.
    pub fn row(&self, i: usize) -> &[u32] {
        let s = self.row_start(i);
        &self.partner[s..s + self.count[i] as usize]
    }

    /// Rebuild from the current configuration. `skin` is the extra backbone distance listed beyond contact.
    pub fn build(&mut self, bx: &LeesEdwardsBox, rods: &[Segment], skin: Real) {
        let (rows, order) = candidate_rows(bx, rods, skin);
        let needed = rows.iter().map(Vec::len).max().unwrap_or(0).max(1);
        if needed > self.capacity {
            if self.capacity > 0 {
                self.grow_count += 1;
                tracing::debug!(old = self.capacity, needed, "neighbour table overflow: growing capacity");
            }
            // headroom so that small rearrangements do not grow the table again
            self.capacity = needed + needed / 4 + 2;
        }
        let cap = self.capacity;
        let n = rods.len();
        self.count.clear();
        self.count.extend(rows.iter().map(|r| r.len() as u32));
        let mut rank = vec![0u32; n];
        for (p, &i) in order.iter().enumerate() {
            rank[i as usize] = p as u32;
        }
        self.order = order;
        self.rank = rank;
        self.partner.clear();
        self.partner.resize(n * cap, u32::MAX);
        for (i, r) in rows.iter().enumerate() {
            let s = self.row_start(i);
            self.partner[s..s + r.len()].copy_from_slice(r);
        }
        // reverse index by counting sort over rows in ascending order
        let mut offsets = vec![0u32; n + 1];
        for r in &rows {
            for &j in r {
                offsets[j as usize + 1] += 1;
            }
        }
        for k in 0..n {
            offsets[k + 1] += offsets[k];
        }
        let mut fill = offsets.clone();
        let mut slots = vec![0u32; offsets[n] as usize];
        for (i, r) in rows.iter().enumerate() {
            let s = self.row_start(i);
            for (k, &j) in r.iter().enumerate() {
                let at = &mut fill[j as usize];
                slots[*at as usize] = (s + k) as u32;
                *at += 1;
            }
        }
        self.reverse_offsets = offsets;
        self.reverse_slots = slots;
    }
}

/// Largest pair centre distance along y that a listed pair can have: the bound the rebuild rule needs
/// for the affine part of the relative motion.
pub fn max_listed_centre_distance(rods: &[Segment], skin: Real) -> Real {
    let (h, d) = rods.iter().fold((0.0 as Real, 0.0 as Real), |(h, d), r| (h.max(r.half_length), d.max(r.diameter)));
    2.0 * h + d + skin
}

fn grid(bx: &LeesEdwardsBox, rods: &[Segment], skin: Real) -> SubSegmentGrid {
    SubSegmentGrid::new(bx.lengths, rods.iter().map(|r| (r.half_length, r.diameter)), skin)
}

/// Sub-segment centres of rod i: `m` pieces of equal length.
fn sub_segments<'a>(r: &'a Segment, g: &SubSegmentGrid) -> impl Iterator<Item = Vec3> + 'a {
    let m = g.pieces(r.half_length);
    (0..m).map(move |k| r.centre + r.axis * (r.half_length * (2.0 * (k as Real + 0.5) / m as Real - 1.0)))
}

fn cell_coord(p: Real, width: Real, cells: usize) -> usize {
    ((p / width).floor().max(0.0) as usize).min(cells - 1)
}

/// For every rod, its partners of higher index within `d_ij + skin`, ascending; and the rods in the Morton
/// order of their centres' cells.
fn candidate_rows(bx: &LeesEdwardsBox, rods: &[Segment], skin: Real) -> (Vec<Vec<u32>>, Vec<u32>) {
    let g = grid(bx, rods, skin);
    let [nx, ny, nz] = g.cells;
    let cell_of = |p: Vec3| {
        let w = bx.wrap(p).position;
        let cx = cell_coord(w.x, g.width[0], nx);
        let cy = cell_coord(w.y, g.width[1], ny);
        let cz = cell_coord(w.z, g.width[2], nz);
        ((cz * ny + cy) * nx + cx, w)
    };
    let mut entries: Vec<(usize, u32, Vec3)> = Vec::new();
    for (i, r) in rods.iter().enumerate() {
        for c in sub_segments(r, &g) {
            let (cell, w) = cell_of(c);
            entries.push((cell, i as u32, w));
        }
    }
    // Cells map to buckets: directly while there are few cells, by hashing when a dilute box has many
    // more cells than sub-segments, so memory and time stay proportional to N. A bucket shared by
    // several cells only adds candidates, which the distance checks below remove.
    let buckets = Buckets::new(nx * ny * nz, entries.len());
    // bin sub-segment centres: counting sort by bucket, stable in particle order
    let mut start = vec![0u32; buckets.len() + 1];
    for e in &entries {
        start[buckets.of(e.0) + 1] += 1;
    }
    for k in 0..buckets.len() {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut binned = vec![(0u32, Vec3::ZERO); entries.len()];
    for e in &entries {
        let b = buckets.of(e.0);
        binned[fill[b] as usize] = (e.1, e.2);
        fill[b] += 1;
    }
    let offset = bx.lees_edwards_offset();

    // Rods are searched in the Morton order of their centres' cells, so that consecutive searches read the
    // same buckets and partners (cache hits: the build stays O(N) in time, not only in work); each rod's
    // row is the same whatever the order.
    let order = morton_order(rods.iter().map(|r| {
        let w = bx.wrap(r.centre).position;
        [cell_coord(w.x, g.width[0], nx), cell_coord(w.y, g.width[1], ny), cell_coord(w.z, g.width[2], nz)]
    }));
    // A sub-segment centre of j can belong to a listed pair only within `reach` of i's backbone: the closest
    // point of j's backbone to i's lies within `h_sub` of one of j's centres, and the pair's distance is below
    // `target`. Every such centre lies within the cut-off of one of i's own centres (the closest point of i's
    // backbone to it lies within `h_sub` of one), so in the cells around them: those cells are gathered
    // first, each bucket once (a bucket is marked with the rod that read it last: no sort, no clearing), so
    // that a long rod reads every candidate once instead of once per piece of its own whose cells hold it
    // (the cells of neighbouring pieces overlap).
    let h_sub = 0.5 * (g.cutoff - g.target);
    let reach = g.target + h_sub;
    let reach2 = reach * reach * (1.0 + 1e-9);
    let span = |n: usize| if n >= 3 { -1isize..=1 } else { 0..=0 };
    let found: Vec<Vec<u32>> = order
        .par_iter()
        .with_min_len(64)
        .map_init(
            || (vec![u32::MAX; buckets.len()], Vec::new()),
            |(read_by, near), &i| {
                let i = i as usize;
                let ri = &rods[i];
                near.clear();
                for c in sub_segments(ri, &g) {
                    let (_, w) = cell_of(c);
                    let cy = cell_coord(w.y, g.width[1], ny) as isize;
                    let cz = cell_coord(w.z, g.width[2], nz) as isize;
                    for dz in span(nz) {
                        let z = (cz + dz).rem_euclid(nz as isize) as usize;
                        for dy in span(ny) {
                            let yy = cy + dy;
                            // rows across a y face hold images displaced by +-Delta along x
                            let k_img = if yy < 0 {
                                -1.0
                            } else if yy >= ny as isize {
                                1.0
                            } else {
                                0.0
                            };
                            let y = yy.rem_euclid(ny as isize) as usize;
                            // at most three cells, distinct since nx >= 3 and the width is at least the cut-off
                            let (lo, hi) = if nx >= 3 {
                                let xq = w.x - k_img * offset;
                                let lo = ((xq - g.cutoff) / g.width[0]).floor() as isize;
                                (lo, ((xq + g.cutoff) / g.width[0]).floor() as isize)
                            } else {
                                (0, 0)
                            };
                            for x in (lo..=hi).map(|x| x.rem_euclid(nx as isize) as usize) {
                                let b = buckets.of((z * ny + y) * nx + x);
                                if read_by[b] != i as u32 {
                                    read_by[b] = i as u32;
                                    near.push(b as u32);
                                }
                            }
                        }
                    }
                }
                let mut cand: Vec<u32> = Vec::new();
                for &b in near.iter() {
                    for &(j, cj) in &binned[start[b as usize] as usize..start[b as usize + 1] as usize] {
                        if (j as usize) <= i {
                            continue;
                        }
                        let mut d = cj - ri.centre;
                        bx.minimum_image_with_offset(&mut d, offset);
                        let along = d.dot(ri.axis).clamp(-ri.half_length, ri.half_length);
                        if (d - ri.axis * along).norm2() < reach2 {
                            cand.push(j);
                        }
                    }
                }
                cand.sort_unstable();
                cand.dedup();
                cand.retain(|&j| {
                    let rj = &rods[j as usize];
                    let d = bx.minimum_image(ri.centre - rj.centre);
                    let cp = closest_points_segment_segment(d, ri.axis, ri.half_length, rj.axis, rj.half_length);
                    cp.distance < 0.5 * (ri.diameter + rj.diameter) + skin
                });
                cand
            },
        )
        .collect();
    let mut rows = vec![Vec::new(); rods.len()];
    for (&i, row) in order.iter().zip(found) {
        rows[i as usize] = row;
    }
    (rows, order)
}

/// Indices sorted by the Morton code (bit interleaving) of their integer cell coordinates; ties by index.
fn morton_order(cells: impl Iterator<Item = [usize; 3]>) -> Vec<u32> {
    // 21 bits per coordinate fill a u64; cell counts are far below 2^21
    let spread = |v: usize| {
        let mut x = (v as u64) & 0x1f_ffff;
        x = (x | x << 32) & 0x1f00000000ffff;
        x = (x | x << 16) & 0x1f0000ff0000ff;
        x = (x | x << 8) & 0x100f00f00f00f00f;
        x = (x | x << 4) & 0x10c30c30c30c30c3;
        (x | x << 2) & 0x1249249249249249
    };
    let mut keyed: Vec<(u64, u32)> =
        cells.enumerate().map(|(i, [x, y, z])| (spread(x) | spread(y) << 1 | spread(z) << 2, i as u32)).collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Cell index to bucket index.
pub(crate) struct Buckets {
    /// `None`: one bucket per cell; `Some(bits)`: `2^bits` hashed buckets.
    pub hashed: Option<u32>,
    len: usize,
}

impl Buckets {
    /// Buckets for `cells` cells holding `entries` sub-segments.
    pub(crate) fn new(cells: usize, entries: usize) -> Self {
        let hashed_len = (8 * entries).next_power_of_two().max(64);
        if cells <= hashed_len {
            Buckets { hashed: None, len: cells }
        } else {
            Buckets { hashed: Some(hashed_len.trailing_zeros()), len: hashed_len }
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.len
    }

    #[inline]
    fn of(&self, cell: usize) -> usize {
        match self.hashed {
            None => cell,
            // Fibonacci hashing
            Some(bits) => ((cell as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> (64 - bits)) as usize,
        }
    }
}

/// Pairs within `d_ij + skin` by checking every pair: the O(N^2) oracle for tests and small systems.
pub fn brute_force_pairs(bx: &LeesEdwardsBox, rods: &[Segment], skin: Real) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for i in 0..rods.len() {
        for j in i + 1..rods.len() {
            let (ri, rj) = (&rods[i], &rods[j]);
            let d = bx.minimum_image(ri.centre - rj.centre);
            let cp = closest_points_segment_segment(d, ri.axis, ri.half_length, rj.axis, rj.half_length);
            if cp.distance < 0.5 * (ri.diameter + rj.diameter) + skin {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_rods(n: usize, edge: Real, alpha: Real, seed: u64) -> Vec<Segment> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|k| {
                let d = if k % 2 == 0 { 1.0 } else { 1.4 };
                let z: Real = rng.gen_range(-1.0..1.0);
                let ph: Real = rng.gen_range(0.0..std::f64::consts::TAU);
                let s = (1.0 - z * z).sqrt();
                Segment {
                    centre: Vec3::new(rng.gen_range(0.0..edge), rng.gen_range(0.0..edge), rng.gen_range(0.0..edge)),
                    axis: Vec3::new(s * ph.cos(), s * ph.sin(), z),
                    half_length: 0.5 * alpha * d,
                    diameter: d,
                }
            })
            .collect()
    }

    fn listed_pairs(nl: &NeighbourList) -> Vec<(u32, u32)> {
        (0..nl.count.len()).flat_map(|i| nl.row(i).iter().map(move |&j| (i as u32, j))).collect()
    }

    #[test]
    fn cell_build_finds_exactly_the_brute_force_pairs_under_lees_edwards() {
        // the last two are dilute: their cells are hashed into buckets; alpha 40 and a dense alpha 10: long
        // rods whose pieces' cells overlap most
        for (alpha, edge, strain) in [
            (4.0, 20.0, 0.0),
            (10.0, 45.0, 0.37),
            (10.0, 45.0, 7.81),
            (10.0, 30.0, 2.2),
            (40.0, 125.0, 0.4),
            (40.0, 60.0, 0.13),
            (1.0, 9.0, 0.5),
            (4.0, 80.0, 0.7),
            (1.0, 60.0, 3.3),
        ] {
            let rods = random_rods(300, edge, alpha, 7);
            let bx = LeesEdwardsBox { lengths: Vec3::new(edge, edge, edge), strain };
            let mut nl = NeighbourList::default();
            nl.build(&bx, &rods, DEFAULT_SKIN);
            assert_eq!(listed_pairs(&nl), brute_force_pairs(&bx, &rods, DEFAULT_SKIN), "alpha {alpha} strain {strain}");
        }
    }

    #[test]
    fn morton_order_visits_the_cells_along_the_z_curve() {
        // the 2 x 2 x 2 cube: x is the lowest bit, then y, then z; equal cells keep their index order
        let cells = [[1, 1, 1], [0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1], [0, 0, 0]];
        assert_eq!(morton_order(cells.into_iter()), vec![1, 8, 2, 3, 4, 5, 6, 7, 0]);
        // far cells: a coordinate's high bits outrank every lower bit of the others
        assert_eq!(morton_order([[0, 0, 1 << 20], [(1 << 20) - 1, (1 << 20) - 1, 0]].into_iter()), vec![1, 0]);
    }

    #[test]
    fn reverse_index_lists_every_slot_once_in_order() {
        let rods = random_rods(200, 15.0, 3.0, 3);
        let bx = LeesEdwardsBox { lengths: Vec3::new(15.0, 15.0, 15.0), strain: 0.2 };
        let mut nl = NeighbourList::default();
        nl.build(&bx, &rods, 0.4);
        let mut seen = 0;
        let row_of = |slot: u32| nl.order[slot as usize / nl.capacity];
        for j in 0..rods.len() {
            let s = &nl.reverse_slots[nl.reverse_offsets[j] as usize..nl.reverse_offsets[j + 1] as usize];
            assert!(s.windows(2).all(|w| row_of(w[0]) < row_of(w[1])));
            for &slot in s {
                assert_eq!(nl.partner[slot as usize], j as u32);
            }
            seen += s.len();
        }
        assert_eq!(seen, nl.pair_count());
        // the row layout is a permutation and its inverse
        assert!((0..rods.len()).all(|i| nl.order[nl.rank[i] as usize] as usize == i));
    }

    #[test]
    fn overflowing_rows_grow_the_table_instead_of_truncating() {
        let rods = random_rods(200, 12.0, 3.0, 5);
        let bx = LeesEdwardsBox::cubic(12.0);
        let mut nl = NeighbourList { capacity: 1, ..Default::default() };
        nl.build(&bx, &rods, 0.4);
        assert!(nl.grow_count == 1 && nl.capacity > 1);
        assert_eq!(listed_pairs(&nl), brute_force_pairs(&bx, &rods, 0.4));
    }
}
