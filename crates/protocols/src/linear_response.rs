//! The frictionless shear modulus of a packing at force balance by linear response, without a strain
//! step: `g_0 = g_affine - (1/V) Xi . H^+ Xi` (the affine modulus less the relaxation the non-affine
//! displacements make), `H` the Hessian of the elastic energy in the rods' coordinates (three of
//! translation, two of rotation across the axis), `Xi = -dF/dgamma` the change of the generalised forces
//! under an affine shear. Near jamming a quasistatic step of `1e-4` rearranges the packing before it
//! measures anything (docs/paper.md, "The crossover law"), and FIRE's tolerance bounds the stress it
//! resolves; this needs neither.
//!
//! Everything is read from the backend's forces and stress: `H v` by a central difference of the
//! generalised forces along `v` (`(F(x - eps v) - F(x + eps v)) / (2 eps)`), `Xi` and `g_affine` by a
//! central difference of the forces and the shear stress over an affine shear of `+-eps`, each state
//! imported afresh (no contact history: the elastic law) and evaluated. `H u = Xi` is solved by conjugate
//! gradients (H is positive semi-definite at a minimum; its zero modes, rattlers and the three uniform
//! translations, carry no part of `Xi`). A rod's rotation coordinates are the angles about two axes `e_1,
//! e_2` across it; the axis turns to `normalise(n + theta x n)`, whose second-order part cancels in the
//! central differences, and the generalised force is the torque along `e_k`.

use rodpack_engine::backend::Backend;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::error::EngineError;
use rodpack_engine::state::SystemState;
use rodpack_engine::vec3::{Real, Vec3};
use serde::{Deserialize, Serialize};

/// The finite-difference step and the solver's stopping rule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearResponseOptions {
    /// The displacement (length `d`, angle rad) of the largest coordinate of a difference, and the shear
    /// strain of the affine one: well below the packing's overlaps, well above round-off.
    pub step: Real,
    /// Conjugate gradients stop when `|H u - Xi| <= relative_residual |Xi|`.
    pub relative_residual: Real,
    pub max_iterations: usize,
}

impl Default for LinearResponseOptions {
    fn default() -> Self {
        LinearResponseOptions { step: 1e-7, relative_residual: 1e-6, max_iterations: 20_000 }
    }
}

/// What the linear response gives.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearResponse {
    /// `g_0`, in `k_n / d`.
    pub modulus: Real,
    /// The affine modulus `d sigma / d gamma` with every rod carried affinely.
    pub affine_modulus: Real,
    /// The relaxation's share, `(1/V) Xi . u`.
    pub relaxation: Real,
    pub iterations: usize,
    /// `|H u - Xi| / |Xi|` where the solver stopped.
    pub relative_residual: Real,
    pub converged: bool,
}

/// The generalised coordinates of a state: per rod, the basis across its axis.
struct Coordinates {
    base: SystemState,
    across: Vec<(Vec3, Vec3)>,
}

impl Coordinates {
    fn of(state: &SystemState) -> Self {
        let across = state
            .configuration
            .axes
            .iter()
            .map(|&n| {
                let helper = if n.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
                let e1 = helper.cross(n).normalized();
                (e1, n.cross(e1))
            })
            .collect();
        let mut base = state.clone();
        base.contacts.clear();
        base.velocities.iter_mut().chain(base.angular_momenta.iter_mut()).for_each(|v| *v = Vec3::ZERO);
        Coordinates { base, across }
    }

    fn len(&self) -> usize {
        5 * self.across.len()
    }

    /// The state displaced by `v` (5 per rod) times `eps`.
    fn displaced(&self, v: &[Real], eps: Real) -> SystemState {
        let mut s = self.base.clone();
        let c = &mut s.configuration;
        for (i, (e1, e2)) in self.across.iter().enumerate() {
            let q = &v[5 * i..5 * i + 5];
            c.positions[i] += Vec3::new(q[0], q[1], q[2]) * eps;
            let n = c.axes[i];
            let theta = (*e1 * q[3] + *e2 * q[4]) * eps;
            c.axes[i] = (n + theta.cross(n)).normalized();
        }
        s
    }

    /// The generalised forces of the backend's current evaluation: force, and torque along `e_1`, `e_2`.
    fn forces(&self, backend: &dyn Backend) -> Vec<Real> {
        let f = backend.forces();
        let mut out = Vec::with_capacity(self.len());
        for (i, (e1, e2)) in self.across.iter().enumerate() {
            let (force, torque) = (f.forces[i], f.torques[i]);
            out.extend([force.x, force.y, force.z, torque.dot(*e1), torque.dot(*e2)]);
        }
        out
    }
}

/// Evaluate `state` (no contact history) on `backend` under the elastic law.
fn evaluate(backend: &mut dyn Backend, state: &SystemState) -> Result<(), EngineError> {
    backend.import_state(state)?;
    backend.set_law(ContactParameters::elastic())
}

fn dot(a: &[Real], b: &[Real]) -> Real {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The linear-response shear modulus of the packing `backend` holds (at force balance under the elastic
/// law: a frictionless packing as prepared). Leaves the backend holding the packing, evaluated.
pub fn linear_response_modulus(backend: &mut dyn Backend, o: &LinearResponseOptions) -> Result<LinearResponse, EngineError> {
    let start = backend.export_state();
    let coords = Coordinates::of(&start);
    let volume = start.configuration.bx.volume();
    let eps = o.step;
    // the affine shear: forces and stress at -eps and +eps
    let mut affine = |sign: Real| -> Result<(Vec<Real>, Real), EngineError> {
        evaluate(backend, &coords.base)?;
        backend.apply_affine_strain(sign * eps);
        Ok((coords.forces(&*backend), backend.observe().shear_stress))
    };
    let (f_minus, s_minus) = affine(-1.0)?;
    let (f_plus, s_plus) = affine(1.0)?;
    let affine_modulus = (s_plus - s_minus) / (2.0 * eps);
    // Xi = -dF/dgamma; the relaxation solves H u = Xi
    let xi: Vec<Real> = f_minus.iter().zip(&f_plus).map(|(m, p)| (m - p) / (2.0 * eps)).collect();
    let hessian_times = |backend: &mut dyn Backend, v: &[Real]| -> Result<Vec<Real>, EngineError> {
        let scale = v.iter().fold(0.0, |m: Real, x| m.max(x.abs()));
        if scale == 0.0 {
            return Ok(vec![0.0; v.len()]);
        }
        let h = eps / scale;
        evaluate(backend, &coords.displaced(v, h))?;
        let plus = coords.forces(&*backend);
        evaluate(backend, &coords.displaced(v, -h))?;
        let minus = coords.forces(&*backend);
        Ok(minus.iter().zip(&plus).map(|(m, p)| (m - p) / (2.0 * h)).collect())
    };
    let norm_xi = dot(&xi, &xi).sqrt();
    let mut u = vec![0.0; xi.len()];
    let mut r = xi.clone();
    let mut p = r.clone();
    let mut rr = dot(&r, &r);
    let mut iterations = 0;
    while rr.sqrt() > o.relative_residual * norm_xi && iterations < o.max_iterations {
        let hp = hessian_times(backend, &p)?;
        let php = dot(&p, &hp);
        if !(php > 0.0) {
            break; // a direction of zero or negative curvature: not a minimum along it
        }
        let a = rr / php;
        u.iter_mut().zip(&p).for_each(|(x, q)| *x += a * q);
        r.iter_mut().zip(&hp).for_each(|(x, q)| *x -= a * q);
        let next = dot(&r, &r);
        p = r.iter().zip(&p).map(|(x, q)| x + next / rr * q).collect();
        rr = next;
        iterations += 1;
    }
    let relative_residual = if norm_xi > 0.0 { rr.sqrt() / norm_xi } else { 0.0 };
    let relaxation = dot(&xi, &u) / volume;
    backend.import_state(&start)?;
    Ok(LinearResponse {
        modulus: affine_modulus - relaxation,
        affine_modulus,
        relaxation,
        iterations,
        relative_residual,
        converged: relative_residual <= o.relative_residual,
    })
}
