// Forces (cpu/forces.rs): one thread per particle over its row; the totals of a step and its energy budget.

fn body(i: u32) -> Body {
    var w = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    if DAMPED {
        w = angular_velocity(i);
    }
    return Body(v3(ROD_STRIDE * i), v3(ROD_STRIDE * i + 3u), props[5u * i], props[5u * i + 1u], v3(ROD_STRIDE * i + 6u), w);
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

fn record(slot: u32, r: PairResult) {
    let o = SLOT_STRIDE * slot;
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
    let base = i * p.row_capacity;
    let c = min(count[i], p.row_capacity);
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
    let o = ROWSUM_STRIDE * i;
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
    let base = i * p.row_capacity;
    var virial = 0.0lf;
    for (var k = 0u; k < min(count[i], p.row_capacity); k++) {
        let j = nbr[base + k];
        let s = base + k;
        if j > i && (u32(slots[SLOT_STRIDE * s + 12u]) & 1u) != 0u {
            let d = minimum_image(v3(ROD_STRIDE * i) - v3(ROD_STRIDE * j));
            virial += slots[SLOT_STRIDE * s] * d.y;
        }
    }
    let o = ROWSUM_STRIDE * i;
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
        scalars[SCALAR_WORK] -= 0.5lf * (scalars[SCALAR_VIRIAL] + virial) * p.dg;
        scalars[SCALAR_VIRIAL] = virial;
        scalars[SCALAR_VISCOUS] += red2[0] * p.dt;
        scalars[SCALAR_COULOMB] += red3[0];
        if red4[0] > 1.0lf || !is_finite(virial) {
            scalars[SCALAR_UNSTABLE_RATIO] = red4[0];
            atomicStore(&status[STATUS_UNSTABLE_STEP], p.step + 1u);
        }
    }
}
