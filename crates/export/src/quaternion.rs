//! Orientations as unit quaternions `(w, x, y, z)`: the rotation that takes the body `z` axis (the axis
//! of a spherocylinder in OVITO and HOOMD) onto a rod's axis. OVITO stores the same quaternion in the
//! order `(x, y, z, w)`, HOOMD/GSD in the order `(w, x, y, z)`.

use rodpack_engine::vec3::{Real, Vec3};

/// The shortest rotation taking `z` onto the unit vector `n`: the half-way quaternion
/// `(1 + n_z, z x n)` normalised (with `1 + n_z` as `(n_x^2 + n_y^2)/(1 - n_z)` for `n_z < 0`, which keeps
/// its digits near `-z`); for `n = -z` exactly, the half turn about `x`.
pub fn from_z_to(n: Vec3) -> [Real; 4] {
    let w = if n.z >= 0.0 { 1.0 + n.z } else { (n.x * n.x + n.y * n.y) / (1.0 - n.z) };
    let (x, y) = (-n.y, n.x);
    if w == 0.0 && x == 0.0 && y == 0.0 {
        return [0.0, 1.0, 0.0, 0.0];
    }
    let norm = (w * w + x * x + y * y).sqrt();
    [w / norm, x / norm, y / norm, 0.0]
}

/// `q v q*` for a unit quaternion `q = (w, x, y, z)`.
pub fn rotate(q: [Real; 4], v: Vec3) -> Vec3 {
    let [w, x, y, z] = q;
    let u = Vec3::new(x, y, z);
    // v + 2 u x (u x v + w v)
    v + u.cross(u.cross(v) + v * w) * 2.0
}

/// The rod axis a quaternion stands for: the image of `z`.
pub fn axis(q: [Real; 4]) -> Vec3 {
    rotate(q, Vec3::Z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quaternion_turns_z_onto_the_axis_and_is_unit() {
        let axes = [Vec3::Z, -Vec3::Z, Vec3::X, Vec3::Y, Vec3::new(0.3, -0.8, 0.2).normalized(), Vec3::new(1e-9, 0.0, -1.0).normalized()];
        for n in axes {
            let q = from_z_to(n);
            let norm: Real = q.iter().map(|c| c * c).sum();
            assert!((norm - 1.0).abs() < 1e-14, "{q:?}");
            assert!((axis(q) - n).max_abs() < 1e-12, "{n:?} -> {:?}", axis(q));
        }
    }

    #[test]
    fn a_quarter_turn_about_x_takes_y_to_z() {
        let h = (0.5 as Real).sqrt();
        assert!((rotate([h, h, 0.0, 0.0], Vec3::Y) - Vec3::Z).max_abs() < 1e-15);
    }
}
