//! The four blocks of the alternating optimization (the paper's Algorithm 2), one file each,
//! the waypoint pattern search that takes over where the trajectory's SCA stalls, and the
//! driver that alternates them.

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

pub use options::{Baseline, IterationRecord, RobustRecord, Solution, SolveOptions, Status};

use crate::backend::Kernels;
use crate::error::Result;

/// Runs the alternating optimization of `scenario` on `kernels` ([`driver::solve`]); with a
/// robust objective (`robust_objective = "mean"` or `"worst"`), from that nominal design on
/// to the robust one ([`robust::solve`]: its phase steps run on `kernels` when they are a
/// GPU's, every other part of its blocks on the host in f64).
pub fn solve(
    scenario: &crate::scenario::Scenario,
    kernels: &dyn Kernels,
    options: &SolveOptions,
) -> Result<Solution> {
    if scenario.robust_objective.is_nominal() {
        driver::solve(scenario, kernels, options)
    } else {
        robust::solve(scenario, kernels, options, |nominal| {
            driver::solve(nominal, kernels, options)
        })
    }
}
