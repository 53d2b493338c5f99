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
//! too many slots at once. [`improve`] therefore treats schedule and powers jointly: it
//! follows the LP with single-slot reassignments and two-slot swaps, each kept only if the
//! exactly water-filled throughput of the devices involved rises, until no such move is
//! left (a local optimum of the joint block, by construction).
//!
//! # Prices
//! Each device's water-filling has a Lagrange multiplier, its price λ_k = log2(e)/μ_k per
//! watt (μ_k its water level; 0 when the budget does not bind). With r_k(n) the SINR per watt
//! of device k in slot n and
//! φ_k(n; λ) = max_{0 ≤ p ≤ p_max} log2(1 + p r_k(n)) − λ p, weak duality gives, for any set
//! of slots T and any λ ≥ 0, V_k(T) ≤ Σ_{n∈T} φ_k(n; λ) + λ N p̄, with equality at T = S_k
//! and λ = λ_k. Two consequences:
//! * a move's exact gain is at most the change of Σ φ at the current prices, so
//!   [`improve`] evaluates exactly only the moves whose bound is positive (no improving move
//!   is skipped);
//! * over all schedules, Σ_n max_k φ_k(n; λ_k) + Σ_k λ_k N p̄ bounds the block's optimum
//!   for every λ ≥ 0; [`dual_bound`] minimizes it, which certifies how far any schedule can
//!   be from the best one.

use clarabel::solver::SupportedConeT;

use super::conic::{Affine, ConicProblem};
use super::power::{Breakpoints, water_fill};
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

/// Σ log2(1 + p r) over a device's slots (`ratios[i]` for each i in `slots`) after
/// water-filling its budget over them, and the budget's price λ = log2(e)/μ (0 when the
/// budget does not bind).
pub fn device_value(ratios: &[f64], slots: &[usize], budget: f64, max_power: f64) -> (f64, f64) {
    let own: Vec<f64> = slots.iter().map(|&i| ratios[i]).collect();
    let wf = water_fill(&own, budget, max_power);
    let bits = own
        .iter()
        .zip(&wf.powers)
        .map(|(r, p)| (1.0 + p * r).log2())
        .sum();
    let price = wf.level.map_or(0.0, |mu| std::f64::consts::LOG2_E / mu);
    (bits, price)
}

/// What device `k` would collect with every slot (its budget water-filled over all of them),
/// in log2 units: no schedule gives it more.
pub fn alone_bits(ratios: &[Vec<f64>], k: usize, budget: f64, max_power: f64) -> f64 {
    let all: Vec<usize> = (0..ratios[k].len()).collect();
    device_value(&ratios[k], &all, budget, max_power).0
}

/// φ(λ) = max_{0 ≤ p ≤ p_max} log2(1 + p r) − λ p, and the power that attains it.
pub fn priced_slot(ratio: f64, price: f64, max_power: f64) -> (f64, f64) {
    if ratio <= 0.0 {
        return (0.0, 0.0);
    }
    let p = if price > 0.0 {
        (std::f64::consts::LOG2_E / price - 1.0 / ratio).clamp(0.0, max_power)
    } else {
        max_power
    };
    ((1.0 + p * ratio).log2() - price * p, p)
}

/// The joint schedule-and-power block's state: each device's slots, water-filled bits and
/// price, and the priced slot values φ_k(n) at those prices.
struct Block<'a> {
    ratios: &'a [Vec<f64>],
    budget: f64,
    max_power: f64,
    /// Each device's demand in log2 units (empty: none).
    demands: &'a [f64],
    slots: Vec<Vec<usize>>,
    bits: Vec<f64>,
    phi: Vec<Vec<f64>>,
    /// Each device's water-filling breakpoints over its slots, for the moves' values.
    breaks: Vec<Breakpoints>,
}

impl<'a> Block<'a> {
    fn new(
        schedule: &[usize],
        ratios: &'a [Vec<f64>],
        budget: f64,
        max_power: f64,
        demands: &'a [f64],
    ) -> Self {
        let k = ratios.len();
        let mut block = Block {
            ratios,
            budget,
            max_power,
            demands,
            slots: vec![Vec::new(); k],
            bits: vec![0.0; k],
            phi: vec![Vec::new(); k],
            breaks: vec![Breakpoints::default(); k],
        };
        for (i, &d) in schedule.iter().enumerate() {
            block.slots[d].push(i);
        }
        for d in 0..k {
            block.update(d);
        }
        block
    }

    /// Recomputes device `d`'s bits, price and priced slot values after its slots changed.
    fn update(&mut self, d: usize) {
        self.breaks[d] = Breakpoints::of(&self.ratios[d], &self.slots[d], self.max_power);
        let (bits, level) = self.water_filled(d, usize::MAX, None);
        let price = level.map_or(0.0, |mu| std::f64::consts::LOG2_E / mu);
        self.bits[d] = bits;
        self.phi[d] = self.ratios[d]
            .iter()
            .map(|&r| priced_slot(r, price, self.max_power).0)
            .collect();
    }

    /// Device `d`'s bits and water level with slot `remove` taken out and `add` put in last:
    /// what [`device_value`] gives for that slot list, bit for bit, without sorting again.
    fn water_filled(&self, d: usize, remove: usize, add: Option<usize>) -> (f64, Option<f64>) {
        self.breaks[d].water_filled(
            &self.ratios[d],
            &self.slots[d],
            remove,
            add,
            self.budget,
            self.max_power,
        )
    }

    fn value_with(&self, d: usize, remove: usize, add: Option<usize>) -> f64 {
        self.water_filled(d, remove, add).0
    }

    fn total(&self) -> f64 {
        self.bits.iter().sum()
    }

    /// Whether device `d` meets its demand with `bits` (to a relative 1e-12).
    fn meets(&self, d: usize, bits: f64) -> bool {
        self.demands
            .get(d)
            .is_none_or(|&need| bits >= need * (1.0 - 1e-12))
    }

    /// The device furthest below its demand, with what it has and needs.
    fn shortfall(&self) -> Option<(usize, f64, f64)> {
        (0..self.bits.len())
            .filter(|&d| !self.meets(d, self.bits[d]))
            .map(|d| (d, self.bits[d], self.demands[d]))
            .max_by(|a, b| (a.2 - a.1).total_cmp(&(b.2 - b.1)))
    }

    /// How far device `d` is below its demand with `bits` (0 if it meets it).
    fn deficit(&self, d: usize, bits: f64) -> f64 {
        self.demands
            .get(d)
            .map_or(0.0, |&need| (need - bits).max(0.0))
    }

    /// One sweep of the repair: each slot moves to the device where that lowers the total
    /// deficit Σ_k max(D_k − V_k, 0) most (moves between two short devices included).
    /// Returns whether a slot moved.
    fn repair_sweep(&mut self, schedule: &mut [usize]) -> bool {
        let mut moved = false;
        for i in 0..schedule.len() {
            let from = schedule[i];
            let without = self.value_with(from, i, None);
            let lost = self.deficit(from, without) - self.deficit(from, self.bits[from]);
            let mut best: Option<(f64, usize)> = None;
            for to in (0..self.ratios.len()).filter(|&d| d != from) {
                if self.deficit(to, self.bits[to]) <= 0.0 {
                    continue; // a device that meets its demand gains nothing here
                }
                let with = self.value_with(to, usize::MAX, Some(i));
                let change = lost + self.deficit(to, with) - self.deficit(to, self.bits[to]);
                let tol = 1e-12 * self.demands[to];
                if change < -tol && best.is_none_or(|(c, _)| change < c) {
                    best = Some((change, to));
                }
            }
            if let Some((_, to)) = best {
                self.apply(schedule, i, to, None);
                moved = true;
            }
        }
        moved
    }

    /// Moves slot i from `from` to `to`, or swaps it with slot j of `to`.
    fn apply(&mut self, schedule: &mut [usize], i: usize, to: usize, swap_with: Option<usize>) {
        let from = schedule[i];
        self.slots[from].retain(|&s| s != i);
        self.slots[to].push(i);
        schedule[i] = to;
        if let Some(j) = swap_with {
            self.slots[to].retain(|&s| s != j);
            self.slots[from].push(j);
            schedule[j] = from;
        }
        self.update(from);
        self.update(to);
    }

    /// The best single reassignment of slot i, if one raises the total by more than `tol`.
    fn best_reassignment(&self, schedule: &[usize], i: usize, tol: f64) -> Option<(usize, f64)> {
        let from = schedule[i];
        let mut best: Option<(usize, f64)> = None;
        let mut from_value = None;
        for to in (0..self.ratios.len()).filter(|&d| d != from) {
            if self.phi[to][i] - self.phi[from][i] <= tol {
                continue; // the exact gain is at most this bound
            }
            let without = *from_value.get_or_insert_with(|| self.value_with(from, i, None));
            if !self.meets(from, without) {
                return None; // losing slot i takes `from` below its demand, whoever gets it
            }
            let gain = without + self.value_with(to, usize::MAX, Some(i))
                - self.bits[from]
                - self.bits[to];
            if gain > tol && best.is_none_or(|(_, g)| gain > g) {
                best = Some((to, gain));
            }
        }
        best
    }

    /// The exact gain of swapping the devices of slots i and j, when its bound exceeds `tol`.
    fn swap_gain(&self, schedule: &[usize], i: usize, j: usize, tol: f64) -> Option<f64> {
        let (a, b) = (schedule[i], schedule[j]);
        if a == b {
            return None;
        }
        let bound = self.phi[a][j] - self.phi[a][i] + self.phi[b][i] - self.phi[b][j];
        if bound <= tol {
            return None;
        }
        let (va, vb) = (
            self.value_with(a, i, Some(j)),
            self.value_with(b, j, Some(i)),
        );
        let gain = va + vb - self.bits[a] - self.bits[b];
        (gain > tol && self.meets(a, va) && self.meets(b, vb)).then_some(gain)
    }
}

/// Local search of the joint schedule-and-power block: single-slot reassignments and
/// two-slot swaps, each with both devices' powers re-water-filled (`ratios[k][n]`: SINR per
/// watt), applied while one raises the throughput. On return no such move raises it by more
/// than 1e-12 of the total. Returns the total in log2 units (bits per slot-Hz); it never
/// decreases.
pub fn improve(schedule: &mut [usize], ratios: &[Vec<f64>], budget: f64, max_power: f64) -> f64 {
    match improve_with_demands(schedule, ratios, budget, max_power, &[]) {
        Ok(total) => total,
        Err(_) => unreachable!("no demands, no shortfall"),
    }
}

/// A device that no schedule the repair found lets meet its demand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shortfall {
    /// The device.
    pub device: usize,
    /// What it collects at best, in log2 units.
    pub has: f64,
    /// Its demand, in log2 units.
    pub needs: f64,
}

/// [`improve`] under a minimum throughput per device (`demands[k]` in log2 units; empty:
/// none). First a repair: sweeps of single-slot moves, each to the device where it lowers the
/// total shortfall Σ_k max(D_k − V_k, 0) most, until every demand is met or a sweep moves
/// nothing (the shortfall falls strictly, so this ends). Then the same local search, with
/// only moves that keep every demand met. Fails with the device furthest short if the repair
/// cannot meet every demand.
pub fn improve_with_demands(
    schedule: &mut [usize],
    ratios: &[Vec<f64>],
    budget: f64,
    max_power: f64,
    demands: &[f64],
) -> std::result::Result<f64, Shortfall> {
    let mut block = Block::new(schedule, ratios, budget, max_power, demands);
    let n = schedule.len();
    while block.shortfall().is_some() && block.repair_sweep(schedule) {}
    if let Some((device, has, needs)) = block.shortfall() {
        return Err(Shortfall { device, has, needs });
    }
    loop {
        let tol = 1e-12 * block.total().max(1.0);
        let mut moved = false;
        for i in 0..n {
            if let Some((to, _)) = block.best_reassignment(schedule, i, tol) {
                block.apply(schedule, i, to, None);
                moved = true;
            }
        }
        for i in 0..n {
            for j in i + 1..n {
                if block.swap_gain(schedule, i, j, tol).is_some() {
                    let to = schedule[j];
                    block.apply(schedule, i, to, Some(j));
                    moved = true;
                }
            }
        }
        if !moved {
            return Ok(block.total());
        }
    }
}

/// The best single move of each kind from `schedule` (positive gains only), in log2 units:
/// what [`improve`] would still find. Used by the local-optimality check.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BestMoves {
    /// Largest gain of reassigning one slot, with (slot, new device).
    pub reassignment: Option<(f64, usize, usize)>,
    /// Largest gain of swapping the devices of two slots, with (slot, slot).
    pub swap: Option<(f64, usize, usize)>,
}

/// Scans every single reassignment and every two-slot swap of `schedule` exactly (bounds
/// skip only moves that cannot beat the best found so far) and returns the best of each
/// that keeps every demand (`demands[k]`, log2 units; empty: none) met.
pub fn best_moves(
    schedule: &[usize],
    ratios: &[Vec<f64>],
    budget: f64,
    max_power: f64,
    demands: &[f64],
) -> BestMoves {
    let block = Block::new(schedule, ratios, budget, max_power, demands);
    let n = schedule.len();
    let mut best = BestMoves::default();
    for i in 0..n {
        let floor = best.reassignment.map_or(0.0, |b| b.0);
        if let Some((to, gain)) = block.best_reassignment(schedule, i, floor) {
            best.reassignment = Some((gain, i, to));
        }
    }
    for i in 0..n {
        for j in i + 1..n {
            let floor = best.swap.map_or(0.0, |b| b.0);
            if let Some(gain) = block.swap_gain(schedule, i, j, floor) {
                best.swap = Some((gain, i, j));
            }
        }
    }
    best
}

/// An upper bound on the joint block's optimum over every schedule: the Lagrangian dual
/// Σ_n max_k φ_k(n; λ_k) + Σ_k λ_k B at the prices found, in log2 units.
#[derive(Clone, Debug, PartialEq)]
pub struct DualBound {
    /// The bound; no schedule with any powers within the budgets does better.
    pub value: f64,
    /// The prices λ_k (log2 units per watt) it was evaluated at.
    pub prices: Vec<f64>,
    /// The schedule the prices suggest: each slot's device of largest φ_k(n; λ_k).
    pub schedule: Vec<usize>,
}

fn dual_value(
    ratios: &[Vec<f64>],
    prices: &[f64],
    budget: f64,
    max_power: f64,
) -> (f64, Vec<usize>) {
    let n = ratios.first().map_or(0, Vec::len);
    let mut total: f64 = prices.iter().map(|l| l * budget).sum();
    let mut schedule = vec![0; n];
    for i in 0..n {
        let mut best = f64::NEG_INFINITY;
        for (k, r) in ratios.iter().enumerate() {
            let v = priced_slot(r[i], prices[k], max_power).0;
            if v > best {
                (best, schedule[i]) = (v, k);
            }
        }
        total += best;
    }
    (total, schedule)
}

/// Minimizes the dual bound over the prices by cyclic coordinate descent (the dual is
/// convex; each coordinate's minimum is found by bisection on its one-sided derivative,
/// B − Σ of the power the device would use in the slots it wins). Any prices give a valid
/// bound, so stopping early only loosens it.
pub fn dual_bound(ratios: &[Vec<f64>], budget: f64, max_power: f64, rounds: usize) -> DualBound {
    let k = ratios.len();
    let n = ratios.first().map_or(0, Vec::len);
    let mut prices = vec![0.0; k];
    let max_ratio = ratios.iter().flatten().fold(0.0_f64, |a, &r| a.max(r));
    // At this price no device transmits: φ = 0 everywhere.
    let ceiling = std::f64::consts::LOG2_E * max_ratio;
    let mut value = dual_value(ratios, &prices, budget, max_power).0;
    for _ in 0..rounds {
        let before = value;
        for d in 0..k {
            let others: Vec<f64> = (0..n)
                .map(|i| {
                    (0..k)
                        .filter(|&o| o != d)
                        .map(|o| priced_slot(ratios[o][i], prices[o], max_power).0)
                        .fold(0.0, f64::max)
                })
                .collect();
            // The power d would use in each slot at `price`, where it strictly wins the slot.
            let (own, others) = (&ratios[d], &others);
            let won = |price: f64| {
                own.iter().zip(others).map(move |(&r, &o)| {
                    let (v, p) = priced_slot(r, price, max_power);
                    if v > o { p } else { 0.0 }
                })
            };
            // Right derivative of the dual in λ_d: B − power in the slots d strictly wins.
            let slope = |price: f64| budget - won(price).sum::<f64>();
            // slope(λ) < 0 is the power used exceeding B, and its terms are ≥ 0, so a partial
            // sum above B already settles it (adding a non-negative term never lowers a
            // floating-point sum): the same answer as the whole sum, from fewer slots, for
            // the finite ratios the schedule block checks for (a NaN term would make the
            // whole sum NaN, which never exceeds B).
            let overspends = |price: f64| {
                won(price)
                    .try_fold(0.0, |used, p| {
                        let used = used + p;
                        if used > budget { None } else { Some(used) }
                    })
                    .is_none()
            };
            let (mut lo, mut hi) = (0.0, ceiling);
            if slope(0.0) >= 0.0 {
                prices[d] = 0.0;
                continue;
            }
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if overspends(mid) {
                    lo = mid
                } else {
                    hi = mid
                }
                if hi - lo <= 1e-15 * hi {
                    break;
                }
            }
            prices[d] = hi;
        }
        value = dual_value(ratios, &prices, budget, max_power).0;
        if before - value <= 1e-13 * value.abs() {
            break;
        }
    }
    let (value, schedule) = dual_value(ratios, &prices, budget, max_power);
    DualBound {
        value,
        prices,
        schedule,
    }
}
