//! What this machine and this build offer: `rodpack info`, the machine line of every benchmark, and the
//! GPU adapter a command opens before any work.

use anyhow::Result;
use rodpack_engine::cpu::cpu_model;
use rodpack_engine::select::BackendChoice;

pub fn info() -> Result<()> {
    println!("rodpack {}", env!("CARGO_PKG_VERSION"));
    println!("backends:");
    println!("  cpu  f64 reference, rayon-parallel, deterministic");
    println!("       device:  {}", cpu_model());
    println!("       threads: {} (rayon default)", rayon::current_num_threads());
    print_gpu_backend();
    println!("  auto resolves to: {:?}", BackendChoice::Auto.resolve());
    Ok(())
}

#[cfg(feature = "gpu")]
fn print_gpu_backend() {
    println!("  gpu  f64 WGSL kernels through wgpu; needs an adapter with SHADER_F64");
    let adapters = rodpack_engine::gpu::adapters();
    if adapters.is_empty() {
        println!("       adapters: none found (for a software Vulkan adapter: apt-get install mesa-vulkan-drivers libvulkan1)");
    }
    for a in &adapters {
        println!(
            "       adapter: {} [{} {}] SHADER_F64 {}, {} storage buffers/stage, max binding {} MiB, workgroup x {}: {}",
            a.name,
            a.backend,
            a.device_type,
            if a.shader_f64 { "yes" } else { "no" },
            a.max_storage_buffers_per_stage,
            a.max_storage_buffer_binding_size >> 20,
            a.max_compute_workgroup_size_x,
            a.usable().err().map(|e| format!("not usable ({e})")).unwrap_or_else(|| "usable".into())
        );
    }
}

#[cfg(not(feature = "gpu"))]
fn print_gpu_backend() {
    println!("  gpu  {}", rodpack_engine::error::EngineError::NoGpuBackend);
}

/// The machine line of a benchmark table.
pub fn print_machine() {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    println!("machine: {}, {} logical CPUs available, rayon default {} threads", cpu_model(), cores, rayon::current_num_threads());
}

/// Open the GPU backend's adapter before any work, so that a command is refused at once (with the adapters
/// that exist, or because the build has no GPU backend); its `gpu adapter: ...` line for the output.
pub fn gpu_adapter_line(with_driver: bool) -> Result<String> {
    #[cfg(feature = "gpu")]
    {
        let a = rodpack_engine::gpu::GpuDevice::open(None)?.adapter;
        let driver = if with_driver { format!(", driver {}", a.driver) } else { String::new() };
        Ok(format!("gpu adapter: {} [{} {}]{driver}", a.name, a.backend, a.device_type))
    }
    #[cfg(not(feature = "gpu"))]
    {
        let _ = with_driver;
        Err(rodpack_engine::error::EngineError::NoGpuBackend.into())
    }
}
