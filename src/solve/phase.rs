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

/// The phase task of device `dev` at a slot's `position` as the scheduling block poses it:
/// from the slot's `current_phases` if `dev` is the `current` device it serves, else from
/// co-phasing.
fn candidate_task(
    position: [f64; 3],
    dev: usize,
    current: usize,
    current_phases: &[f64],
) -> PhaseTask {
    PhaseTask {
        position,
        device: dev,
        init: if current == dev {
            current_phases.to_vec()
        } else {
            Vec::new()
        },
    }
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
            tasks.push(candidate_task(*q, dev, current[i], &current_phases[i]));
        }
    }
    let mut out = kernels.phase_mm(links, &tasks, settings)?.into_iter();
    Ok((0..k).map(|_| out.by_ref().take(n).collect()).collect())
}

/// The ratios of [`optimize_all_devices`] without keeping its K·N·M phases: one device at
/// a time, so at most N·M phases exist at once. `result[k][n]`.
pub fn all_device_ratios(
    kernels: &dyn Kernels,
    links: &Links,
    positions: &[[f64; 3]],
    current: &[usize],
    current_phases: &[Vec<f64>],
    settings: &PhaseSettings,
) -> Result<Vec<Vec<f64>>> {
    (0..links.devices.len())
        .map(|dev| {
            let tasks: Vec<PhaseTask> = positions
                .iter()
                .enumerate()
                .map(|(i, q)| candidate_task(*q, dev, current[i], &current_phases[i]))
                .collect();
            Ok(kernels
                .phase_mm(links, &tasks, settings)?
                .into_iter()
                .map(|o| o.ratio)
                .collect())
        })
        .collect()
}

/// The phases [`optimize_all_devices`] gives `chosen[n]` in every slot, recomputed for the
/// chosen device alone: the same tasks, so the same phases (the kernels are deterministic).
pub fn chosen_device_phases(
    kernels: &dyn Kernels,
    links: &Links,
    positions: &[[f64; 3]],
    chosen: &[usize],
    current: &[usize],
    current_phases: &[Vec<f64>],
    settings: &PhaseSettings,
) -> Result<Vec<Vec<f64>>> {
    let tasks: Vec<PhaseTask> = positions
        .iter()
        .enumerate()
        .map(|(i, q)| candidate_task(*q, chosen[i], current[i], &current_phases[i]))
        .collect();
    Ok(kernels
        .phase_mm(links, &tasks, settings)?
        .into_iter()
        .map(|o| o.phases)
        .collect())
}
