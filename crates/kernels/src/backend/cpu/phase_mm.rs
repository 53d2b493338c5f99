//! CPU twin of `crates/kernels/shaders/phase_mm/` (slot, streaming, resident): per slot, Dinkelbach on the SINR ratio with the
//! closed-form MM update (the paper's Algorithm 1), for J ≥ 1 jammers.
//!
//! With v_i = e^{jθ_i}, everything scaled by 1/σ and the device power set to 1 W (the optimal
//! phases do not depend on it), the slot's signal and jamming amplitudes are
//! s_k = c_k + x_kᵀv and s_j = c_j + x_jᵀv for each jammer j, with c the direct links and
//! x_i the cascades `conj(h_xr[i]) h_ru[i]` (times √p_j for jammer j). Dinkelbach with
//! η = (Σ_j |s_j|² + 1)/|s_k|² minimizes Σ_j |s_j|² + 1 − η|s_k|² = vᴴΦv + 2Re(vᴴβ) + const,
//! Φ = Σ_j x̄_j x_jᵀ − η x̄_k x_kᵀ. Majorizing vᴴΦv by
//! λ_max(Φ)‖v‖² − 2Re(vᴴ(λ_max I − Φ)ṽ) plus a constant leaves max Re(vᴴω) with
//! ω = (λ_max I − Φ)ṽ − β, which simplifies to
//! ω = λ_max ṽ + η x̄_k s_k − Σ_j x̄_j s_j, maximized by v_i = e^{+j arg ω_i} (docs/model.md,
//! "Errata and corrections"). Φ has rank at most 1 + J, so λ_max comes from a (1 + J)-term
//! secular equation ([`Spectrum`]; closed form for one jammer): O(J M) per iteration. Each
//! iteration cannot lower the SINR (MM on the Dinkelbach function, which is zero at ṽ).
//! [`PhaseMethod::Plain`](crate::backend::kernels::PhaseMethod::Plain) and
//! [`PhaseMethod::Adaptive`](crate::backend::kernels::PhaseMethod::Adaptive) run this loop;
//! the choice of method is made one level up, in the phase step of one slot.

use num_complex::Complex64;

use super::mm_slot::{Curvature, Slot, Spectrum, ratio_of};
use crate::backend::kernels::PhaseSettings;

/// Plain or adaptive MM from the iterate `v` (amplitudes `s_k`, `s_j`, SINR per watt
/// `ratio`), in place: `v`, `s_j` and `ratio` end at the best iterate. Returns the iterations
/// run and pushes the ratio kept after each onto `trace`.
pub(super) fn iterate(
    slot: &Slot,
    v: &mut Vec<Complex64>,
    mut s_k: Complex64,
    s_j: &mut Vec<Complex64>,
    ratio: &mut f64,
    settings: &PhaseSettings,
    mut trace: Option<&mut Vec<f64>>,
) -> u32 {
    let spectrum = Spectrum::of(&slot.x_k, &slot.x_j);
    let mut iterations = 0;
    let mut next = v.clone();
    let mut next_j = s_j.clone();
    let mut curvature = Curvature::new(settings.method);
    while iterations < settings.max_iterations && *ratio > 0.0 {
        let eta = 1.0 / *ratio;
        let lambda = curvature.scale * spectrum.lambda_max(eta);
        let nk = slot.mm_step(v, s_k, s_j, eta, lambda, &mut next, &mut next_j);
        let new_ratio = ratio_of(nk, &next_j);
        iterations += 1;
        let was_mm = curvature.scale >= 1.0;
        if !curvature.judge(new_ratio >= *ratio) {
            if let Some(t) = trace.as_deref_mut() {
                t.push(*ratio);
            }
            if was_mm {
                break; // rounding at a fixed point; keep the better iterate
            }
            continue; // a bolder step than MM's overshot; the next one is safer
        }
        if let Some(t) = trace.as_deref_mut() {
            t.push(new_ratio);
        }
        std::mem::swap(v, &mut next);
        std::mem::swap(s_j, &mut next_j);
        let gain = new_ratio - *ratio;
        (s_k, *ratio) = (nk, new_ratio);
        if gain <= settings.tolerance * *ratio {
            break;
        }
    }
    iterations
}
