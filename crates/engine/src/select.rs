//! Choosing a backend: the user's choice (`auto`, `cpu`, `gpu`), what `auto` resolves to on this machine,
//! and the constructors that turn a choice into a [`Backend`].
//!
//! The GPU backend is behind the `gpu` cargo feature (on by default); in a build without it `gpu` is
//! refused with [`EngineError::NoGpuBackend`] and `auto` resolves to the CPU.

use crate::backend::Backend;
use crate::contact::ContactParameters;
use crate::cpu::{CpuBackend, CpuOptions};
use crate::error::EngineError;
use crate::state::{Configuration, SystemState};
use serde::{Deserialize, Serialize};

/// Which backend runs a job. Written `auto`, `cpu` or `gpu` (command lines, campaign files).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BackendChoice {
    /// The GPU backend on a hardware adapter (discrete or integrated) that can run the f64 kernels;
    /// otherwise the CPU. A software adapter (Mesa lavapipe) is never chosen automatically: it runs the
    /// same kernels more slowly than the CPU reference.
    #[default]
    Auto,
    Cpu,
    Gpu,
}

/// Whether this build has the GPU backend (the `gpu` feature).
pub const GPU_BACKEND_BUILT: bool = cfg!(feature = "gpu");

impl BackendChoice {
    /// Every choice, in the order the messages list them.
    pub const ALL: [BackendChoice; 3] = [BackendChoice::Auto, BackendChoice::Cpu, BackendChoice::Gpu];

    /// The name in files and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            BackendChoice::Auto => "auto",
            BackendChoice::Cpu => "cpu",
            BackendChoice::Gpu => "gpu",
        }
    }

    /// The backend `Auto` resolves to on this machine (`Cpu` and `Gpu` resolve to themselves).
    pub fn resolve(self) -> BackendChoice {
        match self {
            BackendChoice::Auto if gpu_backend::hardware_adapter_usable() => BackendChoice::Gpu,
            BackendChoice::Auto => BackendChoice::Cpu,
            other => other,
        }
    }

    /// Refuse `Gpu` before any work starts where it cannot run: in a build without the GPU backend, or
    /// where no adapter can run the kernels (the error lists the adapters that exist). `Auto` and `Cpu`
    /// always can.
    pub fn check_available(self) -> Result<(), EngineError> {
        match self {
            BackendChoice::Gpu => gpu_backend::open_device(),
            _ => Ok(()),
        }
    }
}

impl std::fmt::Display for BackendChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // `pad`, so that table columns (`{:>7}`) line up
        f.pad(self.as_str())
    }
}

impl std::str::FromStr for BackendChoice {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        BackendChoice::ALL
            .into_iter()
            .find(|c| c.as_str() == s)
            .ok_or_else(|| format!("`{s}` is not a backend: accepted are auto, cpu and gpu"))
    }
}

/// A backend of the chosen kind continuing from `state`; `cpu` gives the threads (of the CPU backend) and
/// the numerics every backend shares (`cpu.numerics`, all the GPU backend takes).
pub fn backend_from_state(choice: BackendChoice, state: &SystemState, cpu: CpuOptions) -> Result<Box<dyn Backend>, EngineError> {
    match choice.resolve() {
        BackendChoice::Gpu => gpu_backend::from_state(state, cpu),
        _ => Ok(Box::new(CpuBackend::from_state(state, cpu)?)),
    }
}

/// A backend of the chosen kind holding `configuration` at rest under `law`; `cpu` as for
/// [`backend_from_state`].
pub fn new_backend(
    choice: BackendChoice,
    configuration: Configuration,
    law: ContactParameters,
    cpu: CpuOptions,
) -> Result<Box<dyn Backend>, EngineError> {
    match choice.resolve() {
        BackendChoice::Gpu => gpu_backend::new(configuration, law, cpu),
        _ => Ok(Box::new(CpuBackend::new(configuration, law, cpu)?)),
    }
}

/// The GPU side of the selection, present only with the `gpu` feature.
#[cfg(feature = "gpu")]
mod gpu_backend {
    use super::*;
    use crate::gpu::{GpuBackend, GpuDevice, GpuOptions};

    pub fn open_device() -> Result<(), EngineError> {
        GpuDevice::open(None).map(drop)
    }

    pub fn from_state(state: &SystemState, cpu: CpuOptions) -> Result<Box<dyn Backend>, EngineError> {
        Ok(Box::new(GpuBackend::from_state(state, GpuOptions { numerics: cpu.numerics, ..Default::default() })?))
    }

    pub fn new(configuration: Configuration, law: ContactParameters, cpu: CpuOptions) -> Result<Box<dyn Backend>, EngineError> {
        Ok(Box::new(GpuBackend::new(configuration, law, GpuOptions { numerics: cpu.numerics, ..Default::default() })?))
    }

    /// Whether the adapter the GPU backend would open is hardware (discrete or integrated).
    pub fn hardware_adapter_usable() -> bool {
        crate::gpu::usable_adapter().is_some_and(|report| report.device_type.is_hardware())
    }
}

/// A build without the GPU backend: `gpu` is refused, `auto` is the CPU.
#[cfg(not(feature = "gpu"))]
mod gpu_backend {
    use super::*;

    pub fn open_device() -> Result<(), EngineError> {
        Err(EngineError::NoGpuBackend)
    }

    pub fn from_state(_: &SystemState, _: CpuOptions) -> Result<Box<dyn Backend>, EngineError> {
        Err(EngineError::NoGpuBackend)
    }

    pub fn new(_: Configuration, _: ContactParameters, _: CpuOptions) -> Result<Box<dyn Backend>, EngineError> {
        Err(EngineError::NoGpuBackend)
    }

    pub fn hardware_adapter_usable() -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_choice_reads_back_from_its_name_on_the_command_line_and_in_files() {
        for c in BackendChoice::ALL {
            assert_eq!(c.to_string().parse::<BackendChoice>(), Ok(c));
            assert_eq!(serde_json::to_value(c).unwrap(), serde_json::json!(c.as_str()));
            assert_eq!(serde_json::from_value::<BackendChoice>(serde_json::json!(c.as_str())).unwrap(), c);
        }
        assert_eq!(format!("[{:>5}]", BackendChoice::Cpu), "[  cpu]");
        let err = "GPU".parse::<BackendChoice>().unwrap_err();
        assert!(err.contains("`GPU`") && err.contains("auto, cpu and gpu"), "{err}");
    }

    #[test]
    fn cpu_and_gpu_resolve_to_themselves_and_auto_to_one_of_them() {
        assert_eq!(BackendChoice::Cpu.resolve(), BackendChoice::Cpu);
        assert_eq!(BackendChoice::Gpu.resolve(), BackendChoice::Gpu);
        assert_ne!(BackendChoice::Auto.resolve(), BackendChoice::Auto);
        assert!(BackendChoice::Cpu.check_available().is_ok());
    }

    #[cfg(not(feature = "gpu"))]
    #[test]
    fn a_build_without_the_gpu_backend_refuses_gpu_and_runs_auto_on_the_cpu() {
        assert_eq!(BackendChoice::Auto.resolve(), BackendChoice::Cpu);
        let err = BackendChoice::Gpu.check_available().unwrap_err();
        assert!(err.to_string().contains("rebuild with --features gpu"), "{err}");
        let c = crate::packing::random_configuration(10, 1.0, 0.1, 1, crate::neighbour::DEFAULT_SKIN).unwrap();
        let made = new_backend(BackendChoice::Gpu, c, ContactParameters::elastic(), CpuOptions::default());
        assert_eq!(made.err(), Some(EngineError::NoGpuBackend));
    }
}
