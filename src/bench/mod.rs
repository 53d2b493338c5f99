//! Measurements, never assertions: `irs-uav bench` (the two kernels, [`kernels`]),
//! `irs-uav bench --solve` (full solves by array size and slot count, [`solves`]) and
//! `irs-uav convergence` (phase iterations by method, [`convergence`]).

pub mod convergence;
pub mod kernels;
pub mod solves;

pub use kernels::*;
