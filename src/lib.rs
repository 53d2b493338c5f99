//! irs-uav: energy-efficient UAV data collection with an intelligent reflecting surface
//! under jamming, after `shared/paper/irs-uav-anti-jamming-ee.tex`.
//!
//! Data flow: [`scenario`] → [`model`] (exact f64 physics) → [`solve`] (the four blocks and
//! the alternating driver, with the data-parallel kernels behind [`backend`]) → [`output`].

// Index loops over slots and devices read like the model's equations.
#![allow(clippy::needless_range_loop)]

pub mod backend;
pub mod bench;
pub mod error;
pub mod model;
pub mod output;
pub mod reproduce;
pub mod scenario;
pub mod solve;

pub use backend::{BackendKind, Kernels};
pub use error::{Error, Result};
pub use model::{Design, Metrics};
pub use scenario::Scenario;
pub use solve::{Baseline, Solution, SolveOptions, solve};
