//! The model layer of irs-uav: the scenario (its fields, the paper's presets, TOML, the rule
//! table), the geometry, the channels, the propulsion power and the exact metrics of a
//! design. Every figure the solver reports is scored here, in f64; `docs/model.md` sets out
//! the equations.
//!
//! The crates above it: `irs-uav-kernels` (the data-parallel kernels), `irs-uav-solver`
//! (the blocks and the driver) and `irs-uav` (the command-line tool, output and studies).

// Index loops over slots and devices read like the model's equations.
#![allow(clippy::needless_range_loop)]
#![warn(missing_docs)]

pub mod atomic;
pub mod error;
pub mod geometry;
pub mod model;
pub mod names;
pub mod scenario;

pub use error::{Error, Result};
pub use model::{Design, Metrics};
pub use scenario::Scenario;
