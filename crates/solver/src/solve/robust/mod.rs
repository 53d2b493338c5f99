//! Robust designs against jammer-position error (docs/robust.md; the maths in docs/model.md,
//! "Robust objectives"): with `robust_objective = "mean"` or `"worst"` a solve maximizes the
//! mean or the smallest EE over S training draws of the jammer positions
//! ([`TrainingDraws`]), instead of the EE at the nominal positions.
//!
//! The solve starts from the nominal design (the alternating driver, on whichever backend
//! runs the solve), then alternates the robust blocks: power ([`power`]), schedule, phases
//! ([`slot`]) and trajectory ([`trajectory`]), on the host in f64, but for the phase steps of
//! the phase and schedule blocks on kernels that take them ([`batch`],
//! kernels whose [`Profile`](crate::backend::Profile) says batches pay: a real GPU's, the draws stacked). Each block
//! maximizes a weighted sum of the draws' rates: weights 1/S for the mean, weights
//! concentrated on the currently worst draws for the worst case ([`draw_weights`]). Every
//! candidate is scored exactly on all S draws ([`score`]) and kept only if the objective
//! rises, so the in-sample objective never falls below the nominal design's, and if it does
//! not fall on S held-out draws (the next S of the same stream): with S draws and M = 150
//! phases per slot a block can fit the draws rather than the disc, and the held-out draws
//! refuse such a step (docs/robust.md has the measurements).

pub mod batch;
pub mod draws;
pub mod power;
pub mod slot;
pub mod trajectory;

use rayon::prelude::*;

use super::options::{
    Baseline, Block, IterationRecord, RobustRecord, Solution, SolveOptions, Status,
};
use super::schedule;
use crate::backend::Kernels;
use crate::error::Result;
use crate::model::exact::channel_gains;
use crate::model::metrics::{self, Design};
use crate::model::{Links, feasibility};
use crate::scenario::{RobustObjective, Scenario};
use batch::{BatchResult, BatchTask, StackedDraws};
use draws::score_of;
pub use draws::{Score, TrainingDraws, draw_weights, score};
use slot::{PhaseSteps, SlotChannels};

/// Most rounds of the robust blocks after the nominal start.
const MAX_ROUNDS: usize = 20;
/// The robust rounds stop after one that raises the in-sample objective by at most this
/// fraction (or the solve's tolerance, if larger): past the first rounds each adds a
/// fraction of a per cent in-sample, and less out of sample.
const ROUND_TOLERANCE: f64 = 2e-3;
/// The phase block's MM steps: a slot's weighted rate settles in a few dozen steps from a
/// warm start; the cap bounds a slot whose λ bound is loose.
const PHASE_STEPS: PhaseSteps = PhaseSteps {
    max_steps: 200,
    tolerance: 1e-9,
};

/// Device k in slot n, as the schedule block judges it.
struct Candidate {
    /// Its robust phases.
    phases: Vec<f64>,
    /// Its SINR per watt in each draw with them.
    ratios: Vec<f64>,
    /// The one SINR per watt whose rate at the slot's power is its weighted rate.
    equivalent: f64,
}

struct State<'a> {
    scenario: &'a Scenario,
    kernels: &'a dyn Kernels,
    /// The draws stacked for the kernels, when the phase steps run on them
    /// (`Profile::batches_pay`, [`StackedDraws::on_kernels`]).
    stacked: Option<StackedDraws>,
    nominal: Links,
    draws: TrainingDraws,
    objective: RobustObjective,
    /// The held-out draws ([`TrainingDraws::new`] with `validation`).
    validation: TrainingDraws,
    design: Design,
    score: Score,
    /// The current design's objective on the held-out draws, in bit/J.
    validation_bits_per_j: f64,
    phases_fixed: bool,
}

impl State<'_> {
    fn weights(&self) -> Vec<f64> {
        draw_weights(self.objective, &self.score.throughput_bits)
    }

    /// Keeps `design` if its in-sample objective rises and it still meets every demand at
    /// the nominal jammer positions.
    fn offer(&mut self, design: Design) -> bool {
        let score = score(self.scenario, &self.draws, self.objective, &design);
        if score.objective_bits_per_j.is_nan()
            || score.objective_bits_per_j <= self.score.objective_bits_per_j
        {
            return false;
        }
        let held_out = score_of(self.scenario, &self.validation, self.objective, &design);
        if held_out < self.validation_bits_per_j {
            return false;
        }
        let meets = self.scenario.min_throughput_bits.is_none() || {
            let gains = channel_gains(
                &self.nominal,
                &design.trajectory[1..],
                &design.irs_phases_rad,
            );
            let eval = metrics::evaluate(self.scenario, &self.nominal, &design, &gains);
            feasibility::check_demands(self.scenario, &design, &eval.slot_bits).is_ok()
        };
        let better = score.objective_bits_per_j > self.score.objective_bits_per_j;
        if score.objective_bits_per_j.is_finite() && better && meets {
            (self.design, self.score, self.validation_bits_per_j) = (design, score, held_out);
            true
        } else {
            false
        }
    }

    fn power_block(&mut self) -> bool {
        let power_w = power::allocate(
            &self.design.schedule,
            &self.score.ratios,
            &self.weights(),
            self.scenario.devices(),
            self.scenario.avg_power_w(),
            self.scenario.max_power_w(),
        );
        let design = Design {
            power_w,
            ..self.design.clone()
        };
        self.offer(design)
    }

    /// The power slot n's phases are optimized at for device `k`: its own where it is
    /// scheduled, else the average budget (what a device spends per slot on average).
    fn slot_power(&self, n: usize, k: usize) -> f64 {
        let own = self.design.power_w[k][n];
        if own > 0.0 {
            own
        } else {
            self.scenario.avg_power_w().min(self.scenario.max_power_w())
        }
    }

    /// Device `k`'s phases in slot `n` for the weights: the better of the MM from `warm`
    /// and from co-phasing its signal, with their weighted rate.
    fn best_phases(
        &self,
        ch: &SlotChannels,
        k: usize,
        power_w: f64,
        weights: &[f64],
        warm: &[f64],
    ) -> (Vec<f64>, f64) {
        if self.phases_fixed {
            let rate = slot::weighted_rate(&ch.ratios(k, warm), weights, power_w);
            return (warm.to_vec(), rate);
        }
        let a = slot::optimize_phases(ch, k, power_w, weights, warm, PHASE_STEPS);
        let b = slot::optimize_phases(ch, k, power_w, weights, &ch.co_phased(k), PHASE_STEPS);
        if b.1 > a.1 { b } else { a }
    }

    /// Device `k`'s phases in slot `n` at `power_w` for `weights`, for each job `(n, k,
    /// power_w)`, on the kernels: the better of the MM from the slot's current phases and
    /// from co-phasing, with its weighted rate and per-draw ratios.
    fn phases_on_kernels(
        &self,
        stacked: &StackedDraws,
        jobs: &[(usize, usize, f64)],
        weights: &[f64],
    ) -> Result<Vec<BatchResult>> {
        let d = &self.design;
        let tasks: Vec<BatchTask> = jobs
            .iter()
            .flat_map(|&(n, k, power_w)| {
                let position = d.trajectory[n + 1];
                [d.irs_phases_rad[n].clone(), Vec::new()].map(|start| BatchTask {
                    position,
                    device: k,
                    power_w,
                    start,
                })
            })
            .collect();
        let mut results = stacked
            .optimize(self.kernels, &tasks, weights, PHASE_STEPS)?
            .into_iter();
        Ok(std::iter::from_fn(|| {
            let (warm, cold) = (results.next()?, results.next()?);
            Some(if cold.rate > warm.rate { cold } else { warm })
        })
        .collect())
    }

    fn phase_block(&mut self) -> Result<bool> {
        if self.phases_fixed {
            return Ok(false);
        }
        let weights = self.weights();
        let d = &self.design;
        let irs_phases_rad: Vec<Vec<f64>> = if let Some(stacked) = &self.stacked {
            let jobs: Vec<(usize, usize, f64)> = (0..d.schedule.len())
                .map(|n| (n, d.schedule[n], d.power_w[d.schedule[n]][n]))
                .collect();
            self.phases_on_kernels(stacked, &jobs, &weights)?
                .into_iter()
                .map(|r| r.phases)
                .collect()
        } else {
            (0..d.schedule.len())
                .into_par_iter()
                .map(|n| {
                    let ch = SlotChannels::new(
                        &self.draws.links,
                        &self.draws.gram,
                        &d.trajectory[n + 1],
                    );
                    let k = d.schedule[n];
                    let p = d.power_w[k][n];
                    self.best_phases(&ch, k, p, &weights, &d.irs_phases_rad[n])
                        .0
                })
                .collect()
        };
        let design = self.design.with_phases(irs_phases_rad);
        Ok(self.offer(design))
    }

    /// Every device's robust phases and per-draw ratios in every slot, judged by the
    /// weighted rate at [`State::slot_power`]; then the nominal joint schedule-and-power
    /// search on equivalent ratios (one ratio per device and slot whose rate at that power
    /// is the weighted rate), the robust powers of the schedule found, and its phases.
    fn schedule_block(&mut self) -> Result<bool> {
        let weights = self.weights();
        let d = &self.design;
        let n = d.schedule.len();
        let k_count = self.scenario.devices();
        let candidates: Vec<Vec<Candidate>> = if let Some(stacked) = &self.stacked {
            let jobs: Vec<(usize, usize, f64)> = (0..n)
                .flat_map(|i| (0..k_count).map(move |k| (i, k)))
                .map(|(i, k)| (i, k, self.slot_power(i, k)))
                .collect();
            let mut found = self
                .phases_on_kernels(stacked, &jobs, &weights)?
                .into_iter();
            (0..n)
                .map(|i| {
                    (0..k_count)
                        .map(|k| {
                            let r = found.next().expect("one result per job");
                            let p = self.slot_power(i, k);
                            Candidate {
                                equivalent: (r.rate * std::f64::consts::LN_2).exp_m1() / p,
                                phases: r.phases,
                                ratios: r.ratios,
                            }
                        })
                        .collect()
                })
                .collect()
        } else {
            self.candidates_on_host(&weights)
        };
        self.schedule_from(candidates, &weights)
    }

    /// [`State::schedule_block`]'s candidates on the host: per slot its channels, per
    /// device its robust phases and their ratios.
    fn candidates_on_host(&self, weights: &[f64]) -> Vec<Vec<Candidate>> {
        let d = &self.design;
        let n = d.schedule.len();
        let k_count = self.scenario.devices();
        (0..n)
            .into_par_iter()
            .map(|i| {
                let ch =
                    SlotChannels::new(&self.draws.links, &self.draws.gram, &d.trajectory[i + 1]);
                (0..k_count)
                    .map(|k| {
                        let p = self.slot_power(i, k);
                        let (phases, rate) =
                            self.best_phases(&ch, k, p, weights, &d.irs_phases_rad[i]);
                        let ratios = ch.ratios(k, &phases);
                        let equivalent = (rate * std::f64::consts::LN_2).exp_m1() / p;
                        Candidate {
                            phases,
                            ratios,
                            equivalent,
                        }
                    })
                    .collect()
            })
            .collect()
    }

    /// The rest of [`State::schedule_block`] from the candidates: the nominal joint
    /// schedule-and-power search on their equivalent ratios, the robust powers of the
    /// schedule found, and its phases, offered.
    fn schedule_from(&mut self, candidates: Vec<Vec<Candidate>>, weights: &[f64]) -> Result<bool> {
        let d = &self.design;
        let n = d.schedule.len();
        let k_count = self.scenario.devices();
        let ratios: Vec<Vec<f64>> = (0..k_count)
            .map(|k| (0..n).map(|i| candidates[i][k].equivalent).collect())
            .collect();
        let rates: Vec<Vec<f64>> = (0..k_count)
            .map(|k| {
                (0..n)
                    .map(|i| (1.0 + self.slot_power(i, k) * ratios[k][i]).log2())
                    .collect()
            })
            .collect();
        let budget = n as f64 * self.scenario.avg_power_w();
        let p_max = self.scenario.max_power_w();
        let demands = self.scenario.demands_log2();
        let mut best: Option<(Vec<usize>, f64)> = None;
        for mut start in [schedule::best_device(&rates), d.schedule.clone()] {
            if let Ok(value) =
                schedule::improve_with_demands(&mut start, &ratios, budget, p_max, &demands)
                && best.as_ref().is_none_or(|b| value > b.1)
            {
                best = Some((start, value));
            }
        }
        let Some((chosen, _)) = best else {
            return Ok(false);
        };
        let served: Vec<Vec<f64>> = (0..n)
            .map(|i| candidates[i][chosen[i]].ratios.clone())
            .collect();
        let power_w = power::allocate(
            &chosen,
            &served,
            weights,
            k_count,
            self.scenario.avg_power_w(),
            p_max,
        );
        let irs_phases_rad = (0..n)
            .map(|i| candidates[i][chosen[i]].phases.clone())
            .collect();
        let design = Design {
            trajectory: d.trajectory.clone(),
            schedule: chosen,
            power_w,
            irs_phases_rad,
        };
        Ok(self.offer(design))
    }

    fn trajectory_block(&mut self, step_m: &mut f64) -> bool {
        let weights = self.weights();
        let search = trajectory::Search {
            scenario: self.scenario,
            draws: &self.draws.links,
            gram: &self.draws.gram,
            objective: self.objective,
            weights: &weights,
            phases_fixed: self.phases_fixed,
        };
        match search.improve(
            &self.design,
            &self.score.throughput_bits,
            self.score.energy_j,
            step_m,
        ) {
            Some(design) => self.offer(design),
            None => false,
        }
    }
}

impl State<'_> {
    /// The robust rounds (power, schedule, phases, trajectory) until one raises the in-sample
    /// objective by at most [`ROUND_TOLERANCE`], or [`MAX_ROUNDS`] (at most the solve's
    /// iterations) ran; each round is recorded in `history` (its nominal metrics) and
    /// `objective_history`. Returns how they ended and how many ran.
    fn rounds(
        &mut self,
        options: &SolveOptions,
        history: &mut Vec<IterationRecord>,
        objective_history: &mut Vec<f64>,
    ) -> Result<(Status, usize)> {
        let mut step_m = trajectory::INITIAL_STEP_M;
        let mut rounds = 0;
        for _ in 0..MAX_ROUNDS.min(options.max_iterations) {
            rounds += 1;
            let before = self.score.objective_bits_per_j;
            let mut accepted = Vec::new();
            if self.power_block() {
                accepted.push(Block::RobustPower);
            }
            if self.schedule_block()? {
                accepted.push(Block::RobustSchedule);
            }
            if self.phase_block()? {
                accepted.push(Block::RobustPhases);
            }
            if options.baseline != Baseline::StraightLine && self.trajectory_block(&mut step_m) {
                accepted.push(Block::RobustTrajectory);
            }
            let after = self.score.objective_bits_per_j;
            objective_history.push(after);
            let nominal = crate::model::exact_metrics(self.scenario, &self.nominal, &self.design)?;
            history.push(IterationRecord {
                iteration: history.len(),
                energy_efficiency_bits_per_j: nominal.energy_efficiency_bits_per_j,
                throughput_bits: nominal.throughput_bits,
                energy_j: nominal.energy_j,
                trust_radius_m: step_m,
                accepted,
            });
            if after - before <= ROUND_TOLERANCE.max(options.tolerance) * before.abs() {
                return Ok((Status::Converged, rounds));
            }
        }
        Ok((Status::IterationLimit, rounds))
    }
}

/// The robust solve: the nominal solve of `scenario` (`nominal_solve`, on the solve's
/// backend), then the robust blocks until the in-sample objective settles, their phase
/// steps on `kernels` where their [`Profile`](crate::backend::Profile) says that batches pay. The solution's metrics are
/// the nominal ones (jammers where the scenario puts them); [`Solution::robust`] holds the
/// in-sample objective beside them.
pub fn solve(
    scenario: &Scenario,
    kernels: &dyn Kernels,
    options: &SolveOptions,
    nominal_solve: impl FnOnce(&Scenario) -> Result<Solution>,
) -> Result<Solution> {
    scenario.validate()?;
    options.validate(scenario)?;
    let draws = TrainingDraws::new(scenario, false)?;
    let validation = TrainingDraws::new(scenario, true)?;
    let started = std::time::Instant::now();
    let nominal_scenario = Scenario {
        robust_objective: RobustObjective::Nominal,
        ..scenario.clone()
    };
    let start = nominal_solve(&nominal_scenario)?;
    if start.status == Status::Stopped {
        return Ok(Solution {
            scenario: scenario.clone(),
            ..start
        });
    }
    let objective = scenario.robust_objective;
    let first = score(scenario, &draws, objective, &start.design);
    let first_held_out = score_of(scenario, &validation, objective, &start.design);
    let phases_fixed =
        matches!(options.baseline, Baseline::RandomPhases { .. }) || scenario.elements() == 0;
    let stacked = (kernels.profile().batches_pay && !phases_fixed)
        .then(|| StackedDraws::new(scenario, &draws.positions, &draws.gram))
        .filter(StackedDraws::on_kernels);
    let mut state = State {
        scenario,
        kernels,
        stacked,
        nominal: Links::new(scenario),
        draws,
        validation_bits_per_j: first_held_out,
        validation,
        objective,
        design: start.design.clone(),
        score: first.clone(),
        phases_fixed,
    };
    let mut history = start.history.clone();
    let mut objective_history = vec![first.objective_bits_per_j];
    let (status, rounds) = match start.status {
        Status::Failed { .. } => (start.status.clone(), 0),
        _ => state.rounds(options, &mut history, &mut objective_history)?,
    };
    feasibility::check(scenario, &state.design)?;
    let metrics = crate::model::exact_metrics(scenario, &state.nominal, &state.design)?;
    let s = &state.score;
    Ok(Solution {
        scenario: scenario.clone(),
        design: state.design,
        metrics,
        history,
        status,
        backend: start.backend,
        baseline: options.baseline,
        wall_time_s: started.elapsed().as_secs_f64(),
        robust: Some(RobustRecord {
            objective,
            jammer_position_error_m: scenario.jammer_error_m(),
            samples: state.draws.links.len(),
            seed: scenario.robust_draw_seed(),
            in_sample_bits_per_j: s.objective_bits_per_j,
            in_sample_mean_bits_per_j: s.mean_bits_per_j,
            in_sample_worst_bits_per_j: s.worst_bits_per_j,
            nominal_design_in_sample_bits_per_j: first.objective_bits_per_j,
            held_out_bits_per_j: state.validation_bits_per_j,
            nominal_design_held_out_bits_per_j: first_held_out,
            nominal_design_bits_per_j: start.metrics.energy_efficiency_bits_per_j,
            rounds,
            objective_history_bits_per_j: objective_history,
        }),
        active: None,
    })
}
