//! Host twins of the structs in the files under `crates/kernels/shaders/`, byte for byte, and the fixed-point phase
//! format the shaders share with the host.
//!
//! Every struct here is `#[repr(C)]` with no implicit padding (`Pod`), and [`TWINS`] lists
//! its size and field offsets so that `tests/it/shaders.rs` can compare them with naga's layout
//! of the shader struct of the same name, with no adapter.

use std::f64::consts::TAU;
use std::mem::{offset_of, size_of};

use bytemuck::{Pod, Zeroable};

use crate::geometry::distance;
use crate::model::array::IrsArray;

/// Twin of `GainParams` in `crates/kernels/shaders/channel_gain/gains.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GainParams {
    /// Slots in this chunk.
    pub slots: u32,
    /// Sources K + J: the devices, then the jammers.
    pub sources: u32,
    /// Source groups of eight (the z extent of the `cascade_sums` grid).
    pub groups: u32,
    /// Elements along z, M_z (to split a flat element index into i_x, i_z).
    pub elements_z: u32,
    /// First IRS element of this element chunk.
    pub element_offset: u32,
    /// Elements in this element chunk.
    pub chunk_elements: u32,
    /// Elements each invocation adds up in `cascade_sums`.
    pub elements_per_thread: u32,
    /// Element workgroups of the whole array (partial sums per slot and source).
    pub total_workgroups: u32,
    /// The first element workgroup of this chunk.
    pub workgroup_offset: u32,
    /// 1: exact per-element distances ([`NearField`]); 0: the plane wave alone.
    pub near_field: u32,
    /// Element spacing d / λ, in wavelengths (used in the near field).
    pub spacing_wavelengths: f32,
    /// Padding to a multiple of 16 bytes.
    pub _pad: u32,
    /// The elements' reflection law.
    pub law: AmplitudeLaw,
}

/// Twin of `AmplitudeLaw` in `crates/kernels/shaders/common.wgsl`: the elements' reflection law
/// ([`Amplitude`](crate::model::amplitude::Amplitude)) in f32.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct AmplitudeLaw {
    /// 0: unit amplitude; 1: the practical law of the three fields below.
    pub practical: u32,
    /// β_min.
    pub min: f32,
    /// φ, in rad, reduced to [0, 2π).
    pub phase: f32,
    /// α.
    pub steepness: f32,
}

impl AmplitudeLaw {
    /// The law of `amplitude`.
    pub fn of(amplitude: &crate::model::amplitude::Amplitude) -> AmplitudeLaw {
        match amplitude {
            crate::model::amplitude::Amplitude::Ideal => AmplitudeLaw::default(),
            crate::model::amplitude::Amplitude::Practical(p) => AmplitudeLaw {
                practical: 1,
                min: p.min as f32,
                phase: p.phase_rad.rem_euclid(std::f64::consts::TAU) as f32,
                steepness: p.steepness as f32,
            },
        }
    }
}

/// Twin of `Steering` in `crates/kernels/shaders/common.wgsl`: the phase
/// of the IRS–UAV steering vector `a(q)[i]` in fixed-point turns (2^-32 of a turn),
/// `origin + i_x · step_x + i_z · step_z` modulo one turn, the steps as 64-bit fractions.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct Steering {
    /// Phase of element (0, 0), frac(−D/λ), in 2^-32 turns.
    pub origin: u32,
    /// High word of the per-i_x step frac(−d φ_x/λ), in 2^-32 turns.
    pub step_x_hi: u32,
    /// Low word of the per-i_x step (the next 32 bits of the fraction).
    pub step_x_lo: u32,
    /// High word of the per-i_z step frac(−d φ_z/λ), in 2^-32 turns.
    pub step_z_hi: u32,
    /// Low word of the per-i_z step.
    pub step_z_lo: u32,
}

/// Twin of `NearField` in `crates/kernels/shaders/common.wgsl`: what the
/// shaders need, besides [`Steering`], for the exact distance of every element to the UAV.
///
/// Element i sits at q_r − Δ_i, Δ_i = (i_x d, 0, i_z d). With w = q − q_r, D = ‖w‖,
/// u = w / D and ℓ_i = u·Δ_i (the plane wave's path difference, which [`Steering`] holds
/// exactly), the exact distance is d_i = D + ℓ_i + c_i with
/// c_i = ‖Δ_i × u‖² / (d_i + D + ℓ_i) ≥ 0 (from (d_i − D)(d_i + D) = 2w·Δ_i + ‖Δ_i‖²). Every
/// term of c_i is a sum of non-negative squares over a sum of non-negative lengths, so f32
/// computes it to a few units of its relative precision 2^-24: no large phase is ever formed
/// in f32, only the small correction c_i/λ, in wavelengths, which the shaders add to the
/// fixed-point steering phase ([`NearField::correction`] is their twin, for tests).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct NearField {
    /// x of u = (q − q_r) / D, the unit vector from the reference element to the node.
    pub u_x: f32,
    /// y of u.
    pub u_y: f32,
    /// z of u.
    pub u_z: f32,
    /// D / λ, the reference distance in wavelengths.
    pub dist_wavelengths: f32,
}

/// Twin of `GainSlot` in `crates/kernels/shaders/channel_gain/gains.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GainSlot {
    /// The IRS–UAV steering phases of the slot's UAV position.
    pub steering: Steering,
    /// The exact-distance terms of the same position (unused in the far field).
    pub near: NearField,
    /// Elements that have a phase in this slot; the others reflect nothing (the CPU zips the
    /// phases with the elements).
    pub phased_elements: u32,
}

/// Twin of `SourceLink` in `crates/kernels/shaders/channel_gain/gains.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SourceLink {
    /// The direct link h_xu of one slot and source, times the slot's scale, as (re, im).
    pub direct: [f32; 2],
    /// The cascade amplitude rms|h_xr| · √ρ/D_ru, times the same scale.
    pub alpha: f32,
    /// Padding to 16 bytes.
    pub _pad: u32,
}

/// Twin of `PhaseParams` in `crates/kernels/shaders/phase_mm/slot.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PhaseParams {
    /// IRS elements M.
    pub elements: u32,
    /// Elements along z, M_z.
    pub elements_z: u32,
    /// Tasks in this chunk (all of one device).
    pub tasks: u32,
    /// Most MM iterations per slot ([`PhaseSettings::max_iterations`](crate::backend::PhaseSettings::max_iterations)).
    pub max_iterations: u32,
    /// MM iterations each `iterate` dispatch runs.
    pub iterations_per_dispatch: u32,
    /// Stop a slot once an iteration raises its ratio by at most this fraction.
    pub tolerance: f32,
    /// Elements each invocation handles in `finish`.
    pub elements_per_thread: u32,
    /// Where jammer 0's response a_j starts in `jammer_irs` (jammer j's `jammer_stride` later).
    pub jammer_offset: u32,
    /// 1: exact per-element distances ([`NearField`]); 0: the plane wave alone.
    pub near_field: u32,
    /// Element spacing d / λ, in wavelengths (used in the near field).
    pub spacing_wavelengths: f32,
    /// 1: adapt the curvature factor ([`PhaseMethod::Adaptive`](crate::backend::PhaseMethod::Adaptive)); 0: plain MM.
    pub adaptive: u32,
    /// Elements from one jammer's response to the next in `jammer_irs`.
    pub jammer_stride: u32,
    /// The elements' reflection law (the practical one switches the element update).
    pub law: AmplitudeLaw,
}

/// Jammer entries of [`PhaseTask`] and [`SlotState`] (`MAX_JAMMERS` in the shader, checked
/// by `tests/it/shaders.rs`): the most a scenario may have.
pub const MAX_JAMMERS: usize = crate::scenario::MAX_JAMMERS;

/// Twin of `PhaseTask` in `crates/kernels/shaders/phase_mm/slot.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PhaseTask {
    /// The IRS–UAV steering phases of the task's UAV position.
    pub steering: Steering,
    /// The exact-distance terms of the same position (unused in the far field).
    pub near: NearField,
    /// 1: start from the uploaded phases; 0: co-phase with the direct link.
    pub has_init: u32,
    /// The device's direct link (device at 1 W), scaled so that |h_k| + α_k M is 1, as (re, im).
    pub c_k: [f32; 2],
    /// Each jammer's direct link times √p_j, scaled so that Σ_j (|h_j| + α_j M)² + σ² is 1
    /// (entries past J zero).
    pub c_j: [[f32; 2]; MAX_JAMMERS],
    /// The device's cascade amplitude, in the numerator's scale.
    pub alpha_k: f32,
    /// Where this task's device response a_k starts in `device_irs`.
    pub device_offset: u32,
    /// σ² in the denominator's scale, in (0, 1].
    pub noise: f32,
    /// ‖x_k‖² outside the span of the jammers' cascades
    /// ([`Spectrum::rest`](crate::backend::cpu::mm_slot::Spectrum::rest), host f64).
    pub rest: f32,
    /// Each jammer's cascade amplitude, in the denominator's scale.
    pub alpha_j: [f32; MAX_JAMMERS],
    /// The eigenvalues of Σ_j x̄_j x_jᵀ, largest first (host f64; in f32 the Gram matrix
    /// cancels when the jammer and device directions align).
    pub eigenvalues: [f32; MAX_JAMMERS],
    /// The device's weight on each eigenvector.
    pub weights: [f32; MAX_JAMMERS],
}

/// Twin of `SlotState` in `crates/kernels/shaders/phase_mm/slot.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SlotState {
    /// The signal amplitude s_k = c_k + x_kᵀv at the current iterate (scaled), as (re, im).
    pub s_k: [f32; 2],
    /// Each jammer's amplitude s_j = c_j + x_jᵀv at the current iterate (scaled).
    pub s_j: [[f32; 2]; MAX_JAMMERS],
    /// |s_k|² / (Σ_j |s_j|² + noise) at the current iterate, in the task's scale.
    pub ratio: f32,
    /// MM iterations run so far.
    pub iterations: u32,
    /// 0: running, 1: done, [`SLOT_FRESH`]: to be started by `iterate_resident`.
    pub done: u32,
    /// Which ping-pong buffer holds the current iterate (0: `u_even`, 1: `u_odd`).
    pub current: u32,
    /// The curvature factor of the next step (CPU twin:
    /// [`Curvature`](crate::backend::cpu::mm_slot::Curvature)).
    pub curvature: f32,
    /// Padding to a multiple of 8 bytes.
    pub _pad: u32,
}

/// Columns of a family point in [`FamilyState`]: the amplitudes, then their derivatives in
/// each of the 2J + 1 parameters (`MAX_COLUMNS` in the shader).
pub const MAX_COLUMNS: usize = 2 * MAX_JAMMERS + 2;

/// Twin of `FamilyState` in `crates/kernels/shaders/phase_family/track.wgsl`: the Gauss–Newton track of one slot's
/// family search (CPU twin: `Track` in `backend/cpu/phase_family.rs`), carried across
/// `iterate_family` dispatches. All zero before the first: no track yet.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct FamilyState {
    /// The track point's amplitudes (column 0: s_k, then each s_j) and their derivatives in
    /// each parameter (column 1 + a), scaled as [`SlotState`]'s, as (re, im).
    pub columns: [[[f32; 2]; MAX_JAMMERS + 1]; MAX_COLUMNS],
    /// The track's parameters (Re t_1, Im t_1, …, φ); entries past 2J + 1 unused.
    pub p: [f32; MAX_COLUMNS],
    /// The Levenberg–Marquardt damping.
    pub damping: f32,
    /// The ratio at the track's point, in the task's scale.
    pub ratio: f32,
    /// 1 once the track has started.
    pub started: u32,
    /// 1: the last Gauss–Newton trial was refused, so an MM step comes next.
    pub refused: u32,
}

/// `SlotState::done` of a slot `iterate_resident` is to start (`FRESH` in the shader).
pub const SLOT_FRESH: u32 = 2;

/// A host struct and the shader struct it mirrors.
#[derive(Clone, Copy, Debug)]
pub struct Twin {
    /// File under `crates/kernels/shaders/` that declares the struct.
    pub shader: &'static str,
    /// Name of the struct in the shader (and on the host).
    pub name: &'static str,
    /// `size_of` the host struct, in bytes.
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
        "channel_gain/gains.wgsl",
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
            near_field,
            spacing_wavelengths,
            _pad,
            law,
        }
    ),
    twin!(
        "common.wgsl",
        AmplitudeLaw {
            practical,
            min,
            phase,
            steepness
        }
    ),
    twin!(
        "common.wgsl",
        Steering {
            origin,
            step_x_hi,
            step_x_lo,
            step_z_hi,
            step_z_lo
        }
    ),
    twin!(
        "common.wgsl",
        NearField {
            u_x,
            u_y,
            u_z,
            dist_wavelengths
        }
    ),
    twin!(
        "channel_gain/gains.wgsl",
        GainSlot {
            steering,
            near,
            phased_elements
        }
    ),
    twin!(
        "channel_gain/gains.wgsl",
        SourceLink {
            direct,
            alpha,
            _pad
        }
    ),
    twin!(
        "phase_mm/slot.wgsl",
        PhaseParams {
            elements,
            elements_z,
            tasks,
            max_iterations,
            iterations_per_dispatch,
            tolerance,
            elements_per_thread,
            jammer_offset,
            near_field,
            spacing_wavelengths,
            adaptive,
            jammer_stride,
            law,
        }
    ),
    twin!(
        "phase_mm/slot.wgsl",
        PhaseTask {
            steering,
            near,
            has_init,
            c_k,
            c_j,
            alpha_k,
            device_offset,
            noise,
            rest,
            alpha_j,
            eigenvalues,
            weights,
        }
    ),
    twin!(
        "phase_mm/slot.wgsl",
        SlotState {
            s_k,
            s_j,
            ratio,
            iterations,
            done,
            current,
            curvature,
            _pad
        }
    ),
    twin!(
        "phase_family/track.wgsl",
        FamilyState {
            columns,
            p,
            damping,
            ratio,
            started,
            refused,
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
    /// The phase of a(uav) of `irs` (docs/model.md, "Element indexing and the far-field response"), reduced on the host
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

impl NearField {
    /// The terms for a node at `p` (f64 on the host, rounded once to f32).
    pub fn toward(irs: &IrsArray, p: &[f64; 3]) -> NearField {
        let r = &irs.position;
        let dist = distance(p, r);
        let u = |a: usize| ((p[a] - r[a]) / dist) as f32;
        NearField {
            u_x: u(0),
            u_y: u(1),
            u_z: u(2),
            dist_wavelengths: (dist / irs.wavelength_m) as f32,
        }
    }

    /// The shaders' `near_field_terms`, in the same f32 operations: element i's phase
    /// correction −c_i/λ in fixed-point turns (to add to [`Steering::turns`]) and its
    /// amplitude D / d_i; `spacing` is d / λ.
    pub fn correction(&self, i: u32, elements_z: u32, spacing: f32) -> (u32, f32) {
        let i_x = i / elements_z;
        let i_z = i - i_x * elements_z;
        let dx = i_x as f32 * spacing;
        let dz = i_z as f32 * spacing;
        let (ux, uy, uz) = (self.u_x, self.u_y, self.u_z);
        let dist = self.dist_wavelengths;
        let along = ux * dx + uz * dz;
        let (px, py, pz) = (dz * uy, dz * ux - dx * uz, dx * uy);
        let perp = px * px + py * py + pz * pz;
        let w = [dist * ux + dx, dist * uy, dist * uz + dz];
        let d_i = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let s = dist + along;
        let c = if s < 0.0 { d_i - s } else { perp / (d_i + s) };
        let frac = c - c.round_ties_even();
        let turns = (-frac * TURN as f32)
            .round_ties_even()
            .clamp(-2_147_483_648.0, 2_147_483_520.0) as i32 as u32;
        (turns, dist / d_i)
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
            channel: crate::scenario::IrsChannel::FarField,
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

    /// The f32 near-field terms against each element's exact f64 distance, for arrays from
    /// the paper's 15 × 10 to 2^20 elements and nodes from 1 m to 10 km (docs/model.md,
    /// "Near field", states the bound): the phase error stays within
    /// 2^-30 turn + 4 · 2^-24 · (c_i + ‖Δ_i‖²/D)/λ turns (measured: 1.9 · 2^-24 · …), the
    /// amplitude's relative error within 4 · 2^-24 · (D + ‖Δ_i‖)/d_i (measured: 2.4 · …).
    #[test]
    fn near_field_terms_stay_within_their_f32_bound() {
        use crate::scenario::IrsChannel;
        let shapes = [(15usize, 10usize), (240, 10), (1 << 17, 8), (1024, 1024)];
        let nodes = [
            [123.4, 56.7, 100.0],
            [190.0, 100.0, 0.0],
            [210.0, 100.0, 0.0],
            [205.5, 101.0, 2.5],
            [9000.0, -4000.0, 100.0],
            [-1e4, 3e3, 50.0],
        ];
        let mut worst_ratio: f64 = 0.0;
        let mut worst_amplitude: f64 = 0.0;
        for &(mx, mz) in &shapes {
            let irs = IrsArray {
                position: [205.0, 100.0, 3.0],
                elements_x: mx,
                elements_z: mz,
                spacing_m: 0.1,
                wavelength_m: 0.2,
                channel: IrsChannel::NearField,
            };
            let spacing = (irs.spacing_m / irs.wavelength_m) as f32;
            for p in &nodes {
                let (steering, dist) = Steering::toward(&irs, p);
                let near = NearField::toward(&irs, p);
                let m = mx * mz;
                let samples = (0..997)
                    .map(|s| (s * 7919 + 13) % m)
                    .chain([0, m - 1, mz - 1]);
                for i in samples {
                    let (ix, iz) = (i / mz, i % mz);
                    let d_i = distance(p, &irs.element(ix, iz));
                    let (correction, amplitude) = near.correction(i as u32, mz as u32, spacing);
                    let turns = steering.turns(i as u32, mz as u32).wrapping_add(correction);
                    let got = turns_to_radians(turns) / TAU;
                    let want = (-d_i / irs.wavelength_m).rem_euclid(1.0);
                    let err = (got - want).rem_euclid(1.0);
                    let err = err.min(1.0 - err);
                    // c_i = d_i − D − ℓ_i, in f64 (where its cancellation costs nothing).
                    let delta = [ix as f64 * irs.spacing_m, 0.0, iz as f64 * irs.spacing_m];
                    let along: f64 = (0..3)
                        .map(|a| (p[a] - irs.position[a]) / dist * delta[a])
                        .sum();
                    let delta_sq: f64 = delta.iter().map(|x| x * x).sum();
                    let c = d_i - dist - along;
                    let scale = (c + delta_sq / dist) / irs.wavelength_m;
                    let bound = 2f64.powi(-30) + 4.0 * 2f64.powi(-24) * scale;
                    let excess = (err - 2f64.powi(-30)).max(0.0);
                    worst_ratio = worst_ratio.max(excess / (2f64.powi(-24) * scale));
                    assert!(
                        err <= bound,
                        "M = {mx} x {mz}, node {p:?}, element ({ix}, {iz}): phase off by {err} turn > {bound}"
                    );
                    let amp_err = (amplitude as f64 - dist / d_i).abs() / (dist / d_i);
                    let amp_scale = (dist + delta_sq.sqrt()) / d_i;
                    worst_amplitude = worst_amplitude.max(amp_err / (2f64.powi(-24) * amp_scale));
                    assert!(
                        amp_err <= 4.0 * 2f64.powi(-24) * amp_scale,
                        "M = {mx} x {mz}, node {p:?}, element ({ix}, {iz}): amplitude off by {amp_err}"
                    );
                }
            }
        }
        eprintln!(
            "worst phase error / (2^-24 (c + |Δ|²/D)/λ): {worst_ratio:.3}; amplitude {worst_amplitude:.2e}"
        );
    }
}
