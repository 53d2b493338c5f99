//! IRS phase block: per slot, the phases that maximize the served device's SINR, computed by
//! the backend's Dinkelbach-MM kernel for all slots at once.

use crate::backend::{Kernels, PhaseOutcome, PhaseSettings, PhaseTask};
use crate::error::Result;
use crate::model::Links;

/// Optimizes the phases of every slot for `devices[n]` at `positions[n]`, starting from
/// `init[n]` (empty: co-phasing).
pub fn optimize(
    kernels: &dyn Kernels,
    links: &Links,
    positions: &[[f64; 3]],
    devices: &[usize],
    init: &[Vec<f64>],
    settings: &PhaseSettings,
) -> Result<Vec<PhaseOutcome>> {
    let tasks: Vec<PhaseTask> = positions
        .iter()
        .zip(devices)
        .zip(init)
        .map(|((q, &k), theta)| PhaseTask {
            position: *q,
            device: k,
            init: theta.clone(),
        })
        .collect();
    kernels.phase_mm(links, &tasks, settings)
}

/// The phases optimized for every device in every slot: `result[k][n]`. This is what the
/// scheduling block judges each candidate with (K small problems per slot).
pub fn optimize_all_devices(
    kernels: &dyn Kernels,
    links: &Links,
    positions: &[[f64; 3]],
    current: &[usize],
    current_phases: &[Vec<f64>],
    settings: &PhaseSettings,
) -> Result<Vec<Vec<PhaseOutcome>>> {
    let k = links.devices.len();
    let n = positions.len();
    let mut tasks = Vec::with_capacity(k * n);
    for dev in 0..k {
        for (i, q) in positions.iter().enumerate() {
            tasks.push(PhaseTask {
                position: *q,
                device: dev,
                init: if current[i] == dev {
                    current_phases[i].clone()
                } else {
                    Vec::new()
                },
            });
        }
    }
    let mut out = kernels.phase_mm(links, &tasks, settings)?.into_iter();
    Ok((0..k).map(|_| out.by_ref().take(n).collect()).collect())
}
