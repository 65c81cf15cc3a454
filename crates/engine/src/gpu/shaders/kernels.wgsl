// The device side of the GPU backend: one velocity-Verlet step, the neighbour build with history
// carried over, the FIRE 2.0 iteration with its scalar control, and fixed-order reductions.
//
// Layout (all f64 unless said; `i` a particle, `s = i * cap + k` a slot of i's row):
//   props[5 i + ...]  half length, diameter, mass, I_par, I_perp
//   rod[RS i + ...]   position 0..3, axis 3..6, velocity 6..9, angular momentum 9..12,
//                     drift since the last build 12..15, axis at the last build 15..18
//   ft[6 i + ...]     force 0..3, torque 3..6
//   rows: nbr[s] (u32, all partners j != i, ascending), count[i]; springs[3 s]; refs[s] (-1: none)
//   rowsum[RW i + ...] the row's sums over its partners j > i (see ROW_*), and FIRE partials
//   slots[SW s + ...] for record steps: force, tangential force, torque_i, torque_j, flags (canonical slots)
//   ctl / ctlu        device scalars (CTL_* / CU_*), read back only at the end of a call
//   cells             centre cells of edge >= the largest listed centre distance, for the O(N) build
//
// Every pair is evaluated in canonical order (lower index first) by both of its particles, so both see
// bit-identical numbers, and each particle sums its partners j > i first, then j < i, both ascending: the
// order of the CPU reference. Reductions over particles use one workgroup and a fixed tree.

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> props: array<f64>;
@group(0) @binding(2) var<storage, read_write> rod: array<f64>;
@group(0) @binding(3) var<storage, read_write> ft: array<f64>;
@group(0) @binding(4) var<storage, read_write> yimg: array<i32>;
@group(0) @binding(5) var<storage, read_write> nbr: array<u32>;
@group(0) @binding(6) var<storage, read_write> count: array<u32>;
@group(0) @binding(7) var<storage, read_write> springs: array<f64>;
@group(0) @binding(8) var<storage, read_write> refs: array<f64>;
@group(0) @binding(9) var<storage, read_write> new_nbr: array<u32>;
@group(0) @binding(10) var<storage, read_write> new_count: array<u32>;
@group(0) @binding(11) var<storage, read_write> new_springs: array<f64>;
@group(0) @binding(12) var<storage, read_write> new_refs: array<f64>;
@group(0) @binding(13) var<storage, read_write> rowsum: array<f64>;
@group(0) @binding(14) var<storage, read_write> slots: array<f64>;
@group(0) @binding(15) var<storage, read_write> ctl: array<f64>;
@group(0) @binding(16) var<storage, read_write> ctlu: array<atomic<u32>>;
@group(0) @binding(17) var<storage, read_write> trace: array<f64>;
// cell list of the neighbour build: [count (cells) | cursor (cells)] and [start (cells + 1) | members (n)]
@group(0) @binding(18) var<storage, read_write> cell_atomics: array<atomic<u32>>;
@group(0) @binding(19) var<storage, read_write> cells: array<u32>;
// the build's indirect dispatch arguments: a group of their own, bound only for `decide` (a buffer may not
// be written and read as indirect arguments within one dispatch)
@group(1) @binding(0) var<storage, read_write> indirect: array<u32>;

var<workgroup> red: array<f64, REDUCE_WG>;
var<workgroup> red2: array<f64, REDUCE_WG>;
var<workgroup> red3: array<f64, REDUCE_WG>;
var<workgroup> red4: array<f64, REDUCE_WG>;

fn v3(buf_index: u32) -> vec3<f64> {
    return vec3<f64>(rod[buf_index], rod[buf_index + 1u], rod[buf_index + 2u]);
}

fn set_rod(at: u32, v: vec3<f64>) {
    rod[at] = v.x;
    rod[at + 1u] = v.y;
    rod[at + 2u] = v.z;
}

fn force_of(i: u32) -> vec3<f64> {
    return vec3<f64>(ft[6u * i], ft[6u * i + 1u], ft[6u * i + 2u]);
}

fn torque_of(i: u32) -> vec3<f64> {
    return vec3<f64>(ft[6u * i + 3u], ft[6u * i + 4u], ft[6u * i + 5u]);
}

fn halted() -> bool {
    return atomicLoad(&ctlu[CU_UNSTABLE_STEP]) != 0u || atomicLoad(&ctlu[CU_FIRE_DONE]) != 0u;
}

// w = L_par / I_par + L_perp / I_perp
fn angular_velocity(i: u32) -> vec3<f64> {
    let l = v3(RS * i + 9u);
    let n = v3(RS * i + 3u);
    let l_par = n * dot(l, n);
    return l_par / props[5u * i + 3u] + (l - l_par) / props[5u * i + 4u];
}

// sin and cos in f64 (naga has no f64 transcendentals): Cody-Waite reduction to |r| <= pi/4, Taylor
// series to r^21 (truncation below 1e-22).
fn sin_cos(x: f64) -> vec2<f64> {
    let q = round_away(x * 0.63661977236758134lf);
    let r = (x - q * 1.5707963267948966lf) - q * 6.123233995736766e-17lf;
    let r2 = r * r;
    var s = 0.0lf;
    var c = 0.0lf;
    for (var k = 9; k >= 0; k--) {
        s = (s + SIN_C[k]) * r2;
        c = (c + COS_C[k]) * r2;
    }
    s = (s + 1.0lf) * r;
    c = c + 1.0lf;
    let quadrant = i32(q - 4.0lf * floor(q * 0.25lf));
    if quadrant == 0 {
        return vec2<f64>(s, c);
    } else if quadrant == 1 {
        return vec2<f64>(c, -s);
    } else if quadrant == 2 {
        return vec2<f64>(-s, -c);
    }
    return vec2<f64>(-c, s);
}

// Turn the axis about w by |w| dt (cpu::rotate_axis).
fn rotate_axis(i: u32, dt: f64) {
    let w = angular_velocity(i);
    let wn = norm(w);
    if wn > 0.0lf {
        let k = w / wn;
        let n = v3(RS * i + 3u);
        let sc = sin_cos(wn * dt);
        let rotated = n * sc.y + cross(k, n) * sc.x + k * (dot(k, n) * (1.0lf - sc.y));
        set_rod(RS * i + 3u, normalized(rotated));
    }
}

// Move i by `step` (peculiar), plus the affine shear shift, and wrap into the box of this step.
fn move_by(i: u32, step: vec3<f64>, affine: f64) {
    let old = v3(RS * i);
    var x = old + step;
    x.x += affine * old.y;
    set_rod(RS * i + 12u, v3(RS * i + 12u) + step);
    let ky = floor(x.y / p.ly);
    x.y -= ky * p.ly;
    x.x -= ky * p.offset;
    x.x -= floor(x.x / p.lx) * p.lx;
    x.z -= floor(x.z / p.lz) * p.lz;
    if x.x >= p.lx {
        x.x -= p.lx;
    }
    if x.y >= p.ly {
        x.y -= p.ly;
    }
    if x.z >= p.lz {
        x.z -= p.lz;
    }
    set_rod(RS * i, x);
    yimg[i] += i32(ky);
}

fn body(i: u32) -> Body {
    var w = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    if DAMPED {
        w = angular_velocity(i);
    }
    return Body(v3(RS * i), v3(RS * i + 3u), props[5u * i], props[5u * i + 1u], v3(RS * i + 6u), w);
}

// ---------------------------------------------------------------------------------------------------
// velocity Verlet

@compute @workgroup_size(WG)
fn kick_drift(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= p.n || halted() {
        return;
    }
    let m = props[5u * i + 2u];
    let u = v3(RS * i + 6u) + force_of(i) * (p.half_dt / m);
    set_rod(RS * i + 6u, u);
    set_rod(RS * i + 9u, v3(RS * i + 9u) + torque_of(i) * p.half_dt);
    var affine = 0.0lf;
    if SHEAR {
        affine = p.dg;
    }
    move_by(i, u * p.dt, affine);
    rotate_axis(i, p.dt);
}

@compute @workgroup_size(WG)
fn kick(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= p.n || halted() {
        return;
    }
    let m = props[5u * i + 2u];
    set_rod(RS * i + 6u, v3(RS * i + 6u) + force_of(i) * (p.half_dt / m));
    set_rod(RS * i + 9u, v3(RS * i + 9u) + torque_of(i) * p.half_dt);
}

// ---------------------------------------------------------------------------------------------------
// neighbour list: decide (one workgroup), build and commit (indirect dispatch)

const SUM: u32 = 0u;
const MAX: u32 = 1u;

fn combine(a: f64, b: f64, op: u32) -> f64 {
    if op == MAX {
        return max(a, b);
    }
    return a + b;
}

// Sums or maxima (ops) over particles of four row fields into red..red4[0], in a fixed order: each
// thread takes particles t, t + REDUCE_WG, ..., then `tree`. Nothing is read when `live` is false.
fn reduce_rows(t: u32, fields: vec4<u32>, ops: vec4<u32>, live: bool) {
    var acc = vec4<f64>(0.0lf, 0.0lf, 0.0lf, 0.0lf);
    for (var i = t; i < select(0u, p.n, live); i += REDUCE_WG) {
        for (var k = 0u; k < 4u; k++) {
            acc[k] = combine(acc[k], rowsum[RW * i + fields[k]], ops[k]);
        }
    }
    red[t] = acc.x;
    red2[t] = acc.y;
    red3[t] = acc.z;
    red4[t] = acc.w;
    workgroupBarrier();
    tree(t, ops);
}

// Fixed-order tree over the workgroup's partial results in red..red4, each combined by its op (SUM or
// MAX); the result is in element 0. Called by every thread of the workgroup.
fn tree(t: u32, ops: vec4<u32>) {
    for (var s = REDUCE_WG / 2u; s > 0u; s >>= 1u) {
        if t < s {
            red[t] = combine(red[t], red[t + s], ops.x);
            red2[t] = combine(red2[t], red2[t + s], ops.y);
            red3[t] = combine(red3[t], red3[t + s], ops.z);
            red4[t] = combine(red4[t], red4[t + s], ops.w);
        }
        workgroupBarrier();
    }
}

// Rebuild when 2 max_i (|drift_i| + h_i |n_i - n_i(build)|) + |gamma - gamma(build)| (reach + skin) >= skin.
// Also flags the first particle with a non-finite state.
@compute @workgroup_size(REDUCE_WG)
fn decide(@builtin(local_invocation_id) lid: vec3<u32>) {
    let t = lid.x;
    let stop = halted();
    var moved = 0.0lf;
    var motion = 0.0lf;
    if !stop {
        for (var i = t; i < p.n; i += REDUCE_WG) {
            let b = RS * i;
            let m = norm(v3(b + 12u)) + props[5u * i] * norm(v3(b + 3u) - v3(b + 15u));
            moved = max(moved, m);
            // the motion check of the CPU backend (cpu::MAX_STEP_MOTION), at every dynamics step
            let step_motion = max(norm(v3(b + 6u)) * p.dt / (0.5lf * props[5u * i + 1u]), norm(angular_velocity(i)) * p.dt);
            if p.dt > 0.0lf && !(step_motion <= MAX_STEP_MOTION) {
                atomicMin(&ctlu[CU_MOTION_PARTICLE], i);
                motion = max(motion, select(step_motion, 1e300lf, step_motion != step_motion));
            }
            let x = v3(b);
            let u = v3(b + 6u);
            let l = v3(b + 9u);
            if !(is_finite(x.x) && is_finite(x.y) && is_finite(x.z) && is_finite(u.x) && is_finite(u.y) && is_finite(u.z) && is_finite(l.x) && is_finite(l.y) && is_finite(l.z)) {
                atomicMin(&ctlu[CU_NONFINITE_PARTICLE], i);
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
        ctl[CTL_MOTION] = red3[0];
        atomicStore(&ctlu[CU_UNSTABLE_STEP], p.step + 1u);
    }
    if t == 0u {
        let strained = abs(p.strain - ctl[CTL_STRAIN_AT_BUILD]) * (p.reach + p.skin);
        let rebuild = !stop && (p.rebuild_always != 0u || 2.0lf * red[0] + strained >= p.skin);
        // two sets of indirect arguments: per particle, and the one workgroup of the cell scan
        if rebuild {
            indirect[0] = (p.n + WG - 1u) / WG;
            indirect[3] = 1u;
            ctl[CTL_STRAIN_AT_BUILD] = p.strain;
            atomicAdd(&ctlu[CU_BUILDS], 1u);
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
    let x = v3(RS * i);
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
    let xi = v3(RS * i);
    let ni = v3(RS * i + 3u);
    let hi = props[5u * i];
    let di = props[5u * i + 1u];
    let base = i * p.cap;
    let members = cell_count() + 1u;
    for (var m = cells[c]; m < cells[c + 1u]; m++) {
        let j = cells[members + m];
        if j == i {
            continue;
        }
        let hj = props[5u * j];
        let d_ij = 0.5lf * (di + props[5u * j + 1u]);
        let reach = hi + hj + d_ij + p.skin;
        let d = minimum_image(xi - v3(RS * j));
        if norm2(d) >= reach * reach {
            continue;
        }
        let cp = closest_points(d, ni, hi, v3(RS * j + 3u), hj);
        if !(cp.distance < d_ij + p.skin) {
            continue;
        }
        if *found < p.cap {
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
    let xi = v3(RS * i);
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
    let base = i * p.cap;
    let kept = min(found, p.cap);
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
    let old_count = min(count[i], p.cap);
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
    atomicMax(&ctlu[CU_MAX_ROW], found);
}

@compute @workgroup_size(WG)
fn commit(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= p.n {
        return;
    }
    let c = new_count[i];
    count[i] = c;
    let base = i * p.cap;
    for (var k = 0u; k < min(c, p.cap); k++) {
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
    set_rod(RS * i + 12u, vec3<f64>(0.0lf, 0.0lf, 0.0lf));
    set_rod(RS * i + 15u, v3(RS * i + 3u));
}

// ---------------------------------------------------------------------------------------------------
// forces: one thread per particle over its row

fn pair_in_slot(a: u32, b: u32, slot: u32) -> PairResult {
    var xi = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    if SPRING {
        xi = vec3<f64>(springs[3u * slot], springs[3u * slot + 1u], springs[3u * slot + 2u]);
    }
    let r = evaluate_pair(body(a), body(b), &xi);
    if SPRING {
        springs[3u * slot] = xi.x;
        springs[3u * slot + 1u] = xi.y;
        springs[3u * slot + 2u] = xi.z;
    }
    if REFERENCE && !r.in_contact {
        refs[slot] = -1.0lf;
    }
    return r;
}

fn record(slot: u32, r: PairResult) {
    let o = SW * slot;
    let vals = array<vec3<f64>, 4>(r.force, r.tangential_force, r.torque_i, r.torque_j);
    for (var v = 0u; v < 4u; v++) {
        slots[o + 3u * v] = vals[v].x;
        slots[o + 3u * v + 1u] = vals[v].y;
        slots[o + 3u * v + 2u] = vals[v].z;
    }
    slots[o + 12u] = f64(select(0u, 1u, r.in_contact) + select(0u, 2u, r.sliding) + select(0u, 4u, r.is_end));
}

@compute @workgroup_size(WG)
fn forces(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= p.n || halted() {
        return;
    }
    let base = i * p.cap;
    let c = min(count[i], p.cap);
    var f = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    var t = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    var virial = 0.0lf;
    var viscous = 0.0lf;
    var coulomb = 0.0lf;
    var elastic = 0.0lf;
    var ratio = 0.0lf;
    for (var k = 0u; k < c; k++) {
        let j = nbr[base + k];
        if j < i {
            continue;
        }
        let r = pair_in_slot(i, j, base + k);
        if r.in_contact {
            f += r.force;
            t += r.torque_i;
            virial += r.force.x * r.separation.y;
            viscous += r.viscous_power;
            coulomb += r.coulomb_loss;
            elastic += 0.5lf * p.k_n * r.overlap * r.overlap;
            ratio = max(ratio, r.overlap / (0.5lf * (props[5u * i + 1u] + props[5u * j + 1u])));
        } else {
            // a spring dropped with its contact
            coulomb += r.coulomb_loss;
        }
        if p.record != 0u {
            record(base + k, r);
        }
    }
    for (var k = 0u; k < c; k++) {
        let j = nbr[base + k];
        if j > i {
            continue;
        }
        let r = pair_in_slot(j, i, base + k);
        if r.in_contact {
            f -= r.force;
            t += r.torque_j;
        }
    }
    for (var a = 0u; a < 3u; a++) {
        ft[6u * i + a] = f[a];
        ft[6u * i + 3u + a] = t[a];
    }
    let o = RW * i;
    rowsum[o + ROW_VIRIAL] = virial;
    rowsum[o + ROW_VISCOUS] = viscous;
    rowsum[o + ROW_COULOMB] = coulomb;
    rowsum[o + ROW_ELASTIC] = elastic;
    rowsum[o + ROW_RATIO] = ratio;
}

// After an upload: each row's virial from the recorded forces of its contacts, formed as `forces` forms
// it, so that `totals` (with dt = dgamma = 0) gives the device's own total for the work integral's next
// trapezoid (a host sum would differ in the last bits, and a resumed run would not continue exactly).
@compute @workgroup_size(WG)
fn resume_rows(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= p.n {
        return;
    }
    let base = i * p.cap;
    var virial = 0.0lf;
    for (var k = 0u; k < min(count[i], p.cap); k++) {
        let j = nbr[base + k];
        let s = base + k;
        if j > i && (u32(slots[SW * s + 12u]) & 1u) != 0u {
            let d = minimum_image(v3(RS * i) - v3(RS * j));
            virial += slots[SW * s] * d.y;
        }
    }
    let o = RW * i;
    rowsum[o + ROW_VIRIAL] = virial;
    rowsum[o + ROW_VISCOUS] = 0.0lf;
    rowsum[o + ROW_COULOMB] = 0.0lf;
    rowsum[o + ROW_ELASTIC] = 0.0lf;
    rowsum[o + ROW_RATIO] = 0.0lf;
}

// Totals of one dynamics step, and the energy budget: W -= (V_before + V) dgamma / 2 (trapezoid in
// strain), viscous += P dt, Coulomb += loss. Flags the step where backbones cross or the stress is not finite.
@compute @workgroup_size(REDUCE_WG)
fn totals(@builtin(local_invocation_id) lid: vec3<u32>) {
    let t = lid.x;
    let stop = halted();
    reduce_rows(t, vec4<u32>(ROW_VIRIAL, ROW_VISCOUS, ROW_COULOMB, ROW_RATIO), vec4<u32>(SUM, SUM, SUM, MAX), !stop);
    if t == 0u && !stop {
        let virial = red[0];
        ctl[CTL_WORK] -= 0.5lf * (ctl[CTL_VIRIAL] + virial) * p.dg;
        ctl[CTL_VIRIAL] = virial;
        ctl[CTL_VISCOUS] += red2[0] * p.dt;
        ctl[CTL_COULOMB] += red3[0];
        if red4[0] > 1.0lf || !is_finite(virial) {
            ctl[CTL_UNSTABLE_RATIO] = red4[0];
            atomicStore(&ctlu[CU_UNSTABLE_STEP], p.step + 1u);
        }
    }
}

// ---------------------------------------------------------------------------------------------------
// FIRE 2.0 (crate::fire, cpu/minimise.rs); the control lives in ctl/ctlu and every kernel is a no-op
// once ctlu[CU_FIRE_DONE] is set, so the host can submit iterations in chunks and read back rarely.

fn fire_done() -> bool {
    return atomicLoad(&ctlu[CU_FIRE_DONE]) != 0u;
}

// Residuals, the energy trace, and the stopping tests at the top of an iteration.
@compute @workgroup_size(REDUCE_WG)
fn fire_check(@builtin(local_invocation_id) lid: vec3<u32>) {
    let t = lid.x;
    let stop = fire_done();
    var mf = 0.0lf;
    var mt = 0.0lf;
    var e = 0.0lf;
    for (var i = t; i < select(p.n, 0u, stop); i += REDUCE_WG) {
        mf = max(mf, norm(force_of(i)));
        let h = props[5u * i];
        if h > 0.0lf {
            mt = max(mt, norm(torque_of(i)) / h);
        }
        e += rowsum[RW * i + ROW_ELASTIC];
    }
    red[t] = mf;
    red2[t] = mt;
    red3[t] = e;
    red4[t] = 0.0lf;
    workgroupBarrier();
    tree(t, vec4<u32>(MAX, MAX, SUM, SUM));
    if t == 0u && !stop {
        let iteration = atomicLoad(&ctlu[CU_FIRE_ITERATION]);
        ctl[CTL_MAX_FORCE] = red[0];
        ctl[CTL_MAX_TORQUE] = red2[0];
        ctl[CTL_ENERGY] = red3[0];
        if p.trace_every > 0u && iteration % p.trace_every == 0u {
            let k = iteration / p.trace_every;
            trace[2u * k] = f64(iteration);
            trace[2u * k + 1u] = red3[0];
            atomicStore(&ctlu[CU_TRACE_LEN], k + 1u);
        }
        if red[0] < p.fire_tol && red2[0] < p.fire_tol {
            atomicStore(&ctlu[CU_FIRE_DONE], FIRE_CONVERGED);
        } else if iteration >= p.max_iterations {
            atomicStore(&ctlu[CU_FIRE_DONE], FIRE_MAX_ITERATIONS);
        } else if !(is_finite(red[0]) && is_finite(red2[0])) {
            atomicStore(&ctlu[CU_FIRE_DONE], FIRE_NONFINITE);
        }
    }
}

@compute @workgroup_size(WG)
fn fire_power(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= p.n || fire_done() {
        return;
    }
    rowsum[RW * i + ROW_POWER] = dot(force_of(i), v3(RS * i + 6u)) + dot(torque_of(i), angular_velocity(i));
}

// FireControl::on_power on the device.
@compute @workgroup_size(REDUCE_WG)
fn fire_control(@builtin(local_invocation_id) lid: vec3<u32>) {
    let t = lid.x;
    let stop = fire_done();
    reduce_rows(t, vec4<u32>(ROW_POWER, ROW_POWER, ROW_POWER, ROW_POWER), vec4<u32>(SUM, SUM, SUM, SUM), !stop);
    if t == 0u && !stop {
        let power = red[0];
        // the control's own count of earlier calls (FireControl::iteration)
        let control_i = atomicAdd(&ctlu[CU_FIRE_ITERATION], 1u);
        if power > 0.0lf {
            let n_pos = atomicAdd(&ctlu[CU_FIRE_N_POS], 1u) + 1u;
            atomicStore(&ctlu[CU_FIRE_N_NEG], 0u);
            if n_pos > p.n_delay {
                ctl[CTL_FIRE_DT] = min(ctl[CTL_FIRE_DT] * p.fire_f_inc, p.fire_dt_max);
                ctl[CTL_FIRE_ALPHA] *= p.fire_f_alpha;
            }
            atomicStore(&ctlu[CU_FIRE_ACTION], 0u);
        } else {
            atomicStore(&ctlu[CU_FIRE_N_POS], 0u);
            let n_neg = atomicAdd(&ctlu[CU_FIRE_N_NEG], 1u) + 1u;
            if n_neg > p.n_negative_max {
                atomicStore(&ctlu[CU_FIRE_DONE], FIRE_UPHILL);
                return;
            }
            if control_i >= p.n_delay && ctl[CTL_FIRE_DT] * p.fire_f_dec >= p.fire_dt_min {
                ctl[CTL_FIRE_DT] *= p.fire_f_dec;
                ctl[CTL_FIRE_ALPHA] = p.fire_alpha_start;
            }
            atomicStore(&ctlu[CU_FIRE_ACTION], 1u);
            atomicAdd(&ctlu[CU_FIRE_UPHILL], 1u);
        }
    }
}

// Backtrack if asked, then the Euler kick (spin about the axis removed), and the norms for the mixing.
@compute @workgroup_size(WG)
fn fire_kick(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= p.n || fire_done() {
        return;
    }
    let dt = ctl[CTL_FIRE_DT];
    let zero = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    if atomicLoad(&ctlu[CU_FIRE_ACTION]) == 1u {
        move_by(i, v3(RS * i + 6u) * (-0.5lf * dt), 0.0lf);
        rotate_axis(i, -0.5lf * dt);
        set_rod(RS * i + 6u, zero);
        set_rod(RS * i + 9u, zero);
    }
    let f = force_of(i);
    let tq = torque_of(i);
    let u = v3(RS * i + 6u) + f * (dt / props[5u * i + 2u]);
    let l = v3(RS * i + 9u) + tq * dt;
    let n = v3(RS * i + 3u);
    let lp = l - n * dot(l, n);
    set_rod(RS * i + 6u, u);
    set_rod(RS * i + 9u, lp);
    let o = RW * i;
    rowsum[o + ROW_V2] = norm2(u);
    rowsum[o + ROW_F2] = norm2(f);
    rowsum[o + ROW_L2] = norm2(lp);
    rowsum[o + ROW_T2] = norm2(tq);
}

@compute @workgroup_size(REDUCE_WG)
fn fire_mix(@builtin(local_invocation_id) lid: vec3<u32>) {
    let t = lid.x;
    let stop = fire_done();
    reduce_rows(t, vec4<u32>(ROW_V2, ROW_F2, ROW_L2, ROW_T2), vec4<u32>(SUM, SUM, SUM, SUM), !stop);
    if t == 0u && !stop {
        let alpha = ctl[CTL_FIRE_ALPHA];
        var mix_v = 0.0lf;
        if red2[0] > 0.0lf {
            mix_v = alpha * sqrt(red[0] / red2[0]);
        }
        var mix_l = 0.0lf;
        if red4[0] > 0.0lf {
            mix_l = alpha * sqrt(red3[0] / red4[0]);
        }
        ctl[CTL_MIX_V] = mix_v;
        ctl[CTL_MIX_L] = mix_l;
    }
}

@compute @workgroup_size(WG)
fn fire_move(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= p.n || fire_done() {
        return;
    }
    let dt = ctl[CTL_FIRE_DT];
    let alpha = ctl[CTL_FIRE_ALPHA];
    let u = v3(RS * i + 6u) * (1.0lf - alpha) + force_of(i) * ctl[CTL_MIX_V];
    set_rod(RS * i + 6u, u);
    set_rod(RS * i + 9u, v3(RS * i + 9u) * (1.0lf - alpha) + torque_of(i) * ctl[CTL_MIX_L]);
    move_by(i, u * dt, 0.0lf);
    rotate_axis(i, dt);
}
