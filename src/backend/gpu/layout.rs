//! Host twins of the structs in `shaders/*.wgsl`, byte for byte, and the fixed-point phase
//! format the shaders share with the host.
//!
//! Every struct here is `#[repr(C)]` with no implicit padding (`Pod`), and [`TWINS`] lists
//! its size and field offsets so that `tests/shaders.rs` can compare them with naga's layout
//! of the shader struct of the same name, with no adapter.

use std::f64::consts::TAU;
use std::mem::{offset_of, size_of};

use bytemuck::{Pod, Zeroable};

use crate::model::geometry::{IrsArray, distance};

/// Twin of `GainParams` in `shaders/channel_gain.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct GainParams {
    pub slots: u32,
    pub sources: u32,
    pub groups: u32,
    pub elements_z: u32,
    pub element_offset: u32,
    pub chunk_elements: u32,
    pub elements_per_thread: u32,
    pub total_workgroups: u32,
    pub workgroup_offset: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

/// Twin of `Steering` in `shaders/channel_gain.wgsl` and `shaders/phase_mm.wgsl`: the phase
/// of the IRS–UAV steering vector a(q)[i] in fixed-point turns (2^-32 of a turn),
/// `origin + i_x · step_x + i_z · step_z` modulo one turn, the steps as 64-bit fractions.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct Steering {
    pub origin: u32,
    pub step_x_hi: u32,
    pub step_x_lo: u32,
    pub step_z_hi: u32,
    pub step_z_lo: u32,
}

/// Twin of `GainSlot` in `shaders/channel_gain.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct GainSlot {
    pub steering: Steering,
    /// Elements that have a phase in this slot; the others reflect nothing (the CPU zips the
    /// phases with the elements).
    pub phased_elements: u32,
}

/// Twin of `SourceLink` in `shaders/channel_gain.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SourceLink {
    pub direct: [f32; 2],
    pub alpha: f32,
    pub _pad: u32,
}

/// Twin of `PhaseParams` in `shaders/phase_mm.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PhaseParams {
    pub elements: u32,
    pub elements_z: u32,
    pub tasks: u32,
    pub max_iterations: u32,
    pub iterations_per_dispatch: u32,
    pub tolerance: f32,
    pub elements_per_thread: u32,
    pub jammer_offset: u32,
}

/// Twin of `PhaseTask` in `shaders/phase_mm.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PhaseTask {
    pub steering: Steering,
    pub has_init: u32,
    pub c_k: [f32; 2],
    pub c_j: [f32; 2],
    pub alpha_k: f32,
    pub alpha_j: f32,
    pub norm_k: f32,
    pub norm_j: f32,
    pub gram_det: f32,
    pub device_offset: u32,
}

/// Twin of `SlotState` in `shaders/phase_mm.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SlotState {
    pub s_k: [f32; 2],
    pub s_j: [f32; 2],
    pub ratio: f32,
    pub iterations: u32,
    pub done: u32,
    pub current: u32,
}

/// `SlotState::done` of a slot `iterate_resident` is to start (`FRESH` in the shader).
pub const SLOT_FRESH: u32 = 2;

/// A host struct and the shader struct it mirrors.
#[derive(Clone, Copy, Debug)]
pub struct Twin {
    /// File under `shaders/`.
    pub shader: &'static str,
    /// Name of the struct in the shader (and on the host).
    pub name: &'static str,
    pub size: usize,
    /// (field, byte offset) in declaration order.
    pub fields: &'static [(&'static str, usize)],
}

macro_rules! twin {
    ($shader:literal, $ty:ident { $($field:ident),* $(,)? }) => {
        Twin {
            shader: $shader,
            name: stringify!($ty),
            size: size_of::<$ty>(),
            fields: &[$((stringify!($field), offset_of!($ty, $field))),*],
        }
    };
}

/// Every host/shader struct pair.
pub const TWINS: &[Twin] = &[
    twin!(
        "channel_gain.wgsl",
        GainParams {
            slots,
            sources,
            groups,
            elements_z,
            element_offset,
            chunk_elements,
            elements_per_thread,
            total_workgroups,
            workgroup_offset,
            _pad0,
            _pad1,
            _pad2,
        }
    ),
    twin!(
        "channel_gain.wgsl",
        Steering {
            origin,
            step_x_hi,
            step_x_lo,
            step_z_hi,
            step_z_lo
        }
    ),
    twin!(
        "channel_gain.wgsl",
        GainSlot {
            steering,
            phased_elements
        }
    ),
    twin!(
        "channel_gain.wgsl",
        SourceLink {
            direct,
            alpha,
            _pad
        }
    ),
    twin!(
        "phase_mm.wgsl",
        PhaseParams {
            elements,
            elements_z,
            tasks,
            max_iterations,
            iterations_per_dispatch,
            tolerance,
            elements_per_thread,
            jammer_offset,
        }
    ),
    twin!(
        "phase_mm.wgsl",
        Steering {
            origin,
            step_x_hi,
            step_x_lo,
            step_z_hi,
            step_z_lo
        }
    ),
    twin!(
        "phase_mm.wgsl",
        PhaseTask {
            steering,
            has_init,
            c_k,
            c_j,
            alpha_k,
            alpha_j,
            norm_k,
            norm_j,
            gram_det,
            device_offset,
        }
    ),
    twin!(
        "phase_mm.wgsl",
        SlotState {
            s_k,
            s_j,
            ratio,
            iterations,
            done,
            current
        }
    ),
];

const TURN: f64 = 4_294_967_296.0; // 2^32
const TURN_64: f64 = 18_446_744_073_709_551_616.0; // 2^64

/// θ in fixed-point turns: reduced modulo 2π in f64, then rounded to 2^-32 of a turn
/// (error ≤ 2^-33 turn = 7.3e-10 rad).
pub fn radians_to_turns(theta: f64) -> u32 {
    let t = (theta / TAU).rem_euclid(1.0);
    (t * TURN).round() as u64 as u32 // 2^32 wraps to 0: the same angle
}

/// The angle of fixed-point turns `t`, in [−π, π).
pub fn turns_to_radians(t: u32) -> f64 {
    (t as i32) as f64 * (TAU / TURN)
}

/// `cycles` modulo one, as a 64-bit binary fraction (hi word, lo word).
fn fraction_64(cycles: f64) -> (u32, u32) {
    let f = cycles.rem_euclid(1.0);
    let bits = (f * TURN_64) as u64; // saturates at 1.0 - ε, which is the same angle as 0
    ((bits >> 32) as u32, bits as u32)
}

impl Steering {
    /// The phase of a(uav) of `irs` (MODEL.md, "Geometry of the IRS"), reduced on the host
    /// in f64: exp(−j2π(D + d(i_x φ_x + i_z φ_z))/λ). Also returns D.
    pub fn toward(irs: &IrsArray, uav: &[f64; 3]) -> (Steering, f64) {
        let r = &irs.position;
        let dist = distance(uav, r);
        let phi_x = (uav[0] - r[0]) / dist;
        let phi_z = (uav[2] - r[2]) / dist;
        let origin = ((-dist / irs.wavelength_m).rem_euclid(1.0) * TURN).round() as u64 as u32;
        let (step_x_hi, step_x_lo) = fraction_64(-irs.spacing_m * phi_x / irs.wavelength_m);
        let (step_z_hi, step_z_lo) = fraction_64(-irs.spacing_m * phi_z / irs.wavelength_m);
        (
            Steering {
                origin,
                step_x_hi,
                step_x_lo,
                step_z_hi,
                step_z_lo,
            },
            dist,
        )
    }

    /// The shader's `steering_turns`, for tests of the host reduction.
    pub fn turns(&self, i: u32, elements_z: u32) -> u32 {
        let i_x = i / elements_z;
        let i_z = i - i_x * elements_z;
        let mul_hi = |a: u32, b: u32| ((a as u64 * b as u64) >> 32) as u32;
        self.origin
            .wrapping_add(i_x.wrapping_mul(self.step_x_hi))
            .wrapping_add(mul_hi(i_x, self.step_x_lo))
            .wrapping_add(i_z.wrapping_mul(self.step_z_hi))
            .wrapping_add(mul_hi(i_z, self.step_z_lo))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;

    #[test]
    fn turns_round_trip_within_half_a_step() {
        for &theta in &[0.0, 1.0, -3.1, std::f64::consts::PI, 100.0, -1e4, TAU] {
            let back = turns_to_radians(radians_to_turns(theta));
            let diff = (back - theta).rem_euclid(TAU);
            let diff = diff.min(TAU - diff);
            assert!(diff <= TAU / TURN, "θ = {theta}: off by {diff}");
        }
    }

    #[test]
    fn fixed_point_steering_matches_the_f64_response() {
        // An elongated array, so that i_x reaches 2^17: the 64-bit steps keep the phase
        // error at the f64 level for every element.
        let irs = IrsArray {
            position: [205.0, 100.0, 3.0],
            elements_x: 1 << 17,
            elements_z: 8,
            spacing_m: 0.1,
            wavelength_m: 0.2,
        };
        let uav = [123.4, 56.7, 100.0];
        let (steering, dist) = Steering::toward(&irs, &uav);
        let k = TAU / irs.wavelength_m;
        let phi_x = (uav[0] - irs.position[0]) / dist;
        let phi_z = (uav[2] - irs.position[2]) / dist;
        for &(ix, iz) in &[(0u32, 0u32), (1, 7), (1000, 3), ((1 << 17) - 1, 7)] {
            let exact = Complex64::from_polar(1.0, -k * dist)
                * Complex64::from_polar(1.0, -k * irs.spacing_m * phi_x * ix as f64)
                * Complex64::from_polar(1.0, -k * irs.spacing_m * phi_z * iz as f64);
            let i = ix * irs.elements_z as u32 + iz;
            let fixed = Complex64::from_polar(
                1.0,
                turns_to_radians(steering.turns(i, irs.elements_z as u32)),
            );
            assert!((exact - fixed).norm() < 1e-8, "element ({ix}, {iz})");
        }
    }
}
