//! The four blocks of the alternating optimization (the paper's Algorithm 2), one file each,
//! the waypoint pattern search that takes over where the trajectory's SCA stalls, and the
//! driver that alternates them.

pub mod conic;
pub mod driver;
pub mod memory;
pub mod options;
pub mod phase;
pub mod power;
pub mod schedule;
pub mod trajectory;
pub mod waypoints;

pub use driver::solve;
pub use options::{Baseline, IterationRecord, Solution, SolveOptions, Status};
