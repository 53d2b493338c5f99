//! The link model, in one place: the served device's signal over everything else the UAV
//! hears in its slot, the jammers and the receiver's noise (docs/model.md, "SINR, rate and
//! throughput").
//!
//! Every SINR the tool computes goes through these functions: the exact metrics, the check,
//! `evaluate`, the plots, the robust draws and every block's model of the slot. The blocks
//! that work in a scaled frame (the phase kernels, the trajectory's bound) take their unit
//! from [`Links::noise_floor_w`] and use [`interference`] in that frame; the shaders' twin is
//! `interference` in `crates/kernels/shaders/common.wgsl`.

use super::channel::{Gains, Links};

/// The SINR's denominator in any frame: the jamming at the UAV plus the noise floor (σ² in
/// W, or 1 in a frame scaled by σ²).
pub fn interference(jamming: f64, floor: f64) -> f64 {
    jamming + floor
}

impl Links {
    /// What the denominator of the SINR holds besides the jamming: the receiver's noise
    /// power σ², in W.
    pub fn noise_floor_w(&self) -> f64 {
        self.noise_w
    }

    /// The SINR's denominator: the jamming power Σ_j p_j g_j at the UAV plus the
    /// [noise floor](Links::noise_floor_w), in W.
    pub fn interference_w(&self, jamming_w: f64) -> f64 {
        self.interference_amplified_w(jamming_w, 0.0)
    }

    /// The SINR's denominator with an active IRS: the jamming, the elements' amplified noise
    /// σ_v² Σ_m |g_m u_m|² (`irs_noise_w`, from
    /// [`ActiveIrs::irs_noise_w`](super::active::ActiveIrs::irs_noise_w)) and σ², in W. With
    /// no IRS noise it is jamming + σ², bit for bit: the passive [`Links::interference_w`].
    pub fn interference_amplified_w(&self, jamming_w: f64, irs_noise_w: f64) -> f64 {
        interference(jamming_w, self.noise_floor_w() + irs_noise_w)
    }

    /// SINR = p g_k / (Σ_j p_j g_j + σ²), given the jamming power Σ_j p_j g_j in W.
    pub fn sinr(&self, power_w: f64, device_gain: f64, jamming_w: f64) -> f64 {
        power_w * device_gain / self.interference_w(jamming_w)
    }

    /// The jamming power Σ_j p_j g_j at the UAV at `uav` with `phases`, in W.
    pub fn jamming_w(&self, uav: &[f64; 3], phases: &[f64]) -> f64 {
        self.jammer_sources()
            .zip(&self.jammer_power_w)
            .map(|(j, p)| p * self.gain(j, uav, phases))
            .sum()
    }
}

impl Gains {
    /// The jamming power at the UAV in slot n, `Σ_j p_j g_j[n]`, in W.
    pub fn jamming_w(&self, links: &Links, n: usize) -> f64 {
        self.jammer
            .iter()
            .zip(&links.jammer_power_w)
            .map(|(g, p)| p * g[n])
            .sum()
    }

    /// The SINR of device `k` in slot `n` at the transmit power `power_w`: with a power of
    /// 1 W, the SINR per watt r_k\[n\] that the power and schedule blocks work with.
    pub fn sinr(&self, links: &Links, power_w: f64, k: usize, n: usize) -> f64 {
        links.sinr(power_w, self.device[k][n], self.jamming_w(links, n))
    }
}
