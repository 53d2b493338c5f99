//! CPU twin of `shaders/phase_mm.wgsl`: per slot, Dinkelbach on the SINR ratio with the
//! closed-form MM update (the paper's Algorithm 1).
//!
//! With v_i = e^{jθ_i}, everything scaled by 1/σ and the device power set to 1 W (the optimal
//! phases do not depend on it), the slot's signal and jamming amplitudes are
//! s_k = c_k + x_kᵀv and s_j = c_j + x_jᵀv, with c the direct links and x_i the cascades
//! `conj(h_xr[i]) h_ru[i]` (times √p_j for the jammer). Dinkelbach with η = (|s_j|² + 1)/|s_k|²
//! minimizes |s_j|² + 1 − η|s_k|² = vᴴΦv + 2Re(vᴴβ) + const, Φ = x̄_j x_jᵀ − η x̄_k x_kᵀ.
//! Majorizing vᴴΦv by λ_max(Φ)‖v‖² − 2Re(vᴴ(λ_max I − Φ)ṽ) + const leaves
//! max Re(vᴴω) with ω = (λ_max I − Φ)ṽ − β, which simplifies to
//! ω = λ_max ṽ + η x̄_k s_k − x̄_j s_j, maximized by v_i = e^{+j arg ω_i} (docs/model.md, "Errata and corrections").
//! Φ has rank two, so λ_max is the largest eigenvalue of diag(1, −η)·Gram([x̄_j, x̄_k]):
//! O(M) per iteration. Each iteration cannot lower the SINR (MM on the Dinkelbach function,
//! which is zero at ṽ).

use num_complex::Complex64;
use rayon::prelude::*;

use crate::backend::{PhaseMethod, PhaseOutcome, PhaseSettings, PhaseTask};
use crate::model::Links;
use crate::model::channel::Source;

/// Largest eigenvalue of x̄_j x_jᵀ − η x̄_k x_kᵀ from the Gram entries
/// ‖x_j‖², ‖x_k‖² and x_jᵀ x̄_k.
pub fn lambda_max(norm_j: f64, norm_k: f64, cross: Complex64, eta: f64) -> f64 {
    let trace = norm_j - eta * norm_k;
    let det = -eta * (norm_j * norm_k - cross.norm_sqr()).max(0.0);
    0.5 * trace + (0.25 * trace * trace - det).sqrt()
}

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

/// One slot's phase sub-problem, solved in place of the shader's workgroup.
pub fn solve_slot(links: &Links, task: &PhaseTask, settings: &PhaseSettings) -> PhaseOutcome {
    solve_slot_traced(links, task, settings, None)
}

/// [`solve_slot`], pushing the ratio kept after each iteration onto `trace` (for studies of
/// the convergence, `irs-uav convergence`).
pub fn solve_slot_traced(
    links: &Links,
    task: &PhaseTask,
    settings: &PhaseSettings,
    mut trace: Option<&mut Vec<f64>>,
) -> PhaseOutcome {
    let m = links.elements();
    let sigma = links.noise_w.sqrt();
    let jam = links.jammer_power_w.sqrt() / sigma;
    let source = Source::Device(task.device);
    let c_k = links.direct(source, &task.position) / sigma;
    let c_j = links.direct(Source::Jammer, &task.position) * jam;
    if m == 0 {
        return PhaseOutcome {
            phases: Vec::new(),
            ratio: c_k.norm_sqr() / (c_j.norm_sqr() + 1.0),
            iterations: 0,
        };
    }
    let mut h_ru = vec![Complex64::new(0.0, 0.0); m];
    links.irs_uav(&task.position, &mut h_ru);
    let mut x_k = vec![Complex64::new(0.0, 0.0); m];
    let mut x_j = vec![Complex64::new(0.0, 0.0); m];
    links.cascade(source, &h_ru, &mut x_k);
    links.cascade(Source::Jammer, &h_ru, &mut x_j);
    x_k.iter_mut().for_each(|x| *x /= sigma);
    x_j.iter_mut().for_each(|x| *x *= jam);

    let mut v: Vec<Complex64> = if task.init.len() == m {
        task.init
            .iter()
            .map(|&t| Complex64::from_polar(1.0, t))
            .collect()
    } else {
        // Co-phasing every cascade with the direct link, optimal without a jammer:
        // v_i = e^{j(arg c_k − arg x_k,i)} = (c_k/|c_k|)·(x̄_k,i/|x_k,i|), no trigonometry.
        let unit_c = c_k / c_k.norm();
        x_k.iter()
            .map(|x| {
                let r = x.norm_sqr().sqrt();
                if r > 0.0 {
                    unit_c * x.conj() / r
                } else {
                    unit_c
                }
            })
            .collect()
    };
    let norm_k: f64 = x_k.iter().map(|x| x.norm_sqr()).sum();
    let norm_j: f64 = x_j.iter().map(|x| x.norm_sqr()).sum();
    let cross: Complex64 = x_j.iter().zip(&x_k).map(|(a, b)| a * b.conj()).sum();

    let amplitudes = |v: &[Complex64]| -> (Complex64, Complex64) {
        let s_k = c_k + x_k.iter().zip(v).map(|(x, v)| x * v).sum::<Complex64>();
        let s_j = c_j + x_j.iter().zip(v).map(|(x, v)| x * v).sum::<Complex64>();
        (s_k, s_j)
    };
    let ratio_of = |s_k: Complex64, s_j: Complex64| s_k.norm_sqr() / (s_j.norm_sqr() + 1.0);

    let (mut s_k, mut s_j) = amplitudes(&v);
    let mut ratio = ratio_of(s_k, s_j);
    let mut iterations = 0;
    let mut next = v.clone();
    let mut curvature = Curvature::new(settings.method);
    while iterations < settings.max_iterations && ratio > 0.0 {
        let eta = 1.0 / ratio;
        let lambda = curvature.scale * lambda_max(norm_j, norm_k, cross, eta);
        for i in 0..m {
            let omega = lambda * v[i] + eta * x_k[i].conj() * s_k - x_j[i].conj() * s_j;
            let r = omega.norm_sqr().sqrt();
            next[i] = if r > 0.0 { omega / r } else { v[i] };
        }
        let (nk, nj) = amplitudes(&next);
        let new_ratio = ratio_of(nk, nj);
        iterations += 1;
        let was_mm = curvature.scale >= 1.0;
        if !curvature.judge(new_ratio >= ratio) {
            if let Some(t) = trace.as_deref_mut() {
                t.push(ratio);
            }
            if was_mm {
                break; // rounding at a fixed point; keep the better iterate
            }
            continue; // a bolder step than MM's overshot; the next one is safer
        }
        if let Some(t) = trace.as_deref_mut() {
            t.push(new_ratio);
        }
        std::mem::swap(&mut v, &mut next);
        let gain = new_ratio - ratio;
        (s_k, s_j, ratio) = (nk, nj, new_ratio);
        if gain <= settings.tolerance * ratio {
            break;
        }
    }
    PhaseOutcome {
        phases: v.iter().map(|z| z.arg()).collect(),
        ratio,
        iterations,
    }
}

/// Solves every task with [`solve_slot`], in parallel on rayon; outcomes in task order.
pub fn phase_mm(links: &Links, tasks: &[PhaseTask], settings: &PhaseSettings) -> Vec<PhaseOutcome> {
    tasks
        .par_iter()
        .map(|t| solve_slot(links, t, settings))
        .collect()
}
