//! A study's results: the rows of its solves with everything needed to write its outputs
//! again (what `results.json` holds, which `merge` reads back), and the questions the
//! outputs ask of them.

use serde::{Deserialize, Serialize};

use super::file::DesignKind;
use super::row::{Row, Unit};
use super::share::Shard;

/// Version of `results.json`'s layout (2: the rows carry the exact-model EE, the
/// trajectory and the EE history).
pub const FORMAT: u32 = 2;

/// A study's results: what `results.json` holds, enough to write every other output again
/// (which is how `merge` works).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// [`FORMAT`].
    pub format: u32,
    /// The study's hash (`Study::hash`).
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
    /// Refuses results whose parts do not fit together, naming the first that does not, so
    /// that nothing read from a `results.json` can index out of its arrays: at least one
    /// design and one point, every point with one value per key, `units` equal to
    /// points × designs × drops, and every row's index, point and drop within them.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.designs.is_empty() || self.points.is_empty() {
            return Err("at least one design and one point".into());
        }
        if let Some(p) = self.points.iter().position(|p| p.len() != self.keys.len()) {
            return Err(format!(
                "{} values at point {p}, one per key",
                self.keys.len()
            ));
        }
        let units = self
            .points
            .len()
            .checked_mul(self.designs.len())
            .and_then(|u| u.checked_mul(self.drops.len().max(1)));
        if units != Some(self.units) {
            return Err(format!(
                "units = points × designs × drops ({} × {} × {}), not {}",
                self.points.len(),
                self.designs.len(),
                self.drops.len().max(1),
                self.units
            ));
        }
        for row in &self.rows {
            let drop_fits = match row.drop {
                Some(d) => d < self.drops.len(),
                None => self.drops.is_empty(),
            };
            if row.index >= self.units || row.point >= self.points.len() || !drop_fits {
                return Err(format!(
                    "row {} (`{}`): index {} of {} solves, point {} of {}, drop {:?} of {}",
                    row.index,
                    row.key,
                    row.index,
                    self.units,
                    row.point,
                    self.points.len(),
                    row.drop,
                    self.drops.len()
                ));
            }
        }
        Ok(())
    }

    /// The number of failed rows.
    pub fn failed(&self) -> usize {
        self.rows.iter().filter(|r| r.error.is_some()).count()
    }

    /// The key of the solve of index `index` (see [`Unit::key`]).
    pub fn unit_key(&self, index: usize) -> String {
        let drops = self.drops.len().max(1);
        let design = self.designs[(index / drops) % self.designs.len()];
        Unit {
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

/// The successful EE values of one point and design, in bit/J.
pub fn point_ee(results: &Results, point: usize, design: DesignKind) -> Vec<f64> {
    results
        .rows
        .iter()
        .filter(|r| r.point == point && r.design == design && r.error.is_none())
        .filter_map(|r| r.energy_efficiency_bits_per_j)
        .collect()
}
