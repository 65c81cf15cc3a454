//! Export and import of the complete state (checkpoints).
//!
//! Import rebuilds the neighbour table from the positions, puts the springs and reference overlaps back
//! into their slots, and restores the last force evaluation of every contact from the saved forces and the
//! (deterministic) contact geometry, so that the next half kick and the work integral continue exactly.

use super::{CpuBackend, RodProps, RodState};
use crate::contact::{contact_geometry, Body, PairResult};
use crate::error::EngineError;
use crate::history::ContactHistory;
use crate::network_modes::network_modes_of_state;
use crate::numerics::{check_state, unit_axis};
use crate::state::{Configuration, ContactEntry, SystemState};
use crate::time_step::check_imported_step;
use crate::vec3::{Real, Vec3};

impl CpuBackend {
    /// Rod `q` as the pair geometry reads it, at rest (the geometry of a contact of the state, not of a
    /// step of the dynamics).
    pub(super) fn body_at_rest(&self, q: usize) -> Body {
        let (r, p) = (&self.rods[q], &self.props[q]);
        Body {
            position: r.position,
            axis: r.axis,
            half_length: p.half_length,
            diameter: p.shape.diameter,
            velocity: Vec3::ZERO,
            angular_velocity: Vec3::ZERO,
        }
    }

    pub(super) fn state(&self) -> SystemState {
        let mut contacts = Vec::new();
        for i in 0..self.rods.len() {
            for (k, &j) in self.list.row(i).iter().enumerate() {
                let slot = self.list.slot(i, k);
                // a slot out of contact keeps only its flag from the last evaluation
                let r = if self.results[slot].in_contact { self.results[slot] } else { PairResult::default() };
                let spring = self.history.springs.get(slot).copied().unwrap_or(Vec3::ZERO);
                let reference_overlap = self.history.reference_overlap.get(slot).copied().unwrap_or(Real::NAN);
                if r.in_contact || spring != Vec3::ZERO || !reference_overlap.is_nan() {
                    contacts.push(ContactEntry {
                        i: i as u32,
                        j,
                        spring,
                        reference_overlap,
                        force: r.force,
                        tangential_force: r.tangential_force,
                        torque_i: r.torque_i,
                        torque_j: r.torque_j,
                        sliding: r.sliding,
                        in_contact: r.in_contact,
                    });
                }
            }
        }
        SystemState {
            configuration: Configuration {
                bx: self.bx,
                shapes: self.shapes(),
                positions: self.rods.iter().map(|r| r.position).collect(),
                axes: self.rods.iter().map(|r| r.axis).collect(),
            },
            velocities: self.rods.iter().map(|r| r.velocity).collect(),
            angular_momenta: self.rods.iter().map(|r| r.angular_momentum).collect(),
            y_images: self.rods.iter().map(|r| r.y_images).collect(),
            time: self.time,
            step: self.step,
            law: self.law,
            drive: self.drive,
            time_step: self.time_step,
            skin: self.options.numerics.skin,
            contacts,
            has_springs: self.history.has_springs(),
            has_reference: self.history.has_reference(),
            energy: self.energy,
            reference_y: self.reference_y.clone(),
        }
    }

    pub(super) fn load_state(&mut self, s: &SystemState) -> Result<(), EngineError> {
        let kind = check_state(s, self.options.numerics.box_rule)?;
        let c = &s.configuration;
        let n = c.len();
        self.options.numerics.skin = s.skin;
        self.props = c.shapes.iter().map(|&shape| RodProps { shape, half_length: 0.5 * shape.length, inertia: shape.inertia() }).collect();
        self.rods = (0..n)
            .map(|i| {
                let axis = unit_axis(c.axes[i]);
                RodState {
                    position: c.bx.wrap(c.positions[i]).position,
                    axis,
                    velocity: s.velocities[i],
                    angular_momentum: s.angular_momenta[i],
                    y_images: s.y_images[i],
                    drift: Vec3::ZERO,
                    axis_at_build: axis,
                }
            })
            .collect();
        self.bx = c.bx;
        self.time = s.time;
        self.step = s.step;
        self.law = s.law;
        self.kind = kind;
        self.drive = s.drive;
        self.time_step = s.time_step;
        self.energy = s.energy;
        self.reference_y = s.reference_y.clone();
        if let crate::state::TimeStepChoice::Fixed(dt) = s.time_step {
            let network_limit = || network_modes_of_state(s, &s.law).stability_limit();
            check_imported_step(dt, s, network_limit, self.options.numerics.unchecked_time_step)?;
        }
        self.update_time_step();
        self.history = ContactHistory::default();
        self.rebuild();

        // history and the last force of every saved contact into the new slots
        let slots = self.list.slots();
        self.history.set_springs(s.has_springs && kind.has_spring(), slots);
        if s.has_reference {
            self.history.reference_overlap = vec![Real::NAN; slots];
        }
        self.results.iter_mut().for_each(|r| *r = PairResult::default());
        let bx = self.bx;
        let offset = bx.lees_edwards_offset();
        for e in &s.contacts {
            let (i, j) = (e.i as usize, e.j as usize);
            if i >= n || j >= n || i >= j {
                return Err(EngineError::StateMismatch(format!("contact ({i}, {j}) is not a pair of this system in canonical order")));
            }
            let k =
                self.list.row(i).binary_search(&e.j).map_err(|_| {
                    EngineError::StateMismatch(format!("saved contact ({i}, {j}) is farther apart than the neighbour cut-off"))
                })?;
            let slot = self.list.slot(i, k);
            if self.history.has_springs() {
                self.history.springs[slot] = e.spring;
            }
            if self.history.has_reference() {
                self.history.reference_overlap[slot] = e.reference_overlap;
            }
            if let (true, Some(g)) = (e.in_contact, contact_geometry(&bx, offset, &self.body_at_rest(i), &self.body_at_rest(j))) {
                {
                    self.results[slot] = PairResult {
                        force: e.force,
                        tangential_force: e.tangential_force,
                        torque_i: e.torque_i,
                        torque_j: e.torque_j,
                        separation: g.separation,
                        overlap: g.overlap,
                        viscous_power: 0.0,
                        coulomb_loss: 0.0,
                        in_contact: true,
                        is_end: g.is_end,
                        sliding: e.sliding,
                    };
                }
            }
        }
        // row sums and own-row forces as the pair pass forms them, then the gather
        self.restore_rows();
        self.gather();
        if s.contacts.is_empty() {
            // a fresh configuration: evaluate the law
            self.refresh_forces();
        }
        Ok(())
    }
}
