//! Draws of the jammers' true positions around their nominal ones: what
//! `evaluate --jammer-error-m` scores a design on, and what a robust objective trains on
//! (docs/model.md, "Robust objectives"). One function, so that both mean the same
//! distribution.

use rand::{Rng, SeedableRng};

use crate::scenario::Jammer;

/// `samples` draws of every jammer's position, each jammer independently and uniformly from
/// the horizontal disc of radius `radius_m` around its nominal position (at its nominal
/// height), seeded by `seed`: `draws[s][j]` is jammer j's position in draw s, in m.
pub fn draw_positions(
    jammers: &[Jammer],
    radius_m: f64,
    samples: usize,
    seed: u64,
) -> Vec<Vec<[f64; 3]>> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    // Uniform on the disc: radius R √u, angle 2π v.
    (0..samples)
        .map(|_| {
            jammers
                .iter()
                .map(|j| {
                    let c = j.position;
                    let r = radius_m * rng.gen_range(0.0f64..1.0).sqrt();
                    let a = rng.gen_range(0.0..std::f64::consts::TAU);
                    [c[0] + r * a.cos(), c[1] + r * a.sin(), c[2]]
                })
                .collect()
        })
        .collect()
}
