//! Particle properties: sizes, mass, volume and the inertia of a homogeneous spherocylinder.

use crate::vec3::{Real, Vec3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The two diameters of the bidisperse mixture (lengths are in units of the small diameter).
pub const SMALL_DIAMETER: Real = 1.0;
pub const LARGE_DIAMETER: Real = 1.4;

/// Shape and mass of one spherocylinder: a cylinder of length `length` and diameter `diameter`
/// capped by two hemispheres. The backbone has length `length`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Shape {
    pub diameter: Real,
    pub length: Real,
    pub mass: Real,
}

/// Principal moments of inertia about the centre: about the axis and about any perpendicular axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    pub parallel: Real,
    pub perpendicular: Real,
}

impl Shape {
    /// A rod of aspect ratio `alpha = length / diameter` and unit mass.
    pub fn with_aspect_ratio(diameter: Real, alpha: Real) -> Self {
        Shape { diameter, length: alpha * diameter, mass: 1.0 }
    }

    /// `l + d`: the farthest apart the centres of two such rods can be and touch.
    pub fn reach(&self) -> Real {
        self.length + self.diameter
    }

    /// The longest [`Shape::reach`] of `shapes` (0 for none).
    pub fn longest_reach(shapes: &[Shape]) -> Real {
        shapes.iter().map(Shape::reach).fold(0.0, Real::max)
    }

    /// Volume `pi a^2 l + 4/3 pi a^3`, `a = d/2`.
    pub fn volume(&self) -> Real {
        let a = 0.5 * self.diameter;
        PI * a * a * self.length + 4.0 / 3.0 * PI * a * a * a
    }

    /// Inertia of the homogeneous solid (MODEL.md): cylinder plus two hemispherical caps,
    /// the caps' moment about a perpendicular axis through the centre by the parallel-axis theorem
    /// about the caps' own centres of mass (3a/8 from the flat face).
    pub fn inertia(&self) -> Inertia {
        let a = 0.5 * self.diameter;
        let l = self.length;
        let v_cyl = PI * a * a * l;
        let v_caps = 4.0 / 3.0 * PI * a * a * a;
        let v = v_cyl + v_caps;
        let m_cyl = self.mass * v_cyl / v;
        let m_caps = self.mass * v_caps / v;
        Inertia {
            parallel: m_cyl * a * a / 2.0 + m_caps * 2.0 * a * a / 5.0,
            perpendicular: m_cyl * (l * l / 12.0 + a * a / 4.0) + m_caps * (2.0 * a * a / 5.0 + l * l / 4.0 + 3.0 * l * a / 8.0),
        }
    }

    /// Largest inverse effective mass that a unit force at a point of the surface can see:
    /// `1/m + a^2/I_par + ((l/2)^2 + a^2)/I_perp`. The torque `y x f` has a component along the axis of
    /// at most `a` (the lever's part off the axis) and a perpendicular part of at most `|y|`.
    pub fn max_inverse_mass(&self) -> Real {
        self.max_inverse_mass_with_rotational_inertia(1.0)
    }

    /// [`Shape::max_inverse_mass`] of a body whose rotational inertia is `factor` times this one's (FIRE's
    /// own dynamics, `FireOptions::rotational_inertia`).
    pub fn max_inverse_mass_with_rotational_inertia(&self, factor: Real) -> Real {
        let a = 0.5 * self.diameter;
        let h = 0.5 * self.length;
        let i = self.inertia();
        1.0 / self.mass + a * a / (factor * i.parallel) + (h * h + a * a) / (factor * i.perpendicular)
    }
}

impl Inertia {
    /// Angular velocity from the lab-frame angular momentum `l` of a body with axis `n`:
    /// `w = L_par/I_par + L_perp/I_perp`.
    #[inline]
    pub fn angular_velocity(&self, l: Vec3, n: Vec3) -> Vec3 {
        let l_par = n * l.dot(n);
        l_par / self.parallel + (l - l_par) / self.perpendicular
    }

    /// Rotational kinetic energy `1/2 L.w`.
    #[inline]
    pub fn rotational_energy(&self, l: Vec3, n: Vec3) -> Real {
        0.5 * l.dot(self.angular_velocity(l, n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrate `rho r_perp^2` over the solid on a fine grid and compare with the formula.
    fn numeric_inertia(shape: &Shape, cells: usize) -> (Real, Real, Real) {
        let a = 0.5 * shape.diameter;
        let h = 0.5 * shape.length;
        let (ex, ez) = (a, h + a);
        let (dx, dz) = (2.0 * ex / cells as Real, 2.0 * ez / cells as Real);
        let (mut vol, mut i_par, mut i_perp) = (0.0, 0.0, 0.0);
        for ix in 0..cells {
            let x = -ex + (ix as Real + 0.5) * dx;
            for iy in 0..cells {
                let y = -ex + (iy as Real + 0.5) * dx;
                for iz in 0..cells {
                    let z = -ez + (iz as Real + 0.5) * dz;
                    // distance from the backbone segment on the z axis
                    let zc = z.clamp(-h, h);
                    let r2 = x * x + y * y + (z - zc) * (z - zc);
                    if r2 <= a * a {
                        let dv = dx * dx * dz;
                        vol += dv;
                        i_par += dv * (x * x + y * y);
                        i_perp += dv * (y * y + z * z);
                    }
                }
            }
        }
        let rho = shape.mass / vol;
        (vol, rho * i_par, rho * i_perp)
    }

    #[test]
    fn inertia_formula_matches_integration_over_the_solid() {
        for (d, alpha) in [(1.0, 0.0), (1.0, 1.0), (1.4, 4.0), (1.0, 10.0)] {
            let s = Shape::with_aspect_ratio(d, alpha);
            let (vol, ip, iq) = numeric_inertia(&s, 160);
            let exact = s.inertia();
            assert!((vol / s.volume() - 1.0).abs() < 5e-3, "volume {vol} vs {}", s.volume());
            assert!((ip / exact.parallel - 1.0).abs() < 1e-2, "I_par {ip} vs {}", exact.parallel);
            assert!((iq / exact.perpendicular - 1.0).abs() < 1e-2, "I_perp {iq} vs {}", exact.perpendicular);
        }
    }

    #[test]
    fn sphere_limit_is_two_fifths_m_a_squared() {
        let s = Shape::with_aspect_ratio(2.0, 0.0);
        let i = s.inertia();
        assert!((i.parallel - 0.4).abs() < 1e-14 && (i.perpendicular - 0.4).abs() < 1e-14);
    }

    #[test]
    fn free_rotation_energy_uses_both_moments() {
        let s = Shape::with_aspect_ratio(1.0, 5.0);
        let i = s.inertia();
        let n = Vec3::Z;
        let l = Vec3::new(1.0, 0.0, 2.0);
        let e = i.rotational_energy(l, n);
        let expect = 0.5 * (1.0 / i.perpendicular + 4.0 / i.parallel);
        assert!((e - expect).abs() < 1e-12 * expect);
    }
}
