//! f64 reference kernels, one module per shader, with the shader's names.

pub mod active;
pub mod channel_gain;
pub mod mm_slot;
mod one_jammer;
pub mod phase;
pub mod phase_family;
pub mod phase_mm;

use num_complex::Complex64;

use super::kernels::{Kernels, PhaseOutcome, PhaseSettings, PhaseTask, Precision, Profile};
use crate::error::Result;
use crate::model::{Gains, Links};

/// The CPU backend: rayon across slots, each slot computed sequentially.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CpuKernels {
    /// Said after the backend's name: why these kernels run (`auto` that found no GPU).
    note: Option<String>,
}

impl CpuKernels {
    /// The CPU kernels.
    pub const fn new() -> CpuKernels {
        CpuKernels { note: None }
    }

    /// The CPU kernels, with `note` after their name (`[auto: no GPU used: <why>]`).
    pub fn noted(note: impl Into<String>) -> CpuKernels {
        CpuKernels {
            note: Some(note.into()),
        }
    }
}

impl Kernels for CpuKernels {
    fn name(&self) -> String {
        let name = format!("cpu (f64, {} threads)", rayon::current_num_threads());
        match &self.note {
            Some(note) => format!("{name} {note}"),
            None => name,
        }
    }

    fn channel_gains(
        &self,
        links: &Links,
        positions: &[[f64; 3]],
        phases: &[Vec<f64>],
    ) -> Result<Gains> {
        Ok(channel_gain::channel_gains(links, positions, phases))
    }

    fn phase_mm(
        &self,
        links: &Links,
        tasks: &[PhaseTask],
        settings: &PhaseSettings,
    ) -> Result<Vec<PhaseOutcome>> {
        Ok(phase::solve_slots(links, tasks, settings))
    }

    fn phase_mm_from_better(
        &self,
        links: &Links,
        tasks: &[PhaseTask],
        settings: &PhaseSettings,
    ) -> Result<Vec<PhaseOutcome>> {
        Ok(phase::solve_slots_from_better(links, tasks, settings))
    }

    fn channels(
        &self,
        links: &Links,
        positions: &[[f64; 3]],
        phases: &[Vec<f64>],
    ) -> Result<Vec<Vec<Complex64>>> {
        Ok(channel_gain::channels(links, positions, phases))
    }

    fn weighted_cascades(
        &self,
        links: &Links,
        positions: &[[f64; 3]],
        weights: &[Vec<Complex64>],
    ) -> Result<Vec<Vec<Complex64>>> {
        Ok(channel_gain::weighted_cascades(links, positions, weights))
    }

    /// The f64 reference; its loops over slots are the batches.
    fn profile(&self) -> Profile {
        Profile {
            precision: Precision::F64,
            batches_pay: false,
        }
    }
}
