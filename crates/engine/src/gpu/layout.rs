//! What the host and the kernels agree on: the uniform block, the storage buffers and their bindings,
//! the strides of the per-rod and per-slot arrays, and the indices of the device's scalars and status
//! words. Each is written here once; the WGSL declarations of the generated prelude come from the same
//! lists (`kernels::source`), so the two sides cannot drift apart.

use bytemuck::{Pod, Zeroable};

/// Threads per workgroup of the per-particle kernels.
pub const WG: u32 = 64;
/// Threads of the one-workgroup-per-system reductions (a power of two).
pub const REDUCE_WG: u32 = 256;
/// f64 per rod in `rod`: position 0..3, axis 3..6, velocity 6..9, angular momentum 9..12, drift since the
/// last build 12..15, axis at the last build 15..18, the half step's velocity and angular momentum 18..24.
pub const ROD_STRIDE: usize = 24;
/// Where the state's velocity (then angular momentum) is in a rod's entries, and the half step's.
pub const ROD_VELOCITY: usize = 6;
pub const ROD_HALF_VELOCITY: usize = 18;
/// f64 per rod in `rowsum` (the fields of [`row`]).
pub const ROWSUM_STRIDE: usize = 11;
/// Bucket counts each thread of the cell scan takes, and the buckets of one scan block (one workgroup).
pub const SCAN_PER_THREAD: u32 = 4;
pub const SCAN_BLOCK: u32 = SCAN_PER_THREAD * REDUCE_WG;
/// f64 per slot in `slots` (the fields of [`slot`]).
pub const SLOT_STRIDE: usize = 17;
/// f64 per staged contact of an import (the fields of [`staged`]).
pub const STAGED_STRIDE: usize = 20;

/// Named indices into a device buffer, and their WGSL constants (`PREFIX` + name) for the prelude.
macro_rules! buffer_indices {
    ($(#[$doc:meta])* $module:ident: $ty:ty, $prefix:literal { $($(#[$item_doc:meta])* $name:ident = $value:expr,)* } $(len $len:expr)?) => {
        $(#[$doc])*
        pub mod $module {
            $($(#[$item_doc])* pub const $name: $ty = $value;)*
            $(
                /// Entries of the buffer.
                pub const LEN: usize = $len;
            )?
            /// `(WGSL name, value)` of every index, for the generated prelude.
            pub(crate) const WGSL: &[(&str, $ty)] = &[$((concat!($prefix, stringify!($name)), $name)),*];
        }
    };
}

buffer_indices! {
    /// Indices into a system's f64 scalars (`scalars[SCALAR_LEN sys + ...]`): the energy integrals, the FIRE
    /// control and the reduced observables of a sample (all a sample reads back).
    scalar: usize, "SCALAR_" {
        VIRIAL = 0,
        WORK = 1,
        VISCOUS = 2,
        COULOMB = 3,
        STRAIN_AT_BUILD = 4,
        FIRE_DT = 5,
        FIRE_ALPHA = 6,
        MIX_V = 7,
        MIX_L = 8,
        MAX_FORCE = 9,
        MAX_TORQUE = 10,
        ENERGY = 11,
        UNSTABLE_RATIO = 12,
        /// Largest motion per step (in radii or radians) above the bound, when the motion check stopped a run.
        MOTION = 13,
        /// Potential and kinetic energy at the reference point.
        REFERENCE_POTENTIAL = 14,
        REFERENCE_KINETIC = 15,
        /// FIRE's best energy and residual at its last progress (`crate::fire::StallWatch`).
        STALL_ENERGY = 16,
        STALL_RESIDUAL = 17,
        /// The first of the reduced observables (`SCALAR_OBSERVED + obs::X`).
        OBSERVED = 18,
    } len 18 + super::obs::LEN
}

buffer_indices! {
    /// Indices into a system's u32 status words (`status[STATUS_LEN sys + ...]`): counters, flags and the
    /// FIRE counters, the only words read back at the end of a call.
    status: usize, "STATUS_" {
        BUILDS = 0,
        MAX_ROW = 1,
        /// One past the step (within the call) where a run became unstable; 0 while it is stable.
        UNSTABLE_STEP = 2,
        NONFINITE_PARTICLE = 3,
        BAD_PARTICLE = 4,
        /// Why FIRE stopped ([`super::fire_stop`]); 0 while it runs.
        FIRE_DONE = 5,
        FIRE_ITERATION = 6,
        FIRE_N_POS = 7,
        FIRE_N_NEG = 8,
        /// What the control asked for: 0 continue, 1 backtrack.
        FIRE_ACTION = 9,
        FIRE_UPHILL = 10,
        TRACE_LEN = 11,
        MOTION_PARTICLE = 12,
        /// One past the step (within the call) where a build found a row longer than the capacity; the
        /// system stops there and the host resumes that step with more room.
        OVERFLOW_STEP = 13,
        /// Whether the system rebuilds its list in this step (set by `schedule_rebuild`).
        REBUILDING = 14,
        /// Saved contacts of an import that the device's rows do not list.
        MISPLACED = 15,
        /// FIRE's iteration of its last progress (`crate::fire::StallWatch`).
        FIRE_STALL_SINCE = 16,
        /// A frictional FIRE's back-step has moved the rods back and its evaluation is due or done; the kick
        /// that follows clears it (so after a row overflow the host knows which build to redo).
        FIRE_BACKSTEP = 17,
    } len 18
}

buffer_indices! {
    /// The fields of one rod's row sums (`rowsum[ROWSUM_STRIDE i + ...]`): its pairs' contributions, and the
    /// FIRE partials.
    row: usize, "ROW_" {
        VIRIAL = 0,
        VISCOUS = 1,
        COULOMB = 2,
        ELASTIC = 3,
        RATIO = 4,
        POWER = 5,
        V2 = 6,
        F2 = 7,
        L2 = 8,
        T2 = 9,
        /// Contacts of the rod (both directions), for the stability limit.
        CONTACTS = 10,
    }
}

buffer_indices! {
    /// The fields of one recorded pair evaluation (`slots[SLOT_STRIDE s + ...]`, canonical slots).
    slot: usize, "SLOT_" {
        FORCE = 0,
        TANGENTIAL = 3,
        TORQUE_I = 6,
        TORQUE_J = 9,
        SEPARATION = 12,
        OVERLAP = 15,
        /// 1 in contact, 2 sliding, 4 end contact.
        FLAGS = 16,
    }
}

buffer_indices! {
    /// The fields of one staged contact of an import (`staging[STAGED_STRIDE e + ...]`; the rods as f64).
    staged: usize, "STAGED_" {
        I = 0,
        J = 1,
        SPRING = 2,
        /// The reference overlap, -1 for none.
        REFERENCE = 5,
        FORCE = 6,
        TANGENTIAL = 9,
        TORQUE_I = 12,
        TORQUE_J = 15,
        SLIDING = 18,
        IN_CONTACT = 19,
    }
}

buffer_indices! {
    /// A rod's share of the observables (`obs[OBS_STRIDE i + ...]`), reduced per system into the scalars from
    /// `scalar::OBSERVED`: sums, except the maximum RATIO. Stresses are already divided by
    /// the volume.
    obs: usize, "OBS_" {
        /// F D / V (row-major, 9).
        STRESS = 0,
        TANGENTIAL_XY = 9,
        SIDE_XY = 10,
        END_XY = 11,
        CONTACTS = 12,
        SLIDING = 13,
        ENDS = 14,
        /// 1 for a rod in at least one end contact.
        END_RODS = 15,
        SPRING2 = 16,
        OVERLAP2 = 17,
        REFERENCE_CHANGE2 = 18,
        REFERENCE_REMAINING = 19,
        NORMAL_ENERGY = 20,
        TANGENTIAL_ENERGY = 21,
        RATIO = 22,
        /// m u u / V (row-major, 9).
        KINETIC_STRESS = 23,
        MOMENTUM = 32,
        KINETIC_TRANSLATIONAL = 35,
        KINETIC_ROTATIONAL = 36,
        NONAFFINE_Y2 = 37,
        /// `|F - F_t|`.
        NORMAL_FORCE = 38,
        /// Spring energy of every listed pair (the reference point's potential energy counts it).
        SPRING_ENERGY_ALL = 39,
    } len 40
}

buffer_indices! {
    /// Why a device minimisation stopped (`status[FIRE_DONE]`).
    fire_stop: u32, "FIRE_" {
        CONVERGED = 1,
        MAX_ITERATIONS = 2,
        NONFINITE = 3,
        UPHILL = 4,
        STALLED = 5,
    }
}

buffer_indices! {
    /// What `totals` does with an evaluation (`Params::mode`).
    totals_mode: u32, "TOTALS_" {
        /// A dynamics step: the energy budget and the instability flag.
        STEP = 0,
        /// An affine step: the work only.
        AFFINE = 1,
        /// A re-evaluation at fixed state: the virial only.
        REFRESH = 2,
        /// An evaluation of a frictional FIRE (an iteration's or a back-step's): the virial and the Coulomb
        /// losses of the springs it advanced.
        FIRE = 3,
    }
}

/// The storage buffers of bind group 0, as a type: [`Buffer`], one variant per buffer, with its WGSL name,
/// element type and access, and [`STORAGE`], every variant in binding order. The host names a buffer by
/// its variant (a mistyped name does not compile) and the WGSL declarations are generated from the same list.
macro_rules! storage_buffers {
    ($($(#[$doc:meta])* $variant:ident = $name:literal: $element:literal, $access:ident;)*) => {
        /// A storage buffer of bind group 0 (see [`STORAGE`]).
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum Buffer {
            $($(#[$doc])* $variant,)*
        }

        impl Buffer {
            /// The buffer's name in the WGSL (and its label).
            pub const fn name(self) -> &'static str {
                match self {
                    $(Buffer::$variant => $name,)*
                }
            }

            /// Its WGSL element type.
            pub const fn element(self) -> &'static str {
                match self {
                    $(Buffer::$variant => $element,)*
                }
            }

            /// Whether the kernels only read it.
            pub const fn read_only(self) -> bool {
                match self {
                    $(Buffer::$variant => storage_buffers!(@read_only $access),)*
                }
            }
        }

        /// The storage buffers of bind group 0 in binding order, from binding 1 (binding 0 is the systems'
        /// uniform blocks, [`Params`], at each step's dynamic offset). Every buffer holds the systems of a
        /// batch one after the other; `buffers.rs` creates them in this order, and the WGSL declarations are
        /// generated from it.
        pub const STORAGE: &[Buffer] = &[$(Buffer::$variant),*];
    };
    (@read_only read) => { true };
    (@read_only read_write) => { false };
}

storage_buffers! {
    /// Per rod: half length, diameter, mass, I_par, I_perp.
    Props = "props": "f64", read;
    /// Per rod: the fields of [`ROD_STRIDE`].
    Rod = "rod": "f64", read_write;
    /// Per rod: force 0..3, torque 3..6.
    ForceTorque = "ft": "f64", read_write;
    /// Per rod: y faces crossed (unwrapped Y = y + y_images Ly).
    YImages = "y_images": "i32", read_write;
    /// Rows (slot s = i * row_capacity + k): partners (all j != i, ascending, global indices).
    Neighbours = "nbr": "u32", read_write;
    /// Partners in each row.
    Count = "count": "u32", read_write;
    /// Tangential springs, `springs[3 s]`.
    Springs = "springs": "f64", read_write;
    /// Reference overlaps (-1: none).
    References = "refs": "f64", read_write;
    /// The rows being built, committed after the build.
    NewNeighbours = "new_nbr": "u32", read_write;
    NewCount = "new_count": "u32", read_write;
    NewSprings = "new_springs": "f64", read_write;
    NewReferences = "new_refs": "f64", read_write;
    /// Per rod: the fields of [`row`].
    RowSums = "rowsum": "f64", read_write;
    /// The last recorded evaluation of every pair in its canonical slot (see [`slot`]).
    Slots = "slots": "f64", read_write;
    /// Per system: the fields of [`scalar`].
    Scalars = "scalars": "f64", read_write;
    /// Per system: the words of [`status`].
    Status = "status": "atomic<u32>", read_write;
    /// FIRE's energy trace: (iteration, energy) pairs, per system.
    Trace = "trace": "f64", read_write;
    /// The sub-segment cell list of the neighbour build (layout in shaders/neighbour.wgsl): bucket counts
    /// and cursors; starts, scan blocks, members and each piece's bucket; the pieces' centres.
    CellAtomics = "cell_atomics": "atomic<u32>", read_write;
    Cells = "cells": "u32", read_write;
    Subs = "subs": "f64", read_write;
    /// Each rod's share of the observables of a sample (see [`obs`]).
    Observed = "obs": "f64", read_write;
    /// Each rod's unwrapped Y at the reference point.
    ReferenceY = "ref_y": "f64", read_write;
    /// An import's saved contacts (see [`staged`]).
    Staging = "staging": "f64", read;
}

impl Buffer {
    /// Its binding in group 0.
    pub const fn binding(self) -> u32 {
        self as u32 + 1
    }

    /// Bytes per entry.
    pub const fn element_bytes(self) -> usize {
        match self.element().as_bytes() {
            b"f64" => 8,
            _ => 4,
        }
    }
}

/// Storage buffers the kernels bind: the uniform blocks and those of group 0, and the indirect arguments in
/// group 1.
pub const STORAGE_BUFFERS: u32 = STORAGE.len() as u32 + 2;

/// The WGSL declarations of bind group 0.
pub fn storage_declarations() -> String {
    let mut s = String::from("@group(0) @binding(0) var<storage, read> params: array<Params>;\n");
    for b in STORAGE {
        let access = if b.read_only() { "read" } else { "read_write" };
        s.push_str(&format!("@group(0) @binding({}) var<storage, {access}> {}: array<{}>;\n", b.binding(), b.name(), b.element()));
    }
    s
}

/// A `#[repr(C)]` struct of `f64` and `u32` fields, and the WGSL struct of the same name and fields,
/// generated from the one list.
macro_rules! uniform_block {
    ($(#[$doc:meta])* pub struct $name:ident { $($(#[$field_doc:meta])* pub $field:ident: $ty:ident,)* }) => {
        $(#[$doc])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
        pub struct $name {
            $($(#[$field_doc])* pub $field: $ty,)*
        }

        impl $name {
            /// The WGSL struct, field for field (the Rust and WGSL names of `f64` and `u32` coincide).
            pub fn wgsl() -> String {
                let mut s = format!("struct {} {{\n", stringify!($name));
                $(s.push_str(concat!("    ", stringify!($field), ": ", stringify!($ty), ",\n"));)*
                s.push_str("}\n");
                s
            }

            /// Every field's name and byte offset, in order (to check the WGSL layout against).
            #[cfg(test)]
            pub const FIELDS: &[(&str, usize)] = &[$((stringify!($field), std::mem::offset_of!($name, $field))),*];
        }
    };
}

uniform_block! {
    /// The uniform block of one system for one step (a storage array, one entry per system, for each step of
    /// a submit at the adapter's storage offset alignment; `enter` in common.wgsl reads it into `p`).
    pub struct Params {
        pub lx: f64,
        pub ly: f64,
        pub lz: f64,
        /// Lees-Edwards offset of the box after this step's strain.
        pub offset: f64,
        pub volume: f64,
        pub dt: f64,
        pub half_dt: f64,
        /// Strain increment of this step.
        pub dg: f64,
        /// Strain rate at the force evaluation.
        pub rate: f64,
        /// Time over which springs are stretched (`dt`, or 0 for a re-evaluation).
        pub spring_dt: f64,
        /// Strain after this step.
        pub strain: f64,
        pub k_n: f64,
        pub k_t: f64,
        pub c_n: f64,
        pub c_t: f64,
        pub mu: f64,
        pub skin: f64,
        /// Bound on the centre distance of a listed pair (strain part of the rebuild rule).
        pub reach: f64,
        pub fire_tol: f64,
        pub fire_dt_max: f64,
        pub fire_dt_min: f64,
        pub fire_f_inc: f64,
        pub fire_f_dec: f64,
        pub fire_alpha_start: f64,
        pub fire_f_alpha: f64,
        /// FIRE's rotational inertia over the rods' own (`FireOptions::rotational_inertia`).
        pub fire_rotational_inertia: f64,
        /// `crate::fire::STALL_ENERGY_DECREASE` and `STALL_RESIDUAL_DECREASE`.
        pub fire_stall_energy: f64,
        pub fire_stall_residual: f64,
        /// The neighbour build's sub-segments: their longest piece, and the cut-off of their centres.
        pub sub_target: f64,
        pub cutoff: f64,
        /// Cell widths of the neighbour build's grid.
        pub cwx: f64,
        pub cwy: f64,
        pub cwz: f64,
        /// Rods per system, and systems in the batch.
        pub n: u32,
        pub systems: u32,
        /// Slots per row of the neighbour table.
        pub row_capacity: u32,
        /// 0: the system sits this step out (finished, failed, or not part of the call).
        pub live: u32,
        /// The law's terms (contact.wgsl): dashpots, a tangential spring, the Coulomb cap; the streaming
        /// term; springs kept (HISTORY); reference overlaps kept; an unwrapped Y at the reference point.
        pub damped: u32,
        pub spring: u32,
        pub cap: u32,
        pub shear: u32,
        pub history: u32,
        pub reference: u32,
        pub reference_y: u32,
        /// A dynamics step: pairs see the half step's velocities and the force pass kicks (0: a
        /// re-evaluation at fixed state, or FIRE).
        pub kick: u32,
        /// Write the per-slot results (the last evaluation of a call).
        pub record: u32,
        /// What `totals` does (`totals_mode`).
        pub mode: u32,
        /// The step redoes one stopped by a row overflow: its drift (or affine shift) is done.
        pub resume: u32,
        /// `observe_totals` marks the reference point.
        pub mark: u32,
        /// Index of the step within the call.
        pub step: u32,
        pub n_delay: u32,
        pub n_negative_max: u32,
        pub trace_every: u32,
        pub max_iterations: u32,
        pub rebuild_always: u32,
        /// Cells of the grid along x, y, z.
        pub ncx: u32,
        pub ncy: u32,
        pub ncz: u32,
        /// Buckets of the cell list, and the bits of their hash (0: one bucket per cell).
        pub buckets: u32,
        pub hash_bits: u32,
        /// Most pieces of a rod, and pieces in all.
        pub sub_max: u32,
        pub sub_total: u32,
        /// Workgroups of the cell scan.
        pub scan_blocks: u32,
        /// Entries of each system's region of `cell_atomics`, `cells`, `subs` and `trace`.
        pub atomics_stride: u32,
        pub cells_stride: u32,
        pub subs_stride: u32,
        pub trace_stride: u32,
        /// Staged contacts of an import.
        pub contacts: u32,
        /// `FireOptions::stall_iterations` (0: never).
        pub stall_iterations: u32,
        /// A frictional FIRE (`FireOptions::friction` under a spring law): the springs advance over FIRE's
        /// own step (`spring_dt` is read from `SCALAR_FIRE_DT` at a kernel's entry), the spin about the axis
        /// is kept, and a back-step is a move of its own (`fire_backstep`, then an evaluation).
        pub fire_friction: u32,
        /// The back-step's block: every kernel is a no-op unless the control asked for a back-step
        /// (`STATUS_FIRE_ACTION`), so the host can encode it in every iteration.
        pub fire_backstep: u32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The WGSL struct as naga lays it out has every field of the Rust one at the same offset, and the
    /// same size: the uniform block means the same on both sides.
    #[test]
    fn the_uniform_block_has_the_layout_the_shader_expects() {
        let module = naga::front::wgsl::parse_str(&Params::wgsl()).expect("the generated struct parses");
        let (members, span) = module
            .types
            .iter()
            .find_map(|(_, t)| match (&t.name, &t.inner) {
                (Some(name), naga::TypeInner::Struct { members, span }) if name == "Params" => Some((members.clone(), *span)),
                _ => None,
            })
            .expect("a struct Params");
        let wgsl: Vec<(String, usize)> = members.iter().map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize)).collect();
        let rust: Vec<(String, usize)> = Params::FIELDS.iter().map(|&(n, o)| (n.to_string(), o)).collect();
        assert_eq!(wgsl, rust);
        assert_eq!(span as usize, std::mem::size_of::<Params>());
    }

    /// A buffer's binding is its place in `STORAGE`, and no two buffers share a WGSL name.
    #[test]
    fn every_storage_buffer_has_its_own_binding_and_name() {
        for (k, b) in STORAGE.iter().enumerate() {
            assert_eq!(b.binding() as usize, k + 1, "{b:?}");
        }
        let mut names: Vec<&str> = STORAGE.iter().map(|b| b.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), STORAGE.len());
    }

    #[test]
    fn every_buffer_index_is_inside_its_buffer_and_used_once() {
        for (what, indices, len) in [
            ("scalar", scalar::WGSL, scalar::OBSERVED + 1),
            ("status", status::WGSL, status::LEN),
            ("row", row::WGSL, ROWSUM_STRIDE),
            ("obs", obs::WGSL, obs::LEN),
            ("slot", slot::WGSL, SLOT_STRIDE),
            ("staged", staged::WGSL, STAGED_STRIDE),
        ] {
            let mut seen: Vec<usize> = indices.iter().map(|&(_, v)| v).collect();
            seen.sort_unstable();
            seen.dedup();
            assert_eq!(seen.len(), indices.len(), "{what}: an index used twice");
            assert!(seen.iter().all(|&v| v < len), "{what}: an index past the buffer's {len} entries");
        }
    }
}
