// Forces (cpu/forces.rs): one thread per particle over its row, with the second half kick of a dynamics
// step; the totals of an evaluation and the energy budget; and an import's contacts (cpu/state_io.rs).

// A rod as the pair evaluation sees it; after an affine step (`TOTALS_AFFINE`) at rest, so that a spring
// advances by the shift's relative displacement of the contact points alone (cpu `advance_springs_affinely`).
fn body(i: u32) -> Body {
    var v = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    var w = v;
    let vel = velocity_at();
    if p.mode != TOTALS_AFFINE {
        v = v3(ROD_STRIDE * i + vel);
        if DAMPED {
            w = angular_velocity_from(i, vel + 3u);
        }
    }
    return Body(v3(ROD_STRIDE * i), v3(ROD_STRIDE * i + 3u), props[5u * i], props[5u * i + 1u], v, w);
}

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

fn set_slot3(o: u32, v: vec3<f64>) {
    slots[o] = v.x;
    slots[o + 1u] = v.y;
    slots[o + 2u] = v.z;
}

fn slot3(o: u32) -> vec3<f64> {
    return vec3<f64>(slots[o], slots[o + 1u], slots[o + 2u]);
}

fn slot_flags(slot: u32) -> u32 {
    return u32(slots[SLOT_STRIDE * slot + SLOT_FLAGS]);
}

fn record(slot: u32, r: PairResult) {
    let o = SLOT_STRIDE * slot;
    set_slot3(o + SLOT_FORCE, r.force);
    set_slot3(o + SLOT_TANGENTIAL, r.tangential_force);
    set_slot3(o + SLOT_TORQUE_I, r.torque_i);
    set_slot3(o + SLOT_TORQUE_J, r.torque_j);
    set_slot3(o + SLOT_SEPARATION, r.separation);
    slots[o + SLOT_OVERLAP] = r.overlap;
    slots[o + SLOT_FLAGS] = f64(select(0u, 1u, r.in_contact) + select(0u, 2u, r.sliding) + select(0u, 4u, r.is_end));
}

// One evaluation of every pair of a row: forces and torques, the row's sums, and (`p.record`) the
// canonical slots. In a dynamics step (`p.kick`) the pairs see the half step's velocities and the rod
// then takes its second half kick (no other thread reads the state's velocities in this pass).
@compute @workgroup_size(WG)
fn forces(@builtin(global_invocation_id) gid: vec3<u32>) {
    enter(gid.y);
    if gid.x >= p.n || halted() {
        return;
    }
    let i = rod_index(gid.x);
    let base = i * p.row_capacity;
    let c = min(count[i], p.row_capacity);
    var f = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    var t = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    var virial = 0.0lf;
    var viscous = 0.0lf;
    var coulomb = 0.0lf;
    var elastic = 0.0lf;
    var ratio = 0.0lf;
    var contacts = 0.0lf;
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
            contacts += 1.0lf;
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
            contacts += 1.0lf;
        }
    }
    for (var a = 0u; a < 3u; a++) {
        ft[6u * i + a] = f[a];
        ft[6u * i + 3u + a] = t[a];
    }
    let o = ROWSUM_STRIDE * i;
    rowsum[o + ROW_VIRIAL] = virial;
    rowsum[o + ROW_VISCOUS] = viscous;
    rowsum[o + ROW_COULOMB] = coulomb;
    rowsum[o + ROW_ELASTIC] = elastic;
    rowsum[o + ROW_RATIO] = ratio;
    rowsum[o + ROW_CONTACTS] = contacts;
    if p.kick != 0u {
        let b = ROD_STRIDE * i;
        set_rod(b + ROD_VELOCITY, v3(b + ROD_HALF_VELOCITY) + f * (p.half_dt / props[5u * i + 2u]));
        set_rod(b + ROD_VELOCITY + 3u, v3(b + ROD_HALF_VELOCITY + 3u) + t * p.half_dt);
    }
}

// Totals of one evaluation: the virial always (the next trapezoid starts from it); in a dynamics step
// (`TOTALS_STEP`) the energy budget, W -= (V_before + V) dgamma / 2 (trapezoid in strain), viscous += P dt,
// Coulomb += loss, and the step where backbones cross or the stress is not finite; after an affine step
// (`TOTALS_AFFINE`) the work and the Coulomb losses of the springs it advanced; in a frictional FIRE
// (`TOTALS_FIRE`) those losses alone; after a re-evaluation (`TOTALS_REFRESH`) nothing else.
@compute @workgroup_size(REDUCE_WG)
fn totals(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let t = lid.x;
    enter(wid.y);
    let stop = halted();
    reduce_rows(t, vec4<u32>(ROW_VIRIAL, ROW_VISCOUS, ROW_COULOMB, ROW_RATIO), vec4<u32>(SUM, SUM, SUM, MAX), !stop);
    if t == 0u && !stop {
        let virial = red[0];
        if p.mode == TOTALS_STEP || p.mode == TOTALS_AFFINE {
            scalars[sc(SCALAR_WORK)] -= 0.5lf * (scalars[sc(SCALAR_VIRIAL)] + virial) * p.dg;
        }
        scalars[sc(SCALAR_VIRIAL)] = virial;
        if p.mode == TOTALS_AFFINE || p.mode == TOTALS_FIRE {
            scalars[sc(SCALAR_COULOMB)] += red3[0];
        }
        if p.mode == TOTALS_STEP {
            scalars[sc(SCALAR_VISCOUS)] += red2[0] * p.dt;
            scalars[sc(SCALAR_COULOMB)] += red3[0];
            if red4[0] > 1.0lf || !is_finite(virial) {
                scalars[sc(SCALAR_UNSTABLE_RATIO)] = red4[0];
                atomicStore(&status[st(STATUS_UNSTABLE_STEP)], p.step + 1u);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------------
// an import (cpu/state_io.rs, `load_state`): the device has built its rows; each saved contact goes into
// its slots, then forces and torques are gathered from them and the virial summed, as an evaluation
// forms them.

// Entry e of the staging buffer (STAGED_* fields; the rods are this system's local indices).
fn staged(e: u32, field: u32) -> f64 {
    return staging[STAGED_STRIDE * e + field];
}

fn staged3(e: u32, field: u32) -> vec3<f64> {
    return vec3<f64>(staged(e, field), staged(e, field + 1u), staged(e, field + 2u));
}

// The geometry of a pair at rest (contact.rs, `contact_geometry`): separation, overlap, end contact;
// overlap <= 0 when apart.
struct Geometry {
    separation: vec3<f64>,
    overlap: f64,
    is_end: bool,
}

fn geometry(a: u32, b: u32) -> Geometry {
    let d = minimum_image(v3(ROD_STRIDE * a) - v3(ROD_STRIDE * b));
    let n_a = v3(ROD_STRIDE * a + 3u);
    let n_b = v3(ROD_STRIDE * b + 3u);
    let h_a = props[5u * a];
    let h_b = props[5u * b];
    let d_ab = 0.5lf * (props[5u * a + 1u] + props[5u * b + 1u]);
    let cp = closest_points(d, n_a, h_a, n_b, h_b);
    var reg = smooth_none();
    if cp.distance < d_ab {
        reg = near_parallel_distance(d, n_a, h_a, n_b, h_b, d_ab);
    }
    if reg.valid {
        return Geometry(d, d_ab - reg.distance, abs(reg.s_i) >= h_a || abs(reg.s_j) >= h_b);
    }
    return Geometry(d, d_ab - cp.distance, cp.is_end);
}

// One saved contact into the slots of both its rows: springs and reference overlaps in both (each row
// keeps its copy), the recorded evaluation in the canonical one. A contact that is not listed is counted
// (STATUS_MISPLACED): the host refuses the state.
@compute @workgroup_size(WG)
fn place_contacts(@builtin(global_invocation_id) gid: vec3<u32>) {
    enter(gid.y);
    let e = gid.x;
    if e >= p.contacts || p.live == 0u {
        return;
    }
    let a = rod_index(u32(staged(e, STAGED_I)));
    let b = rod_index(u32(staged(e, STAGED_J)));
    let ka = slot_in_row(a, b);
    let kb = slot_in_row(b, a);
    if ka == p.row_capacity || kb == p.row_capacity {
        atomicAdd(&status[st(STATUS_MISPLACED)], 1u);
        return;
    }
    let sa = a * p.row_capacity + ka;
    let sb = b * p.row_capacity + kb;
    if HISTORY {
        let xi = staged3(e, STAGED_SPRING);
        for (var c = 0u; c < 3u; c++) {
            springs[3u * sa + c] = xi[c];
            springs[3u * sb + c] = xi[c];
        }
    }
    if REFERENCE {
        refs[sa] = staged(e, STAGED_REFERENCE);
        refs[sb] = staged(e, STAGED_REFERENCE);
    }
    let o = SLOT_STRIDE * sa;
    let g = geometry(a, b);
    if staged(e, STAGED_IN_CONTACT) != 0.0lf && g.overlap > 0.0lf {
        set_slot3(o + SLOT_FORCE, staged3(e, STAGED_FORCE));
        set_slot3(o + SLOT_TANGENTIAL, staged3(e, STAGED_TANGENTIAL));
        set_slot3(o + SLOT_TORQUE_I, staged3(e, STAGED_TORQUE_I));
        set_slot3(o + SLOT_TORQUE_J, staged3(e, STAGED_TORQUE_J));
        set_slot3(o + SLOT_SEPARATION, g.separation);
        slots[o + SLOT_OVERLAP] = g.overlap;
        slots[o + SLOT_FLAGS] = f64(1u + select(0u, 2u, staged(e, STAGED_SLIDING) != 0.0lf) + select(0u, 4u, g.is_end));
    }
}

// Forces and torques of rod i from the recorded slots, in the order of `forces` (its own row, then the
// rows below it), its row's virial and contacts: what the evaluation that recorded them left.
@compute @workgroup_size(WG)
fn gather_slots(@builtin(global_invocation_id) gid: vec3<u32>) {
    enter(gid.y);
    if gid.x >= p.n || p.live == 0u {
        return;
    }
    let i = rod_index(gid.x);
    let base = i * p.row_capacity;
    let c = min(count[i], p.row_capacity);
    var f = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    var t = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    var virial = 0.0lf;
    var elastic = 0.0lf;
    var ratio = 0.0lf;
    var contacts = 0.0lf;
    for (var k = 0u; k < c; k++) {
        let s = base + k;
        let j = nbr[s];
        if j > i && (slot_flags(s) & 1u) != 0u {
            let force = slot3(SLOT_STRIDE * s + SLOT_FORCE);
            let overlap = slots[SLOT_STRIDE * s + SLOT_OVERLAP];
            f += force;
            t += slot3(SLOT_STRIDE * s + SLOT_TORQUE_I);
            virial += force.x * slots[SLOT_STRIDE * s + SLOT_SEPARATION + 1u];
            elastic += 0.5lf * p.k_n * overlap * overlap;
            ratio = max(ratio, overlap / (0.5lf * (props[5u * i + 1u] + props[5u * j + 1u])));
            contacts += 1.0lf;
        }
    }
    for (var k = 0u; k < c; k++) {
        let j = nbr[base + k];
        if j < i {
            let kj = slot_in_row(j, i);
            let s = j * p.row_capacity + kj;
            if kj < p.row_capacity && (slot_flags(s) & 1u) != 0u {
                f -= slot3(SLOT_STRIDE * s + SLOT_FORCE);
                t += slot3(SLOT_STRIDE * s + SLOT_TORQUE_J);
                contacts += 1.0lf;
            }
        }
    }
    for (var a = 0u; a < 3u; a++) {
        ft[6u * i + a] = f[a];
        ft[6u * i + 3u + a] = t[a];
    }
    let o = ROWSUM_STRIDE * i;
    rowsum[o + ROW_VIRIAL] = virial;
    rowsum[o + ROW_VISCOUS] = 0.0lf;
    rowsum[o + ROW_COULOMB] = 0.0lf;
    rowsum[o + ROW_ELASTIC] = elastic;
    rowsum[o + ROW_RATIO] = ratio;
    rowsum[o + ROW_CONTACTS] = contacts;
}
