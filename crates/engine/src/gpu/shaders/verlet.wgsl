// Velocity Verlet (cpu/mod.rs, `verlet_step`): the half kick and drift before the force evaluation, and
// the half kick after it.

@compute @workgroup_size(WG)
fn kick_drift(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= p.n || halted() {
        return;
    }
    let m = props[5u * i + 2u];
    let u = v3(ROD_STRIDE * i + 6u) + force_of(i) * (p.half_dt / m);
    set_rod(ROD_STRIDE * i + 6u, u);
    set_rod(ROD_STRIDE * i + 9u, v3(ROD_STRIDE * i + 9u) + torque_of(i) * p.half_dt);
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
    set_rod(ROD_STRIDE * i + 6u, v3(ROD_STRIDE * i + 6u) + force_of(i) * (p.half_dt / m));
    set_rod(ROD_STRIDE * i + 9u, v3(ROD_STRIDE * i + 9u) + torque_of(i) * p.half_dt);
}
