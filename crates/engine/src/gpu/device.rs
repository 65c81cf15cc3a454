//! Adapters and the device: which adapters exist, which can run the f64 kernels, and the helpers that
//! move data between host and device.

use super::layout::STORAGE_BUFFERS;
use crate::error::EngineError;
use serde::Serialize;

/// What `rodpack info` reports about one adapter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AdapterReport {
    pub name: String,
    /// `Vulkan`, `Metal`, `Dx12`, `Gl`.
    pub backend: String,
    /// Discrete, integrated, virtual, software (`Cpu`, such as Mesa lavapipe) or other.
    pub device_type: DeviceKind,
    pub driver: String,
    /// Whether the adapter offers SHADER_F64, which the kernels need.
    pub shader_f64: bool,
    pub max_storage_buffers_per_stage: u32,
    pub max_storage_buffer_binding_size: u64,
    pub max_compute_workgroup_size_x: u32,
}

impl AdapterReport {
    /// Whether the f64 kernels can run on this adapter, or why not.
    pub fn usable(&self) -> Result<(), String> {
        if !self.shader_f64 {
            return Err("no SHADER_F64".into());
        }
        if self.max_storage_buffers_per_stage < STORAGE_BUFFERS {
            return Err(format!("{} storage buffers per stage, {STORAGE_BUFFERS} needed", self.max_storage_buffers_per_stage));
        }
        Ok(())
    }
}

/// The kind of an adapter, in wgpu's words; the variants are in the order of preference (discrete
/// first). Shown and serialised as wgpu names it (`DiscreteGpu`, ...).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub enum DeviceKind {
    DiscreteGpu,
    IntegratedGpu,
    VirtualGpu,
    Cpu,
    Other,
}

impl DeviceKind {
    fn of(t: wgpu::DeviceType) -> Self {
        match t {
            wgpu::DeviceType::DiscreteGpu => DeviceKind::DiscreteGpu,
            wgpu::DeviceType::IntegratedGpu => DeviceKind::IntegratedGpu,
            wgpu::DeviceType::VirtualGpu => DeviceKind::VirtualGpu,
            wgpu::DeviceType::Cpu => DeviceKind::Cpu,
            wgpu::DeviceType::Other => DeviceKind::Other,
        }
    }

    /// A hardware GPU (discrete or integrated), not a software or virtual one.
    pub fn is_hardware(self) -> bool {
        matches!(self, DeviceKind::DiscreteGpu | DeviceKind::IntegratedGpu)
    }
}

impl std::fmt::Display for DeviceKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Debug::fmt(self, f)
    }
}

fn instance() -> wgpu::Instance {
    let mut d = wgpu::InstanceDescriptor::new_without_display_handle();
    d.backends = wgpu::Backends::all();
    wgpu::Instance::new(d)
}

fn report(a: &wgpu::Adapter) -> AdapterReport {
    let i = a.get_info();
    let l = a.limits();
    AdapterReport {
        name: i.name,
        backend: format!("{:?}", i.backend),
        device_type: DeviceKind::of(i.device_type),
        driver: format!("{} {}", i.driver, i.driver_info).trim().to_string(),
        shader_f64: a.features().contains(wgpu::Features::SHADER_F64),
        max_storage_buffers_per_stage: l.max_storage_buffers_per_shader_stage,
        max_storage_buffer_binding_size: l.max_storage_buffer_binding_size,
        max_compute_workgroup_size_x: l.max_compute_workgroup_size_x,
    }
}

/// Every adapter wgpu finds on this machine.
pub fn adapters() -> Vec<AdapterReport> {
    let instance = instance();
    pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all())).iter().map(report).collect()
}

/// Whether some adapter can run the kernels (for `backend: auto` and for tests that need one).
pub fn usable_adapter() -> Option<AdapterReport> {
    adapters().into_iter().filter(|a| a.usable().is_ok()).min_by_key(|a| a.device_type)
}

/// Test support: whether the GPU tests can run on this machine, and what becomes of them when they cannot.
#[derive(Clone, Debug, PartialEq)]
pub enum GpuTestGate {
    /// A usable adapter is there: they run.
    Run,
    /// No usable adapter, and `RODPACK_REQUIRE_GPU=1` is not set: they are skipped, for this reason
    /// (the test harness of `crates/engine/tests/common/harness.rs` reports them as ignored).
    Skip(String),
    /// No usable adapter, but `RODPACK_REQUIRE_GPU=1` is set (CI and `scripts/test`, which install Mesa
    /// lavapipe): they fail, for this reason.
    Fail(String),
}

/// The gate of the GPU tests on this machine (see [`GpuTestGate`]).
pub fn gpu_test_gate() -> GpuTestGate {
    if usable_adapter().is_some() {
        return GpuTestGate::Run;
    }
    let why = format!("no adapter with SHADER_F64 (adapters: {:?})", adapters());
    if std::env::var("RODPACK_REQUIRE_GPU").as_deref() == Ok("1") {
        GpuTestGate::Fail(format!("{why}, but RODPACK_REQUIRE_GPU=1"))
    } else {
        GpuTestGate::Skip(why)
    }
}

/// The device and queue of the chosen adapter.
pub struct GpuDevice {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter: AdapterReport,
    pub limits: wgpu::Limits,
}

impl GpuDevice {
    /// Open the preferred usable adapter (discrete, then integrated, then software), or the first whose
    /// name contains `name`. Refused with the list of adapters when none can run the f64 kernels.
    pub fn open(name: Option<&str>) -> Result<Self, EngineError> {
        let instance = instance();
        let all = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        let listing = || {
            if all.is_empty() {
                "no adapters at all (on Linux, install a Vulkan driver: for a software one, apt-get install mesa-vulkan-drivers libvulkan1)"
                    .to_string()
            } else {
                all.iter()
                    .map(|a| {
                        let r = report(a);
                        format!("{} [{} {}]: {}", r.name, r.backend, r.device_type, r.usable().err().unwrap_or_else(|| "usable".into()))
                    })
                    .collect::<Vec<_>>()
                    .join("; ")
            }
        };
        let chosen = all
            .iter()
            .filter(|a| report(a).usable().is_ok())
            .filter(|a| name.is_none_or(|n| a.get_info().name.contains(n)))
            .min_by_key(|a| DeviceKind::of(a.get_info().device_type));
        let Some(adapter) = chosen else {
            return Err(EngineError::NoAdapter(format!(
                "the GPU backend needs an adapter with SHADER_F64 and {STORAGE_BUFFERS} storage buffers per stage{}; found: {}. \
                 NVIDIA and AMD Vulkan drivers offer f64, as does Mesa's software lavapipe; use --backend cpu otherwise",
                name.map(|n| format!(" whose name contains '{n}'")).unwrap_or_default(),
                listing()
            )));
        };
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("rodpack"),
            required_features: wgpu::Features::SHADER_F64,
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| EngineError::NoAdapter(format!("cannot open {}: {e}", adapter.get_info().name)))?;
        Ok(GpuDevice { device, queue, adapter: report(adapter), limits })
    }

    /// A storage buffer holding `data` (at least 16 bytes, so that empty scenes still bind).
    pub fn storage<T: bytemuck::Pod>(&self, label: &str, data: &[T], extra: wgpu::BufferUsages) -> wgpu::Buffer {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let size = (bytes.len() as u64).max(16).next_multiple_of(8);
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST | extra,
            mapped_at_creation: false,
        });
        if !bytes.is_empty() {
            self.queue.write_buffer(&buffer, 0, bytes);
        }
        buffer
    }

    /// A zeroed storage buffer of `bytes` (at least 16, so that empty regions still bind).
    pub fn zeroed(&self, label: &str, bytes: u64) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.max(16).next_multiple_of(8),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    /// Copy `buffer` back to the host (waits for the device).
    pub fn read<T: bytemuck::Pod>(&self, buffer: &wgpu::Buffer, len: usize) -> Vec<T> {
        self.read_range(buffer, 0, len * std::mem::size_of::<T>())
    }

    /// Copy `bytes` of `buffer` from `offset` back to the host (waits for the device).
    pub fn read_range<T: bytemuck::Pod>(&self, buffer: &wgpu::Buffer, offset: u64, bytes: usize) -> Vec<T> {
        let size = bytes as u64;
        if size == 0 {
            return Vec::new();
        }
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("read-back"),
            size: size.next_multiple_of(8),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = self.device.create_command_encoder(&Default::default());
        encoder.copy_buffer_to_buffer(buffer, offset, &staging, 0, size.next_multiple_of(4));
        self.queue.submit([encoder.finish()]);
        staging.map_async(wgpu::MapMode::Read, .., |r| r.expect("mapping a read-back buffer"));
        self.device.poll(wgpu::PollType::wait_indefinitely()).expect("waiting for the device");
        let data = bytemuck::cast_slice::<u8, T>(&staging.get_mapped_range(..size).expect("mapped read-back")[..]).to_vec();
        staging.unmap();
        data
    }

    /// Wait until the device has done everything submitted.
    pub fn wait(&self) {
        self.device.poll(wgpu::PollType::wait_indefinitely()).expect("waiting for the device");
    }
}
