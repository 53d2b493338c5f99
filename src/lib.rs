//! irs-uav: energy-efficient UAV data collection with an intelligent reflecting surface
//! under jamming, after Z. Ji, J. Tu, X. Guan, W. Yang, W. Yang and Q. Wu, *Energy Efficient
//! Design in IRS-Assisted UAV Data Collection System under Malicious Jamming*. The model, the
//! scenario and the corrections to the paper are in `docs/model.md`.
//!
//! Data flow: [`scenario`] → [`model`] (exact f64 physics) → [`solve`](mod@solve) (the four
//! blocks and the alternating driver, with the data-parallel kernels behind [`backend`]) →
//! [`output`].
//!
//! # Example
//!
//! Solve the paper's setup (b) on the f64 CPU kernels, with a few iterations, and read the
//! energy efficiency of the returned design:
//!
//! ```rust
//! use irs_uav::backend::cpu::CpuKernels;
//! use irs_uav::{Scenario, SolveOptions};
//!
//! let scenario = Scenario::preset("paper-b")?;
//! let options = SolveOptions { max_iterations: 3, ..SolveOptions::default() };
//! let solution = irs_uav::solve(&scenario, &CpuKernels::new(), &options)?;
//! let ee_kbit_per_j = solution.metrics.energy_efficiency_bits_per_j / 1e3;
//! assert!(ee_kbit_per_j > 1.0);
//! println!("{ee_kbit_per_j:.3} kbit/J after {} iterations", solution.history.len() - 1);
//! # Ok::<(), irs_uav::Error>(())
//! ```

// Index loops over slots and devices read like the model's equations.
#![allow(clippy::needless_range_loop)]
#![warn(missing_docs)]

pub use irs_uav_solver::{atomic, backend, check, error, geometry, model, scenario, solve};

pub mod bench;
pub mod evaluate;
pub mod output;
pub mod plot;
pub mod reproduce;
pub mod study;

pub use backend::{BackendKind, Kernels};
pub use error::{Error, Result};
pub use model::{Design, Metrics};
pub use scenario::Scenario;
pub use solve::{Baseline, Solution, SolveOptions};
