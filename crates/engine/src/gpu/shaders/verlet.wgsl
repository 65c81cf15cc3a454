// Velocity Verlet (cpu/mod.rs, `verlet_step`): the half kick and the drift before the force evaluation
// (the second half kick is the force pass's own, forces.wgsl); the affine step of the quasistatic
// protocol (`apply_affine_strain`); and the rest a minimisation starts and ends from.

// Half kick of the state's velocities into the half step's, then the drift with them: the centres by
// u dt plus the affine shift, the axes about w(L). Skipped for a step resumed after a row overflow (its
// drift was done). Its first thread clears the build's indirect arguments for this step's schedule.
@compute @workgroup_size(WG)
fn kick_drift(@builtin(global_invocation_id) gid: vec3<u32>) {
    clear_indirect_by(gid);
    enter(gid.y);
    if gid.x >= p.n || halted() || p.resume != 0u {
        return;
    }
    let i = rod_index(gid.x);
    let m = props[5u * i + 2u];
    let b = ROD_STRIDE * i;
    let u = v3(b + ROD_VELOCITY) + force_of(i) * (p.half_dt / m);
    set_rod(b + ROD_HALF_VELOCITY, u);
    set_rod(b + ROD_HALF_VELOCITY + 3u, v3(b + ROD_VELOCITY + 3u) + torque_of(i) * p.half_dt);
    var affine = 0.0lf;
    if SHEAR {
        affine = p.dg;
    }
    move_by(i, u * p.dt, affine);
    rotate_axis(i, p.dt, ROD_HALF_VELOCITY + 3u);
}

// Shift every centre affinely by dgamma y along x into the box of the new strain (apply_affine_strain);
// not again when a row overflow resumes the step. Clears the indirect arguments for the schedule after it.
@compute @workgroup_size(WG)
fn affine_shift(@builtin(global_invocation_id) gid: vec3<u32>) {
    clear_indirect_by(gid);
    enter(gid.y);
    if gid.x >= p.n || p.live == 0u || p.resume != 0u {
        return;
    }
    let i = rod_index(gid.x);
    var x = v3(ROD_STRIDE * i);
    x.x += p.dg * x.y;
    place(i, x);
}

// Zero velocities and angular momenta (a minimisation starts and ends at rest). Clears the indirect
// arguments, for a forced rebuild after it.
@compute @workgroup_size(WG)
fn to_rest(@builtin(global_invocation_id) gid: vec3<u32>) {
    clear_indirect_by(gid);
    enter(gid.y);
    if gid.x >= p.n || p.live == 0u {
        return;
    }
    let b = ROD_STRIDE * rod_index(gid.x);
    let zero = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    set_rod(b + ROD_VELOCITY, zero);
    set_rod(b + ROD_VELOCITY + 3u, zero);
}
