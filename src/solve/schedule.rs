//! Scheduling block: the paper's LP relaxation (its problem (14)) and its closed form.
//!
//! With powers and phases fixed, `max Σ_n Σ_k u_k[n] R_k[n]` s.t. `Σ_k u_k[n] ≤ 1`,
//! `0 ≤ u_k[n] ≤ 1` separates over slots, and each slot's LP is maximized at a vertex: the
//! device of largest `R_k[n]`. The driver uses that closed form; [`lp_relaxation`] solves the
//! LP as the paper states it (clarabel), and the tests show that both agree and that the LP
//! optimum is integral.
//!
//! Candidates are judged with phases optimized for them (K phase problems per slot) and with
//! the power each would use in that slot ([`super::power::candidate_power`]).
//!
//! With the powers fixed, as the paper has them, the LP cannot see that a device's power
//! depends on how many slots it gets: every device judged at its one-more-slot power wins
//! too many slots at once. [`refine`] therefore follows the LP with single-slot moves, each
//! kept only if the exactly water-filled throughput of the two devices involved rises.

use clarabel::solver::SupportedConeT;

use super::conic::{Affine, ConicProblem};
use super::power::water_fill;
use crate::error::Result;

/// Per slot, the device with the largest rate (`rates[k][n]`); ties go to the lower index.
pub fn best_device(rates: &[Vec<f64>]) -> Vec<usize> {
    let n = rates.first().map_or(0, Vec::len);
    (0..n)
        .map(|i| {
            let mut best = 0;
            for k in 1..rates.len() {
                if rates[k][i] > rates[best][i] {
                    best = k;
                }
            }
            best
        })
        .collect()
}

/// Solves the relaxed LP with clarabel; returns `u[k][n]` in `[0, 1]`.
pub fn lp_relaxation(rates: &[Vec<f64>]) -> Result<Vec<Vec<f64>>> {
    let k = rates.len();
    let n = rates.first().map_or(0, Vec::len);
    let scale = rates
        .iter()
        .flatten()
        .fold(0.0_f64, |a, &r| a.max(r.abs()))
        .max(f64::MIN_POSITIVE);
    let mut lp = ConicProblem::new(k * n);
    let var = |dev: usize, slot: usize| dev * n + slot;
    for dev in 0..k {
        for slot in 0..n {
            lp.add_linear(var(dev, slot), -rates[dev][slot] / scale);
        }
    }
    let mut bounds = Vec::new();
    for slot in 0..n {
        let mut total = Affine::constant(1.0);
        for dev in 0..k {
            total.add(var(dev, slot), -1.0);
        }
        bounds.push(total);
    }
    for i in 0..k * n {
        bounds.push(Affine::var(i, 1.0));
        bounds.push(Affine::constant(1.0).with(i, -1.0));
    }
    let count = bounds.len();
    lp.add_cone(SupportedConeT::NonnegativeConeT(count), bounds);
    let x = lp.solve("schedule")?;
    Ok((0..k)
        .map(|dev| (0..n).map(|s| x[var(dev, s)]).collect())
        .collect())
}

/// Σ log2(1 + p r) over a device's slots after water-filling its budget over them.
fn device_bits(ratios: &[f64], slots: &[usize], budget: f64, max_power: f64) -> f64 {
    let own: Vec<f64> = slots.iter().map(|&i| ratios[i]).collect();
    let wf = water_fill(&own, budget, max_power);
    own.iter()
        .zip(&wf.powers)
        .map(|(r, p)| (1.0 + p * r).log2())
        .sum()
}

/// Local search over the schedule: moves one slot to another device whenever that raises
/// the water-filled throughput (`ratios[k][n]`: SINR per watt). Returns the total in
/// log2 units (bits per slot-Hz); it never decreases.
pub fn refine(
    schedule: &mut [usize],
    ratios: &[Vec<f64>],
    budget: f64,
    max_power: f64,
    max_sweeps: usize,
) -> f64 {
    let k = ratios.len();
    let mut slots: Vec<Vec<usize>> = vec![Vec::new(); k];
    for (i, &d) in schedule.iter().enumerate() {
        slots[d].push(i);
    }
    let mut value: Vec<f64> = (0..k)
        .map(|d| device_bits(&ratios[d], &slots[d], budget, max_power))
        .collect();
    for _ in 0..max_sweeps {
        let mut moved = false;
        for i in 0..schedule.len() {
            let from = schedule[i];
            let without: Vec<usize> = slots[from].iter().copied().filter(|&j| j != i).collect();
            let from_value = device_bits(&ratios[from], &without, budget, max_power);
            let mut best: Option<(usize, f64, f64)> = None;
            for to in (0..k).filter(|&d| d != from) {
                let mut with = slots[to].clone();
                with.push(i);
                let to_value = device_bits(&ratios[to], &with, budget, max_power);
                let gain = from_value + to_value - value[from] - value[to];
                if gain > 1e-12 * (value[from] + value[to]).max(1.0)
                    && best.is_none_or(|(_, g, _)| gain > g)
                {
                    best = Some((to, gain, to_value));
                }
            }
            if let Some((to, _, to_value)) = best {
                slots[from] = without;
                slots[to].push(i);
                value[from] = from_value;
                value[to] = to_value;
                schedule[i] = to;
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
    value.iter().sum()
}
