//! The WGSL kernels, specialised per scene: a generated prelude (the scene's constants, and the layout of
//! `layout.rs`), then the shader files of `shaders/`, compiled into one set of pipelines per [`Variant`];
//! and the helpers that encode their dispatches.

use super::device::GpuDevice;
use super::layout::{
    fire_stop, row, scalar, status, storage_declarations, Params, REDUCE_WG, ROD_STRIDE, ROWSUM_STRIDE, SCAN_BLOCK, SCAN_PER_THREAD, SLOT_STRIDE,
    STORAGE, WG,
};
use crate::contact::LawKind;
use crate::geometry::{CROSSING_TOLERANCE, PARALLEL_TOLERANCE, REGULARISATION, SIN2_FULL, SIN2_NONE};

/// The shader files, in the order they follow the prelude (WGSL does not care; readers do).
const SHADERS: [&str; 6] = [
    include_str!("shaders/contact.wgsl"),
    include_str!("shaders/common.wgsl"),
    include_str!("shaders/verlet.wgsl"),
    include_str!("shaders/neighbour.wgsl"),
    include_str!("shaders/forces.wgsl"),
    include_str!("shaders/minimise.wgsl"),
];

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
        c("SCAN_PER_THREAD", format!("{SCAN_PER_THREAD}u"));
        c("SCAN_BLOCK", format!("{SCAN_BLOCK}u"));
        c("ROD_STRIDE", format!("{ROD_STRIDE}u"));
        c("ROWSUM_STRIDE", format!("{ROWSUM_STRIDE}u"));
        c("SLOT_STRIDE", format!("{SLOT_STRIDE}u"));
        for &(name, v) in scalar::WGSL.iter().chain(status::WGSL).chain(row::WGSL) {
            c(name, format!("{v}u"));
        }
        for &(name, v) in fire_stop::WGSL {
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
        s.push_str(&Params::wgsl());
        s.push_str(&storage_declarations());
        s
    }

    /// The full WGSL source of this variant: the prelude, then the shader files.
    pub fn source(&self) -> String {
        let mut s = self.prelude();
        for file in SHADERS {
            s.push('\n');
            s.push_str(file);
        }
        s
    }
}

/// The compute pipelines of one variant.
pub struct Pipelines {
    pub kick_drift: wgpu::ComputePipeline,
    pub kick: wgpu::ComputePipeline,
    pub schedule_rebuild: wgpu::ComputePipeline,
    pub bin_count: wgpu::ComputePipeline,
    pub bin_scan_blocks: wgpu::ComputePipeline,
    pub bin_scan_apply: wgpu::ComputePipeline,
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
/// buffers), and group 1, the indirect arguments, which only `schedule_rebuild` binds.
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
    for (k, b) in STORAGE.iter().enumerate() {
        entries.push(wgpu::BindGroupLayoutEntry {
            binding: k as u32 + 1,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: b.read_only },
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
            label: Some("rodpack schedule_rebuild"),
            bind_group_layouts: &[Some(&layouts.group0), Some(&layouts.group1)],
            immediate_size: 0,
        });
        let make = |entry: &str| {
            gpu.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(if entry == "schedule_rebuild" { &two } else { &one }),
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        Pipelines {
            kick_drift: make("kick_drift"),
            kick: make("kick"),
            schedule_rebuild: make("schedule_rebuild"),
            bin_count: make("bin_count"),
            bin_scan_blocks: make("bin_scan_blocks"),
            bin_scan_apply: make("bin_scan_apply"),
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

/// A kernel with one thread per particle.
pub fn per_particle(pass: &mut wgpu::ComputePass<'_>, pipeline: &wgpu::ComputePipeline, n: u32) {
    pass.set_pipeline(pipeline);
    pass.dispatch_workgroups(n.div_ceil(WG), 1, 1);
}

/// A kernel of one workgroup (the reductions and the scalar controls).
pub fn single(pass: &mut wgpu::ComputePass<'_>, pipeline: &wgpu::ComputePipeline) {
    debug_assert!(REDUCE_WG.is_power_of_two());
    pass.set_pipeline(pipeline);
    pass.dispatch_workgroups(1, 1, 1);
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
}
