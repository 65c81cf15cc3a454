// The neighbour list (the CPU's rule is `rebuild_if_needed` in cpu/mod.rs, its list neighbour.rs):
// `schedule_rebuild` (one workgroup) decides, then the cell-list build and the commit run through
// indirect dispatch (no work unless it asked).

// Rebuild when 2 max_i (|drift_i| + h_i |n_i - n_i(build)|) + |gamma - gamma(build)| (reach + skin) >= skin,
// by writing the indirect arguments of the build. The same pass over the rods runs the per-step checks:
// the CPU's motion check, and the first particle with a non-finite state.
@compute @workgroup_size(REDUCE_WG)
fn schedule_rebuild(@builtin(local_invocation_id) lid: vec3<u32>) {
    let t = lid.x;
    let stop = halted();
    var moved = 0.0lf;
    var motion = 0.0lf;
    if !stop {
        for (var i = t; i < p.n; i += REDUCE_WG) {
            let b = ROD_STRIDE * i;
            let m = norm(v3(b + 12u)) + props[5u * i] * norm(v3(b + 3u) - v3(b + 15u));
            moved = max(moved, m);
            // the motion check of the CPU backend (cpu::MAX_STEP_MOTION), at every dynamics step
            let step_motion = max(norm(v3(b + 6u)) * p.dt / (0.5lf * props[5u * i + 1u]), norm(angular_velocity(i)) * p.dt);
            if p.dt > 0.0lf && !(step_motion <= MAX_STEP_MOTION) {
                atomicMin(&status[STATUS_MOTION_PARTICLE], i);
                motion = max(motion, select(step_motion, 1e300lf, step_motion != step_motion));
            }
            let x = v3(b);
            let u = v3(b + 6u);
            let l = v3(b + 9u);
            if !(is_finite(x.x) && is_finite(x.y) && is_finite(x.z) && is_finite(u.x) && is_finite(u.y) && is_finite(u.z) && is_finite(l.x) && is_finite(l.y) && is_finite(l.z)) {
                atomicMin(&status[STATUS_NONFINITE_PARTICLE], i);
            }
        }
    }
    red[t] = moved;
    red2[t] = 0.0lf;
    red3[t] = motion;
    red4[t] = 0.0lf;
    workgroupBarrier();
    tree(t, vec4<u32>(MAX, MAX, MAX, MAX));
    if t == 0u && red3[0] > 0.0lf {
        scalars[SCALAR_MOTION] = red3[0];
        atomicStore(&status[STATUS_UNSTABLE_STEP], p.step + 1u);
    }
    if t == 0u {
        let strained = abs(p.strain - scalars[SCALAR_STRAIN_AT_BUILD]) * (p.reach + p.skin);
        let rebuild = !stop && (p.rebuild_always != 0u || 2.0lf * red[0] + strained >= p.skin);
        // two sets of indirect arguments: per particle, and the one workgroup of the cell scan
        if rebuild {
            indirect[0] = (p.n + WG - 1u) / WG;
            indirect[3] = 1u;
            scalars[SCALAR_STRAIN_AT_BUILD] = p.strain;
            atomicAdd(&status[STATUS_BUILDS], 1u);
        } else {
            indirect[0] = 0u;
            indirect[3] = 0u;
        }
        indirect[1] = 1u;
        indirect[2] = 1u;
        indirect[4] = 1u;
        indirect[5] = 1u;
    }
}

fn cell_coordinate(x: f64, width: f64, cells: u32) -> u32 {
    return min(u32(max(floor(x / width), 0.0lf)), cells - 1u);
}

fn cell_of(i: u32) -> u32 {
    let x = v3(ROD_STRIDE * i);
    return cell_coordinate(x.x, p.cwx, p.ncx) + p.ncx * (cell_coordinate(x.y, p.cwy, p.ncy) + p.ncy * cell_coordinate(x.z, p.cwz, p.ncz));
}

fn cell_count() -> u32 {
    return p.ncx * p.ncy * p.ncz;
}

@compute @workgroup_size(WG)
fn bin_count(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= p.n {
        return;
    }
    atomicAdd(&cell_atomics[cell_of(i)], 1u);
}

// Exclusive scan of the counts into the starts (and the fill cursors); the counts are left at zero for
// the next build. One workgroup: contiguous blocks per thread, then a scan over the block sums.
var<workgroup> block: array<u32, REDUCE_WG>;

@compute @workgroup_size(REDUCE_WG)
fn bin_scan(@builtin(local_invocation_id) lid: vec3<u32>) {
    let t = lid.x;
    let total = cell_count();
    let per = (total + REDUCE_WG - 1u) / REDUCE_WG;
    let lo = min(t * per, total);
    let hi = min(lo + per, total);
    var sum = 0u;
    for (var c = lo; c < hi; c++) {
        sum += atomicLoad(&cell_atomics[c]);
    }
    block[t] = sum;
    workgroupBarrier();
    // Hillis-Steele inclusive scan of the block sums
    for (var s = 1u; s < REDUCE_WG; s <<= 1u) {
        var add = 0u;
        if t >= s {
            add = block[t - s];
        }
        workgroupBarrier();
        block[t] += add;
        workgroupBarrier();
    }
    var start = block[t] - sum;
    for (var c = lo; c < hi; c++) {
        let k = atomicLoad(&cell_atomics[c]);
        cells[c] = start;
        atomicStore(&cell_atomics[total + c], start);
        atomicStore(&cell_atomics[c], 0u);
        start += k;
    }
    if t == REDUCE_WG - 1u {
        cells[total] = block[t];
    }
}

@compute @workgroup_size(WG)
fn bin_fill(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= p.n {
        return;
    }
    let k = atomicAdd(&cell_atomics[cell_count() + cell_of(i)], 1u);
    cells[cell_count() + 1u + k] = i;
}

// Every member of cell c as a candidate partner of i: listed when within d_ij + skin of backbone distance.
fn visit_cell(i: u32, c: u32, found: ptr<function, u32>) {
    let xi = v3(ROD_STRIDE * i);
    let ni = v3(ROD_STRIDE * i + 3u);
    let hi = props[5u * i];
    let di = props[5u * i + 1u];
    let base = i * p.row_capacity;
    let members = cell_count() + 1u;
    for (var m = cells[c]; m < cells[c + 1u]; m++) {
        let j = cells[members + m];
        if j == i {
            continue;
        }
        let hj = props[5u * j];
        let d_ij = 0.5lf * (di + props[5u * j + 1u]);
        let reach = hi + hj + d_ij + p.skin;
        let d = minimum_image(xi - v3(ROD_STRIDE * j));
        if norm2(d) >= reach * reach {
            continue;
        }
        let cp = closest_points(d, ni, hi, v3(ROD_STRIDE * j + 3u), hj);
        if !(cp.distance < d_ij + p.skin) {
            continue;
        }
        if *found < p.row_capacity {
            new_nbr[base + *found] = j;
        }
        *found += 1u;
    }
}

fn wrap_cell(k: i32, cells: u32) -> u32 {
    let n = i32(cells);
    return u32(((k % n) + n) % n);
}

// Row i of the new list from the 27 cells around i (across a y face the x range is shifted by the
// Lees-Edwards offset), sorted ascending; then the springs and reference overlaps of the old row are
// carried over by partner id. Cells are at least as wide as the largest listed centre distance, so the
// build is O(N) at fixed alpha and phi.
@compute @workgroup_size(WG)
fn build(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= p.n {
        return;
    }
    let xi = v3(ROD_STRIDE * i);
    let cy = i32(cell_coordinate(xi.y, p.cwy, p.ncy));
    let cz = i32(cell_coordinate(xi.z, p.cwz, p.ncz));
    // fewer than three cells along an axis: visit each of them once
    let all_y = p.ncy < 3u;
    let all_z = p.ncz < 3u;
    var found = 0u;
    let ny = select(3u, p.ncy, all_y);
    let nz = select(3u, p.ncz, all_z);
    for (var bz = 0u; bz < nz; bz++) {
        var z = i32(bz);
        if !all_z {
            z = cz - 1 + i32(bz);
        }
        let wz = wrap_cell(z, p.ncz);
        for (var by = 0u; by < ny; by++) {
            var y = i32(by);
            if !all_y {
                y = cy - 1 + i32(by);
            }
            let wy = wrap_cell(y, p.ncy);
            // partners seen across a y face sit at x shifted by the offset (the image of a rod above the
            // box is displaced by +offset); with every y row visited, all x cells are
            var all_x = p.ncx < 4u || all_y;
            var xc = xi.x;
            if y < 0 {
                xc += p.offset;
            } else if y >= i32(p.ncy) {
                xc -= p.offset;
            }
            var x_lo = i32(floor((xc - p.reach) / p.cwx));
            var x_hi = i32(floor((xc + p.reach) / p.cwx));
            if x_hi - x_lo + 1 >= i32(p.ncx) {
                all_x = true;
            }
            if all_x {
                x_lo = 0;
                x_hi = i32(p.ncx) - 1;
            }
            for (var x = x_lo; x <= x_hi; x++) {
                visit_cell(i, wrap_cell(x, p.ncx) + p.ncx * (wy + p.ncy * wz), &found);
            }
        }
    }
    let base = i * p.row_capacity;
    let kept = min(found, p.row_capacity);
    // insertion sort: rows are ascending (the order of the sums, and the carry below)
    for (var a = 1u; a < kept; a++) {
        let v = new_nbr[base + a];
        var b = a;
        while b > 0u && new_nbr[base + b - 1u] > v {
            new_nbr[base + b] = new_nbr[base + b - 1u];
            b--;
        }
        new_nbr[base + b] = v;
    }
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
    new_count[i] = found;
    atomicMax(&status[STATUS_MAX_ROW], found);
}

@compute @workgroup_size(WG)
fn commit(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= p.n {
        return;
    }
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
