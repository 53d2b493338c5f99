//! What a solve writes: `solution.json` (the interface other tools read) and
//! `trajectory.csv`.

pub mod plots;

use std::path::Path;

use serde_json::json;

use crate::error::{Error, Result};
use crate::solve::Solution;

/// The solution file's JSON value.
pub fn solution_json(solution: &Solution) -> serde_json::Value {
    let d = &solution.design;
    json!({
        "scenario": solution.scenario,
        "backend": solution.backend,
        "baseline": solution.baseline,
        "status": solution.status,
        "trajectory": d.trajectory,
        "schedule": d.schedule,
        "power_w": d.power_w,
        "irs_phases_rad": d.irs_phases_rad,
        "metrics": solution.metrics,
        "flight_length_m": d.flight_length_m(),
        "iterations": solution.history.len() - 1,
        "wall_time_s": solution.wall_time_s,
        "history": solution.history,
    })
}

/// trajectory.csv: one row per waypoint; slot columns describe the slot that ends there.
pub fn trajectory_csv(solution: &Solution) -> String {
    let d = &solution.design;
    let mut out = String::from("n,x_m,y_m,z_m,speed_mps,device,power_w\n");
    for (n, q) in d.trajectory.iter().enumerate() {
        let (speed, device, power) = if n == 0 {
            (String::new(), String::new(), String::new())
        } else {
            let slot = n - 1;
            let k = d.schedule[slot];
            let v = crate::scenario::distance(&d.trajectory[n - 1], q) / solution.scenario.slot_s;
            (
                format!("{v:.6}"),
                k.to_string(),
                format!("{:.6e}", d.power_w[k][slot]),
            )
        };
        out.push_str(&format!(
            "{n},{:.6},{:.6},{:.6},{speed},{device},{power}\n",
            q[0], q[1], q[2]
        ));
    }
    out
}

/// Writes a file whole: first to a temporary name beside it, then renamed, so a failure never
/// leaves a truncated file where a good one was.
pub fn write_atomic(path: &Path, contents: &str) -> Result<()> {
    let io = |source| Error::Io {
        path: path.display().to_string(),
        source,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, contents).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// The path of the first `null` in `value` (serde_json writes NaN and inf as null; a
/// solution file never holds one).
pub fn first_null(value: &serde_json::Value) -> Option<String> {
    use serde_json::Value;
    match value {
        Value::Null => Some(String::new()),
        Value::Array(items) => items
            .iter()
            .enumerate()
            .find_map(|(i, v)| first_null(v).map(|p| format!("[{i}]{p}"))),
        Value::Object(map) => map
            .iter()
            .find_map(|(k, v)| first_null(v).map(|p| format!(".{k}{p}"))),
        _ => None,
    }
}

/// Writes `solution.json` and `trajectory.csv` into `dir`; returns their paths.
pub fn write_solution(dir: &Path, solution: &Solution) -> Result<Vec<std::path::PathBuf>> {
    let value = solution_json(solution);
    if let Some(path) = first_null(&value) {
        return Err(Error::NotFinite {
            stage: "solution.json",
            what: format!("`{path}` is not a finite number"),
        });
    }
    let text = serde_json::to_string_pretty(&value).expect("a solution always serializes");
    let json = dir.join("solution.json");
    let csv = dir.join("trajectory.csv");
    write_atomic(&json, &text)?;
    write_atomic(&csv, &trajectory_csv(solution))?;
    Ok(vec![json, csv])
}
