//! The seam between the solver and the backends: the kernels' trait, their tasks, settings
//! and outcomes, and the choice of backend.

use crate::error::Result;
use num_complex::Complex64;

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

irs_uav_model::named_enum! {
    /// The step of the per-slot phase iterations (docs/model.md, "Phases").
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
    pub enum PhaseMethod as "phase_method" {
        /// The default: plain MM steps while they converge, the family search once a slot's
        /// MM has run [`AUTO_MM_STEPS`] steps without stopping (its slow tail), from where MM
        /// left it, for the rest of the slot's budget. Decided per slot, on both backends.
        #[default]
        Auto = "auto",
        /// The paper's MM step: the surrogate's curvature is λ_max(Φ), a majorizer, so every
        /// step is monotone. Its steps shrink as M grows, and on some slots it crawls.
        Plain = "plain",
        /// The same closed-form step with the curvature scaled by an adaptive factor in (0, 1]:
        /// halved after each step that raises the SINR, quadrupled (up to 1, the MM step) after
        /// one that would lower it, which is then not taken. Monotone, and at factor 1 it is the
        /// MM step. Opt-in (`--phase-method adaptive`): much faster on large arrays, but its
        /// bolder steps make the f32 and f64 paths part on slow tails (docs/model.md).
        Adaptive = "adaptive",
        /// Gauss–Newton over the 2J + 1 parameters of the stationary family
        /// v_i = e^{jφ} normalize(x̄_k,i − Σ_j t_j x̄_j,i), with every step checked on the exact
        /// SINR (monotone, unit modulus, O(J² M) per iteration), each refused step followed by
        /// an adaptive MM step. Its iteration count does not grow with M: at most 30 to within
        /// 1e-3 dB on the presets' straight lines from M = 150 to 2^20, where plain MM does not
        /// get there in 20 000 at M = 2 400 (docs/model.md, "The family search"). Opt-in
        /// (`--phase-method family`), on both backends.
        Family = "family",
    }
}

/// The plain MM steps a slot of [`PhaseMethod::Auto`] runs before it hands over to the
/// family search: a slot whose MM has not stopped by then is on MM's slow tail. Measured
/// from co-phasing on the presets' straight lines, MM stops within 3 to 21 steps but for
/// setup (a) at M = 2 400, where it is 0.4 to 2 dB short after 24 steps, and setup (b) at
/// M = 150, where it is 0.003 to 0.013 dB short. The decision rests on a count, not on a
/// gain threshold (one tried first parted the f32 and f64 kernels by 1.2 dB on crawling
/// slots); the kernels can still part on a slot near MM's own stopping point, handed over
/// on one and not on the other (docs/model.md, "The default phase method").
pub const AUTO_MM_STEPS: u32 = 24;

/// Stopping rule of the per-slot Dinkelbach-MM iterations (the `phase` table of the solve
/// settings).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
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

impl PhaseSettings {
    /// The settings the phase kernels run under `links`' reflection law: under the practical
    /// law a method that needs unit-modulus phases ([`PhaseMethod::needs_unit_modulus`]) is
    /// plain MM with the element-wise update; otherwise `self`.
    pub fn under_law(&self, links: &Links) -> PhaseSettings {
        if links.amplitude.is_ideal() || !self.method.needs_unit_modulus() {
            return *self;
        }
        PhaseSettings {
            method: PhaseMethod::Plain,
            ..*self
        }
    }
}

/// The two stages of [`PhaseMethod::Auto`] under `settings`: plain MM for at most
/// [`AUTO_MM_STEPS`] steps, then the family search for the iterations left.
pub fn auto_stages(settings: &PhaseSettings) -> (PhaseSettings, PhaseSettings) {
    let steps = AUTO_MM_STEPS.min(settings.max_iterations);
    (
        PhaseSettings {
            max_iterations: steps,
            method: PhaseMethod::Plain,
            ..*settings
        },
        PhaseSettings {
            max_iterations: settings.max_iterations - steps,
            method: PhaseMethod::Family,
            ..*settings
        },
    )
}

/// [`PhaseMethod::Auto`] over a batch, for a backend whose plain MM and family search are
/// separate kernels: `plain` on every task with plain MM, then `family` with the family
/// search on the tasks whose MM ran at least `handover_at` steps, started from MM's phases.
/// With `handover_at` = [`AUTO_MM_STEPS`] these are the CPU's per-slot stages; a backend
/// whose MM stops a step or two apart from the f64 one's (f32 gains near MM's tolerance)
/// passes a lower count, so that it hands over every slot the CPU would.
pub fn auto_in_two_passes(
    tasks: &[PhaseTask],
    settings: &PhaseSettings,
    handover_at: u32,
    plain: impl FnOnce(&[PhaseTask], &PhaseSettings) -> Result<Vec<PhaseOutcome>>,
    family: impl FnOnce(&[PhaseTask], &PhaseSettings) -> Result<Vec<PhaseOutcome>>,
) -> Result<Vec<PhaseOutcome>> {
    let (mm, rest) = auto_stages(settings);
    let mut out = plain(tasks, &mm)?;
    if rest.max_iterations == 0 {
        return Ok(out);
    }
    let slow: Vec<usize> = (0..tasks.len())
        .filter(|&i| out[i].iterations >= handover_at.min(mm.max_iterations))
        .collect();
    if slow.is_empty() {
        return Ok(out);
    }
    let again: Vec<PhaseTask> = slow
        .iter()
        .map(|&i| PhaseTask {
            init: out[i].phases.clone(),
            ..tasks[i].clone()
        })
        .collect();
    for (&i, o) in slow.iter().zip(family(&again, &rest)?) {
        // The family search never returns below its start; its iterations add to MM's.
        let steps = out[i].iterations;
        out[i] = PhaseOutcome {
            iterations: steps + o.iterations,
            ..o
        };
    }
    Ok(out)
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

    /// The channels whose |·|² [`Kernels::channel_gains`] returns, `[slot][source]` (the
    /// devices, then the jammers): what the robust phase step reads its point from.
    fn channels(
        &self,
        links: &Links,
        positions: &[[f64; 3]],
        phases: &[Vec<f64>],
    ) -> Result<Vec<Vec<Complex64>>>;

    /// `ω[n][i] = Σ_x weights[n][x] conj(h_xr[i]) h_ru[i]` over the sources x (devices, then
    /// jammers), the UAV at `positions[n]`, `[slot][element]`: the robust phase step's
    /// weighted cascades (docs/model.md, "Robust objectives").
    fn weighted_cascades(
        &self,
        links: &Links,
        positions: &[[f64; 3]],
        weights: &[Vec<Complex64>],
    ) -> Result<Vec<Vec<Complex64>>>;

    /// What these kernels are: their arithmetic and whether large batched calls pay off on
    /// them. The solver takes its decisions from this description.
    fn profile(&self) -> Profile;

    /// Solves every phase task: maximize g_k / (Σ_j p_j g_j + σ²) over unit-modulus phases.
    fn phase_mm(
        &self,
        links: &Links,
        tasks: &[PhaseTask],
        settings: &PhaseSettings,
    ) -> Result<Vec<PhaseOutcome>>;

    /// [`Kernels::phase_mm`] with each task that has `init` phases started from the better,
    /// by its SINR, of those and co-phasing: the scheduling block's warm starts. The CPU
    /// kernels choose inside each slot's solve; the GPU's choose on the host in f64
    /// (`backend::cpu::phase::better_starts`) before [`Kernels::phase_mm`] runs.
    fn phase_mm_from_better(
        &self,
        links: &Links,
        tasks: &[PhaseTask],
        settings: &PhaseSettings,
    ) -> Result<Vec<PhaseOutcome>>;
}

/// What a backend is, as the solver needs to know it (`Kernels::profile`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Profile {
    /// The arithmetic of the kernels.
    pub precision: Precision,
    /// Whether one call over many slots and jammer draws at once is cheaper than the host's
    /// own f64 loop over the same slots: true on a real GPU; false on the CPU and on a
    /// software adapter such as lavapipe, where a batch is the same work done more slowly.
    pub batches_pay: bool,
}

/// The floating-point arithmetic of a backend's kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// f64 throughout: the reference.
    F64,
    /// f32 on the device, with the large and wide-ranging quantities formed on the host in
    /// f64: MM from co-phasing can stop a little below the f64 solve.
    F32,
}

irs_uav_model::named_enum! {
    /// Which backend a command runs on.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
    pub enum BackendKind as "backend" {
        /// The f64 reference kernels (rayon): the default.
        #[default]
        Cpu = "cpu",
        /// The WGSL kernels on the best adapter wgpu finds, software adapters included; an
        /// error when there is none.
        Gpu = "gpu",
        /// The GPU kernels on a real GPU, the CPU kernels when there is none (a software adapter
        /// such as lavapipe is not used).
        Auto = "auto",
    }
}

impl PhaseMethod {
    /// Whether the method moves unit-modulus phases only: `auto` and `family`, whose family
    /// search rotates phases on the unit circle (not run under the practical law).
    pub fn needs_unit_modulus(self) -> bool {
        matches!(self, PhaseMethod::Auto | PhaseMethod::Family)
    }

    /// Whether a slot can crawl on a slow tail, which a start's SINR does not foretell:
    /// plain and adaptive MM. The family search, and `auto`, which hands slow tails to it,
    /// do not.
    pub fn has_slow_tail(self) -> bool {
        matches!(self, PhaseMethod::Plain | PhaseMethod::Adaptive)
    }
}
