//! How much of the incident wave an IRS element reflects at a given phase shift
//! (docs/model.md, "The practical phase-shift model"): unit amplitude at every phase (the
//! paper's ideal element), or the practical model of Abeywickrama, Zhang, Wu and Yuen
//! (*Intelligent Reflecting Surface: Practical Phase Shift Model and Beamforming
//! Optimization*, IEEE Trans. Commun., 2020), in which the amplitude dips near one phase:
//!
//! β(θ) = (1 − β_min)·((sin(θ − φ) + 1)/2)^α + β_min.
//!
//! The reflected path of element i is β(θ_i) e^{jθ_i} times its cascade. Every gain of the
//! model goes through [`Amplitude::reflect`] or its vector form [`Amplitude::reflections`],
//! so solve, evaluate, check and the studies all score a design under the same law.

use num_complex::Complex64;

use super::phasor;
use crate::scenario::{IrsAmplitude, PRACTICAL_DEFAULTS, Scenario};

/// The parameters of the practical model: β_min in [0, 1], φ in rad, α ≥ 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Practical {
    /// β_min, the smallest amplitude (reached at θ = φ − π/2).
    pub min: f64,
    /// φ, the horizontal offset of the dip, in rad.
    pub phase_rad: f64,
    /// α, the steepness of the dip.
    pub steepness: f64,
}

impl Practical {
    /// The amplitude β(θ) in [β_min, 1].
    pub fn beta(&self, theta: f64) -> f64 {
        let x = (0.5 * ((theta - self.phase_rad).sin() + 1.0)).clamp(0.0, 1.0);
        (1.0 - self.min) * x.powf(self.steepness) + self.min
    }
}

/// The reflection law of every element.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Amplitude {
    /// Unit amplitude at every phase (the paper's model).
    #[default]
    Ideal,
    /// The phase-dependent amplitude of [`Practical`].
    Practical(Practical),
}

/// Phase levels of the practical phase update: the element-wise step picks the best of
/// θ = 2π l / [`LEVELS`] (a continuous phase to within π / 512 rad, a loss of at most about
/// 4e-6 of the coherent gain per element); the GPU kernel uses the same levels.
pub const LEVELS: usize = 512;
/// Every [`COARSE`]-th level is scanned first; the best one's neighbours within one coarse
/// step are then scanned (`LEVELS / COARSE + 2 (COARSE − 1)` levels per element).
pub const COARSE: usize = 16;

impl Amplitude {
    /// The law of `min`, `phase_rad` and `steepness`; a law that is 1 at every phase
    /// (β_min = 1, or α = 0) is [`Amplitude::Ideal`], so it reproduces the ideal model bit
    /// for bit.
    pub fn practical(min: f64, phase_rad: f64, steepness: f64) -> Amplitude {
        if min >= 1.0 || steepness == 0.0 {
            return Amplitude::Ideal;
        }
        Amplitude::Practical(Practical {
            min,
            phase_rad,
            steepness,
        })
    }

    /// The law of `scenario`'s elements, with [`PRACTICAL_DEFAULTS`] for the parameters it
    /// leaves out.
    pub fn of(scenario: &Scenario) -> Amplitude {
        match scenario.irs_amplitude {
            IrsAmplitude::Ideal => Amplitude::Ideal,
            IrsAmplitude::Practical => {
                let (min, phase, steepness) = PRACTICAL_DEFAULTS;
                Amplitude::practical(
                    scenario.irs_amplitude_min.unwrap_or(min),
                    scenario.irs_amplitude_phase_rad.unwrap_or(phase),
                    scenario.irs_amplitude_steepness.unwrap_or(steepness),
                )
            }
        }
    }

    /// Whether every element reflects with unit amplitude.
    pub fn is_ideal(&self) -> bool {
        matches!(self, Amplitude::Ideal)
    }

    /// β(θ): 1 in the ideal model.
    pub fn beta(&self, theta: f64) -> f64 {
        match self {
            Amplitude::Ideal => 1.0,
            Amplitude::Practical(p) => p.beta(theta),
        }
    }

    /// β(θ) e^{jθ}, the reflection coefficient of an element at phase shift θ (e^{jθ} from
    /// [`phasor::unit_phasor`], the same bits as each entry of [`Amplitude::reflections`]).
    pub fn reflect(&self, theta: f64) -> Complex64 {
        self.scaled(theta, phasor::unit_phasor(theta), 0.0)
    }

    /// [`Amplitude::reflect`] of every phase of `theta`, in order.
    pub fn reflections(&self, theta: &[f64]) -> Vec<Complex64> {
        self.all_scaled(theta, 0.0)
    }

    /// [`Amplitude::reflect`] with an amplitude of 0 (β_min = 0 at the dip) raised to the
    /// smallest positive one, so that the phase can be read back from the coefficient: what
    /// the phase solvers iterate on.
    pub fn reflect_readable(&self, theta: f64) -> Complex64 {
        self.scaled(theta, phasor::unit_phasor(theta), f64::MIN_POSITIVE)
    }

    /// [`Amplitude::reflect_readable`] of every phase of `theta`, in order.
    pub fn reflections_readable(&self, theta: &[f64]) -> Vec<Complex64> {
        self.all_scaled(theta, f64::MIN_POSITIVE)
    }

    /// max(β(θ), `floor`) · `unit` for the phasor `unit` = e^{jθ} (times 1, exactly, under
    /// the ideal law).
    fn scaled(&self, theta: f64, unit: Complex64, floor: f64) -> Complex64 {
        match self {
            Amplitude::Ideal => unit,
            Amplitude::Practical(p) => unit * p.beta(theta).max(floor),
        }
    }

    fn all_scaled(&self, theta: &[f64], floor: f64) -> Vec<Complex64> {
        let mut out = phasor::unit_phasors(theta);
        if !self.is_ideal() {
            for (z, &t) in out.iter_mut().zip(theta) {
                *z = self.scaled(t, *z, floor);
            }
        }
        out
    }

    /// The reflection coefficients of the [`LEVELS`] levels θ_l = 2π l / LEVELS (ideal:
    /// on the unit circle), by [`Amplitude::reflect_readable`].
    pub fn levels(&self) -> Vec<Complex64> {
        let step = std::f64::consts::TAU / LEVELS as f64;
        (0..LEVELS)
            .map(|l| self.reflect_readable(l as f64 * step))
            .collect()
    }
}

/// The best of `n` levels by `score`, with its score: every [`COARSE`]-th level, then the
/// best one's neighbours within a coarse step (a higher score wins, the first on a tie). The
/// search of both practical phase steps: the MM surrogate's ([`best_reflection`]) and the
/// element sweeps' exact SINR (`solve::phase`).
pub fn coarse_to_fine(n: usize, score: impl Fn(usize) -> f64) -> (f64, usize) {
    let mut best = (f64::NEG_INFINITY, 0usize);
    for l in (0..n).step_by(COARSE) {
        let s = score(l);
        if s > best.0 {
            best = (s, l);
        }
    }
    let centre = best.1;
    for d in 1..COARSE {
        for l in [(centre + d) % n, (centre + n - d) % n] {
            let s = score(l);
            if s > best.0 {
                best = (s, l);
            }
        }
    }
    best
}

/// The best reflection coefficient for one element of the practical phase update: among
/// `levels` ([`Amplitude::levels`]) and the element's current `keep`, the u that maximizes
/// 2 Re(conj(ω) u) − λ |u|² (the MM surrogate of the slot, docs/model.md). The coarse levels
/// first, then the neighbours of the best; `keep` wins ties, so a step never lowers that
/// score.
pub fn best_reflection(
    levels: &[Complex64],
    omega: Complex64,
    lambda: f64,
    keep: Complex64,
) -> Complex64 {
    let score = |u: Complex64| 2.0 * (omega.re * u.re + omega.im * u.im) - lambda * u.norm_sqr();
    let best = coarse_to_fine(levels.len(), |l| score(levels[l]));
    if best.0 > score(keep) {
        levels[best.1]
    } else {
        keep
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn typical() -> Practical {
        Practical {
            min: 0.2,
            phase_rad: 0.43 * std::f64::consts::PI,
            steepness: 1.6,
        }
    }

    #[test]
    fn beta_spans_min_to_one() {
        // β(φ − π/2) = β_min, β(φ + π/2) = 1 (the formula's extremes), within rounding.
        let p = typical();
        let half_pi = std::f64::consts::FRAC_PI_2;
        assert!((p.beta(p.phase_rad - half_pi) - 0.2).abs() < 1e-12);
        assert!((p.beta(p.phase_rad + half_pi) - 1.0).abs() < 1e-12);
        for i in 0..1000 {
            let b = p.beta(i as f64 * 0.01);
            assert!((0.2..=1.0).contains(&b));
        }
    }

    #[test]
    fn a_flat_law_is_the_ideal_model() {
        assert_eq!(Amplitude::practical(1.0, 1.0, 1.6), Amplitude::Ideal);
        assert_eq!(Amplitude::practical(0.2, 1.0, 0.0), Amplitude::Ideal);
        assert!(!Amplitude::practical(0.2, 1.0, 1.6).is_ideal());
    }

    #[test]
    fn best_reflection_matches_a_scan_of_every_level() {
        // The coarse-then-fine search against all LEVELS levels, on random ω and λ over
        // four decades: the chosen score within 1e-9 relative of the scan's best (the two
        // searches differ only where the surrogate has two far-apart near-equal maxima).
        // Planted bug (fine search skipped): fails.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(9);
        let levels = Amplitude::Practical(typical()).levels();
        let mut misses = 0;
        for _ in 0..2000 {
            let omega = Complex64::from_polar(
                10f64.powf(rng.gen_range(-2.0..2.0)),
                rng.gen_range(0.0..std::f64::consts::TAU),
            );
            let lambda = 10f64.powf(rng.gen_range(-2.0..2.0));
            let score = |u: Complex64| 2.0 * (omega.conj() * u).re - lambda * u.norm_sqr();
            let keep = Complex64::new(0.0, 0.0);
            let ours = score(best_reflection(&levels, omega, lambda, keep));
            let best = levels.iter().map(|&u| score(u)).fold(0.0, f64::max);
            assert!(ours <= best * (1.0 + 1e-12) + 1e-300);
            if ours < best - 1e-9 * best.abs() {
                misses += 1;
            }
        }
        assert_eq!(misses, 0, "coarse search missed the best level");
    }
}
