//! One slot's active-IRS update (docs/model.md, "Active IRS", its per-slot update): the
//! reflection coefficients u (amplitudes and phases) that maximize the served device's SINR
//! with |u_m| ≤ a_max and the output-power budget Σ_m w_m |u_m|² ≤ P_A.
//!
//! Dinkelbach with a minorize-maximize step. At the iterate u_t with ratio η = R(u_t), the
//! numerator |s_k(u)|² is minorized by its tangent 2 Re(s_k(u_t)* s_k(u)) − |s_k(u_t)|², the
//! jamming Σ_j |s_j(u)|² majorized by its tangent plus λ ‖u − u_t‖² (λ ≥ λ_max of the
//! jammers' Gram matrix), and the IRS noise Σ_m ν_m |u_m|² is kept as it is: diagonal. The
//! surrogate f − η g is then separable, Σ_m 2 Re(ω_m* u_m) − α_m |u_m|² with
//! ω_m = s_k(u_t) x̄_{k,m} − η (γ_m − λ u_{t,m}), γ = Σ_j x̄_j s_j(u_t) and α_m = η (λ + ν_m),
//! and with the budget's multiplier μ each element's best is
//! u_m = ω_m / (α_m + μ w_m), its modulus clipped at a_max. The budget's left side falls as μ
//! grows, so a bisection finds the μ that meets it (μ = 0 where the budget does not bind).
//! The surrogate equals f − η g = 0 at u_t and lies below it elsewhere, so R(u_{t+1}) ≥ η:
//! the ratio never falls, and every iterate is feasible.

use num_complex::Complex64;

use super::mm_slot::{MIN_CURVATURE, Spectrum};
use crate::model::Links;
use crate::model::active::{ActiveIrs, weighted_power};
use crate::model::channel::{Source, combine};

/// The relative margin on λ_max, so that rounding in its eigendecomposition cannot make the
/// jamming's bound fall below the jamming.
const LAMBDA_MARGIN: f64 = 1e-9;
/// Most steps of the search for the budget's multiplier.
const BISECTION_STEPS: usize = 100;
/// The search for the budget's multiplier stops once the output fills the budget to within
/// this fraction of it (from below).
const BUDGET_FILL: f64 = 1e-13;

/// One slot's problem in W: s_k(u) = c_k + Σ_m x_{k,m} u_m (the device's channel at 1 W), each
/// s_j(u) = c_j + Σ_m x_{j,m} u_m (jammer j's, times √P_j), the IRS noise's weights
/// ν_m = σ_v² |g_m|² and the budget's weights w_m.
#[derive(Clone, Debug)]
pub struct ActiveSlot<'a> {
    links: &'a Links,
    c_k: Complex64,
    x_k: Vec<Complex64>,
    c_j: Vec<Complex64>,
    x_j: Vec<Vec<Complex64>>,
    noise_weight: Vec<f64>,
    budget_weight: Vec<f64>,
    budget_w: f64,
    gain_max: f64,
    /// λ ≥ λ_max(Σ_j x̄_j x_jᵀ).
    lambda: f64,
}

/// The result of [`ActiveSlot::optimize`].
#[derive(Clone, Debug, PartialEq)]
pub struct ActiveOutcome {
    /// The reflection coefficients u_m = a_m e^{jθ_m}.
    pub reflections: Vec<Complex64>,
    /// The SINR per watt of device power at `reflections`.
    pub ratio: f64,
    /// The ratio after each step (the start first): never decreasing.
    pub trace: Vec<f64>,
}

impl<'a> ActiveSlot<'a> {
    /// The slot of device `device` served at `power_w` with the UAV at `position`.
    pub fn new(
        links: &'a Links,
        irs: &ActiveIrs,
        position: &[f64; 3],
        device: usize,
        power_w: f64,
    ) -> ActiveSlot<'a> {
        let m = links.elements();
        let mut g = vec![Complex64::new(0.0, 0.0); m];
        links.irs_uav(position, &mut g);
        let cascade = |source: Source, scale: f64| {
            let mut x = vec![Complex64::new(0.0, 0.0); m];
            links.cascade(source, &g, &mut x);
            x.iter_mut().for_each(|x| *x *= scale);
            x
        };
        let source = Source::Device(device);
        let x_k = cascade(source, 1.0);
        let x_j: Vec<Vec<Complex64>> = links
            .jammer_sources()
            .zip(&links.jammer_power_w)
            .map(|(j, p)| cascade(j, p.sqrt()))
            .collect();
        let lambda = Spectrum::of(&x_k, &x_j)
            .alpha
            .first()
            .copied()
            .unwrap_or(0.0)
            * (1.0 + LAMBDA_MARGIN);
        ActiveSlot {
            links,
            c_k: links.direct(source, position),
            c_j: links
                .jammer_sources()
                .zip(&links.jammer_power_w)
                .map(|(j, p)| links.direct(j, position) * p.sqrt())
                .collect(),
            x_k,
            x_j,
            noise_weight: irs.noise_weights(&g),
            budget_weight: irs.budget_weights(links, device, power_w),
            budget_w: irs.budget_w,
            gain_max: irs.gain_max,
            lambda,
        }
    }

    /// The SINR per watt of device power at the reflection coefficients `u`:
    /// |s_k|² / (Σ_j |s_j|² + σ_v² Σ_m |g_m u_m|² + σ²).
    pub fn ratio(&self, u: &[Complex64]) -> f64 {
        let s_j: Vec<Complex64> = self
            .c_j
            .iter()
            .zip(&self.x_j)
            .map(|(c, x)| combine(*c, x, u))
            .collect();
        self.ratio_of(combine(self.c_k, &self.x_k, u), &s_j, u)
    }

    /// The ratio from the amplitudes s_k and s_j at `u`: the link model's denominator with
    /// the elements' noise Σ_m ν_m |u_m|².
    fn ratio_of(&self, s_k: Complex64, s_j: &[Complex64], u: &[Complex64]) -> f64 {
        let jamming: f64 = s_j.iter().map(|s| s.norm_sqr()).sum();
        let irs_noise = weighted_power(&self.noise_weight, u);
        s_k.norm_sqr() / self.links.interference_amplified_w(jamming, irs_noise)
    }

    /// The amplifier's output power at `u`, in W.
    pub fn output_power_w(&self, u: &[Complex64]) -> f64 {
        ActiveIrs::output_power_w(&self.budget_weight, u)
    }

    /// `u` made feasible: each modulus clipped at a_max, then all scaled down together if the
    /// budget is exceeded.
    pub fn feasible(&self, u: &[Complex64]) -> Vec<Complex64> {
        let mut v: Vec<Complex64> = u
            .iter()
            .map(|u| {
                let r = u.norm();
                if r > self.gain_max {
                    u * (self.gain_max / r)
                } else {
                    *u
                }
            })
            .collect();
        let out = self.output_power_w(&v);
        if out > self.budget_w {
            // Scaled a little below the budget, so that rounding cannot leave it above.
            let scale = (self.budget_w / out).sqrt() * (1.0 - 1e-12);
            v.iter_mut().for_each(|u| *u *= scale);
        }
        v
    }

    /// One Dinkelbach-MM step from the feasible `u`: the surrogate's maximizer.
    pub fn step(&self, u: &[Complex64]) -> Vec<Complex64> {
        self.step_with(u, 1.0)
    }

    /// The step with the curvature `scale` λ, `scale` in (0, 1]: at 1 the MM step, which
    /// never lowers the ratio; below 1 a longer step, which may.
    fn step_with(&self, u: &[Complex64], scale: f64) -> Vec<Complex64> {
        let lambda = scale * self.lambda;
        let s_k = combine(self.c_k, &self.x_k, u);
        let s_j: Vec<Complex64> = self
            .c_j
            .iter()
            .zip(&self.x_j)
            .map(|(c, x)| combine(*c, x, u))
            .collect();
        let eta = self.ratio_of(s_k, &s_j, u);
        let omega: Vec<Complex64> = (0..u.len())
            .map(|m| {
                let gamma: Complex64 = self
                    .x_j
                    .iter()
                    .zip(&s_j)
                    .map(|(x, s)| x[m].conj() * s)
                    .sum();
                s_k * self.x_k[m].conj() - eta * (gamma - lambda * u[m])
            })
            .collect();
        let alpha: Vec<f64> = self
            .noise_weight
            .iter()
            .map(|v| eta * (lambda + v))
            .collect();
        let at = |mu: f64| -> Vec<Complex64> {
            omega
                .iter()
                .zip(&alpha)
                .zip(&self.budget_weight)
                .map(|((w, a), b)| {
                    let r = w.norm();
                    if r == 0.0 {
                        return Complex64::new(0.0, 0.0);
                    }
                    let d = a + mu * b;
                    let modulus = if d > 0.0 {
                        (r / d).min(self.gain_max)
                    } else {
                        self.gain_max
                    };
                    w * (modulus / r)
                })
                .collect()
        };
        let free = at(0.0);
        if self.output_power_w(&free) <= self.budget_w {
            return free;
        }
        // Above the budget at μ = 0: μ_hi = √(Σ |ω_m|² / w_m / P_A) meets it, since there each
        // |u_m|² ≤ |ω_m|² / (μ w_m)².
        let spare: f64 = omega
            .iter()
            .zip(&self.budget_weight)
            .map(|(w, b)| w.norm_sqr() / b)
            .sum();
        // The Illinois variant of regula falsi on B(μ) − P_A, bracketed by [lo, hi] with hi
        // always within the budget: superlinear where B is smooth, and a bisection step
        // wherever the secant leaves the bracket.
        let excess = |mu: f64| self.output_power_w(&at(mu)) - self.budget_w;
        let (mut lo, mut hi) = (0.0, (spare / self.budget_w).sqrt());
        let (mut f_lo, mut f_hi) = (excess(lo), excess(hi));
        let mut kept = 0i8; // which end the last two steps kept: -1 lo moved, 1 hi moved
        for _ in 0..BISECTION_STEPS {
            if f_hi >= -BUDGET_FILL * self.budget_w {
                break; // within the budget and filling it to 1e-13
            }
            let secant = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
            let mid = if secant > lo && secant < hi {
                secant
            } else {
                0.5 * (lo + hi)
            };
            if mid <= lo || mid >= hi {
                break;
            }
            let f = excess(mid);
            if f <= 0.0 {
                (hi, f_hi) = (mid, f);
                if kept == 1 {
                    f_lo *= 0.5;
                }
                kept = 1;
            } else {
                (lo, f_lo) = (mid, f);
                if kept == -1 {
                    f_hi *= 0.5;
                }
                kept = -1;
            }
        }
        self.feasible(&at(hi))
    }

    /// Dinkelbach-MM from `init` (made [feasible](ActiveSlot::feasible)) with an adaptive
    /// curvature, as the passive kernel's `adaptive` method: each step uses `scale` λ,
    /// `scale` starting at 1 (the MM step); a step that does not lower the ratio is taken and
    /// halves `scale` (down to [`MIN_CURVATURE`]), one that would is not taken and quadruples
    /// it (up to 1, where no step lowers the ratio). Stops when a taken step raises the ratio
    /// by at most `tolerance`, relative, when the MM step itself cannot raise it, or after
    /// `max_steps` steps, rejected ones included.
    pub fn optimize(&self, init: &[Complex64], max_steps: usize, tolerance: f64) -> ActiveOutcome {
        let mut u = self.feasible(init);
        let mut ratio = self.ratio(&u);
        let mut trace = vec![ratio];
        let mut scale: f64 = 1.0;
        for _ in 0..max_steps {
            let next = self.step_with(&u, scale);
            let r = self.ratio(&next);
            if r < ratio || r.is_nan() {
                if scale >= 1.0 {
                    break; // rounding at the optimum: keep the better point
                }
                scale = (scale * 4.0).min(1.0);
                continue;
            }
            let gain = r - ratio;
            (u, ratio) = (next, r);
            trace.push(ratio);
            scale = (scale * 0.5).max(MIN_CURVATURE);
            if gain <= tolerance * ratio {
                break;
            }
        }
        ActiveOutcome {
            reflections: u,
            ratio,
            trace,
        }
    }
}
