//! The four blocks of the alternating optimization (the paper's Algorithm 2), one file each,
//! the waypoint pattern search that takes over where the trajectory's SCA stalls, and the
//! driver that alternates them.

pub mod active;
pub mod chain;
pub mod conic;
pub mod driver;
pub mod memory;
pub mod options;
pub mod phase;
pub mod power;
pub mod robust;
pub mod schedule;
pub mod trajectory;
pub mod waypoints;

pub use options::{
    ActiveRecord, Baseline, Binding, Block, IterationRecord, Progress, RobustRecord, Solution,
    SolveOptions, Status,
};

use std::ops::ControlFlow;

use crate::backend::Kernels;
use crate::error::Result;

/// Runs the alternating optimization of `scenario` on `kernels` ([`driver::solve`]); with an
/// active IRS, from the passive design of the same scenario on to the active one
/// ([`active::solve`], on the host in f64); with a robust objective (`robust_objective = "mean"` or `"worst"`), from that nominal design on
/// to the robust one ([`robust::solve`]: its phase steps run on `kernels` when they are a
/// GPU's, every other part of its blocks on the host in f64).
pub fn solve(
    scenario: &crate::scenario::Scenario,
    kernels: &dyn Kernels,
    options: &SolveOptions,
) -> Result<Solution> {
    solve_with_progress(
        scenario,
        kernels,
        options,
        Box::new(|_| ControlFlow::Continue(())),
    )
}

/// [`solve`], calling `progress` with each iteration's record of the alternating loop (of
/// the nominal solve, with a robust objective); when it breaks, the solve stops there and
/// returns the best design so far with [`Status::Stopped`] (a robust solve then skips its
/// robust rounds).
pub fn solve_with_progress(
    scenario: &crate::scenario::Scenario,
    kernels: &dyn Kernels,
    options: &SolveOptions,
    mut progress: Progress<'_>,
) -> Result<Solution> {
    if !scenario.irs_mode.is_passive() {
        active::solve(scenario, options, |passive| {
            driver::solve(passive, kernels, options, &mut progress)
        })
    } else if scenario.robust_objective.is_nominal() {
        driver::solve(scenario, kernels, options, &mut progress)
    } else {
        robust::solve(scenario, kernels, options, |nominal| {
            driver::solve(nominal, kernels, options, &mut progress)
        })
    }
}
