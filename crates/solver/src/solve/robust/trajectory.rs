//! The trajectory block of a robust design: a pattern search over the waypoints, each move
//! scored on the exact in-sample objective with the moved slot's phases re-optimized for
//! the draws' weights (warm, from its current phases).
//!
//! Waypoint `q[n]` (0 < n < N) is where slot n's channels are evaluated, and it ends one
//! flight segment and starts the next, so a move changes one slot's rates in every draw and
//! two segments' propulsion energy: each move is scored from the per-draw throughputs in
//! O(S M) work. The nominal driver's SCA (`solve::trajectory`) bounds one rate per slot;
//! bounding S per slot would put N·S epigraph variables into every conic step, so the
//! robust block searches instead.

use rayon::prelude::*;

use super::slot::{self, PhaseSteps, SlotChannels};
use crate::model::Links;
use crate::model::metrics::{self, Design};
use crate::model::propulsion;
use crate::scenario::{RobustObjective, Scenario};

/// First step of the search, in m.
pub const INITIAL_STEP_M: f64 = 2.0;
/// The search stops once its step falls below this, in m.
pub const MIN_STEP_M: f64 = 1.0 / 16.0;
/// Sweeps over every waypoint per call of [`Search::improve`].
const SWEEPS: usize = 2;
/// A moved slot's phases, re-optimized warm: a few dozen steps follow a move of a metre.
const MOVE_STEPS: PhaseSteps = PhaseSteps {
    max_steps: 40,
    tolerance: 1e-7,
};
/// The eight directions of a move in the horizontal plane (unit length).
const DIRECTIONS: [[f64; 2]; 8] = [
    [1.0, 0.0],
    [-1.0, 0.0],
    [0.0, 1.0],
    [0.0, -1.0],
    [
        std::f64::consts::FRAC_1_SQRT_2,
        std::f64::consts::FRAC_1_SQRT_2,
    ],
    [
        std::f64::consts::FRAC_1_SQRT_2,
        -std::f64::consts::FRAC_1_SQRT_2,
    ],
    [
        -std::f64::consts::FRAC_1_SQRT_2,
        std::f64::consts::FRAC_1_SQRT_2,
    ],
    [
        -std::f64::consts::FRAC_1_SQRT_2,
        -std::f64::consts::FRAC_1_SQRT_2,
    ],
];

/// One waypoint move and what it gives.
struct Move {
    to: [f64; 3],
    phases: Vec<f64>,
    throughput: Vec<f64>,
    energy_j: f64,
    value: f64,
}

/// What the search needs besides the design.
pub struct Search<'a> {
    /// The scenario (slot length, bandwidth, propulsion, speed limit).
    pub scenario: &'a Scenario,
    /// The links of each training draw.
    pub draws: &'a [Links],
    /// Their [`slot::jammer_gram`].
    pub gram: &'a [Vec<f64>],
    /// Mean or worst.
    pub objective: RobustObjective,
    /// The draws' weights the moved slot's phases are optimized for.
    pub weights: &'a [f64],
    /// Phases that stay as they are (random-phase baseline, no IRS).
    pub phases_fixed: bool,
}

impl Search<'_> {
    fn value(&self, throughput_bits: &[f64], energy_j: f64) -> f64 {
        let total = match self.objective {
            RobustObjective::Worst => throughput_bits
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min),
            _ => throughput_bits.iter().sum::<f64>() / throughput_bits.len() as f64,
        };
        total / energy_j
    }

    fn segment_energy_j(&self, a: &[f64; 3], b: &[f64; 3]) -> f64 {
        let s = self.scenario;
        s.slot_s * propulsion::power_w(&s.propulsion, crate::geometry::distance(a, b) / s.slot_s)
    }

    /// Slot `n`'s bits in each draw with the UAV at `q`, and the phases used there: the
    /// design's own, re-optimized with `optimize`.
    fn slot_bits(
        &self,
        design: &Design,
        n: usize,
        q: &[f64; 3],
        optimize: bool,
    ) -> (Vec<f64>, Vec<f64>) {
        let ch = SlotChannels::new(self.draws, self.gram, q);
        let k = design.schedule[n];
        let p = design.power_w[k][n];
        let warm = &design.irs_phases_rad[n];
        let phases = if self.phases_fixed || !optimize {
            warm.clone()
        } else {
            slot::optimize_phases(&ch, k, p, self.weights, warm, MOVE_STEPS).0
        };
        let bits = ch
            .ratios(k, &phases)
            .iter()
            .map(|r| metrics::slot_bits(self.scenario, p * r))
            .collect();
        (bits, phases)
    }

    /// From the design's per-draw throughputs `throughput_bits` and energy `energy_j`, up
    /// to `SWEEPS` (2) sweeps of single-waypoint moves at `step_m` (first improvement
    /// kept), halving the step after a sweep that moves nothing; `None` when nothing moved
    /// or the step is below [`MIN_STEP_M`].
    pub fn improve(
        &self,
        design: &Design,
        throughput_bits: &[f64],
        energy_j: f64,
        step_m: &mut f64,
    ) -> Option<Design> {
        let limit = self.scenario.max_step_m() * (1.0 - 1e-9);
        let mut design = design.clone();
        let mut throughput = throughput_bits.to_vec();
        let mut energy_j = energy_j;
        let mut value = self.value(&throughput, energy_j);
        let mut moved_any = false;
        let last = design.trajectory.len() - 1;
        for _ in 0..SWEEPS {
            if *step_m < MIN_STEP_M {
                break;
            }
            let mut moved = false;
            for w in 1..last {
                let n = w - 1;
                let q = design.trajectory[w];
                let (before, _) = self.slot_bits(&design, n, &q, false);
                let (prev, next) = (design.trajectory[w - 1], design.trajectory[w + 1]);
                let old_energy =
                    self.segment_energy_j(&prev, &q) + self.segment_energy_j(&q, &next);
                // Every direction at once (rayon), then the first that improves, in the
                // order of DIRECTIONS: the move a serial first-improvement search keeps.
                let step = *step_m;
                let tried: Vec<Option<Move>> = DIRECTIONS
                    .par_iter()
                    .map(|dir| {
                        let c = [q[0] + step * dir[0], q[1] + step * dir[1], q[2]];
                        let d = crate::geometry::distance;
                        if d(&prev, &c) > limit || d(&c, &next) > limit {
                            return None;
                        }
                        let (bits, phases) = self.slot_bits(&design, n, &c, true);
                        let throughput: Vec<f64> = throughput
                            .iter()
                            .zip(before.iter().zip(&bits))
                            .map(|(t, (b, a))| t - b + a)
                            .collect();
                        let energy_j = energy_j - old_energy
                            + self.segment_energy_j(&prev, &c)
                            + self.segment_energy_j(&c, &next);
                        let value = self.value(&throughput, energy_j);
                        Some(Move {
                            to: c,
                            phases,
                            throughput,
                            energy_j,
                            value,
                        })
                    })
                    .collect();
                if let Some(m) = tried.into_iter().flatten().find(|m| m.value > value) {
                    design.trajectory[w] = m.to;
                    design.irs_phases_rad[n] = m.phases;
                    (throughput, energy_j, value) = (m.throughput, m.energy_j, m.value);
                    moved = true;
                }
            }
            if moved {
                moved_any = true;
            } else {
                *step_m *= 0.5;
            }
        }
        moved_any.then_some(design)
    }
}
