//! The exact f64 figures of a design: every device's and jammer's gain in every slot, and the
//! EE, throughput and energy computed from them. Whatever backend produced a design, its
//! reported metrics come from here; the CPU backend's channel-gain kernel is this function.

use num_complex::Complex64;
use rayon::prelude::*;

use super::channel::{Gains, Links, Source};
use super::feasibility;
use super::metrics::{self, Design, Metrics};
use crate::error::Result;
use crate::scenario::Scenario;

/// Gains of one slot: [g_0, …, g_{K−1}, g_{j=0}, …, g_{j=J−1}], the |·|² of
/// [`slot_channels`].
fn slot_gains(links: &Links, position: &[f64; 3], phases: &[f64]) -> Vec<f64> {
    slot_channels(links, position, phases)
        .iter()
        .map(|h| h.norm_sqr())
        .collect()
}

/// The channels of one slot, [h_0, …, h_{K−1}, h_{j=0}, …, h_{j=J−1}]: each source's direct
/// link plus its reflected paths. The reflected factor `β(θ_i) e^{jθ_i} h_ru[i]` is the same for
/// every source, so it is formed once (M exponentials per slot, not M per source).
pub fn slot_channels(links: &Links, position: &[f64; 3], phases: &[f64]) -> Vec<Complex64> {
    let mut reflected = vec![Complex64::new(0.0, 0.0); links.elements()];
    links.irs_uav(position, &mut reflected);
    // Phases missing from `phases` (an empty vector) drop their elements' reflected paths.
    reflected.truncate(phases.len());
    for (r, u) in reflected
        .iter_mut()
        .zip(links.amplitude.reflections(phases))
    {
        *r *= u;
    }
    (0..links.devices.len())
        .map(Source::Device)
        .chain(links.jammer_sources())
        .map(|s| {
            let cascaded: Complex64 = links
                .source_irs(s)
                .iter()
                .zip(&reflected)
                .map(|(h_xr, r)| h_xr.conj() * r)
                .sum();
            links.direct(s, position) + cascaded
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

/// EE, throughput and energy of `design` on the exact f64 model, checked finite and, with
/// `min_throughput_bits`, checked to meet every demand: what every reported figure comes from,
/// whatever backend produced the design.
pub fn exact_metrics(scenario: &Scenario, links: &Links, design: &Design) -> Result<Metrics> {
    let gains = channel_gains(links, &design.trajectory[1..], &design.irs_phases_rad);
    let eval = metrics::evaluate(scenario, links, design, &gains);
    feasibility::check_metrics(&eval.metrics)?;
    feasibility::check_demands(scenario, design, &eval.slot_bits)?;
    Ok(eval.metrics)
}
