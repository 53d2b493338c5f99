//! The training and held-out draws of the jammer positions, and the exact in-sample score of
//! a design over them (docs/model.md, "Robust objectives").

use rayon::prelude::*;

use super::slot;
use crate::error::{Error, Result};
use crate::model::exact::channel_gains;
use crate::model::jammer_draws::draw_positions;
use crate::model::metrics::{self, Design};
use crate::model::{Links, propulsion};
use crate::scenario::{Jammer, RobustObjective, Scenario};

/// The worst-case weights' temperature: draw s gets weight ∝ exp(−(T_s − T_min) / (τ T_min)),
/// T_s its throughput. Small enough that the weights follow the few worst draws, large
/// enough that a block does not chase one draw while its neighbours fall below it.
const WORST_TEMPERATURE: f64 = 0.02;

/// The S training draws of the jammer positions: one [`Links`] per draw, with every jammer
/// moved to its drawn position (the devices and the IRS as in the scenario).
pub struct TrainingDraws {
    /// `positions[s][j]`: jammer j's position in draw s, in m.
    pub positions: Vec<Vec<[f64; 3]>>,
    /// The links of each draw.
    pub links: Vec<Links>,
    /// The draws' [`slot::jammer_gram`], which bounds every slot's phase-step curvature.
    pub gram: Vec<Vec<f64>>,
}

impl TrainingDraws {
    /// Draws `robust_samples` jammer sets within `jammer_position_error_m` of the nominal
    /// positions, seeded by `robust_seed`, the way `evaluate --jammer-error-m` draws them
    /// ([`draw_positions`]). A draw whose scenario is invalid (a jammer on the IRS) is an
    /// error that names `jammer_position_error_m`.
    ///
    /// With `validation`, the next S draws of the same stream instead: the held-out set
    /// that a block's result must not do worse on (a block's result is kept only if it does not do worse on them).
    pub fn new(scenario: &Scenario, validation: bool) -> Result<TrainingDraws> {
        let assumed = scenario.jammer_list();
        let s = scenario.robust_sample_count();
        let mut positions = draw_positions(
            &assumed,
            scenario.jammer_error_m(),
            if validation { 2 * s } else { s },
            scenario.robust_draw_seed(),
        );
        positions.drain(..if validation { s } else { 0 });
        let links = positions
            .iter()
            .map(|p| {
                let jammers: Vec<Jammer> = assumed
                    .iter()
                    .zip(p)
                    .map(|(j, &position)| Jammer { position, ..*j })
                    .collect();
                let moved = scenario.with_jammers(jammers);
                moved.validate().map_err(|e| Error::InvalidParameter {
                    name: "jammer_position_error_m".into(),
                    value: format!("{} m (a training draw at {p:?})", scenario.jammer_error_m()),
                    allowed: format!("a radius whose draws the scenario allows ({e})"),
                })?;
                Ok(Links::new(&moved))
            })
            .collect::<Result<_>>()?;
        let links: Vec<Links> = links;
        let gram = slot::jammer_gram(&links);
        Ok(TrainingDraws {
            positions,
            links,
            gram,
        })
    }
}

/// A design's exact in-sample figures over the training draws.
#[derive(Clone, Debug)]
pub struct Score {
    /// The objective: the mean or the smallest EE over the draws, in bit/J.
    pub objective_bits_per_j: f64,
    /// Mean EE over the draws, in bit/J.
    pub mean_bits_per_j: f64,
    /// Smallest EE over the draws, in bit/J.
    pub worst_bits_per_j: f64,
    /// Throughput of each draw, in bits.
    pub throughput_bits: Vec<f64>,
    /// `ratios[n][s]`: SINR per watt of slot n's device in draw s.
    pub ratios: Vec<Vec<f64>>,
    /// Propulsion energy, in J (the same in every draw).
    pub energy_j: f64,
}

/// Scores `design` exactly ([`channel_gains`] of each draw's links) for `objective`.
pub fn score(
    scenario: &Scenario,
    draws: &TrainingDraws,
    objective: RobustObjective,
    design: &Design,
) -> Score {
    let positions = &design.trajectory[1..];
    let per_draw: Vec<(f64, Vec<f64>)> = draws
        .links
        .par_iter()
        .map(|links| {
            let gains = channel_gains(links, positions, &design.irs_phases_rad);
            let eval = metrics::evaluate(scenario, links, design, &gains);
            let ratios = design
                .schedule
                .iter()
                .enumerate()
                .map(|(n, &k)| gains.sinr(links, 1.0, k, n))
                .collect();
            (eval.metrics.throughput_bits, ratios)
        })
        .collect();
    let energy_j =
        propulsion::flight_energy_j(&scenario.propulsion, &design.trajectory, scenario.slot_s);
    let throughput_bits: Vec<f64> = per_draw.iter().map(|d| d.0).collect();
    let n = design.schedule.len();
    let ratios = (0..n)
        .map(|i| per_draw.iter().map(|d| d.1[i]).collect())
        .collect();
    let s = throughput_bits.len() as f64;
    let mean_bits_per_j = throughput_bits.iter().sum::<f64>() / s / energy_j;
    let worst_bits_per_j = throughput_bits
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        / energy_j;
    Score {
        objective_bits_per_j: match objective {
            RobustObjective::Worst => worst_bits_per_j,
            _ => mean_bits_per_j,
        },
        mean_bits_per_j,
        worst_bits_per_j,
        throughput_bits,
        ratios,
        energy_j,
    }
}

/// The objective of `design` over `draws`, in bit/J.
pub(super) fn score_of(
    scenario: &Scenario,
    draws: &TrainingDraws,
    objective: RobustObjective,
    design: &Design,
) -> f64 {
    score(scenario, draws, objective, design).objective_bits_per_j
}

/// The draws' weights μ_s (summing to 1) that the blocks maximize Σ_s μ_s (rate in draw s)
/// with: 1/S for the mean; for the worst case a soft minimum of the throughputs (weight
/// ∝ exp(−(T_s − T_min)/(τ T_min)), τ = 0.02), which follows the draws at
/// the bottom as they change.
pub fn draw_weights(objective: RobustObjective, throughput_bits: &[f64]) -> Vec<f64> {
    let s = throughput_bits.len();
    if objective != RobustObjective::Worst {
        return vec![1.0 / s as f64; s];
    }
    let low = throughput_bits
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let scale = WORST_TEMPERATURE * low.max(f64::MIN_POSITIVE);
    let raw: Vec<f64> = throughput_bits
        .iter()
        .map(|t| (-(t - low) / scale).exp())
        .collect();
    let total: f64 = raw.iter().sum();
    raw.iter().map(|r| r / total).collect()
}
