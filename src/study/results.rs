//! A study's results: the rows of its solves with everything needed to write its outputs
//! again (what `results.json` holds, which `merge` reads back), and the questions the
//! outputs ask of them.

use serde::{Deserialize, Serialize};

use super::file::DesignKind;
use super::row::{Row, Unit};
use super::share::Shard;

/// Version of `results.json`'s layout (2: the rows carry the exact-model EE, the
/// trajectory and the EE history; 3: the grid by key instead of every point, and the drop
/// count with the placements of only the drops the rows use).
pub const FORMAT: u32 = 3;

/// The position in each column of point `point` of a grid whose columns have `lengths`
/// values: every combination, the first key varying slowest.
pub(crate) fn grid_position(lengths: &[usize], point: usize) -> Vec<usize> {
    let mut rest = point;
    let mut out = vec![0; lengths.len()];
    for (k, &len) in lengths.iter().enumerate().rev() {
        out[k] = rest % len.max(1);
        rest /= len.max(1);
    }
    out
}

/// One drop's device positions, as `results.json` holds them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Placement {
    /// The drop's index.
    pub drop: usize,
    /// Its device positions (x, y, z), m.
    pub devices: Vec<[f64; 3]>,
}

impl Placement {
    /// Drop `drop` with `devices`.
    pub fn new(drop: usize, devices: Vec<[f64; 3]>) -> Placement {
        Placement { drop, devices }
    }
}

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
    /// Each swept key's values (as JSON), in the order of `keys`: the points are every
    /// combination, the first key varying slowest ([`Results::point`]).
    pub grid: Vec<Vec<serde_json::Value>>,
    /// The designs solved at every point.
    pub designs: Vec<DesignKind>,
    /// How many drops the study has (0: the scenario's own devices).
    pub drop_count: usize,
    /// The device positions of the drops, by increasing index: every drop in a whole
    /// study's results, only those its rows use in a shard's.
    pub drops: Vec<Placement>,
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
    /// design, one value per key in the grid, `units` equal to points × designs × drops, the
    /// placements in order within the drop count, and every row the solve its index names
    /// (its point, design, drop and key), with its drop's placement present.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.designs.is_empty() {
            return Err("at least one design".into());
        }
        if self.grid.len() != self.keys.len() {
            return Err(format!(
                "one list of values per key ({} keys, {} lists)",
                self.keys.len(),
                self.grid.len()
            ));
        }
        if let Some(k) = self.grid.iter().position(Vec::is_empty) {
            return Err(format!("at least one value of `{}`", self.keys[k]));
        }
        let units = (self.grid.iter().map(Vec::len))
            .chain([self.designs.len(), self.drop_count.max(1)])
            .try_fold(1usize, usize::checked_mul);
        if units != Some(self.units) {
            return Err(format!(
                "units = points × designs × drops ({} × {} × {}), not {}",
                (self.grid.iter().map(|c| c.len().to_string()))
                    .collect::<Vec<_>>()
                    .join(" × "),
                self.designs.len(),
                self.drop_count.max(1),
                self.units
            ));
        }
        let mut last = None;
        for p in &self.drops {
            if p.drop >= self.drop_count || last.is_some_and(|l| p.drop <= l) {
                return Err(format!(
                    "drop placements by increasing index below {}, not drop {}",
                    self.drop_count, p.drop
                ));
            }
            last = Some(p.drop);
        }
        for row in &self.rows {
            let placed = row.drop.is_none_or(|d| self.placement(d).is_some());
            if row.index >= self.units || row.unit() != self.unit(row.index) || !placed {
                return Err(format!(
                    "row {} (`{}`): index {} of {} solves, point {} of {}, design {}, drop {:?} \
                     of {}{}",
                    row.index,
                    row.key,
                    row.index,
                    self.units,
                    row.point,
                    self.point_count(),
                    row.design.name(),
                    row.drop,
                    self.drop_count,
                    if placed {
                        ""
                    } else {
                        " (its placement missing)"
                    }
                ));
            }
            if row.key != row.unit().key() {
                return Err(format!(
                    "row {}: key `{}`, not `{}`",
                    row.index,
                    row.key,
                    row.unit().key()
                ));
            }
        }
        Ok(())
    }

    /// How many grid points (the product of the grid's value counts).
    pub fn point_count(&self) -> usize {
        self.grid.iter().map(Vec::len).product()
    }

    /// Point `point`'s values, one per key.
    pub fn point(&self, point: usize) -> Vec<&serde_json::Value> {
        let lengths: Vec<usize> = self.grid.iter().map(Vec::len).collect();
        (self.grid.iter().zip(grid_position(&lengths, point)))
            .map(|(column, i)| &column[i])
            .collect()
    }

    /// Drop `drop`'s placement, if these results hold it.
    pub fn placement(&self, drop: usize) -> Option<&Placement> {
        (self.drops.binary_search_by_key(&drop, |p| p.drop).ok()).map(|i| &self.drops[i])
    }

    /// The solve of index `index` (point, then design, then drop).
    pub fn unit(&self, index: usize) -> Unit {
        let drops = self.drop_count.max(1);
        Unit {
            index,
            point: index / drops / self.designs.len(),
            design: self.designs[(index / drops) % self.designs.len()],
            drop: (self.drop_count > 0).then_some(index % drops),
        }
    }

    /// The number of failed rows.
    pub fn failed(&self) -> usize {
        self.rows.iter().filter(|r| r.error.is_some()).count()
    }

    /// The key of the solve of index `index` (see [`Unit::key`]).
    pub fn unit_key(&self, index: usize) -> String {
        self.unit(index).key()
    }

    /// A point's value of key `k` as a number, if it is one.
    pub fn numeric(&self, point: usize, k: usize) -> Option<f64> {
        self.point(point)[k].as_f64()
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
