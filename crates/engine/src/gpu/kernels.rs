//! The WGSL kernels, specialised per scene: a generated prelude of constants, the contact law and the
//! kernels (`shaders/`), compiled into one set of pipelines per [`Variant`].

use super::device::GpuDevice;
use crate::contact::LawKind;
use crate::geometry::{CROSSING_TOLERANCE, PARALLEL_TOLERANCE, REGULARISATION, SIN2_FULL, SIN2_NONE};
use bytemuck::{Pod, Zeroable};

/// Threads per workgroup of the per-particle kernels.
pub const WG: u32 = 64;
/// Threads of the one-workgroup reductions (a power of two).
pub const REDUCE_WG: u32 = 256;
/// f64 per particle in `rod`, per particle in `rowsum`, per slot in `slots`.
pub const RS: usize = 20;
pub const RW: usize = 10;
pub const SW: usize = 13;

/// Indices into the f64 control buffer `ctl`.
pub mod ctl {
    pub const VIRIAL: usize = 0;
    pub const WORK: usize = 1;
    pub const VISCOUS: usize = 2;
    pub const COULOMB: usize = 3;
    pub const STRAIN_AT_BUILD: usize = 4;
    pub const FIRE_DT: usize = 5;
    pub const FIRE_ALPHA: usize = 6;
    pub const MIX_V: usize = 7;
    pub const MIX_L: usize = 8;
    pub const MAX_FORCE: usize = 9;
    pub const MAX_TORQUE: usize = 10;
    pub const ENERGY: usize = 11;
    pub const UNSTABLE_RATIO: usize = 12;
    /// Largest motion per step (in radii or radians) above the bound, when the motion check stopped a run.
    pub const MOTION: usize = 13;
    pub const LEN: usize = 16;
}

/// Indices into the u32 control buffer `ctlu`.
pub mod cu {
    pub const BUILDS: usize = 0;
    pub const MAX_ROW: usize = 1;
    pub const UNSTABLE_STEP: usize = 2;
    pub const NONFINITE_PARTICLE: usize = 3;
    pub const BAD_PARTICLE: usize = 4;
    pub const FIRE_DONE: usize = 5;
    pub const FIRE_ITERATION: usize = 6;
    pub const FIRE_N_POS: usize = 7;
    pub const FIRE_N_NEG: usize = 8;
    pub const FIRE_ACTION: usize = 9;
    pub const FIRE_UPHILL: usize = 10;
    pub const TRACE_LEN: usize = 11;
    pub const MOTION_PARTICLE: usize = 12;
    pub const LEN: usize = 16;
}

/// Why a device minimisation stopped (`ctlu[FIRE_DONE]`).
pub const FIRE_CONVERGED: u32 = 1;
pub const FIRE_MAX_ITERATIONS: u32 = 2;
pub const FIRE_NONFINITE: u32 = 3;
pub const FIRE_UPHILL: u32 = 4;

/// Row-sum fields (`rowsum[RW i + ...]`).
const ROWS: [(&str, usize); 10] = [
    ("ROW_VIRIAL", 0),
    ("ROW_VISCOUS", 1),
    ("ROW_COULOMB", 2),
    ("ROW_ELASTIC", 3),
    ("ROW_RATIO", 4),
    ("ROW_POWER", 5),
    ("ROW_V2", 6),
    ("ROW_F2", 7),
    ("ROW_L2", 8),
    ("ROW_T2", 9),
];

/// The uniform block of one step (one 256-byte-aligned entry per step of a submit); the WGSL struct of
/// the same name is generated from [`Params::WGSL`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct Params {
    pub lx: f64,
    pub ly: f64,
    pub lz: f64,
    /// Lees-Edwards offset of the box after this step's strain.
    pub offset: f64,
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
    /// Cell widths of the neighbour build's grid.
    pub cwx: f64,
    pub cwy: f64,
    pub cwz: f64,
    pub n: u32,
    pub cap: u32,
    /// Write the per-slot results (the last step of a call).
    pub record: u32,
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
    pub pad: [u32; 2],
}

impl Params {
    const WGSL: &'static str = "struct Params {
    lx: f64, ly: f64, lz: f64, offset: f64, dt: f64, half_dt: f64, dg: f64, rate: f64,
    spring_dt: f64, strain: f64, k_n: f64, k_t: f64, c_n: f64, c_t: f64, mu: f64, skin: f64,
    reach: f64, fire_tol: f64, fire_dt_max: f64, fire_dt_min: f64, fire_f_inc: f64, fire_f_dec: f64,
    fire_alpha_start: f64, fire_f_alpha: f64, cwx: f64, cwy: f64, cwz: f64,
    n: u32, cap: u32, record: u32, step: u32, n_delay: u32, n_negative_max: u32, trace_every: u32,
    max_iterations: u32, rebuild_always: u32, ncx: u32, ncy: u32, ncz: u32, pad0: u32, pad1: u32,
}
";
}

/// What a scene needs compiled in: the law's terms, the streaming term, the history buffers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Variant {
    pub law: LawKind,
    pub shear: bool,
    /// Springs are allocated (and carried across rebuilds), whether or not this law stretches them.
    pub springs: bool,
    /// Reference overlaps are tracked.
    pub reference: bool,
}

impl Variant {
    fn prelude(&self) -> String {
        let (damped, spring, cap) = match self.law {
            LawKind::Elastic => (false, false, false),
            LawKind::ViscousTangential => (true, false, false),
            LawKind::CappedSpring => (true, true, true),
            LawKind::UncappedSpring => (true, true, false),
        };
        let mut s = String::new();
        let mut c = |name: &str, value: String| s.push_str(&format!("const {name} = {value};\n"));
        c("DAMPED", damped.to_string());
        c("SPRING", (spring && self.springs).to_string());
        c("CAP", cap.to_string());
        c("SHEAR", self.shear.to_string());
        c("HISTORY", self.springs.to_string());
        c("REFERENCE", self.reference.to_string());
        c("WG", format!("{WG}u"));
        c("REDUCE_WG", format!("{REDUCE_WG}u"));
        c("RS", format!("{RS}u"));
        c("RW", format!("{RW}u"));
        c("SW", format!("{SW}u"));
        for (name, v) in ROWS {
            c(name, format!("{v}u"));
        }
        for (name, v) in [
            ("CTL_VIRIAL", ctl::VIRIAL),
            ("CTL_WORK", ctl::WORK),
            ("CTL_VISCOUS", ctl::VISCOUS),
            ("CTL_COULOMB", ctl::COULOMB),
            ("CTL_STRAIN_AT_BUILD", ctl::STRAIN_AT_BUILD),
            ("CTL_FIRE_DT", ctl::FIRE_DT),
            ("CTL_FIRE_ALPHA", ctl::FIRE_ALPHA),
            ("CTL_MIX_V", ctl::MIX_V),
            ("CTL_MIX_L", ctl::MIX_L),
            ("CTL_MAX_FORCE", ctl::MAX_FORCE),
            ("CTL_MAX_TORQUE", ctl::MAX_TORQUE),
            ("CTL_ENERGY", ctl::ENERGY),
            ("CTL_UNSTABLE_RATIO", ctl::UNSTABLE_RATIO),
            ("CTL_MOTION", ctl::MOTION),
            ("CU_BUILDS", cu::BUILDS),
            ("CU_MAX_ROW", cu::MAX_ROW),
            ("CU_UNSTABLE_STEP", cu::UNSTABLE_STEP),
            ("CU_NONFINITE_PARTICLE", cu::NONFINITE_PARTICLE),
            ("CU_BAD_PARTICLE", cu::BAD_PARTICLE),
            ("CU_FIRE_DONE", cu::FIRE_DONE),
            ("CU_FIRE_ITERATION", cu::FIRE_ITERATION),
            ("CU_FIRE_N_POS", cu::FIRE_N_POS),
            ("CU_FIRE_N_NEG", cu::FIRE_N_NEG),
            ("CU_FIRE_ACTION", cu::FIRE_ACTION),
            ("CU_FIRE_UPHILL", cu::FIRE_UPHILL),
            ("CU_TRACE_LEN", cu::TRACE_LEN),
            ("CU_MOTION_PARTICLE", cu::MOTION_PARTICLE),
        ] {
            c(name, format!("{v}u"));
        }
        for (name, v) in [
            ("FIRE_CONVERGED", FIRE_CONVERGED),
            ("FIRE_MAX_ITERATIONS", FIRE_MAX_ITERATIONS),
            ("FIRE_NONFINITE", FIRE_NONFINITE),
            ("FIRE_UPHILL", FIRE_UPHILL),
        ] {
            c(name, format!("{v}u"));
        }
        // f64 constants as literals (naga does no f64 arithmetic in constant expressions)
        let lit = |x: f64| format!("{x:e}lf");
        c("REGULARISATION", lit(REGULARISATION));
        c("SIN2_FULL", lit(SIN2_FULL));
        c("SIN2_NONE", lit(SIN2_NONE));
        c("MAX_STEP_MOTION", lit(crate::cpu::MAX_STEP_MOTION));
        c("PARALLEL_TOLERANCE", lit(PARALLEL_TOLERANCE));
        c("CROSSING_TOLERANCE", lit(CROSSING_TOLERANCE));
        // Taylor coefficients: sin r = r (1 + sum_k SIN_Ck r^2k), cos r = 1 + sum_k COS_Ck r^2k
        let (mut fs, mut fc) = (1.0f64, 1.0f64);
        let (mut sin_c, mut cos_c) = (Vec::new(), Vec::new());
        for k in 1..=10 {
            fs *= -((2 * k) as f64) * ((2 * k + 1) as f64);
            fc *= -((2 * k - 1) as f64) * ((2 * k) as f64);
            sin_c.push(lit(1.0 / fs));
            cos_c.push(lit(1.0 / fc));
        }
        c("SIN_C", format!("array<f64, 10>({})", sin_c.join(", ")));
        c("COS_C", format!("array<f64, 10>({})", cos_c.join(", ")));
        s.push_str(Params::WGSL);
        s
    }

    /// The full WGSL source of this variant.
    pub fn source(&self) -> String {
        format!("{}\n{}\n{}", self.prelude(), include_str!("shaders/contact.wgsl"), include_str!("shaders/kernels.wgsl"))
    }
}

/// The compute pipelines of one variant.
pub struct Pipelines {
    pub kick_drift: wgpu::ComputePipeline,
    pub kick: wgpu::ComputePipeline,
    pub decide: wgpu::ComputePipeline,
    pub bin_count: wgpu::ComputePipeline,
    pub bin_scan: wgpu::ComputePipeline,
    pub bin_fill: wgpu::ComputePipeline,
    pub build: wgpu::ComputePipeline,
    pub commit: wgpu::ComputePipeline,
    pub forces: wgpu::ComputePipeline,
    pub totals: wgpu::ComputePipeline,
    pub resume_rows: wgpu::ComputePipeline,
    pub fire_check: wgpu::ComputePipeline,
    pub fire_power: wgpu::ComputePipeline,
    pub fire_control: wgpu::ComputePipeline,
    pub fire_kick: wgpu::ComputePipeline,
    pub fire_mix: wgpu::ComputePipeline,
    pub fire_move: wgpu::ComputePipeline,
}

/// The layouts: group 0, which every pipeline binds (a dynamic-offset uniform, then the storage
/// buffers), and group 1, the indirect arguments, which only `decide` binds.
pub struct Layouts {
    pub group0: wgpu::BindGroupLayout,
    pub group1: wgpu::BindGroupLayout,
}

pub fn layouts(gpu: &GpuDevice) -> Layouts {
    let indirect = wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: false },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    Layouts {
        group0: group0_layout(gpu),
        group1: gpu.device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some("indirect"), entries: &[indirect] }),
    }
}

fn group0_layout(gpu: &GpuDevice) -> wgpu::BindGroupLayout {
    let mut entries = vec![wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: true,
            min_binding_size: std::num::NonZeroU64::new(std::mem::size_of::<Params>() as u64),
        },
        count: None,
    }];
    for b in 1..=super::device::GROUP0_STORAGE_BUFFERS {
        entries.push(wgpu::BindGroupLayoutEntry {
            binding: b,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: b == 1 },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        });
    }
    gpu.device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some("rodpack"), entries: &entries })
}

impl Pipelines {
    pub fn new(gpu: &GpuDevice, layouts: &Layouts, variant: Variant) -> Self {
        let module = gpu.device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("rodpack kernels"),
            source: wgpu::ShaderSource::Wgsl(variant.source().into()),
        });
        let one = gpu.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("rodpack"),
            bind_group_layouts: &[Some(&layouts.group0)],
            immediate_size: 0,
        });
        let two = gpu.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("rodpack decide"),
            bind_group_layouts: &[Some(&layouts.group0), Some(&layouts.group1)],
            immediate_size: 0,
        });
        let make = |entry: &str| {
            gpu.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(if entry == "decide" { &two } else { &one }),
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        Pipelines {
            kick_drift: make("kick_drift"),
            kick: make("kick"),
            decide: make("decide"),
            bin_count: make("bin_count"),
            bin_scan: make("bin_scan"),
            bin_fill: make("bin_fill"),
            build: make("build"),
            commit: make("commit"),
            forces: make("forces"),
            totals: make("totals"),
            resume_rows: make("resume_rows"),
            fire_check: make("fire_check"),
            fire_power: make("fire_power"),
            fire_control: make("fire_control"),
            fire_kick: make("fire_kick"),
            fire_mix: make("fire_mix"),
            fire_move: make("fire_move"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every variant parses and validates with f64 (no adapter needed: this runs everywhere).
    #[test]
    fn every_variant_validates() {
        let laws = [LawKind::Elastic, LawKind::ViscousTangential, LawKind::CappedSpring, LawKind::UncappedSpring];
        for law in laws {
            for bits in 0..8u32 {
                let v = Variant { law, shear: bits & 1 != 0, springs: bits & 2 != 0, reference: bits & 4 != 0 };
                let source = v.source();
                let module = naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| panic!("{v:?}: {}", e.emit_to_string(&source)));
                naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::FLOAT64)
                    .validate(&module)
                    .unwrap_or_else(|e| panic!("{v:?}: {}", e.emit_to_string(&source)));
            }
        }
    }

    #[test]
    fn the_uniform_block_has_the_size_the_shader_expects() {
        // 27 f64 and 14 u32, no padding
        assert_eq!(std::mem::size_of::<Params>(), 27 * 8 + 14 * 4);
    }
}
