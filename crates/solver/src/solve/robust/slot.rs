//! One slot of a robust design: the channels of the UAV at one position toward every device
//! and toward every training draw's jammers, the per-draw SINR of a device, and the phase
//! update that maximizes a weighted sum of the draws' rates (docs/model.md, "Robust
//! objectives").
//!
//! With u_i = e^{jθ_i}, y(u) = h_ku + Σ_i b_i u_i the device's channel and, in draw s,
//! I_s(u) = σ² + Σ_j p_j |h_ju^s + Σ_i c^s_{j,i} u_i|² its interference, the slot maximizes
//! F(u) = Σ_s μ_s log(1 + p |y|² / I_s). Each step minorizes every draw's term by
//! log(1 + |Y|²/I) ≥ const + 2 Re(Y0* Y)/I0 − w (|Y|² + I), w = |Y0|² / (I0 (I0 + |Y0|²)),
//! tight at the current point, a concave quadratic 2 Re(ℓᵀu) − u^H Q u in u; the quadratic is
//! majorized by λ‖u − u0‖² with λ ≥ λ_max(Q), and the resulting linear function is maximized
//! on the unit circle in closed form, u_i = e^{−j arg ω_i}. A step tries a smaller λ first
//! and keeps it only if F does not fall; at the bound it always has a step, so F never falls
//! (tested).
//!
//! With b-bit phase shifters or the practical reflection law the phases range over a finite
//! set of levels ([`PhaseSet`]): u_i = β(θ_l) e^{jθ_l}. The surrogate is still separable,
//! Σ_i 2 Re(ω_i u_i) − λ |u_i|² (|u_i| is no longer 1), and each element takes the level that
//! maximizes its term, keeping its own on a tie; the surrogate's maximum over the set is
//! again at least its value at the current point, so F still never falls.

use num_complex::Complex64;
use std::borrow::Cow;
use std::f64::consts::TAU;

use crate::model::Links;
use crate::model::amplitude::{Amplitude, coarse_to_fine};
use crate::model::channel::{Source, combine};

/// What one element's phase ranges over in a robust slot.
pub enum PhaseSet<'a> {
    /// Any phase, unit amplitude: the ideal law with continuous phases.
    Circle,
    /// Finitely many levels θ_l = 2π l / L with coefficients β(θ_l) e^{jθ_l}: the 2^b grid
    /// of b-bit phase shifters (L = 2^b), or the practical law's [`LEVELS`](crate::model::amplitude::LEVELS) levels.
    Levels {
        /// The law the coefficients follow.
        amplitude: Amplitude,
        /// β(θ_l) e^{jθ_l} ([`Amplitude::reflect_readable`]), l = 0 … L − 1: the links'
        /// own [`Links::levels`] under the practical law, formed here for the 2^b grid.
        coefficients: Cow<'a, [Complex64]>,
        /// Whether the levels are the 2^b grid of b-bit phase shifters: each element then
        /// scans every level (neighbours are far apart), and element sweeps on the exact
        /// rate follow the MM (`Terms::sweep`), whose surrogate steps stall on so coarse a
        /// grid. Else they are the practical law's fine levels, searched coarse-to-fine
        /// ([`coarse_to_fine`]), with the MM alone: on setup (b) at R = 1 m the sweeps
        /// changed no design there and cost many times the MM's time.
        grid: bool,
    },
}

impl<'a> PhaseSet<'a> {
    /// The set of `links`' elements: the b-bit grid when `phase_bits` is set (under the
    /// links' law), else the practical law's levels, else the circle.
    pub fn of(links: &'a Links) -> PhaseSet<'a> {
        let amplitude = links.amplitude;
        match (links.phase_bits, amplitude) {
            (Some(bits), _) => {
                let step = TAU / f64::from(1u32 << bits);
                PhaseSet::Levels {
                    amplitude,
                    coefficients: (0..1u32 << bits)
                        .map(|l| amplitude.reflect_readable(f64::from(l) * step))
                        .collect(),
                    grid: true,
                }
            }
            (None, Amplitude::Practical(_)) => PhaseSet::Levels {
                amplitude,
                coefficients: Cow::Borrowed(&links.levels),
                grid: false,
            },
            (None, Amplitude::Ideal) => PhaseSet::Circle,
        }
    }

    /// The same set, owning its coefficients.
    pub fn into_owned(self) -> PhaseSet<'static> {
        match self {
            PhaseSet::Circle => PhaseSet::Circle,
            PhaseSet::Levels {
                amplitude,
                coefficients,
                grid,
            } => PhaseSet::Levels {
                amplitude,
                coefficients: Cow::Owned(coefficients.into_owned()),
                grid,
            },
        }
    }

    /// The reflection coefficients of the phases `theta`: e^{jθ} on the circle, β(θ) e^{jθ}
    /// under a law (what the exact model scores).
    pub(super) fn reflect(&self, theta: &[f64]) -> Vec<Complex64> {
        match self {
            PhaseSet::Circle => unit(theta),
            PhaseSet::Levels { amplitude, .. } => amplitude.reflections(theta),
        }
    }

    /// The level nearest each phase of `theta` (none on the circle).
    pub(super) fn snap(&self, theta: &[f64]) -> Vec<usize> {
        match self {
            PhaseSet::Circle => Vec::new(),
            PhaseSet::Levels { coefficients, .. } => {
                let count = coefficients.len();
                let step = TAU / count as f64;
                theta
                    .iter()
                    .map(|&t| (t / step).round().rem_euclid(count as f64) as usize % count)
                    .collect()
            }
        }
    }

    /// The MM iterate of the phases `theta`: e^{jθ} on the circle; on levels, the nearest
    /// level's coefficient, with the levels chosen.
    pub(super) fn start(&self, theta: &[f64]) -> (Vec<Complex64>, Vec<usize>) {
        match self {
            PhaseSet::Circle => (unit(theta), Vec::new()),
            PhaseSet::Levels { coefficients, .. } => {
                let level = self.snap(theta);
                (level.iter().map(|&l| coefficients[l]).collect(), level)
            }
        }
    }

    /// The phases of an MM iterate `u` with levels `level`.
    pub(super) fn phases(&self, u: &[Complex64], level: &[usize]) -> Vec<f64> {
        match self {
            PhaseSet::Circle => u.iter().map(|x| x.arg().rem_euclid(TAU)).collect(),
            PhaseSet::Levels { coefficients, .. } => {
                let step = TAU / coefficients.len() as f64;
                level.iter().map(|&l| l as f64 * step).collect()
            }
        }
    }

    /// One element's step: the u (and level) that maximizes 2 Re(ω u) − λ |u|² over the
    /// set, the current `keep` (at level `kept`) winning ties. On the circle, e^{−j arg ω}.
    pub(super) fn element(
        &self,
        omega: Complex64,
        lambda: f64,
        keep: Complex64,
        kept: usize,
    ) -> (Complex64, usize) {
        match self {
            PhaseSet::Circle => {
                let omega = omega + lambda * keep.conj();
                if omega.norm() > 0.0 {
                    (omega.conj() / omega.norm(), kept)
                } else {
                    (keep, kept)
                }
            }
            PhaseSet::Levels {
                coefficients, grid, ..
            } => {
                let omega = omega + lambda * keep.conj();
                let score = |u: Complex64| 2.0 * (omega * u).re - lambda * u.norm_sqr();
                let at = |l: usize| score(coefficients[l]);
                let best = if *grid {
                    (0..coefficients.len()).fold((f64::NEG_INFINITY, 0), |b, l| {
                        let s = at(l);
                        if s > b.0 { (s, l) } else { b }
                    })
                } else {
                    coarse_to_fine(coefficients.len(), at)
                };
                if best.0 > score(keep) {
                    (coefficients[best.1], best.1)
                } else {
                    (keep, kept)
                }
            }
        }
    }
}

/// The channels of one UAV position: toward every device, and toward every jammer of every
/// training draw.
pub struct SlotChannels<'a> {
    /// h_ku, the direct link of each device.
    device_direct: Vec<Complex64>,
    /// b_k[i] = conj(h_kr[i]) h_ru[i], the cascade of each device.
    device_cascade: Vec<Vec<Complex64>>,
    /// `[s][j]`: the direct link of jammer j in draw s.
    jammer_direct: Vec<Vec<Complex64>>,
    /// `[s][j]`: the cascade of jammer j in draw s.
    jammer_cascade: Vec<Vec<Vec<Complex64>>>,
    jammer_power_w: Vec<f64>,
    /// The nominal links, whose link model scores every draw (the draws differ only in
    /// their jammers).
    nominal: &'a Links,
    /// max_i |h_ru[i]|², which scales the draws' static Gram matrix into a bound on this
    /// slot's (see [`optimize_phases`]).
    max_irs_uav_sq: f64,
    /// `|h_t^H h_t'|` of the draws' jammer–IRS responses, t = s J + j ([`jammer_gram`]).
    gram: &'a [Vec<f64>],
    /// What each element's phase ranges over.
    set: PhaseSet<'a>,
}

/// `|h_t^H h_t'|` for every pair of the draws' jammer–IRS responses h_t, t = s J + j (jammer
/// j of draw s): computed once per solve, since it does not depend on the UAV.
pub fn jammer_gram(draws: &[Links]) -> Vec<Vec<f64>> {
    let vectors: Vec<&[Complex64]> = draws
        .iter()
        .flat_map(|l| l.jammer_irs.iter().map(Vec::as_slice))
        .collect();
    vectors
        .iter()
        .map(|a| {
            vectors
                .iter()
                .map(|b| {
                    a.iter()
                        .zip(*b)
                        .map(|(x, y)| x.conj() * y)
                        .sum::<Complex64>()
                        .norm()
                })
                .collect()
        })
        .collect()
}

/// The phases `theta` as unit-modulus coefficients.
fn unit(theta: &[f64]) -> Vec<Complex64> {
    crate::model::phasor::unit_phasors(theta)
}

impl<'a> SlotChannels<'a> {
    /// The channels of the UAV at `uav` for the training draws `draws` (one [`Links`] per
    /// draw; the devices are the same in all of them), `gram` their [`jammer_gram`].
    pub fn new(draws: &'a [Links], gram: &'a [Vec<f64>], uav: &[f64; 3]) -> SlotChannels<'a> {
        let first = &draws[0];
        let mut irs_uav = vec![Complex64::new(0.0, 0.0); first.elements()];
        first.irs_uav(uav, &mut irs_uav);
        let cascade = |links: &Links, source: Source| {
            let mut out = vec![Complex64::new(0.0, 0.0); irs_uav.len()];
            links.cascade(source, &irs_uav, &mut out);
            out
        };
        let k = first.devices.len();
        SlotChannels {
            device_direct: (0..k)
                .map(|d| first.direct(Source::Device(d), uav))
                .collect(),
            device_cascade: (0..k).map(|d| cascade(first, Source::Device(d))).collect(),
            jammer_direct: draws
                .iter()
                .map(|l| l.jammer_sources().map(|j| l.direct(j, uav)).collect())
                .collect(),
            jammer_cascade: draws
                .iter()
                .map(|l| l.jammer_sources().map(|j| cascade(l, j)).collect())
                .collect(),
            jammer_power_w: first.jammer_power_w.clone(),
            nominal: first,
            max_irs_uav_sq: irs_uav.iter().map(|h| h.norm_sqr()).fold(0.0, f64::max),
            gram,
            set: PhaseSet::of(first),
        }
    }

    /// Number of IRS elements M.
    pub fn elements(&self) -> usize {
        self.device_cascade.first().map_or(0, Vec::len)
    }

    /// Number of training draws S.
    pub fn draws(&self) -> usize {
        self.jammer_direct.len()
    }

    /// Device `k`'s SINR per watt in each draw with the phases `theta` (M of them, or none
    /// without an IRS).
    pub fn ratios(&self, k: usize, theta: &[f64]) -> Vec<f64> {
        let u = self.set.reflect(theta);
        let g = combine(self.device_direct[k], &self.device_cascade[k], &u).norm_sqr();
        (0..self.draws())
            .map(|s| g / self.interference_w(s, &u))
            .collect()
    }

    fn interference_w(&self, s: usize, u: &[Complex64]) -> f64 {
        self.nominal.interference_w(
            self.jammer_direct[s]
                .iter()
                .zip(&self.jammer_cascade[s])
                .zip(&self.jammer_power_w)
                .map(|((&d, c), p)| p * combine(d, c, u).norm_sqr())
                .sum::<f64>(),
        )
    }

    /// The phases that make device `k`'s reflected paths add in phase with its direct link
    /// (the best phases for its signal alone, ignoring every jammer).
    pub fn co_phased(&self, k: usize) -> Vec<f64> {
        let d = self.device_direct[k].arg();
        self.device_cascade[k]
            .iter()
            .map(|b| (d - b.arg()).rem_euclid(TAU))
            .collect()
    }
}

/// A bound λ ≥ λ_max(Q) of the minorizer's quadratic Q = Σ_t q_t conj(b_t) b_tᵀ (t = 0 the
/// device, t = 1 + s J + j the jammers): the smaller of its trace Σ_t q_t ‖b_t‖² and
/// q_0 ‖b_0‖² + max_i |h_ru[i]|² · G, where G is the largest Gershgorin row sum of the
/// weighted static Gram matrix √(q_t q_t') |h_t^H h_t'|. The jammers' part of Q is
/// diag(conj h_ru) (Σ q_t h_t h_t^H) diag(h_ru), whose λ_max is at most max_i |h_ru[i]|²
/// times that of the middle factor, whose non-zero eigenvalues are the weighted Gram
/// matrix's; Gershgorin bounds those. O(S² J²) per step, instead of O(S² J² M).
fn curvature(ch: &SlotChannels, q: &[f64], norm_sq: &[f64], device_norm_sq: f64) -> f64 {
    let trace: f64 = q.iter().zip(norm_sq).map(|(q, n)| q * n).sum();
    trace.min(q[0] * device_norm_sq + ch.max_irs_uav_sq * gershgorin(&q[1..], ch.gram))
}

/// The largest Gershgorin row sum of the weighted static Gram matrix √(q_t q_t') |h_t^H h_t'|
/// over the jammer terms' weights `jammers` ([`jammer_gram`] `gram`).
pub(super) fn gershgorin(jammers: &[f64], gram: &[Vec<f64>]) -> f64 {
    jammers
        .iter()
        .enumerate()
        .map(|(a, qa)| {
            jammers
                .iter()
                .zip(&gram[a])
                .map(|(qb, g)| (qa * qb).sqrt() * g)
                .sum::<f64>()
        })
        .fold(0.0, f64::max)
}

/// Σ_s μ_s log2(1 + p r_s): the weighted rate of one slot over the draws, in bit/s/Hz.
pub fn weighted_rate(ratios: &[f64], weights: &[f64], power_w: f64) -> f64 {
    ratios
        .iter()
        .zip(weights)
        .map(|(r, w)| w * (power_w * r).ln_1p())
        .sum::<f64>()
        / std::f64::consts::LN_2
}

/// The stopping rule of [`optimize_phases`].
#[derive(Clone, Copy, Debug)]
pub struct PhaseSteps {
    /// Most MM steps.
    pub max_steps: usize,
    /// Stop once a step raises the weighted rate by at most this fraction of it.
    pub tolerance: f64,
}

/// The first curvature tried, as a fraction of the safe bound (`curvature`): the bound is
/// loose by the spread of the draws' responses, and a step at it barely moves.
const FIRST_CURVATURE_SCALE: f64 = 1.0 / 64.0;

/// One point of the MM: every term's channel h_t, the signal power p |h_0|², each draw's
/// interference I_s and the weighted rate.
struct Point {
    u: Vec<Complex64>,
    h: Vec<Complex64>,
    signal: f64,
    interference: Vec<f64>,
    value: f64,
}

/// The terms of one slot's problem: t = 0 the device, t = 1 + s J + j jammer j of draw s.
struct Terms<'a> {
    vectors: Vec<&'a [Complex64]>,
    directs: Vec<Complex64>,
    jammers: usize,
}

impl Terms<'_> {
    fn point(&self, ch: &SlotChannels, power_w: f64, weights: &[f64], u: Vec<Complex64>) -> Point {
        let h: Vec<Complex64> = self
            .vectors
            .iter()
            .zip(&self.directs)
            .map(|(b, &d)| combine(d, b, &u))
            .collect();
        let (signal, interference, value) =
            weighted_point(&h, power_w, &ch.jammer_power_w, ch.nominal, weights);
        Point {
            u,
            h,
            signal,
            interference,
            value,
        }
    }
}

/// The weighted MM of the module header for device `k` at power `power_w` and draw weights
/// `weights`, from the phases `start`: the phases found and their weighted rate
/// ([`weighted_rate`]). Each step tries a curvature below the safe bound λ (`curvature`)
/// first and raises it, up to λ, until the rate does not fall: at λ the step maximizes a
/// minorizer, so the rate never falls from step to step and is at least the start's.
pub fn optimize_phases(
    ch: &SlotChannels,
    k: usize,
    power_w: f64,
    weights: &[f64],
    start: &[f64],
    steps: PhaseSteps,
) -> (Vec<f64>, f64) {
    let m = ch.elements();
    if m == 0 || power_w <= 0.0 {
        let rate = weighted_rate(&ch.ratios(k, start), weights, power_w);
        return (start.to_vec(), rate);
    }
    let j = ch.jammer_power_w.len();
    let s_count = ch.draws();
    let mut terms = Terms {
        vectors: vec![&ch.device_cascade[k]],
        directs: vec![ch.device_direct[k]],
        jammers: j,
    };
    for s in 0..s_count {
        for jj in 0..j {
            terms.vectors.push(&ch.jammer_cascade[s][jj]);
            terms.directs.push(ch.jammer_direct[s][jj]);
        }
    }
    let t_count = terms.vectors.len();
    let norm_sq: Vec<f64> = terms
        .vectors
        .iter()
        .map(|b| b.iter().map(|x| x.norm_sqr()).sum())
        .collect();
    let (u, mut level) = ch.set.start(start);
    let mut now = terms.point(ch, power_w, weights, u);
    let mut q = vec![0.0; t_count];
    let mut coef = vec![Complex64::new(0.0, 0.0); t_count];
    let mut scale = FIRST_CURVATURE_SCALE;
    for _ in 0..steps.max_steps {
        // The minorizer's coefficients at `now` (module header).
        let signal = now.signal;
        let mut device = 0.0;
        q[0] = 0.0;
        for s in 0..s_count {
            let i0 = now.interference[s];
            let w = signal / (i0 * (i0 + signal));
            device += weights[s] / (i0 + signal);
            q[0] += weights[s] * w * power_w;
            for jj in 0..j {
                let t = 1 + s * j + jj;
                let pj = ch.jammer_power_w[jj];
                q[t] = weights[s] * w * pj;
                coef[t] = -(weights[s] * w * pj) * now.h[t].conj();
            }
        }
        coef[0] = power_w * device * now.h[0].conj();
        let safe = curvature(ch, &q, &norm_sq, norm_sq[0]);
        // ω without its curvature term, shared by every curvature tried.
        let linear: Vec<Complex64> = (0..m)
            .map(|i| {
                (0..t_count)
                    .map(|t| coef[t] * terms.vectors[t][i])
                    .sum::<Complex64>()
            })
            .collect();
        let (next, next_level) = loop {
            let lambda = scale * safe;
            let (u, next_level): (Vec<Complex64>, Vec<usize>) = (0..m)
                .map(|i| {
                    let kept = level.get(i).copied().unwrap_or(0);
                    ch.set.element(linear[i], lambda, now.u[i], kept)
                })
                .unzip();
            let next = terms.point(ch, power_w, weights, u);
            if next.value >= now.value || scale >= 1.0 {
                break (next, next_level);
            }
            scale = (scale * 4.0).min(1.0);
        };
        if next.value.is_nan() || next.value < now.value {
            break; // rounding at the safe curvature: keep the better point
        }
        let gain = next.value - now.value;
        now = next;
        if !level.is_empty() {
            level = next_level;
        }
        scale = (scale * 0.5).max(1e-6);
        if gain <= steps.tolerance * now.value.abs() {
            break;
        }
    }
    if matches!(ch.set, PhaseSet::Levels { grid: true, .. }) {
        now = terms.sweep(ch, power_w, weights, now, &mut level);
    }
    (ch.set.phases(&now.u, &level), now.value)
}

/// The signal power p |h_0|², each draw's interference I_s = σ² + Σ_j p_j |h_{1+sJ+j}|² (from
/// `links`' link model) and the weighted rate Σ_s μ_s log2(1 + p |h_0|² / I_s) of the terms'
/// channels `h` (t = 0 the device, t = 1 + s J + j jammer j of draw s; `jammer_power_w` the J
/// powers).
pub(super) fn weighted_point(
    h: &[Complex64],
    power_w: f64,
    jammer_power_w: &[f64],
    links: &Links,
    weights: &[f64],
) -> (f64, Vec<f64>, f64) {
    let j = jammer_power_w.len();
    let signal = power_w * h[0].norm_sqr();
    let interference: Vec<f64> = (0..weights.len())
        .map(|s| {
            links.interference_w(
                (0..j)
                    .map(|jj| jammer_power_w[jj] * h[1 + s * j + jj].norm_sqr())
                    .sum::<f64>(),
            )
        })
        .collect();
    let value = interference
        .iter()
        .zip(weights)
        .map(|(i, w)| w * (signal / i).ln_1p())
        .sum::<f64>()
        / std::f64::consts::LN_2;
    (signal, interference, value)
}

/// Most sweeps of [`Terms::sweep`].
const MAX_LEVEL_SWEEPS: usize = 20;

impl Terms<'_> {
    /// Element-wise ascent on the exact weighted rate over the 2^b grid, after the MM (whose
    /// surrogate steps stall on so coarse a grid): each element in turn takes the level that
    /// maximizes the slot's rate with the others held, keeping its own on a tie; sweeps repeat
    /// until one changes nothing, at most [`MAX_LEVEL_SWEEPS`]. O(M L (1 + S J)) per sweep.
    /// Returns the better of `now` and the result, recomputed from scratch.
    fn sweep(
        &self,
        ch: &SlotChannels,
        power_w: f64,
        weights: &[f64],
        now: Point,
        level: &mut [usize],
    ) -> Point {
        let PhaseSet::Levels { coefficients, .. } = &ch.set else {
            return now;
        };
        let j = self.jammers;
        let mut h = now.h.clone();
        let mut u = now.u.clone();
        let mut chosen = level.to_vec();
        // The slot's rate (natural log, unscaled) with element i's coefficient moved by `d`.
        let value = |h: &[Complex64], i: usize, d: Complex64| -> f64 {
            let signal = power_w * (h[0] + self.vectors[0][i] * d).norm_sqr();
            weights
                .iter()
                .enumerate()
                .map(|(s, w)| {
                    let interference = ch.nominal.interference_w(
                        (0..j)
                            .map(|jj| {
                                let t = 1 + s * j + jj;
                                ch.jammer_power_w[jj] * (h[t] + self.vectors[t][i] * d).norm_sqr()
                            })
                            .sum::<f64>(),
                    );
                    w * (signal / interference).ln_1p()
                })
                .sum()
        };
        for _ in 0..MAX_LEVEL_SWEEPS {
            let mut changed = false;
            for i in 0..u.len() {
                let here = value(&h, i, Complex64::new(0.0, 0.0));
                let at = |l: usize| value(&h, i, coefficients[l] - u[i]);
                let best = (0..coefficients.len()).fold((f64::NEG_INFINITY, 0), |b, l| {
                    let v = at(l);
                    if v > b.0 { (v, l) } else { b }
                });
                if best.0 > here && best.1 != chosen[i] {
                    let d = coefficients[best.1] - u[i];
                    for (ht, b) in h.iter_mut().zip(&self.vectors) {
                        *ht += b[i] * d;
                    }
                    u[i] = coefficients[best.1];
                    chosen[i] = best.1;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        let next = self.point(ch, power_w, weights, u);
        if next.value > now.value {
            level.copy_from_slice(&chosen);
            next
        } else {
            now
        }
    }
}
