//! The GPU backend: the kernels under `crates/kernels/shaders/` ([`ShaderVariant`]) through wgpu, on
//! any adapter wgpu finds (a real GPU, or Mesa's lavapipe in software).
//!
//! # Precision: f32 on the device, f64 on the host
//! Everything with a large dynamic range or a large phase is formed on the host in f64 and
//! handed to the device as O(1) f32 numbers or as fixed-point turns:
//! - Phases never reach cos/sin as large numbers. A steering phase 2π(D + d(i_x φ_x +
//!   i_z φ_z))/λ is about 10⁴ rad at D = 300 m, λ = 0.2 m, where an f32 argument is only
//!   good to ~10⁻³ rad. The host reduces D/λ and the per-element steps dφ/λ modulo one turn
//!   in f64 and sends them as 2^-32-turn fixed point (the steps as 64-bit fractions,
//!   [`layout::Steering`]); the shader adds them in wrapping u32 arithmetic, which is exact
//!   reduction modulo 2π, and converts the sum once to an angle in [−π, π). Error of that
//!   angle: f64 reduction of the steps ≤ 2⁻⁵³ turn·(i_x + i_z) (≤ 1.2·10⁻⁸ rad for 2^24
//!   elements), fixed point ≤ 3·2⁻³² turn (4·10⁻⁹ rad), the i32 → f32 conversion ≤ 2⁻²⁵
//!   turn (1.9·10⁻⁷ rad) and the scaling to radians ≤ 2π·2⁻²⁴ rad (3.7·10⁻⁷ rad); in all
//!   |δψ| ≤ 6·10⁻⁷ rad for every element of every array size. Without the reduction, an
//!   f32 argument of 10⁴ rad alone is off by up to 5·10⁻⁴ rad. What remains is cos/sin
//!   itself, which Vulkan bounds only by 2⁻¹¹ absolute on [−π, π] (lavapipe and NVIDIA
//!   are near 10⁻⁷–10⁻⁶). The phases θ go the same way (f64 → turns, ≤ 7·10⁻¹⁰ rad).
//! - Amplitudes are scaled, never sent in absolute units or σ-scaled: the scenario's ranges
//!   admit g/σ² up to 1e80 and amplitudes from 1e-20 up, far outside f32's 1e-38 to 3e38.
//!   The channel gains scale each slot's and source's amplitudes so that the largest
//!   possible channel |h| + α M is 1; the phase update scales the numerator so and its
//!   denominator so that (|h_j| + α_j M)² + σ² is 1 (the noise term is then in (0, 1]), and
//!   the host undoes both in f64. The source–IRS responses are uploaded divided by their
//!   RMS magnitude, and the direct links, the cascade amplitudes, the norms and the Gram
//!   determinant of λ_max are formed in f64.
//! - Sums: each invocation adds at most M/W terms, then a W-way tree (W = 256 invocations per
//!   workgroup; the resident phase kernel's tiers use 64 to 1 024). A gain's relative
//!   error is then about (|δψ| + |δcos/sin| + log₂(M)·2⁻²⁴)·Σ|terms|/|Σ terms| — 10⁻⁶ for a
//!   co-phased IRS, larger only where the direct link and the IRS nearly cancel.
//!
//! What `tests/it/gpu_equivalence.rs` measures against the f64 CPU backend is reported in
//! `docs/gpu-bench.md`.
//!
//! # Resources
//! One `Context` per process (adapter, device, queue, pipelines), built on first use;
//! buffers live in a `Workspace` and grow, never shrink; [`GpuKernels`] derived for tests
//! share the context and have their own workspace. The responses of a scenario
//! are uploaded once and kept while the [`Links`] content is the same. Every resource is
//! labelled `irs.<stage>.<resource>`. Work is chunked over slots and (for the channel
//! gains) over elements so that no binding exceeds `max_storage_buffer_binding_size` and
//! no grid dimension exceeds `max_compute_workgroups_per_dimension` (65 535).
//!
//! # Layout
//! From the bottom up: `layout` (the host twins of the shader structs) and `shaders` (the
//! modules and their variants); `adapter` (which adapter), `buffers` (reused device
//! buffers), `pipelines`; `context` (the device and its pipelines); `responses` (the
//! uploaded source–IRS responses) and `workspace`; the two stages, `channel_gain` and
//! `phase_mm`; and here [`GpuKernels`], which routes each call to the device or, where f32
//! cannot resolve a slot, to the host ([`f32_range`]).

mod adapter;
mod buffers;
mod channel_gain;
mod context;
pub mod layout;
mod phase_mm;
mod pipelines;
mod responses;
#[cfg(test)]
mod shader_tests;
mod shaders;
mod workspace;

use std::sync::{Arc, Mutex, OnceLock};

use super::kernels::{Kernels, PhaseOutcome, PhaseSettings, PhaseTask, Precision, Profile};
use crate::error::{Error, Result};
use crate::model::{Gains, Links};
use context::{Context, context};
use num_complex::Complex64;
use workspace::Workspace;

pub use adapter::{AdapterSummary, adapters, quiet_vulkan_loader};
pub use phase_mm::{FAMILY_RESIDENT_MAX_ELEMENTS, PhaseProfile};
pub use shaders::{
    COMMON, PhaseKernel, RESIDENT_TIERS, ResidentTier, ShaderFamily, ShaderFile, ShaderVariant,
};

/// The buffers of the kernels [`GpuKernels::new`] returns, shared by all of them as the
/// context is; derived kernels have their own.
fn shared_workspace() -> Arc<Mutex<Workspace>> {
    static WORKSPACE: OnceLock<Arc<Mutex<Workspace>>> = OnceLock::new();
    WORKSPACE
        .get_or_init(|| Arc::new(Mutex::new(Workspace::new())))
        .clone()
}

/// The GPU kernels on the process's best adapter.
#[derive(Clone)]
pub struct GpuKernels {
    context: Arc<Context>,
    workspace: Arc<Mutex<Workspace>>,
    /// Slots computed on the host in f64 because f32 could not resolve them
    /// ([`f32_range`]).
    f64_slots: Arc<std::sync::atomic::AtomicUsize>,
}

impl GpuKernels {
    /// The best adapter wgpu finds, software ones included (lavapipe in CI).
    pub fn new() -> Result<GpuKernels> {
        Ok(GpuKernels {
            context: context()?,
            workspace: shared_workspace(),
            f64_slots: Default::default(),
        })
    }

    /// A real GPU only: a software adapter is reported as unavailable.
    pub fn hardware() -> Result<GpuKernels> {
        let kernels = GpuKernels::new()?;
        if kernels.adapter().software {
            return Err(Error::BackendUnavailable {
                backend: "gpu".into(),
                reason: format!(
                    "the best adapter, {} ({}), is a software implementation",
                    kernels.context.info.name,
                    kernels.adapter().device_type
                ),
            });
        }
        Ok(kernels)
    }

    /// The same device and pipelines with their own buffers, as if the device bound at most
    /// `bytes` per storage binding: forces the chunked paths on any adapter (tests).
    pub fn with_binding_limit(&self, bytes: u64) -> GpuKernels {
        self.derived(|c| c.limits.binding_bytes = bytes.min(c.limits.binding_bytes))
    }

    /// The same device and pipelines with their own buffers, running `kernel` for the phase
    /// update whatever the adapter (tests and benchmarks run both kernels on lavapipe).
    pub fn with_phase_kernel(&self, kernel: PhaseKernel) -> GpuKernels {
        self.derived(|c| c.phase_kernel = kernel)
    }

    /// The same device and pipelines with their own buffers, with phase-update dispatches of
    /// about `updates` element updates per workgroup instead of the defaults: forces slots
    /// across many dispatches on any adapter (tests).
    pub fn with_updates_per_dispatch(&self, updates: u32) -> GpuKernels {
        self.derived(|c| c.updates_per_dispatch = Some(updates.max(1)))
    }

    /// The same device and pipelines with their own buffers, with the robust phase step on
    /// these kernels (`on`) or on the host whatever the adapter: by default it runs here on
    /// a real GPU only (tests run it on lavapipe).
    pub fn with_robust_phases_on_device(&self, on: bool) -> GpuKernels {
        self.derived(|c| c.robust_on_device = on)
    }

    fn derived(&self, adjust: impl FnOnce(&mut Context)) -> GpuKernels {
        let mut context = (*self.context).clone();
        adjust(&mut context);
        GpuKernels {
            f64_slots: Default::default(),
            context: Arc::new(context),
            workspace: Arc::new(Mutex::new(Workspace::new())),
        }
    }

    /// The resident tier a phase update over `elements` elements (one jammer) runs on; `None`: it
    /// streams (a real GPU, or an array larger than every tier the adapter allows).
    pub fn resident_tier(&self, elements: usize) -> Option<ResidentTier> {
        phase_mm::tier(&self.context, elements, 1)
    }

    /// The largest storage binding the kernels size their chunks against.
    pub fn binding_limit(&self) -> u64 {
        self.context.limits.binding_bytes
    }

    /// The adapter these kernels run on.
    pub fn adapter(&self) -> AdapterSummary {
        AdapterSummary::of(&self.context.info)
    }

    /// The phase update with the time spent in the iterate dispatches measured apart from
    /// uploads, `start`, `finish` and readback (for the benchmark; the resident kernel's
    /// dispatches also start the slots and write their phases).
    pub fn phase_mm_profiled(
        &self,
        links: &Links,
        tasks: &[PhaseTask],
        settings: &PhaseSettings,
    ) -> Result<(Vec<PhaseOutcome>, PhaseProfile)> {
        let mut profile = PhaseProfile::default();
        let outcomes = phase_mm::run(
            &self.context,
            &self.workspace,
            links,
            tasks,
            settings,
            Some(&mut profile),
        )?;
        Ok((outcomes, profile))
    }
}

impl GpuKernels {
    /// How many slot computations (gains or phase tasks) this backend has run on the host
    /// in f64 because f32 could not resolve them ([`f32_range`]).
    pub fn f64_fallbacks(&self) -> usize {
        self.f64_slots.load(std::sync::atomic::Ordering::Relaxed)
    }

    fn count_f64(&self, slots: usize) {
        self.f64_slots
            .fetch_add(slots, std::sync::atomic::Ordering::Relaxed);
    }

    /// `device()`, or, when a slot of `positions` is out of f32's range, `host()` (the f64
    /// twin) for the whole batch, its slots counted.
    fn on_device_or_host<T>(
        &self,
        links: &Links,
        positions: &[[f64; 3]],
        device: impl FnOnce() -> Result<T>,
        host: impl FnOnce() -> T,
    ) -> Result<T> {
        if f32_range::slots_needing_f64(links, positions).is_empty() {
            return device();
        }
        self.count_f64(positions.len());
        Ok(host())
    }
}

impl std::fmt::Debug for GpuKernels {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuKernels")
            .field("adapter", &self.context.info.name)
            .finish()
    }
}

impl Kernels for GpuKernels {
    fn name(&self) -> String {
        let a = self.adapter();
        format!(
            "gpu (f32, {} via {}, {}{})",
            a.name,
            a.backend,
            a.device_type,
            if a.software { ", software" } else { "" }
        )
    }

    fn channel_gains(
        &self,
        links: &Links,
        positions: &[[f64; 3]],
        phases: &[Vec<f64>],
    ) -> Result<Gains> {
        let exact = f32_range::slots_needing_f64(links, positions);
        if exact.is_empty() {
            return channel_gain::run(&self.context, &self.workspace, links, positions, phases);
        }
        self.count_f64(exact.len());
        let (device, host) = f32_range::split(positions.len(), &exact);
        let pick = |idx: &[usize]| -> (Vec<[f64; 3]>, Vec<Vec<f64>>) {
            let q = idx.iter().map(|&i| positions[i]).collect();
            let t = idx
                .iter()
                .map(|&i| phases.get(i).cloned().unwrap_or_default())
                .collect();
            (q, t)
        };
        let (q_dev, t_dev) = pick(&device);
        let (q_host, t_host) = pick(&host);
        let on_device = channel_gain::run(&self.context, &self.workspace, links, &q_dev, &t_dev)?;
        let on_host = crate::backend::cpu::channel_gain::channel_gains(links, &q_host, &t_host);
        Ok(f32_range::merge_gains(
            positions.len(),
            (&device, on_device),
            (&host, on_host),
        ))
    }

    /// On the device, or (a batch with a slot out of f32's range) on the host's f64 twin.
    fn channels(
        &self,
        links: &Links,
        positions: &[[f64; 3]],
        phases: &[Vec<f64>],
    ) -> Result<Vec<Vec<Complex64>>> {
        self.on_device_or_host(
            links,
            positions,
            || channel_gain::channels(&self.context, &self.workspace, links, positions, phases),
            || crate::backend::cpu::channel_gain::channels(links, positions, phases),
        )
    }

    /// On the device, or (a batch with a slot out of f32's range) on the host's f64 twin.
    fn weighted_cascades(
        &self,
        links: &Links,
        positions: &[[f64; 3]],
        weights: &[Vec<Complex64>],
    ) -> Result<Vec<Vec<Complex64>>> {
        self.on_device_or_host(
            links,
            positions,
            || {
                let (context, workspace) = (&self.context, &self.workspace);
                channel_gain::weighted_cascades(context, workspace, links, positions, weights)
            },
            || crate::backend::cpu::channel_gain::weighted_cascades(links, positions, weights),
        )
    }

    /// f32; batches pay on a real GPU (by default; tests can say otherwise with
    /// [`GpuKernels::with_robust_phases_on_device`]).
    fn profile(&self) -> Profile {
        Profile {
            precision: Precision::F32,
            batches_pay: self.context.robust_on_device,
        }
    }

    fn phase_mm(
        &self,
        links: &Links,
        tasks: &[PhaseTask],
        settings: &PhaseSettings,
    ) -> Result<Vec<PhaseOutcome>> {
        let positions: Vec<[f64; 3]> = tasks.iter().map(|t| t.position).collect();
        let exact = f32_range::slots_needing_f64(links, &positions);
        if exact.is_empty() {
            return phase_mm::run(&self.context, &self.workspace, links, tasks, settings, None);
        }
        self.count_f64(exact.len());
        let (device, host) = f32_range::split(tasks.len(), &exact);
        let pick =
            |idx: &[usize]| -> Vec<PhaseTask> { idx.iter().map(|&i| tasks[i].clone()).collect() };
        let on_device = phase_mm::run(
            &self.context,
            &self.workspace,
            links,
            &pick(&device),
            settings,
            None,
        )?;
        let on_host = crate::backend::cpu::phase::solve_slots(links, &pick(&host), settings);
        let mut out: Vec<Option<PhaseOutcome>> = vec![None; tasks.len()];
        for (idx, results) in [(&device, on_device), (&host, on_host)] {
            for (&i, r) in idx.iter().zip(results) {
                out[i] = Some(r);
            }
        }
        Ok(out
            .into_iter()
            .map(|o| o.expect("every task is on one side"))
            .collect())
    }

    /// The starts chosen on the host in f64, then [`Kernels::phase_mm`].
    fn phase_mm_from_better(
        &self,
        links: &Links,
        tasks: &[PhaseTask],
        settings: &PhaseSettings,
    ) -> Result<Vec<PhaseOutcome>> {
        crate::backend::cpu::phase::phase_mm_from_host_better(self, links, tasks, settings)
    }
}

/// Where f32 on the device cannot give the f64 model's answer, and the split of a call
/// between the device and the host's f64 kernels.
///
/// Both kernels scale each slot so that its largest possible amplitude is 1 (see the module
/// docs), which keeps every number within f32's range. What scaling cannot fix is depth: a
/// jammer nulled by the IRS leaves a denominator Σ_j p_j g_j + σ² far below its largest
/// possible value, and f32 sums of M terms resolve that value only to about 1e-7 in
/// amplitude, 1e-14 in power. Once σ² is below [`F32_NOISE_FLOOR`](f32_range::F32_NOISE_FLOOR) of the largest possible
/// p_j g_j, the optimum can null the jammer deeper than f32 resolves (setup (b) with
/// ρ = 30 dB: the f32 phases lose 6 % of the EE), so such slots run on the host in f64.
/// At the paper's scenario the margin is 3e-5 (setup (b)) and no slot falls back.
pub mod f32_range {
    use crate::model::channel::Source;
    use crate::model::{Gains, Links};

    /// The smallest σ² / (largest possible Σ_j p_j g_j + σ²) a slot may have on the device.
    pub const F32_NOISE_FLOOR: f64 = 1e-10;

    /// The slots (indices into `positions`) whose noise term is below [`F32_NOISE_FLOOR`].
    pub fn slots_needing_f64(links: &Links, positions: &[[f64; 3]]) -> Vec<usize> {
        let m = links.elements();
        if m == 0 {
            return Vec::new(); // no IRS: both backends compute in f64 on the host
        }
        let rms_j: Vec<f64> = links
            .jammer_irs
            .iter()
            .map(|h| (h.iter().map(|z| z.norm_sqr()).sum::<f64>() / m as f64).sqrt())
            .collect();
        positions
            .iter()
            .enumerate()
            .filter(|(_, q)| {
                let dist = crate::geometry::distance(&links.irs.position, q);
                let bound = links.irs.amplitude_bound(q);
                let largest_sq: f64 = (0..links.jammer_count())
                    .map(|j| {
                        let cascade = rms_j[j] * links.ref_gain.sqrt() / dist * bound * m as f64;
                        let direct = links.direct(Source::Jammer(j), q).norm();
                        links.jammer_power_w[j] * (direct + cascade).powi(2)
                    })
                    .sum();
                links.noise_floor_w() < F32_NOISE_FLOOR * links.interference_w(largest_sq)
            })
            .map(|(i, _)| i)
            .collect()
    }

    /// (device indices, host indices) of `0..len`, given the sorted host indices.
    pub fn split(len: usize, host: &[usize]) -> (Vec<usize>, Vec<usize>) {
        let mut on_host = vec![false; len];
        host.iter().for_each(|&i| on_host[i] = true);
        ((0..len).filter(|&i| !on_host[i]).collect(), host.to_vec())
    }

    /// The gains of all `len` slots from the two parts.
    pub fn merge_gains(len: usize, a: (&[usize], Gains), b: (&[usize], Gains)) -> Gains {
        let devices = a.1.device.len();
        let jammers = a.1.jammer.len();
        let mut out = Gains {
            device: vec![vec![0.0; len]; devices],
            jammer: vec![vec![0.0; len]; jammers],
        };
        for (idx, part) in [a, b] {
            for (j, &i) in idx.iter().enumerate() {
                for (o, p) in out.jammer.iter_mut().zip(&part.jammer) {
                    o[i] = p[j];
                }
                for k in 0..devices {
                    out.device[k][i] = part.device[k][j];
                }
            }
        }
        out
    }
}
