//! The phase step of one slot and of a batch: the slot's problem is built once
//! (`Slot`), started from the task's phases or co-phasing, and handed to the method the
//! settings choose: plain or adaptive MM ([`phase_mm`]) or the family search
//! ([`phase_family`]).

use num_complex::Complex64;
use rayon::prelude::*;

use super::mm_slot::{Slot, ratio_of};
use super::{phase_family, phase_mm};
use crate::backend::kernels::{
    Kernels, PhaseMethod, PhaseOutcome, PhaseSettings, PhaseTask, auto_stages,
};
use crate::error::Result;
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
    solve_slot_from(links, task, settings, Start::Init, trace)
}

/// Where a slot's iteration starts.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Start {
    /// The task's `init` (co-phasing where it is empty).
    Init,
    /// The better of `init` and co-phasing by their SINR ([`better_starts`]'s choice).
    Better,
}

fn solve_slot_from(
    links: &Links,
    task: &PhaseTask,
    settings: &PhaseSettings,
    start: Start,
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
    let mut v: Vec<Complex64> = if task.init.len() != m {
        slot.co_phased()
    } else if start == Start::Better {
        let [(warm, r_warm), (fresh, r_fresh)] = starts(&slot, &task.init, &mut s_j);
        if keeps_fresh(r_warm, r_fresh) {
            fresh
        } else {
            warm
        }
    } else {
        slot.iterate_of(&task.init)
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
    let mut s_j = vec![Complex64::new(0.0, 0.0); links.jammer_count()];
    let [(_, warm), (_, fresh)] = starts(&Slot::of(links, task), &task.init, &mut s_j);
    (warm, fresh)
}

/// The iterate of the phases `init` and the co-phased one on `slot`, each with its SINR per
/// watt (`s_j` is scratch): the two starts that [`better_starts`] chooses between.
fn starts(slot: &Slot, init: &[f64], s_j: &mut [Complex64]) -> [(Vec<Complex64>, f64); 2] {
    [slot.iterate_of(init), slot.co_phased()].map(|v| {
        let ratio = ratio_of(slot.amplitudes(&v, s_j), s_j);
        (v, ratio)
    })
}

/// Whether a slot starts from co-phasing rather than its warm start, given the two starts'
/// SINR: where co-phasing starts higher, or the warm start's is NaN (never kept).
fn keeps_fresh(warm: f64, fresh: f64) -> bool {
    warm.is_nan() || warm < fresh
}

/// Each task's start: its `init`, or co-phasing (an empty init) where that starts at a higher
/// SINR. One pass over the elements per task, instead of a second phase solve. The CPU
/// kernels make the same choice inside each slot's solve ([`solve_slots_from_better`]);
/// other backends make it here, on the host in f64, before their kernels run.
pub fn better_starts(links: &Links, tasks: &mut [PhaseTask]) {
    if links.elements() == 0 {
        return;
    }
    tasks.par_iter_mut().for_each(|t| {
        if t.init.len() == links.elements() {
            let (warm, fresh) = start_ratios(links, t);
            if keeps_fresh(warm, fresh) {
                t.init = Vec::new();
            }
        }
    });
}

/// [`Kernels::phase_mm_from_better`] for kernels that choose the starts on the host:
/// [`better_starts`], then their [`Kernels::phase_mm`].
pub fn phase_mm_from_host_better<K: Kernels + ?Sized>(
    kernels: &K,
    links: &Links,
    tasks: &[PhaseTask],
    settings: &PhaseSettings,
) -> Result<Vec<PhaseOutcome>> {
    let mut tasks = tasks.to_vec();
    better_starts(links, &mut tasks);
    kernels.phase_mm(links, &tasks, settings)
}

/// Solves every task with [`solve_slot`], in parallel on rayon; outcomes in task order.
pub fn solve_slots(
    links: &Links,
    tasks: &[PhaseTask],
    settings: &PhaseSettings,
) -> Vec<PhaseOutcome> {
    solve_all(links, tasks, settings, Start::Init)
}

/// [`solve_slots`] with each task started as [`better_starts`] would start it, chosen on the
/// slot's problem that the solve builds anyway (one build per task instead of two): the same
/// outcomes, bit for bit, as [`better_starts`] and then [`solve_slots`].
pub fn solve_slots_from_better(
    links: &Links,
    tasks: &[PhaseTask],
    settings: &PhaseSettings,
) -> Vec<PhaseOutcome> {
    solve_all(links, tasks, settings, Start::Better)
}

fn solve_all(
    links: &Links,
    tasks: &[PhaseTask],
    settings: &PhaseSettings,
    start: Start,
) -> Vec<PhaseOutcome> {
    tasks
        .par_iter()
        .map(|t| solve_slot_from(links, t, settings, start, None))
        .collect()
}
