//! What a study writes: `sweep.csv` (one row per point × design × drop, with every swept
//! key), `summary.csv` (mean and 5th–95th percentiles over the drops, per point and
//! design), `drops.csv` (each drop's device positions), `results.json` (everything, which
//! `merge` reads back) and a plot against each numeric swept key. Every file is written
//! whole, by rename.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::file::DesignKind;
use super::stats::Band;
use super::{Row, Shard, Study};
use crate::error::{Error, Result};
use crate::output::write_atomic;

/// Version of `results.json`'s layout (2: the rows carry the exact-model EE, the
/// trajectory and the EE history).
pub const FORMAT: u32 = 2;

/// A study's results: what `results.json` holds, enough to write every other output again
/// (which is how `merge` works).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// [`FORMAT`].
    pub format: u32,
    /// The study's [`Study::hash`].
    pub study_hash: String,
    /// The study's name.
    pub name: String,
    /// The swept keys.
    pub keys: Vec<String>,
    /// Each grid point's values, one per key (as JSON).
    pub points: Vec<Vec<serde_json::Value>>,
    /// The designs solved at every point.
    pub designs: Vec<DesignKind>,
    /// Each drop's device positions, m.
    pub drops: Vec<Vec<[f64; 3]>>,
    /// How many solves the whole study has.
    pub units: usize,
    /// The share these results hold (`None`: the whole study).
    pub shard: Option<Shard>,
    /// The rows, in the study's order.
    pub rows: Vec<Row>,
}

impl Results {
    /// The results of `rows` (sorted into the study's order) for `study`.
    pub fn new(study: &Study, shard: Option<Shard>, mut rows: Vec<Row>) -> Results {
        rows.sort_by_key(|r| r.index);
        Results {
            format: FORMAT,
            study_hash: study.hash.clone(),
            name: study.name.clone(),
            keys: study.keys.clone(),
            points: study
                .points
                .iter()
                .map(|p| {
                    p.iter()
                        .map(|v| serde_json::to_value(v).expect("TOML values are JSON"))
                        .collect()
                })
                .collect(),
            designs: study.designs.clone(),
            drops: study.drops.clone(),
            units: study.points.len() * study.designs.len() * study.drops.len().max(1),
            shard,
            rows,
        }
    }

    /// The number of failed rows.
    pub fn failed(&self) -> usize {
        self.rows.iter().filter(|r| r.error.is_some()).count()
    }

    /// The key of the solve of index `index` (see [`super::Unit::key`]).
    pub fn unit_key(&self, index: usize) -> String {
        let drops = self.drops.len().max(1);
        let design = self.designs[(index / drops) % self.designs.len()];
        super::Unit {
            index,
            point: index / drops / self.designs.len(),
            design,
            drop: (!self.drops.is_empty()).then_some(index % drops),
        }
        .key()
    }

    /// A point's value of key `k` as a number, if it is one.
    pub fn numeric(&self, point: usize, k: usize) -> Option<f64> {
        self.points[point][k].as_f64()
    }
}

/// A field of a CSV row: quoted when it holds a comma, a quote or a line break.
fn field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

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
    head.extend(results.keys.iter().map(|k| field(k)));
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
    let mut out = head.join(",") + "\n";
    for r in &results.rows {
        let mut cells = vec![r.point.to_string()];
        cells.extend(
            results.points[r.point]
                .iter()
                .map(|v| field(&value_text(v))),
        );
        cells.push(r.design.name().into());
        cells.push(number(r.drop));
        cells.push(r.status.clone());
        cells.push(number(r.energy_efficiency_bits_per_j));
        cells.push(number(r.throughput_bits));
        cells.push(number(r.energy_j));
        cells.push(number(r.flight_length_m));
        cells.push(number(r.iterations));
        cells.push(number(r.exact_ee_bits_per_j));
        cells.push(field(r.error.as_deref().unwrap_or("")));
        out.push_str(&(cells.join(",") + "\n"));
    }
    out
}

/// The successful EE values of one point and design, in bit/J.
pub fn point_ee(results: &Results, point: usize, design: DesignKind) -> Vec<f64> {
    results
        .rows
        .iter()
        .filter(|r| r.point == point && r.design == design && r.error.is_none())
        .filter_map(|r| r.energy_efficiency_bits_per_j)
        .collect()
}

/// `summary.csv`: per point and design, how many drops succeeded and failed, and the EE's
/// mean, 5th and 95th percentiles over the successful ones.
pub fn summary_csv(results: &Results) -> String {
    let mut head = vec!["point".to_string()];
    head.extend(results.keys.iter().map(|k| field(k)));
    head.extend(["design", "ok", "failed", "ee_mean", "ee_p5", "ee_p95"].map(String::from));
    let mut out = head.join(",") + "\n";
    for (p, values) in results.points.iter().enumerate() {
        for &design in &results.designs {
            let total = results
                .rows
                .iter()
                .filter(|r| r.point == p && r.design == design)
                .count();
            let ee = point_ee(results, p, design);
            let band = Band::of(&ee);
            let mut cells = vec![p.to_string()];
            cells.extend(values.iter().map(|v| field(&value_text(v))));
            cells.push(design.name().into());
            cells.push(ee.len().to_string());
            cells.push((total - ee.len()).to_string());
            cells.push(number(band.map(|b| b.mean)));
            cells.push(number(band.map(|b| b.p5)));
            cells.push(number(band.map(|b| b.p95)));
            out.push_str(&(cells.join(",") + "\n"));
        }
    }
    out
}

/// `drops.csv`: each drop's device positions.
pub fn drops_csv(results: &Results) -> String {
    let mut out = String::from("drop,device,x_m,y_m,z_m\n");
    for (d, devices) in results.drops.iter().enumerate() {
        for (k, p) in devices.iter().enumerate() {
            out.push_str(&format!("{d},{k},{},{},{}\n", p[0], p[1], p[2]));
        }
    }
    out
}

/// Writes the outputs of `results` into `out`: `sweep.csv`, `drops.csv`, `results.json`,
/// `summary.csv` and the plots for the whole study; for a shard only
/// `sweep-shard-<i>-of-<n>.csv`, `drops.csv` and `results-shard-<i>-of-<n>.json`. Returns
/// the paths.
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
    if !results.drops.is_empty() {
        put("drops.csv", &drops_csv(results))?;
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
    let text = std::fs::read_to_string(path).map_err(|e| {
        bad(format!(
            "the results.json of a finished `irs-uav sweep` ({e})"
        ))
    })?;
    let results: Results = serde_json::from_str(&text)
        .map_err(|e| bad(format!("a results.json written by irs-uav sweep ({e})")))?;
    if results.format != FORMAT {
        return Err(bad(format!(
            "results.json format {FORMAT}, not {}",
            results.format
        )));
    }
    Ok(results)
}
