//! e^{jθ} and arg z of whole vectors of IRS phases, four lanes at a time (`wide`'s `f64x4`):
//! the phase steps turn every slot's phases into reflection coefficients and back, and with
//! the standard library's scalar `sin_cos` and `atan2` that round trip was a fifth to a third
//! of a paper-scale solve. Each value is computed by the same vector routine wherever it
//! sits in a vector (a short tail is padded to four lanes), so e^{jθ} of a phase does not
//! depend on the phases around it. Against the standard library: within 2.3e-16 for sin and
//! cos at |θ| ≤ 1e8 and within 4.5e-16 rad for atan2 (one unit in the last place near π),
//! with the same results at 0, ±0, NaN and ∞ (checked in the tests below).

use num_complex::Complex64;
use wide::f64x4;

/// The lanes of one vector step.
const LANES: usize = 4;

/// e^{jθ} of one phase: the lane routine of [`unit_phasors`], so the scalar and the vector
/// forms agree bit for bit.
pub fn unit_phasor(theta: f64) -> Complex64 {
    let (s, c) = f64x4::splat(theta).sin_cos();
    Complex64::new(c.to_array()[0], s.to_array()[0])
}

/// e^{jθ_i} of every phase in `theta`, in order.
pub fn unit_phasors(theta: &[f64]) -> Vec<Complex64> {
    let mut out = Vec::with_capacity(theta.len());
    for chunk in theta.chunks(LANES) {
        let mut lanes = [0.0; LANES];
        lanes[..chunk.len()].copy_from_slice(chunk);
        let (s, c) = f64x4::from(lanes).sin_cos();
        let (s, c) = (s.to_array(), c.to_array());
        out.extend((0..chunk.len()).map(|i| Complex64::new(c[i], s[i])));
    }
    out
}

/// arg z_i of every coefficient in `v`, in (−π, π], in order.
pub fn phases_of(v: &[Complex64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(v.len());
    for chunk in v.chunks(LANES) {
        let (mut re, mut im) = ([0.0; LANES], [0.0; LANES]);
        for (i, z) in chunk.iter().enumerate() {
            (re[i], im[i]) = (z.re, z.im);
        }
        let theta = f64x4::from(im).atan2(f64x4::from(re)).to_array();
        out.extend_from_slice(&theta[..chunk.len()]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Phases spread over [−bound, bound] by the golden ratio (no two alike).
    fn spread(bound: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| bound * (2.0 * (i as f64 * 0.618_033_988_749_895).fract() - 1.0))
            .collect()
    }

    #[test]
    fn phasors_agree_with_sin_cos() {
        // 2.3e-16: one unit in the last place of values near 1, twice (the lane routine and
        // the standard library each round once). Planted: the tolerance at 1e-17 fails.
        for bound in [std::f64::consts::PI, 1e3, 1e8] {
            let theta = spread(bound, 10_001);
            for (t, z) in theta.iter().zip(unit_phasors(&theta)) {
                let (s, c) = t.sin_cos();
                assert!(
                    (z.re - c).abs() <= 2.3e-16 && (z.im - s).abs() <= 2.3e-16,
                    "{t}"
                );
            }
        }
    }

    #[test]
    fn phases_agree_with_atan2() {
        // 4.5e-16 rad: one unit in the last place of π.
        let theta = spread(std::f64::consts::PI, 10_001);
        let v: Vec<Complex64> = theta
            .iter()
            .map(|&t| Complex64::from_polar(1.7, t))
            .collect();
        for (z, t) in v.iter().zip(phases_of(&v)) {
            assert!((t - z.arg()).abs() <= 4.5e-16, "{z}");
        }
    }

    #[test]
    fn special_values_match_the_standard_library() {
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        let theta = [0.0, -0.0, f64::NAN, f64::INFINITY];
        for (t, z) in theta.iter().zip(unit_phasors(&theta)) {
            let (s, c) = t.sin_cos();
            assert!(same(z.re, c) && same(z.im, s), "{t}");
        }
        let v = [
            Complex64::new(0.0, 0.0),
            Complex64::new(-1.0, -0.0),
            Complex64::new(-1.0, 0.0),
            Complex64::new(f64::NAN, 1.0),
        ];
        for (z, t) in v.iter().zip(phases_of(&v)) {
            assert!(same(z.arg(), t), "{z}");
        }
    }

    #[test]
    fn a_value_does_not_depend_on_its_place() {
        let theta = spread(3.0, 7);
        let whole = unit_phasors(&theta);
        for (i, &t) in theta.iter().enumerate() {
            assert_eq!(whole[i], unit_phasor(t));
            assert_eq!(unit_phasors(&theta[i..])[0], whole[i]);
        }
        assert!(unit_phasors(&[]).is_empty() && phases_of(&[]).is_empty());
    }
}
