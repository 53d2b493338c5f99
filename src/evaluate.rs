//! Re-scoring a given design: its trajectory, schedule, powers and phases, read from a
//! `solution.json`, evaluated exactly (f64) under a scenario, the file's own or another one,
//! without optimizing anything (`irs-uav evaluate`).

use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::model::{Design, Links, exact_metrics, feasibility};
use crate::scenario::{Jammer, Scenario};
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

/// The largest `solution.json` read, in bytes: 4 GiB, room for the most phase values a
/// scenario allows written inline.
pub const MAX_DESIGN_BYTES: u64 = 1 << 32;

/// The arrays of three numbers (x, y, z in m) of a design file, by path: `[]` is every row
/// of a list.
const TRIPLES: [&[&str]; 7] = [
    &["trajectory", "[]"],
    &["scenario", "start"],
    &["scenario", "end"],
    &["scenario", "irs_position"],
    &["scenario", "jammer_position"],
    &["scenario", "device_positions", "[]"],
    &["scenario", "jammers", "[]", "position"],
];

/// The first array of [`TRIPLES`] under `value` (at `path` so far) that is not three
/// numbers, as `trajectory: row 17 has 4 numbers, expected 3 (x, y, z in m)`.
fn wrong_triple(value: &serde_json::Value, rest: &[&str], path: &str) -> Option<String> {
    use serde_json::Value;
    let Some((&head, rest)) = rest.split_first() else {
        return match value {
            Value::Array(a) if a.len() == 3 && a.iter().all(Value::is_number) => None,
            Value::Array(a) if a.iter().all(Value::is_number) => Some(format!(
                "{path} has {} numbers, expected 3 (x, y, z in m)",
                a.len()
            )),
            other => Some(format!(
                "{path} is {other}, expected 3 numbers (x, y, z in m)"
            )),
        };
    };
    match (head, value) {
        ("[]", Value::Array(rows)) => (rows.iter().enumerate())
            .find_map(|(i, row)| wrong_triple(row, rest, &format!("{path}: row {i}"))),
        ("[]", _) => None,
        (key, Value::Object(o)) => {
            let path = if path.is_empty() {
                key.to_string()
            } else {
                format!("{path}.{key}")
            };
            o.get(key)
                .filter(|v| !v.is_null())
                .and_then(|v| wrong_triple(v, rest, &path))
        }
        _ => None,
    }
}

/// Parses a design file's text: its JSON syntax, then the shape of its arrays of
/// coordinates ([`TRIPLES`]), then its scenario and the rest, each error naming the part
/// (serde alone reports a row of four numbers as "trailing characters at column …").
fn parse_design(text: &str) -> std::result::Result<SolutionFile, String> {
    let mut value: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
    if !value.is_object() {
        return Err("a JSON object".into());
    }
    if let Some(why) = TRIPLES.iter().find_map(|p| wrong_triple(&value, p, "")) {
        return Err(why);
    }
    let scenario = value["scenario"].take();
    if scenario.is_null() {
        return Err("missing field `scenario`".into());
    }
    let scenario: Scenario =
        serde_json::from_value(scenario).map_err(|e| format!("scenario: {e}"))?;
    value["scenario"] = serde_json::to_value(&scenario).map_err(|e| e.to_string())?;
    for (field, what) in [
        ("schedule", "a list of device indices, one per slot"),
        ("power_w", "a list of one row of powers in W per device"),
    ] {
        match value.get(field) {
            None => return Err(format!("missing field `{field}`")),
            Some(v) => check_field(v, field, what, field == "schedule")?,
        }
    }
    if let Some(v) = value.get("irs_phases_rad").filter(|v| !v.is_null()) {
        check_field(
            v,
            "irs_phases_rad",
            "a list of one row of phases in rad per slot",
            false,
        )?;
    }
    serde_json::from_value(value).map_err(|e| e.to_string())
}

/// Checks that `value` is a list (of indices with `flat`, else of rows of numbers), naming
/// `field`, the first row that is not, and `what` it should be.
fn check_field(
    value: &serde_json::Value,
    field: &str,
    what: &str,
    flat: bool,
) -> std::result::Result<(), String> {
    let Some(rows) = value.as_array() else {
        return Err(format!("{field}: {value} is not {what}"));
    };
    let bad = rows.iter().position(|row| match row.as_array() {
        _ if flat => row.as_u64().is_none(),
        Some(row) => !row.iter().all(serde_json::Value::is_number),
        None => true,
    });
    match bad {
        Some(i) => Err(format!("{field}: row {i} is {}, expected {what}", rows[i])),
        None => Ok(()),
    }
}

/// Reads the design and its scenario from `path` (a `solution.json`, with its phases inline
/// or in the `irs_phases.npy` it names).
pub fn read_design(path: &Path) -> Result<DesignFile> {
    let invalid = |why: String| Error::InvalidParameter {
        name: "--design".into(),
        value: path.display().to_string(),
        allowed: why,
    };
    let text = crate::atomic::read_text(path, MAX_DESIGN_BYTES)
        .map_err(|e| invalid(format!("a readable solution.json ({e})")))?;
    let file = parse_design(&text)
        .map_err(|e| invalid(format!("a solution.json written by irs-uav solve ({e})")))?;
    passive_only(&file.scenario)?;
    let irs_phases_rad = match (file.irs_phases_rad, file.irs_phases_file) {
        (Some(phases), None) => phases,
        (None, Some(name)) => {
            let plain = Path::new(&name)
                .components()
                .all(|c| matches!(c, std::path::Component::Normal(_)));
            if !plain {
                return Err(Error::invalid(
                    "irs_phases_file",
                    &name,
                    "a file name relative to the solution file, inside its directory (no \
                     absolute path, no `..`)",
                ));
            }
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

/// Refuses to write an evaluation into the directory that holds the design file itself:
/// there it would replace the design's own `solution.json` (its history and scenario) and
/// the `irs_phases.npy` that file names.
pub fn ensure_apart(design_file: &Path, out: &Path) -> Result<()> {
    let own = design_file
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let same = matches!((own.canonicalize(), out.canonicalize()), (Ok(a), Ok(b)) if a == b);
    if same {
        return Err(Error::invalid(
            "out",
            out.display(),
            format!(
                "a directory other than the design's own ({}), whose files it would replace",
                own.display()
            ),
        ));
    }
    Ok(())
}

/// Refuses an active IRS where only a passive one is scored (`evaluate`, `check`, the
/// jammer-position error): an active design's figures are in its `solution.json` (`metrics`,
/// `active`), and re-scoring one is not supported yet.
pub fn passive_only(scenario: &Scenario) -> Result<()> {
    if scenario.irs_mode.is_passive() {
        return Ok(());
    }
    Err(Error::invalid(
        "irs_mode",
        "active",
        "\"passive\" to evaluate or check a design: an active design's figures are in its \
         solution.json (`metrics`, `active`), and re-scoring one is not supported yet",
    ))
}

/// Evaluates `design` under `scenario` on the exact f64 model. The scenario is validated,
/// and the design must fit it (N, K and M) and satisfy every one of its constraints; the
/// error names the first that does not hold.
pub fn evaluate(scenario: &Scenario, design: Design, baseline: Baseline) -> Result<Solution> {
    let started = std::time::Instant::now();
    scenario.validate()?;
    passive_only(scenario)?;
    let refused = |allowed: String| Error::InvalidParameter {
        name: "--design".into(),
        value: "the given design".into(),
        allowed,
    };
    feasibility::check(scenario, &design)
        .map_err(|e| refused(format!("a design feasible for this scenario ({e})")))?;
    // The demands need the gains, so exact_metrics checks them.
    let m = exact_metrics(scenario, &Links::new(scenario), &design).map_err(|e| match e {
        Error::Infeasible { what } => refused(format!(
            "a design that meets the scenario's demands ({what})"
        )),
        e => e,
    })?;
    Ok(Solution {
        scenario: scenario.clone(),
        history: vec![IterationRecord {
            iteration: 0,
            energy_efficiency_bits_per_j: m.energy_efficiency_bits_per_j,
            throughput_bits: m.throughput_bits,
            energy_j: m.energy_j,
            trust_radius_m: 0.0,
            accepted: vec![crate::solve::Block::Evaluated],
        }],
        design,
        metrics: m,
        status: Status::Evaluated,
        backend: "cpu (f64 evaluation)".into(),
        baseline,
        wall_time_s: started.elapsed().as_secs_f64(),
        robust: None,
        active: None,
    })
}

/// The spread of a design's EE when the jammer is not where the design assumed
/// (`irs-uav evaluate --jammer-error-m`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct JammerErrorReport {
    /// The radius R of the disc the true jammer is drawn from, in m.
    pub radius_m: f64,
    /// How many positions were drawn.
    pub samples: usize,
    /// The seed of the draw.
    pub seed: u64,
    /// EE with the jammer where the design assumed it, in bit/J.
    pub nominal_bits_per_j: f64,
    /// Mean EE over the samples, in bit/J.
    pub mean_bits_per_j: f64,
    /// 5th percentile (nearest rank) of the samples' EE, in bit/J.
    pub p5_bits_per_j: f64,
    /// Smallest EE drawn, in bit/J.
    pub min_bits_per_j: f64,
    /// Largest EE drawn, in bit/J.
    pub max_bits_per_j: f64,
    /// Each sample: the position drawn for each jammer (m) and the design's EE there (bit/J).
    pub draws: Vec<(Vec<[f64; 3]>, f64)>,
    /// With `min_throughput_bits`, how many draws meet every device's demand (a draw that
    /// misses one still counts in the EE figures: the design is flown as it is); `None`
    /// without demands.
    pub demands_met: Option<usize>,
}

impl JammerErrorReport {
    /// The draws as CSV: each jammer's position (`jammer_x_m`, … for one jammer,
    /// `jammer0_x_m`, `jammer1_x_m`, … for several), then the EE.
    pub fn csv(&self) -> String {
        let jammers = self.draws.first().map_or(1, |d| d.0.len());
        let mut header = Vec::new();
        for j in 0..jammers {
            let name = if jammers == 1 {
                "jammer".to_string()
            } else {
                format!("jammer{j}")
            };
            header.extend(["x", "y", "z"].map(|axis| format!("{name}_{axis}_m")));
        }
        header.push("ee_bits_per_j".to_string());
        let mut out = crate::output::table::Table::new(header);
        for (positions, ee) in &self.draws {
            let mut row: Vec<String> = positions.iter().flatten().map(f64::to_string).collect();
            row.push(ee.to_string());
            out.row(row);
        }
        out.into_text()
    }

    /// Writes `DIR/jammer_error.csv` (one row per draw) and `DIR/jammer_error.json` (this
    /// report), each atomically; returns both paths.
    pub fn write(&self, dir: &Path) -> Result<[std::path::PathBuf; 2]> {
        let csv_path = dir.join("jammer_error.csv");
        let json_path = dir.join("jammer_error.json");
        crate::output::write_atomic(&csv_path, &self.csv())?;
        let json = serde_json::to_string_pretty(self).expect("the report serializes");
        crate::output::write_atomic(&json_path, &json)?;
        Ok([csv_path, json_path])
    }

    /// One line: R, the draws and the EE's mean, 5th percentile, minimum, maximum and
    /// nominal value, in kbit/J; with demands, how many draws meet them all.
    pub fn summary(&self) -> String {
        let kbit = |v: f64| v / 1e3;
        let demands = self.demands_met.map_or(String::new(), |met| {
            format!("; every demand met in {met} of {} draws", self.samples)
        });
        format!(
            "R = {} m, {} draws (seed {}): EE mean {:.4}, 5th percentile {:.4}, min {:.4}, \
             max {:.4} kbit/J (nominal {:.4}){demands}",
            self.radius_m,
            self.samples,
            self.seed,
            kbit(self.mean_bits_per_j),
            kbit(self.p5_bits_per_j),
            kbit(self.min_bits_per_j),
            kbit(self.max_bits_per_j),
            kbit(self.nominal_bits_per_j)
        )
    }
}

/// Most draws of a jammer-error evaluation: each is a full exact evaluation of the design.
pub const MAX_SAMPLES: usize = 1_000_000;

/// Refuses a jammer-error radius that is not a finite length ≥ 0 m, and a number of draws
/// outside 1 to [`MAX_SAMPLES`], naming the setting; [`jammer_error`] calls it first, and a
/// front end may call it before writing anything.
pub fn validate_jammer_error(radius_m: f64, samples: usize) -> Result<()> {
    if !(radius_m.is_finite() && radius_m >= 0.0) {
        return Err(Error::invalid(
            "jammer_error_m",
            radius_m,
            "a finite radius >= 0 m",
        ));
    }
    if !(1..=MAX_SAMPLES).contains(&samples) {
        return Err(Error::invalid(
            "samples",
            samples,
            format!("1 to {MAX_SAMPLES} draws"),
        ));
    }
    Ok(())
}

/// Evaluates `design` (fixed: trajectory, schedule, powers, phases) with the true jammers
/// drawn `samples` times, each jammer independently and uniformly from the horizontal disc
/// of radius `radius_m` around its assumed position (at its assumed height, z = 0 in the
/// presets), seeded by `seed`; each draw is scored exactly. A draw whose scenario is invalid (a jammer on the IRS, or at the
/// flight height) is an error that names it.
pub fn jammer_error(
    scenario: &Scenario,
    design: &Design,
    radius_m: f64,
    samples: usize,
    seed: u64,
) -> Result<JammerErrorReport> {
    use rayon::prelude::*;
    validate_jammer_error(radius_m, samples)?;
    scenario.validate()?;
    passive_only(scenario)?;
    feasibility::check(scenario, design).map_err(|e| {
        Error::invalid(
            "design",
            "the given design",
            format!("a design feasible for this scenario ({e})"),
        )
    })?;
    let nominal = exact_metrics(scenario, &Links::new(scenario), design)?;
    let assumed = scenario.jammer_list();
    let positions = crate::model::jammer_draws::draw_positions(&assumed, radius_m, samples, seed);
    // Each draw: (its jammer positions, the EE there), and whether it meets every demand.
    type Scored = ((Vec<[f64; 3]>, f64), bool);
    let draws: Vec<Scored> = positions
        .into_par_iter()
        .map(|p| {
            let jammers = assumed
                .iter()
                .zip(&p)
                .map(|(j, &position)| Jammer { position, ..*j })
                .collect();
            let moved = scenario.with_jammers(jammers);
            moved.validate().map_err(|e| Error::InvalidParameter {
                name: "--jammer-error-m".into(),
                value: format!("jammers drawn at {p:?}"),
                allowed: format!("jammer positions the scenario allows ({e})"),
            })?;
            let links = Links::new(&moved);
            let gains = crate::model::exact::channel_gains(
                &links,
                &design.trajectory[1..],
                &design.irs_phases_rad,
            );
            let eval = crate::model::metrics::evaluate(&moved, &links, design, &gains);
            feasibility::check_metrics(&eval.metrics)?;
            let meets = feasibility::check_demands(&moved, design, &eval.slot_bits).is_ok();
            Ok(((p, eval.metrics.energy_efficiency_bits_per_j), meets))
        })
        .collect::<Result<_>>()?;
    let (draws, meets): (Vec<_>, Vec<bool>) = draws.into_iter().unzip();
    let demands_met = scenario
        .min_throughput_bits
        .is_some()
        .then(|| meets.iter().filter(|&&m| m).count());
    let mut ee: Vec<f64> = draws.iter().map(|d| d.1).collect();
    ee.sort_by(f64::total_cmp);
    let rank = ((0.05 * samples as f64).ceil() as usize).clamp(1, samples) - 1;
    Ok(JammerErrorReport {
        radius_m,
        samples,
        seed,
        nominal_bits_per_j: nominal.energy_efficiency_bits_per_j,
        mean_bits_per_j: ee.iter().sum::<f64>() / samples as f64,
        p5_bits_per_j: ee[rank],
        min_bits_per_j: ee[0],
        max_bits_per_j: ee[samples - 1],
        draws,
        demands_met,
    })
}
