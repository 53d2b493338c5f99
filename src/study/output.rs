//! What a study writes: `sweep.csv` (one row per point × design × drop, with every swept
//! key), `summary.csv` (mean and 5th–95th percentiles over the drops, per point and
//! design), `drops.csv` (each drop's device positions), `results.json` (everything, which
//! `merge` reads back) and a plot against each numeric swept key. Every file is written
//! whole, by rename.

use std::path::{Path, PathBuf};

use super::file::DesignKind;
pub use super::results::{FORMAT, Results, point_ee};
use super::stats::Band;
use crate::error::{Error, Result};
use crate::output::table::Table;
use crate::output::write_atomic;

/// A swept value as the CSV writes it: a string without quotes, anything else as JSON.
pub fn value_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn number<T: ToString>(v: Option<T>) -> String {
    v.map_or(String::new(), |v| v.to_string())
}

/// `sweep.csv`: one row per point × design × drop.
pub fn sweep_csv(results: &Results) -> String {
    let mut head = vec!["point".to_string()];
    head.extend(results.keys.iter().cloned());
    head.extend(
        [
            "design",
            "drop",
            "status",
            "energy_efficiency_bits_per_j",
            "throughput_bits",
            "energy_j",
            "flight_length_m",
            "iterations",
            "exact_ee_bits_per_j",
            "error",
        ]
        .map(String::from),
    );
    let mut out = Table::new(head);
    for r in &results.rows {
        let mut cells = vec![r.point.to_string()];
        cells.extend(results.point(r.point).iter().map(|v| value_text(v)));
        cells.push(r.design.name().into());
        cells.push(number(r.drop));
        cells.push(r.status.clone());
        cells.push(number(r.energy_efficiency_bits_per_j));
        cells.push(number(r.throughput_bits));
        cells.push(number(r.energy_j));
        cells.push(number(r.flight_length_m));
        cells.push(number(r.iterations));
        cells.push(number(r.exact_ee_bits_per_j));
        cells.push(r.error.clone().unwrap_or_default());
        out.row(cells);
    }
    out.into_text()
}

/// `summary.csv`: per point and design, how many drops succeeded and failed, and the EE's
/// mean, 5th and 95th percentiles over the successful ones.
pub fn summary_csv(results: &Results) -> String {
    let mut head = vec!["point".to_string()];
    head.extend(results.keys.iter().cloned());
    head.extend(["design", "ok", "failed", "ee_mean", "ee_p5", "ee_p95"].map(String::from));
    let mut out = Table::new(head);
    // The rows of each point and design, gathered once (not searched for each).
    let mut by_unit: std::collections::HashMap<(usize, DesignKind), Vec<&super::row::Row>> =
        std::collections::HashMap::new();
    for r in &results.rows {
        by_unit.entry((r.point, r.design)).or_default().push(r);
    }
    for p in 0..results.point_count() {
        let values = results.point(p);
        for &design in &results.designs {
            let rows = by_unit.get(&(p, design)).map_or(&[][..], Vec::as_slice);
            let total = rows.len();
            let ee: Vec<f64> = (rows.iter())
                .filter(|r| r.error.is_none())
                .filter_map(|r| r.energy_efficiency_bits_per_j)
                .collect();
            let band = Band::of(&ee);
            let mut cells = vec![p.to_string()];
            cells.extend(values.iter().map(|v| value_text(v)));
            cells.push(design.name().into());
            cells.push(ee.len().to_string());
            cells.push((total - ee.len()).to_string());
            cells.push(number(band.map(|b| b.mean)));
            cells.push(number(band.map(|b| b.p5)));
            cells.push(number(band.map(|b| b.p95)));
            out.row(cells);
        }
    }
    out.into_text()
}

/// `drops.csv`: the device positions of each drop the results hold (every drop of a whole
/// study, a shard's own drops in its `drops-shard-<i>-of-<n>.csv`).
pub fn drops_csv(results: &Results) -> String {
    let mut out = Table::new(["drop", "device", "x_m", "y_m", "z_m"]);
    for placement in &results.drops {
        for (k, p) in placement.devices.iter().enumerate() {
            let [x, y, z] = p.map(|v| v.to_string());
            out.row([placement.drop.to_string(), k.to_string(), x, y, z]);
        }
    }
    out.into_text()
}

/// Writes the outputs of `results` into `out`: `sweep.csv`, `drops.csv`, `results.json`,
/// `summary.csv` and the plots for the whole study; for a shard only
/// `sweep-shard-<i>-of-<n>.csv`, `drops-shard-<i>-of-<n>.csv` (its own drops) and
/// `results-shard-<i>-of-<n>.json`. Returns the paths.
pub fn write(results: &Results, out: &Path) -> Result<Vec<PathBuf>> {
    let name = |stem: &str, ext: &str| match results.shard {
        Some(s) => format!("{stem}-{}.{ext}", s.suffix()),
        None => format!("{stem}.{ext}"),
    };
    let mut written = Vec::new();
    let mut put = |name: &str, text: &str| -> Result<()> {
        let path = out.join(name);
        write_atomic(&path, text)?;
        written.push(path);
        Ok(())
    };
    put(&name("sweep", "csv"), &sweep_csv(results))?;
    if results.drop_count > 0 {
        put(&name("drops", "csv"), &drops_csv(results))?;
    }
    let json = serde_json::to_string_pretty(results).map_err(|e| Error::NotFinite {
        stage: "results.json",
        what: e.to_string(),
    })?;
    put(&name("results", "json"), &(json + "\n"))?;
    if results.shard.is_none() {
        put("summary.csv", &summary_csv(results))?;
        written.extend(super::plots::write_all(results, out)?);
    }
    Ok(written)
}

/// Reads a `results.json` (or a shard's `results-shard-<i>-of-<n>.json`) written by a sweep.
pub fn read(path: &Path) -> Result<Results> {
    let bad = |why: String| Error::InvalidParameter {
        name: "merge".into(),
        value: path.display().to_string(),
        allowed: why,
    };
    let text = crate::atomic::read_text(path, super::runner::MAX_RESULTS_BYTES).map_err(|e| {
        bad(format!(
            "the results.json of a finished `irs-uav sweep` ({e})"
        ))
    })?;
    // The format first: a file of another version is named as such, not by the first
    // field its layout lacks.
    #[derive(serde::Deserialize)]
    struct Version {
        format: u32,
    }
    let version: Version = serde_json::from_str(&text)
        .map_err(|e| bad(format!("a results.json written by irs-uav sweep ({e})")))?;
    if version.format != FORMAT {
        return Err(bad(format!(
            "results.json format {FORMAT}, not {} (written by another version of irs-uav)",
            version.format
        )));
    }
    let results: Results = serde_json::from_str(&text)
        .map_err(|e| bad(format!("a results.json written by irs-uav sweep ({e})")))?;
    results
        .validate()
        .map_err(|why| bad(format!("a results.json whose parts fit: {why}")))?;
    Ok(results)
}
