//! The solver layer of irs-uav: the four blocks (power, schedule, phases, trajectory), the
//! alternating driver that keeps only the steps that raise the exact energy efficiency, the
//! robust objectives and the local-optimality check.
//!
//! The layers below are re-exported here, so that the application names one crate.

// Index loops over slots and devices read like the model's equations.
#![allow(clippy::needless_range_loop)]
#![warn(missing_docs)]

pub use irs_uav_kernels::{BackendKind, Design, Error, Kernels, Metrics, Result, Scenario};
pub use irs_uav_kernels::{atomic, backend, error, geometry, model, scenario};

pub mod check;
pub mod solve;

pub use solve::{Baseline, Solution, SolveOptions, solve};
