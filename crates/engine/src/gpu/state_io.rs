//! Import and export of a system's complete state (checkpoints; the CPU twin: `cpu/state_io.rs`).
//!
//! An import writes the rods into the system's regions, lets the device build its own rows from them,
//! then puts every saved contact into its slots (springs, reference overlaps, the recorded evaluation with
//! its geometry) and gathers forces, torques and the virial from them as an evaluation forms them: the
//! next half kick and the work integral continue exactly, and nothing is listed on the host. An export
//! reads the whole state back (the only read-back larger than a few hundred bytes).

use super::layout::{scalar, slot, staged, status, totals_mode, Buffer, ROD_STRIDE, SLOT_STRIDE, STAGED_STRIDE};
use super::{Params, Systems};
use crate::error::EngineError;
use crate::network_modes::network_modes_of_state;
use crate::numerics::{check_state, unit_axis};
use crate::state::{Configuration, ContactEntry, EnergyAccumulators, SystemState, TimeStepChoice};
use crate::time_step::check_imported_step;
use crate::vec3::{Real, Vec3};

impl Systems {
    /// System `k` takes `state` (of this batch's rods and box).
    pub(super) fn import_state(&mut self, k: usize, state: &SystemState) -> Result<(), EngineError> {
        let kind = check_state(state, self.hosts[k].numerics.box_rule)?;
        let c = &state.configuration;
        if c.shapes != self.shapes || c.bx.lengths != self.lengths {
            return Err(EngineError::StateMismatch("the state holds other rods or another box than this system".into()));
        }
        if state.skin != self.hosts[k].numerics.skin && self.systems() > 1 {
            return Err(EngineError::StateMismatch(format!(
                "the state's skin {} is not the batch's {}: a batch lists every system's pairs alike",
                state.skin, self.hosts[k].numerics.skin
            )));
        }
        let n = self.n();
        for e in &state.contacts {
            if e.i as usize >= n || e.j as usize >= n || e.i >= e.j {
                return Err(EngineError::StateMismatch(format!(
                    "contact ({}, {}) is not a pair of this system in canonical order",
                    e.i, e.j
                )));
            }
        }
        let y_images: Vec<i32> = state
            .y_images
            .iter()
            .map(|&y| i32::try_from(y).map_err(|_| EngineError::StateMismatch(format!("{y} y images do not fit the device's i32"))))
            .collect::<Result<_, _>>()?;
        if let TimeStepChoice::Fixed(dt) = state.time_step {
            let network_limit = || network_modes_of_state(state, &state.law).stability_limit();
            check_imported_step(dt, state, network_limit, self.hosts[k].numerics.unchecked_time_step)?;
        }
        {
            let h = &mut self.hosts[k];
            h.law = state.law;
            h.kind = kind;
            h.drive = state.drive;
            h.time_step = state.time_step;
            h.time = state.time;
            h.step = state.step;
            h.strain = c.bx.strain;
            h.numerics.skin = state.skin;
            h.has_springs = state.has_springs && kind.has_spring();
            h.has_reference = state.has_reference;
            h.has_reference_y = !state.reference_y.is_empty();
            h.touched();
        }
        let shapes = self.shapes.clone();
        self.hosts[k].update_time_step(&shapes);
        let mut rod = vec![0.0f64; ROD_STRIDE * n];
        for i in 0..n {
            let axis = unit_axis(c.axes[i]);
            let r = &mut rod[ROD_STRIDE * i..ROD_STRIDE * (i + 1)];
            for (f, v) in [c.bx.wrap(c.positions[i]).position, axis, state.velocities[i], state.angular_momenta[i], Vec3::ZERO, axis]
                .iter()
                .enumerate()
            {
                r[3 * f..3 * f + 3].copy_from_slice(&[v.x, v.y, v.z]);
            }
        }
        let mut scalars = vec![0.0f64; scalar::LEN];
        let e = &state.energy;
        scalars[scalar::WORK] = e.work;
        scalars[scalar::VISCOUS] = e.viscous_dissipation;
        scalars[scalar::COULOMB] = e.coulomb_dissipation;
        scalars[scalar::REFERENCE_POTENTIAL] = e.reference_potential;
        scalars[scalar::REFERENCE_KINETIC] = e.reference_kinetic;
        scalars[scalar::STRAIN_AT_BUILD] = c.bx.strain;
        let staged = stage(&state.contacts);
        let contacts = state.contacts.len();
        if contacts > self.buffers.sizes.staged {
            self.resize(super::buffers::Sizes { staged: contacts, ..self.buffers.sizes })?;
        }
        let grid = self.grid(state.skin)?;
        self.fit_grid(&grid)?;
        loop {
            let b = &self.buffers;
            let g = &self.gpu;
            b.write(g, Buffer::Rod, k, 0, &rod);
            b.write(g, Buffer::YImages, k, 0, &y_images);
            b.write(g, Buffer::ReferenceY, k, 0, &state.reference_y);
            b.write(g, Buffer::Scalars, k, 0, &scalars);
            b.write(g, Buffer::Staging, 0, 0, &staged);
            for buffer in [Buffer::ForceTorque, Buffer::Count, Buffer::NewCount, Buffer::Slots, Buffer::RowSums] {
                b.clear(g, buffer, k);
            }
            self.reset_status(k);
            // the rows from scratch (nothing carried), the contacts into them, then what they exert
            let base = self.base_params(k, state.skin, &grid);
            let build = Params { rebuild_always: 1, contacts: contacts as u32, ..base };
            let refresh = Params { record: 1, mode: totals_mode::REFRESH, ..self.refresh_params(k)? };
            self.write_params(&[self.blocks_for(&[(k, build)]), self.blocks_for(&[(k, refresh)])].concat());
            let fresh = state.contacts.is_empty();
            self.submit(|pass, e| {
                e.bind(pass, 0);
                e.rebuild_alone(pass);
                super::kernels::per_item(pass, &e.p.place_contacts, contacts, e.b.sizes.systems);
                e.per_particle(pass, &e.p.gather_slots);
                if fresh {
                    // a fresh configuration: evaluate the law
                    e.bind(pass, 1);
                    e.per_particle(pass, &e.p.forces);
                }
                e.per_system(pass, &e.p.totals);
            });
            let words = self.read_status();
            if self.grow_rows_if_needed(&words, false)? {
                continue;
            }
            self.count_builds(&words);
            let misplaced = words[k][status::MISPLACED];
            if misplaced > 0 {
                return Err(EngineError::StateMismatch(format!(
                    "{misplaced} saved contact(s) are farther apart than the neighbour cut-off"
                )));
            }
            return Ok(());
        }
    }

    /// The complete state of system `k` (reads it back from the device).
    pub(super) fn export_state(&mut self, k: usize) -> SystemState {
        let (n, cap) = (self.n(), self.buffers.sizes.row_capacity);
        let (b, g, h) = (&self.buffers, &self.gpu, &self.hosts[k]);
        let rod: Vec<f64> = b.read(g, Buffer::Rod, k, 0, ROD_STRIDE * n);
        let y_images: Vec<i32> = b.read(g, Buffer::YImages, k, 0, n);
        let count: Vec<u32> = b.read(g, Buffer::Count, k, 0, n);
        let nbr: Vec<u32> = b.read(g, Buffer::Neighbours, k, 0, n * cap);
        let springs: Vec<f64> = if h.has_springs { b.read(g, Buffer::Springs, k, 0, 3 * n * cap) } else { Vec::new() };
        let refs: Vec<f64> = if h.has_reference { b.read(g, Buffer::References, k, 0, n * cap) } else { Vec::new() };
        let slots: Vec<f64> = b.read(g, Buffer::Slots, k, 0, SLOT_STRIDE * n * cap);
        let scalars: Vec<f64> = b.read(g, Buffer::Scalars, k, 0, scalar::LEN);
        let reference_y: Vec<f64> = if h.has_reference_y { b.read(g, Buffer::ReferenceY, k, 0, n) } else { Vec::new() };
        let v3 = |v: &[f64], o: usize| Vec3::new(v[o], v[o + 1], v[o + 2]);
        let first = (k * n) as u32;
        let mut contacts = Vec::new();
        for i in 0..n {
            for q in 0..(count[i] as usize).min(cap) {
                let j = (nbr[i * cap + q] - first) as usize;
                if j <= i {
                    continue;
                }
                let s = i * cap + q;
                let o = SLOT_STRIDE * s;
                let flags = slots[o + slot::FLAGS] as u32;
                let spring = if h.has_springs { v3(&springs, 3 * s) } else { Vec3::ZERO };
                let reference_overlap = if h.has_reference && refs[s] >= 0.0 { refs[s] } else { Real::NAN };
                let in_contact = flags & 1 != 0;
                if in_contact || spring != Vec3::ZERO || !reference_overlap.is_nan() {
                    contacts.push(ContactEntry {
                        i: i as u32,
                        j: j as u32,
                        spring,
                        reference_overlap,
                        force: v3(&slots, o + slot::FORCE),
                        tangential_force: v3(&slots, o + slot::TANGENTIAL),
                        torque_i: v3(&slots, o + slot::TORQUE_I),
                        torque_j: v3(&slots, o + slot::TORQUE_J),
                        sliding: flags & 2 != 0,
                        in_contact,
                    });
                }
            }
        }
        let at = |f: usize| (0..n).map(|i| v3(&rod, ROD_STRIDE * i + 3 * f)).collect::<Vec<_>>();
        SystemState {
            configuration: Configuration { bx: self.box_of(k), shapes: self.shapes.clone(), positions: at(0), axes: at(1) },
            velocities: at(2),
            angular_momenta: at(3),
            y_images: y_images.iter().map(|&y| y as i64).collect(),
            time: h.time,
            step: h.step,
            law: h.law,
            drive: h.drive,
            time_step: h.time_step,
            skin: h.numerics.skin,
            contacts,
            has_springs: h.has_springs,
            has_reference: h.has_reference,
            energy: EnergyAccumulators {
                work: scalars[scalar::WORK],
                viscous_dissipation: scalars[scalar::VISCOUS],
                coulomb_dissipation: scalars[scalar::COULOMB],
                reference_potential: scalars[scalar::REFERENCE_POTENTIAL],
                reference_kinetic: scalars[scalar::REFERENCE_KINETIC],
            },
            reference_y,
        }
    }

    /// Forces and torques of system `k` at the last evaluation.
    pub(super) fn forces(&mut self, k: usize) -> crate::backend::ForceSnapshot {
        let n = self.n();
        let ft: Vec<f64> = self.buffers.read(&self.gpu, Buffer::ForceTorque, k, 0, 6 * n);
        let v3 = |o: usize| Vec3::new(ft[o], ft[o + 1], ft[o + 2]);
        crate::backend::ForceSnapshot { forces: (0..n).map(|i| v3(6 * i)).collect(), torques: (0..n).map(|i| v3(6 * i + 3)).collect() }
    }
}

/// The saved contacts as the staging buffer holds them (`layout::staged`).
fn stage(contacts: &[ContactEntry]) -> Vec<f64> {
    let mut out = vec![0.0f64; STAGED_STRIDE * contacts.len()];
    for (e, c) in contacts.iter().enumerate() {
        let o = &mut out[STAGED_STRIDE * e..STAGED_STRIDE * (e + 1)];
        o[staged::I] = c.i as f64;
        o[staged::J] = c.j as f64;
        for (f, v) in [
            (staged::SPRING, c.spring),
            (staged::FORCE, c.force),
            (staged::TANGENTIAL, c.tangential_force),
            (staged::TORQUE_I, c.torque_i),
            (staged::TORQUE_J, c.torque_j),
        ] {
            o[f..f + 3].copy_from_slice(&[v.x, v.y, v.z]);
        }
        o[staged::REFERENCE] = if c.reference_overlap.is_nan() { -1.0 } else { c.reference_overlap };
        o[staged::SLIDING] = c.sliding as u32 as f64;
        o[staged::IN_CONTACT] = c.in_contact as u32 as f64;
    }
    out
}
