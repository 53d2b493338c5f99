//! A figure of `reproduce` and what its sweep produced: the figures themselves
//! ([`Figure`]), each point of one ([`PointResult`]: setup, curve, x) and the curves' names.
//! The plots and the report read these; the runner in the parent module makes them.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::scenario::{IrsChannel, RobustObjective};
use crate::study::{Row, Study};

irs_uav_model::named_enum! {
    /// The paper's figures (the convergence plot rides on the Fig. 2 solves).
    #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
    pub enum Figure as "--only" {
        /// Fig. 2: the optimized trajectories of both setups, with and without the IRS.
        Fig2 = "fig2",
        /// Fig. 3: EE against the jammer power p_j (20 to 40 dBm).
        Fig3 = "fig3",
        /// Fig. 4: EE against the number of IRS elements M (30 to 400).
        Fig4 = "fig4",
        /// Fig. 5: EE against the average device power p̄ (10 to 30 dBm).
        Fig5 = "fig5",
        /// Beyond the paper: EE against M up to 2 400 in the far-field and the exact
        /// (near-field) IRS model.
        NearField = "nearfield",
        /// Beyond the paper: EE against the phase-shifter resolution b = 1 … 8 bits, with the
        /// continuous phases (x = 0) as the reference.
        PhaseBits = "phasebits",
        /// Beyond the paper: EE against β_min of the practical phase-shift model, for phases
        /// optimized under it and for ideal-designed phases scored under it.
        Practical = "practical",
        /// Beyond the paper: the nominal, mean-robust and worst-robust designs' out-of-sample
        /// EE against the jammer-position error R.
        Robust = "robust",
    }
}

impl Figure {
    /// The figure called `name` (see [`Figure::name`]: `fig2` … `fig5`, as `--only` takes it
    /// and the cache files use it); any other name is invalid input.
    pub fn parse(name: &str) -> Result<Figure> {
        name.parse()
    }

    /// The figure's x axis, as its CSV names it: a swept scenario key, `elements` (M, 0
    /// without IRS) or `None` (Fig. 2, x = 0).
    pub fn x_key(self) -> Option<&'static str> {
        match self {
            Figure::Fig2 => None,
            Figure::Fig3 => Some("jammer_power_dbm"),
            Figure::Fig4 | Figure::NearField => Some(ELEMENTS),
            Figure::Fig5 => Some("avg_power_dbm"),
            Figure::PhaseBits => Some("irs_phase_bits"),
            Figure::Practical => Some("irs_amplitude_min"),
            Figure::Robust => Some("jammer_position_error_m"),
        }
    }

    /// The x value of `row` of `study`: the swept key's value (0 for `none`, the
    /// continuous phases), or M of the solved scenario.
    pub(super) fn x(self, study: &Study, row: &Row) -> f64 {
        match self.x_key() {
            None => 0.0,
            Some(ELEMENTS) => study
                .scenario(&row.unit())
                .map_or(f64::NAN, |(s, _)| s.elements() as f64),
            Some(key) => match study.value(row.point, key) {
                Some(toml::Value::Integer(i)) => *i as f64,
                Some(toml::Value::Float(v)) => *v,
                _ => 0.0,
            },
        }
    }
}

/// The curve's name in keys and CSV files: `irs` or `no-irs`.
pub fn curve_name(irs: bool) -> &'static str {
    if irs { "irs" } else { "no-irs" }
}

/// The curve's name with its channel model: `irs`, `no-irs` (the far-field names, as in the
/// paper's figures) or `irs-near-field`. (The ideal-designed phases of the practical figure
/// are `irs-ideal-design`: [`PointResult::curve`].)
pub fn curve_key(irs: bool, channel: IrsChannel) -> &'static str {
    match (irs, channel) {
        (true, IrsChannel::NearField) => "irs-near-field",
        (irs, _) => curve_name(irs),
    }
}

/// What one point produced (or why it failed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointResult {
    /// The point's identity, `<setup>-<curve>-<x>` (e.g. `a-irs-22.5`,
    /// `b-irs-near-field-600`).
    pub key: String,
    /// The jammer setup, `'a'` or `'b'`.
    pub setup: char,
    /// Whether the scenario had its IRS.
    pub irs: bool,
    /// The IRS channel model the point was solved in.
    pub channel: IrsChannel,
    /// The design was solved under the ideal reflection law and scored under the scenario's
    /// (the `irs-ideal-design` curve of the practical figure).
    #[serde(default)]
    pub ideal_design: bool,
    /// The x-axis value: p_j in dBm (Fig. 3), M (Fig. 4 and the near-field sweep; 0
    /// without IRS), p̄ in dBm (Fig. 5), b (the phase bits; 0 for continuous phases), β_min
    /// (the practical model), 0 for Fig. 2.
    pub x: f64,
    /// Why the point failed (scenario, solver error or a "failed" status), `None` if it did not.
    pub error: Option<String>,
    /// EE of the solution, in bit/J (NaN if the solve returned an error).
    pub energy_efficiency_bits_per_j: f64,
    /// Throughput of the solution, in bits (NaN on error).
    pub throughput_bits: f64,
    /// Propulsion energy of the solution, in J (NaN on error).
    pub energy_j: f64,
    /// EE of the same design evaluated in the exact (near-field) model, in bit/J: what a
    /// far-field design is really worth (equal to the EE for near-field points and without
    /// an IRS; NaN on error).
    pub exact_ee_bits_per_j: f64,
    /// Length of the optimized trajectory, in m (NaN on error).
    pub flight_length_m: f64,
    /// The N+1 waypoints of the solution, in m (empty on error).
    pub trajectory: Vec<[f64; 3]>,
    /// EE after each iteration, in bit/J, starting with the initial design.
    pub history_ee: Vec<f64>,
    /// What the design maximized (nominal except in the robust figure).
    #[serde(default)]
    pub objective: RobustObjective,
    /// Mean EE over the study's out-of-sample jammer draws, in bit/J (the robust figure).
    #[serde(default)]
    pub jammer_error_mean_bits_per_j: Option<f64>,
    /// 5th percentile of the same draws, in bit/J.
    #[serde(default)]
    pub jammer_error_p5_bits_per_j: Option<f64>,
}

impl PointResult {
    /// True if the point has no error.
    pub fn ok(&self) -> bool {
        self.error.is_none()
    }

    /// The curve's name with its channel model (see [`curve_key`]), or `irs-ideal-design`.
    pub fn curve(&self) -> &'static str {
        if self.ideal_design {
            return crate::study::file::DesignKind::IrsIdealDesign.name();
        }
        curve_key(self.irs, self.channel)
    }
}

/// The x column of the figures against M = M_x M_z: not a scenario key, the solved
/// scenario's element count.
pub(super) const ELEMENTS: &str = "elements";

/// Every figure's results, by figure.
pub type Results = HashMap<Figure, Vec<PointResult>>;
