//! The phase step of one slot and of a batch: the slot's problem is built once
//! (`Slot`), started from the task's phases or co-phasing, and handed to the method the
//! settings choose: plain or adaptive MM ([`phase_mm`]) or the family search
//! ([`phase_family`]).

use num_complex::Complex64;
use rayon::prelude::*;

use super::mm_slot::{Slot, ratio_of};
use super::{phase_family, phase_mm};
use crate::backend::kernels::{PhaseMethod, PhaseOutcome, PhaseSettings, PhaseTask, auto_stages};
use crate::model::Links;

/// One slot's phase sub-problem, solved in place of the shader's workgroup.
pub fn solve_slot(links: &Links, task: &PhaseTask, settings: &PhaseSettings) -> PhaseOutcome {
    solve_slot_traced(links, task, settings, None)
}

/// [`solve_slot`], pushing the ratio kept after each iteration onto `trace` (for studies of
/// the convergence, `irs-uav convergence`).
pub fn solve_slot_traced(
    links: &Links,
    task: &PhaseTask,
    settings: &PhaseSettings,
    trace: Option<&mut Vec<f64>>,
) -> PhaseOutcome {
    let m = links.elements();
    let slot = Slot::of(links, task);
    let mut s_j = vec![Complex64::new(0.0, 0.0); links.jammer_count()];
    if m == 0 {
        return PhaseOutcome {
            phases: Vec::new(),
            ratio: ratio_of(slot.amplitudes(&[], &mut s_j), &s_j),
            iterations: 0,
        };
    }
    let mut v: Vec<Complex64> = if task.init.len() == m {
        slot.iterate_of(&task.init)
    } else {
        slot.co_phased()
    };
    let s_k = slot.amplitudes(&v, &mut s_j);
    let mut ratio = ratio_of(s_k, &s_j);
    let settings = &settings.under_law(links);
    let iterations = match settings.method {
        PhaseMethod::Family => {
            phase_family::search(&slot, &mut v, s_k, &mut s_j, &mut ratio, settings, trace)
        }
        PhaseMethod::Plain | PhaseMethod::Adaptive => {
            phase_mm::iterate(&slot, &mut v, s_k, &mut s_j, &mut ratio, settings, trace)
        }
        PhaseMethod::Auto => auto(&slot, &mut v, &mut s_j, &mut ratio, settings, trace),
    };
    PhaseOutcome {
        phases: crate::model::phasor::phases_of(&v),
        ratio,
        iterations,
    }
}

/// [`PhaseMethod::Auto`] on one slot: at most
/// [`AUTO_MM_STEPS`](crate::backend::kernels::AUTO_MM_STEPS) plain MM steps; if they did not
/// stop, the family search from MM's iterate for the rest of the budget.
fn auto(
    slot: &Slot,
    v: &mut Vec<Complex64>,
    s_j: &mut Vec<Complex64>,
    ratio: &mut f64,
    settings: &PhaseSettings,
    mut trace: Option<&mut Vec<f64>>,
) -> u32 {
    let (mm, family) = auto_stages(settings);
    let s_k = slot.amplitudes(v, s_j);
    let steps = phase_mm::iterate(slot, v, s_k, s_j, ratio, &mm, trace.as_deref_mut());
    if steps < mm.max_iterations || family.max_iterations == 0 {
        return steps;
    }
    let s_k = slot.amplitudes(v, s_j);
    steps + phase_family::search(slot, v, s_k, s_j, ratio, &family, trace)
}

/// The SINR per watt of `task`'s device from its `init` phases (M entries) and from
/// co-phasing (the start of an empty init), in f64: `(init, co-phased)`. One pass over the
/// elements each, no iteration.
pub fn start_ratios(links: &Links, task: &PhaseTask) -> (f64, f64) {
    let slot = Slot::of(links, task);
    let mut s_j = vec![Complex64::new(0.0, 0.0); links.jammer_count()];
    let mut ratio = |v: &[Complex64]| {
        let s_k = slot.amplitudes(v, &mut s_j);
        ratio_of(s_k, &s_j)
    };
    let init = slot.iterate_of(&task.init);
    (ratio(&init), ratio(&slot.co_phased()))
}

/// Solves every task with [`solve_slot`], in parallel on rayon; outcomes in task order.
pub fn solve_slots(
    links: &Links,
    tasks: &[PhaseTask],
    settings: &PhaseSettings,
) -> Vec<PhaseOutcome> {
    tasks
        .par_iter()
        .map(|t| solve_slot(links, t, settings))
        .collect()
}
