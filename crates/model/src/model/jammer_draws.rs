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
    let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(seed);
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

#[cfg(test)]
mod tests {
    use rand::{Rng, RngCore, SeedableRng};
    use rand_chacha::ChaCha12Rng;

    /// The draws are ChaCha12 by name; rand 0.8's `StdRng`, which they were drawn from
    /// before, is ChaCha12 too, so every seeded result stays what it was: the same words
    /// and the same uniform draws, for the seeds the studies and tests use and for a mixed
    /// one (`study::drops` mixes its seeds).
    #[test]
    fn the_draws_are_the_std_rng_ones_of_rand_0_8() {
        for seed in [0, 1, 4, 7, 9, 11, 0x9e37_79b9_7f4a_7c15] {
            let (mut ours, mut std) = (
                ChaCha12Rng::seed_from_u64(seed),
                rand::rngs::StdRng::seed_from_u64(seed),
            );
            for _ in 0..1000 {
                assert_eq!(ours.next_u64(), std.next_u64(), "seed {seed}");
                assert_eq!(
                    ours.gen_range(-1.0..1.0f64).to_bits(),
                    std.gen_range(-1.0..1.0f64).to_bits(),
                    "seed {seed}"
                );
            }
        }
    }

    /// The stream itself, pinned: should a later rand change what `seed_from_u64` means,
    /// this fails, where the comparison above would not.
    #[test]
    fn the_stream_of_seed_1_is_pinned() {
        let mut rng = ChaCha12Rng::seed_from_u64(1);
        assert_eq!(
            [rng.next_u64(), rng.next_u64()],
            [17_971_643_333_364_160_609, 12_751_046_405_260_142_922]
        );
    }
}
