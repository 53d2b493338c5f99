//! `irs_uav._native`: the Rust side of the Python package. Scenarios, designs and studies
//! cross the boundary as JSON text (the solver's own serde types); the arrays of a solution
//! come back as NumPy arrays. Every solve runs with the GIL released. The Python wrapper
//! (`irs_uav/__init__.py`) gives the friendly signatures.

use std::path::Path;

use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyMemoryError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::Deserialize;

use irs_uav::{BackendKind, Baseline, Design, Error, Scenario, Solution, SolveOptions};

/// An irs-uav error as a Python exception: ValueError for invalid input, MemoryError for a
/// solve larger than the memory available, RuntimeError otherwise.
fn py_err(e: Error) -> PyErr {
    if matches!(e, Error::OutOfMemory { .. }) {
        PyMemoryError::new_err(e.to_string())
    } else if e.is_invalid_input() {
        PyValueError::new_err(e.to_string())
    } else {
        PyRuntimeError::new_err(e.to_string())
    }
}

fn value_err(message: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(message.to_string())
}

/// `{"key": value, ...}` (JSON) as `key=value` overrides (TOML values).
fn overrides(json: &str) -> PyResult<Vec<String>> {
    let map: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(json).map_err(value_err)?;
    map.into_iter()
        .map(|(k, v)| {
            let v =
                toml::Value::try_from(v).map_err(|e| value_err(format!("override `{k}`: {e}")))?;
            Ok(format!("{k}={v}"))
        })
        .collect()
}

/// The base scenario `spec` names: `kind` is "spec" (a preset name or a TOML path, resolved
/// by [`Scenario::load`] as the CLI resolves `--scenario`) or "json" (a scenario as JSON text).
fn base(kind: &str, spec: &str) -> PyResult<Scenario> {
    match kind {
        "spec" => Scenario::load(spec, Path::new("")).map_err(py_err),
        "json" => serde_json::from_str(spec).map_err(|e| value_err(format!("scenario: {e}"))),
        other => Err(value_err(format!("unknown scenario kind `{other}`"))),
    }
}

/// The scenario (`kind`, `spec`, see [`base`]) with the overrides applied, validated, as
/// JSON text.
#[pyfunction]
fn resolve_scenario(kind: &str, spec: &str, overrides_json: &str) -> PyResult<String> {
    let s = base(kind, spec)?
        .with_overrides(&overrides(overrides_json)?)
        .map_err(py_err)?;
    Ok(serde_json::to_string(&s).expect("a scenario serializes"))
}

/// A preset scenario as JSON text.
#[pyfunction]
fn preset(name: &str) -> PyResult<String> {
    let s = Scenario::preset(name).map_err(py_err)?;
    Ok(serde_json::to_string(&s).expect("a scenario serializes"))
}

fn rows(v: &[Vec<f64>]) -> Vec<Vec<f64>> {
    v.to_vec()
}

/// A solution as a dict: the design's arrays as NumPy arrays, the rest as JSON text under
/// `"meta"`.
fn solution_dict<'py>(py: Python<'py>, sol: &Solution) -> PyResult<Bound<'py, PyDict>> {
    let d = &sol.design;
    let out = PyDict::new(py);
    let trajectory: Vec<Vec<f64>> = d.trajectory.iter().map(|q| q.to_vec()).collect();
    out.set_item("trajectory", PyArray2::from_vec2(py, &trajectory)?)?;
    let schedule: Vec<i64> = d.schedule.iter().map(|&k| k as i64).collect();
    out.set_item("schedule", PyArray1::from_vec(py, schedule))?;
    out.set_item("power_w", PyArray2::from_vec2(py, &rows(&d.power_w))?)?;
    out.set_item(
        "irs_phases_rad",
        PyArray2::from_vec2(py, &rows(&d.irs_phases_rad))?,
    )?;
    let history: Vec<f64> = sol
        .history
        .iter()
        .map(|h| h.energy_efficiency_bits_per_j)
        .collect();
    out.set_item("history_ee", PyArray1::from_vec(py, history))?;
    let mut meta = serde_json::json!({
        "scenario": sol.scenario,
        "metrics": sol.metrics,
        "backend": sol.backend,
        "baseline": sol.baseline,
        "status": sol.status.to_string(),
        "flight_length_m": d.flight_length_m(),
        "iterations": sol.history.len() - 1,
        "wall_time_s": sol.wall_time_s,
    });
    // A robust objective's record (docs/robust.md), as in solution.json.
    if let Some(robust) = &sol.robust {
        meta["robust"] = serde_json::json!(robust);
    }
    // An active IRS's record, as in solution.json.
    if let Some(active) = &sol.active {
        meta["active"] = serde_json::json!(active);
    }
    out.set_item("meta", meta.to_string())?;
    Ok(out)
}

/// The backend Python names, or the library's default where it names none.
fn backend_kind(name: Option<&str>) -> PyResult<BackendKind> {
    name.map_or(Ok(BackendKind::default()), parse)
}

/// One of the library's enums from its name, as the CLI parses it.
fn parse<T: std::str::FromStr<Err = Error>>(name: &str) -> PyResult<T> {
    name.parse().map_err(py_err)
}

/// Solves the scenario (JSON text), with the GIL released during the solve.
#[pyfunction]
/// The solve settings (a JSON object of the keys given) deserialize into `SolveOptions`, whose
/// defaults fill the rest; the seed, when given, seeds the random-phases baseline.
#[pyo3(signature = (scenario_json, backend, baseline_name, seed, settings_json))]
fn solve<'py>(
    py: Python<'py>,
    scenario_json: &str,
    backend: Option<&str>,
    baseline_name: &str,
    seed: Option<u64>,
    settings_json: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let scenario: Scenario = serde_json::from_str(scenario_json).map_err(value_err)?;
    let kind = backend_kind(backend)?;
    let baseline = parse::<Baseline>(baseline_name)?;
    let options = SolveOptions {
        baseline: seed.map_or(baseline, |seed| baseline.with_seed(seed)),
        ..serde_json::from_str(settings_json)
            .map_err(|e| value_err(format!("solve settings: {e}")))?
    };
    scenario.validate().map_err(py_err)?;
    options.validate(&scenario).map_err(py_err)?;
    let solution = py
        .allow_threads(|| {
            let kernels = irs_uav::backend::create(kind)?;
            irs_uav::solve(&scenario, kernels.as_ref(), &options)
        })
        .map_err(py_err)?;
    solution_dict(py, &solution)
}

/// A design as the Python side hands it over (a solve's result, arrays as lists).
#[derive(Deserialize)]
struct DesignJson {
    scenario: Scenario,
    trajectory: Vec<[f64; 3]>,
    schedule: Vec<usize>,
    power_w: Vec<Vec<f64>>,
    irs_phases_rad: Vec<Vec<f64>>,
    #[serde(default)]
    baseline: Option<Baseline>,
}

/// Evaluates a design (a solution.json path, or JSON text) exactly under a scenario (JSON
/// text; `None`: the design's own) with overrides, without optimizing.
#[pyfunction]
#[pyo3(signature = (design, is_path, scenario_json, overrides_json))]
fn evaluate<'py>(
    py: Python<'py>,
    design: &str,
    is_path: bool,
    scenario_json: Option<&str>,
    overrides_json: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let (own, design, baseline) = if is_path {
        let f = irs_uav::evaluate::read_design(Path::new(design)).map_err(py_err)?;
        (f.scenario, f.design, f.baseline)
    } else {
        let d: DesignJson = serde_json::from_str(design).map_err(value_err)?;
        let design = Design {
            trajectory: d.trajectory,
            schedule: d.schedule,
            power_w: d.power_w,
            irs_phases_rad: d.irs_phases_rad,
        };
        (d.scenario, design, d.baseline.unwrap_or(Baseline::None))
    };
    let scenario = match scenario_json {
        Some(text) => serde_json::from_str(text).map_err(value_err)?,
        None => own,
    };
    let scenario = scenario
        .apply_overrides(&overrides(overrides_json)?)
        .map_err(py_err)?;
    let solution = py
        .allow_threads(|| irs_uav::evaluate::evaluate(&scenario, design, baseline))
        .map_err(py_err)?;
    solution_dict(py, &solution)
}

/// Runs a study (a study TOML path, or the study as JSON text) into `out`, with the GIL
/// released; returns its results.json text.
#[pyfunction]
#[pyo3(signature = (study, is_path, out, shard, resume, backend))]
fn sweep(
    py: Python<'_>,
    study: &str,
    is_path: bool,
    out: &str,
    shard: Option<&str>,
    resume: bool,
    backend: Option<&str>,
) -> PyResult<String> {
    use irs_uav::study::{self, Study, StudyOptions};
    let shard = shard
        .map(str::parse::<study::Shard>)
        .transpose()
        .map_err(py_err)?;
    let study = if is_path {
        Study::load_shard(Path::new(study), shard).map_err(py_err)?
    } else {
        let file: study::file::StudyFile =
            serde_json::from_str(study).map_err(|e| value_err(format!("study: {e}")))?;
        Study::resolve_shard(file, Path::new("."), "study", shard).map_err(py_err)?
    };
    let kind = backend_kind(backend)?;
    let options = StudyOptions {
        out: out.into(),
        resume,
        progress: false,
        log_lines: false,
        stop_after: None,
        shard,
    };
    let results = py
        .allow_threads(|| {
            let kernels = irs_uav::backend::create(kind)?;
            study::run(&study, kernels.as_ref(), &options)
        })
        .map_err(py_err)?
        .0;
    Ok(serde_json::to_string(&results).expect("results serialize"))
}

/// Merges the shards in the sweep output directories `dirs` into `out`, as `irs-uav merge`
/// does; returns the merged results.json text.
#[pyfunction]
fn merge(dirs: Vec<String>, out: &str) -> PyResult<String> {
    let dirs: Vec<std::path::PathBuf> = dirs.into_iter().map(Into::into).collect();
    let merged = irs_uav::study::merge(&dirs, Path::new(out)).map_err(py_err)?;
    Ok(serde_json::to_string(&merged.results).expect("results serialize"))
}

/// The Rust side of `irs_uav`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(preset, m)?)?;
    m.add_function(wrap_pyfunction!(resolve_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
