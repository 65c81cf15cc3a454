//! The stiffest modes of a contact network, and the stability limit they set.
//!
//! [`crate::time_step`] bounds the step from two bodies, and the default step follows from that bound. In a
//! packing the springs and dashpots of a rod's contacts add up, by an amount no a-priori bound knows (the
//! Gershgorin bound this replaces, every contact at the worst point of the rod's surface, lay at 1.24 times the
//! default step on the alpha-10 packing of docs/accuracy.md, where the measured limit is 9.8 times it). This
//! module measures the packing instead: the largest eigenvalues of the mass-weighted stiffness
//! `M^-1/2 K M^-1/2` and damping `M^-1/2 C M^-1/2` of the actual contact network, linearised at the state, by
//! Lanczos iteration on the `6 N` velocities and angular velocities of the rods. It is the limit a backend
//! checks a requested step against ([`crate::time_step::check_requested_step`]).
//!
//! - `K` holds the normal springs with everything the geometry adds: the curvature of the distance, and
//!   the tilt stiffness of the near-parallel regularisation (`crate::geometry::near_parallel_distance`).
//!   It is the derivative of the engine's own elastic force and moments ([`contact_geometry`]), taken by
//!   central differences along the iterate. The tangential springs (`k_t` on the relative displacement
//!   of the contact points, laws with a spring only) are added exactly.
//! - `C` holds the dashpots: `c_n` along the normal, `c_t` across it, on the relative velocity of the
//!   contact points.
//! - Sliding contacts keep their tangential spring here: the limit holds when they stick again.
//!
//! The limit is the two-body formula of [`crate::time_step`] with `omega^2 = lambda_max(K)` and the
//! damping rate `gamma = lambda_max(C)`, `2 / (sqrt(omega^2 + (gamma/2)^2) + gamma/2)`: exact when the
//! stiffest and the most damped modes are one, as for two bodies, and the worst case of the formula when
//! they are not (it falls with both). On a sheared packing it is sharp: stable at 0.95 of the limit,
//! unstable at 1.15 times it, for spring-bound and dashpot-bound laws alike (`tests/network_modes.rs`).
//!
//! A measurement costs about 160 evaluations of each contact's geometry (80 Lanczos steps on the stiffness,
//! two probes each; the geometry at the state is found once): a backend measures when a step above the
//! default is asked for and when asked, never during a run.

use crate::boundary::LeesEdwardsBox;
use crate::contact::{contact_geometry, Body, ContactGeometry, ContactParameters};
use crate::state::{Configuration, SystemState};
use crate::vec3::{Real, Vec3};

/// Lanczos steps. The largest Ritz value approaches the largest eigenvalue from below: on a dense spectrum of
/// 500 values it is within `1e-3` after these (unit test); on packings, `tests/network_modes.rs` checks the
/// limit against where the dynamics go unstable.
const LANCZOS_STEPS: usize = 80;
/// The largest displacement of a contact point by one finite-difference step, in diameters: far below any
/// overlap of a packing (`1e-4` and up), far above round-off of the positions.
const PROBE: Real = 1e-7;

/// The largest eigenvalues of a network's mass-weighted stiffness and damping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NetworkModes {
    /// `omega_max^2`, the stiffest mode's squared angular frequency.
    pub stiffness: Real,
    /// `gamma_max`, the largest damping rate.
    pub damping: Real,
    /// Contacts in the network.
    pub contacts: usize,
}

impl NetworkModes {
    /// Velocity Verlet with the dashpots on the half-step velocity is stable below this step.
    pub fn stability_limit(&self) -> Real {
        crate::time_step::damped_limit(self.stiffness, self.damping)
    }

    /// `2 pi / omega_max`, the period of the stiffest mode.
    pub fn stiffest_period(&self) -> Real {
        std::f64::consts::TAU / self.stiffness.sqrt()
    }

    /// Steps of `dt` per period of the stiffest mode.
    pub fn steps_per_period(&self, dt: Real) -> Real {
        self.stiffest_period() / dt
    }
}

/// The modes of a state's contact network (the pairs that touched at its last force evaluation) under `law`.
pub fn network_modes_of_state(state: &SystemState, law: &ContactParameters) -> NetworkModes {
    let pairs: Vec<(u32, u32)> = state.contacts.iter().filter(|e| e.in_contact).map(|e| (e.i, e.j)).collect();
    network_modes(&state.configuration, &pairs, law)
}

/// The modes of `configuration` under `law` with the touching `pairs` (each `i < j` once).
pub fn network_modes(configuration: &Configuration, pairs: &[(u32, u32)], law: &ContactParameters) -> NetworkModes {
    let network = Network::new(configuration, pairs, law);
    let dim = 6 * configuration.len();
    NetworkModes {
        stiffness: largest_eigenvalue(dim, |x, y| network.apply(x, y, Part::Stiffness)),
        damping: if law.c_n == 0.0 && law.c_t == 0.0 { 0.0 } else { largest_eigenvalue(dim, |x, y| network.apply(x, y, Part::Damping)) },
        contacts: pairs.len(),
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Part {
    Stiffness,
    Damping,
}

struct Network<'a> {
    c: &'a Configuration,
    /// The touching pairs with their geometry at the state (pairs found apart are left out).
    contacts: Vec<(usize, usize, ContactGeometry)>,
    law: ContactParameters,
    tangential_spring: bool,
    offset: Real,
    /// Per rod: `1/sqrt(m)`, `1/sqrt(I_par)`, `1/sqrt(I_perp)`.
    inverse_root_mass: Vec<[Real; 3]>,
}

impl<'a> Network<'a> {
    fn new(c: &'a Configuration, pairs: &[(u32, u32)], law: &ContactParameters) -> Self {
        let inverse_root_mass = c
            .shapes
            .iter()
            .map(|s| {
                let i = s.inertia();
                [1.0 / s.mass.sqrt(), 1.0 / i.parallel.sqrt(), 1.0 / i.perpendicular.sqrt()]
            })
            .collect();
        let tangential_spring = law.kind().is_ok_and(|k| k.has_spring());
        let mut network =
            Network { c, contacts: Vec::new(), law: *law, tangential_spring, offset: c.bx.lees_edwards_offset(), inverse_root_mass };
        network.contacts = pairs
            .iter()
            .filter_map(|&(i, j)| {
                let (i, j) = (i as usize, j as usize);
                let (bi, bj) = (network.body(i, Vec3::ZERO, Vec3::ZERO), network.body(j, Vec3::ZERO, Vec3::ZERO));
                contact_geometry(&c.bx, network.offset, &bi, &bj).map(|g| (i, j, g))
            })
            .collect();
        network
    }

    fn body(&self, q: usize, shift: Vec3, turn: Vec3) -> Body {
        let n = self.c.axes[q];
        Body {
            position: self.c.positions[q] + shift,
            axis: if turn == Vec3::ZERO { n } else { (n + turn.cross(n)).normalized() },
            half_length: 0.5 * self.c.shapes[q].length,
            diameter: self.c.shapes[q].diameter,
            velocity: Vec3::ZERO,
            angular_velocity: Vec3::ZERO,
        }
    }

    /// `M^-1/2 x` for rod `q`: its velocity and angular velocity (`x` in mass-weighted coordinates).
    fn unweight(&self, x: &[Real], q: usize) -> (Vec3, Vec3) {
        let [m, par, perp] = self.inverse_root_mass[q];
        let n = self.c.axes[q];
        let u = Vec3::new(x[6 * q], x[6 * q + 1], x[6 * q + 2]) * m;
        let w = Vec3::new(x[6 * q + 3], x[6 * q + 4], x[6 * q + 5]);
        let w_par = n * w.dot(n);
        (u, w_par * par + (w - w_par) * perp)
    }

    /// `y += M^-1/2 (f, tau)` for rod `q`.
    fn add_weighted(&self, y: &mut [Real], q: usize, f: Vec3, tau: Vec3) {
        let [m, par, perp] = self.inverse_root_mass[q];
        let n = self.c.axes[q];
        let t_par = n * tau.dot(n);
        let t = t_par * par + (tau - t_par) * perp;
        for (k, v) in [f.x * m, f.y * m, f.z * m, t.x, t.y, t.z].into_iter().enumerate() {
            y[6 * q + k] += v;
        }
    }

    /// `y = M^-1/2 A M^-1/2 x`, `A` the stiffness `K` or the damping `C`.
    fn apply(&self, x: &[Real], y: &mut [Real], part: Part) {
        y.fill(0.0);
        let bx: &LeesEdwardsBox = &self.c.bx;
        let law = &self.law;
        for &(i, j, ref g) in &self.contacts {
            let (u_i, w_i) = self.unweight(x, i);
            let (u_j, w_j) = self.unweight(x, j);
            let mut f_i = Vec3::ZERO;
            let (mut tau_i, mut tau_j) = (Vec3::ZERO, Vec3::ZERO);
            // the relative velocity (or displacement) of the contact points, and what it acts with there
            let v_c = (u_i + w_i.cross(g.lever_i)) - (u_j + w_j.cross(g.lever_j));
            let v_n = g.normal * v_c.dot(g.normal);
            let at_point = match part {
                Part::Damping => v_n * law.c_n + (v_c - v_n) * law.c_t,
                Part::Stiffness if self.tangential_spring => (v_c - v_n) * law.k_t,
                Part::Stiffness => Vec3::ZERO,
            };
            f_i += at_point;
            tau_i += g.lever_i.cross(at_point);
            tau_j -= g.lever_j.cross(at_point);
            if part == Part::Stiffness {
                // K v = -(G(q + h v) - G(q - h v)) / 2h, G the elastic force and moments
                let reach = |q: usize, u: Vec3, w: Vec3| u.norm() + w.norm() * 0.5 * (self.c.shapes[q].length + self.c.shapes[q].diameter);
                let scale = reach(i, u_i, w_i).max(reach(j, u_j, w_j));
                if scale > 0.0 {
                    let h = PROBE / scale;
                    let elastic = |s: Real| {
                        let bi = self.body(i, u_i * (s * h), w_i * (s * h));
                        let bj = self.body(j, u_j * (s * h), w_j * (s * h));
                        contact_geometry(bx, self.offset, &bi, &bj).map_or((Vec3::ZERO, Vec3::ZERO, Vec3::ZERO), |g| {
                            let e = law.k_n * g.overlap;
                            (g.elastic_direction * e, g.elastic_moment_i * e, g.elastic_moment_j * e)
                        })
                    };
                    let (plus, minus) = (elastic(1.0), elastic(-1.0));
                    let k = -0.5 / h;
                    f_i += (plus.0 - minus.0) * k;
                    tau_i += (plus.1 - minus.1) * k;
                    tau_j += (plus.2 - minus.2) * k;
                }
            }
            self.add_weighted(y, i, f_i, tau_i);
            // the elastic force on j is minus that on i, its moments its own
            let f_j = -f_i;
            self.add_weighted(y, j, f_j, tau_j);
        }
    }
}

/// The largest eigenvalue of the symmetric operator `apply` on `R^dim` by [`LANCZOS_STEPS`] Lanczos steps
/// from a fixed pseudo-random start (the result is the same on every run).
fn largest_eigenvalue(dim: usize, mut apply: impl FnMut(&[Real], &mut [Real])) -> Real {
    if dim == 0 {
        return 0.0;
    }
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut q: Vec<Real> = (0..dim)
        .map(|_| {
            seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = seed;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as Real / (1u64 << 53) as Real - 0.5
        })
        .collect();
    let start = 1.0 / norm(&q);
    scale(&mut q, start);
    let mut previous = vec![0.0; dim];
    let mut w = vec![0.0; dim];
    let (mut alphas, mut betas) = (Vec::new(), Vec::new());
    let mut beta = 0.0;
    for _ in 0..LANCZOS_STEPS.min(dim) {
        apply(&q, &mut w);
        for (wk, pk) in w.iter_mut().zip(&previous) {
            *wk -= beta * pk;
        }
        let alpha: Real = w.iter().zip(&q).map(|(a, b)| a * b).sum();
        for (wk, qk) in w.iter_mut().zip(&q) {
            *wk -= alpha * qk;
        }
        alphas.push(alpha);
        beta = norm(&w);
        if beta <= 1e-12 * alpha.abs().max(Real::MIN_POSITIVE) {
            break;
        }
        betas.push(beta);
        std::mem::swap(&mut previous, &mut q);
        q.copy_from_slice(&w);
        scale(&mut q, 1.0 / beta);
    }
    betas.truncate(alphas.len() - 1);
    largest_tridiagonal_eigenvalue(&alphas, &betas)
}

fn norm(x: &[Real]) -> Real {
    x.iter().map(|v| v * v).sum::<Real>().sqrt()
}

fn scale(x: &mut [Real], s: Real) {
    x.iter_mut().for_each(|v| *v *= s);
}

/// The largest eigenvalue of the symmetric tridiagonal matrix with diagonal `a` and off-diagonal `b`, by
/// bisection on the Sturm count between Gershgorin's bounds.
fn largest_tridiagonal_eigenvalue(a: &[Real], b: &[Real]) -> Real {
    let n = a.len();
    let off = |k: usize| if k < b.len() { b[k].abs() } else { 0.0 };
    let radius = |k: usize| off(k) + if k > 0 { off(k - 1) } else { 0.0 };
    let mut lo = (0..n).map(|k| a[k] - radius(k)).fold(Real::INFINITY, Real::min);
    let mut hi = (0..n).map(|k| a[k] + radius(k)).fold(Real::NEG_INFINITY, Real::max);
    // eigenvalues below x: sign changes of the LDL^T pivots of T - x
    let below = |x: Real| {
        let mut count = 0;
        let mut d = 1.0;
        for k in 0..n {
            let b2 = if k > 0 { b[k - 1] * b[k - 1] } else { 0.0 };
            d = a[k] - x - if k > 0 { b2 / d } else { 0.0 };
            if d == 0.0 {
                d = -Real::EPSILON * (x.abs() + 1.0);
            }
            if d < 0.0 {
                count += 1;
            }
        }
        count
    };
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if below(mid) == n {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particle::Shape;

    fn two_rods(positions: [Vec3; 2], axes: [Vec3; 2], alpha: Real) -> Configuration {
        let s = Shape::with_aspect_ratio(1.0, alpha);
        Configuration { bx: LeesEdwardsBox::cubic(40.0), shapes: vec![s, s], positions: positions.to_vec(), axes: axes.to_vec() }
    }

    #[test]
    fn the_tridiagonal_eigenvalue_is_the_largest() {
        // 2 on the diagonal, -1 beside it: eigenvalues 2 - 2 cos(k pi / (n + 1))
        let n = 12;
        let got = largest_tridiagonal_eigenvalue(&vec![2.0; n], &vec![-1.0; n - 1]);
        let want = 2.0 - 2.0 * (n as Real * std::f64::consts::PI / (n as Real + 1.0)).cos();
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }

    #[test]
    fn lanczos_finds_the_largest_eigenvalue_of_a_diagonal_operator() {
        let d: Vec<Real> = (0..500).map(|k| 1.0 + (k as Real * 0.37).sin().abs() * 3.0).collect();
        let want = d.iter().copied().fold(0.0, Real::max);
        let got = largest_eigenvalue(d.len(), |x, y| y.iter_mut().zip(x).zip(&d).for_each(|((y, x), d)| *y = d * x));
        assert!(got <= want * (1.0 + 1e-12) && got > want * (1.0 - 1e-3), "{got} vs {want}");
    }

    /// Two crossed rods touching at their middles: the normal mode has the reduced mass `m/2`; a
    /// tangential force at the surface also turns each rod, about its axis or across it.
    #[test]
    fn two_crossed_rods_have_the_two_body_modes() {
        let overlap = 1e-4;
        let c = two_rods([Vec3::new(20.0, 20.0, 20.0), Vec3::new(20.0, 20.0, 21.0 - overlap)], [Vec3::X, Vec3::Y], 4.0);
        let inertia = c.shapes[0].inertia();
        let a2 = 0.25 * (1.0 - overlap) * (1.0 - overlap);
        // normal springs only: 2 k_n / m
        let elastic = ContactParameters::elastic();
        let modes = network_modes(&c, &[(0, 1)], &elastic);
        assert!((modes.stiffness - 2.0).abs() < 1e-3, "{modes:?}");
        assert_eq!(modes.damping, 0.0);
        // a tangential spring as stiff as the normal one: along either tangent one rod spins about its
        // axis and the other tumbles, `1/m + a^2/I_par + 1/m + a^2/I_perp`
        let law = ContactParameters { k_n: 1.0, k_t: 1.0, c_n: 0.5, c_t: 0.5, mu: Real::INFINITY };
        let modes = network_modes(&c, &[(0, 1)], &law);
        let kappa_t = 2.0 + a2 / inertia.parallel + a2 / inertia.perpendicular;
        assert!((modes.stiffness - kappa_t).abs() < 1e-3 * kappa_t, "{} vs {kappa_t}", modes.stiffness);
        assert!((modes.damping - 0.5 * kappa_t).abs() < 1e-9 * kappa_t, "{} vs {}", modes.damping, 0.5 * kappa_t);
        // so the limit is the damped oscillator's
        let (w2, g) = (kappa_t, 0.5 * kappa_t);
        let want = 2.0 / ((w2 + g * g / 4.0).sqrt() + g / 2.0);
        assert!((modes.stability_limit() - want).abs() < 1e-3 * want);
    }

    /// Parallel rods side by side are held parallel by the regularisation: a tilt mode of stiffness up to
    /// `k_n L^2 / (2 c)` (time_step's module page), which the probe finds and two-body normal modes lack.
    /// Here the two rods' ends coincide, so each end of the overlap is smoothed
    /// (`geometry::END_SMOOTHING`) and `L` is the rod's length less `END_SMOOTHING d / 2`.
    #[test]
    fn parallel_rods_have_the_regularisations_tilt_mode_within_its_bound() {
        let alpha = 10.0;
        let c = two_rods([Vec3::new(20.0, 20.0, 20.0), Vec3::new(20.0, 20.0, 20.99)], [Vec3::X, Vec3::X], alpha);
        let modes = network_modes(&c, &[(0, 1)], &ContactParameters::elastic());
        let s = c.shapes[0];
        let bound = 1.0 / crate::geometry::REGULARISATION * s.length * s.length / s.inertia().perpendicular;
        let overlap = s.length - 0.5 * crate::geometry::END_SMOOTHING * s.diameter;
        let expected = bound * (overlap / s.length).powi(2);
        assert!((modes.stiffness - expected).abs() < 1e-3 * expected, "{} vs {expected} (bound {bound})", modes.stiffness);
        assert!(modes.stiffness <= bound);
        // crossed rods of the same overlap have no such mode
        let crossed = two_rods([Vec3::new(20.0, 20.0, 20.0), Vec3::new(20.0, 20.0, 20.99)], [Vec3::X, Vec3::Y], alpha);
        assert!(network_modes(&crossed, &[(0, 1)], &ContactParameters::elastic()).stiffness < 0.1 * bound);
    }
}
