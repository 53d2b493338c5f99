//! CPU twin of `shaders/channel_gain.wgsl`: `g_k[n]` and `g_j[n]` of every device and jammer for all slots.

use num_complex::Complex64;
use rayon::prelude::*;

use crate::model::channel::Source;
use crate::model::{Gains, Links};

/// Gains of one slot: [g_0, …, g_{K−1}, g_{j=0}, …, g_{j=J−1}].
fn slot_gains(links: &Links, position: &[f64; 3], phases: &[f64]) -> Vec<f64> {
    let mut irs_uav = vec![Complex64::new(0.0, 0.0); links.elements()];
    links.irs_uav(position, &mut irs_uav);
    (0..links.devices.len())
        .map(Source::Device)
        .chain(links.jammer_sources())
        .map(|s| {
            links
                .total_channel(s, position, &irs_uav, phases)
                .norm_sqr()
        })
        .collect()
}

/// Gains `g_k[n]` of every device and `g_j[n]` of every jammer, the UAV at `positions[n]` with
/// the IRS phases `phases[n]` in rad (an empty vector leaves out the reflected paths); slots
/// run in parallel on rayon.
pub fn channel_gains(links: &Links, positions: &[[f64; 3]], phases: &[Vec<f64>]) -> Gains {
    assert_eq!(positions.len(), phases.len(), "one phase vector per slot");
    let per_slot: Vec<Vec<f64>> = positions
        .par_iter()
        .zip(phases.par_iter())
        .map(|(q, theta)| slot_gains(links, q, theta))
        .collect();
    let k = links.devices.len();
    Gains {
        device: (0..k)
            .map(|d| per_slot.iter().map(|g| g[d]).collect())
            .collect(),
        jammer: (0..links.jammer_count())
            .map(|j| per_slot.iter().map(|g| g[k + j]).collect())
            .collect(),
    }
}
