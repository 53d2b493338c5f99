//! Monte Carlo drops: random device placements, uniform in a disc or a rectangle of the
//! ground plane, reproducible from the study's seed and each drop's index.

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use super::invalid::invalid;
use crate::error::Result;

/// Where the drops place the devices (horizontally; each device keeps its base height).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "lowercase", deny_unknown_fields)]
pub enum Region {
    /// The disc of radius `radius_m` around `center` (x, y), in m.
    Disc {
        /// Centre (x, y), m.
        center: [f64; 2],
        /// Radius, m.
        radius_m: f64,
    },
    /// The rectangle from `min` (x, y) to `max` (x, y), in m.
    Rectangle {
        /// Lower corner (x, y), m.
        min: [f64; 2],
        /// Upper corner (x, y), m.
        max: [f64; 2],
    },
}

impl Region {
    /// Checks the region's numbers: finite, a radius > 0, `min` < `max` on both axes.
    pub fn validate(&self) -> Result<()> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match self {
            Region::Disc { center, radius_m } => {
                if !(finite(center) && radius_m.is_finite() && *radius_m > 0.0) {
                    return Err(invalid(
                        "region",
                        format!("disc at {center:?}, radius {radius_m} m"),
                        "a finite centre and a finite radius_m > 0",
                    ));
                }
            }
            Region::Rectangle { min, max } => {
                if !finite(min) || !finite(max) || min[0] >= max[0] || min[1] >= max[1] {
                    return Err(invalid(
                        "region",
                        format!("rectangle from {min:?} to {max:?}"),
                        "finite corners with min < max on both axes",
                    ));
                }
            }
        }
        Ok(())
    }

    /// True if (x, y) lies in the region (its boundary included).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        match self {
            Region::Disc { center, radius_m } => {
                (x - center[0]).hypot(y - center[1]) <= *radius_m * (1.0 + 1e-12)
            }
            Region::Rectangle { min, max } => {
                (min[0]..=max[0]).contains(&x) && (min[1]..=max[1]).contains(&y)
            }
        }
    }

    fn draw(&self, rng: &mut impl Rng) -> [f64; 2] {
        match self {
            Region::Disc { center, radius_m } => {
                // Uniform on the disc: radius R √u, angle 2π v.
                let r = radius_m * rng.gen_range(0.0f64..1.0).sqrt();
                let a = rng.gen_range(0.0..std::f64::consts::TAU);
                [center[0] + r * a.cos(), center[1] + r * a.sin()]
            }
            Region::Rectangle { min, max } => {
                [rng.gen_range(min[0]..max[0]), rng.gen_range(min[1]..max[1])]
            }
        }
    }
}

/// The drops of a study: `count` placements of the base devices in `region`, each drawn on
/// demand from the study's seed and its own index, so that a shard draws only the drops
/// its solves use (never the whole study's).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Drops {
    /// Where the devices are placed.
    pub region: Region,
    /// How many drops.
    pub count: usize,
    /// The study's seed.
    pub seed: u64,
    /// The base devices (x, y, z), m: each drop moves them horizontally, keeping z.
    pub base: Vec<[f64; 3]>,
}

impl Drops {
    /// Drop `drop`'s device positions: one per base device, at its height.
    pub fn get(&self, drop: usize) -> Vec<[f64; 3]> {
        place(&self.region, &self.base, drop, self.seed)
    }
}

/// SplitMix64's finalizer: a well-mixed 64-bit value of `x`.
fn mix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// Drop `drop`'s device positions in `region`: a generator seeded by `seed` and `drop`
/// alone draws the base devices in order, so a drop is the same whatever the number of
/// drops, and any one is drawn without the others.
pub fn place(region: &Region, base: &[[f64; 3]], drop: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(mix(seed ^ mix(drop as u64)));
    base.iter()
        .map(|p| {
            let [x, y] = region.draw(&mut rng);
            [x, y, p[2]]
        })
        .collect()
}

/// The device positions of the first `drops` drops ([`place`] of each).
pub fn draw(region: &Region, base: &[[f64; 3]], drops: usize, seed: u64) -> Vec<Vec<[f64; 3]>> {
    (0..drops).map(|d| place(region, base, d, seed)).collect()
}
