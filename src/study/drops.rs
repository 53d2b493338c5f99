//! Monte Carlo drops: random device placements, uniform in a disc or a rectangle of the
//! ground plane, reproducible from the study's seed.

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

/// The device positions of `drops` drops: drop d holds one position per base device, each at
/// that device's height. The draws come from one generator seeded by `seed`, drop after drop
/// and device after device, so drop d is the same whatever the number of drops.
pub fn draw(region: &Region, base: &[[f64; 3]], drops: usize, seed: u64) -> Vec<Vec<[f64; 3]>> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    (0..drops)
        .map(|_| {
            base.iter()
                .map(|p| {
                    let [x, y] = region.draw(&mut rng);
                    [x, y, p[2]]
                })
                .collect()
        })
        .collect()
}
