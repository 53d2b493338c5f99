//! The alternating optimization (the paper's Algorithm 2): power → schedule → phases →
//! trajectory, every candidate evaluated on the exact model and kept only if the EE does not
//! fall, so the recorded EE never decreases.

use std::ops::ControlFlow;
use std::time::Instant;

use rand::{Rng, SeedableRng};

use super::options::{Baseline, Block, IterationRecord, Solution, SolveOptions, Status};
use super::trajectory;
use super::waypoints::{self, Local};
use super::{memory, phase, power, schedule};
use crate::backend::Kernels;
use crate::error::{Error, Result};
use crate::model::feasibility;
use crate::model::metrics::{self, Design, Evaluation, Metrics};
use crate::model::{Gains, Links};
use crate::scenario::Scenario;

/// Coordinate-descent rounds of the schedule block's dual prices.
const DUAL_ROUNDS: usize = 50;
/// The longest multiple of an SCA step [`State::extrapolate`] tries.
const MAX_EXTRAPOLATION: f64 = 16.0;
/// First step of the waypoint pattern search, in m.
const INITIAL_WAYPOINT_STEP_M: f64 = 2.0;
/// The waypoint pattern search stops once its step falls below this, in m.
const MIN_WAYPOINT_STEP_M: f64 = 1.0 / 16.0;
/// A kept trajectory step that gained at least this fraction of what its surrogate
/// predicted, and reached the trust region's edge, doubles the radius.
const EXPAND_RATIO: f64 = 0.75;
/// A kept step that gained less than this fraction of its prediction, or a step not kept,
/// shrinks the radius to [`SHRINK`] times the step.
const SHRINK_RATIO: f64 = 0.25;
/// See [`SHRINK_RATIO`].
const SHRINK: f64 = 0.25;

/// What the scheduling block judges: `ratios[k][n]` (SINR per watt) of every device in every
/// slot, and the phases behind them.
struct Candidates {
    ratios: Vec<Vec<f64>>,
    phases: CandidatePhases,
}

enum CandidatePhases {
    /// `[k][n]`: optimized for each device in each slot.
    PerDevice(Vec<Vec<Vec<f64>>>),
    /// The design's own phases serve every device (fixed phases, or no IRS).
    Fixed,
    /// Not kept (K·N·M above [`SolveOptions::candidate_phase_budget`]): the chosen device's
    /// are recomputed once the schedule is chosen.
    Recompute,
}

struct State<'a> {
    scenario: &'a Scenario,
    links: Links,
    kernels: &'a dyn Kernels,
    options: &'a SolveOptions,
    design: Design,
    eval: Evaluation,
    gains: Gains,
    /// `[k][n]`: every device's phases of the last scheduling block that kept them all
    /// ([`CandidatePhases::PerDevice`]), the next block's warm starts; empty otherwise.
    device_phases: Vec<Vec<Vec<f64>>>,
    /// The trajectory block's surrogate carries the exact slope ([`trajectory::propose`]).
    exact_slope: bool,
    /// The longest waypoint move of the last kept trajectory step, in m (∞ before one).
    last_step_m: f64,
}

impl State<'_> {
    fn evaluate(&self, design: &Design) -> Result<(Evaluation, Gains)> {
        let gains = self.kernels.channel_gains(
            &self.links,
            &design.trajectory[1..],
            &design.irs_phases_rad,
        )?;
        Ok((
            metrics::evaluate(self.scenario, &self.links, design, &gains),
            gains,
        ))
    }

    fn ee(&self) -> f64 {
        self.eval.metrics.energy_efficiency_bits_per_j
    }

    /// Keeps `design` if its EE is not below the current one and it meets every demand.
    fn offer(&mut self, design: Design) -> Result<bool> {
        Ok(self.offer_scored(design)?.0)
    }

    /// [`State::offer`], also returning the offered design's EE.
    fn offer_scored(&mut self, design: Design) -> Result<(bool, f64)> {
        let (eval, gains) = self.evaluate(&design)?;
        // A non-finite EE (NaN compares false anyway) is never kept.
        let ee = eval.metrics.energy_efficiency_bits_per_j;
        let meets = feasibility::check_demands(self.scenario, &design, &eval.slot_bits).is_ok();
        if ee.is_finite() && ee >= self.ee() && meets {
            (self.design, self.eval, self.gains) = (design, eval, gains);
            Ok((true, ee))
        } else {
            Ok((false, ee))
        }
    }

    /// Whether the trajectory block may still switch to the exact slope: allowed, not yet
    /// on, and with an IRS (without one the bound model's slope is already exact).
    fn slope_pending(&self) -> bool {
        self.options.exact_slope
            && !self.exact_slope
            && self.links.elements() > 0
            && self.options.baseline != Baseline::StraightLine
    }

    fn phases_fixed(&self) -> bool {
        matches!(self.options.baseline, Baseline::RandomPhases { .. }) || self.links.elements() == 0
    }

    /// SINR per watt of each device in each slot, with phases optimized for it (or the fixed
    /// phases), and those phases.
    fn candidate_ratios(&self, trajectory: &[[f64; 3]]) -> Result<Candidates> {
        let positions = &trajectory[1..];
        if self.phases_fixed() {
            let phases = &self.design.irs_phases_rad;
            let gains = self.kernels.channel_gains(&self.links, positions, phases)?;
            let ratios = (0..gains.device.len())
                .map(|k| {
                    (0..positions.len())
                        .map(|n| gains.sinr(&self.links, 1.0, k, n))
                        .collect()
                })
                .collect();
            Ok(Candidates {
                ratios,
                phases: CandidatePhases::Fixed,
            })
        } else {
            let k = self.links.devices.len();
            let kept = k
                .saturating_mul(positions.len())
                .saturating_mul(self.links.elements());
            if kept > self.options.candidate_phase_budget {
                let ratios = phase::all_device_ratios(
                    self.kernels,
                    &self.links,
                    positions,
                    &self.design.schedule,
                    &self.design.irs_phases_rad,
                    &self.options.phase,
                )?;
                return Ok(Candidates {
                    ratios,
                    phases: CandidatePhases::Recompute,
                });
            }
            let all = phase::optimize_all_devices(
                self.kernels,
                &self.links,
                positions,
                &self.design.schedule,
                &self.design.irs_phases_rad,
                &self.device_phases,
                &self.options.phase,
            )?;
            let ratios = all
                .iter()
                .map(|d| d.iter().map(|o| o.ratio).collect())
                .collect();
            let phases = all
                .into_iter()
                .map(|d| d.into_iter().map(|o| o.phases).collect())
                .collect();
            Ok(Candidates {
                ratios,
                phases: CandidatePhases::PerDevice(phases),
            })
        }
    }

    fn served_ratios(&self) -> Vec<f64> {
        self.design
            .schedule
            .iter()
            .enumerate()
            .map(|(n, &k)| match self.gains.device.get(k) {
                Some(_) => self.gains.sinr(&self.links, 1.0, k, n),
                None => 0.0, // nobody scheduled yet
            })
            .collect()
    }

    fn allocate(&self, schedule: &[usize], ratios: &[f64]) -> (Vec<Vec<f64>>, Vec<Option<f64>>) {
        power::allocate(
            schedule,
            ratios,
            self.links.devices.len(),
            self.scenario.avg_power_w(),
            self.scenario.max_power_w(),
        )
    }

    fn power_block(&mut self) -> Result<bool> {
        let ratios = self.served_ratios();
        let (power_w, _) = self.allocate(&self.design.schedule, &ratios);
        let design = Design {
            power_w,
            ..self.design.clone()
        };
        self.offer(design)
    }

    /// The schedule of the joint block: from the paper's LP (closed form at the candidate
    /// powers `rates`), the dual prices' suggestion and the current schedule, each repaired to
    /// the demands and improved to a local optimum ([`schedule::improve_with_demands`]), the
    /// best. `None` when no start meets the demands on a later trajectory (the current design
    /// does); on the first, an error that names the device.
    fn best_schedule(
        &self,
        ratios: &[Vec<f64>],
        rates: &[Vec<f64>],
        budget: f64,
    ) -> Result<Option<Vec<usize>>> {
        let p_max = self.scenario.max_power_w();
        let scale = self.scenario.slot_s * self.scenario.bandwidth_hz;
        let demands = self.scenario.demands_log2();
        let started = self.design.schedule.iter().all(|&k| k < ratios.len());
        let mut starts = vec![
            schedule::best_device(rates),
            schedule::dual_bound(ratios, budget, p_max, DUAL_ROUNDS).schedule,
        ];
        if started {
            starts.push(self.design.schedule.clone());
        }
        let mut best: Option<(Vec<usize>, f64)> = None;
        let mut short: Option<schedule::Shortfall> = None;
        for mut start in starts {
            match schedule::improve_with_demands(&mut start, ratios, budget, p_max, &demands) {
                Ok(value) if best.as_ref().is_none_or(|b| value > b.1) => {
                    best = Some((start, value));
                }
                Ok(_) => {}
                Err(s) => short = Some(s),
            }
        }
        match (best, short) {
            (Some((schedule, _)), _) => Ok(Some(schedule)),
            (None, _) if started => Ok(None),
            (None, s) => {
                let s = s.expect("every start failed");
                let alone = schedule::alone_bits(ratios, s.device, budget, p_max) * scale;
                Err(Error::InvalidParameter {
                    name: format!("min_throughput_bits (device {})", s.device),
                    value: format!("{:e} bits", s.needs * scale),
                    allowed: format!(
                        "a demand the straight line can meet: device {} collects at most \
                         {alone:.4e} bits there even with every slot, and {:.4e} bits in the \
                         best schedule found that meets the other demands",
                        s.device,
                        s.has * scale
                    ),
                })
            }
        }
    }

    fn schedule_block(&mut self) -> Result<bool> {
        let Candidates { ratios, phases } = self.candidate_ratios(&self.design.trajectory)?;
        let bad = ratios.iter().enumerate().find_map(|(k, r)| {
            let n = r.iter().position(|v| !(v.is_finite() && *v >= 0.0))?;
            Some((k, n, r[n]))
        });
        if let Some((k, n, v)) = bad {
            return Err(Error::NotFinite {
                stage: "schedule",
                what: format!("SINR per watt of device {k} in slot {n} = {v}"),
            });
        }
        let (_, levels) = self.allocate(&self.design.schedule, &self.served_ratios());
        let n = self.design.schedule.len();
        let budget = n as f64 * self.scenario.avg_power_w();
        let rates: Vec<Vec<f64>> = (0..self.links.devices.len())
            .map(|k| {
                let spent: f64 = self.design.power_w[k].iter().sum();
                (0..n)
                    .map(|i| {
                        let p = if self.design.schedule[i] == k {
                            self.design.power_w[k][i]
                        } else {
                            power::candidate_power(
                                ratios[k][i],
                                levels[k],
                                spent,
                                budget,
                                self.scenario.max_power_w(),
                            )
                        };
                        (1.0 + p * ratios[k][i]).log2()
                    })
                    .collect()
            })
            .collect();
        let Some(schedule) = self.best_schedule(&ratios, &rates, budget)? else {
            return Ok(false); // keep the current design, which meets every demand
        };
        let served: Vec<f64> = schedule
            .iter()
            .enumerate()
            .map(|(i, &k)| ratios[k][i])
            .collect();
        let (power_w, _) = self.allocate(&schedule, &served);
        let irs_phases_rad = match phases {
            CandidatePhases::PerDevice(phases) => {
                let chosen = schedule
                    .iter()
                    .enumerate()
                    .map(|(i, &k)| phases[k][i].clone())
                    .collect();
                if !self.options.phase.method.has_slow_tail() {
                    self.device_phases = phases;
                }
                chosen
            }
            CandidatePhases::Fixed => self.design.irs_phases_rad.clone(),
            CandidatePhases::Recompute => phase::chosen_device_phases(
                self.kernels,
                &self.links,
                &self.design.trajectory[1..],
                &schedule,
                &self.design.schedule,
                &self.design.irs_phases_rad,
                &self.options.phase,
            )?,
        };
        let design = Design {
            schedule,
            power_w,
            irs_phases_rad,
            trajectory: self.design.trajectory.clone(),
        };
        self.offer(design)
    }

    /// The phases of `trajectory` for the current schedule, warm-started from the current
    /// phases; with `or_fresh` (a proposed trajectory), from co-phasing, and with plain or
    /// adaptive MM per slot the better of that and the warm start
    /// ([`phase::optimize_proposed`]).
    fn optimized_phases(&self, trajectory: &[[f64; 3]], or_fresh: bool) -> Result<Vec<Vec<f64>>> {
        if self.phases_fixed() {
            return Ok(self.design.irs_phases_rad.clone());
        }
        let optimize = if or_fresh {
            phase::optimize_proposed
        } else {
            phase::optimize
        };
        let out = optimize(
            self.kernels,
            &self.links,
            &trajectory[1..],
            &self.design.schedule,
            &self.design.irs_phases_rad,
            &self.options.phase,
        )?;
        Ok(out.into_iter().map(|o| o.phases).collect())
    }

    fn phase_block(&mut self) -> Result<bool> {
        if self.phases_fixed() {
            return Ok(false);
        }
        let irs_phases_rad = self.optimized_phases(&self.design.trajectory, false)?;
        let design = self.design.with_phases(irs_phases_rad);
        self.offer(design)
    }

    /// After a kept SCA step from `start`, steps 2, 4, 8, … times as long in the same
    /// direction, each kept while the exact EE (phases re-optimized, warm from the last kept
    /// step's) rises and the speeds stay within V_max. The surrogate's bounds are loose far
    /// from its expansion point, so its steps are short where the flight is long (N in the
    /// hundreds) and the EE keeps rising beyond them.
    fn extrapolate(&mut self, start: &[[f64; 3]]) -> Result<()> {
        let limit = self.scenario.max_step_m() * (1.0 - 1e-9);
        let step: Vec<[f64; 3]> = self
            .design
            .trajectory
            .iter()
            .zip(start)
            .map(|(q, s)| std::array::from_fn(|a| q[a] - s[a]))
            .collect();
        let mut factor = 2.0;
        while factor <= MAX_EXTRAPOLATION {
            let trajectory: Vec<[f64; 3]> = start
                .iter()
                .zip(&step)
                .map(|(s, d)| std::array::from_fn(|a| s[a] + factor * d[a]))
                .collect();
            let fast = trajectory
                .windows(2)
                .any(|w| crate::geometry::distance(&w[0], &w[1]) > limit);
            if fast {
                return Ok(());
            }
            let irs_phases_rad = self.optimized_phases(&trajectory, false)?;
            let design = Design {
                trajectory,
                ..self.design.with_phases(irs_phases_rad)
            };
            if !self.offer(design)? {
                return Ok(());
            }
            factor *= 2.0;
        }
        Ok(())
    }

    /// Returns whether a proposal was kept, and the last solver error if every try failed.
    fn trajectory_block(&mut self, radius: &mut f64) -> Result<(bool, Option<Error>)> {
        let max_radius = self.scenario.slots() as f64 * self.scenario.max_step_m();
        let mut last_error = None;
        let mut errors = 0;
        for _ in 0..self.options.trajectory_attempts {
            let proposal = trajectory::propose(
                self.scenario,
                &self.links,
                &self.design,
                *radius,
                &self.options.dinkelbach,
                self.exact_slope,
            );
            match proposal {
                Ok(None) => return Ok((false, None)),
                Ok(Some(p)) => {
                    let step = p
                        .trajectory
                        .iter()
                        .zip(&self.design.trajectory)
                        .map(|(a, b)| crate::geometry::distance(a, b))
                        .fold(0.0, f64::max);
                    let irs_phases_rad = self.optimized_phases(&p.trajectory, true)?;
                    let design = Design {
                        trajectory: p.trajectory,
                        ..self.design.with_phases(irs_phases_rad)
                    };
                    let start = self.design.trajectory.clone();
                    let before = self.ee();
                    let (kept, ee) = self.offer_scored(design)?;
                    if kept {
                        // The ratio of the gain to the surrogate's prediction (which is the
                        // exact EE at the expansion point).
                        let ratio = (ee - before) / (p.surrogate_ee - before);
                        if ratio >= EXPAND_RATIO && step >= 0.5 * *radius {
                            *radius = (*radius * 2.0).min(max_radius);
                        } else if ratio < SHRINK_RATIO {
                            *radius = radius.min(step) * SHRINK;
                        }
                        self.last_step_m = step;
                        self.extrapolate(&start)?;
                        return Ok((true, None));
                    }
                    if self.slope_pending() {
                        self.exact_slope = true;
                    }
                    // Shrink below the step actually taken: a radius the step did not reach
                    // would only reproduce the same proposal.
                    *radius = radius.min(step) * (2.0 * SHRINK);
                }
                Err(e @ Error::SolverFailed { .. }) => {
                    errors += 1;
                    last_error = Some(e);
                }
                Err(e) => return Err(e),
            }
            *radius *= 0.5;
        }
        *radius = radius.max(1e-3);
        let failed = if errors == self.options.trajectory_attempts {
            last_error
        } else {
            None
        };
        Ok((false, failed))
    }

    /// The waypoint pattern search ([`waypoints`]) at step `step_m`: the best improving
    /// moves of non-neighbouring waypoints together, else the best one alone. The step
    /// halves when neither is kept; below [`MIN_WAYPOINT_STEP_M`] the block is skipped.
    fn waypoint_block(&mut self, step_m: &mut f64) -> Result<bool> {
        if *step_m < MIN_WAYPOINT_STEP_M {
            return Ok(false);
        }
        let served = self.served_ratios();
        let local = Local {
            scenario: self.scenario,
            design: &self.design,
            served: &served,
            energy_j: self.eval.metrics.energy_j,
            throughput_bits: self.eval.metrics.throughput_bits,
        };
        let phases = (!self.phases_fixed()).then_some(&self.options.phase);
        let found = waypoints::best_moves(
            self.kernels,
            &self.links,
            &local,
            self.ee(),
            *step_m,
            &waypoints::AXES,
            phases,
        )?;
        let chosen = waypoints::select(found.best);
        let proposals = match chosen.len() {
            0 => Vec::new(),
            1 => vec![local.apply(&chosen)],
            _ => vec![local.apply(&chosen), local.apply(&chosen[..1])],
        };
        for design in proposals {
            if self.offer(design)? {
                return Ok(true);
            }
        }
        *step_m *= 0.5;
        Ok(false)
    }

    /// One iteration of the alternating loop: power, schedule, phases, then the trajectory
    /// (unless the baseline fixes it), by its SCA or, where that is rejected, by the
    /// waypoint pattern search. Returns the blocks kept and, when a block failed for
    /// good, its error; the design is then the best kept so far. A block that meets a
    /// non-finite number counts as such a failure, so the design found is not lost.
    fn iterate(
        &mut self,
        radius: &mut f64,
        step_m: &mut f64,
    ) -> Result<(Vec<Block>, Option<Failure>)> {
        let mut accepted = Vec::new();
        for block in [Block::Power, Block::Schedule, Block::Phases] {
            let kept = match block {
                Block::Power => self.power_block(),
                Block::Schedule => self.schedule_block(),
                _ => self.phase_block(),
            };
            match kept {
                Ok(true) => accepted.push(block),
                Ok(false) => {}
                Err(e @ Error::NotFinite { .. }) => return Ok((accepted, Some((block, e)))),
                Err(e) => return Err(e),
            }
        }
        if self.options.baseline == Baseline::StraightLine {
            return Ok((accepted, None));
        }
        let (kept, failure) = self.trajectory_block(radius)?;
        let failure = failure.map(|e| (Block::Trajectory, e));
        if kept {
            accepted.push(Block::Trajectory);
        } else if failure.is_none() && self.waypoint_block(step_m)? {
            accepted.push(Block::Waypoints);
        }
        Ok((accepted, failure))
    }

    /// Power, schedule and phases once more at the current trajectory; the blocks kept.
    fn closing_pass(&mut self) -> Result<Vec<Block>> {
        let mut accepted = Vec::new();
        for (block, kept) in [
            (Block::Power, self.power_block()?),
            (Block::Schedule, self.schedule_block()?),
            (Block::Phases, self.phase_block()?),
        ] {
            if kept {
                accepted.push(block);
            }
        }
        Ok(accepted)
    }

    /// The design's metrics on the exact f64 model, whatever precision the backend computed
    /// in (on the CPU backend this is the same evaluation again), after checking that the
    /// design is feasible and its metrics finite.
    fn exact_metrics(&self) -> Result<Metrics> {
        feasibility::check(self.scenario, &self.design)?;
        crate::model::exact_metrics(self.scenario, &self.links, &self.design)
    }

    fn record(&self, iteration: usize, radius: f64, accepted: Vec<Block>) -> IterationRecord {
        let m = &self.eval.metrics;
        IterationRecord {
            iteration,
            energy_efficiency_bits_per_j: m.energy_efficiency_bits_per_j,
            throughput_bits: m.throughput_bits,
            energy_j: m.energy_j,
            trust_radius_m: radius,
            accepted,
        }
    }
}

/// A block that failed for good, and why.
type Failure = (Block, Error);

impl<'a> State<'a> {
    /// The state before the first schedule: the straight line, nobody scheduled (so the
    /// schedule block judges every device at p_max), the baseline's fixed phases if any.
    fn start(scenario: &'a Scenario, kernels: &'a dyn Kernels, options: &'a SolveOptions) -> Self {
        let links = Links::new(scenario);
        let n = scenario.slots();
        let k = scenario.devices();
        let m = links.elements();
        let trajectory = Design::straight_line(scenario);
        let irs_phases_rad = match options.baseline {
            Baseline::RandomPhases { seed } => {
                let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(seed);
                // With b-bit shifters, uniform on the 2^b levels.
                let draw = |rng: &mut rand_chacha::ChaCha12Rng| match scenario.irs_phase_bits {
                    Some(bits) => {
                        let levels = 1u32 << bits;
                        let l = rng.gen_range(0..levels);
                        std::f64::consts::TAU * l as f64 / levels as f64
                    }
                    None => rng.gen_range(0.0..std::f64::consts::TAU),
                };
                (0..n)
                    .map(|_| (0..m).map(|_| draw(&mut rng)).collect())
                    .collect()
            }
            _ => vec![Vec::new(); n],
        };
        // Start: no one scheduled yet, so the schedule block judges every device with p_max.
        let placeholder = Design {
            trajectory,
            schedule: vec![usize::MAX; n],
            power_w: vec![vec![0.0; n]; k],
            irs_phases_rad,
        };
        State {
            scenario,
            kernels,
            options,
            eval: Evaluation {
                metrics: Metrics {
                    energy_efficiency_bits_per_j: f64::NEG_INFINITY,
                    throughput_bits: 0.0,
                    energy_j: 0.0,
                },
                sinr: Vec::new(),
                slot_bits: Vec::new(),
            },
            gains: Gains {
                device: vec![vec![0.0; n]; k],
                jammer: vec![vec![0.0; n]; links.jammer_count()],
            },
            design: placeholder,
            device_phases: Vec::new(),
            exact_slope: false,
            last_step_m: f64::INFINITY,
            links,
        }
    }
}

/// Validates `scenario`, then runs the alternating optimization on `kernels` from the straight
/// line and returns the best feasible design, its exact metrics and the iteration history.
/// `progress` sees each iteration's record; when it breaks, the solve stops there (without
/// the closing pass) with [`Status::Stopped`].
pub fn solve(
    scenario: &Scenario,
    kernels: &dyn Kernels,
    options: &SolveOptions,
    progress: &mut dyn FnMut(&IterationRecord) -> ControlFlow<()>,
) -> Result<Solution> {
    scenario.validate()?;
    options.validate(scenario)?;
    if options.check_memory
        && let Some(available) = memory::available_bytes()
    {
        memory::check(scenario, options.candidate_phase_budget, available)?;
    }
    let started = Instant::now();
    let mut state = State::start(scenario, kernels, options);
    // Until this first design is kept, the schedule is a placeholder that names no device.
    if !state.schedule_block()? {
        return Err(Error::NotFinite {
            stage: "initial design",
            what: "no device has a finite rate on the straight line".into(),
        });
    }
    let mut radius = options
        .initial_trust_radius_m
        .unwrap_or(scenario.max_step_m());
    let mut step_m = INITIAL_WAYPOINT_STEP_M;
    let mut history = vec![state.record(0, radius, vec![Block::Initial])];
    let (mut status, iterations) = if progress(&history[0]).is_break() {
        (Status::Stopped, 0)
    } else {
        (Status::IterationLimit, options.max_iterations)
    };
    let mut quiet = 0; // consecutive iterations below the tolerance
    for iteration in 1..=iterations {
        let before = state.ee();
        let (accepted, failure) = state.iterate(&mut radius, &mut step_m)?;
        history.push(state.record(iteration, radius, accepted));
        let stop = progress(&history[iteration]).is_break();
        if let Some((block, e)) = failure {
            status = Status::Failed {
                block,
                source: std::sync::Arc::new(e),
            };
            break;
        }
        if stop {
            status = Status::Stopped;
            break;
        }
        let after = state.ee();
        // Two quiet iterations in a row: one alone may only mean that the trust region
        // was too large for this iteration's trajectory step. Where the SCA stalled, the
        // waypoint search must also have run down to its smallest step.
        let searching = options.baseline != Baseline::StraightLine
            && step_m >= MIN_WAYPOINT_STEP_M
            && !history[iteration].accepted.contains(&Block::Trajectory);
        if (after - before).abs() <= options.tolerance * before.abs() {
            if state.slope_pending() {
                // The bound model has stalled: go on with the exact slope, from a radius no
                // longer than its last step.
                state.exact_slope = true;
                radius = radius.min(state.last_step_m);
                continue;
            }
            quiet += 1;
            if quiet >= 2 && !searching {
                status = Status::Converged;
                break;
            }
        } else {
            quiet = 0;
        }
    }
    if !matches!(status, Status::Failed { .. } | Status::Stopped) {
        // A closing pass of the blocks at the final trajectory, which the last iteration may
        // have moved after its schedule: the returned schedule is then a local optimum of the
        // joint block for the returned trajectory.
        let before = state.ee();
        let accepted = state.closing_pass()?;
        if state.ee() > before {
            history.push(state.record(history.len(), radius, accepted));
            // The solve ends here whatever `progress` answers.
            let _ = progress(&history[history.len() - 1]);
        }
    }
    let metrics = state.exact_metrics()?;
    Ok(Solution {
        scenario: scenario.clone(),
        metrics,
        design: state.design,
        history,
        status,
        backend: kernels.name(),
        baseline: options.baseline,
        wall_time_s: started.elapsed().as_secs_f64(),
        robust: None,
        active: None,
    })
}
