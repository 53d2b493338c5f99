//! The active IRS's physics (docs/model.md, "Active IRS"): each element reflects
//! u_m = a_m e^{jθ_m} with an amplitude 0 ≤ a_m ≤ a_max, adds its own thermal noise, which the
//! UAV hears through g_m (the element's IRS → UAV channel), and draws on the array's output
//! power budget P_A, which the jammers' incident power uses up as well as the device's.
//!
//! The SINR of the device k served at power p_k is
//! p_k |h_k + Σ_m c_{k,m} u_m|² / (Σ_j P_j |h_j + Σ_m c_{j,m} u_m|² + σ_v² Σ_m |g_m u_m|² + σ²)
//! (its denominator from [`Links::interference_amplified_w`]), and the amplifier's output is
//! P_out = Σ_m a_m² (p_k |h_{k,m}|² + Σ_j P_j |h_{j,m}|² + σ_v²) ≤ P_A.

use num_complex::Complex64;

use super::channel::{Links, Source};
use super::metrics::{self, Design, Metrics};
use super::propulsion;
use crate::scenario::{Scenario, dbm_to_w};

/// An active design's figures, from the exact f64 model.
#[derive(Clone, Debug, PartialEq)]
pub struct ActiveEvaluation {
    /// EE, throughput and energy, the energy the propulsion's plus the IRS's.
    pub metrics: Metrics,
    /// The propulsion energy, in J.
    pub propulsion_j: f64,
    /// The IRS's energy, δ Σ_n (M P_e + P_out\[n\] / efficiency), in J.
    pub irs_j: f64,
    /// The amplifier's output power in each slot, in W.
    pub output_w: Vec<f64>,
    /// The SINR of the device served in each slot.
    pub sinr: Vec<f64>,
}

/// The reflection coefficients u_m = a_m e^{jθ_m} of every slot from its amplitudes and
/// phases (N rows of M each): what `solution.json`'s `active.irs_amplitudes` and
/// `irs_phases_rad` together hold.
pub fn coefficients(amplitudes: &[Vec<f64>], phases: &[Vec<f64>]) -> Vec<Vec<Complex64>> {
    amplitudes
        .iter()
        .zip(phases)
        .map(|(a, t)| {
            a.iter()
                .zip(t)
                .map(|(a, t)| Complex64::from_polar(*a, *t))
                .collect()
        })
        .collect()
}

/// Σ_m weights\[m\] |u_m|²: the elements' noise at the UAV with [`ActiveIrs::noise_weights`],
/// the amplifiers' output with [`ActiveIrs::budget_weights`].
pub fn weighted_power(weights: &[f64], u: &[Complex64]) -> f64 {
    weights.iter().zip(u).map(|(w, u)| w * u.norm_sqr()).sum()
}

/// The parameters of an active IRS, in linear units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveIrs {
    /// a_max, the largest amplitude of an element (10^(gain dB / 20)).
    pub gain_max: f64,
    /// σ_v², each element's thermal noise power, in W.
    pub element_noise_w: f64,
    /// P_A, the bound on the array's output power in every slot, in W.
    pub budget_w: f64,
    /// Each element's circuit power, in W.
    pub element_power_w: f64,
    /// The amplifier's efficiency: drawing P_out costs P_out / efficiency.
    pub amplifier_efficiency: f64,
}

impl ActiveIrs {
    /// The active IRS of `scenario` with [`ACTIVE_DEFAULTS`](crate::scenario::ACTIVE_DEFAULTS) for the keys it leaves out, in
    /// linear units; `None` with a passive IRS.
    pub fn of(scenario: &Scenario) -> Option<ActiveIrs> {
        if scenario.irs_mode.is_passive() {
            return None;
        }
        let s = scenario.with_active_defaults();
        let value = |v: Option<f64>| v.expect("with_active_defaults gives every key");
        Some(ActiveIrs {
            gain_max: 10f64.powf(value(s.irs_gain_max_db) / 20.0),
            element_noise_w: dbm_to_w(value(s.irs_noise_dbm)),
            budget_w: dbm_to_w(value(s.irs_power_budget_dbm)),
            element_power_w: value(s.irs_element_power_w),
            amplifier_efficiency: value(s.irs_amplifier_efficiency),
        })
    }

    /// The noise the elements add at the UAV, σ_v² Σ_m |g_m u_m|², in W, from the IRS → UAV
    /// channel `irs_uav` (g_m, M entries) and the reflection coefficients `u`.
    pub fn irs_noise_w(&self, irs_uav: &[Complex64], u: &[Complex64]) -> f64 {
        weighted_power(&self.noise_weights(irs_uav), u)
    }

    /// Each element's weight in the noise at the UAV, ν_m = σ_v² |g_m|², from the IRS → UAV
    /// channel `irs_uav`: the noise is Σ_m ν_m |u_m|².
    pub fn noise_weights(&self, irs_uav: &[Complex64]) -> Vec<f64> {
        irs_uav
            .iter()
            .map(|g| self.element_noise_w * g.norm_sqr())
            .collect()
    }

    /// Each element's weight in the budget, p_k |h_{k,m}|² + Σ_j P_j |h_{j,m}|² + σ_v²: the
    /// power its amplifier outputs per unit of a_m², with device `device` sending `power_w`.
    pub fn budget_weights(&self, links: &Links, device: usize, power_w: f64) -> Vec<f64> {
        let incident = |source: Source, p: f64| {
            links
                .source_irs(source)
                .iter()
                .map(move |h| p * h.norm_sqr())
        };
        let mut w: Vec<f64> = incident(Source::Device(device), power_w).collect();
        for (j, &p) in links.jammer_sources().zip(&links.jammer_power_w) {
            w.iter_mut().zip(incident(j, p)).for_each(|(w, x)| *w += x);
        }
        w.iter_mut().for_each(|w| *w += self.element_noise_w);
        w
    }

    /// The amplifier's output power P_out = Σ_m a_m² w_m, given the [budget
    /// weights](ActiveIrs::budget_weights) `weights`, in W.
    pub fn output_power_w(weights: &[f64], u: &[Complex64]) -> f64 {
        weighted_power(weights, u)
    }

    /// The IRS's energy over slots of `slot_s` seconds with `elements` elements and the
    /// output powers `output_w` (one per slot): δ Σ_n (M P_e + P_out\[n\] / efficiency), in J.
    pub fn energy_j(&self, slot_s: f64, elements: usize, output_w: &[f64]) -> f64 {
        output_w
            .iter()
            .map(|p| elements as f64 * self.element_power_w + p / self.amplifier_efficiency)
            .sum::<f64>()
            * slot_s
    }

    /// The most power device `device` may send with the reflection coefficients `u` inside
    /// the budget: P_A ≥ p Σ_m a_m² |h_{k,m}|² + Σ_m a_m² (Σ_j P_j |h_{j,m}|² + σ_v²), so
    /// p ≤ (P_A − the second sum) / Σ_m a_m² |h_{k,m}|², in W: 0 where the jammers and the
    /// noise alone fill the budget, infinite where the device's signal is not amplified.
    pub fn power_cap_w(&self, links: &Links, device: usize, u: &[Complex64]) -> f64 {
        let rest = ActiveIrs::output_power_w(&self.budget_weights(links, device, 0.0), u);
        let own: f64 = links
            .source_irs(Source::Device(device))
            .iter()
            .zip(u)
            .map(|(h, u)| h.norm_sqr() * u.norm_sqr())
            .sum();
        if rest >= self.budget_w {
            0.0
        } else if own > 0.0 {
            (self.budget_w - rest) / own
        } else {
            f64::INFINITY
        }
    }

    /// The figures of `design` with the reflection coefficients `reflections[n]` (M per
    /// slot) in place of its phases: each slot's channels h_x + Σ_m conj(h_{x,m}) u_m g_m,
    /// the SINR through the link model with the elements' noise, P_out, and the energy of
    /// the propulsion and the IRS.
    pub fn evaluate(
        &self,
        scenario: &Scenario,
        links: &Links,
        design: &Design,
        reflections: &[Vec<Complex64>],
    ) -> ActiveEvaluation {
        let mut g = vec![Complex64::new(0.0, 0.0); links.elements()];
        let mut sinr = Vec::with_capacity(design.schedule.len());
        let mut output_w = Vec::with_capacity(design.schedule.len());
        for (n, &k) in design.schedule.iter().enumerate() {
            let uav = &design.trajectory[n + 1];
            let u = &reflections[n];
            links.irs_uav(uav, &mut g);
            let power = design.power_w[k][n];
            let total = |s: Source| links.total_channel_reflected(s, uav, &g, u);
            let jamming: f64 = links
                .jammer_sources()
                .zip(&links.jammer_power_w)
                .map(|(j, p)| p * total(j).norm_sqr())
                .sum();
            let denominator = links.interference_amplified_w(jamming, self.irs_noise_w(&g, u));
            sinr.push(power * total(Source::Device(k)).norm_sqr() / denominator);
            output_w.push(ActiveIrs::output_power_w(
                &self.budget_weights(links, k, power),
                u,
            ));
        }
        let throughput_bits: f64 = sinr.iter().map(|&x| metrics::slot_bits(scenario, x)).sum();
        let propulsion_j =
            propulsion::flight_energy_j(&scenario.propulsion, &design.trajectory, scenario.slot_s);
        let irs_j = self.energy_j(scenario.slot_s, links.elements(), &output_w);
        let energy_j = propulsion_j + irs_j;
        ActiveEvaluation {
            metrics: Metrics {
                energy_efficiency_bits_per_j: throughput_bits / energy_j,
                throughput_bits,
                energy_j,
            },
            propulsion_j,
            irs_j,
            output_w,
            sinr,
        }
    }
}
