// The observables of a sample (cpu/observe.rs) from the recorded slots of the last evaluation and the
// rods: each rod's share (`observe_rows`, into `obs`), then per system the fixed-order sums and maxima
// (`observe_totals`, into the system's scalars from SCALAR_OBSERVED), which is all a sample reads back.
// With `p.mark`, `observe_totals` also starts the energy budget there (mark_reference).

const NO_SLOT: u32 = 0xffffffffu;

// The canonical slot of the pair of entry k of row i (the row of the lower index).
fn canonical_slot(i: u32, k: u32) -> u32 {
    let j = nbr[i * p.row_capacity + k];
    if j > i {
        return i * p.row_capacity + k;
    }
    let kj = slot_in_row(j, i);
    if kj == p.row_capacity {
        return NO_SLOT;
    }
    return j * p.row_capacity + kj;
}

@compute @workgroup_size(WG)
fn observe_rows(@builtin(global_invocation_id) gid: vec3<u32>) {
    enter(gid.y);
    if gid.x >= p.n || p.live == 0u {
        return;
    }
    let i = rod_index(gid.x);
    let base = i * p.row_capacity;
    let c = min(count[i], p.row_capacity);
    var v: array<f64, OBS_STRIDE>;
    for (var f = 0u; f < OBS_STRIDE; f++) {
        v[f] = 0.0lf;
    }
    let per_volume = 1.0lf / p.volume;
    var end_rod = false;
    for (var k = 0u; k < c; k++) {
        let s = base + k;
        let j = nbr[s];
        if j < i {
            // an end contact with a rod below: this rod takes part in it too
            let cs = canonical_slot(i, k);
            if cs != NO_SLOT && (slot_flags(cs) & 5u) == 5u {
                end_rod = true;
            }
            continue;
        }
        if HISTORY {
            let xi = vec3<f64>(springs[3u * s], springs[3u * s + 1u], springs[3u * s + 2u]);
            v[OBS_SPRING_ENERGY_ALL] += 0.5lf * p.k_t * norm2(xi);
        }
        let flags = slot_flags(s);
        if (flags & 1u) == 0u {
            continue;
        }
        let o = SLOT_STRIDE * s;
        let force = slot3(o + SLOT_FORCE);
        let d = slot3(o + SLOT_SEPARATION);
        let overlap = slots[o + SLOT_OVERLAP];
        for (var a = 0u; a < 3u; a++) {
            for (var b = 0u; b < 3u; b++) {
                v[OBS_STRESS + 3u * a + b] += per_volume * (force[a] * d[b]);
            }
        }
        let fxy = per_volume * (force.x * d.y);
        v[OBS_TANGENTIAL_XY] += per_volume * (slots[o + SLOT_TANGENTIAL] * d.y);
        if (flags & 4u) != 0u {
            v[OBS_END_XY] += fxy;
            v[OBS_ENDS] += 1.0lf;
            end_rod = true;
        } else {
            v[OBS_SIDE_XY] += fxy;
        }
        v[OBS_CONTACTS] += 1.0lf;
        if (flags & 2u) != 0u {
            v[OBS_SLIDING] += 1.0lf;
        }
        v[OBS_OVERLAP2] += overlap * overlap;
        v[OBS_NORMAL_FORCE] += sqrt(norm2(force - slot3(o + SLOT_TANGENTIAL)));
        v[OBS_NORMAL_ENERGY] += 0.5lf * p.k_n * overlap * overlap;
        v[OBS_RATIO] = max(v[OBS_RATIO], overlap / (0.5lf * (props[5u * i + 1u] + props[5u * j + 1u])));
        if HISTORY {
            let xi = vec3<f64>(springs[3u * s], springs[3u * s + 1u], springs[3u * s + 2u]);
            v[OBS_SPRING2] += norm2(xi);
            v[OBS_TANGENTIAL_ENERGY] += 0.5lf * p.k_t * norm2(xi);
        }
        if REFERENCE && refs[s] >= 0.0lf {
            v[OBS_REFERENCE_REMAINING] += 1.0lf;
            v[OBS_REFERENCE_CHANGE2] += (overlap - refs[s]) * (overlap - refs[s]);
        }
    }
    if end_rod {
        v[OBS_END_RODS] = 1.0lf;
    }
    // the rod's own motion
    let m = props[5u * i + 2u];
    let u = v3(ROD_STRIDE * i + ROD_VELOCITY);
    let l = v3(ROD_STRIDE * i + ROD_VELOCITY + 3u);
    for (var a = 0u; a < 3u; a++) {
        for (var b = 0u; b < 3u; b++) {
            v[OBS_KINETIC_STRESS + 3u * a + b] = (m / p.volume) * (u[a] * u[b]);
        }
        v[OBS_MOMENTUM + a] = u[a] * m;
    }
    v[OBS_KINETIC_TRANSLATIONAL] = 0.5lf * m * norm2(u);
    v[OBS_KINETIC_ROTATIONAL] = 0.5lf * dot(l, angular_velocity(i));
    if p.reference_y != 0u {
        let y = rod[ROD_STRIDE * i + 1u] + f64(y_images[i]) * p.ly;
        v[OBS_NONAFFINE_Y2] = (y - ref_y[i]) * (y - ref_y[i]);
    }
    for (var f = 0u; f < OBS_STRIDE; f++) {
        obs[OBS_STRIDE * i + f] = v[f];
    }
}

// Sums over the system's rods of each OBS_ field (the maximum for OBS_RATIO), four at a
// time, into the system's scalars at SCALAR_OBSERVED + field.
@compute @workgroup_size(REDUCE_WG)
fn observe_totals(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let t = lid.x;
    enter(wid.y);
    let live = p.live != 0u;
    for (var g = 0u; g < OBS_STRIDE; g += 4u) {
        let fields = vec4<u32>(g, g + 1u, g + 2u, g + 3u);
        var ops = vec4<u32>(SUM, SUM, SUM, SUM);
        for (var k = 0u; k < 4u; k++) {
            if fields[k] == OBS_RATIO {
                ops[k] = MAX;
            }
        }
        reduce_fields(t, fields, ops, live, true);
        if t == 0u && live {
            scalars[sc(SCALAR_OBSERVED + g)] = red[0];
            scalars[sc(SCALAR_OBSERVED + g + 1u)] = red2[0];
            scalars[sc(SCALAR_OBSERVED + g + 2u)] = red3[0];
            scalars[sc(SCALAR_OBSERVED + g + 3u)] = red4[0];
        }
        workgroupBarrier();
    }
    if t == 0u && live && p.mark != 0u {
        let o = SCALAR_OBSERVED;
        scalars[sc(SCALAR_REFERENCE_POTENTIAL)] = scalars[sc(o + OBS_NORMAL_ENERGY)] + scalars[sc(o + OBS_SPRING_ENERGY_ALL)];
        scalars[sc(SCALAR_REFERENCE_KINETIC)] = scalars[sc(o + OBS_KINETIC_TRANSLATIONAL)] + scalars[sc(o + OBS_KINETIC_ROTATIONAL)];
        scalars[sc(SCALAR_WORK)] = 0.0lf;
        scalars[sc(SCALAR_VISCOUS)] = 0.0lf;
        scalars[sc(SCALAR_COULOMB)] = 0.0lf;
    }
}

// mark_reference: every pair in contact keeps its overlap as the reference (both rows' copies), and every
// rod its unwrapped Y.
@compute @workgroup_size(WG)
fn mark_rows(@builtin(global_invocation_id) gid: vec3<u32>) {
    enter(gid.y);
    if gid.x >= p.n || p.live == 0u {
        return;
    }
    let i = rod_index(gid.x);
    let base = i * p.row_capacity;
    for (var k = 0u; k < min(count[i], p.row_capacity); k++) {
        let cs = canonical_slot(i, k);
        var d0 = -1.0lf;
        if cs != NO_SLOT && (slot_flags(cs) & 1u) != 0u {
            d0 = slots[SLOT_STRIDE * cs + SLOT_OVERLAP];
        }
        refs[base + k] = d0;
    }
    ref_y[i] = rod[ROD_STRIDE * i + 1u] + f64(y_images[i]) * p.ly;
}
