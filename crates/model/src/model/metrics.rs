//! Throughput, flight energy and energy efficiency of a complete design.

use serde::{Deserialize, Serialize};

use super::channel::{Gains, Links};
use super::propulsion;
use crate::scenario::Scenario;

/// A complete design: trajectory Q, schedule U, powers P and IRS phases Γ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// N+1 waypoints q[0..N].
    pub trajectory: Vec<[f64; 3]>,
    /// The device served in each of the N slots.
    pub schedule: Vec<usize>,
    /// `power_w[k][n]`: zero wherever device k is not scheduled.
    pub power_w: Vec<Vec<f64>>,
    /// `irs_phases_rad[n]`: the M phases of slot n (empty with no IRS).
    pub irs_phases_rad: Vec<Vec<f64>>,
}

/// The figures of merit of a design, always from the exact f64 model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Energy efficiency EE = `throughput_bits / energy_j`, in bit/J (the CLI prints kbit/J).
    pub energy_efficiency_bits_per_j: f64,
    /// Bits collected over the whole flight, `Σ_n Δt B log2(1 + SINR[n])`.
    pub throughput_bits: f64,
    /// Propulsion energy of the flight, `Δt Σ_n P(v[n])`, in J (communication energy is
    /// not counted).
    pub energy_j: f64,
}

/// Metrics plus the per-slot figures they come from.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// EE, throughput and energy of the design.
    pub metrics: Metrics,
    /// SINR of the device served in each of the N slots (linear, not dB).
    pub sinr: Vec<f64>,
    /// Bits collected in each of the N slots.
    pub slot_bits: Vec<f64>,
}

impl Design {
    /// This design's trajectory, schedule and powers with `irs_phases_rad` for its phases.
    /// Its own phases, most of a design at large N·M, are not copied.
    pub fn with_phases(&self, irs_phases_rad: Vec<Vec<f64>>) -> Design {
        Design {
            trajectory: self.trajectory.clone(),
            schedule: self.schedule.clone(),
            power_w: self.power_w.clone(),
            irs_phases_rad,
        }
    }

    /// The N+1 waypoints of the straight flight from start to end at constant speed (the
    /// driver's initial trajectory).
    pub fn straight_line(scenario: &Scenario) -> Vec<[f64; 3]> {
        let n = scenario.slots();
        (0..=n)
            .map(|i| {
                let t = i as f64 / n as f64;
                std::array::from_fn(|a| {
                    scenario.start[a] + t * (scenario.end[a] - scenario.start[a])
                })
            })
            .collect()
    }

    /// Flight length `Σ_n ‖q[n] − q[n−1]‖` in m (3-D distances; horizontal, since every
    /// waypoint is at the altitude).
    pub fn flight_length_m(&self) -> f64 {
        self.trajectory
            .windows(2)
            .map(|w| crate::geometry::distance(&w[0], &w[1]))
            .sum()
    }
}

/// Bits per slot for a given SINR: Δt B log2(1 + SINR).
pub fn slot_bits(scenario: &Scenario, sinr: f64) -> f64 {
    scenario.slot_s * scenario.bandwidth_hz * (1.0 + sinr).log2()
}

/// Evaluates a design from the gains of its own trajectory and phases.
pub fn evaluate(scenario: &Scenario, links: &Links, design: &Design, gains: &Gains) -> Evaluation {
    let sinr: Vec<f64> = design
        .schedule
        .iter()
        .enumerate()
        .map(|(n, &k)| gains.sinr(links, design.power_w[k][n], k, n))
        .collect();
    let slot_bits: Vec<f64> = sinr.iter().map(|&s| slot_bits(scenario, s)).collect();
    let throughput_bits: f64 = slot_bits.iter().sum();
    let energy_j =
        propulsion::flight_energy_j(&scenario.propulsion, &design.trajectory, scenario.slot_s);
    Evaluation {
        metrics: Metrics {
            energy_efficiency_bits_per_j: throughput_bits / energy_j,
            throughput_bits,
            energy_j,
        },
        sinr,
        slot_bits,
    }
}
