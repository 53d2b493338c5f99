//! The data-parallel kernels behind one seam: channel gains of all slots (and the channels
//! and weighted cascades the robust phase step reads) and the Dinkelbach-MM phase update of
//! all slots. The CPU implementation (f64, rayon across slots)
//! is the reference every other backend is compared against; the GPU implementation (f32,
//! WGSL through wgpu) must agree with it within the tolerances of `tests/gpu_equivalence.rs`.

pub mod cpu;
pub mod gpu;
pub mod kernels;

pub use kernels::{BackendKind, Kernels, PhaseMethod, PhaseOutcome, PhaseSettings, PhaseTask};

use crate::error::Result;
use crate::model::{Gains, Links};

/// Builds the kernels for a backend choice.
pub fn create(kind: BackendKind) -> Result<Box<dyn Kernels>> {
    match kind {
        BackendKind::Cpu => Ok(Box::new(cpu::CpuKernels)),
        BackendKind::Gpu => Ok(Box::new(gpu::GpuKernels::new()?)),
        BackendKind::Auto => match gpu::GpuKernels::hardware() {
            Ok(kernels) => Ok(Box::new(kernels)),
            Err(e) => Ok(Box::new(Fallback {
                reason: match e {
                    crate::Error::BackendUnavailable { reason, .. } => reason,
                    other => other.to_string(),
                },
            })),
        },
    }
}

/// The CPU kernels chosen by `auto`, with the reason in their name.
struct Fallback {
    reason: String,
}

impl Kernels for Fallback {
    fn name(&self) -> String {
        format!(
            "{} [auto: no GPU used: {}]",
            cpu::CpuKernels.name(),
            self.reason
        )
    }

    fn channel_gains(
        &self,
        links: &Links,
        positions: &[[f64; 3]],
        phases: &[Vec<f64>],
    ) -> Result<Gains> {
        cpu::CpuKernels.channel_gains(links, positions, phases)
    }

    fn phase_mm(
        &self,
        links: &Links,
        tasks: &[PhaseTask],
        settings: &PhaseSettings,
    ) -> Result<Vec<PhaseOutcome>> {
        cpu::CpuKernels.phase_mm(links, tasks, settings)
    }

    fn phase_mm_from_better(
        &self,
        links: &Links,
        tasks: &[PhaseTask],
        settings: &PhaseSettings,
    ) -> Result<Vec<PhaseOutcome>> {
        cpu::CpuKernels.phase_mm_from_better(links, tasks, settings)
    }
}
