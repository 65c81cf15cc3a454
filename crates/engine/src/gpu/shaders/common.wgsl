// What every kernel of the GPU backend shares: the batch of systems and the entry of a kernel, the data
// layout, the rod accessors, the rotation and the wrap of a move, and the fixed-order reductions. The
// kernels are in verlet.wgsl (the kicks and the drift, the affine step), neighbour.wgsl (the rebuild rule
// and the sub-segment build), forces.wgsl (the pair pass, totals, the energy budget, an import's
// contacts), observe.wgsl (the observables of a sample) and minimise.wgsl (FIRE 2.0); contact.wgsl is
// the pair law. They are concatenated after the generated prelude (gpu/kernels.rs), which declares the
// constants, `Params` and bind group 0 from gpu/layout.rs.
//
// A batch holds `p.systems` systems of `p.n` rods each, one after the other in every buffer. Kernels run
// with `y` the system (the workgroup's `y` for the one-workgroup-per-system reductions), and `enter`
// loads the system's uniform block (`params[sys]`, at this step's dynamic offset) into `p` and its law's
// terms into DAMPED, SPRING, CAP (contact.wgsl), SHEAR, HISTORY, REFERENCE. Rod indices are global
// (`sys * p.n + local`), and rows list global indices.
//
// Layout (all f64 unless said; `i` a rod, `s = i * p.row_capacity + k` a slot of i's row):
//   props[5 i + ...]                half length, diameter, mass, I_par, I_perp
//   rod[ROD_STRIDE i + ...]         position 0..3, axis 3..6, velocity 6..9, angular momentum 9..12,
//                                   drift since the last build 12..15, axis at the last build 15..18,
//                                   the velocity and angular momentum of the half step 18..21, 21..24
//   ft[6 i + ...]                   force 0..3, torque 3..6
//   y_images[i] (i32)               y faces crossed (unwrapped Y = y + y_images Ly)
//   rows: nbr[s] (u32, all partners j != i, ascending), count[i]; springs[3 s]; refs[s] (-1: none)
//   rowsum[ROWSUM_STRIDE i + ...]   the row's sums over its partners j > i (see ROW_*), and FIRE partials
//   slots[SLOT_STRIDE s + ...]      the last recorded evaluation of the pair of s, in its canonical slot (the
//                                   row of the lower index): force, tangential force, torque_i, torque_j,
//                                   separation, overlap, flags (1 in contact, 2 sliding, 4 end)
//   obs[OBS_STRIDE i + ...]         rod i's share of the observables (see OBS_*), reduced by observe_totals
//   ref_y[i]                        unwrapped Y at the reference point
//   scalars[SCALAR_LEN sys + ...]   the system's scalars (SCALAR_*): integrals, FIRE control, observables
//   status[STATUS_LEN sys + ...]    the system's u32 status words (STATUS_*), read back at the end of a call
//   cell_atomics, cells, subs       the sub-segment cell list of the O(N) build (neighbour.wgsl), one
//                                   region per system
//   staging                         an import's contacts (forces.wgsl, place_contacts)
//
// Every pair is evaluated in canonical order (lower index first) by both of its particles, so both see
// bit-identical numbers, and each particle sums its partners j > i first, then j < i, both ascending: the
// order of the CPU reference. Reductions over particles use one workgroup per system and a fixed tree.

// The build's indirect dispatch arguments: a group of their own (a buffer may not be written and read as
// indirect arguments within one dispatch). x of [per rod | per scan block]; y (the systems) and z are
// set at creation.
@group(1) @binding(0) var<storage, read_write> indirect: array<atomic<u32>>;

var<private> sys: u32;
var<private> p: Params;
var<private> DAMPED: bool;
var<private> SPRING: bool;
var<private> CAP: bool;
var<private> SHEAR: bool;
var<private> HISTORY: bool;
var<private> REFERENCE: bool;

// Every kernel starts here, with its system.
fn enter(s: u32) {
    sys = s;
    p = params[s];
    DAMPED = p.damped != 0u;
    HISTORY = p.history != 0u;
    SPRING = p.spring != 0u && HISTORY;
    CAP = p.cap != 0u;
    SHEAR = p.shear != 0u;
    REFERENCE = p.reference != 0u;
    // a frictional FIRE: the springs advance over FIRE's step, which the control keeps on the device
    if p.fire_friction != 0u {
        p.spring_dt = scalars[sc(SCALAR_FIRE_DT)];
    }
}

// The global index of local rod `local` of this system.
fn rod_index(local: u32) -> u32 {
    return sys * p.n + local;
}

// This system's scalar and status word `k`.
fn sc(k: u32) -> u32 {
    return sys * SCALAR_LEN + k;
}

fn st(k: u32) -> u32 {
    return sys * STATUS_LEN + k;
}

// Clear the x of both sets of the build's indirect arguments (the first thread of a kernel that runs before
// every `schedule_rebuild`, whatever systems are active).
fn clear_indirect_by(gid: vec3<u32>) {
    if gid.x == 0u && gid.y == 0u {
        atomicStore(&indirect[0], 0u);
        atomicStore(&indirect[3], 0u);
    }
}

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

// Where the velocities a pass reads are: the half step's in a dynamics step (`p.kick`), else the state's.
fn velocity_at() -> u32 {
    return select(ROD_VELOCITY, ROD_HALF_VELOCITY, p.kick != 0u);
}

// Whether this system's kernels are no-ops: it sits out, has failed, stopped or overflowed, or this is a
// frictional FIRE's back-step block (`p.fire_backstep`) in an iteration that takes no back-step.
fn halted() -> bool {
    return p.live == 0u || atomicLoad(&status[st(STATUS_UNSTABLE_STEP)]) != 0u || atomicLoad(&status[st(STATUS_FIRE_DONE)]) != 0u
        || atomicLoad(&status[st(STATUS_OVERFLOW_STEP)]) != 0u
        || (p.fire_backstep != 0u && atomicLoad(&status[st(STATUS_FIRE_ACTION)]) != 1u);
}

// w = L_par / I_par + L_perp / I_perp, with L at `at` (ROD_VELOCITY + 3 or ROD_HALF_VELOCITY + 3)
fn angular_velocity_from(i: u32, at: u32) -> vec3<f64> {
    let l = v3(ROD_STRIDE * i + at);
    let n = v3(ROD_STRIDE * i + 3u);
    let l_par = n * dot(l, n);
    return l_par / props[5u * i + 3u] + (l - l_par) / props[5u * i + 4u];
}

// w of the state's angular momentum.
fn angular_velocity(i: u32) -> vec3<f64> {
    return angular_velocity_from(i, ROD_VELOCITY + 3u);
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

// Turn the axis about w by |w| dt (cpu::rotate_axis), w from the angular momentum at `at`.
fn rotate_axis(i: u32, dt: f64, at: u32) {
    let w = angular_velocity_from(i, at);
    let wn = norm(w);
    if wn > 0.0lf {
        let k = w / wn;
        let n = v3(ROD_STRIDE * i + 3u);
        let cs = sin_cos(wn * dt);
        let rotated = n * cs.y + cross(k, n) * cs.x + k * (dot(k, n) * (1.0lf - cs.y));
        set_rod(ROD_STRIDE * i + 3u, normalized(rotated));
    }
}

// A position brought into the box (LeesEdwardsBox::wrap): crossing a y face shifts x by -+offset; `ky`
// counts the y faces crossed.
struct Wrapped {
    position: vec3<f64>,
    ky: f64,
}

fn wrapped(p_in: vec3<f64>) -> Wrapped {
    var x = p_in;
    let ky = floor(x.y / p.ly);
    x.y -= ky * p.ly;
    x.x -= ky * p.offset;
    x.x -= floor(x.x / p.lx) * p.lx;
    x.z -= floor(x.z / p.lz) * p.lz;
    // floor can leave exactly L after rounding of a tiny negative number
    if x.x >= p.lx {
        x.x -= p.lx;
    }
    if x.y >= p.ly {
        x.y -= p.ly;
    }
    if x.z >= p.lz {
        x.z -= p.lz;
    }
    return Wrapped(x, ky);
}

// Put rod i at `x` wrapped into the box of this step, counting the y faces crossed.
fn place(i: u32, x: vec3<f64>) {
    let w = wrapped(x);
    set_rod(ROD_STRIDE * i, w.position);
    y_images[i] += i32(w.ky);
}

// Move i by `step` (peculiar), plus the affine shear shift, and wrap into the box of this step.
fn move_by(i: u32, step: vec3<f64>, affine: f64) {
    let old = v3(ROD_STRIDE * i);
    var x = old + step;
    x.x += affine * old.y;
    set_rod(ROD_STRIDE * i + 12u, v3(ROD_STRIDE * i + 12u) + step);
    place(i, x);
}

// The slot of partner `j` in row `i` (rows are ascending), or `p.row_capacity` if it is not listed.
fn slot_in_row(i: u32, j: u32) -> u32 {
    var lo = 0u;
    var hi = min(count[i], p.row_capacity);
    while lo < hi {
        let mid = (lo + hi) / 2u;
        if nbr[i * p.row_capacity + mid] < j {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    if lo < min(count[i], p.row_capacity) && nbr[i * p.row_capacity + lo] == j {
        return lo;
    }
    return p.row_capacity;
}

// ---------------------------------------------------------------------------------------------------
// fixed-order reductions over a system's particles (one workgroup per system)

const SUM: u32 = 0u;
const MAX: u32 = 1u;

fn combine(a: f64, b: f64, op: u32) -> f64 {
    if op == MAX {
        return max(a, b);
    }
    return a + b;
}

// Sums or maxima (ops) over this system's particles of four fields of `rowsum` (`obs`: false) or `obs`
// (true) into red..red4[0], in a fixed order: each thread takes particles t, t + REDUCE_WG, ..., then
// `tree`. Nothing is read when `live` is false.
fn reduce_fields(t: u32, fields: vec4<u32>, ops: vec4<u32>, live: bool, from_obs: bool) {
    var acc = vec4<f64>(0.0lf, 0.0lf, 0.0lf, 0.0lf);
    for (var l = t; l < select(0u, p.n, live); l += REDUCE_WG) {
        let i = rod_index(l);
        for (var k = 0u; k < 4u; k++) {
            var v: f64;
            if from_obs {
                v = obs[OBS_STRIDE * i + fields[k]];
            } else {
                v = rowsum[ROWSUM_STRIDE * i + fields[k]];
            }
            acc[k] = combine(acc[k], v, ops[k]);
        }
    }
    red[t] = acc.x;
    red2[t] = acc.y;
    red3[t] = acc.z;
    red4[t] = acc.w;
    workgroupBarrier();
    tree(t, ops);
}

fn reduce_rows(t: u32, fields: vec4<u32>, ops: vec4<u32>, live: bool) {
    reduce_fields(t, fields, ops, live, false);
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
