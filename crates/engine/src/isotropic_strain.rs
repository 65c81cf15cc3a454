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

use crate::boundary::LeesEdwardsBox;
use crate::contact::{contact_geometry, Body};
use crate::state::SystemState;
use crate::vec3::{Real, Vec3};

/// Scale `state`'s box to a cubic box of edge `edge` (its strain kept) and its centres by `edge / Lx`,
/// advancing the springs of its contacts by the tangential part of their affine relative displacement.
pub fn scale_to_cubic_box(state: &mut SystemState, edge: Real) {
    let ratio = edge / state.configuration.bx.lengths.x;
    if state.has_springs {
        let c = &state.configuration;
        let offset = c.bx.lees_edwards_offset();
        let body = |q: usize| Body {
            position: c.positions[q],
            axis: c.axes[q],
            half_length: 0.5 * c.shapes[q].length,
            diameter: c.shapes[q].diameter,
            velocity: Vec3::ZERO,
            angular_velocity: Vec3::ZERO,
        };
        for e in state.contacts.iter_mut().filter(|e| e.in_contact) {
            if let Some(g) = contact_geometry(&c.bx, offset, &body(e.i as usize), &body(e.j as usize)) {
                let d = g.separation * (ratio - 1.0);
                e.spring += d - g.normal * d.dot(g.normal);
            }
        }
    }
    let c = &mut state.configuration;
    c.bx = LeesEdwardsBox { strain: c.bx.strain, ..LeesEdwardsBox::cubic(edge) };
    for p in &mut c.positions {
        *p = *p * ratio;
    }
}
