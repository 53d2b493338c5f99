//! Re-scoring a given design: its trajectory, schedule, powers and phases, read from a
//! `solution.json`, evaluated exactly (f64) under a scenario, the file's own or another one,
//! without optimizing anything (`irs-uav evaluate`).

use std::path::Path;

use serde::Deserialize;

use crate::backend::cpu::channel_gain;
use crate::error::{Error, Result};
use crate::model::{Design, Links, Metrics, feasibility, metrics};
use crate::scenario::Scenario;
use crate::solve::{Baseline, IterationRecord, Solution, Status};

/// The parts of a `solution.json` that a re-evaluation reads.
#[derive(Deserialize)]
struct SolutionFile {
    scenario: Scenario,
    trajectory: Vec<[f64; 3]>,
    schedule: Vec<usize>,
    power_w: Vec<Vec<f64>>,
    /// Inline phases, or
    #[serde(default)]
    irs_phases_rad: Option<Vec<Vec<f64>>>,
    /// the NPY file holding them, relative to the solution file.
    #[serde(default)]
    irs_phases_file: Option<String>,
    #[serde(default = "no_baseline")]
    baseline: Baseline,
}

fn no_baseline() -> Baseline {
    Baseline::None
}

/// A design read from a solution file, with the scenario it was solved for.
#[derive(Clone, Debug)]
pub struct DesignFile {
    /// The scenario stored in the file (not validated: the caller may change it first).
    pub scenario: Scenario,
    /// The trajectory, schedule, powers and phases.
    pub design: Design,
    /// The baseline the design was solved as.
    pub baseline: Baseline,
}

/// Reads the design and its scenario from `path` (a `solution.json`, with its phases inline
/// or in the `irs_phases.npy` it names).
pub fn read_design(path: &Path) -> Result<DesignFile> {
    let invalid = |why: String| Error::InvalidParameter {
        name: "--design".into(),
        value: path.display().to_string(),
        allowed: why,
    };
    let text = std::fs::read_to_string(path)
        .map_err(|e| invalid(format!("a readable solution.json ({e})")))?;
    let file: SolutionFile = serde_json::from_str(&text)
        .map_err(|e| invalid(format!("a solution.json written by irs-uav solve ({e})")))?;
    let irs_phases_rad = match (file.irs_phases_rad, file.irs_phases_file) {
        (Some(phases), None) => phases,
        (None, Some(name)) => {
            let dir = path.parent().unwrap_or(Path::new("."));
            crate::output::read_phases_npy(&dir.join(name))?
        }
        _ => {
            return Err(invalid(
                "a solution.json with exactly one of irs_phases_rad and irs_phases_file".into(),
            ));
        }
    };
    Ok(DesignFile {
        scenario: file.scenario,
        design: Design {
            trajectory: file.trajectory,
            schedule: file.schedule,
            power_w: file.power_w,
            irs_phases_rad,
        },
        baseline: file.baseline,
    })
}

/// EE, throughput and energy of `design` on the exact f64 model (the CPU channel-gain
/// kernel), checked finite: what every reported figure comes from, whatever backend
/// produced the design.
pub fn exact_metrics(scenario: &Scenario, links: &Links, design: &Design) -> Result<Metrics> {
    let gains = channel_gain::channel_gains(links, &design.trajectory[1..], &design.irs_phases_rad);
    let eval = metrics::evaluate(scenario, links, design, &gains);
    feasibility::check_metrics(&eval.metrics)?;
    Ok(eval.metrics)
}

/// Evaluates `design` under `scenario` on the exact f64 model. The scenario is validated,
/// and the design must fit it (N, K and M) and satisfy every one of its constraints; the
/// error names the first that does not hold.
pub fn evaluate(scenario: &Scenario, design: Design, baseline: Baseline) -> Result<Solution> {
    let started = std::time::Instant::now();
    scenario.validate()?;
    feasibility::check(scenario, &design).map_err(|e| Error::InvalidParameter {
        name: "--design".into(),
        value: "the given design".into(),
        allowed: format!("a design feasible for this scenario ({e})"),
    })?;
    let m = exact_metrics(scenario, &Links::new(scenario), &design)?;
    Ok(Solution {
        scenario: scenario.clone(),
        history: vec![IterationRecord {
            iteration: 0,
            energy_efficiency_bits_per_j: m.energy_efficiency_bits_per_j,
            throughput_bits: m.throughput_bits,
            energy_j: m.energy_j,
            trust_radius_m: 0.0,
            accepted: vec!["evaluated"],
        }],
        design,
        metrics: m,
        status: Status::Evaluated,
        backend: "cpu (f64 evaluation)".into(),
        baseline,
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}
