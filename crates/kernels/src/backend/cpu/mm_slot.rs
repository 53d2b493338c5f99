//! The primitives of one slot's phase problem that plain MM and the family search share:
//! the slot in the σ-scaled frame (`Slot`), its amplitudes and closed-form MM update, the
//! jamming spectrum that gives λ_max(Φ) ([`Spectrum`]), and the adaptive curvature
//! ([`Curvature`]).

use num_complex::Complex64;

use crate::backend::kernels::{PhaseMethod, PhaseTask};
use crate::model::Links;
use crate::model::amplitude::{Amplitude, best_reflection};
use crate::model::channel::Source;
use crate::model::link::interference;

/// The curvature factor of [`PhaseMethod::Adaptive`] (the shader's `SlotState::curvature`):
/// the step uses `scale · λ_max`, starting from 1, the MM step, which never lowers the SINR.
/// After a step that raises the SINR the factor halves (down to [`MIN_CURVATURE`]); a step
/// that would lower it is not taken and the factor quadruples (up to 1). Plain MM keeps 1.
#[derive(Clone, Copy, Debug)]
pub struct Curvature {
    /// The factor in [[`MIN_CURVATURE`], 1].
    pub scale: f64,
    adaptive: bool,
}

/// The smallest curvature factor.
pub const MIN_CURVATURE: f64 = 1.0 / 64.0;

impl Curvature {
    /// The factor a slot starts with: 1, the MM step.
    pub fn new(method: PhaseMethod) -> Curvature {
        Curvature {
            scale: 1.0,
            adaptive: method == PhaseMethod::Adaptive,
        }
    }

    /// Judges a step by whether it `improved` the SINR (did not lower it); returns whether to
    /// take it, and adapts the factor.
    pub fn judge(&mut self, improved: bool) -> bool {
        if self.adaptive {
            self.scale = if improved {
                (self.scale * 0.5).max(MIN_CURVATURE)
            } else {
                (self.scale * 4.0).min(1.0)
            };
        }
        improved
    }
}

/// The jamming side of Φ = Σ_j x̄_j x_jᵀ − η x̄_k x_kᵀ, which has rank at most 1 + J, in
/// the form its largest eigenvalue needs for any η (docs/model.md, "Several jammers"):
/// the eigenvalues α_1 ≥ … ≥ α_J of A = Σ_j x̄_j x_jᵀ (those of the J × J Gram matrix
/// G_ab = x_aᵀ x̄_b), the weights w_i = |u_iᴴ x̄_k|² of the device's cascade on A's unit
/// eigenvectors u_i, and the rest ‖x_k‖² − Σ w_i outside their span. Built once per slot in
/// O(J² M); then λ_max(Φ) is the largest root of the secular equation
/// 1 + η (Σ_i w_i / (λ − α_i) + rest / λ) = 0, which lies in [max(α_2, 0), α_1].
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrum {
    /// α_i, largest first.
    pub alpha: Vec<f64>,
    /// w_i, in the order of `alpha`.
    pub weight: Vec<f64>,
    /// ‖x_k‖² − Σ_i w_i (clamped at 0).
    pub rest: f64,
}

impl Spectrum {
    /// The spectrum of the jammer cascades `x_j[j]` (M entries each) and the device's `x_k`.
    pub fn of(x_k: &[Complex64], x_j: &[Vec<Complex64>]) -> Spectrum {
        let jammers = x_j.len();
        let norm_k: f64 = x_k.iter().map(|x| x.norm_sqr()).sum();
        let dot = |a: &[Complex64], b: &[Complex64]| -> Complex64 {
            a.iter().zip(b).map(|(x, y)| x * y.conj()).sum()
        };
        if let [x] = x_j {
            return Spectrum::one_jammer(dot(x, x).re, dot(x, x_k), norm_k);
        }
        let gram =
            nalgebra::DMatrix::<Complex64>::from_fn(jammers, jammers, |a, b| dot(&x_j[a], &x_j[b]));
        let cross = nalgebra::DVector::<Complex64>::from_fn(jammers, |a, _| dot(&x_j[a], x_k));
        Spectrum::from_gram(&gram, &cross, norm_k)
    }

    /// The spectrum from the Gram entries G_ab = x_aᵀ x̄_b, c_a = x_aᵀ x̄_k and ‖x_k‖².
    pub fn from_gram(
        gram: &nalgebra::DMatrix<Complex64>,
        cross: &nalgebra::DVector<Complex64>,
        norm_k: f64,
    ) -> Spectrum {
        if gram.nrows() == 1 {
            return Spectrum::one_jammer(gram[(0, 0)].re, cross[0], norm_k);
        }
        Spectrum::from_eigen(gram, cross, norm_k)
    }

    /// The spectrum of one jammer, in closed form: A = x̄_j x_jᵀ has the one eigenvalue
    /// α = ‖x_j‖² (`gram`), and w = |x_jᵀ x̄_k|² / α (`cross` = x_jᵀ x̄_k).
    fn one_jammer(gram: f64, cross: Complex64, norm_k: f64) -> Spectrum {
        let (alpha, weight) = if gram > 0.0 {
            (gram, cross.norm_sqr() / gram)
        } else {
            (0.0, 0.0) // no jamming cascade (or NaN): no direction of A
        };
        Spectrum {
            alpha: vec![alpha],
            weight: vec![weight],
            rest: (norm_k - weight).max(0.0),
        }
    }

    /// [`Spectrum::from_gram`] through the eigendecomposition of the Gram matrix.
    fn from_eigen(
        gram: &nalgebra::DMatrix<Complex64>,
        cross: &nalgebra::DVector<Complex64>,
        norm_k: f64,
    ) -> Spectrum {
        let eigen = gram.clone().symmetric_eigen();
        // Eigenvalues within rounding of zero (jammers whose cascades are parallel, or
        // M < J) carry no direction of A: zero, with no weight.
        let top = eigen.eigenvalues.iter().cloned().fold(0.0, f64::max);
        let floor = 1e-12 * top;
        let mut pairs: Vec<(f64, f64)> = (0..gram.nrows())
            .map(|i| {
                let alpha = eigen.eigenvalues[i];
                if alpha.is_nan() || alpha <= floor {
                    return (0.0, 0.0);
                }
                let v = eigen.eigenvectors.column(i);
                // u_i = W v_i / √α_i, so u_iᴴ x̄_k = v_iᴴ c / √α_i.
                let z: Complex64 = v.iter().zip(cross.iter()).map(|(v, c)| v.conj() * c).sum();
                (alpha, z.norm_sqr() / alpha)
            })
            .collect();
        pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
        let spent: f64 = pairs.iter().map(|p| p.1).sum();
        Spectrum {
            alpha: pairs.iter().map(|p| p.0).collect(),
            weight: pairs.iter().map(|p| p.1).collect(),
            rest: (norm_k - spent).max(0.0),
        }
    }

    /// λ_max(Σ_j x̄_j x_jᵀ − η x̄_k x_kᵀ), or an upper bound within rounding of it (which
    /// keeps MM's majorization): for one jammer the closed form of the 2 × 2 problem,
    /// ½τ + √(¼τ² + η α_1 rest) with τ = α_1 − η ‖x_k‖² (docs/model.md, "Phases"); for
    /// several, bisection of the secular equation, returning the upper end of the bracket.
    pub fn lambda_max(&self, eta: f64) -> f64 {
        let top = self.alpha.first().copied().unwrap_or(0.0);
        if top.is_nan() || top <= 0.0 {
            return 0.0;
        }
        if self.alpha.len() == 1 {
            let norm_k = self.weight[0] + self.rest;
            let trace = top - eta * norm_k;
            return 0.5 * trace + (0.25 * trace * trace + eta * top * self.rest).sqrt();
        }
        if self.weight[0].is_nan() || self.weight[0] <= 0.0 {
            return top; // the device is blind to A's top direction, an eigenvector of Φ
        }
        let secular = |l: f64| {
            let poles: f64 = self
                .alpha
                .iter()
                .zip(&self.weight)
                .map(|(a, w)| w / (l - a))
                .sum();
            1.0 + eta * (poles + self.rest / l)
        };
        let (mut lo, mut hi) = (self.alpha[1].max(0.0), top);
        for _ in 0..128 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if secular(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        hi
    }
}

/// One slot's problem in the σ-scaled frame: the device's direct link and cascades, and each
/// jammer's, times √p_j. The iterate holds each element's reflection coefficient
/// v_i = β(θ_i) e^{jθ_i}: on the unit circle under the ideal model, else one of `levels`.
pub(super) struct Slot {
    pub(super) c_k: Complex64,
    pub(super) c_j: Vec<Complex64>,
    pub(super) x_k: Vec<Complex64>,
    pub(super) x_j: Vec<Vec<Complex64>>,
    /// The practical model's levels ([`Links::levels`]); empty under the ideal model.
    pub(super) levels: Vec<Complex64>,
    amplitude: Amplitude,
}

impl Slot {
    pub(super) fn of(links: &Links, task: &PhaseTask) -> Slot {
        let m = links.elements();
        let sigma = links.noise_floor_w().sqrt();
        let source = Source::Device(task.device);
        let jam = |j: usize| links.jammer_power_w[j].sqrt() / sigma;
        let mut h_ru = vec![Complex64::new(0.0, 0.0); m];
        links.irs_uav(&task.position, &mut h_ru);
        let mut x_k = vec![Complex64::new(0.0, 0.0); m];
        links.cascade(source, &h_ru, &mut x_k);
        x_k.iter_mut().for_each(|x| *x /= sigma);
        let x_j = (0..links.jammer_count())
            .map(|j| {
                let mut x = vec![Complex64::new(0.0, 0.0); m];
                links.cascade(Source::Jammer(j), &h_ru, &mut x);
                x.iter_mut().for_each(|x| *x *= jam(j));
                x
            })
            .collect();
        Slot {
            c_k: links.direct(source, &task.position) / sigma,
            c_j: (0..links.jammer_count())
                .map(|j| links.direct(Source::Jammer(j), &task.position) * jam(j))
                .collect(),
            x_k,
            x_j,
            levels: links.levels.clone(),
            amplitude: links.amplitude,
        }
    }

    /// Whether the elements reflect with unit amplitude (the closed-form update applies).
    pub(super) fn is_ideal(&self) -> bool {
        self.levels.is_empty()
    }

    /// The iterate of the phases `theta`: v_i = β(θ_i) e^{jθ_i}, with an amplitude of 0
    /// raised to the smallest positive one so that the phase reads back from v.
    pub(super) fn iterate_of(&self, theta: &[f64]) -> Vec<Complex64> {
        self.amplitude.reflections_readable(theta)
    }

    /// s_k and every s_j at the iterate v; for one jammer the vectorized sums
    /// ([`one_jammer::sums`](super::one_jammer::sums)) that the MM step's result shares.
    pub(super) fn amplitudes(&self, v: &[Complex64], s_j: &mut [Complex64]) -> Complex64 {
        if let [x_j] = self.x_j.as_slice() {
            let (a_k, a_j) = super::one_jammer::sums(&self.x_k, x_j, v);
            s_j[0] = self.c_j[0] + a_j;
            return self.c_k + a_k;
        }
        for ((s, c), x) in s_j.iter_mut().zip(&self.c_j).zip(&self.x_j) {
            *s = c + x.iter().zip(v).map(|(x, v)| x * v).sum::<Complex64>();
        }
        self.c_k
            + self
                .x_k
                .iter()
                .zip(v)
                .map(|(x, v)| x * v)
                .sum::<Complex64>()
    }

    /// The MM update from `v` (amplitudes `s_k`, `s_j`) at Dinkelbach weight `eta` and
    /// curvature `lambda`, with ω = λ v + η x̄_k s_k − Σ_j x̄_j s_j: under the ideal model
    /// the closed form next_i = e^{j arg ω_i} (an element with ω_i = 0 keeps its phase);
    /// under the practical one the level that maximizes 2 Re(conj(ω_i) u) − λ|u|²
    /// ([`best_reflection`]).
    pub(super) fn mm_update(
        &self,
        v: &[Complex64],
        s_k: Complex64,
        s_j: &[Complex64],
        eta: f64,
        lambda: f64,
        next: &mut [Complex64],
    ) {
        let b_k = eta * s_k;
        for (i, out) in next.iter_mut().enumerate() {
            let mut omega = lambda * v[i] + self.x_k[i].conj() * b_k;
            for (x, s) in self.x_j.iter().zip(s_j) {
                omega -= x[i].conj() * s;
            }
            *out = self.element(omega, lambda, v[i]);
        }
    }

    /// One element's update from ω: see [`Slot::mm_update`].
    #[inline]
    fn element(&self, omega: Complex64, lambda: f64, keep: Complex64) -> Complex64 {
        if self.levels.is_empty() {
            unit_or(omega, keep)
        } else {
            best_reflection(&self.levels, omega, lambda, keep)
        }
    }

    /// One MM step and the amplitudes of its result: [`Slot::mm_update`] into `next`, then
    /// s_j of `next` into `next_j`; returns s_k of `next`. For one jammer under the ideal
    /// model (the presets), [`one_jammer::step`](super::one_jammer::step): the update
    /// vectorized, with 1/|ω| formed once per element, and the same sums as
    /// [`Slot::amplitudes`], so the same bits as the two calls.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn mm_step(
        &self,
        v: &[Complex64],
        s_k: Complex64,
        s_j: &[Complex64],
        eta: f64,
        lambda: f64,
        next: &mut [Complex64],
        next_j: &mut [Complex64],
    ) -> Complex64 {
        let ([x_j], true) = (self.x_j.as_slice(), self.is_ideal()) else {
            self.mm_update(v, s_k, s_j, eta, lambda, next);
            return self.amplitudes(next, next_j);
        };
        let b = [eta * s_k, s_j[0]];
        let (a_k, a_j) = super::one_jammer::step(&self.x_k, x_j, v, b, lambda, next);
        next_j[0] = self.c_j[0] + a_j;
        self.c_k + a_k
    }

    /// The start iterate: co-phasing every cascade with the direct link, optimal without a
    /// jammer under the ideal model: v_i = e^{j(arg c_k − arg x_k,i)} =
    /// (c_k/|c_k|)·(x̄_k,i/|x_k,i|), no trigonometry; under the practical model, times the
    /// amplitude β of that phase.
    pub(super) fn co_phased(&self) -> Vec<Complex64> {
        let unit_c = self.c_k / self.c_k.norm();
        let unit = self.x_k.iter().map(|x| {
            let r = x.norm_sqr().sqrt();
            if r > 0.0 {
                unit_c * x.conj() / r
            } else {
                unit_c
            }
        });
        if self.is_ideal() {
            return unit.collect();
        }
        unit.map(|u| self.amplitude.reflect_readable(u.arg()))
            .collect()
    }
}

/// e^{j arg ω}: `omega` over its modulus, or `keep` where ω = 0 (the MM update's rule for an
/// element with no gradient).
fn unit_or(omega: Complex64, keep: Complex64) -> Complex64 {
    let r = omega.norm_sqr().sqrt();
    if r > 0.0 { omega / r } else { keep }
}

/// The SINR per watt of device power, |s_k|² / (Σ_j |s_j|² + 1), in the σ-scaled frame.
pub(super) fn ratio_of(s_k: Complex64, s_j: &[Complex64]) -> f64 {
    s_k.norm_sqr() / interference(s_j.iter().map(|s| s.norm_sqr()).sum::<f64>(), 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One jammer's closed form against the eigendecomposition (a 1 × 1 Hermitian matrix:
    /// the same α, w within 1e-15 of their value), and a zero cascade.
    #[test]
    fn the_one_jammer_spectrum_is_the_eigen_one() {
        let (links, positions) = crate::backend::workload::workload(150, 8);
        for task in crate::backend::workload::phase_tasks(&links, &positions) {
            let slot = Slot::of(&links, &task);
            let gram = nalgebra::DMatrix::from_element(
                1,
                1,
                slot.x_j[0].iter().map(|x| x * x.conj()).sum::<Complex64>(),
            );
            let cross = nalgebra::DVector::from_element(
                1,
                slot.x_j[0]
                    .iter()
                    .zip(&slot.x_k)
                    .map(|(x, y)| x * y.conj())
                    .sum::<Complex64>(),
            );
            let norm_k: f64 = slot.x_k.iter().map(|x| x.norm_sqr()).sum();
            let (one, eigen) = (
                Spectrum::from_gram(&gram, &cross, norm_k),
                Spectrum::from_eigen(&gram, &cross, norm_k),
            );
            assert!((one.alpha[0] - eigen.alpha[0]).abs() <= 1e-15 * eigen.alpha[0]);
            assert!((one.weight[0] - eigen.weight[0]).abs() <= 1e-15 * eigen.weight[0]);
            assert!((one.rest - eigen.rest).abs() <= 1e-12 * norm_k);
            assert_eq!(Spectrum::of(&slot.x_k, &slot.x_j), one);
            let zero = nalgebra::DMatrix::from_element(1, 1, Complex64::new(0.0, 0.0));
            assert_eq!(
                Spectrum::from_gram(&zero, &cross, norm_k),
                Spectrum::from_eigen(&zero, &cross, norm_k)
            );
        }
    }
}
