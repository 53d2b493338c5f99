//! `irs-uav sweep`: studies beyond the paper's figures. A study file ([`file::StudyFile`])
//! names a base scenario with overrides, a grid over any scenario keys, the designs to
//! compare and Monte Carlo drops of the devices ([`drops`]); every point × design × drop is
//! one solve. The solves run on the machinery `reproduce` uses ([`runner`]): in parallel,
//! cached as they finish (`--resume`), with a progress bar, and the outputs written whole
//! once every solve is done ([`output`]). `--shard i/n` runs a deterministic share of the
//! solves and `irs-uav merge` puts the shares back together ([`shard`]).

pub mod drops;
pub mod file;
pub mod output;
pub mod plots;
pub mod runner;
pub mod shard;
pub mod stats;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::backend::Kernels;
use crate::error::Result;
use crate::scenario::Scenario;
use crate::solve::{Baseline, SolveOptions, Status, solve};
pub use drops::Region;
use file::{DesignKind, SolveSettings, StudyFile, flatten, invalid, override_text};
pub use shard::{Shard, merge};

/// Most solves one study may ask for.
pub const MAX_UNITS: usize = 10_000_000;

/// A study resolved and checked: everything a run needs, nothing left to read.
#[derive(Clone, Debug)]
pub struct Study {
    /// The label of the plots' titles.
    pub name: String,
    /// The base scenario with the study's `set` overrides (each point validates its own).
    pub base: Scenario,
    /// The swept keys, in the order of the grid's columns.
    pub keys: Vec<String>,
    /// Each grid point's values, one per key (one point with no values without a grid).
    pub points: Vec<Vec<toml::Value>>,
    /// The designs solved at every point.
    pub designs: Vec<DesignKind>,
    /// The device placements of the drops (empty: the scenario's own devices).
    pub drops: Vec<Vec<[f64; 3]>>,
    /// The study's seed.
    pub seed: u64,
    /// Write each solve's `solution.json` under `OUT/solutions/<key>/`.
    pub solutions: bool,
    /// Settings of every solve.
    pub solve: SolveSettings,
    /// The identity of everything that decides the results (hex FNV-1a of its JSON): the
    /// cache and the shards of one study carry it, and merge refuses to mix two.
    pub hash: String,
}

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
}

impl runner::Cached for Row {
    fn key(&self) -> &str {
        &self.key
    }

    fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }
}

/// FNV-1a, 64 bits: a hash that is the same on every machine and every Rust version.
fn fnv1a(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Every combination of the grid's values, the first key varying slowest.
fn combinations(values: &[Vec<toml::Value>]) -> Vec<Vec<toml::Value>> {
    let mut out = vec![Vec::new()];
    for column in values {
        out = out
            .into_iter()
            .flat_map(|prefix: Vec<toml::Value>| {
                column.iter().map(move |v| {
                    let mut p = prefix.clone();
                    p.push(v.clone());
                    p
                })
            })
            .collect();
    }
    out
}

/// The grid's keys and their value lists, each key checked against the base scenario.
fn grid_columns(file: &StudyFile, base: &Scenario) -> Result<(Vec<String>, Vec<Vec<toml::Value>>)> {
    let mut flat = Vec::new();
    flatten(&file.grid, "", &mut flat);
    let mut keys = Vec::new();
    let mut columns = Vec::new();
    for (key, value) in flat {
        let values = match value {
            toml::Value::Array(v) if !v.is_empty() => v,
            other => {
                return Err(invalid(
                    format!("grid.{key}"),
                    other,
                    "a non-empty list of values, e.g. [20, 25, 30]",
                ));
            }
        };
        if key == "device_positions" && file.drops > 0 {
            return Err(invalid(
                "grid.device_positions",
                "a grid over the devices",
                "no grid over device_positions with drops (the drops place the devices)",
            ));
        }
        base.apply_overrides(&[override_text(&key, &values[0])])
            .map_err(|e| invalid(format!("grid.{key}"), &values[0], &e.to_string()))?;
        keys.push(key);
        columns.push(values);
    }
    Ok((keys, columns))
}

impl Study {
    /// Reads, resolves and checks the study file at `path`; a scenario file it names is
    /// read relative to the study file.
    pub fn load(path: &Path) -> Result<Study> {
        let file = file::read(path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let stem = path
            .file_stem()
            .map_or("study".into(), |s| s.to_string_lossy().into_owned());
        Study::resolve(file, dir, &stem)
    }

    /// Resolves `file` (scenario files relative to `dir`, `default_name` when it has none).
    pub fn resolve(file: StudyFile, dir: &Path, default_name: &str) -> Result<Study> {
        let mut sets = Vec::new();
        flatten(&file.set, "", &mut sets);
        let sets: Vec<String> = sets.iter().map(|(k, v)| override_text(k, v)).collect();
        let base = file::base_scenario(&file.scenario, dir)?
            .apply_overrides(&sets)
            .map_err(|e| invalid("set", sets.join(" "), &e.to_string()))?;
        let (keys, columns) = grid_columns(&file, &base)?;
        check_designs(&file.designs)?;
        // The size first, before anything of that size is built.
        let units = (columns.iter().map(Vec::len))
            .chain([file.designs.len(), file.drops.max(1)])
            .try_fold(1usize, usize::checked_mul)
            .filter(|&u| u <= MAX_UNITS);
        let Some(units) = units else {
            return Err(invalid(
                "grid",
                "points x designs x drops",
                &format!("at most {MAX_UNITS} solves"),
            ));
        };
        let drops = match (&file.region, file.drops) {
            (None, 0) => Vec::new(),
            (Some(region), n) if n > 0 => {
                region.validate()?;
                drops::draw(region, &base.device_positions, n, file.seed)
            }
            (None, n) => return Err(invalid("drops", n, "a [region] to drop the devices in")),
            (Some(_), _) => return Err(invalid("region", "given", "drops > 0 to use it")),
        };
        if !(file.solve.tolerance.is_finite() && file.solve.tolerance >= 0.0) {
            return Err(invalid("solve.tolerance", file.solve.tolerance, ">= 0"));
        }
        let points = combinations(&columns);
        debug_assert_eq!(
            units,
            points.len() * file.designs.len() * drops.len().max(1)
        );
        let identity = serde_json::json!({
            "format": 1,
            "base": base,
            "keys": keys,
            "points": points,
            "designs": file.designs,
            "drops": drops,
            "seed": file.seed,
            "solve": file.solve,
        });
        let study = Study {
            name: file
                .name
                .clone()
                .unwrap_or_else(|| default_name.to_string()),
            hash: fnv1a(&identity.to_string()),
            base,
            keys,
            points,
            designs: file.designs,
            drops,
            seed: file.seed,
            solutions: file.solutions,
            solve: file.solve,
        };
        study.check_points()?;
        Ok(study)
    }

    /// Every grid point with every design must be a valid scenario (with the base
    /// devices; a drop that puts a device where the model forbids fails as its own row).
    fn check_points(&self) -> Result<()> {
        for (p, values) in self.points.iter().enumerate() {
            for &design in &self.designs {
                let unit = Unit {
                    index: 0,
                    point: p,
                    design,
                    drop: None,
                };
                self.scenario(&unit).map_err(|e| {
                    invalid(
                        format!("grid point {}", self.describe(values)),
                        design.name(),
                        &e,
                    )
                })?;
            }
        }
        Ok(())
    }

    /// `key=value` for each swept key of a point.
    pub fn describe(&self, values: &[toml::Value]) -> String {
        let parts: Vec<String> = (self.keys.iter().zip(values))
            .map(|(k, v)| override_text(k, v))
            .collect();
        if parts.is_empty() {
            "(base)".into()
        } else {
            parts.join(" ")
        }
    }

    /// Every solve of the study, in order: point, then design, then drop.
    pub fn units(&self) -> Vec<Unit> {
        let drops: Vec<Option<usize>> = if self.drops.is_empty() {
            vec![None]
        } else {
            (0..self.drops.len()).map(Some).collect()
        };
        let mut out = Vec::new();
        for point in 0..self.points.len() {
            for &design in &self.designs {
                for &drop in &drops {
                    out.push(Unit {
                        index: out.len(),
                        point,
                        design,
                        drop,
                    });
                }
            }
        }
        out
    }

    /// The scenario and baseline of `unit`, validated; the message says what is wrong.
    pub fn scenario(&self, unit: &Unit) -> std::result::Result<(Scenario, Baseline), String> {
        let sets: Vec<String> = (self.keys.iter().zip(&self.points[unit.point]))
            .map(|(k, v)| override_text(k, v))
            .collect();
        let mut s = self
            .base
            .apply_overrides(&sets)
            .map_err(|e| e.to_string())?;
        if let Some(d) = unit.drop {
            s.device_positions = self.drops[d].clone();
        }
        let (s, baseline) = unit.design.apply(&s, self.seed);
        s.validate().map_err(|e| e.to_string())?;
        if matches!(baseline, Baseline::RandomPhases { .. }) && s.elements() == 0 {
            return Err("random-phases needs an IRS (M > 0)".into());
        }
        Ok((s, baseline))
    }
}

fn check_designs(designs: &[DesignKind]) -> Result<()> {
    if designs.is_empty() {
        return Err(invalid(
            "designs",
            "[]",
            "at least one of irs, no-irs, straight, random-phases",
        ));
    }
    for (i, d) in designs.iter().enumerate() {
        if designs[..i].contains(d) {
            return Err(invalid("designs", d.name(), "each design once"));
        }
    }
    Ok(())
}

/// How a study runs.
#[derive(Clone, Debug)]
pub struct StudyOptions {
    /// Output directory: `sweep.csv`, `summary.csv`, `drops.csv`, `results.json`, the plots,
    /// `solutions/` and `.cache/`.
    pub out: PathBuf,
    /// Reuse the successful solves already in `OUT/.cache/` instead of solving them again.
    pub resume: bool,
    /// Show a progress bar on the terminal.
    pub progress: bool,
    /// Without the bar, print a progress line at every tenth of the solves (batch logs).
    pub log_lines: bool,
    /// Stop after this many new solves (a stand-in for an interruption, for tests).
    pub stop_after: Option<usize>,
    /// Run only this share of the solves.
    pub shard: Option<Shard>,
}

/// Solves one unit (and writes its solution when the study asks for it).
fn solve_unit(study: &Study, unit: &Unit, kernels: &dyn Kernels, out: &Path) -> Row {
    let mut row = Row {
        key: unit.key(),
        index: unit.index,
        point: unit.point,
        design: unit.design,
        drop: unit.drop,
        status: "error".into(),
        error: None,
        energy_efficiency_bits_per_j: None,
        throughput_bits: None,
        energy_j: None,
        flight_length_m: None,
        iterations: None,
    };
    let solved = study.scenario(unit).and_then(|(scenario, baseline)| {
        let options = SolveOptions {
            max_iterations: study.solve.max_iterations,
            tolerance: study.solve.tolerance,
            baseline,
            ..SolveOptions::default()
        };
        solve(&scenario, kernels, &options).map_err(|e| e.to_string())
    });
    let sol = match solved {
        Ok(sol) => sol,
        Err(msg) => {
            row.error = Some(msg);
            return row;
        }
    };
    row.status = match &sol.status {
        Status::Converged => "converged",
        Status::IterationLimit => "iteration-limit",
        Status::Failed(_) => "failed",
        Status::Evaluated => "evaluated",
    }
    .into();
    if let Status::Failed(msg) = &sol.status {
        row.error = Some(format!("solver failed: {msg}"));
    }
    row.energy_efficiency_bits_per_j = Some(sol.metrics.energy_efficiency_bits_per_j);
    row.throughput_bits = Some(sol.metrics.throughput_bits);
    row.energy_j = Some(sol.metrics.energy_j);
    row.flight_length_m = Some(sol.design.flight_length_m());
    row.iterations = Some(sol.history.len() - 1);
    if study.solutions {
        let dir = out.join("solutions").join(&row.key);
        if let Err(e) = crate::output::write_solution(&dir, &sol) {
            row.error = Some(format!("writing the solution: {e}"));
        }
    }
    row
}

/// Runs the study's solves (only `options.shard`'s share, when given), then writes its
/// outputs ([`output::write`]). Returns the results and whether every solve was run (false
/// after `stop_after`, and then nothing but the cache is written).
pub fn run(
    study: &Study,
    kernels: &dyn Kernels,
    options: &StudyOptions,
) -> Result<(output::Results, bool)> {
    let units: Vec<Unit> = study
        .units()
        .into_iter()
        .filter(|u| options.shard.is_none_or(|s| s.owns(u.index)))
        .collect();
    let run = runner::CacheRun {
        label: "sweep".into(),
        cache: options.out.join(".cache").join(match options.shard {
            Some(s) => format!("study-{}-{}.jsonl", study.hash, s.suffix()),
            None => format!("study-{}.jsonl", study.hash),
        }),
        resume: options.resume,
        progress: options.progress,
        log_lines: options.log_lines,
        stop_after: options.stop_after,
    };
    let (rows, complete) = runner::run_cached(&run, &units, Unit::key, |u| {
        solve_unit(study, u, kernels, &options.out)
    })?;
    let results = output::Results::new(study, options.shard, rows.into_iter().flatten().collect());
    if complete {
        output::write(&results, &options.out)?;
    }
    Ok((results, complete))
}
