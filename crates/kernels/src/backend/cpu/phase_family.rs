//! [`PhaseMethod::Family`]: Gauss–Newton over the stationary family of one slot's phase
//! problem (docs/model.md, "The family search"); the f64 twin of `iterate_family` and
//! `iterate_family_resident` in `crates/kernels/shaders/phase_family/`.
//!
//! At a maximum of the SINR R = |s_k|² / (Σ_j |s_j|² + 1) over unit-modulus v, every element
//! is aligned with its gradient, v_i ∥ x̄_k,i s_k − R Σ_j x̄_j,i s_j. Factoring out s_k gives
//! every stationary point the form v_i = e^{jφ} u_i(t) with
//! u_i(t) = normalize(x̄_k,i − Σ_j t_j x̄_j,i), t_j = R s_j / s_k and φ = arg s_k: 2J + 1
//! real parameters p = (Re t_1, Im t_1, …, Re t_J, Im t_J, φ) whatever M is. The search
//! climbs R over p. Each iteration evaluates one family point with the Jacobian of every
//! amplitude in p (one O(J² M) pass), linearizes the amplitudes and maximizes the ratio of
//! the linearized quadratics exactly (a generalized eigenproblem of size 2J + 2). The step
//! is damped by Levenberg–Marquardt in the model's own metric, and taken only if the exact
//! ratio rises, so the iterates are monotone and unit-modulus.
//!
//! The damping metric matters. The jammer null is a thin ridge in p. A diagonal damping
//! holds back the ridge's direction, which is mostly φ, in proportion to |c_j|², and the
//! search then crawls along the ridge as plain MM does.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::mm_slot::{Curvature, Slot, Spectrum, ratio_of};
use super::one_jammer;
use crate::backend::kernels::{PhaseMethod, PhaseSettings};
use crate::model::link::interference;

/// Most jammers the per-element scratch arrays hold (the scenario's limit).
const MOST_JAMMERS: usize = crate::scenario::MAX_JAMMERS;

/// One family point: v, every amplitude (device first, then each jammer), their Jacobian in
/// p, and the ratio.
struct Point {
    v: Vec<Complex64>,
    amps: Vec<Complex64>,
    jac: Vec<Vec<Complex64>>,
    ratio: f64,
}

impl Point {
    /// The family point at `p`. With g_i = x̄_k,i − Σ_j t_j x̄_j,i and u_i = g_i/|g_i|,
    /// ∂u_i/∂Re t_j = −i u_i Im(ū_i x̄_j,i)/|g_i| and ∂u_i/∂Im t_j = −i u_i Re(ū_i x̄_j,i)/|g_i|;
    /// ∂v/∂φ = i v.
    fn at(slot: &Slot, p: &[f64]) -> Point {
        match slot.x_j.as_slice() {
            [x_j] => Point::at_one_jammer(slot, x_j, p),
            _ => Point::at_any(slot, p),
        }
    }

    /// [`Point::at`] for any number of jammers.
    fn at_any(slot: &Slot, p: &[f64]) -> Point {
        let jammers = slot.x_j.len();
        let d = 2 * jammers + 1;
        let rot = Complex64::from_polar(1.0, p[d - 1]);
        let zero = Complex64::new(0.0, 0.0);
        let i_unit = Complex64::new(0.0, 1.0);
        let t: Vec<Complex64> = (0..jammers)
            .map(|j| Complex64::new(p[2 * j], p[2 * j + 1]))
            .collect();
        let direct: Vec<Complex64> = std::iter::once(slot.c_k)
            .chain(slot.c_j.iter().copied())
            .collect();
        let mut amps = direct.clone();
        let mut jac = vec![vec![zero; d]; 1 + jammers];
        let mut v = vec![zero; slot.x_k.len()];
        let mut dv = [zero; 2 * MOST_JAMMERS];
        for (i, vi) in v.iter_mut().enumerate() {
            let mut g = slot.x_k[i].conj();
            for (tj, x) in t.iter().zip(&slot.x_j) {
                g -= tj * x[i].conj();
            }
            let r = g.norm_sqr().sqrt();
            if r > 0.0 {
                let u = g / r;
                *vi = rot * u;
                let base = i_unit * *vi / r;
                for (j, x) in slot.x_j.iter().enumerate() {
                    let w = u.conj() * x[i].conj();
                    dv[2 * j] = -base * w.im;
                    dv[2 * j + 1] = -base * w.re;
                }
            } else {
                // A vanishing gradient: any phase will do, and none moves with p.
                *vi = rot;
                dv = [zero; 2 * MOST_JAMMERS];
            }
            for (q, (amp, row)) in amps.iter_mut().zip(jac.iter_mut()).enumerate() {
                let x = if q == 0 {
                    slot.x_k[i]
                } else {
                    slot.x_j[q - 1][i]
                };
                *amp += x * *vi;
                for (entry, dvk) in row.iter_mut().zip(&dv[..2 * jammers]) {
                    *entry += x * dvk;
                }
            }
        }
        for ((row, amp), c) in jac.iter_mut().zip(&amps).zip(&direct) {
            row[d - 1] = i_unit * (amp - c);
        }
        let ratio = ratio_of(amps[0], &amps[1..]);
        Point {
            v,
            amps,
            jac,
            ratio,
        }
    }

    /// [`Point::at`] for one jammer (the presets), p = (Re t, Im t, φ): the same formulas
    /// with 1/|g_i| formed once per element, vectorized ([`one_jammer::family_point`]).
    fn at_one_jammer(slot: &Slot, x_j: &[Complex64], p: &[f64]) -> Point {
        let i_unit = Complex64::new(0.0, 1.0);
        let rot = Complex64::from_polar(1.0, p[2]);
        let t = Complex64::new(p[0], p[1]);
        let mut v = vec![Complex64::new(0.0, 0.0); slot.x_k.len()];
        let c = [slot.c_k, slot.c_j[0]];
        let acc = one_jammer::family_point(&slot.x_k, x_j, c, t, rot, &mut v);
        let jac = vec![
            vec![acc[2], acc[3], i_unit * (acc[0] - c[0])],
            vec![acc[4], acc[5], i_unit * (acc[1] - c[1])],
        ];
        Point {
            v,
            amps: vec![acc[0], acc[1]],
            jac,
            ratio: ratio_of(acc[0], &acc[1..2]),
        }
    }

    /// The Gauss–Newton step from this point with damping `mu`: with z = (1, Δp) and each
    /// amplitude linearized as A_q z, the step maximizes |A_k z|² / (1 + Σ_j |A_j z|² +
    /// μ ΔpᵀMΔp), M the Δp block of every Re(A_qᴴA_q) summed. For real z the numerator is
    /// (aᵀz)² + (bᵀz)² with a + ib = A_k, rank two, so with D the denominator's matrix the
    /// best z is D⁻¹(a, b)y, y the top eigenvector of the 2 × 2 matrix (a, b)ᵀD⁻¹(a, b): one
    /// Cholesky factorization of size 2J + 2 (the shader's `family_step`). None if the damped
    /// model has no finite best.
    fn step(&self, mu: f64) -> Option<Vec<f64>> {
        let d = self.jac[0].len();
        let n = d + 1;
        let row = |q: usize, a: usize| {
            if a == 0 {
                self.amps[q]
            } else {
                self.jac[q][a - 1]
            }
        };
        let gram = |q: usize, a: usize, b: usize| (row(q, a).conj() * row(q, b)).re;
        let mut den = DMatrix::<f64>::from_fn(n, n, |a, b| {
            (1..self.amps.len()).map(|q| gram(q, a, b)).sum::<f64>()
        });
        den[(0, 0)] = interference(den[(0, 0)], 1.0);
        let metric = DMatrix::<f64>::from_fn(n, n, |a, b| den[(a, b)] + gram(0, a, b));
        let floor = STEP_FLOOR * (1..n).map(|a| metric[(a, a)]).fold(0.0, f64::max) + 1e-300;
        for a in 1..n {
            for b in 1..n {
                den[(a, b)] += mu * metric[(a, b)];
            }
            den[(a, a)] += floor;
        }
        let cholesky = den.cholesky()?;
        let a = DVector::from_fn(n, |i, _| row(0, i).re);
        let b = DVector::from_fn(n, |i, _| row(0, i).im);
        let (wa, wb) = (cholesky.solve(&a), cholesky.solve(&b));
        let y = top_eigenvector(a.dot(&wa), a.dot(&wb), b.dot(&wb));
        let z = wa * y[0] + wb * y[1];
        let step: Vec<f64> = (1..n).map(|a| z[a] / z[0]).collect();
        step.iter().all(|x| x.is_finite()).then_some(step)
    }
}

/// The damping floor of [`Point::step`], relative to the metric's largest diagonal entry: keeps
/// the damped matrix positive definite where the metric is singular.
const STEP_FLOOR: f64 = 1e-14;

/// The unit eigenvector of the largest eigenvalue of the symmetric [[p, q], [q, r]] (the
/// shader's `top_eigenvector`): of (q, λ − p) and (λ − r, q), both eigenvectors, the longer.
fn top_eigenvector(p: f64, q: f64, r: f64) -> [f64; 2] {
    let half = 0.5 * (p - r);
    let lambda = 0.5 * (p + r) + (half * half + q * q).sqrt();
    let (u, w) = ([q, lambda - p], [lambda - r, q]);
    let norm = |v: [f64; 2]| (v[0] * v[0] + v[1] * v[1]).sqrt();
    let v = if norm(u) >= norm(w) { u } else { w };
    let length = norm(v);
    if length > 0.0 {
        [v[0] / length, v[1] / length]
    } else {
        [1.0, 0.0] // q = 0 and p = r: every vector is one
    }
}

/// The family parameters read off an iterate: t_j = R s_j / s_k, φ = arg s_k (exact at a
/// stationary point, a start anywhere else).
fn parameters(ratio: f64, s_k: Complex64, s_j: &[Complex64]) -> Vec<f64> {
    let mut p: Vec<f64> = s_j
        .iter()
        .flat_map(|s| {
            let t = ratio * s / s_k;
            [t.re, t.im]
        })
        .collect();
    p.push(s_k.arg());
    p
}

/// Damping after a taken step is divided by this, after a refused one multiplied by 4.
const RELAX: f64 = 3.0;
/// The damping a Gauss–Newton track starts with.
const FIRST_DAMPING: f64 = 1e-3;
/// Beyond this damping no step can gain: the track is spent.
const MOST_DAMPING: f64 = 1e12;
/// MM steps before the family track starts. MM's first step from co-phasing gains the most
/// (it turns the array toward the jammer's null); one such step keeps the search at or above
/// plain MM at small caps, where starting the track at once fell 0.07 dB behind at 10
/// iterations (setup (b), M = 2 400), and more steps slow the large arrays.
const WARM_UP: u32 = 1;

/// The best iterate met, with its amplitudes: what the search returns.
struct Best<'a> {
    v: &'a mut [Complex64],
    s_k: Complex64,
    s_j: &'a mut [Complex64],
    ratio: &'a mut f64,
    trace: Option<&'a mut Vec<f64>>,
}

impl Best<'_> {
    /// Keeps `v` (amplitudes `s_k`, `s_j`) if it is better; records the kept ratio of one
    /// more iteration.
    fn offer(&mut self, v: &[Complex64], s_k: Complex64, s_j: &[Complex64], ratio: f64) {
        if ratio > *self.ratio {
            *self.ratio = ratio;
            self.v.copy_from_slice(v);
            self.s_k = s_k;
            self.s_j.copy_from_slice(s_j);
        }
        if let Some(t) = self.trace.as_deref_mut() {
            t.push(*self.ratio);
        }
    }
}

/// A Gauss–Newton track on the family: its parameters, its point, its damping.
struct Track {
    p: Vec<f64>,
    point: Point,
    mu: f64,
}

impl Track {
    /// A track from the family parameters of the best iterate.
    fn from(slot: &Slot, best: &Best) -> Track {
        let p = parameters(*best.ratio, best.s_k, best.s_j);
        Track {
            point: Point::at(slot, &p),
            p,
            mu: FIRST_DAMPING,
        }
    }

    /// One damped step (one family evaluation, or none if the model has no finite best);
    /// returns the gain if the exact ratio rose (the step is then taken).
    fn advance(&mut self, slot: &Slot) -> (bool, Option<f64>) {
        let Some(step) = self.point.step(self.mu) else {
            self.mu *= 4.0;
            return (false, None);
        };
        let mut trial: Vec<f64> = self.p.iter().zip(&step).map(|(a, b)| a + b).collect();
        // φ modulo one turn: a far step in φ is the same point, and the shader's f32 keeps
        // φ's precision only near zero.
        if let Some(phi) = trial.last_mut() {
            *phi -= std::f64::consts::TAU * (*phi / std::f64::consts::TAU).round();
        }
        let next = Point::at(slot, &trial);
        if next.ratio > self.point.ratio {
            let gain = next.ratio - self.point.ratio;
            (self.p, self.point) = (trial, next);
            self.mu = (self.mu / RELAX).max(1e-12);
            (true, Some(gain))
        } else {
            self.mu *= 4.0;
            (true, None)
        }
    }
}

/// Climbs from the iterate `v` (amplitudes `s_k`, `s_j`, ratio `ratio`) for at most
/// `settings.max_iterations` iterations, each one O(J² M) pass; replaces `v`, `s_j` and
/// `ratio` with the best point met, so the ratio never drops. After [`WARM_UP`] MM steps, a
/// Gauss–Newton track on the family starts from the best iterate's parameters and leads:
/// each refused step (the damping then grows) is followed by an adaptive MM step from the
/// best iterate ([`Curvature`]), which carries the search where the family's map is far
/// from linear (small arrays). Stops once a taken Gauss–Newton step at the best iterate, or
/// an MM step after the warm-up, gains less than `settings.tolerance` of the ratio, or once
/// an MM step at full curvature gains nothing.
/// Returns the iterations used; pushes the kept ratio after each onto `trace`.
pub(super) fn search(
    slot: &Slot,
    v: &mut [Complex64],
    s_k: Complex64,
    s_j: &mut [Complex64],
    ratio: &mut f64,
    settings: &PhaseSettings,
    trace: Option<&mut Vec<f64>>,
) -> u32 {
    // R > 0 also means s_k ≠ 0, which the family's parameters divide by.
    if ratio.is_nan() || *ratio <= 0.0 || settings.max_iterations == 0 {
        return 0;
    }
    let spectrum = Spectrum::of(&slot.x_k, &slot.x_j);
    let mut best = Best {
        v,
        s_k,
        s_j,
        ratio,
        trace,
    };
    let mut track: Option<Track> = None;
    let mut iterations = 0;
    let mut curvature = Curvature::new(PhaseMethod::Adaptive);
    let mut next = best.v.to_vec();
    let mut next_j = best.s_j.to_vec();
    while iterations < settings.max_iterations {
        if iterations >= WARM_UP {
            let Some(track) = track.as_mut() else {
                let t = Track::from(slot, &best);
                iterations += 1;
                let point = &t.point;
                best.offer(&point.v, point.amps[0], &point.amps[1..], point.ratio);
                track = Some(t);
                continue;
            };
            if track.mu <= MOST_DAMPING {
                let (evaluated, gain) = track.advance(slot);
                if !evaluated {
                    continue;
                }
                iterations += 1;
                let point = &track.point;
                best.offer(&point.v, point.amps[0], &point.amps[1..], point.ratio);
                let at_best = point.ratio >= *best.ratio;
                match gain {
                    Some(g) if g <= settings.tolerance * point.ratio && at_best => break,
                    Some(_) => continue,
                    None => {}
                }
                if iterations >= settings.max_iterations {
                    break;
                }
            }
        }
        // An adaptive MM step from the best iterate.
        let eta = 1.0 / *best.ratio;
        let lambda = curvature.scale * spectrum.lambda_max(eta);
        let next_k = slot.mm_step(
            best.v,
            best.s_k,
            best.s_j,
            eta,
            lambda,
            &mut next,
            &mut next_j,
        );
        let new_ratio = ratio_of(next_k, &next_j);
        iterations += 1;
        let was_mm = curvature.scale >= 1.0;
        let before = *best.ratio;
        best.offer(&next, next_k, &next_j, new_ratio);
        if !curvature.judge(new_ratio >= before) {
            if was_mm {
                break; // MM itself gains nothing: a fixed point
            }
        } else if new_ratio - before <= settings.tolerance * before && track.is_some() {
            // A small MM gain ends the search only once the track has run: MM's slow tail
            // from a warm start is where the family search is needed.
            break;
        }
    }
    iterations
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one-jammer point against the general one on the paper-a workload's slots, at
    /// family parameters off any stationary point: v within 4e-16 (1/|g| formed once, where
    /// the general form divides twice), the amplitudes and Jacobian within 1e-13 of their
    /// scale (sums of M = 150 terms in a different rounding).
    #[test]
    fn the_one_jammer_point_is_the_general_one() {
        let (links, positions) = crate::backend::workload::workload(150, 8);
        for task in crate::backend::workload::phase_tasks(&links, &positions) {
            let slot = Slot::of(&links, &task);
            for p in [[0.1, -0.3, 0.7], [-2.0, 1.5, -3.0], [0.0, 0.0, 0.0]] {
                let (one, any) = (
                    Point::at_one_jammer(&slot, &slot.x_j[0], &p),
                    Point::at_any(&slot, &p),
                );
                for (a, b) in one.v.iter().zip(&any.v) {
                    assert!((a - b).norm() < 4e-16);
                }
                let scale: f64 = slot
                    .x_k
                    .iter()
                    .chain(&slot.x_j[0])
                    .map(|x| x.norm())
                    .sum::<f64>()
                    * (1.0 + p[0].abs() + p[1].abs());
                let close = |a: Complex64, b: Complex64| (a - b).norm() <= 1e-13 * scale;
                assert!(one.amps.iter().zip(&any.amps).all(|(a, b)| close(*a, *b)));
                for (ra, rb) in one.jac.iter().zip(&any.jac) {
                    assert!(ra.iter().zip(rb).all(|(a, b)| close(*a, *b)));
                }
                assert!((one.ratio - any.ratio).abs() <= 1e-12 * any.ratio);
            }
        }
    }
}
