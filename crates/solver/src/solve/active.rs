//! The active IRS's solve (docs/model.md, "Active IRS", its solve): the passive design of the
//! same scenario first, then rounds of two blocks on its trajectory and schedule, on the host
//! in f64, until the EE (over the propulsion's and the IRS's energy) stops rising:
//! 1. every slot's reflection coefficients by the active per-slot update
//!    ([`ActiveSlot`]), from the slot's current ones at its current power, which stays
//!    within the budget, so no slot's SINR falls;
//! 2. every device's powers by water-filling with each slot's cap, the lesser of p_max and
//!    the power that fills the budget ([`ActiveIrs::power_cap_w`]); the old powers meet the
//!    new caps, so no device's bits fall. A demand the rounds do not meet is refused.

use num_complex::Complex64;
use rayon::prelude::*;

use super::options::{ActiveRecord, Baseline, Binding, Solution, SolveOptions, Status};
use crate::backend::cpu::active::ActiveSlot;
use crate::error::{Error, Result};
use crate::model::active::{ActiveEvaluation, ActiveIrs};
use crate::model::{Design, Links, feasibility, metrics};
use crate::scenario::Scenario;

/// Bisection steps of [`capped_water_fill`]'s water level.
const LEVEL_STEPS: usize = 200;
/// A slot's output counts as meeting the budget within this relative margin, and an
/// element's amplitude as at a_max within it ([`Binding`]).
const BINDING_MARGIN: f64 = 1e-9;

/// Solves `scenario` with its active IRS: `passive_solve` on the same scenario with a passive
/// IRS ([`Scenario::passive`]), then the active rounds from its design, the coefficients
/// starting at unit amplitude on its phases (scaled into the budget where they exceed it).
/// A passive solve stopped by its progress callback gets no round.
pub fn solve(
    scenario: &Scenario,
    options: &SolveOptions,
    passive_solve: impl FnOnce(&Scenario) -> Result<Solution>,
) -> Result<Solution> {
    scenario.validate()?;
    options.validate(scenario)?;
    let irs = ActiveIrs::of(scenario)
        .ok_or_else(|| Error::invalid("irs_mode", "passive", "active, for the active solve"))?;
    if let Baseline::RandomPhases { .. } = options.baseline {
        return Err(Error::invalid(
            "baseline",
            "random-phases",
            "a baseline that keeps the IRS's phases optimized with irs_mode = \"active\" (the \
             active rounds set every element's phase and amplitude)",
        ));
    }
    let started = std::time::Instant::now();
    let start = passive_solve(&scenario.passive())?;
    let links = Links::new(scenario);
    let mut state = Rounds::new(scenario, &links, &irs, start.design.clone());
    let passive_bits_per_j = start.metrics.energy_efficiency_bits_per_j;
    let mut history = vec![state.eval.metrics.energy_efficiency_bits_per_j];
    if start.status != Status::Stopped {
        while history.len() <= options.max_iterations {
            let before = state.eval.metrics.energy_efficiency_bits_per_j;
            let rose = state.round(options)?;
            let after = state.eval.metrics.energy_efficiency_bits_per_j;
            history.push(after);
            if !rose || after - before <= options.tolerance * before {
                break;
            }
        }
    }
    feasibility::check(scenario, &state.design)?;
    let slot_bits: Vec<f64> = state
        .eval
        .sinr
        .iter()
        .map(|&x| metrics::slot_bits(scenario, x))
        .collect();
    // The rounds keep the passive schedule and give each device the most bits its slots
    // allow; a demand they cannot meet needs another budget (or another schedule, which the
    // active rounds do not search).
    feasibility::check_demands(scenario, &state.design, &slot_bits).map_err(|e| match e {
        Error::Infeasible { what } => Error::invalid(
            "min_throughput_bits",
            what,
            format!(
                "demands an active IRS with P_A = {} dBm meets on the passive design's \
                 schedule (raise irs_power_budget_dbm, or lower the demand)",
                scenario
                    .with_active_defaults()
                    .irs_power_budget_dbm
                    .unwrap_or_default()
            ),
        ),
        e => e,
    })?;
    feasibility::check_metrics(&state.eval.metrics)?;
    let record = state.record(passive_bits_per_j, history);
    Ok(Solution {
        scenario: scenario.with_active_defaults(),
        metrics: state.eval.metrics,
        design: state.design,
        history: start.history,
        status: start.status,
        backend: format!("{} (active rounds: cpu f64)", start.backend),
        baseline: options.baseline,
        wall_time_s: started.elapsed().as_secs_f64(),
        robust: None,
        active: Some(record),
    })
}

/// The active rounds' state: the design (its phases the coefficients' arguments), the
/// coefficients and their evaluation.
struct Rounds<'a> {
    scenario: &'a Scenario,
    links: &'a Links,
    irs: &'a ActiveIrs,
    design: Design,
    reflections: Vec<Vec<Complex64>>,
    eval: ActiveEvaluation,
}

impl<'a> Rounds<'a> {
    fn new(scenario: &'a Scenario, links: &'a Links, irs: &'a ActiveIrs, design: Design) -> Self {
        let reflections: Vec<Vec<Complex64>> = (0..design.schedule.len())
            .into_par_iter()
            .map(|n| {
                let unit: Vec<Complex64> = design.irs_phases_rad[n]
                    .iter()
                    .map(|t| Complex64::from_polar(1.0, *t))
                    .collect();
                slot(links, irs, &design, n).feasible(&unit)
            })
            .collect();
        let design = with_arguments(design, &reflections);
        let eval = irs.evaluate(scenario, links, &design, &reflections);
        Rounds {
            scenario,
            links,
            irs,
            design,
            reflections,
            eval,
        }
    }

    /// One round of both blocks; kept, and true, if the EE rose.
    fn round(&mut self, options: &SolveOptions) -> Result<bool> {
        let (links, irs, design) = (self.links, self.irs, &self.design);
        let settings = &options.phase;
        let updated: Vec<(Vec<Complex64>, f64, f64)> = (0..design.schedule.len())
            .into_par_iter()
            .map(|n| {
                let slot = slot(links, irs, design, n);
                let out = slot.optimize(
                    &self.reflections[n],
                    settings.max_iterations as usize,
                    settings.tolerance,
                );
                let k = design.schedule[n];
                let cap = irs
                    .power_cap_w(links, k, &out.reflections)
                    .min(self.scenario.max_power_w());
                (out.reflections, out.ratio, cap)
            })
            .collect();
        let mut power = vec![vec![0.0; design.schedule.len()]; self.scenario.devices()];
        let budget = design.schedule.len() as f64 * self.scenario.avg_power_w();
        for (k, row) in power.iter_mut().enumerate() {
            let slots: Vec<usize> = (0..design.schedule.len())
                .filter(|&n| design.schedule[n] == k)
                .collect();
            let ratios: Vec<f64> = slots.iter().map(|&n| updated[n].1).collect();
            let caps: Vec<f64> = slots.iter().map(|&n| updated[n].2).collect();
            for (&n, p) in slots.iter().zip(capped_water_fill(&ratios, &caps, budget)) {
                row[n] = p;
            }
        }
        let reflections: Vec<Vec<Complex64>> = updated.into_iter().map(|u| u.0).collect();
        let candidate = with_arguments(
            Design {
                power_w: power,
                ..design.clone()
            },
            &reflections,
        );
        let eval = irs.evaluate(self.scenario, links, &candidate, &reflections);
        let rose = eval.metrics.energy_efficiency_bits_per_j
            > self.eval.metrics.energy_efficiency_bits_per_j;
        if rose {
            (self.design, self.reflections, self.eval) = (candidate, reflections, eval);
        }
        Ok(rose)
    }

    /// The record of the returned design.
    fn record(&self, passive_bits_per_j: f64, history: Vec<f64>) -> ActiveRecord {
        let binding = self
            .reflections
            .iter()
            .zip(&self.eval.output_w)
            .map(|(u, out)| {
                let gain = u
                    .iter()
                    .any(|u| u.norm() >= self.irs.gain_max * (1.0 - BINDING_MARGIN));
                let budget = *out >= self.irs.budget_w * (1.0 - BINDING_MARGIN);
                match (gain, budget) {
                    (false, false) => Binding::Neither,
                    (true, false) => Binding::Gain,
                    (false, true) => Binding::Budget,
                    (true, true) => Binding::Both,
                }
            })
            .collect();
        ActiveRecord {
            irs_amplitudes: self
                .reflections
                .iter()
                .map(|u| u.iter().map(|u| u.norm()).collect())
                .collect(),
            output_power_w: self.eval.output_w.clone(),
            binding,
            propulsion_energy_j: self.eval.propulsion_j,
            irs_energy_j: self.eval.irs_j,
            passive_bits_per_j,
            rounds: history.len() - 1,
            history_bits_per_j: history,
        }
    }
}

/// Slot n's active problem at the design's waypoint, device and power.
fn slot<'a>(links: &'a Links, irs: &ActiveIrs, design: &Design, n: usize) -> ActiveSlot<'a> {
    let k = design.schedule[n];
    ActiveSlot::new(
        links,
        irs,
        &design.trajectory[n + 1],
        k,
        design.power_w[k][n],
    )
}

/// `design` with the arguments of `reflections` for its phases (in [0, 2π)).
fn with_arguments(design: Design, reflections: &[Vec<Complex64>]) -> Design {
    let phases = reflections
        .iter()
        .map(|u| {
            u.iter()
                .map(|u| u.arg().rem_euclid(std::f64::consts::TAU))
                .collect()
        })
        .collect();
    Design {
        irs_phases_rad: phases,
        ..design
    }
}

/// Water-filling with a cap per slot: p_n = clamp(μ − 1/r_n, 0, cap_n) at the highest level μ
/// whose total stays within `budget` (W·slots), or every cap where they fit the budget; 0
/// where r_n ≤ 0. The total is non-decreasing in μ, so a bisection finds the level.
pub fn capped_water_fill(ratios: &[f64], caps: &[f64], budget: f64) -> Vec<f64> {
    let at = |level: f64| -> Vec<f64> {
        ratios
            .iter()
            .zip(caps)
            .map(|(&r, &cap)| {
                if r > 0.0 {
                    (level - 1.0 / r).clamp(0.0, cap)
                } else {
                    0.0
                }
            })
            .collect()
    };
    let full: f64 = ratios
        .iter()
        .zip(caps)
        .map(|(&r, &cap)| if r > 0.0 { cap } else { 0.0 })
        .sum();
    if full <= budget {
        return at(f64::INFINITY);
    }
    let mut hi = ratios
        .iter()
        .zip(caps)
        .filter(|(r, _)| **r > 0.0)
        .map(|(r, cap)| 1.0 / r + cap)
        .fold(0.0, f64::max);
    let mut lo = 0.0;
    for _ in 0..LEVEL_STEPS {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if at(mid).iter().sum::<f64>() <= budget {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    at(lo)
}
