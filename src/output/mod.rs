//! What a solve writes: `solution.json` (the interface other tools read), `irs_phases.npy`
//! when the phases are too many for JSON, `trajectory.csv` and the pictures ([`plots`]).

pub mod files;
pub mod plots;
pub mod summary;
pub mod table;

use std::path::Path;

use serde_json::json;

use crate::error::{Error, Result};
use crate::scenario;
use crate::solve::Solution;

/// Above this many phase values (N·M), `solution.json` names [`PHASES_NPY`] in
/// `irs_phases_file` instead of holding `irs_phases_rad` (a 10^6-value JSON array is about
/// 20 MB of text; N = 1 000 slots of M = 40 000 phases would be 1 GB).
pub const INLINE_PHASE_VALUES: usize = 1_000_000;

/// The phases file written beside `solution.json` above [`INLINE_PHASE_VALUES`]: float64,
/// N × M, row-major, as `numpy.load` reads it.
pub const PHASES_NPY: &str = "irs_phases.npy";

/// An active solve's amplitudes beside [`PHASES_NPY`] when the phases go there: float64,
/// N × M, named by `active.irs_amplitudes_file` in place of `active.irs_amplitudes`.
pub const AMPLITUDES_NPY: &str = "irs_amplitudes.npy";

/// The solution file's JSON value, with the phases inline (`irs_phases_rad`).
pub fn solution_json(solution: &Solution) -> serde_json::Value {
    let mut value = solution_json_without_phases(solution);
    value["irs_phases_rad"] = json!(solution.design.irs_phases_rad);
    value
}

/// Everything of the solution file but the phases.
fn solution_json_without_phases(solution: &Solution) -> serde_json::Value {
    let d = &solution.design;
    let mut value = json!({
        "scenario": solution.scenario,
        "backend": solution.backend,
        "baseline": solution.baseline,
        "status": solution.status,
        "trajectory": d.trajectory,
        "schedule": d.schedule,
        "power_w": d.power_w,
        "metrics": solution.metrics,
        "flight_length_m": d.flight_length_m(),
        "iterations": solution.history.len().saturating_sub(1),
        "wall_time_s": solution.wall_time_s,
        "history": solution.history,
    });
    if let Some(robust) = &solution.robust {
        value["robust"] = json!(robust);
    }
    if let Some(active) = &solution.active {
        value["active"] = json!(active);
    }
    value
}

/// Writes the phases (N rows of M) as a float64 NPY file, whole (a [`Pending`](crate::atomic::Pending) file).
pub fn write_phases_npy(path: &Path, phases: &[Vec<f64>]) -> Result<()> {
    use npyz::WriterBuilder;
    let io = |source| Error::Io {
        path: path.display().to_string(),
        source,
    };
    let m = phases.first().map_or(0, Vec::len);
    let mut pending = crate::atomic::Pending::new(path)?;
    {
        let mut out = std::io::BufWriter::new(pending.file());
        let mut writer = npyz::WriteOptions::new()
            .default_dtype()
            .shape(&[phases.len() as u64, m as u64])
            .writer(&mut out)
            .begin_nd()
            .map_err(io)?;
        for row in phases {
            writer.extend(row.iter().copied()).map_err(io)?;
        }
        writer.finish().map_err(io)?;
        std::io::Write::flush(&mut out).map_err(io)?;
    }
    pending.commit()
}

/// Reads an N × M float64 NPY file of phases, as [`write_phases_npy`] writes it (or numpy's
/// `np.save`, in C or Fortran order). Only a regular file is read, and its header is checked
/// before any data: the dtype, a shape within the scenario's limits (N slots, M elements,
/// N·M phase values) whose bytes the file actually holds.
pub fn read_phases_npy(path: &Path) -> Result<Vec<Vec<f64>>> {
    use std::io::{Read, Seek};
    let invalid = |why: String| Error::InvalidParameter {
        name: "irs_phases_file".into(),
        value: path.display().to_string(),
        allowed: why,
    };
    let meta =
        std::fs::metadata(path).map_err(|e| invalid(format!("a readable NPY file ({e})")))?;
    if !meta.is_file() {
        return Err(invalid(
            "a regular NPY file (not a directory, device or pipe)".into(),
        ));
    }
    let mut file =
        std::fs::File::open(path).map_err(|e| invalid(format!("a readable NPY file ({e})")))?;
    let header = npyz::NpyHeader::from_reader((&mut file).take(1 << 20))
        .map_err(|e| invalid(format!("an NPY file with a valid header ({e})")))?;
    let data_bytes = file
        .stream_position()
        .map(|at| meta.len().saturating_sub(at))
        .map_err(|e| invalid(format!("a readable NPY file ({e})")))?;
    let npy = npyz::NpyFile::with_header(header, std::io::BufReader::new(file));
    let shape = npy.shape().to_vec();
    let [n, m] = shape[..] else {
        return Err(invalid(format!("an N × M array, not shape {shape:?}")));
    };
    let (most_n, most_m) = (scenario::MAX_SLOTS as u64, scenario::MAX_ELEMENTS as u64);
    let values = n
        .checked_mul(m)
        .filter(|&v| n <= most_n && m <= most_m && v <= scenario::MAX_PHASE_VALUES as u64);
    let Some(values) = values else {
        return Err(invalid(format!(
            "at most {most_n} slots × {most_m} elements and {} phase values, not {n} × {m}",
            scenario::MAX_PHASE_VALUES
        )));
    };
    let dtype = npy.dtype().descr();
    let fortran = npy.order() == npyz::Order::Fortran;
    let reader = npy
        .data::<f64>()
        .map_err(|_| invalid(format!("float64 values (`<f8`), not dtype {dtype}")))?;
    if values.saturating_mul(8) > data_bytes {
        return Err(invalid(format!(
            "{n} × {m} float64 values ({} bytes of data), but the file holds {data_bytes} \
             bytes after its header (truncated?)",
            values * 8
        )));
    }
    let flat = reader
        .collect::<std::io::Result<Vec<f64>>>()
        .map_err(|e| invalid(format!("{n} × {m} float64 values ({e})")))?;
    let (n, m) = (n as usize, m as usize);
    Ok(match (m, fortran) {
        (0, _) => vec![Vec::new(); n],
        (_, false) => flat.chunks(m).map(<[f64]>::to_vec).collect(),
        // Fortran order: element (i, j) at j·N + i.
        (_, true) => (0..n)
            .map(|i| (0..m).map(|j| flat[j * n + i]).collect())
            .collect(),
    })
}

/// trajectory.csv: one row per waypoint; slot columns describe the slot that ends there.
pub fn trajectory_csv(solution: &Solution) -> String {
    let d = &solution.design;
    let mut out = table::Table::new(["n", "x_m", "y_m", "z_m", "speed_mps", "device", "power_w"]);
    for (n, q) in d.trajectory.iter().enumerate() {
        let (speed, device, power) = if n == 0 {
            (String::new(), String::new(), String::new())
        } else {
            let slot = n - 1;
            let k = d.schedule[slot];
            let v = crate::geometry::distance(&d.trajectory[n - 1], q) / solution.scenario.slot_s;
            (
                format!("{v:.6}"),
                k.to_string(),
                format!("{:.6e}", d.power_w[k][slot]),
            )
        };
        let [x, y, z] = q.map(|v| format!("{v:.6}"));
        out.row([n.to_string(), x, y, z, speed, device, power]);
    }
    out.into_text()
}

pub use crate::atomic::write_atomic;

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

/// Writes `solution.json` and `trajectory.csv` into `dir`, and `irs_phases.npy` above
/// [`INLINE_PHASE_VALUES`]; returns their paths.
pub fn write_solution(dir: &Path, solution: &Solution) -> Result<Vec<std::path::PathBuf>> {
    write_solution_inline_up_to(dir, solution, INLINE_PHASE_VALUES)
}

/// [`write_solution`] with another limit on the phases held inline.
pub fn write_solution_inline_up_to(
    dir: &Path,
    solution: &Solution,
    inline_phase_values: usize,
) -> Result<Vec<std::path::PathBuf>> {
    let phases = &solution.design.irs_phases_rad;
    let values: usize = phases.iter().map(Vec::len).sum();
    let npy = dir.join(PHASES_NPY);
    let mut written = Vec::new();
    let value = if values > inline_phase_values {
        if let Some(d) = npy.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(d).map_err(|source| Error::Io {
                path: d.display().to_string(),
                source,
            })?;
        }
        write_phases_npy(&npy, phases)?;
        written.push(npy.clone());
        let mut value = solution_json_without_phases(solution);
        value["irs_phases_file"] = json!(PHASES_NPY);
        if let Some(active) = &solution.active {
            let path = dir.join(AMPLITUDES_NPY);
            write_phases_npy(&path, &active.irs_amplitudes)?;
            written.push(path);
            let record = value["active"].as_object_mut().expect("an active record");
            record.remove("irs_amplitudes");
            record.insert("irs_amplitudes_file".into(), json!(AMPLITUDES_NPY));
        }
        value
    } else {
        solution_json(solution)
    };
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
    for stale in [PHASES_NPY, AMPLITUDES_NPY] {
        let path = dir.join(stale);
        if !written.contains(&path) && path.exists() {
            // A file of an earlier, larger solve would contradict this solution.json.
            let _ = std::fs::remove_file(&path);
        }
    }
    written.splice(0..0, [json, csv]);
    Ok(written)
}
