//! CPU twin of `crates/kernels/shaders/channel_gain/gains.wgsl`: `g_k[n]` and `g_j[n]` of every device and jammer
//! for all slots (`finish_gains`), the channels themselves (`finish_channels`) and the robust
//! phase step's weighted cascades (`weighted_cascades`). The f64 reference is the model's own
//! exact computation, so the gains' twin is that function.

use num_complex::Complex64;
use rayon::prelude::*;

use crate::model::Links;
use crate::model::channel::Source;
pub use crate::model::exact::channel_gains;
use crate::model::exact::slot_channels;

/// The channel h of every source (devices, then jammers) in every slot, `[slot][source]`.
pub fn channels(links: &Links, positions: &[[f64; 3]], phases: &[Vec<f64>]) -> Vec<Vec<Complex64>> {
    assert_eq!(positions.len(), phases.len(), "one phase vector per slot");
    positions
        .par_iter()
        .zip(phases.par_iter())
        .map(|(q, theta)| slot_channels(links, q, theta))
        .collect()
}

/// `ω[n][i] = Σ_x w[n][x] conj(h_xr[i]) h_ru[i]` over the sources x (devices, then jammers),
/// the UAV at `positions[n]`, `[slot][element]`; sources without a weight count as 0.
pub fn weighted_cascades(
    links: &Links,
    positions: &[[f64; 3]],
    weights: &[Vec<Complex64>],
) -> Vec<Vec<Complex64>> {
    assert_eq!(positions.len(), weights.len(), "one weight vector per slot");
    let k = links.devices.len();
    positions
        .par_iter()
        .zip(weights.par_iter())
        .map(|(q, w)| {
            let mut irs_uav = vec![Complex64::new(0.0, 0.0); links.elements()];
            links.irs_uav(q, &mut irs_uav);
            let mut omega = vec![Complex64::new(0.0, 0.0); irs_uav.len()];
            let sources = (0..k).map(Source::Device).chain(links.jammer_sources());
            for (x, &w_x) in sources.zip(w.iter()) {
                if w_x == Complex64::new(0.0, 0.0) {
                    continue;
                }
                for ((o, h_xr), h_ru) in omega.iter_mut().zip(links.source_irs(x)).zip(&irs_uav) {
                    *o += w_x * (h_xr.conj() * h_ru);
                }
            }
            omega
        })
        .collect()
}
