//! The contact network of a state: which pairs touch, where, and with what forces, for analysis and
//! export. It is read off a [`SystemState`]: the pairs and forces are those of its last force evaluation
//! (kept with the state), the contact points come from the same geometry the force loop uses
//! ([`contact_geometry`]), so a network and the stress of the same state agree.

use crate::contact::{contact_geometry, Body, ContactGeometry};
use crate::state::{Configuration, ContactEntry, SystemState};
use crate::vec3::{Real, Vec3};

/// One touching pair `i < j`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactRecord {
    pub i: u32,
    pub j: u32,
    /// The contact point `R_i + y_ij`, in the frame of `i` (it may lie outside the box when `i` is near a face).
    pub point: Vec3,
    /// Unit normal from j towards i.
    pub normal: Vec3,
    /// `delta = d_ij - r`.
    pub overlap: Real,
    /// Force on i along the normal, and its tangential part (the force on j is minus their sum).
    pub normal_force: Vec3,
    pub tangential_force: Vec3,
    /// At the Coulomb limit.
    pub sliding: bool,
    /// A hemispherical cap is involved.
    pub is_end: bool,
    /// The tangential spring `xi` of the contact's history (length; zero under a law without springs):
    /// what a frictional packing's stress and stability rest on besides its geometry.
    pub spring: Vec3,
}

/// The pairs of `state` in contact at its last force evaluation, in the state's (canonical) order.
/// A remembered pair whose geometry no longer overlaps (possible only for a state edited by hand) is left out.
pub fn contact_network(state: &SystemState) -> Vec<ContactRecord> {
    let c = &state.configuration;
    touching(state)
        .map(|(e, g)| ContactRecord {
            i: e.i,
            j: e.j,
            point: c.positions[e.i as usize] + g.lever_i,
            normal: g.normal,
            overlap: g.overlap,
            normal_force: e.force - e.tangential_force,
            tangential_force: e.tangential_force,
            sliding: e.sliding,
            is_end: g.is_end,
            spring: e.spring,
        })
        .collect()
}

/// The remembered pairs of `state` in contact, each with its geometry (what [`contact_network`] and
/// [`crate::contact_forces`] read).
pub(crate) fn touching(state: &SystemState) -> impl Iterator<Item = (&ContactEntry, ContactGeometry)> {
    let c = &state.configuration;
    let offset = c.bx.lees_edwards_offset();
    state.contacts.iter().filter(|e| e.in_contact).filter_map(move |e| {
        let g = contact_geometry(&c.bx, offset, &body_at_rest(c, e.i as usize), &body_at_rest(c, e.j as usize))?;
        Some((e, g))
    })
}

/// Rod `q` of `c` as the pair geometry reads it, at rest (what the geometry of a state's contacts needs).
pub(crate) fn body_at_rest(c: &Configuration, q: usize) -> Body {
    Body {
        position: c.positions[q],
        axis: c.axes[q],
        half_length: 0.5 * c.shapes[q].length,
        diameter: c.shapes[q].diameter,
        velocity: Vec3::ZERO,
        angular_velocity: Vec3::ZERO,
    }
}
