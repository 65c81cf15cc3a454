//! The state between the host mirror and the device (the CPU twin: `cpu/state_io.rs`).
//!
//! An upload lists the pairs on the host, puts every saved contact's history and last evaluation into its
//! slot, and reduces the uploaded contacts' virial on the device, so that the work integral continues
//! exactly. A download reads the state back and hands it to the mirror, whose import (the one a
//! checkpoint uses) rebuilds its own list and restores every contact's last evaluation.

use super::buffers::{DeviceState, HostArrays, Setup};
use super::kernels::{per_particle, single, Variant};
use super::layout::{scalar, status, ROD_STRIDE, SLOT_STRIDE};
use super::neighbour::{full_rows, with_slack, DeviceGrid};
use super::GpuBackend;
use crate::backend::Backend;
use crate::cpu::DeviceResults;
use crate::error::EngineError;
use crate::neighbour::{max_listed_centre_distance, NeighbourList, Segment};
use crate::state::ContactEntry;
use crate::vec3::{Real, Vec3};

/// Status words before any step: no instability, no particle flagged.
fn initial_status() -> Vec<u32> {
    let mut s = vec![0u32; status::LEN];
    s[status::NONFINITE_PARTICLE] = u32::MAX;
    s[status::BAD_PARTICLE] = u32::MAX;
    s[status::MOTION_PARTICLE] = u32::MAX;
    s
}

impl GpuBackend {
    /// Copy the mirror's state to the device, listing pairs within `skin`. `at_rest` zeroes the velocities.
    pub(super) fn upload(&mut self, skin: Real, at_rest: bool, trace_entries: usize) -> Result<(), EngineError> {
        let m = self.mirror.get_mut();
        let st = m.export_state();
        let forces = m.forces();
        let c = &st.configuration;
        let n = c.len();
        let segments: Vec<Segment> = (0..n)
            .map(|i| Segment {
                centre: c.positions[i],
                axis: c.axes[i],
                half_length: 0.5 * c.shapes[i].length,
                diameter: c.shapes[i].diameter,
            })
            .collect();
        let mut list = NeighbourList::default();
        list.build(&c.bx, &segments, skin);
        let full = full_rows(&list, n);
        let widest = full.iter().map(Vec::len).max().unwrap_or(0);
        let cap = with_slack(widest, self.options.row_slack).max(self.min_row_capacity).max(1);
        let mut nbr = vec![0u32; n * cap];
        let count: Vec<u32> = full.iter().map(|r| r.len() as u32).collect();
        for (i, row) in full.iter().enumerate() {
            nbr[i * cap..i * cap + row.len()].copy_from_slice(row);
        }
        let mut springs = vec![0.0f64; if st.has_springs { 3 * n * cap } else { 0 }];
        let mut refs = vec![-1.0f64; if st.has_reference { n * cap } else { 0 }];
        // the last evaluation of every contact, in its canonical slot (as a step records it)
        let mut slots = vec![0.0f64; SLOT_STRIDE * n * cap];
        for e in &st.contacts {
            for (a, b) in [(e.i, e.j), (e.j, e.i)] {
                let k = full[a as usize].binary_search(&b).map_err(|_| {
                    EngineError::StateMismatch(format!("contact ({}, {}) is farther apart than the neighbour cut-off", e.i, e.j))
                })?;
                let s = a as usize * cap + k;
                if st.has_springs {
                    springs[3 * s..3 * s + 3].copy_from_slice(&[e.spring.x, e.spring.y, e.spring.z]);
                }
                if st.has_reference && !e.reference_overlap.is_nan() {
                    refs[s] = e.reference_overlap;
                }
                if a == e.i && e.in_contact {
                    let o = SLOT_STRIDE * s;
                    for (v, x) in [e.force, e.tangential_force, e.torque_i, e.torque_j].iter().enumerate() {
                        slots[o + 3 * v..o + 3 * v + 3].copy_from_slice(&[x.x, x.y, x.z]);
                    }
                    slots[o + 12] = (1 + 2 * e.sliding as u32) as f64;
                }
            }
        }
        let mut props = Vec::with_capacity(5 * n);
        for s in &c.shapes {
            let inertia = s.inertia();
            props.extend_from_slice(&[0.5 * s.length, s.diameter, s.mass, inertia.parallel, inertia.perpendicular]);
        }
        let mut rod = vec![0.0f64; ROD_STRIDE * n];
        let mut ft = vec![0.0f64; 6 * n];
        for i in 0..n {
            let (u, l) = if at_rest { (Vec3::ZERO, Vec3::ZERO) } else { (st.velocities[i], st.angular_momenta[i]) };
            let r = &mut rod[ROD_STRIDE * i..ROD_STRIDE * (i + 1)];
            for (k, v) in [c.positions[i], c.axes[i], u, l, Vec3::ZERO, c.axes[i]].iter().enumerate() {
                r[3 * k..3 * k + 3].copy_from_slice(&[v.x, v.y, v.z]);
            }
            let (f, t) = (forces.forces[i], forces.torques[i]);
            ft[6 * i..6 * i + 6].copy_from_slice(&[f.x, f.y, f.z, t.x, t.y, t.z]);
        }
        let mut scalars = vec![0.0f64; scalar::LEN];
        scalars[scalar::WORK] = st.energy.work;
        scalars[scalar::VISCOUS] = st.energy.viscous_dissipation;
        scalars[scalar::COULOMB] = st.energy.coulomb_dissipation;
        scalars[scalar::STRAIN_AT_BUILD] = c.bx.strain;
        let reach = max_listed_centre_distance(&segments, skin);
        let arrays = HostArrays {
            n,
            row_capacity: cap,
            props,
            rod,
            ft,
            nbr,
            count,
            springs,
            refs,
            slots,
            scalars,
            status: initial_status(),
            trace_entries,
            grid: DeviceGrid::new(c.bx.lengths, &c.shapes, skin)?,
        };
        let setup = Setup {
            springs: st.has_springs,
            reference: st.has_reference,
            skin,
            reach,
            y_base: st.y_images.clone(),
            params_entries: self.options.steps_per_submit.max(2) as usize,
            params_stride: self.params_stride,
        };
        self.device = Some(DeviceState::create(&self.gpu, &self.layouts, &arrays, setup)?);
        self.device_valid = true;
        self.counters.neighbour_builds += 1;
        self.resume_virial(st.law.kind().map_err(EngineError::InvalidLaw)?);
        Ok(())
    }

    /// The total virial of the uploaded contacts, reduced on the device (see `resume_rows`).
    fn resume_virial(&mut self, law: crate::contact::LawKind) {
        let d = self.uploaded();
        let variant = Variant { law, shear: false, springs: d.springs, reference: d.reference };
        let n = d.n as u32;
        let params = self.base_params(&self.mirror.borrow().law());
        self.write_params(&[params]);
        self.pipelines(variant);
        let (p, d) = (&self.pipelines[&variant], self.uploaded());
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_bind_group(0, &d.bind_group, &[0]);
            per_particle(&mut pass, &p.resume_rows, n);
            single(&mut pass, &p.totals);
        }
        self.gpu.queue.submit([encoder.finish()]);
    }

    /// Rebuild the mirror from the device (after `at_rest`: FIRE, so velocities are zero).
    pub(super) fn download(&self, at_rest: bool) -> Result<(), EngineError> {
        let d = self.uploaded();
        let (g, n, cap) = (&self.gpu, d.n, d.row_capacity);
        let rod: Vec<f64> = g.read(d.buffer("rod"), ROD_STRIDE * n);
        let y_crossings: Vec<i32> = g.read(d.buffer("y_crossings"), n);
        let count: Vec<u32> = g.read(d.buffer("count"), n);
        let nbr: Vec<u32> = g.read(d.buffer("nbr"), n * cap);
        let springs: Vec<f64> = if d.springs { g.read(d.buffer("springs"), 3 * n * cap) } else { Vec::new() };
        let refs: Vec<f64> = if d.reference { g.read(d.buffer("refs"), n * cap) } else { Vec::new() };
        let slots: Vec<f64> = g.read(d.buffer("slots"), SLOT_STRIDE * n * cap);
        let scalars: Vec<f64> = g.read(d.buffer("scalars"), scalar::LEN);
        let v3 = |b: &[f64], o: usize| Vec3::new(b[o], b[o + 1], b[o + 2]);
        let mut contacts = Vec::new();
        for i in 0..n {
            for k in 0..(count[i] as usize).min(cap) {
                let j = nbr[i * cap + k] as usize;
                let s = i * cap + k;
                let flags = slots[SLOT_STRIDE * s + 12] as u32;
                if j <= i || flags & 1 == 0 {
                    continue;
                }
                let o = SLOT_STRIDE * s;
                contacts.push(ContactEntry {
                    i: i as u32,
                    j: j as u32,
                    spring: if d.springs { v3(&springs, 3 * s) } else { Vec3::ZERO },
                    reference_overlap: if d.reference && refs[s] >= 0.0 { refs[s] } else { Real::NAN },
                    force: v3(&slots, o),
                    tangential_force: v3(&slots, o + 3),
                    torque_i: v3(&slots, o + 6),
                    torque_j: v3(&slots, o + 9),
                    sliding: flags & 2 != 0,
                    in_contact: true,
                });
            }
        }
        let at =
            |k: usize| (0..n).map(|i| if at_rest && k >= 2 { Vec3::ZERO } else { v3(&rod, ROD_STRIDE * i + 3 * k) }).collect::<Vec<_>>();
        self.mirror.borrow_mut().import_device_results(DeviceResults {
            time: self.time,
            step: self.step,
            strain: self.strain,
            positions: at(0),
            axes: at(1),
            velocities: at(2),
            angular_momenta: at(3),
            y_images: d.y_base.iter().zip(&y_crossings).map(|(&b, &y)| b + y as i64).collect(),
            contacts,
            has_springs: d.springs,
            has_reference: d.reference,
            work: scalars[scalar::WORK],
            viscous_dissipation: scalars[scalar::VISCOUS],
            coulomb_dissipation: scalars[scalar::COULOMB],
        })
    }
}
