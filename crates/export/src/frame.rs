//! [`Frame`]: a state in the frame of the viewers, and back.

use crate::quaternion;
use rodpack_engine::boundary::LeesEdwardsBox;
use rodpack_engine::contact_network::{contact_network, ContactRecord};
use rodpack_engine::particle::Shape;
use rodpack_engine::state::{Configuration, SystemState};
use rodpack_engine::vec3::{Real, Vec3};

/// One kind of rod (a diameter and a length); the bidisperse mixture has two.
#[derive(Clone, Debug, PartialEq)]
pub struct RodType {
    /// `d<diameter>` (`d1`, `d1.4`): the name viewers list the type under.
    pub name: String,
    pub diameter: Real,
    /// Backbone (cylinder) length, without the caps.
    pub length: Real,
}

/// A configuration with its contact network, as the files hold it.
///
/// The cell is the Lees-Edwards box as a triclinic cell: edges `a = (Lx, 0, 0)`, `b = (tilt, Ly, 0)`,
/// `c = (0, 0, Lz)`, centred on the origin (HOOMD's convention), where `tilt` is the offset of the image
/// across the top face, `gamma Ly` taken into `[-Lx/2, Lx/2)`. The periodic images of this cell are exactly
/// the Lees-Edwards images, so a viewer's own wrapping and neighbour finding see the right packing.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// `Lx, Ly, Lz`.
    pub edges: Vec3,
    pub tilt: Real,
    /// The accumulated shear strain `gamma` (the tilt alone gives it only modulo `Lx/Ly`).
    pub strain: Real,
    pub time: Real,
    pub step: u64,
    /// Centres, inside the centred cell.
    pub positions: Vec<Vec3>,
    /// Unit axes (kept exactly beside the orientations, which are what viewers read).
    pub axes: Vec<Vec3>,
    pub types: Vec<RodType>,
    /// Each rod's index into `types`.
    pub type_ids: Vec<u32>,
    pub masses: Vec<Real>,
    /// The touching pairs, with contact points in the same frame as the centres (wrapped into the cell).
    pub contacts: Vec<ContactRecord>,
}

impl Frame {
    /// The frame of a state: its configuration and the contact network of its last force evaluation.
    pub fn of(state: &SystemState) -> Frame {
        let mut f = Frame::of_configuration(&state.configuration);
        f.time = state.time;
        f.step = state.step;
        f.contacts = contact_network(state).into_iter().map(|c| ContactRecord { point: f.into_cell(c.point + f.shift()), ..c }).collect();
        f
    }

    /// The frame of a configuration alone (no contacts).
    pub fn of_configuration(c: &Configuration) -> Frame {
        let edges = c.bx.lengths;
        let mut tilt = c.bx.lees_edwards_offset();
        if tilt >= 0.5 * edges.x {
            tilt -= edges.x;
        }
        let mut types: Vec<RodType> = Vec::new();
        let type_ids = c
            .shapes
            .iter()
            .map(|s| {
                let k = types.iter().position(|t| t.diameter == s.diameter && t.length == s.length).unwrap_or_else(|| {
                    types.push(RodType { name: format!("d{}", s.diameter), diameter: s.diameter, length: s.length });
                    types.len() - 1
                });
                k as u32
            })
            .collect();
        let mut f = Frame {
            edges,
            tilt,
            strain: c.bx.strain,
            time: 0.0,
            step: 0,
            positions: Vec::new(),
            axes: c.axes.clone(),
            types,
            type_ids,
            masses: c.shapes.iter().map(|s| s.mass).collect(),
            contacts: Vec::new(),
        };
        f.positions = c.positions.iter().map(|&p| f.into_cell(p + f.shift())).collect();
        f
    }

    /// From the engine's box `[0, L)` to the centred cell.
    fn shift(&self) -> Vec3 {
        self.edges * -0.5
    }

    /// The image of `p` inside the centred triclinic cell.
    pub fn into_cell(&self, p: Vec3) -> Vec3 {
        let l = self.edges;
        let mut q = p;
        let ky = (q.y / l.y + 0.5).floor();
        q.y -= ky * l.y;
        q.x -= ky * self.tilt;
        q.x -= ((q.x - self.tilt * q.y / l.y) / l.x + 0.5).floor() * l.x;
        q.z -= (q.z / l.z + 0.5).floor() * l.z;
        q
    }

    /// `(w, x, y, z)` of every rod: the rotation of the body `z` axis onto its axis.
    pub fn orientations(&self) -> Vec<[Real; 4]> {
        self.axes.iter().map(|&n| quaternion::from_z_to(n)).collect()
    }

    /// The cell's edge vectors `a, b, c` (rows).
    pub fn cell(&self) -> [Vec3; 3] {
        [Vec3::new(self.edges.x, 0.0, 0.0), Vec3::new(self.tilt, self.edges.y, 0.0), Vec3::new(0.0, 0.0, self.edges.z)]
    }

    /// The shape of rod `k`.
    pub fn shape(&self, k: usize) -> Shape {
        let t = &self.types[self.type_ids[k] as usize];
        Shape { diameter: t.diameter, length: t.length, mass: self.masses[k] }
    }

    /// Back to the engine's configuration (centres wrapped into `[0, L)` under the Lees-Edwards rule);
    /// refused when the tilt does not belong to the strain.
    pub fn configuration(&self) -> crate::Result<Configuration> {
        let bx = LeesEdwardsBox { lengths: self.edges, strain: self.strain };
        let offset = bx.lees_edwards_offset();
        let mismatch = (offset - self.tilt).rem_euclid(self.edges.x);
        if mismatch.min(self.edges.x - mismatch) > 1e-9 * self.edges.x {
            return Err(crate::ExportError::Format(format!(
                "the cell's tilt {} is not the Lees-Edwards offset {offset} of strain {} in a box of {:?}",
                self.tilt, self.strain, self.edges
            )));
        }
        Ok(Configuration {
            bx,
            shapes: (0..self.positions.len()).map(|k| self.shape(k)).collect(),
            positions: self.positions.iter().map(|&p| bx.wrap(p - self.shift()).position).collect(),
            axes: self.axes.clone(),
        })
    }
}
