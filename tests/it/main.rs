//! The integration tests of the `irs-uav` crate, in one binary (one link of the library
//! instead of one per file). Each module is one concern; `common` holds the oracles several
//! of them share.

// Index loops over slots and devices read like the model's equations.
#![allow(clippy::needless_range_loop)]

mod common;

mod active;
mod blocks;
mod cli;
#[cfg(not(feature = "gpu"))]
mod cpu_only;
mod demands;
#[cfg(feature = "gpu")]
mod gpu_equivalence;
mod input_fuzz;
mod inputs;
mod jammer_error;
mod jammers;
mod layers;
mod model;
mod near_field;
mod optimality;
mod phase_bits;
mod practical;
mod reproduce;
mod robust;
mod robustness;
mod scenario;
mod settings;
mod solve;
mod study;
