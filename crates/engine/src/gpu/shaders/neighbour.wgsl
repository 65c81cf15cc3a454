// The neighbour list (the CPU's rule is `rebuild_if_needed` in cpu/mod.rs, its list neighbour.rs):
// `schedule_rebuild` (one workgroup) decides, then the build and the commit run through indirect
// dispatch (no work unless it asked). The build bins sub-segments as the CPU's does (neighbour.rs,
// `SubSegmentGrid`): each rod is cut into pieces no longer than `p.sub_target`, their centres are binned
// in cells at least `p.cutoff` wide (hashed into `p.buckets` buckets in a dilute box), and the rods whose
// pieces come within the cut-off are checked on the exact backbone distance. O(N) at any aspect ratio.
//
// The cell list, one region per system: cell_atomics = [count (buckets) | cursor (buckets), from half the
// region];
// cells = [start (buckets + 1) | block sums of the scan (scan_blocks) | members (sub_total, rod ids, by
// bucket) | each piece's bucket (n sub_max)]; subs = [piece centres (3 n sub_max) | the centres of the
// members (3 sub_total)]. The regions are sized for the smallest skin the system uses (a minimisation's
// is wider, so its grid is coarser and fits).

// Rebuild when 2 max_i (|drift_i| + h_i |n_i - n_i(build)|) + |gamma - gamma(build)| (reach + skin) >= skin,
// by raising the indirect arguments of the build (one workgroup per system; the build runs when any
// system asked, each system's kernels only when it did). The same pass over the rods runs the per-step
// checks: the CPU's motion check, and the first particle with a non-finite state.
@compute @workgroup_size(REDUCE_WG)
fn schedule_rebuild(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let t = lid.x;
    enter(wid.y);
    let stop = halted();
    var moved = 0.0lf;
    var motion = 0.0lf;
    let vel = velocity_at();
    for (var l = t; l < select(p.n, 0u, stop); l += REDUCE_WG) {
        let i = rod_index(l);
        let b = ROD_STRIDE * i;
        let m = norm(v3(b + 12u)) + props[5u * i] * norm(v3(b + 3u) - v3(b + 15u));
        moved = max(moved, m);
        // the motion check of every backend (numerics::MAX_STEP_MOTION), at every dynamics step
        let step_motion = max(norm(v3(b + vel)) * p.dt / (0.5lf * props[5u * i + 1u]), norm(angular_velocity_from(i, vel + 3u)) * p.dt);
        if p.dt > 0.0lf && !(step_motion <= MAX_STEP_MOTION) {
            atomicMin(&status[st(STATUS_MOTION_PARTICLE)], l);
            motion = max(motion, select(step_motion, 1e300lf, step_motion != step_motion));
        }
        let x = v3(b);
        let u = v3(b + vel);
        let w = v3(b + vel + 3u);
        if !(is_finite(x.x) && is_finite(x.y) && is_finite(x.z) && is_finite(u.x) && is_finite(u.y) && is_finite(u.z) && is_finite(w.x) && is_finite(w.y) && is_finite(w.z)) {
            atomicMin(&status[st(STATUS_NONFINITE_PARTICLE)], l);
        }
    }
    red[t] = moved;
    red2[t] = 0.0lf;
    red3[t] = motion;
    red4[t] = 0.0lf;
    workgroupBarrier();
    tree(t, vec4<u32>(MAX, MAX, MAX, MAX));
    if t == 0u && red3[0] > 0.0lf {
        scalars[sc(SCALAR_MOTION)] = red3[0];
        atomicStore(&status[st(STATUS_UNSTABLE_STEP)], p.step + 1u);
    }
    if t == 0u {
        let strained = abs(p.strain - scalars[sc(SCALAR_STRAIN_AT_BUILD)]) * (p.reach + p.skin);
        let rebuild = !stop && (p.rebuild_always != 0u || 2.0lf * red[0] + strained >= p.skin);
        if rebuild {
            atomicMax(&indirect[0], (p.n + WG - 1u) / WG);
            atomicMax(&indirect[3], p.scan_blocks);
            scalars[sc(SCALAR_STRAIN_AT_BUILD)] = p.strain;
            atomicAdd(&status[st(STATUS_BUILDS)], 1u);
        }
        atomicStore(&status[st(STATUS_REBUILDING)], select(0u, 1u, rebuild));
    }
}

// Clear the indirect arguments before a schedule that follows no kernel of the step (a rebuild on its own).
@compute @workgroup_size(1)
fn clear_indirect(@builtin(global_invocation_id) gid: vec3<u32>) {
    clear_indirect_by(gid);
}

// Whether this system is rebuilding its list in this step.
fn rebuilding() -> bool {
    return p.live != 0u && atomicLoad(&status[st(STATUS_REBUILDING)]) != 0u;
}

fn cell_coordinate(x: f64, width: f64, cells: u32) -> u32 {
    return min(u32(max(floor(x / width), 0.0lf)), cells - 1u);
}

fn wrap_cell(k: i32, cells: u32) -> u32 {
    let n = i32(cells);
    return u32(((k % n) + n) % n);
}

// The bucket of a cell: the cell itself, or a multiplicative (Fibonacci) hash of it in a dilute box.
fn bucket_of(cell: u32) -> u32 {
    if p.hash_bits == 0u {
        return cell;
    }
    return (cell * 2654435769u) >> (32u - p.hash_bits);
}

// This system's regions of the cell list: bucket counts (cursors follow them), starts (the scan's block
// sums, the members and the pieces' buckets follow), and the pieces' centres (the members' follow).
fn counts_at() -> u32 {
    return sys * p.atomics_stride;
}

// (at half the region, whatever this call's grid: the counts of a finer grid must not meet the cursors a
// coarser one left)
fn cursors_at() -> u32 {
    return counts_at() + p.atomics_stride / 2u;
}

fn starts_at() -> u32 {
    return sys * p.cells_stride;
}

fn blocks_at() -> u32 {
    return starts_at() + p.buckets + 1u;
}

fn members_at() -> u32 {
    return blocks_at() + p.scan_blocks;
}

fn piece_buckets_at() -> u32 {
    return members_at() + p.sub_total;
}

fn centres_at() -> u32 {
    return sys * p.subs_stride;
}

fn binned_at() -> u32 {
    return centres_at() + 3u * p.n * p.sub_max;
}

// Where piece k of local rod l keeps its bucket and its centre (times 3), from the regions' starts.
fn piece_slot(l: u32, k: u32) -> u32 {
    return l * p.sub_max + k;
}

fn piece_centre(l: u32, k: u32) -> vec3<f64> {
    let s = centres_at() + 3u * piece_slot(l, k);
    return vec3<f64>(subs[s], subs[s + 1u], subs[s + 2u]);
}

// Pieces of rod i (neighbour.rs, `SubSegmentGrid::pieces`).
fn pieces(i: u32) -> u32 {
    return u32(max(ceil(2.0lf * props[5u * i] / p.sub_target), 1.0lf));
}

// Bin the centre of every piece: its bucket and centre are kept for the fill and the search.
@compute @workgroup_size(WG)
fn bin_count(@builtin(global_invocation_id) gid: vec3<u32>) {
    enter(gid.y);
    if gid.x >= p.n || !rebuilding() {
        return;
    }
    let l = gid.x;
    let i = rod_index(l);
    let m = pieces(i);
    let h = props[5u * i];
    let x = v3(ROD_STRIDE * i);
    let axis = v3(ROD_STRIDE * i + 3u);
    for (var k = 0u; k < m; k++) {
        let w = wrapped(x + axis * (h * (2.0lf * (f64(k) + 0.5lf) / f64(m) - 1.0lf))).position;
        let cell = cell_coordinate(w.x, p.cwx, p.ncx) + p.ncx * (cell_coordinate(w.y, p.cwy, p.ncy) + p.ncy * cell_coordinate(w.z, p.cwz, p.ncz));
        let b = bucket_of(cell);
        let s = piece_slot(l, k);
        cells[piece_buckets_at() + s] = b;
        let c = centres_at() + 3u * s;
        subs[c] = w.x;
        subs[c + 1u] = w.y;
        subs[c + 2u] = w.z;
        atomicAdd(&cell_atomics[counts_at() + b], 1u);
    }
}

// Sum of block[0..REDUCE_WG] into block[0] (every thread calls it).
fn block_tree(t: u32) {
    for (var s = REDUCE_WG / 2u; s > 0u; s >>= 1u) {
        if t < s {
            block[t] += block[t + s];
        }
        workgroupBarrier();
    }
}

// The scan of the bucket counts into their starts, in blocks of SCAN_BLOCK buckets: each block's sum...
var<workgroup> block: array<u32, REDUCE_WG>;

@compute @workgroup_size(REDUCE_WG)
fn bin_scan_blocks(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let t = lid.x;
    enter(wid.y);
    // (no early return: every thread reaches the barriers)
    let live = rebuilding() && wid.x < p.scan_blocks;
    let first = wid.x * SCAN_BLOCK + SCAN_PER_THREAD * t;
    var sum = 0u;
    for (var q = 0u; q < SCAN_PER_THREAD; q++) {
        if live && first + q < p.buckets {
            sum += atomicLoad(&cell_atomics[counts_at() + first + q]);
        }
    }
    block[t] = sum;
    workgroupBarrier();
    block_tree(t);
    if t == 0u && live {
        cells[blocks_at() + wid.x] = block[0];
    }
}

// ... then, per block, the sum of the blocks before it and the block's own exclusive scan: the starts and
// the fill cursors; the counts are left at zero for the next build.
@compute @workgroup_size(REDUCE_WG)
fn bin_scan_apply(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let t = lid.x;
    enter(wid.y);
    let live = rebuilding() && wid.x < p.scan_blocks;
    var before = 0u;
    for (var v = t; v < select(0u, wid.x, live); v += REDUCE_WG) {
        before += cells[blocks_at() + v];
    }
    block[t] = before;
    workgroupBarrier();
    block_tree(t);
    let offset = block[0];
    workgroupBarrier();
    let first = wid.x * SCAN_BLOCK + SCAN_PER_THREAD * t;
    var counts: array<u32, SCAN_PER_THREAD>;
    var sum = 0u;
    for (var q = 0u; q < SCAN_PER_THREAD; q++) {
        counts[q] = 0u;
        if live && first + q < p.buckets {
            counts[q] = atomicLoad(&cell_atomics[counts_at() + first + q]);
        }
        sum += counts[q];
    }
    block[t] = sum;
    workgroupBarrier();
    // Hillis-Steele inclusive scan of the threads' sums
    for (var s = 1u; s < REDUCE_WG; s <<= 1u) {
        var add = 0u;
        if t >= s {
            add = block[t - s];
        }
        workgroupBarrier();
        block[t] += add;
        workgroupBarrier();
    }
    var start = offset + block[t] - sum;
    for (var q = 0u; q < SCAN_PER_THREAD; q++) {
        let c = first + q;
        if live && c < p.buckets {
            cells[starts_at() + c] = start;
            atomicStore(&cell_atomics[cursors_at() + c], start);
            atomicStore(&cell_atomics[counts_at() + c], 0u);
            start += counts[q];
            if c + 1u == p.buckets {
                cells[starts_at() + p.buckets] = start;
            }
        }
    }
}

@compute @workgroup_size(WG)
fn bin_fill(@builtin(global_invocation_id) gid: vec3<u32>) {
    enter(gid.y);
    if gid.x >= p.n || !rebuilding() {
        return;
    }
    let l = gid.x;
    let i = rod_index(l);
    let m = pieces(i);
    for (var k = 0u; k < m; k++) {
        let s = piece_slot(l, k);
        let at = atomicAdd(&cell_atomics[cursors_at() + cells[piece_buckets_at() + s]], 1u);
        cells[members_at() + at] = i;
        let src = centres_at() + 3u * s;
        let dst = binned_at() + 3u * at;
        subs[dst] = subs[src];
        subs[dst + 1u] = subs[src + 1u];
        subs[dst + 2u] = subs[src + 2u];
    }
}

// Whether rods a and b are listed: backbones closer than d_ab + skin, evaluated in canonical order (lower
// index first) as the CPU's list does, so both rows agree.
fn listed(a: u32, b: u32) -> bool {
    let lo = min(a, b);
    let hi = max(a, b);
    let d = minimum_image(v3(ROD_STRIDE * lo) - v3(ROD_STRIDE * hi));
    let cp = closest_points(d, v3(ROD_STRIDE * lo + 3u), props[5u * lo], v3(ROD_STRIDE * hi + 3u), props[5u * hi]);
    return cp.distance < 0.5lf * (props[5u * lo + 1u] + props[5u * hi + 1u]) + p.skin;
}

// Distinct candidates a build remembers per rod (more are checked again: slower, never wrong).
const SEEN: u32 = 64u;

// What the build of one row has gathered so far: the partners found (written into the row up to its
// capacity, counted beyond it), and the candidates it remembers having considered.
var<private> found: u32;
var<private> seen: array<u32, SEEN>;
var<private> n_seen: u32;

// Row i of the new list: the rods with a piece within the cut-off of one of i's pieces (`search_around`),
// checked on the exact distance (`consider`), sorted ascending (`sort_row`); then the springs and reference
// overlaps of the old row are carried over by partner id (`carry_history`).
@compute @workgroup_size(WG)
fn build(@builtin(global_invocation_id) gid: vec3<u32>) {
    enter(gid.y);
    if gid.x >= p.n || !rebuilding() {
        return;
    }
    let l = gid.x;
    let i = rod_index(l);
    let base = i * p.row_capacity;
    found = 0u;
    n_seen = 0u;
    let m = pieces(i);
    for (var k = 0u; k < m; k++) {
        search_around(i, piece_centre(l, k), base);
    }
    let kept = min(found, p.row_capacity);
    sort_row(base, kept);
    carry_history(i, base, kept);
    new_count[i] = found;
    atomicMax(&status[st(STATUS_MAX_ROW)], found);
    if found > p.row_capacity {
        // the row did not fit: the system stops here, and the host resumes this step with more room
        atomicMax(&status[st(STATUS_OVERFLOW_STEP)], p.step + 1u);
    }
}

// The 27 cells around the piece centre w of rod i (fewer along an axis of fewer than three cells); across
// a y face the x range is shifted by the Lees-Edwards offset.
fn search_around(i: u32, w: vec3<f64>, base: u32) {
    let sy = select(0, 1, p.ncy >= 3u);
    let sz = select(0, 1, p.ncz >= 3u);
    let cy = i32(cell_coordinate(w.y, p.cwy, p.ncy));
    let cz = i32(cell_coordinate(w.z, p.cwz, p.ncz));
    for (var dz = -sz; dz <= sz; dz++) {
        let z = wrap_cell(cz + dz, p.ncz);
        for (var dy = -sy; dy <= sy; dy++) {
            let yy = cy + dy;
            // rows across a y face hold images displaced by +-offset along x
            var k_img = 0.0lf;
            if yy < 0 {
                k_img = -1.0lf;
            } else if yy >= i32(p.ncy) {
                k_img = 1.0lf;
            }
            let y = wrap_cell(yy, p.ncy);
            // at most three cells, distinct since ncx >= 3 and the width is at least the cut-off
            var lo = 0;
            var hi = 0;
            if p.ncx >= 3u {
                let xq = w.x - k_img * p.offset;
                lo = i32(floor((xq - p.cutoff) / p.cwx));
                hi = i32(floor((xq + p.cutoff) / p.cwx));
            }
            for (var x = lo; x <= hi; x++) {
                search_bucket(i, w, bucket_of(wrap_cell(x, p.ncx) + p.ncx * (y + p.ncy * z)), base);
            }
        }
    }
}

// The members of bucket b with a piece within the cut-off of w (other rods than i).
fn search_bucket(i: u32, w: vec3<f64>, b: u32, base: u32) {
    let starts = starts_at();
    for (var at = cells[starts + b]; at < cells[starts + b + 1u]; at++) {
        let j = cells[members_at() + at];
        if j == i {
            continue;
        }
        let o = binned_at() + 3u * at;
        let d = minimum_image(w - vec3<f64>(subs[o], subs[o + 1u], subs[o + 2u]));
        if norm2(d) < p.cutoff * p.cutoff {
            consider(i, j, base);
        }
    }
}

// Candidate j of row i (at row `base`): into the row when the backbones are close enough, once.
fn consider(i: u32, j: u32, base: u32) {
    if already_considered(j, base) {
        return;
    }
    if listed(i, j) {
        if found < p.row_capacity {
            new_nbr[base + found] = j;
        }
        found += 1u;
    }
}

// Whether j was considered for the row before; remembered from now on while the memory has room, and
// once it is full, looked up in the row itself.
fn already_considered(j: u32, base: u32) -> bool {
    for (var q = 0u; q < n_seen; q++) {
        if seen[q] == j {
            return true;
        }
    }
    if n_seen < SEEN {
        seen[n_seen] = j;
        n_seen++;
        return false;
    }
    for (var q = 0u; q < min(found, p.row_capacity); q++) {
        if new_nbr[base + q] == j {
            return true;
        }
    }
    return false;
}

// Insertion sort of the row's first `kept` partners: rows are ascending (the order of the sums, and of the
// carry).
fn sort_row(base: u32, kept: u32) {
    for (var a = 1u; a < kept; a++) {
        let v = new_nbr[base + a];
        var b = a;
        while b > 0u && new_nbr[base + b - 1u] > v {
            new_nbr[base + b] = new_nbr[base + b - 1u];
            b--;
        }
        new_nbr[base + b] = v;
    }
}

// The springs and reference overlaps of rod i's old row into the new one, by partner id (both ascending);
// a new partner starts with none.
fn carry_history(i: u32, base: u32, kept: u32) {
    let old_count = min(count[i], p.row_capacity);
    var q = 0u;
    for (var k = 0u; k < kept; k++) {
        let slot = base + k;
        let j = new_nbr[slot];
        while q < old_count && nbr[base + q] < j {
            q++;
        }
        let carried = q < old_count && nbr[base + q] == j;
        if HISTORY {
            for (var c = 0u; c < 3u; c++) {
                if carried {
                    new_springs[3u * slot + c] = springs[3u * (base + q) + c];
                } else {
                    new_springs[3u * slot + c] = 0.0lf;
                }
            }
        }
        if REFERENCE {
            if carried {
                new_refs[slot] = refs[base + q];
            } else {
                new_refs[slot] = -1.0lf;
            }
        }
    }
}

// The new rows become current, and the drift and axes are measured from here (not after an overflow).
@compute @workgroup_size(WG)
fn commit(@builtin(global_invocation_id) gid: vec3<u32>) {
    enter(gid.y);
    if gid.x >= p.n || !rebuilding() || atomicLoad(&status[st(STATUS_OVERFLOW_STEP)]) != 0u {
        return;
    }
    let i = rod_index(gid.x);
    let c = new_count[i];
    count[i] = c;
    let base = i * p.row_capacity;
    for (var k = 0u; k < min(c, p.row_capacity); k++) {
        let s = base + k;
        nbr[s] = new_nbr[s];
        if HISTORY {
            springs[3u * s] = new_springs[3u * s];
            springs[3u * s + 1u] = new_springs[3u * s + 1u];
            springs[3u * s + 2u] = new_springs[3u * s + 2u];
        }
        if REFERENCE {
            refs[s] = new_refs[s];
        }
    }
    set_rod(ROD_STRIDE * i + 12u, vec3<f64>(0.0lf, 0.0lf, 0.0lf));
    set_rod(ROD_STRIDE * i + 15u, v3(ROD_STRIDE * i + 3u));
}
