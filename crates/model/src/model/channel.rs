//! Line-of-sight channels, the IRS cascade and gains (docs/model.md, "Channels"); the SINR
//! built from them is in `model/link.rs`.

use num_complex::Complex64;

use super::amplitude::Amplitude;
use super::array::IrsArray;
use crate::geometry::distance;
use crate::scenario::Scenario;

/// Who transmits toward the UAV.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// Device `k` (index into the scenario's device list).
    Device(usize),
    /// Jammer `j` (index into the scenario's jammer list).
    Jammer(usize),
}

/// Everything about the links that does not depend on the UAV: the geometry, ρ, λ, the
/// device–IRS and jammer–IRS responses (computed once per scenario), noise and jammer powers.
#[derive(Clone, Debug)]
pub struct Links {
    /// ρ, the linear channel power gain at 1 m.
    pub ref_gain: f64,
    /// Carrier wavelength λ, in m.
    pub wavelength_m: f64,
    /// The IRS array (reference point, size, spacing).
    pub irs: IrsArray,
    /// Device positions q_k, in m.
    pub devices: Vec<[f64; 3]>,
    /// Jammer positions q_j, in m (J ≥ 1).
    pub jammers: Vec<[f64; 3]>,
    /// h_kr for each device k: √ρ / D_k · a(q_k), M entries.
    pub device_irs: Vec<Vec<Complex64>>,
    /// h_jr for each jammer j: √ρ / D_j · a(q_j).
    pub jammer_irs: Vec<Vec<Complex64>>,
    /// Noise power σ² at the UAV, in W: read through [`Links::noise_floor_w`] and the
    /// other functions of the link model (`link.rs`).
    pub(crate) noise_w: f64,
    /// Transmit power p_j of each jammer, in W.
    pub jammer_power_w: Vec<f64>,
    /// Phase-shifter resolution b in bits (`None`: continuous phases).
    pub phase_bits: Option<u32>,
    /// The elements' reflection law: element i reflects β(θ_i) e^{jθ_i}.
    pub amplitude: Amplitude,
    /// The reflection coefficients of the practical phase update's levels
    /// ([`Amplitude::levels`]), formed once; empty under the ideal model.
    pub levels: Vec<Complex64>,
}

/// Gains of all slots: `device[k][n]` = `g_k[n]`, `jammer[j][n]` = `g_j[n]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Gains {
    /// `g_k[n] = |h_k[n]|²`, the linear power gain, indexed by device then slot.
    pub device: Vec<Vec<f64>>,
    /// `g_j[n]`, each jammer's linear power gain, indexed by jammer then slot.
    pub jammer: Vec<Vec<f64>>,
}

/// A source's channel at the reflection coefficients `u`: its direct link plus
/// Σ_i cascade\[i\] u_i (`cascade` from [`Links::cascade`], times whatever scale the caller
/// works in).
pub fn combine(direct: Complex64, cascade: &[Complex64], u: &[Complex64]) -> Complex64 {
    direct + cascade.iter().zip(u).map(|(b, x)| b * x).sum::<Complex64>()
}

impl Links {
    /// Builds the links of `scenario`, computing the source–IRS responses once.
    pub fn new(scenario: &Scenario) -> Links {
        let irs = IrsArray::of(scenario);
        let ref_gain = scenario.ref_gain();
        let to_irs = |p: &[f64; 3]| {
            let mut h = vec![Complex64::new(0.0, 0.0); irs.elements()];
            if !h.is_empty() {
                let d = irs.response(p, &mut h);
                let amplitude = ref_gain.sqrt() / d;
                h.iter_mut().for_each(|x| *x *= amplitude);
            }
            h
        };
        let jammers = scenario.jammer_list();
        Links {
            ref_gain,
            wavelength_m: scenario.wavelength_m,
            device_irs: scenario.device_positions.iter().map(to_irs).collect(),
            jammer_irs: jammers.iter().map(|j| to_irs(&j.position)).collect(),
            irs,
            devices: scenario.device_positions.clone(),
            jammers: jammers.iter().map(|j| j.position).collect(),
            noise_w: scenario.noise_w(),
            jammer_power_w: jammers.iter().map(|j| j.power_w()).collect(),
            phase_bits: scenario.irs_phase_bits,
            amplitude: Amplitude::of(scenario),
            levels: match Amplitude::of(scenario) {
                Amplitude::Ideal => Vec::new(),
                law => law.levels(),
            },
        }
    }

    /// Number of jammers J.
    pub fn jammer_count(&self) -> usize {
        self.jammers.len()
    }

    /// The jammers as sources, in order.
    pub fn jammer_sources(&self) -> impl Iterator<Item = Source> + use<> {
        (0..self.jammers.len()).map(Source::Jammer)
    }

    /// Number of IRS elements M (0 without an IRS).
    pub fn elements(&self) -> usize {
        self.irs.elements()
    }

    /// The position of `source`, in m.
    pub fn position(&self, source: Source) -> &[f64; 3] {
        match source {
            Source::Device(k) => &self.devices[k],
            Source::Jammer(j) => &self.jammers[j],
        }
    }

    /// h_xr: the source–IRS response.
    pub fn source_irs(&self, source: Source) -> &[Complex64] {
        match source {
            Source::Device(k) => &self.device_irs[k],
            Source::Jammer(j) => &self.jammer_irs[j],
        }
    }

    /// Direct link h = √ρ / D · exp(−j2πD/λ) from `source` to the UAV at `uav`.
    pub fn direct(&self, source: Source, uav: &[f64; 3]) -> Complex64 {
        let d = distance(self.position(source), uav);
        Complex64::from_polar(
            self.ref_gain.sqrt() / d,
            -2.0 * std::f64::consts::PI * d / self.wavelength_m,
        )
    }

    /// h_ru = √ρ / D · a(q) for the UAV at `uav`, into `out` (M entries).
    pub fn irs_uav(&self, uav: &[f64; 3], out: &mut [Complex64]) {
        if out.is_empty() {
            return;
        }
        let d = self.irs.response(uav, out);
        let amplitude = self.ref_gain.sqrt() / d;
        out.iter_mut().for_each(|x| *x *= amplitude);
    }

    /// The per-element cascade `b[i] = conj(h_xr[i]) · h_ru[i]`; the cascaded term is
    /// `Σ_i e^{jθ_i} b[i]`.
    pub fn cascade(&self, source: Source, irs_uav: &[Complex64], out: &mut [Complex64]) {
        for ((o, h_xr), h_ru) in out.iter_mut().zip(self.source_irs(source)).zip(irs_uav) {
            *o = h_xr.conj() * h_ru;
        }
    }

    /// The total channel `h_xu + Σ_i conj(h_xr[i]) β(θ_i) e^{jθ_i} h_ru[i]`, given h_ru; phases
    /// missing from `phases` (e.g. an empty vector) drop their elements' reflected paths.
    pub fn total_channel(
        &self,
        source: Source,
        uav: &[f64; 3],
        irs_uav: &[Complex64],
        phases: &[f64],
    ) -> Complex64 {
        self.total_channel_reflected(source, uav, irs_uav, &self.reflections(phases))
    }

    /// Each element's reflection coefficient β(θ_i) e^{jθ_i} at `phases`: what
    /// [`Links::total_channel_reflected`] takes, for callers that evaluate one phase vector
    /// at several positions or sources (one exponential per element instead of one per call).
    pub fn reflections(&self, phases: &[f64]) -> Vec<Complex64> {
        self.amplitude.reflections(phases)
    }

    /// [`Links::total_channel`] from the reflection coefficients ([`Links::reflections`]) of
    /// its phases: the same value, bit for bit.
    pub fn total_channel_reflected(
        &self,
        source: Source,
        uav: &[f64; 3],
        irs_uav: &[Complex64],
        reflections: &[Complex64],
    ) -> Complex64 {
        let cascaded: Complex64 = self
            .source_irs(source)
            .iter()
            .zip(irs_uav)
            .zip(reflections)
            .map(|((h_xr, h_ru), r)| h_xr.conj() * r * h_ru)
            .sum();
        self.direct(source, uav) + cascaded
    }

    /// g = |h_xu + h_xr^H Γ h_ru|² (Γ = diag(β(θ_i) e^{jθ_i})) for one UAV position and phase vector (M phases, or
    /// none when there is no IRS).
    pub fn gain(&self, source: Source, uav: &[f64; 3], phases: &[f64]) -> f64 {
        let mut irs_uav = vec![Complex64::new(0.0, 0.0); self.elements()];
        self.irs_uav(uav, &mut irs_uav);
        self.total_channel(source, uav, &irs_uav, phases).norm_sqr()
    }
}
