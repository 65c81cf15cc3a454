// FIRE 2.0 (crate::fire, cpu/minimise.rs); the control lives in the system's scalars and status words,
// and every kernel is a no-op once the system has stopped (STATUS_FIRE_DONE, or a row overflow), so the
// host can submit iterations in chunks and read back rarely. The velocities are the state's (ROD_VELOCITY).

fn fire_done() -> bool {
    return halted();
}

fn trace_at() -> u32 {
    return sys * p.trace_stride;
}

// Residuals, the energy trace, and the stopping tests at the top of an iteration.
@compute @workgroup_size(REDUCE_WG)
fn fire_check(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let t = lid.x;
    enter(wid.y);
    let stop = fire_done();
    var mf = 0.0lf;
    var mt = 0.0lf;
    var e = 0.0lf;
    for (var l = t; l < select(p.n, 0u, stop); l += REDUCE_WG) {
        let i = rod_index(l);
        mf = max(mf, norm(force_of(i)));
        let h = props[5u * i];
        if h > 0.0lf {
            mt = max(mt, norm(torque_of(i)) / h);
        }
        e += rowsum[ROWSUM_STRIDE * i + ROW_ELASTIC];
    }
    red[t] = mf;
    red2[t] = mt;
    red3[t] = e;
    red4[t] = 0.0lf;
    workgroupBarrier();
    tree(t, vec4<u32>(MAX, MAX, SUM, SUM));
    if t == 0u && !stop {
        let iteration = atomicLoad(&status[st(STATUS_FIRE_ITERATION)]);
        scalars[sc(SCALAR_MAX_FORCE)] = red[0];
        scalars[sc(SCALAR_MAX_TORQUE)] = red2[0];
        scalars[sc(SCALAR_ENERGY)] = red3[0];
        if p.trace_every > 0u && iteration % p.trace_every == 0u {
            let k = iteration / p.trace_every;
            trace[trace_at() + 2u * k] = f64(iteration);
            trace[trace_at() + 2u * k + 1u] = red3[0];
            atomicStore(&status[st(STATUS_TRACE_LEN)], k + 1u);
        }
        if red[0] < p.fire_tol && red2[0] < p.fire_tol {
            atomicStore(&status[st(STATUS_FIRE_DONE)], FIRE_CONVERGED);
        } else if iteration >= p.max_iterations {
            atomicStore(&status[st(STATUS_FIRE_DONE)], FIRE_MAX_ITERATIONS);
        } else if !(is_finite(red[0]) && is_finite(red2[0])) {
            atomicStore(&status[st(STATUS_FIRE_DONE)], FIRE_NONFINITE);
        } else if stalled(iteration, red3[0], max(red[0], red2[0])) {
            atomicStore(&status[st(STATUS_FIRE_DONE)], FIRE_STALLED);
        }
    }
}

// StallWatch::stalled (crate::fire): the best energy and residual at the last progress, and its
// iteration (set at iteration 0).
fn stalled(iteration: u32, energy: f64, residual: f64) -> bool {
    let best_e = scalars[sc(SCALAR_STALL_ENERGY)];
    let best_r = scalars[sc(SCALAR_STALL_RESIDUAL)];
    let first = iteration == 0u;
    let energy_fell = energy < best_e - p.fire_stall_energy * abs(best_e);
    let residual_fell = residual < best_r * (1.0lf - p.fire_stall_residual);
    if energy_fell || residual_fell || first {
        atomicStore(&status[st(STATUS_FIRE_STALL_SINCE)], iteration);
    }
    if energy_fell || first {
        scalars[sc(SCALAR_STALL_ENERGY)] = energy;
    }
    if residual_fell || first {
        scalars[sc(SCALAR_STALL_RESIDUAL)] = residual;
    }
    return p.stall_iterations > 0u && iteration - atomicLoad(&status[st(STATUS_FIRE_STALL_SINCE)]) >= p.stall_iterations;
}

@compute @workgroup_size(WG)
fn fire_power(@builtin(global_invocation_id) gid: vec3<u32>) {
    enter(gid.y);
    if gid.x >= p.n || fire_done() {
        return;
    }
    let i = rod_index(gid.x);
    rowsum[ROWSUM_STRIDE * i + ROW_POWER] = dot(force_of(i), v3(ROD_STRIDE * i + 6u)) + dot(torque_of(i), angular_velocity(i));
}

// FireControl::on_power on the device.
@compute @workgroup_size(REDUCE_WG)
fn fire_control(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let t = lid.x;
    enter(wid.y);
    let stop = fire_done();
    reduce_rows(t, vec4<u32>(ROW_POWER, ROW_POWER, ROW_POWER, ROW_POWER), vec4<u32>(SUM, SUM, SUM, SUM), !stop);
    if t == 0u && !stop {
        let power = red[0];
        // the control's own count of earlier calls (FireControl::iteration)
        let control_i = atomicAdd(&status[st(STATUS_FIRE_ITERATION)], 1u);
        if power > 0.0lf {
            let n_pos = atomicAdd(&status[st(STATUS_FIRE_N_POS)], 1u) + 1u;
            atomicStore(&status[st(STATUS_FIRE_N_NEG)], 0u);
            if n_pos > p.n_delay {
                scalars[sc(SCALAR_FIRE_DT)] = min(scalars[sc(SCALAR_FIRE_DT)] * p.fire_f_inc, p.fire_dt_max);
                scalars[sc(SCALAR_FIRE_ALPHA)] *= p.fire_f_alpha;
            }
            atomicStore(&status[st(STATUS_FIRE_ACTION)], 0u);
        } else {
            atomicStore(&status[st(STATUS_FIRE_N_POS)], 0u);
            let n_neg = atomicAdd(&status[st(STATUS_FIRE_N_NEG)], 1u) + 1u;
            if n_neg > p.n_negative_max {
                atomicStore(&status[st(STATUS_FIRE_DONE)], FIRE_UPHILL);
                return;
            }
            if control_i >= p.n_delay {
                if scalars[sc(SCALAR_FIRE_DT)] * p.fire_f_dec >= p.fire_dt_min {
                    scalars[sc(SCALAR_FIRE_DT)] *= p.fire_f_dec;
                }
                scalars[sc(SCALAR_FIRE_ALPHA)] = p.fire_alpha_start;
            }
            atomicStore(&status[st(STATUS_FIRE_ACTION)], 1u);
            atomicAdd(&status[st(STATUS_FIRE_UPHILL)], 1u);
        }
    }
}

// A frictional FIRE's back-step (cpu `fire_backtrack` with springs), in its own block (`p.fire_backstep`:
// a no-op unless the control asked for one): half a step back along the velocities, which are then
// reversed and halved, so that the evaluation that follows (over FIRE's step) advances every spring by
// the back-step's relative displacement of the contact points; `fire_kick` then zeroes them.
@compute @workgroup_size(WG)
fn fire_backstep(@builtin(global_invocation_id) gid: vec3<u32>) {
    clear_indirect_by(gid);
    enter(gid.y);
    if gid.x >= p.n || fire_done() {
        return;
    }
    let i = rod_index(gid.x);
    let dt = scalars[sc(SCALAR_FIRE_DT)];
    move_by(i, v3(ROD_STRIDE * i + 6u) * (-0.5lf * dt), 0.0lf);
    rotate_axis(i, -0.5lf * dt, ROD_VELOCITY + 3u);
    set_rod(ROD_STRIDE * i + 6u, v3(ROD_STRIDE * i + 6u) * -0.5lf);
    set_rod(ROD_STRIDE * i + 9u, v3(ROD_STRIDE * i + 9u) * -0.5lf);
    if gid.x == 0u {
        atomicStore(&status[st(STATUS_FIRE_BACKSTEP)], 1u);
    }
}

// Backtrack if asked (a frictional FIRE has moved back in `fire_backstep`: only the velocities are zeroed
// here), then the Euler kick (spin about the axis removed, unless frictional), and the norms for the mixing.
@compute @workgroup_size(WG)
fn fire_kick(@builtin(global_invocation_id) gid: vec3<u32>) {
    enter(gid.y);
    if gid.x >= p.n || fire_done() {
        return;
    }
    let i = rod_index(gid.x);
    let dt = scalars[sc(SCALAR_FIRE_DT)];
    let zero = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    let friction = p.fire_friction != 0u;
    if atomicLoad(&status[st(STATUS_FIRE_ACTION)]) == 1u {
        if !friction {
            move_by(i, v3(ROD_STRIDE * i + 6u) * (-0.5lf * dt), 0.0lf);
            rotate_axis(i, -0.5lf * dt, ROD_VELOCITY + 3u);
        }
        set_rod(ROD_STRIDE * i + 6u, zero);
        set_rod(ROD_STRIDE * i + 9u, zero);
    }
    if friction && gid.x == 0u {
        atomicStore(&status[st(STATUS_FIRE_BACKSTEP)], 0u);
    }
    let f = force_of(i);
    let tq = torque_of(i);
    let u = v3(ROD_STRIDE * i + 6u) + f * (dt / props[5u * i + 2u]);
    // FIRE's inertia: the rods' own times p.fire_rotational_inertia, carried as a torque kick divided by it
    let l = v3(ROD_STRIDE * i + 9u) + tq * (dt / p.fire_rotational_inertia);
    let n = v3(ROD_STRIDE * i + 3u);
    // with springs the spin about the axis moves the contact points on the surface: kept (cpu `spin`)
    var lp = l - n * dot(l, n);
    if friction {
        lp = l;
    }
    set_rod(ROD_STRIDE * i + 6u, u);
    set_rod(ROD_STRIDE * i + 9u, lp);
    let o = ROWSUM_STRIDE * i;
    rowsum[o + ROW_V2] = norm2(u);
    rowsum[o + ROW_F2] = norm2(f);
    rowsum[o + ROW_L2] = norm2(lp);
    rowsum[o + ROW_T2] = norm2(tq);
}

@compute @workgroup_size(REDUCE_WG)
fn fire_mix(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let t = lid.x;
    enter(wid.y);
    let stop = fire_done();
    reduce_rows(t, vec4<u32>(ROW_V2, ROW_F2, ROW_L2, ROW_T2), vec4<u32>(SUM, SUM, SUM, SUM), !stop);
    if t == 0u && !stop {
        let alpha = scalars[sc(SCALAR_FIRE_ALPHA)];
        var mix_v = 0.0lf;
        if red2[0] > 0.0lf {
            mix_v = alpha * sqrt(red[0] / red2[0]);
        }
        var mix_l = 0.0lf;
        if red4[0] > 0.0lf {
            mix_l = alpha * sqrt(red3[0] / red4[0]);
        }
        scalars[sc(SCALAR_MIX_V)] = mix_v;
        scalars[sc(SCALAR_MIX_L)] = mix_l;
    }
}

@compute @workgroup_size(WG)
fn fire_move(@builtin(global_invocation_id) gid: vec3<u32>) {
    clear_indirect_by(gid);
    enter(gid.y);
    if gid.x >= p.n || fire_done() {
        return;
    }
    let i = rod_index(gid.x);
    let dt = scalars[sc(SCALAR_FIRE_DT)];
    let alpha = scalars[sc(SCALAR_FIRE_ALPHA)];
    let u = v3(ROD_STRIDE * i + 6u) * (1.0lf - alpha) + force_of(i) * scalars[sc(SCALAR_MIX_V)];
    set_rod(ROD_STRIDE * i + 6u, u);
    set_rod(ROD_STRIDE * i + 9u, v3(ROD_STRIDE * i + 9u) * (1.0lf - alpha) + torque_of(i) * scalars[sc(SCALAR_MIX_L)]);
    move_by(i, u * dt, 0.0lf);
    rotate_axis(i, dt, ROD_VELOCITY + 3u);
}
