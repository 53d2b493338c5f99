//! `irs-uav sweep`: studies from a file, the paper's figures among them (the tool ships
//! them as study files). A study file
//! ([`file::StudyFile`]) names one base scenario or several, with overrides, a grid over
//! any scenario keys, the designs to compare and Monte Carlo drops of the devices
//! ([`drops`]); every point × design × drop is one solve. The solves run on the machinery every sweep shares ([`runner`]): in parallel,
//! cached as they finish (`--resume`), with a progress bar, and the outputs written whole
//! once every solve is done ([`output`]). `--shard i/n` runs a deterministic share of the
//! solves and `irs-uav merge` puts the shares back together ([`shard`]).

pub mod drops;
pub mod file;
mod invalid;
pub mod output;
pub mod plots;
pub mod results;
mod resume;
mod row;
pub mod runner;
pub mod shard;
mod share;
pub mod stats;

use std::path::{Path, PathBuf};

use crate::backend::Kernels;
use crate::error::Result;
use crate::model::Links;
use crate::scenario::{IrsChannel, PRESETS, Scenario};
use crate::solve::{Baseline, SolveOptions, Status, solve};
pub use drops::{Drops, Region};
use file::{DesignKind, StudyFile, flatten, invalid, override_text};
use results::grid_position;
pub use row::{Row, Unit};
pub use shard::{Merged, Shard, merge};

/// Most solves one study may ask for.
pub const MAX_UNITS: usize = 10_000_000;

/// The grid key that lists base scenarios (`[grid] scenario = ["paper-a", "paper-b"]`)
/// rather than overriding a scenario key.
pub const SCENARIO_KEY: &str = "scenario";

/// Version of what decides a study's results ([`Study::hash`]): 3 since the identity holds
/// the grid's values by key and the drops' region, count and seed (not every point and
/// drop), and each drop is drawn from its own index (older caches are not reused).
const IDENTITY_FORMAT: u32 = 3;

/// A study resolved and checked: everything a run needs, nothing left to read.
#[derive(Clone, Debug)]
pub struct Study {
    /// The label of the plots' titles.
    pub name: String,
    /// The base scenarios by name (the top-level `scenario`, or each of `[grid] scenario`'s
    /// values), each with the study's `set` overrides (each point validates its own).
    pub bases: Vec<(String, Scenario)>,
    /// The swept keys, in the order of the grid's columns.
    pub keys: Vec<String>,
    /// Each swept key's values, in the order of `keys`: the grid points are every
    /// combination, the first key varying slowest ([`Study::point`]); none are built.
    pub grid: Vec<Vec<toml::Value>>,
    /// The designs solved at every point.
    pub designs: Vec<DesignKind>,
    /// The drops (`None`: the scenario's own devices), each drawn when a solve needs it.
    pub drops: Option<Drops>,
    /// The study's seed.
    pub seed: u64,
    /// Write each solve's `solution.json` under `OUT/solutions/<key>/`.
    pub solutions: bool,
    /// Settings of every solve (their baseline set by each design).
    pub solve: SolveOptions,
    /// The out-of-sample scoring against jammer-position error, if the study asks for it.
    pub jammer_error: Option<file::JammerErrorSettings>,
    /// The identity of everything that decides the results (hex FNV-1a of its JSON): the
    /// cache and the shards of one study carry it, and merge refuses to mix two.
    pub hash: String,
}

impl results::Results {
    /// The results of `rows` (sorted into the study's order) for `study`: the whole
    /// study's drops without a shard, only those of its rows with one.
    pub fn new(study: &Study, shard: Option<Shard>, mut rows: Vec<Row>) -> results::Results {
        rows.sort_by_key(|r| r.index);
        let used: std::collections::BTreeSet<usize> = match (shard, &study.drops) {
            (_, None) => Default::default(),
            (None, Some(d)) => (0..d.count).collect(),
            (Some(_), Some(_)) => rows.iter().filter_map(|r| r.drop).collect(),
        };
        let drops = (study.drops.iter())
            .flat_map(|d| used.iter().map(|&i| results::Placement::new(i, d.get(i))))
            .collect();
        results::Results {
            format: results::FORMAT,
            study_hash: study.hash.clone(),
            name: study.name.clone(),
            keys: study.keys.clone(),
            grid: (study.grid.iter())
                .map(|column| {
                    (column.iter())
                        .map(|v| serde_json::to_value(v).expect("TOML values are JSON"))
                        .collect()
                })
                .collect(),
            designs: study.designs.clone(),
            drop_count: study.drop_count(),
            drops,
            units: study.unit_count(),
            shard,
            rows,
        }
    }
}

/// The solve settings as a study's identity holds them: the two every study has always
/// carried (`max_iterations`, `tolerance`), and any other only where it differs from its
/// default, so that the identity (and the cache) of a study that does not set it stays.
fn solve_identity(options: &SolveOptions) -> serde_json::Value {
    let given = serde_json::to_value(options).expect("the settings serialize");
    let default = serde_json::to_value(SolveOptions::default()).expect("the settings serialize");
    let mut out = serde_json::Map::new();
    for key in ["max_iterations", "tolerance"] {
        out.insert(key.to_string(), given[key].clone());
    }
    for (key, value) in given.as_object().into_iter().flatten() {
        if !out.contains_key(key) && default[key] != *value {
            out.insert(key.clone(), value.clone());
        }
    }
    serde_json::Value::Object(out)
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

/// The base scenarios: the top-level `scenario`, or each of `[grid] scenario`'s values,
/// with the `set` overrides.
fn base_scenarios(
    file: &StudyFile,
    dir: &Path,
    sets: &[String],
) -> Result<Vec<(String, Scenario)>> {
    let allowed = format!(
        "a preset ({}) or a scenario TOML file; several as a list in [grid] scenario",
        PRESETS.join(", ")
    );
    let names: Vec<String> = match (&file.scenario, file.grid.get(SCENARIO_KEY)) {
        (Some(name), None) => vec![name.clone()],
        (None, Some(toml::Value::Array(list))) if !list.is_empty() => (list.iter())
            .map(|v| {
                v.as_str()
                    .map(String::from)
                    .ok_or_else(|| invalid("grid.scenario", v, &allowed))
            })
            .collect::<Result<_>>()?,
        (None, Some(other)) => return Err(invalid("grid.scenario", other, &allowed)),
        (Some(_), Some(_)) => {
            return Err(invalid(
                "scenario",
                "given at the top level and in [grid]",
                "one of the two",
            ));
        }
        (None, None) => return Err(invalid("scenario", "missing", &allowed)),
    };
    let mut bases: Vec<(String, Scenario)> = Vec::new();
    for name in names {
        if bases.iter().any(|(n, _)| *n == name) {
            return Err(invalid("grid.scenario", name, "each scenario once"));
        }
        let base = Scenario::load(&name, dir)?
            .apply_overrides(sets)
            .map_err(|e| invalid(format!("set (on {name})"), sets.join(" "), &e.to_string()))?;
        bases.push((name, base));
    }
    Ok(bases)
}

/// The grid's keys and their value lists, each key checked against the (first) base
/// scenario; `scenario`'s values were checked by [`base_scenarios`].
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
        if key != SCENARIO_KEY {
            base.apply_overrides(&[override_text(&key, &values[0])])
                .map_err(|e| invalid(format!("grid.{key}"), &values[0], &e.to_string()))?;
        }
        keys.push(key);
        columns.push(values);
    }
    Ok((keys, columns))
}

impl Study {
    /// Reads, resolves and checks the study file at `path`; a scenario file it names is
    /// read relative to the study file.
    pub fn load(path: &Path) -> Result<Study> {
        Study::load_shard(path, None)
    }

    /// [`Study::load`] for a run of `shard` only: only the grid points it solves are
    /// checked (see [`Study::resolve_shard`]).
    pub fn load_shard(path: &Path, shard: Option<Shard>) -> Result<Study> {
        let file = file::read(path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let stem = path
            .file_stem()
            .map_or("study".into(), |s| s.to_string_lossy().into_owned());
        Study::resolve_shard(file, dir, &stem, shard)
    }

    /// Resolves `file` (scenario files relative to `dir`, `default_name` when it has none).
    pub fn resolve(file: StudyFile, dir: &Path, default_name: &str) -> Result<Study> {
        Study::resolve_shard(file, dir, default_name, None)
    }

    /// [`Study::resolve`] for a run of `shard` only: nothing of the grid's size is built,
    /// and only the grid points the shard solves are checked, so a share sets up in time
    /// and memory of its own size.
    pub fn resolve_shard(
        file: StudyFile,
        dir: &Path,
        default_name: &str,
        shard: Option<Shard>,
    ) -> Result<Study> {
        let mut sets = Vec::new();
        flatten(&file.set, "", &mut sets);
        let sets: Vec<String> = sets.iter().map(|(k, v)| override_text(k, v)).collect();
        let bases = base_scenarios(&file, dir, &sets)?;
        let (keys, columns) = grid_columns(&file, &bases[0].1)?;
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
            (None, 0) => None,
            (Some(region), n) if n > 0 => {
                region.validate()?;
                let devices = &bases[0].1.device_positions;
                if bases.iter().any(|(_, b)| b.device_positions != *devices) {
                    return Err(invalid(
                        "drops",
                        n,
                        "base scenarios with the same devices (the drops move them alike)",
                    ));
                }
                Some(Drops {
                    region: region.clone(),
                    count: n,
                    seed: file.seed,
                    base: devices.clone(),
                })
            }
            (None, n) => return Err(invalid("drops", n, "a [region] to drop the devices in")),
            (Some(_), _) => return Err(invalid("region", "given", "drops > 0 to use it")),
        };
        if !(file.solve.tolerance.is_finite() && file.solve.tolerance >= 0.0) {
            return Err(invalid("solve.tolerance", file.solve.tolerance, ">= 0"));
        }
        let mut identity = serde_json::json!({
            "format": IDENTITY_FORMAT,
            "bases": bases,
            "keys": keys,
            "grid": columns,
            "designs": file.designs,
            "drops": drops,
            "seed": file.seed,
            "solve": solve_identity(&file.solve),
        });
        // Only where it is given: the identity (and the cache) of every other study stays.
        if let Some(j) = &file.jammer_error {
            crate::evaluate::validate_jammer_error(0.0, j.samples)
                .map_err(|_| invalid("jammer_error.samples", j.samples, "1 to 1000000"))?;
            identity["jammer_error"] = serde_json::json!(j);
        }
        let study = Study {
            name: file
                .name
                .clone()
                .unwrap_or_else(|| default_name.to_string()),
            hash: fnv1a(&identity.to_string()),
            bases,
            keys,
            grid: columns,
            designs: file.designs,
            drops,
            seed: file.seed,
            solutions: file.solutions,
            solve: file.solve,
            jammer_error: file.jammer_error,
        };
        debug_assert_eq!(units, study.unit_count());
        study.check_points(shard)?;
        Ok(study)
    }

    /// Every grid point that `shard` solves (all without one) must be a valid scenario with
    /// every design (with the base devices; a drop that puts a device where the model
    /// forbids fails as its own row). Only the shard's points are checked, so that a share
    /// of a large grid sets up in time of its own size.
    fn check_points(&self, shard: Option<Shard>) -> Result<()> {
        let mut checked = std::collections::HashSet::new();
        for unit in self.shard_units(shard) {
            if !checked.insert((unit.point, unit.design)) {
                continue;
            }
            let unit = Unit { drop: None, ..unit };
            self.scenario(&unit).map_err(|e| {
                invalid(
                    format!("grid point {}", self.describe(&self.point(unit.point))),
                    unit.design.name(),
                    &e,
                )
            })?;
        }
        Ok(())
    }

    /// How many grid points (the product of the grid's value counts; 1 without a grid).
    pub fn point_count(&self) -> usize {
        self.grid.iter().map(Vec::len).product()
    }

    /// Grid point `point`'s values, one per key.
    pub fn point(&self, point: usize) -> Vec<toml::Value> {
        let lengths: Vec<usize> = self.grid.iter().map(Vec::len).collect();
        (self.grid.iter().zip(grid_position(&lengths, point)))
            .map(|(column, i)| column[i].clone())
            .collect()
    }

    /// How many drops (0: the scenario's own devices).
    pub fn drop_count(&self) -> usize {
        self.drops.as_ref().map_or(0, |d| d.count)
    }

    /// How many solves: points × designs × drops.
    pub fn unit_count(&self) -> usize {
        self.point_count() * self.designs.len() * self.drop_count().max(1)
    }

    /// The solve of index `index` (point, then design, then drop; see [`Study::units`]).
    pub fn unit(&self, index: usize) -> Unit {
        let drops = self.drop_count().max(1);
        Unit {
            index,
            point: index / drops / self.designs.len(),
            design: self.designs[(index / drops) % self.designs.len()],
            drop: self.drops.is_some().then_some(index % drops),
        }
    }

    /// The solves `shard` runs (every solve without one), in order, each made from its
    /// index: none of the others is built.
    pub fn shard_units(&self, shard: Option<Shard>) -> Vec<Unit> {
        let (first, step) = shard.map_or((0, 1), |s| (s.index - 1, s.count));
        (first..self.unit_count())
            .step_by(step)
            .map(|i| self.unit(i))
            .collect()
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
        self.shard_units(None)
    }

    /// The name of the base scenario of grid point `point` (see [`Study::bases`]).
    pub fn base_name(&self, point: usize) -> &str {
        self.value(point, SCENARIO_KEY)
            .and_then(|v| v.as_str())
            .unwrap_or(&self.bases[0].0)
    }

    /// Grid point `point`'s value of the swept key `key`, if `key` is swept.
    pub fn value(&self, point: usize, key: &str) -> Option<&toml::Value> {
        let k = self.keys.iter().position(|k| k == key)?;
        let lengths: Vec<usize> = self.grid.iter().map(Vec::len).collect();
        Some(&self.grid[k][grid_position(&lengths, point)[k]])
    }

    /// The scenario and baseline of `unit`, validated; the message says what is wrong.
    pub fn scenario(&self, unit: &Unit) -> std::result::Result<(Scenario, Baseline), String> {
        let s = self.point_scenario(unit)?;
        let (s, baseline) = unit.design.apply(&s, self.seed);
        s.validate().map_err(|e| e.to_string())?;
        if matches!(baseline, Baseline::RandomPhases { .. }) && s.elements() == 0 {
            return Err("random-phases needs an IRS (M > 0)".into());
        }
        Ok((s, baseline))
    }

    /// The scenario of `unit`'s point and drop, before its design changes it: what a
    /// [rescored](DesignKind::rescored) design is scored on. Not validated.
    pub fn point_scenario(&self, unit: &Unit) -> std::result::Result<Scenario, String> {
        let name = self.base_name(unit.point);
        let base = (self.bases.iter().find(|(n, _)| n == name))
            .ok_or_else(|| format!("no base scenario `{name}` in the study"))?;
        let sets: Vec<String> = (self.keys.iter().zip(self.point(unit.point)))
            .filter(|(k, _)| *k != SCENARIO_KEY)
            .map(|(k, v)| override_text(k, &v))
            .collect();
        let mut s = base.1.apply_overrides(&sets).map_err(|e| e.to_string())?;
        if let (Some(d), Some(drops)) = (unit.drop, &self.drops) {
            s.device_positions = drops.get(d);
        }
        Ok(s)
    }
}

fn check_designs(designs: &[DesignKind]) -> Result<()> {
    if designs.is_empty() {
        return Err(invalid(
            "designs",
            "[]",
            "at least one of irs, no-irs, straight, random-phases, irs-near-field, \
             irs-ideal-design",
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
        exact_ee_bits_per_j: None,
        trajectory: Vec::new(),
        history_ee: Vec::new(),
        jammer_error_mean_bits_per_j: None,
        jammer_error_p5_bits_per_j: None,
    };
    let solved = study.scenario(unit).and_then(|(scenario, baseline)| {
        let options = SolveOptions {
            baseline,
            ..study.solve.clone()
        };
        let sol = solve(&scenario, kernels, &options).map_err(|e| e.to_string())?;
        if unit.design.rescored() {
            return rescore(sol, &study.point_scenario(unit)?).map_err(|e| e.to_string());
        }
        Ok(sol)
    });
    let sol = match solved {
        Ok(sol) => sol,
        Err(msg) => {
            row.error = Some(msg);
            return row;
        }
    };
    row.status = sol.status.name().into();
    if let Status::Failed { source, .. } = &sol.status {
        row.error = Some(format!("solver failed: {source}"));
    }
    row.energy_efficiency_bits_per_j = Some(sol.metrics.energy_efficiency_bits_per_j);
    row.throughput_bits = Some(sol.metrics.throughput_bits);
    row.energy_j = Some(sol.metrics.energy_j);
    row.flight_length_m = Some(sol.design.flight_length_m());
    row.iterations = Some(sol.history.len() - 1);
    match exact_model_ee(&sol) {
        Ok(ee) => row.exact_ee_bits_per_j = Some(ee),
        Err(e) => row.error = Some(format!("exact-model evaluation: {e}")),
    }
    row.history_ee = (sol.history.iter())
        .map(|h| h.energy_efficiency_bits_per_j)
        .collect();
    row.trajectory = sol.design.trajectory.clone();
    if let Some(j) = &study.jammer_error
        && let Some(radius) = sol.scenario.jammer_position_error_m
    {
        match crate::evaluate::jammer_error(&sol.scenario, &sol.design, radius, j.samples, j.seed) {
            Ok(report) => {
                row.jammer_error_mean_bits_per_j = Some(report.mean_bits_per_j);
                row.jammer_error_p5_bits_per_j = Some(report.p5_bits_per_j);
            }
            Err(e) => row.error = Some(format!("jammer-error evaluation: {e}")),
        }
    }
    if study.solutions {
        let dir = out.join("solutions").join(&row.key);
        if let Err(e) = crate::output::write_solution(&dir, &sol) {
            row.error = Some(format!("writing the solution: {e}"));
        }
    }
    row
}

/// `sol` with its metrics those of its design scored exactly on `scenario` (the same
/// geometry under another reflection law), and `scenario` as its scenario.
fn rescore(mut sol: crate::Solution, scenario: &Scenario) -> Result<crate::Solution> {
    sol.metrics = crate::model::exact_metrics(scenario, &Links::new(scenario), &sol.design)?;
    sol.scenario = scenario.clone();
    Ok(sol)
}

/// EE of `sol`'s design in the exact (near-field) version of its scenario, on the f64 model:
/// an active design with its amplitudes and the elements' noise.
fn exact_model_ee(sol: &crate::Solution) -> Result<f64> {
    let exact = Scenario {
        irs_channel: IrsChannel::NearField,
        ..sol.scenario.clone()
    };
    let links = Links::new(&exact);
    let metrics = match sol.active_evaluation(&exact, &links) {
        Some(eval) => {
            crate::model::feasibility::check_metrics(&eval.metrics)?;
            eval.metrics
        }
        None => crate::model::exact_metrics(&exact, &links, &sol.design)?,
    };
    Ok(metrics.energy_efficiency_bits_per_j)
}

/// Solves `units` of `study` on the shared cached runner, as `run` describes (`run.cache`,
/// resume, progress, `stop_after`); returns their rows in `units`' order (`None` for those
/// left after `stop_after`) and whether every unit was solved. Solutions, when the study
/// asks for them, go under `out`.
pub fn solve_units(
    study: &Study,
    units: &[Unit],
    run: &runner::CacheRun,
    kernels: &dyn Kernels,
    out: &Path,
) -> Result<(Vec<Option<Row>>, bool)> {
    runner::run_cached(
        run,
        units,
        Unit::key,
        |u, row: &Row| row.unit() == *u,
        |u| solve_unit(study, u, kernels, out),
    )
}

/// Runs the study's solves (only `options.shard`'s share, when given), then writes its
/// outputs ([`output::write`]). Returns the results and whether every solve was run (false
/// after `stop_after`, and then nothing but the cache is written).
pub fn run(
    study: &Study,
    kernels: &dyn Kernels,
    options: &StudyOptions,
) -> Result<(output::Results, bool)> {
    let units = study.shard_units(options.shard);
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
    if options.resume {
        resume::ensure_same_study(
            &options.out,
            &output::Results::new(study, options.shard, Vec::new()),
        )?;
    }
    let (rows, complete) = solve_units(study, &units, &run, kernels, &options.out)?;
    let results = output::Results::new(study, options.shard, rows.into_iter().flatten().collect());
    if complete {
        output::write(&results, &options.out)?;
    }
    Ok((results, complete))
}
