//! The seam between the solver and the backends: the kernels' trait, their tasks, settings
//! and outcomes, and the choice of backend.

use std::fmt;
use std::str::FromStr;

use crate::error::{Error, Result};
use crate::model::{Gains, Links};

/// One phase sub-problem: the slot's UAV position, the device to serve, and a start.
#[derive(Clone, Debug)]
pub struct PhaseTask {
    /// The UAV's position in the slot (its end waypoint), in m.
    pub position: [f64; 3],
    /// Index of the device whose SINR the phases maximize.
    pub device: usize,
    /// Starting phases (M entries), or empty to start from co-phasing with the direct link.
    pub init: Vec<f64>,
}

/// The step of the per-slot phase iterations (docs/model.md, "Phases").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PhaseMethod {
    /// The paper's MM step (the default): the surrogate's curvature is λ_max(Φ), a
    /// majorizer, so every step is monotone. Its steps shrink as M grows.
    #[default]
    Plain,
    /// The same closed-form step with the curvature scaled by an adaptive factor in (0, 1]:
    /// halved after each step that raises the SINR, quadrupled (up to 1, the MM step) after
    /// one that would lower it, which is then not taken. Monotone, and at factor 1 it is the
    /// MM step. Opt-in (`--phase-method adaptive`): much faster on large arrays, but its
    /// bolder steps make the f32 and f64 paths part on slow tails (docs/model.md).
    Adaptive,
    /// Gauss–Newton over the 2J + 1 parameters of the stationary family
    /// v_i = e^{jφ} normalize(x̄_k,i − Σ_j t_j x̄_j,i), with every step checked on the exact
    /// SINR (monotone, unit modulus, O(J² M) per iteration), each refused step followed by
    /// an adaptive MM step. Its iteration count does not grow with M: at most 30 to within
    /// 1e-3 dB on the presets' straight lines from M = 150 to 2^20, where plain MM does not
    /// get there in 20 000 at M = 2 400 (docs/model.md, "The family search"). Opt-in
    /// (`--phase-method family`), on both backends.
    Family,
}

/// Stopping rule of the per-slot Dinkelbach-MM iterations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseSettings {
    /// Most Dinkelbach-MM iterations per slot (default 400), rejected steps included.
    pub max_iterations: u32,
    /// Stop a slot once an iteration raises its SINR by less than this fraction.
    pub tolerance: f64,
    /// The step.
    pub method: PhaseMethod,
}

impl Default for PhaseSettings {
    fn default() -> Self {
        PhaseSettings {
            max_iterations: 400,
            tolerance: 1e-7,
            method: PhaseMethod::default(),
        }
    }
}

/// Result of one phase sub-problem.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseOutcome {
    /// The optimized phases θ_i in rad, one per IRS element (empty without an IRS).
    pub phases: Vec<f64>,
    /// g_k / (Σ_j p_j g_j + σ²): the SINR per watt of device power.
    pub ratio: f64,
    /// MM iterations run, counting a last one discarded because rounding lowered the SINR.
    pub iterations: u32,
}

/// The kernels a backend provides. Results must not depend on thread count or chunking.
pub trait Kernels: Send + Sync {
    /// Human-readable name of the backend and adapter.
    fn name(&self) -> String;

    /// `g_k[n]` for every device and `g_j[n]` for every jammer, the UAV at `positions[n]` with
    /// phases `phases[n]`.
    fn channel_gains(
        &self,
        links: &Links,
        positions: &[[f64; 3]],
        phases: &[Vec<f64>],
    ) -> Result<Gains>;

    /// Solves every phase task: maximize g_k / (Σ_j p_j g_j + σ²) over unit-modulus phases.
    fn phase_mm(
        &self,
        links: &Links,
        tasks: &[PhaseTask],
        settings: &PhaseSettings,
    ) -> Result<Vec<PhaseOutcome>>;
}

/// Which backend a command runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendKind {
    /// The f64 reference kernels (rayon).
    Cpu,
    /// The WGSL kernels on the best adapter wgpu finds, software adapters included; an
    /// error when there is none.
    Gpu,
    /// The GPU kernels on a real GPU, the CPU kernels when there is none (a software adapter
    /// such as lavapipe is not used).
    Auto,
}

impl PhaseMethod {
    /// The names [`PhaseMethod`] parses from, in the order of its variants.
    pub const NAMES: [&'static str; 3] = ["plain", "adaptive", "family"];
}

/// `plain`, `adaptive` or `family`.
impl FromStr for PhaseMethod {
    type Err = Error;

    fn from_str(name: &str) -> Result<PhaseMethod> {
        match name {
            "plain" => Ok(PhaseMethod::Plain),
            "adaptive" => Ok(PhaseMethod::Adaptive),
            "family" => Ok(PhaseMethod::Family),
            other => Err(Error::invalid(
                "phase_method",
                other,
                "plain, adaptive or family",
            )),
        }
    }
}

/// The name [`FromStr`] reads.
impl fmt::Display for PhaseMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            PhaseMethod::Plain => "plain",
            PhaseMethod::Adaptive => "adaptive",
            PhaseMethod::Family => "family",
        })
    }
}

impl BackendKind {
    /// The names [`BackendKind`] parses from, in the order of its variants.
    pub const NAMES: [&'static str; 3] = ["cpu", "gpu", "auto"];
}

/// `cpu`, `gpu` or `auto`.
impl FromStr for BackendKind {
    type Err = Error;

    fn from_str(name: &str) -> Result<BackendKind> {
        match name {
            "cpu" => Ok(BackendKind::Cpu),
            "gpu" => Ok(BackendKind::Gpu),
            "auto" => Ok(BackendKind::Auto),
            other => Err(Error::invalid("backend", other, "cpu, gpu or auto")),
        }
    }
}

/// The name [`FromStr`] reads.
impl fmt::Display for BackendKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            BackendKind::Cpu => "cpu",
            BackendKind::Gpu => "gpu",
            BackendKind::Auto => "auto",
        })
    }
}
