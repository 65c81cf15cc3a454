//! An isotropic affine strain of a state: the box and every centre scaled by one ratio, the axes kept,
//! and the tangential springs advanced by the relative displacement of the contact points that the
//! strain makes. It is the integrated streaming term of an isotropic deformation of the box: a material
//! point at `R` moves to `ratio R`, so the contact point of `i` moves against that of `j` by
//! `(ratio - 1) D` (`D = R_i - R_j`, the minimum image; the lever arms turn with the axes, which do not
//! turn), and its tangential part, `(ratio - 1) (D - (D.e) e)`, is what the dynamics would add to the
//! spring, `xi += v_t dt`. For spheres and for parallel rods `D` lies along `e` and the springs do not
//! change; for crossing rods `D` has a tangential part of up to half a rod length.
//!
//! The forces kept with the state are those before the strain: a caller that imports the strained state
//! re-evaluates them ([`crate::backend::Backend::set_law`] with the same law), which projects and caps
//! the springs as every evaluation does. Without contacts (a state at rest, cleared) this is the
//! preparation's affine compression step (`rodpack_protocols::prepare`), to the bit.
//!
//! The CPU backend does the same to the state it holds with [`crate::backend::Backend::scale_box`], in
//! place (the spring increment of each contact is [`affine_spring_increment`], here and there), without the
//! rebuild of the neighbour table an import makes. (The GPU backend refuses a change of its box.)

use crate::boundary::LeesEdwardsBox;
use crate::contact::{contact_geometry, Body};
use crate::contact_network::body_at_rest;
use crate::error::EngineError;
use crate::state::SystemState;
use crate::vec3::{Real, Vec3};

/// What an isotropic strain by `ratio` adds to the spring of the contact of `i` and `j` (at rest, in
/// `bx` with the Lees-Edwards `offset`): the tangential part of `(ratio - 1) D`; `None` when they do not
/// touch.
pub(crate) fn affine_spring_increment(bx: &LeesEdwardsBox, offset: Real, i: &Body, j: &Body, ratio: Real) -> Option<Vec3> {
    contact_geometry(bx, offset, i, j).map(|g| {
        let d = g.separation * (ratio - 1.0);
        d - g.normal * d.dot(g.normal)
    })
}

/// Scale `state`'s box to a cubic box of edge `edge` (its strain kept) and its centres by `edge / Lx`,
/// advancing the springs of its contacts by the tangential part of their affine relative displacement.
pub fn scale_to_cubic_box(state: &mut SystemState, edge: Real) -> Result<(), EngineError> {
    let bx = scaled_cubic_box(&state.configuration.bx, edge)?;
    let ratio = edge / state.configuration.bx.lengths.x;
    if state.has_springs {
        let c = &state.configuration;
        let offset = c.bx.lees_edwards_offset();
        for e in state.contacts.iter_mut().filter(|e| e.in_contact) {
            if let Some(d) = affine_spring_increment(&c.bx, offset, &body_at_rest(c, e.i as usize), &body_at_rest(c, e.j as usize), ratio) {
                e.spring += d;
            }
        }
    }
    let c = &mut state.configuration;
    c.bx = bx;
    for p in &mut c.positions {
        *p *= ratio;
    }
    Ok(())
}

/// The cubic box of edge `edge` with `bx`'s shear strain; `bx` must be cubic (the ratio of the scaling is
/// read off one edge).
pub fn scaled_cubic_box(bx: &LeesEdwardsBox, edge: Real) -> Result<LeesEdwardsBox, EngineError> {
    let l = bx.lengths;
    if !(l.x == l.y && l.y == l.z) || !(edge > 0.0 && edge.is_finite()) {
        return Err(EngineError::InvalidInput(format!(
            "an isotropic scaling takes a cubic box to a positive edge: box {} x {} x {}, edge {edge}",
            l.x, l.y, l.z
        )));
    }
    Ok(LeesEdwardsBox { strain: bx.strain, ..LeesEdwardsBox::cubic(edge) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::Backend;
    use crate::contact::ContactParameters;
    use crate::cpu::{CpuBackend, CpuOptions};
    use crate::particle::Shape;
    use crate::state::Configuration;

    /// Two crossed rods (i along x above j along y), the centres off the crossing so that `D` has a
    /// tangential part: `D = (0.5, -0.3, 0.95)`, `e = z`.
    fn crossed() -> SystemState {
        let shape = Shape::with_aspect_ratio(1.0, 4.0);
        let configuration = Configuration {
            bx: LeesEdwardsBox::cubic(20.0),
            shapes: vec![shape, shape],
            positions: vec![Vec3::new(10.5, 10.0, 10.95), Vec3::new(10.0, 10.3, 10.0)],
            axes: vec![Vec3::X, Vec3::Y],
        };
        CpuBackend::new(configuration, ContactParameters::standard(0.5), CpuOptions::default()).unwrap().export_state()
    }

    #[test]
    fn a_compression_loads_the_spring_of_crossed_rods_by_the_tangential_part_of_the_affine_displacement() {
        let mut state = crossed();
        assert_eq!(state.contacts.iter().filter(|e| e.in_contact).count(), 1);
        let before = state.contacts[0].spring;
        scale_to_cubic_box(&mut state, 19.8).unwrap();
        // ratio 0.99: the centres close by 0.01 D, whose tangential part (0.5, -0.3, 0) loads the spring
        let expected = before + Vec3::new(0.5, -0.3, 0.0) * (0.99 - 1.0);
        assert!((state.contacts[0].spring - expected).max_abs() < 1e-14, "{:?} against {expected:?}", state.contacts[0].spring);
        assert_eq!(state.configuration.bx, LeesEdwardsBox::cubic(19.8));
        assert!((state.configuration.positions[0] - Vec3::new(10.5, 10.0, 10.95) * 0.99).max_abs() < 1e-14);
    }

    #[test]
    fn without_springs_it_only_scales_the_box_and_the_centres() {
        let mut state = crossed();
        state.has_springs = false;
        let mut plain = state.clone();
        scale_to_cubic_box(&mut state, 19.8).unwrap();
        for p in &mut plain.configuration.positions {
            *p *= 19.8 / 20.0;
        }
        plain.configuration.bx = LeesEdwardsBox::cubic(19.8);
        assert_eq!(format!("{state:?}"), format!("{plain:?}"));
    }
}
