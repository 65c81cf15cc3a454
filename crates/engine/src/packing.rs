//! Random initial configurations: the starting point of packing preparation.

use crate::boundary::{check_box, LeesEdwardsBox};
use crate::error::EngineError;
use crate::particle::{Shape, LARGE_DIAMETER, SMALL_DIAMETER};
use crate::state::Configuration;
use crate::vec3::{Real, Vec3};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` rods of aspect ratio `alpha`, exactly half of diameter 1 and half of diameter 1.4 (assigned at
/// random; the odd one out of an odd `n` is small), uniformly random centres and isotropic random axes,
/// in the cubic box that gives volume fraction `phi`. Reproducible from `seed` (ChaCha8).
/// Refused when the box would be smaller than the engine accepts, with the number of rods that would fit.
pub fn random_configuration(n: usize, alpha: Real, phi: Real, seed: u64, skin: Real) -> Result<Configuration, EngineError> {
    if n < 2 {
        return Err(EngineError::InvalidInput(format!("n = {n}: a packing needs at least 2 rods")));
    }
    if !(alpha >= 0.0 && alpha.is_finite()) {
        return Err(EngineError::InvalidInput(format!("alpha = {alpha} must be finite and non-negative")));
    }
    if !(phi > 0.0 && phi < 1.0) {
        return Err(EngineError::InvalidInput(format!("phi = {phi} must lie in (0, 1)")));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut diameters: Vec<Real> = (0..n).map(|k| if k < n / 2 { LARGE_DIAMETER } else { SMALL_DIAMETER }).collect();
    diameters.shuffle(&mut rng);
    let shapes: Vec<Shape> = diameters.iter().map(|&d| Shape::with_aspect_ratio(d, alpha)).collect();
    let volume: Real = shapes.iter().map(Shape::volume).sum();
    let edge = (volume / phi).cbrt();
    let bx = LeesEdwardsBox::cubic(edge);
    check_box(&bx, &shapes, skin)?;
    let positions = (0..n).map(|_| Vec3::new(rng.gen_range(0.0..edge), rng.gen_range(0.0..edge), rng.gen_range(0.0..edge))).collect();
    let axes = (0..n).map(|_| random_unit_vector(&mut rng)).collect();
    Ok(Configuration { bx, shapes, positions, axes })
}

/// Isotropic unit vector (Archimedes: uniform `z`, uniform azimuth).
pub fn random_unit_vector(rng: &mut impl Rng) -> Vec3 {
    let z: Real = rng.gen_range(-1.0..=1.0);
    let phi: Real = rng.gen_range(0.0..std::f64::consts::TAU);
    let s = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(s * phi.cos(), s * phi.sin(), z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbour::DEFAULT_SKIN;

    #[test]
    fn half_small_half_large_and_the_requested_volume_fraction() {
        let c = random_configuration(401, 3.0, 0.3, 1, DEFAULT_SKIN).unwrap();
        let large = c.shapes.iter().filter(|s| s.diameter == LARGE_DIAMETER).count();
        assert_eq!(large, 200);
        assert!((c.volume_fraction() - 0.3).abs() < 1e-12);
        assert!(c.shapes.iter().all(|s| (s.length / s.diameter - 3.0).abs() < 1e-12));
        assert_eq!(c, random_configuration(401, 3.0, 0.3, 1, DEFAULT_SKIN).unwrap());
        assert_ne!(c, random_configuration(401, 3.0, 0.3, 2, DEFAULT_SKIN).unwrap());
    }

    #[test]
    fn a_box_under_three_rod_lengths_is_refused_with_the_number_of_rods_needed() {
        let err = random_configuration(50, 20.0, 0.3, 1, DEFAULT_SKIN).unwrap_err();
        let EngineError::BoxTooSmall { particles_needed, .. } = err.clone() else { panic!("{err}") };
        let msg = err.to_string();
        assert!(msg.contains("three rod lengths") && msg.contains(&particles_needed.to_string()), "{msg}");
        // and the suggested number is indeed enough
        assert!(random_configuration(particles_needed, 20.0, 0.3, 1, DEFAULT_SKIN).is_ok());
    }
}
