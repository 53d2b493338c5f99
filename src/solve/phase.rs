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

/// [`optimize`] twice, from `init` and from co-phasing, keeping per slot the better: after
/// the UAV moves, the old phases can start the iteration on a slow tail that a fresh start
/// avoids, and a move's gain is judged on its slots' best phases.
pub fn optimize_either_start(
    kernels: &dyn Kernels,
    links: &Links,
    positions: &[[f64; 3]],
    devices: &[usize],
    init: &[Vec<f64>],
    settings: &PhaseSettings,
) -> Result<Vec<PhaseOutcome>> {
    let warm = optimize(kernels, links, positions, devices, init, settings)?;
    let fresh = vec![Vec::new(); positions.len()];
    let cold = optimize(kernels, links, positions, devices, &fresh, settings)?;
    Ok(warm
        .into_iter()
        .zip(cold)
        .map(|(w, c)| if c.ratio > w.ratio { c } else { w })
        .collect())
}

/// The scheduling block's phase tasks for device `devices[n]` in each slot n: from the
/// slot's current phases if that is the device it serves now, else from co-phasing.
fn device_tasks(
    positions: &[[f64; 3]],
    devices: &[usize],
    current: &[usize],
    current_phases: &[Vec<f64>],
) -> Vec<PhaseTask> {
    positions
        .iter()
        .enumerate()
        .map(|(i, q)| PhaseTask {
            position: *q,
            device: devices[i],
            init: if current[i] == devices[i] {
                current_phases[i].clone()
            } else {
                Vec::new()
            },
        })
        .collect()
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
    let tasks: Vec<PhaseTask> = (0..k)
        .flat_map(|dev| device_tasks(positions, &vec![dev; n], current, current_phases))
        .collect();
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
    let n = positions.len();
    (0..links.devices.len())
        .map(|dev| {
            let tasks = device_tasks(positions, &vec![dev; n], current, current_phases);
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
    let tasks = device_tasks(positions, chosen, current, current_phases);
    Ok(kernels
        .phase_mm(links, &tasks, settings)?
        .into_iter()
        .map(|o| o.phases)
        .collect())
}
