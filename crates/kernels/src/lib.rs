//! The kernel layer of irs-uav: the [`Kernels`] seam, behind which the channel gains and the
//! IRS phase update of every slot run at once, on the CPU (f64, the reference) or, with the
//! default-on `gpu` feature, on a GPU (WGSL through wgpu, f32).
//!
//! The model layer's modules are re-exported here, so that the layers above name one crate.

// Index loops over slots and devices read like the model's equations.
#![allow(clippy::needless_range_loop)]
#![warn(missing_docs)]

pub use irs_uav_model::{Design, Error, Metrics, Result, Scenario};
pub use irs_uav_model::{atomic, error, geometry, model, scenario};

pub mod backend;

pub use backend::{BackendKind, Kernels};
