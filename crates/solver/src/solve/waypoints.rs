//! Waypoint pattern search: the trajectory step the SCA cannot take.
//!
//! The SCA surrogate of [`super::trajectory`] freezes the phases of every channel at the
//! expansion point, so it sees how the gains change with distance, not how the direct and
//! the reflected paths drift in and out of phase over a wavelength (0.2 m). Where the IRS
//! fights a jammer, that ripple is what the EE responds to, and the SCA's proposals fail
//! once they are accepted only on the exact EE. This block then moves single waypoints by a
//! step h along ±x and ±y, each projected back onto the speed limits of its two slots, with
//! the moved slot's phases re-optimized and its device's powers re-water-filled, and keeps
//! the best improving move of each waypoint, at most one of any two neighbours (so every
//! slot's speed involves at most one moved waypoint, and the moves stay feasible together).

use super::{phase, power, schedule};
use crate::backend::{Kernels, PhaseSettings};
use crate::error::Result;
use crate::geometry::distance;
use crate::model::{Design, Links, propulsion};
use crate::scenario::Scenario;

/// The point nearest `target` within `radius` of both `a` and `b` (horizontal discs at the
/// target's altitude), by Dykstra's alternating projections; `fallback`, a point of both
/// discs, where they do not settle on a feasible point.
pub fn project_between(
    target: [f64; 3],
    a: &[f64; 3],
    b: &[f64; 3],
    radius: f64,
    fallback: [f64; 3],
) -> [f64; 3] {
    let onto = |x: [f64; 3], c: &[f64; 3]| {
        let d = distance(&x, c);
        if d <= radius {
            x
        } else {
            let t = radius / d;
            [c[0] + t * (x[0] - c[0]), c[1] + t * (x[1] - c[1]), x[2]]
        }
    };
    let (mut x, mut p, mut q) = (target, [0.0; 3], [0.0; 3]);
    for _ in 0..500 {
        let xp = [x[0] + p[0], x[1] + p[1], x[2]];
        let y = onto(xp, a);
        p = [xp[0] - y[0], xp[1] - y[1], 0.0];
        let yq = [y[0] + q[0], y[1] + q[1], y[2]];
        x = onto(yq, b);
        q = [yq[0] - x[0], yq[1] - x[1], 0.0];
    }
    let slack = radius * (1.0 + 1e-9);
    if distance(&x, a) <= slack && distance(&x, b) <= slack {
        x
    } else {
        fallback
    }
}

/// One waypoint moved: where to, and its slot's re-optimized phases and SINR per watt.
#[derive(Clone, Debug)]
pub struct WaypointMove {
    /// Index of the moved waypoint (1..N−1).
    pub waypoint: usize,
    /// Its new position, in m.
    pub position: [f64; 3],
    /// The phases of its slot (slot `waypoint − 1`), optimized at the new position.
    pub phases: Vec<f64>,
    /// The served device's SINR per watt there.
    pub ratio: f64,
}

/// Everything a waypoint move changes is local: the design, the served devices' SINR per
/// watt in every slot and the flight energy.
pub struct Local<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// The design moves start from.
    pub design: &'a Design,
    /// SINR per watt of each slot's device, with the design's phases.
    pub served: &'a [f64],
    /// The design's flight energy, in J.
    pub energy_j: f64,
    /// The design's throughput, in bits.
    pub throughput_bits: f64,
}

impl Local<'_> {
    /// Device `device`'s water-filled bits (log2 units) at the served ratios `served`.
    fn device_bits(&self, device: usize, served: &[f64]) -> f64 {
        let slots: Vec<usize> = (0..served.len())
            .filter(|&i| self.design.schedule[i] == device)
            .collect();
        let budget = self.scenario.slots() as f64 * self.scenario.avg_power_w();
        schedule::device_value(served, &slots, budget, self.scenario.max_power_w()).0
    }

    /// Whether the move's device still meets its demand (`min_throughput_bits`) after it.
    pub fn meets_demand(&self, m: &WaypointMove) -> bool {
        let s = self.scenario;
        let device = self.design.schedule[m.waypoint - 1];
        let need = s.demands_log2()[device];
        if need <= 0.0 {
            return true;
        }
        let mut served = self.served.to_vec();
        served[m.waypoint - 1] = m.ratio;
        self.device_bits(device, &served) >= need * (1.0 - 1e-9)
    }

    /// The EE after one move alone, its device's powers re-water-filled (bit/J).
    pub fn energy_efficiency(&self, m: &WaypointMove) -> f64 {
        let s = self.scenario;
        let slot = m.waypoint - 1;
        let device = self.design.schedule[slot];
        let mut served = self.served.to_vec();
        let before = self.device_bits(device, &served);
        served[slot] = m.ratio;
        let after = self.device_bits(device, &served);
        let t = &self.design.trajectory;
        let w = m.waypoint;
        let slot_energy = |prev: &[f64; 3], mid: &[f64; 3], next: &[f64; 3]| {
            let p = |a: &[f64; 3], b: &[f64; 3]| {
                propulsion::power_w(&s.propulsion, distance(a, b) / s.slot_s)
            };
            s.slot_s * (p(prev, mid) + p(mid, next))
        };
        let energy = self.energy_j - slot_energy(&t[w - 1], &t[w], &t[w + 1])
            + slot_energy(&t[w - 1], &m.position, &t[w + 1]);
        let bits = self.throughput_bits + (after - before) * s.slot_s * s.bandwidth_hz;
        bits / energy
    }

    /// The design with `moves` applied (their waypoints at least two apart), every
    /// device's powers re-water-filled.
    pub fn apply(&self, moves: &[WaypointMove]) -> Design {
        let mut design = self.design.clone();
        let mut served = self.served.to_vec();
        for m in moves {
            design.trajectory[m.waypoint] = m.position;
            design.irs_phases_rad[m.waypoint - 1] = m.phases.clone();
            served[m.waypoint - 1] = m.ratio;
        }
        (design.power_w, _) = power::allocate(
            &design.schedule,
            &served,
            self.scenario.devices(),
            self.scenario.avg_power_w(),
            self.scenario.max_power_w(),
        );
        design
    }
}

/// Every interior waypoint moved by `step_m` in `direction` (a unit vector in the horizontal
/// plane), projected onto the speed limits; each slot's phases re-optimized at the moved
/// position (the better of a start from its phases and from co-phasing, or the design's
/// phases where they are fixed).
fn moves_along(
    kernels: &dyn Kernels,
    links: &Links,
    local: &Local,
    step_m: f64,
    direction: [f64; 2],
    phases: Option<&PhaseSettings>,
) -> Result<Vec<WaypointMove>> {
    let design = local.design;
    let n = design.schedule.len();
    let radius = local.scenario.max_step_m() * (1.0 - 1e-9);
    let mut moved: Vec<(usize, [f64; 3])> = Vec::new();
    for w in 1..n {
        let q = design.trajectory[w];
        let target = [
            q[0] + step_m * direction[0],
            q[1] + step_m * direction[1],
            q[2],
        ];
        let (prev, next) = (&design.trajectory[w - 1], &design.trajectory[w + 1]);
        let p = project_between(target, prev, next, radius, q);
        if distance(&p, &q) > 1e-9 * step_m {
            moved.push((w, p));
        }
    }
    let positions: Vec<[f64; 3]> = moved.iter().map(|m| m.1).collect();
    let devices: Vec<usize> = moved.iter().map(|m| design.schedule[m.0 - 1]).collect();
    let init: Vec<Vec<f64>> = moved
        .iter()
        .map(|m| design.irs_phases_rad[m.0 - 1].clone())
        .collect();
    let outcomes = phase::optimized_or_fixed(kernels, links, &positions, &devices, &init, phases)?;
    Ok(moved
        .into_iter()
        .zip(outcomes)
        .map(|((waypoint, position), (phases, ratio))| WaypointMove {
            waypoint,
            position,
            phases,
            ratio,
        })
        .collect())
}

/// What [`best_moves`] found: per waypoint (index = waypoint), its best move and that
/// move's EE.
pub struct BestMoves {
    /// `best[w]`: waypoint w's best move above the EE it was given, if any.
    pub best: Vec<Option<(f64, WaypointMove)>>,
    /// How many moves were tried (every projected move that went anywhere).
    pub tried: usize,
}

/// Every interior waypoint moved by `step_m` in each of `directions` (unit vectors in the
/// horizontal plane), projected onto the speed limits, each slot's phases re-optimized at
/// the moved position; kept per waypoint is the move of highest EE above
/// `ee` that still meets its device's demand (the first of equals). One direction at a
/// time, so that besides the kept moves at most N − 1 slots' phases exist at once: at large
/// N·M those phases are most of a solve's memory.
pub fn best_moves(
    kernels: &dyn Kernels,
    links: &Links,
    local: &Local,
    ee: f64,
    step_m: f64,
    directions: &[[f64; 2]],
    phases: Option<&PhaseSettings>,
) -> Result<BestMoves> {
    let n = local.design.schedule.len();
    let mut found = BestMoves {
        best: vec![None; n + 1],
        tried: 0,
    };
    for &d in directions {
        let moves = moves_along(kernels, links, local, step_m, d, phases)?;
        found.tried += moves.len();
        for m in moves.into_iter().filter(|m| local.meets_demand(m)) {
            let value = local.energy_efficiency(&m);
            let best = &mut found.best[m.waypoint];
            if value > ee && best.as_ref().is_none_or(|(b, _)| value > *b) {
                *best = Some((value, m));
            }
        }
    }
    Ok(found)
}

/// The ±x and ±y unit vectors the search moves along.
pub const AXES: [[f64; 2]; 4] = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]];

/// Of the waypoints' best moves ([`best_moves`]), greedily by EE at most one of any two
/// neighbours; empty when there are none. The first entry is the best single move.
pub fn select(best: Vec<Option<(f64, WaypointMove)>>) -> Vec<WaypointMove> {
    let n = best.len();
    let mut ranked: Vec<(f64, WaypointMove)> = best.into_iter().flatten().collect();
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut taken = vec![false; n + 1];
    let mut chosen = Vec::new();
    for (_, m) in ranked {
        let w = m.waypoint;
        if !taken[w - 1] && !taken[w + 1] {
            taken[w] = true;
            chosen.push(m);
        }
    }
    chosen
}
