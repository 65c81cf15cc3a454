// Pair geometry and the Cundall-Strack law in f64: a line-by-line port of `geometry/*.rs` and
// `contact.rs` (the CPU reference is the specification; keep the two in step).
//
// Needs from the prelude: `DAMPED`, `SPRING`, `CAP`, `SHEAR` (bool), the `Params` uniform `p`, and the
// constants `REGULARISATION`, `END_SMOOTHING`, `SIN2_FULL`, `SIN2_NONE`, `PARALLEL_TOLERANCE`, `CROSSING_TOLERANCE`.

fn norm2(v: vec3<f64>) -> f64 {
    return dot(v, v);
}

fn norm(v: vec3<f64>) -> f64 {
    return sqrt(dot(v, v));
}

fn normalized(v: vec3<f64>) -> vec3<f64> {
    return v / norm(v);
}

fn is_finite(x: f64) -> bool {
    return abs(x) <= 1.7976931348623157e308lf;
}

// Rust's `f64::round`: halves away from zero.
fn round_away(x: f64) -> f64 {
    let t = trunc(x);
    if abs(x - t) >= 0.5lf {
        return t + sign(x);
    }
    return t;
}

fn minimum_image(d_in: vec3<f64>) -> vec3<f64> {
    var d = d_in;
    let k = round_away(d.y / p.ly);
    d.y -= k * p.ly;
    d.x -= k * p.offset;
    d.x -= round_away(d.x / p.lx) * p.lx;
    d.z -= round_away(d.z / p.lz) * p.lz;
    return d;
}

// ---------------------------------------------------------------------------------------------------
// closest points of two backbones (geometry/closest_points_segment_segment.rs)

struct ClosestPoints {
    s_i: f64,
    s_j: f64,
    distance: f64,
    normal: vec3<f64>,
    is_end: bool,
}

fn crossing_normal(d: vec3<f64>, n_i: vec3<f64>, n_j: vec3<f64>) -> vec3<f64> {
    var c = cross(n_i, n_j);
    if norm2(c) < PARALLEL_TOLERANCE {
        var helper = vec3<f64>(0.0lf, 1.0lf, 0.0lf);
        if abs(n_i.x) < 0.9lf {
            helper = vec3<f64>(1.0lf, 0.0lf, 0.0lf);
        }
        c = cross(n_i, helper);
    }
    c = normalized(c);
    if dot(c, d) < 0.0lf {
        return -c;
    }
    return c;
}

fn closest_points(d: vec3<f64>, n_i: vec3<f64>, h_i: f64, n_j: vec3<f64>, h_j: f64) -> ClosestPoints {
    let b = dot(n_i, n_j);
    let di = dot(n_i, d);
    let dj = dot(n_j, d);
    let denom = 1.0lf - b * b;
    var s_i: f64;
    var s_j: f64;
    if denom > PARALLEL_TOLERANCE {
        let s = clamp((b * dj - di) / denom, -h_i, h_i);
        let t = dj + b * s;
        if t < -h_j || t > h_j {
            let tc = clamp(t, -h_j, h_j);
            s_i = clamp(b * tc - di, -h_i, h_i);
            s_j = tc;
        } else {
            s_i = s;
            s_j = t;
        }
    } else {
        let lo = -di - h_j;
        let hi = -di + h_j;
        let a0 = max(lo, -h_i);
        let a1 = min(hi, h_i);
        var s: f64;
        if a0 <= a1 {
            s = 0.5lf * (a0 + a1);
        } else if hi < -h_i {
            s = -h_i;
        } else {
            s = h_i;
        }
        let t = clamp(dj + b * s, -h_j, h_j);
        s_i = clamp(b * t - di, -h_i, h_i);
        s_j = t;
    }
    let separation = d + n_i * s_i - n_j * s_j;
    let distance = norm(separation);
    let scale = max(max(norm(d), h_i + h_j), 1.0lf);
    var normal: vec3<f64>;
    if distance > CROSSING_TOLERANCE * scale {
        normal = separation / distance;
    } else {
        normal = crossing_normal(d, n_i, n_j);
    }
    return ClosestPoints(s_i, s_j, distance, normal, abs(s_i) >= h_i || abs(s_j) >= h_j);
}

// ---------------------------------------------------------------------------------------------------
// the regularised near-parallel distance (geometry/near_parallel_distance.rs)

struct Gradient {
    d: vec3<f64>,
    phi_i: vec3<f64>,
    phi_j: vec3<f64>,
}

fn gradient_of_point(n_i: vec3<f64>, s: f64, n_j: vec3<f64>, t: f64, e: vec3<f64>) -> Gradient {
    return Gradient(e, cross(n_i * s, e), -cross(n_j * t, e));
}

fn g_scaled(g: Gradient, k: f64) -> Gradient {
    return Gradient(g.d * k, g.phi_i * k, g.phi_j * k);
}

fn g_plus(a: Gradient, b: Gradient) -> Gradient {
    return Gradient(a.d + b.d, a.phi_i + b.phi_i, a.phi_j + b.phi_j);
}

fn g_swapped(g: Gradient) -> Gradient {
    return Gradient(-g.d, g.phi_j, g.phi_i);
}

fn g_zero() -> Gradient {
    let z = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    return Gradient(z, z, z);
}

struct Smooth {
    valid: bool,
    distance: f64,
    s_i: f64,
    s_j: f64,
    normal: vec3<f64>,
    gradient: Gradient,
}

fn smooth_none() -> Smooth {
    let z = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    return Smooth(false, 0.0lf, 0.0lf, 0.0lf, z, g_zero());
}

struct PointToSegment {
    f: f64,
    t: f64,
    e: vec3<f64>,
    df: f64,
    d2f: f64,
}

fn point_to_segment(d: vec3<f64>, n_i: vec3<f64>, s: f64, n_j: vec3<f64>, h_j: f64) -> PointToSegment {
    let q = d + n_i * s;
    let t_free = dot(n_j, q);
    let t = clamp(t_free, -h_j, h_j);
    let sep = q - n_j * t;
    let f = norm(sep);
    var e = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    if f > 0.0lf {
        e = sep / f;
    }
    let df = dot(e, n_i);
    let b = dot(n_i, n_j);
    var curvature = 1.0lf;
    if abs(t_free) < h_j {
        curvature = 1.0lf - b * b;
    }
    var d2f = 0.0lf;
    if f > 0.0lf {
        d2f = max(curvature - df * df, 0.0lf) / f;
    }
    return PointToSegment(f, t, e, df, d2f);
}

fn exact_side(d: vec3<f64>, n_i: vec3<f64>, h_i: f64, n_j: vec3<f64>, h_j: f64) -> Smooth {
    let cp = closest_points(d, n_i, h_i, n_j, h_j);
    return Smooth(true, cp.distance, cp.s_i, cp.s_j, cp.normal, gradient_of_point(n_i, cp.s_i, n_j, cp.s_j, cp.normal));
}

// min(a, b) smoothed where |a - b| < w, and its derivative in a (near_parallel_distance.rs, smooth_min)
fn smooth_min(a: f64, b: f64, w: f64) -> vec2<f64> {
    let u = a - b;
    if u <= -w {
        return vec2<f64>(a, 1.0lf);
    }
    if u >= w {
        return vec2<f64>(b, 0.0lf);
    }
    return vec2<f64>(0.5lf * (a + b) - (w * w + u * u) / (4.0lf * w), 0.5lf - u / (2.0lf * w));
}

fn one_side(d: vec3<f64>, n_i: vec3<f64>, h_i: f64, n_j: vec3<f64>, h_j: f64, d_ij: f64) -> Smooth {
    let b = dot(n_i, n_j);
    let sin2 = 1.0lf - b * b;
    let u = (sin2 - SIN2_FULL) / (SIN2_NONE - SIN2_FULL);
    var step = 0.0lf;
    var dstep = 0.0lf;
    if u >= 1.0lf {
        step = 1.0lf;
    } else if u > 0.0lf {
        step = u * u * (3.0lf - 2.0lf * u);
        dstep = 6.0lf * u * (1.0lf - u);
    }
    let chi = 1.0lf - step;
    let dchi_db = dstep / (SIN2_NONE - SIN2_FULL) * 2.0lf * b;
    let grad_chi = Gradient(vec3<f64>(0.0lf, 0.0lf, 0.0lf), cross(n_i, n_j) * dchi_db, cross(n_j, n_i) * dchi_db);

    let di = dot(n_i, d);
    // the ends of j seen from i's axis
    let sa = b * (-h_j) - di;
    let ga = Gradient(-n_i, cross(n_i, n_j * (-h_j) - d), cross(n_j, n_i * (-h_j)));
    let sb = b * h_j - di;
    let gb = Gradient(-n_i, cross(n_i, n_j * h_j - d), cross(n_j, n_i * h_j));
    var j_lo_s = sa;
    var j_lo_g = ga;
    var j_hi_s = sb;
    var j_hi_g = gb;
    if !(sa <= sb) {
        j_lo_s = sb;
        j_lo_g = gb;
        j_hi_s = sa;
        j_hi_g = ga;
    }
    // lo = max(j_lo, -h_i), hi = min(j_hi, h_i), smoothed (smooth_min, near_parallel_distance.rs)
    let w = END_SMOOTHING * d_ij;
    let sm_lo = smooth_min(-j_lo_s, h_i, w);
    let lo = -sm_lo.x;
    let grad_lo = g_scaled(j_lo_g, sm_lo.y);
    let sm_hi = smooth_min(j_hi_s, h_i, w);
    let hi = sm_hi.x;
    let grad_hi = g_scaled(j_hi_g, sm_hi.y);
    let len = hi - lo;
    if !(len > 1e-9lf * d_ij) || chi == 0.0lf {
        return smooth_none();
    }
    let s_c = 0.5lf * (lo + hi);
    let grad_len = g_plus(grad_hi, g_scaled(grad_lo, -1.0lf));
    let grad_sc = g_scaled(g_plus(grad_hi, grad_lo), 0.5lf);

    let mid = point_to_segment(d, n_i, s_c, n_j, h_j);
    let delta_c = d_ij - mid.f;
    if !(delta_c > 0.0lf) || mid.f == 0.0lf {
        return smooth_none();
    }
    let grad_delta_c = g_scaled(g_plus(gradient_of_point(n_i, s_c, n_j, mid.t, mid.e), g_scaled(grad_sc, mid.df)), -1.0lf);
    let base = 2.0lf * REGULARISATION / (len * len);
    let kappa = chi * base * delta_c;
    let grad_kappa = g_plus(g_plus(g_scaled(grad_chi, base * delta_c), g_scaled(grad_delta_c, chi * base)), g_scaled(grad_len, -2.0lf * kappa / len));

    var a = -h_i;
    var z = h_i;
    var s_star: f64;
    let pa = point_to_segment(d, n_i, a, n_j, h_j);
    let pz = point_to_segment(d, n_i, z, n_j, h_j);
    if pa.df + kappa * (a - s_c) >= 0.0lf {
        s_star = a;
    } else if pz.df + kappa * (z - s_c) <= 0.0lf {
        s_star = z;
    } else {
        // root_in_bracket (near_parallel_distance.rs): Newton where it lands inside the bracket and is at
        // most half the step before last, else bisection (no Newton two-cycle, issue 22)
        var s = clamp(s_c, a, z);
        let tol = 1e-15lf * (1.0lf + h_i);
        var step_before = z - a;
        var step = step_before;
        for (var it = 0; it < 200; it++) {
            let q = point_to_segment(d, n_i, s, n_j, h_j);
            let g = q.df + kappa * (s - s_c);
            let h = q.d2f + kappa;
            if g == 0.0lf {
                break;
            }
            if g > 0.0lf {
                z = s;
            } else {
                a = s;
            }
            let newton = s - g / h;
            var next = 0.5lf * (a + z);
            if newton > a && newton < z && 2.0lf * abs(g / h) <= abs(step_before) {
                next = newton;
            }
            step_before = step;
            step = next - s;
            s = next;
            if abs(step) <= tol || z - a <= tol {
                break;
            }
        }
        s_star = s;
    }
    let q = point_to_segment(d, n_i, s_star, n_j, h_j);
    if q.f == 0.0lf {
        return smooth_none();
    }
    let offset = s_star - s_c;
    let distance = q.f + 0.5lf * kappa * offset * offset;
    let gradient = g_plus(g_plus(gradient_of_point(n_i, s_star, n_j, q.t, q.e), g_scaled(grad_kappa, 0.5lf * offset * offset)), g_scaled(grad_sc, -kappa * offset));
    return Smooth(true, distance, s_star, q.t, q.e, gradient);
}

fn near_parallel_distance(d: vec3<f64>, n_i: vec3<f64>, h_i: f64, n_j: vec3<f64>, h_j: f64, d_ij: f64) -> Smooth {
    let b = dot(n_i, n_j);
    if 1.0lf - b * b >= SIN2_NONE {
        return smooth_none();
    }
    let from_i = one_side(d, n_i, h_i, n_j, h_j, d_ij);
    let from_j = one_side(-d, n_j, h_j, n_i, h_i, d_ij);
    if !from_i.valid && !from_j.valid {
        return smooth_none();
    }
    var a = from_i;
    if !a.valid {
        a = exact_side(d, n_i, h_i, n_j, h_j);
    }
    var bj = from_j;
    if !bj.valid {
        bj = exact_side(-d, n_j, h_j, n_i, h_i);
    }
    let normal = normalized(a.normal - bj.normal);
    return Smooth(true, 0.5lf * (a.distance + bj.distance), 0.5lf * (a.s_i + bj.s_j), 0.5lf * (a.s_j + bj.s_i), normal, g_plus(g_scaled(a.gradient, 0.5lf), g_scaled(g_swapped(bj.gradient), 0.5lf)));
}

// ---------------------------------------------------------------------------------------------------
// one pair (contact.rs)

struct Body {
    position: vec3<f64>,
    axis: vec3<f64>,
    half_length: f64,
    diameter: f64,
    velocity: vec3<f64>,
    angular_velocity: vec3<f64>,
}

struct PairResult {
    in_contact: bool,
    sliding: bool,
    is_end: bool,
    force: vec3<f64>,
    tangential_force: vec3<f64>,
    torque_i: vec3<f64>,
    torque_j: vec3<f64>,
    separation: vec3<f64>,
    overlap: f64,
    viscous_power: f64,
    coulomb_loss: f64,
}

fn no_contact() -> PairResult {
    let z = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    return PairResult(false, false, false, z, z, z, z, z, 0.0lf, 0.0lf, 0.0lf);
}

// `spring` is the pair's tangential spring, updated in place (reset when the rods are apart).
fn evaluate_pair(bi: Body, bj: Body, spring: ptr<function, vec3<f64>>) -> PairResult {
    let zero = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    let d = minimum_image(bi.position - bj.position);
    let d_ij = 0.5lf * (bi.diameter + bj.diameter);
    let cp = closest_points(d, bi.axis, bi.half_length, bj.axis, bj.half_length);
    var reg = smooth_none();
    if cp.distance < d_ij {
        reg = near_parallel_distance(d, bi.axis, bi.half_length, bj.axis, bj.half_length, d_ij);
    }
    var distance = cp.distance;
    var s_i = cp.s_i;
    var s_j = cp.s_j;
    var e = cp.normal;
    var grad: Gradient;
    var is_end = cp.is_end;
    if reg.valid {
        distance = reg.distance;
        s_i = reg.s_i;
        s_j = reg.s_j;
        e = reg.normal;
        grad = reg.gradient;
        is_end = abs(reg.s_i) >= bi.half_length || abs(reg.s_j) >= bj.half_length;
    } else {
        grad = gradient_of_point(bi.axis, cp.s_i, bj.axis, cp.s_j, cp.normal);
    }
    let overlap = d_ij - distance;
    if overlap <= 0.0lf {
        var r = no_contact();
        if SPRING {
            // the spring ends with the contact; the energy it held is lost (counted with the Coulomb
            // losses, so that the budget closes: with mu = inf a spring can open loaded)
            r.coulomb_loss = 0.5lf * p.k_t * norm2(*spring);
            *spring = zero;
        }
        return r;
    }
    let lever_i = bi.axis * s_i - e * (0.5lf * (bi.diameter - overlap));
    let lever_j = bj.axis * s_j + e * (0.5lf * (bj.diameter - overlap));

    let elastic = p.k_n * overlap;
    var force = grad.d * elastic;
    var tangential_force = zero;
    var viscous_power = 0.0lf;
    var coulomb_loss = 0.0lf;
    var sliding = false;
    var contact_force = zero;
    if DAMPED {
        var v_c = (bi.velocity + cross(bi.angular_velocity, lever_i)) - (bj.velocity + cross(bj.angular_velocity, lever_j));
        if SHEAR {
            v_c.x += p.rate * d.y;
        }
        let v_n = e * dot(v_c, e);
        let v_t = v_c - v_n;
        let f_n = force - v_n * p.c_n;
        viscous_power = p.c_n * norm2(v_n) + p.c_t * norm2(v_t);
        var f_t = v_t * -p.c_t;
        if SPRING {
            var xi = *spring;
            let len2 = norm2(xi);
            let stored_before = 0.5lf * p.k_t * len2;
            if len2 > 0.0lf {
                let projected = xi - e * dot(xi, e);
                let pl2 = norm2(projected);
                if pl2 > 0.0lf {
                    xi = projected * sqrt(len2 / pl2);
                } else {
                    xi = zero;
                }
            }
            xi += v_t * p.spring_dt;
            f_t -= xi * p.k_t;
            if CAP {
                let cap = p.mu * norm(f_n);
                let ft2 = norm2(f_t);
                if ft2 > cap * cap {
                    f_t *= cap / sqrt(ft2);
                    xi = -(f_t + v_t * p.c_t) / p.k_t;
                    // the capped force, dashpot included, does -F_t.v_t dt of work on the sliding contact;
                    // what the spring does not keep of it is lost (contact.rs)
                    viscous_power = p.c_n * norm2(v_n);
                    coulomb_loss = -dot(f_t, v_t) * p.spring_dt - (0.5lf * p.k_t * norm2(xi) - stored_before);
                    sliding = true;
                }
            }
            *spring = xi;
        }
        contact_force = f_t - v_n * p.c_n;
        force = f_n + f_t;
        tangential_force = f_t;
    }
    return PairResult(
        true,
        sliding,
        is_end,
        force,
        tangential_force,
        grad.phi_i * elastic + cross(lever_i, contact_force),
        grad.phi_j * elastic - cross(lever_j, contact_force),
        d,
        overlap,
        viscous_power,
        coulomb_loss,
    );
}
