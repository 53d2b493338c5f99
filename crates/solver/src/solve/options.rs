//! What a solve takes and gives: its options ([`SolveOptions`], which validate themselves
//! against the scenario), the baselines, the per-iteration record, how it ended and the
//! returned [`Solution`].

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::trajectory::DinkelbachSettings;
use crate::backend::PhaseSettings;
use crate::error::{Error, Result};
use crate::model::active::{ActiveEvaluation, ActiveIrs, coefficients};
use crate::model::{Design, Links, Metrics};
use crate::scenario::{RobustObjective, Scenario};

/// The designs users compare the full method with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Baseline {
    /// The full alternating optimization.
    None,
    /// Straight flight at constant speed; phases, powers and schedule optimized.
    StraightLine,
    /// Optimized trajectory, powers and schedule with fixed random IRS phases.
    RandomPhases {
        /// Seed of the generator that draws the phases, uniformly in `[0, 2π)`.
        seed: u64,
    },
}

impl Baseline {
    /// The names [`Baseline`] parses from, in the order of its variants.
    pub const NAMES: [&'static str; 3] = ["none", "straight", "random-phases"];

    /// The seed of the random phases when none is given.
    pub const DEFAULT_SEED: u64 = 1;

    /// `self` with the random phases drawn from `seed` (other baselines have no seed).
    pub fn with_seed(self, seed: u64) -> Baseline {
        match self {
            Baseline::RandomPhases { .. } => Baseline::RandomPhases { seed },
            other => other,
        }
    }
}

/// `none`, `straight` or `random-phases` (seed [`Baseline::DEFAULT_SEED`];
/// [`Baseline::with_seed`] sets another).
impl FromStr for Baseline {
    type Err = Error;

    fn from_str(name: &str) -> Result<Baseline> {
        match name {
            "none" => Ok(Baseline::None),
            "straight" => Ok(Baseline::StraightLine),
            "random-phases" => Ok(Baseline::RandomPhases {
                seed: Baseline::DEFAULT_SEED,
            }),
            other => Err(Error::invalid(
                "baseline",
                other,
                "none, straight or random-phases",
            )),
        }
    }
}

/// The name [`FromStr`] reads (the seed is not part of it).
impl fmt::Display for Baseline {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Baseline::None => "none",
            Baseline::StraightLine => "straight",
            Baseline::RandomPhases { .. } => "random-phases",
        })
    }
}

/// Settings of `solve::solve`, as data: [`SolveOptions::default`] holds the one copy of every
/// default (the values of `docs/model.md`), and the command line, a study file's `[solve]`
/// table and Python's keyword arguments all deserialize into this struct (a key they do
/// not set keeps its default; an unknown key is refused).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolveOptions {
    /// Converged after two consecutive iterations whose relative EE change is at most this
    /// (default 1e-4).
    pub tolerance: f64,
    /// Most iterations of the alternating loop, not counting the initial design (default 60).
    pub max_iterations: usize,
    /// Stopping rule of the per-slot Dinkelbach-MM phase iterations.
    pub phase: PhaseSettings,
    /// Dinkelbach steps of the trajectory block's SCA sub-problem.
    pub dinkelbach: DinkelbachSettings,
    /// The full method, or one of the baselines it is compared with. Not a setting of its
    /// own in a file: each front end names it (`--baseline`, a study's `designs`, Python's
    /// `baseline=`).
    #[serde(skip)]
    pub baseline: Baseline,
    /// Trust-region radius of the first trajectory step (default: one slot at V_max).
    pub initial_trust_radius_m: Option<f64>,
    /// Trajectory proposals tried per iteration before giving up on it.
    pub trajectory_attempts: usize,
    /// Let the trajectory block's surrogate take the EE's exact slope once the paper's bound
    /// model stalls (its first proposal not kept, or its first quiet iteration), and
    /// converge only then (default true; false: the bound model throughout). See
    /// `docs/model.md`, "The exact slope".
    pub exact_slope: bool,
    /// The most phase values (K·N·M) the scheduling block keeps for its candidates. Above
    /// it, the block keeps only their ratios, one device at a time, and recomputes the
    /// phases of the devices it chooses: the same design, one more phase solve of N slots,
    /// N·M phases in memory instead of K·N·M (40 GB at K = 5, N = 1 000, M = 2^20).
    pub candidate_phase_budget: usize,
    /// Refuse a solve that needs more host memory than is available
    /// (the solver's memory estimate) before it starts; off, it runs and may be killed.
    pub check_memory: bool,
}

impl SolveOptions {
    /// Refuses options that no solve of `scenario` can run with, naming the setting: a
    /// negative or non-finite tolerance, and random phases without an IRS (there are no
    /// phases to randomize). `solve::solve` calls it, so every front end refuses
    /// the same options with the same message.
    pub fn validate(&self, scenario: &Scenario) -> Result<()> {
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(Error::invalid(
                "tolerance",
                self.tolerance,
                "a finite number >= 0",
            ));
        }
        if matches!(self.baseline, Baseline::RandomPhases { .. }) && scenario.elements() == 0 {
            return Err(Error::invalid(
                "baseline",
                "random-phases without an IRS (M = 0)",
                "a baseline that applies without an IRS (none, straight): there are no \
                 phases to randomize",
            ));
        }
        Ok(())
    }
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            tolerance: 1e-4,
            max_iterations: 60,
            phase: PhaseSettings::default(),
            dinkelbach: DinkelbachSettings::default(),
            baseline: Baseline::None,
            initial_trust_radius_m: None,
            trajectory_attempts: 3,
            exact_slope: true,
            candidate_phase_budget: 1 << 27,
            check_memory: true,
        }
    }
}

irs_uav_model::named_enum! {
    /// A step of the alternating loop whose result an iteration kept (and the two records
    /// that no block made: the initial design and a design given to `evaluate`).
    #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
    pub enum Block as "block" {
        /// The initial design: the straight line and its first schedule.
        Initial = "initial",
        /// The devices' powers (water-filling on the schedule).
        Power = "power",
        /// The TDMA schedule.
        Schedule = "schedule",
        /// The IRS phases of every slot.
        Phases = "phases",
        /// The trajectory's SCA step.
        Trajectory = "trajectory",
        /// The waypoint pattern search, where the SCA step was not kept.
        Waypoints = "waypoints",
        /// A robust objective's power block.
        RobustPower = "robust-power",
        /// A robust objective's schedule block.
        RobustSchedule = "robust-schedule",
        /// A robust objective's phase block.
        RobustPhases = "robust-phases",
        /// A robust objective's trajectory block.
        RobustTrajectory = "robust-trajectory",
        /// A design given to `irs-uav evaluate`, not optimized.
        Evaluated = "evaluated",
    }
}

/// What a solve calls with each iteration's record as soon as it is known (progress on long
/// runs); `ControlFlow::Break(())` asks the solve to stop there and return the best design
/// so far, with [`Status::Stopped`].
pub type Progress<'a> = Box<dyn FnMut(&IterationRecord) -> std::ops::ControlFlow<()> + 'a>;

/// The state of the design after one iteration of the alternating loop.
#[derive(Clone, Debug, Serialize)]
pub struct IterationRecord {
    /// Iteration number; 0 is the initial design (straight line, first schedule).
    pub iteration: usize,
    /// EE of the kept design, in bit/J, from the backend's gains (f32 on the GPU; only
    /// [`Solution::metrics`] is recomputed in f64).
    pub energy_efficiency_bits_per_j: f64,
    /// Throughput of the kept design, in bits.
    pub throughput_bits: f64,
    /// Propulsion energy of the kept design, in J.
    pub energy_j: f64,
    /// Trust-region radius for the next trajectory step, in m.
    pub trust_radius_m: f64,
    /// The blocks whose result was kept this iteration.
    pub accepted: Vec<Block>,
}

/// How the alternating loop ended. In `solution.json`: `{"kind": <name>}`, and for a failure
/// its `message` too.
#[derive(Clone, Debug)]
pub enum Status {
    /// Two consecutive iterations changed the EE by at most the tolerance.
    Converged,
    /// [`SolveOptions::max_iterations`] ran out first.
    IterationLimit,
    /// The caller's [`Progress`] asked the solve to stop.
    Stopped,
    /// A sub-problem failed for good; the design is the best feasible one found before.
    Failed {
        /// The block whose step failed.
        block: Block,
        /// Why: a number f64 cannot hold ([`Error::NotFinite`]) or a convex sub-problem
        /// without a usable solution ([`Error::SolverFailed`]); shared, so that the status
        /// can be cloned.
        source: std::sync::Arc<Error>,
    },
    /// The design was given (`irs-uav evaluate`), not optimized: only its metrics are new.
    Evaluated,
}

impl Status {
    /// The status's name, as `solution.json`'s `kind` and a study's `status` column write
    /// it: `converged`, `iteration-limit`, `stopped`, `failed` or `evaluated`.
    pub fn name(&self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::IterationLimit => "iteration-limit",
            Status::Stopped => "stopped",
            Status::Failed { .. } => "failed",
            Status::Evaluated => "evaluated",
        }
    }
}

/// Two statuses are the same when they name the same end, for a failure in the same block
/// for the same reason (as its message reads).
impl PartialEq for Status {
    fn eq(&self, other: &Status) -> bool {
        match (self, other) {
            (
                Status::Failed { block, source },
                Status::Failed {
                    block: other_block,
                    source: other_source,
                },
            ) => block == other_block && source.to_string() == other_source.to_string(),
            _ => self.name() == other.name(),
        }
    }
}

impl Serialize for Status {
    fn serialize<S: serde::Serializer>(
        &self,
        serializer: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let failure = match self {
            Status::Failed { source, .. } => Some(source.to_string()),
            _ => None,
        };
        let mut out = serializer.serialize_struct("Status", 1 + usize::from(failure.is_some()))?;
        out.serialize_field("kind", self.name())?;
        if let Some(message) = failure {
            out.serialize_field("message", &message)?;
        }
        out.end()
    }
}

/// The [`Status::name`], with the reason of a failure: `failed: <why>`.
impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Status::Failed { source, .. } => write!(f, "failed: {source}"),
            other => f.write_str(other.name()),
        }
    }
}

/// The result of `solve::solve`: the best design found and how it was reached.
#[derive(Clone, Debug)]
pub struct Solution {
    /// The scenario that was solved.
    pub scenario: Scenario,
    /// The returned design, checked feasible.
    pub design: Design,
    /// EE, throughput and energy of `design`, recomputed on the exact f64 model.
    pub metrics: Metrics,
    /// One record per iteration, starting with the initial design (`history[0]`), so
    /// `history.len() - 1` iterations ran.
    pub history: Vec<IterationRecord>,
    /// How the loop ended.
    pub status: Status,
    /// Name of the kernels that ran (`Kernels::name`).
    pub backend: String,
    /// The baseline that was solved ([`Baseline::None`] for the full method).
    pub baseline: Baseline,
    /// Wall-clock time of the solve, in s.
    pub wall_time_s: f64,
    /// With a robust objective: what it was and its in-sample value (`None` for the nominal
    /// objective).
    pub robust: Option<RobustRecord>,
    /// With an active IRS: the amplitudes, each slot's output power and the energy's two
    /// parts (`None` with a passive IRS).
    pub active: Option<ActiveRecord>,
}

impl Solution {
    /// With an active record, the design scored by the active model of `scenario` (its own,
    /// or another geometry's, such as the near-field version): its amplitudes, the phases and
    /// the elements' noise. `None` for a passive solution or a passive `scenario`.
    pub fn active_evaluation(
        &self,
        scenario: &Scenario,
        links: &Links,
    ) -> Option<ActiveEvaluation> {
        let (irs, record) = (ActiveIrs::of(scenario)?, self.active.as_ref()?);
        let u = coefficients(&record.irs_amplitudes, &self.design.irs_phases_rad);
        Some(irs.evaluate(scenario, links, &self.design, &u))
    }
}

irs_uav_model::named_enum! {
    /// Which of an active slot's constraints binds at the returned design.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum Binding as "binding" {
        /// Neither: no element at a_max, the output below the budget.
        Neither = "neither",
        /// Some element at its largest amplitude a_max.
        Gain = "gain",
        /// The output-power budget P_A.
        Budget = "budget",
        /// Both.
        Both = "both",
    }
}

/// What an active solve (`solve::active`) returned beyond a passive design, written to
/// `solution.json` as `active`: the design's phases are the coefficients' arguments, its
/// `metrics` the EE over both energies.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ActiveRecord {
    /// a_m of every element in every slot (N × M).
    pub irs_amplitudes: Vec<Vec<f64>>,
    /// The amplifiers' output power P_out in each slot, in W.
    pub output_power_w: Vec<f64>,
    /// Which constraint binds in each slot.
    pub binding: Vec<Binding>,
    /// The propulsion energy, in J.
    pub propulsion_energy_j: f64,
    /// The IRS's energy δ Σ_n (M P_e + P_out\[n\] / η_A), in J.
    pub irs_energy_j: f64,
    /// The EE of the passive design the active rounds started from (a passive IRS of the
    /// same scenario), in bit/J.
    pub passive_bits_per_j: f64,
    /// Rounds of the active blocks that ran.
    pub rounds: usize,
    /// The EE before the first round and after each, in bit/J.
    pub history_bits_per_j: Vec<f64>,
}

/// What a robust solve (`solve::robust`) optimized and reached, written to
/// `solution.json` as `robust` beside the nominal `metrics`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RobustRecord {
    /// The objective (`mean` or `worst`).
    pub objective: RobustObjective,
    /// The radius R of the training draws, in m.
    pub jammer_position_error_m: f64,
    /// The number S of training draws.
    pub samples: usize,
    /// The seed of the training draws.
    pub seed: u64,
    /// The objective of the returned design over the training draws, in bit/J.
    pub in_sample_bits_per_j: f64,
    /// Its mean EE over the training draws, in bit/J.
    pub in_sample_mean_bits_per_j: f64,
    /// Its smallest EE over the training draws, in bit/J.
    pub in_sample_worst_bits_per_j: f64,
    /// The objective of the nominal design the robust blocks started from, over the same
    /// draws, in bit/J.
    pub nominal_design_in_sample_bits_per_j: f64,
    /// The returned design's objective over the S held-out draws (the next S of the same
    /// stream, which every kept step must not lower), in bit/J.
    pub held_out_bits_per_j: f64,
    /// The nominal design's objective over the held-out draws, in bit/J.
    pub nominal_design_held_out_bits_per_j: f64,
    /// That nominal design's EE at the nominal jammer positions, in bit/J.
    pub nominal_design_bits_per_j: f64,
    /// Rounds of the robust blocks that ran.
    pub rounds: usize,
    /// The in-sample objective before the first round and after each, in bit/J.
    pub objective_history_bits_per_j: Vec<f64>,
}
