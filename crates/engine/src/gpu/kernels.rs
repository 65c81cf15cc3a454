//! The WGSL kernels: a generated prelude (constants, and the layout of `layout.rs`), then the shader files
//! of `shaders/`, compiled into one set of pipelines; and the helpers that encode their dispatches.
//!
//! The law's terms, the streaming term and the history a system keeps are flags of its uniform block,
//! read at a kernel's entry (`enter` in common.wgsl), not compile-time constants: one set of pipelines runs
//! every system of a batch, whatever its law, and a system runs the same code alone as in a batch.

use super::device::GpuDevice;
use super::layout::{
    fire_stop, obs, row, scalar, slot, staged, status, storage_declarations, totals_mode, Params, REDUCE_WG, ROD_HALF_VELOCITY, ROD_STRIDE,
    ROD_VELOCITY, ROWSUM_STRIDE, SCAN_BLOCK, SCAN_PER_THREAD, SLOT_STRIDE, STAGED_STRIDE, STORAGE, WG,
};
use crate::geometry::{CROSSING_TOLERANCE, END_SMOOTHING, PARALLEL_TOLERANCE, REGULARISATION, SIN2_FULL, SIN2_NONE};

/// The shader files, in the order they follow the prelude (WGSL does not care; readers do).
const SHADERS: [&str; 7] = [
    include_str!("shaders/contact.wgsl"),
    include_str!("shaders/common.wgsl"),
    include_str!("shaders/verlet.wgsl"),
    include_str!("shaders/neighbour.wgsl"),
    include_str!("shaders/forces.wgsl"),
    include_str!("shaders/observe.wgsl"),
    include_str!("shaders/minimise.wgsl"),
];

fn prelude() -> String {
    let mut s = String::new();
    let mut c = |name: &str, value: String| s.push_str(&format!("const {name} = {value};\n"));
    for (name, v) in [
        ("WG", WG as usize),
        ("REDUCE_WG", REDUCE_WG as usize),
        ("SCAN_PER_THREAD", SCAN_PER_THREAD as usize),
        ("SCAN_BLOCK", SCAN_BLOCK as usize),
        ("ROD_STRIDE", ROD_STRIDE),
        ("ROD_VELOCITY", ROD_VELOCITY),
        ("ROD_HALF_VELOCITY", ROD_HALF_VELOCITY),
        ("ROWSUM_STRIDE", ROWSUM_STRIDE),
        ("SLOT_STRIDE", SLOT_STRIDE),
        ("STAGED_STRIDE", STAGED_STRIDE),
        ("OBS_STRIDE", obs::LEN),
        ("SCALAR_LEN", scalar::LEN),
        ("STATUS_LEN", status::LEN),
    ] {
        c(name, format!("{v}u"));
    }
    for &(name, v) in scalar::WGSL.iter().chain(status::WGSL).chain(row::WGSL).chain(slot::WGSL).chain(staged::WGSL).chain(obs::WGSL) {
        c(name, format!("{v}u"));
    }
    for &(name, v) in fire_stop::WGSL.iter().chain(totals_mode::WGSL) {
        c(name, format!("{v}u"));
    }
    // f64 constants as literals (naga does no f64 arithmetic in constant expressions)
    let lit = |x: f64| format!("{x:e}lf");
    c("REGULARISATION", lit(REGULARISATION));
    c("END_SMOOTHING", lit(END_SMOOTHING));
    c("SIN2_FULL", lit(SIN2_FULL));
    c("SIN2_NONE", lit(SIN2_NONE));
    c("MAX_STEP_MOTION", lit(crate::numerics::MAX_STEP_MOTION));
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

/// The full WGSL source: the prelude, then the shader files.
pub fn source() -> String {
    let mut s = prelude();
    for file in SHADERS {
        s.push('\n');
        s.push_str(file);
    }
    s
}

/// The kernels that bind the indirect arguments of the build (group 1): `schedule_rebuild`, which raises
/// them, and the kernels that run just before it and clear them.
const WRITE_INDIRECT: [&str; 7] =
    ["kick_drift", "affine_shift", "to_rest", "fire_move", "fire_backstep", "clear_indirect", "schedule_rebuild"];

/// The compute pipelines.
pub struct Pipelines {
    pub kick_drift: wgpu::ComputePipeline,
    pub affine_shift: wgpu::ComputePipeline,
    pub to_rest: wgpu::ComputePipeline,
    pub clear_indirect: wgpu::ComputePipeline,
    pub schedule_rebuild: wgpu::ComputePipeline,
    pub bin_count: wgpu::ComputePipeline,
    pub bin_scan_blocks: wgpu::ComputePipeline,
    pub bin_scan_apply: wgpu::ComputePipeline,
    pub bin_fill: wgpu::ComputePipeline,
    pub build: wgpu::ComputePipeline,
    pub commit: wgpu::ComputePipeline,
    pub forces: wgpu::ComputePipeline,
    pub totals: wgpu::ComputePipeline,
    pub place_contacts: wgpu::ComputePipeline,
    pub gather_slots: wgpu::ComputePipeline,
    pub observe_rows: wgpu::ComputePipeline,
    pub observe_totals: wgpu::ComputePipeline,
    pub mark_rows: wgpu::ComputePipeline,
    pub fire_check: wgpu::ComputePipeline,
    pub fire_power: wgpu::ComputePipeline,
    pub fire_control: wgpu::ComputePipeline,
    pub fire_backstep: wgpu::ComputePipeline,
    pub fire_kick: wgpu::ComputePipeline,
    pub fire_mix: wgpu::ComputePipeline,
    pub fire_move: wgpu::ComputePipeline,
}

/// The layouts: group 0, which every pipeline binds (the uniform blocks at a dynamic offset, then the
/// storage buffers), and group 1, the indirect arguments, which only [`WRITE_INDIRECT`] bind.
pub struct Layouts {
    pub group0: wgpu::BindGroupLayout,
    pub group1: wgpu::BindGroupLayout,
}

fn buffer_entry(binding: u32, ty: wgpu::BufferBindingType, has_dynamic_offset: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer { ty, has_dynamic_offset, min_binding_size: None },
        count: None,
    }
}

pub fn layouts(gpu: &GpuDevice) -> Layouts {
    let storage = |read_only| wgpu::BufferBindingType::Storage { read_only };
    let mut entries = vec![buffer_entry(0, storage(true), true)];
    for &b in STORAGE {
        entries.push(buffer_entry(b.binding(), storage(b.read_only()), false));
    }
    let layout = |label, entries: &[wgpu::BindGroupLayoutEntry]| {
        gpu.device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(label), entries })
    };
    Layouts { group0: layout("rodpack", &entries), group1: layout("indirect", &[buffer_entry(0, storage(false), false)]) }
}

impl Pipelines {
    pub fn new(gpu: &GpuDevice, layouts: &Layouts) -> Self {
        let module = gpu.device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("rodpack kernels"),
            source: wgpu::ShaderSource::Wgsl(source().into()),
        });
        let pipeline_layout = |label, groups: &[Option<&wgpu::BindGroupLayout>]| {
            gpu.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: groups,
                immediate_size: 0,
            })
        };
        let one = pipeline_layout("rodpack", &[Some(&layouts.group0)]);
        let two = pipeline_layout("rodpack with indirect arguments", &[Some(&layouts.group0), Some(&layouts.group1)]);
        let make = |entry: &str| {
            gpu.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(if WRITE_INDIRECT.contains(&entry) { &two } else { &one }),
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        Pipelines {
            kick_drift: make("kick_drift"),
            affine_shift: make("affine_shift"),
            to_rest: make("to_rest"),
            clear_indirect: make("clear_indirect"),
            schedule_rebuild: make("schedule_rebuild"),
            bin_count: make("bin_count"),
            bin_scan_blocks: make("bin_scan_blocks"),
            bin_scan_apply: make("bin_scan_apply"),
            bin_fill: make("bin_fill"),
            build: make("build"),
            commit: make("commit"),
            forces: make("forces"),
            totals: make("totals"),
            place_contacts: make("place_contacts"),
            gather_slots: make("gather_slots"),
            observe_rows: make("observe_rows"),
            observe_totals: make("observe_totals"),
            mark_rows: make("mark_rows"),
            fire_check: make("fire_check"),
            fire_power: make("fire_power"),
            fire_control: make("fire_control"),
            fire_backstep: make("fire_backstep"),
            fire_kick: make("fire_kick"),
            fire_mix: make("fire_mix"),
            fire_move: make("fire_move"),
        }
    }
}

/// A kernel with one thread per particle (`n`) of each of `systems` systems.
pub fn per_particle(pass: &mut wgpu::ComputePass<'_>, pipeline: &wgpu::ComputePipeline, n: usize, systems: usize) {
    per_item(pass, pipeline, n, systems);
}

/// A kernel with one thread per item of each system (staged contacts).
pub fn per_item(pass: &mut wgpu::ComputePass<'_>, pipeline: &wgpu::ComputePipeline, items: usize, systems: usize) {
    pass.set_pipeline(pipeline);
    pass.dispatch_workgroups((items as u32).div_ceil(WG).max(1), systems as u32, 1);
}

/// A kernel of one workgroup per system (the reductions and the scalar controls).
pub fn per_system(pass: &mut wgpu::ComputePass<'_>, pipeline: &wgpu::ComputePipeline, systems: usize) {
    debug_assert!(REDUCE_WG.is_power_of_two());
    pass.set_pipeline(pipeline);
    pass.dispatch_workgroups(1, systems as u32, 1);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kernels parse and validate with f64, uniformity included (no adapter needed: this runs
    /// everywhere).
    #[test]
    fn the_kernels_validate() {
        let source = source();
        let module = naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&source)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::FLOAT64)
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&source)));
    }
}
