//! One solve of a study (a [`Unit`]: grid point, design, drop) and what it produced (a
//! [`Row`]): what the runner caches and every output of a study is made of.

use serde::{Deserialize, Serialize};

use super::file::DesignKind;

/// One solve of a study: a grid point, a design, a drop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Unit {
    /// Position in the study's order (point, then design, then drop).
    pub index: usize,
    /// Index of the grid point.
    pub point: usize,
    /// The design.
    pub design: DesignKind,
    /// Index of the drop (`None` without drops).
    pub drop: Option<usize>,
}

impl Unit {
    /// The unit's key in the cache, the CSV and `solutions/`: `p<point>-<design>-d<drop>`.
    pub fn key(&self) -> String {
        let drop = self.drop.map_or("-".to_string(), |d| d.to_string());
        format!("p{}-{}-d{drop}", self.point, self.design.name())
    }
}

/// What one solve produced (or why it failed): one row of `sweep.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The unit's [`Unit::key`].
    pub key: String,
    /// The unit's [`Unit::index`].
    pub index: usize,
    /// Index of the grid point.
    pub point: usize,
    /// The design.
    pub design: DesignKind,
    /// Index of the drop (`None` without drops).
    pub drop: Option<usize>,
    /// How the solve ended: `converged`, `iteration-limit`, `failed` (best feasible design
    /// kept) or `error` (no design).
    pub status: String,
    /// Why the unit failed, `None` if it did not.
    pub error: Option<String>,
    /// EE of the design, bit/J.
    pub energy_efficiency_bits_per_j: Option<f64>,
    /// Throughput, bits.
    pub throughput_bits: Option<f64>,
    /// Propulsion energy, J.
    pub energy_j: Option<f64>,
    /// Length of the trajectory, m.
    pub flight_length_m: Option<f64>,
    /// Alternating iterations.
    pub iterations: Option<usize>,
    /// EE of the same design in the exact (near-field) IRS model, bit/J: what a far-field
    /// design is really worth (the EE itself for near-field designs and without an IRS).
    #[serde(default)]
    pub exact_ee_bits_per_j: Option<f64>,
    /// The N+1 waypoints of the design, m (empty without one; not in `sweep.csv`).
    #[serde(default)]
    pub trajectory: Vec<[f64; 3]>,
    /// EE after each iteration, bit/J, starting with the initial design (not in
    /// `sweep.csv`).
    #[serde(default)]
    pub history_ee: Vec<f64>,
    /// With the study's `[jammer_error]`: the design's mean EE over the draws of the jammer
    /// positions within the point's `jammer_position_error_m`, bit/J (not in `sweep.csv`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jammer_error_mean_bits_per_j: Option<f64>,
    /// The 5th percentile of the same draws, bit/J (not in `sweep.csv`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jammer_error_p5_bits_per_j: Option<f64>,
}

impl Row {
    /// The unit this row is the result of.
    pub fn unit(&self) -> Unit {
        Unit {
            index: self.index,
            point: self.point,
            design: self.design,
            drop: self.drop,
        }
    }
}

impl super::runner::Cached for Row {
    fn key(&self) -> &str {
        &self.key
    }

    fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }
}
