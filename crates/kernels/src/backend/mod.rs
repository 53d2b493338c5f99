//! The data-parallel kernels behind one seam: channel gains of all slots (and the channels
//! and weighted cascades the robust phase step reads) and the Dinkelbach-MM phase update of
//! all slots. The CPU implementation (f64, rayon across slots)
//! is the reference every other backend is compared against; the GPU implementation (f32,
//! WGSL through wgpu) must agree with it within the tolerances of `tests/it/gpu_equivalence.rs`.

pub mod adapters;
pub mod cpu;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod kernels;
pub mod workload;

pub use kernels::{
    BackendKind, Kernels, PhaseMethod, PhaseOutcome, PhaseSettings, PhaseTask, Precision, Profile,
};

use crate::error::Result;

/// Builds the kernels for a backend choice.
pub fn create(kind: BackendKind) -> Result<Box<dyn Kernels>> {
    match kind {
        BackendKind::Cpu => Ok(Box::new(cpu::CpuKernels::new())),
        BackendKind::Gpu => gpu_kernels(false),
        BackendKind::Auto => match gpu_kernels(true) {
            Ok(kernels) => Ok(kernels),
            Err(e) => {
                let reason = match e {
                    crate::Error::BackendUnavailable { reason, .. } => reason,
                    other => other.to_string(),
                };
                Ok(Box::new(cpu::CpuKernels::noted(format!(
                    "[auto: no GPU used: {reason}]"
                ))))
            }
        },
    }
}

/// The GPU kernels a measurement compares with the CPU, as `bench`'s `--backend` reads it:
/// none (`cpu`), the best adapter, software ones included, or an error (`gpu`), a real GPU or
/// none (`auto`); with `phase_kernel`, the phase kernel they run.
pub fn compared_gpu(
    kind: BackendKind,
    phase_kernel: Option<adapters::PhaseKernel>,
) -> Result<Option<Box<dyn Kernels>>> {
    #[cfg(feature = "gpu")]
    {
        let gpu = match kind {
            BackendKind::Cpu => None,
            BackendKind::Gpu => Some(gpu::GpuKernels::new()?),
            BackendKind::Auto => gpu::GpuKernels::hardware().ok(),
        };
        Ok(gpu.map(|g| {
            let g = match phase_kernel {
                Some(kernel) => g.with_phase_kernel(kernel),
                None => g,
            };
            Box::new(g) as Box<dyn Kernels>
        }))
    }
    #[cfg(not(feature = "gpu"))]
    {
        let _ = phase_kernel;
        match kind {
            BackendKind::Gpu => gpu_kernels(false).map(Some),
            BackendKind::Cpu | BackendKind::Auto => Ok(None),
        }
    }
}

/// The GPU kernels on the best adapter, or (`hardware_only`) on a real GPU only.
#[cfg(feature = "gpu")]
fn gpu_kernels(hardware_only: bool) -> Result<Box<dyn Kernels>> {
    Ok(Box::new(if hardware_only {
        gpu::GpuKernels::hardware()?
    } else {
        gpu::GpuKernels::new()?
    }))
}

/// Why a build without the `gpu` feature has no GPU kernels.
#[cfg(not(feature = "gpu"))]
fn gpu_kernels(_hardware_only: bool) -> Result<Box<dyn Kernels>> {
    Err(crate::Error::BackendUnavailable {
        backend: "gpu".into(),
        reason: adapters::NO_GPU.into(),
    })
}

/// Every adapter wgpu sees, best first (the first is what `--backend gpu` uses); none in a
/// build without the `gpu` feature.
pub fn adapters() -> Vec<adapters::AdapterSummary> {
    #[cfg(feature = "gpu")]
    return gpu::adapters();
    #[cfg(not(feature = "gpu"))]
    Vec::new()
}
