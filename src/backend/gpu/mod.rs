//! The GPU backend: the kernels under `shaders/` ([`ShaderVariant`]) through wgpu, on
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
//! What `tests/gpu_equivalence.rs` measures against the f64 CPU backend is reported in
//! `docs/gpu-bench.md`.
//!
//! # Resources
//! One `Context` per process (instance, adapter, device, queue, pipelines), built on first
//! use; buffers live in a `Workspace` and grow, never shrink. The responses of a scenario
//! are uploaded once and kept while the [`Links`] content is the same. Every resource is
//! labelled `irs.<stage>.<resource>`. Work is chunked over slots and (for the channel
//! gains) over elements so that no binding exceeds `max_storage_buffer_binding_size` and
//! no grid dimension exceeds `max_compute_workgroups_per_dimension` (65 535).

mod channel_gain;
pub mod layout;
mod phase_mm;
mod responses;
mod shaders;

use std::sync::{Arc, Mutex, OnceLock};

use super::{Kernels, PhaseOutcome, PhaseSettings, PhaseTask};
use crate::error::{Error, Result};
use crate::model::{Gains, Links};

pub use phase_mm::{FAMILY_RESIDENT_MAX_ELEMENTS, PhaseKernel, PhaseProfile};
pub use shaders::{COMMON, RESIDENT_TIERS, ResidentTier, ShaderFamily, ShaderFile, ShaderVariant};

use shaders::WORKGROUP_SIZE;
/// The bindings of the channel gains' module in binding order, all storage buffers.
const CHANNEL_GAIN_BINDINGS: [Binding; 7] = {
    use Binding::{Read, ReadWrite};
    [Read, Read, Read, Read, ReadWrite, Read, ReadWrite]
};
/// The bindings of the phase modules in binding order, all storage buffers (`params`
/// included: see its comment in `shaders/phase_mm/slot.wgsl`); the streaming and resident
/// modules leave the last (the family search's `families`) unused.
const PHASE_MM_BINDINGS: [Binding; 9] = {
    use Binding::{Read, ReadWrite};
    [
        Read, Read, Read, Read, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite,
    ]
};
/// Storage buffers per shader stage the kernels need.
const STORAGE_BUFFERS: u32 = if PHASE_MM_BINDINGS.len() > CHANNEL_GAIN_BINDINGS.len() {
    PHASE_MM_BINDINGS.len() as u32
} else {
    CHANNEL_GAIN_BINDINGS.len() as u32
};

/// What to install when no adapter exists.
const INSTALL_HINT: &str = "install a Vulkan driver: on Debian/Ubuntu `apt-get install \
    mesa-vulkan-drivers libvulkan1` gives lavapipe (software), or install your GPU's driver; \
    WGPU_BACKEND (vulkan, metal, dx12, gl) restricts which APIs are tried";

/// One adapter as wgpu reports it.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct AdapterSummary {
    /// The adapter's name (e.g. `NVIDIA H100 80GB HBM3`, `llvmpipe (LLVM 15.0.7, 256 bits)`).
    pub name: String,
    /// The graphics API wgpu drives it through (`Vulkan`, `Metal`, `Dx12`, `Gl`).
    pub backend: String,
    /// wgpu's device type (`DiscreteGpu`, `IntegratedGpu`, `Cpu`, ...).
    pub device_type: String,
    /// The driver's name.
    pub driver: String,
    /// The driver's version details.
    pub driver_info: String,
    /// A CPU (software) implementation such as lavapipe or llvmpipe.
    pub software: bool,
}

impl AdapterSummary {
    fn of(info: &wgpu::AdapterInfo) -> AdapterSummary {
        AdapterSummary {
            name: info.name.clone(),
            backend: format!("{:?}", info.backend),
            device_type: format!("{:?}", info.device_type),
            driver: info.driver.clone(),
            driver_info: info.driver_info.clone(),
            software: !is_hardware(info.device_type),
        }
    }
}

/// Real GPUs. `Other` is not trusted to be one; `auto` falls back to the CPU for it.
fn is_hardware(kind: wgpu::DeviceType) -> bool {
    matches!(
        kind,
        wgpu::DeviceType::DiscreteGpu
            | wgpu::DeviceType::IntegratedGpu
            | wgpu::DeviceType::VirtualGpu
    )
}

/// Lower is better: hardware before software, then the explicit APIs before GL.
fn rank(info: &wgpu::AdapterInfo) -> (u8, u8) {
    let kind = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    };
    let api = match info.backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        wgpu::Backend::Gl => 1,
        _ => 2,
    };
    (kind, api)
}

/// The APIs tried: WGPU_BACKEND when set (e.g. `vulkan`, `gl`), else the primary ones
/// (Vulkan, Metal, DX12); GL compute is opt-in.
fn backends() -> wgpu::Backends {
    wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY)
}

/// Points XDG_RUNTIME_DIR at a private directory when it is unset.
///
/// The Vulkan loader and Mesa print `error: XDG_RUNTIME_DIR is invalid or not set` (twice)
/// when it is unset, as on servers and in containers; they only need a private directory.
/// This keeps that noise out and real errors visible. Does nothing when the variable is set
/// or the directory cannot be made private.
///
/// # Safety
/// It sets an environment variable: call it before any other thread exists (first thing in
/// `main`), as [`std::env::set_var`] requires.
#[cfg(unix)]
pub unsafe fn quiet_vulkan_loader() {
    use std::os::unix::fs::PermissionsExt;
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    let dir = std::env::temp_dir().join("irs-uav-runtime");
    let private = std::fs::create_dir_all(&dir).is_ok()
        && std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).is_ok();
    if private {
        // SAFETY: the caller guarantees that no other thread exists.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
}

/// Does nothing: only Unix desktops' Vulkan loaders read XDG_RUNTIME_DIR.
///
/// # Safety
/// None needed; unsafe only to match the Unix version.
#[cfg(not(unix))]
pub unsafe fn quiet_vulkan_loader() {}

/// A WGPU_BACKEND that names no API is an error of its own, not "no adapter found".
fn check_backend_env() -> std::result::Result<(), String> {
    match std::env::var("WGPU_BACKEND") {
        Ok(requested) if wgpu::Backends::from_comma_list(&requested).is_empty() => Err(format!(
            "WGPU_BACKEND={requested} names no wgpu backend; use a comma-separated list of \
             vulkan, metal, dx12 and gl, or unset it"
        )),
        _ => Ok(()),
    }
}

/// The instance, honouring WGPU_BACKEND (and WGPU_DEBUG, WGPU_VALIDATION, ...).
fn instance() -> wgpu::Instance {
    let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    descriptor.backends = backends();
    wgpu::Instance::new(descriptor)
}

fn enumerate(instance: &wgpu::Instance) -> Vec<wgpu::Adapter> {
    let mut adapters = pollster::block_on(instance.enumerate_adapters(backends()));
    adapters.sort_by_key(|a| rank(&a.get_info()));
    adapters
}

/// Every adapter wgpu sees, best first (the first is what `--backend gpu` uses).
pub fn adapters() -> Vec<AdapterSummary> {
    enumerate(&instance())
        .iter()
        .map(|a| AdapterSummary::of(&a.get_info()))
        .collect()
}

/// Limits the kernels size their buffers and grids against.
#[derive(Clone, Copy, Debug)]
struct DeviceLimits {
    /// The largest storage binding (also bounded by the largest buffer).
    binding_bytes: u64,
    /// The largest buffer (the readback staging buffer holds several bindings' worth).
    buffer_bytes: u64,
    workgroups_per_dimension: u32,
    invocations_per_workgroup: u32,
    workgroup_storage_bytes: u32,
}

/// A compute pipeline per entry point, all sharing one bind group layout per shader.
#[derive(Clone)]
struct Stage {
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    pipelines: Vec<(&'static str, wgpu::ComputePipeline)>,
}

/// A shader module with bounds checks on and naga's forced loop bounds off.
fn shader_module(device: &wgpu::Device, label: &str, source: &str) -> wgpu::ShaderModule {
    let descriptor = wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    };
    // Bounds checks stay on. The forced loop bound (a counter naga adds to every loop
    // against drivers that assume forward progress) halves lavapipe's throughput.
    // SAFETY: every loop in both shaders terminates: each runs to a count taken from the
    // params (elements, elements per thread, iterations per dispatch) or a constant, or
    // halves a stride to zero, or (the family search's `plan`) multiplies a damping of at
    // least 1e-12 by 4 until it passes 1e12 or is NaN; none depends on data that could keep
    // it going.
    unsafe {
        device.create_shader_module_trusted(
            descriptor,
            wgpu::ShaderRuntimeChecks {
                force_loop_bounding: false,
                ..wgpu::ShaderRuntimeChecks::checked()
            },
        )
    }
}

impl Stage {
    fn new(
        device: &wgpu::Device,
        stage: &'static str,
        source: &str,
        bindings: &[Binding],
        entry_points: &[&'static str],
    ) -> Stage {
        let module = shader_module(device, &format!("irs.{stage}.shader"), source);
        let entries: Vec<wgpu::BindGroupLayoutEntry> = bindings
            .iter()
            .zip(0..)
            .map(|(&kind, binding)| wgpu::BindGroupLayoutEntry {
                binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage {
                        read_only: kind == Binding::Read,
                    },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            })
            .collect();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(&format!("irs.{stage}.bind_group_layout")),
            entries: &entries,
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(&format!("irs.{stage}.pipeline_layout")),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipelines = entry_points
            .iter()
            .map(|&entry| {
                let label = format!("irs.{stage}.{entry}");
                (
                    entry,
                    compute_pipeline(device, &label, &pipeline_layout, &module, entry),
                )
            })
            .collect();
        Stage {
            layout,
            pipeline_layout,
            pipelines,
        }
    }

    /// A pipeline for `entry` of another source with this stage's bindings (a specialized
    /// copy of the stage's shader).
    fn specialized(
        &self,
        device: &wgpu::Device,
        label: &str,
        source: &str,
        entry: &str,
    ) -> wgpu::ComputePipeline {
        let module = shader_module(device, label, source);
        compute_pipeline(device, label, &self.pipeline_layout, &module, entry)
    }

    /// The pipeline of `entry`, if the stage compiled it at context creation.
    fn pipeline(&self, entry: &str) -> Option<&wgpu::ComputePipeline> {
        self.pipelines
            .iter()
            .find(|(name, _)| *name == entry)
            .map(|(_, pipeline)| pipeline)
    }
}

fn compute_pipeline(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    entry: &str,
) -> wgpu::ComputePipeline {
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
        module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Binding {
    Read,
    ReadWrite,
}

/// A buffer kept across calls, reallocated only when a call needs more.
struct Reusable {
    label: &'static str,
    usage: wgpu::BufferUsages,
    buffer: Option<wgpu::Buffer>,
}

impl Reusable {
    fn new(label: &'static str, usage: wgpu::BufferUsages) -> Reusable {
        Reusable {
            label,
            usage,
            buffer: None,
        }
    }

    /// A buffer of at least `bytes` (rounded up to 256, grown by at least doubling up to
    /// `cap`).
    fn ensure(&mut self, device: &wgpu::Device, bytes: u64, cap: u64) -> &wgpu::Buffer {
        let bytes = bytes.max(4).next_multiple_of(256);
        let current = self.buffer.as_ref().map_or(0, |b| b.size());
        if current < bytes {
            let size = (current * 2).clamp(bytes, cap.max(bytes));
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size,
                usage: self.usage,
                mapped_at_creation: false,
            }));
        }
        self.buffer.as_ref().expect("allocated above")
    }

    fn get(&self) -> &wgpu::Buffer {
        self.buffer
            .as_ref()
            .expect("ensure() is called before the buffer is bound")
    }
}

/// `bytes` of `buffer` from its start, as a binding.
fn bind(buffer: &wgpu::Buffer, bytes: u64) -> wgpu::BindingResource<'_> {
    bind_range(buffer, 0, bytes)
}

/// `bytes` of `buffer` from `offset` (a multiple of 256), as a binding.
fn bind_range(buffer: &wgpu::Buffer, offset: u64, bytes: u64) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer,
        offset,
        size: wgpu::BufferSize::new(bytes.max(4).next_multiple_of(4)),
    })
}

/// Splits `workgroups` into a grid (x, y) with x, y ≤ `max`; shaders index y · x_extent + x.
fn grid(workgroups: u32, max: u32) -> (u32, u32) {
    let x = workgroups.clamp(1, max);
    (x, workgroups.div_ceil(x).max(1))
}

/// Buffers reused across calls, and the responses of the current scenario.
struct Workspace {
    responses: Option<responses::Responses>,
    gain: channel_gain::Buffers,
    phase: phase_mm::Buffers,
    staging: Reusable,
}

impl Workspace {
    fn new() -> Workspace {
        Workspace {
            responses: None,
            gain: channel_gain::Buffers::new(),
            phase: phase_mm::Buffers::new(),
            staging: Reusable::new(
                "irs.readback.staging",
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
        }
    }
}

/// The per-process GPU state.
struct Context {
    info: wgpu::AdapterInfo,
    device: wgpu::Device,
    queue: wgpu::Queue,
    limits: DeviceLimits,
    channel_gain: Stage,
    phase_mm: Stage,
    /// Which phase kernel runs (the resident one only where a tier fits the array).
    phase_kernel: PhaseKernel,
    /// The phase kernels compiled on first use (`iterate_resident` of each tier, and every
    /// kernel for a number of jammers other than one), by label.
    variants: Arc<Mutex<Vec<(String, wgpu::ComputePipeline)>>>,
    /// Element updates per workgroup and phase-update dispatch, if not the kernel's default.
    updates_per_dispatch: Option<u32>,
    /// Errors wgpu reported outside any call's control (validation, out of memory).
    errors: Arc<Mutex<Vec<String>>>,
    workspace: Mutex<Workspace>,
}

impl Context {
    fn new() -> std::result::Result<Context, String> {
        check_backend_env()?;
        let instance = instance();
        let adapter = enumerate(&instance).into_iter().next().ok_or_else(|| {
            let requested = std::env::var("WGPU_BACKEND")
                .unwrap_or_else(|_| "unset: vulkan, metal, dx12".into());
            format!("wgpu found no adapter (WGPU_BACKEND={requested}); {INSTALL_HINT}")
        })?;
        let info = adapter.get_info();
        // The adapter's own limits: lavapipe binds 128 MiB, a datacenter GPU 2-4 GiB.
        let adapter_limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("irs.device"),
            required_features: wgpu::Features::empty(),
            required_limits: adapter_limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| format!("adapter {} refused a device: {e}", info.name))?;
        if adapter_limits.max_storage_buffers_per_shader_stage < STORAGE_BUFFERS
            || adapter_limits.max_compute_invocations_per_workgroup < WORKGROUP_SIZE
        {
            return Err(format!(
                "adapter {} lacks compute limits the kernels need ({STORAGE_BUFFERS} storage \
                 buffers per stage, {WORKGROUP_SIZE} invocations per workgroup)",
                info.name
            ));
        }
        let errors = Arc::new(Mutex::new(Vec::new()));
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            sink.lock()
                .unwrap_or_else(|p| p.into_inner())
                .push(e.to_string());
        }));
        let limits = DeviceLimits {
            binding_bytes: adapter_limits
                .max_storage_buffer_binding_size
                .min(adapter_limits.max_buffer_size),
            buffer_bytes: adapter_limits.max_buffer_size,
            workgroups_per_dimension: adapter_limits.max_compute_workgroups_per_dimension,
            invocations_per_workgroup: adapter_limits.max_compute_invocations_per_workgroup,
            workgroup_storage_bytes: adapter_limits.max_compute_workgroup_storage_size,
        };
        let channel_gain = Stage::new(
            &device,
            "channel_gain",
            &ShaderVariant::CHANNEL_GAIN.source(),
            &CHANNEL_GAIN_BINDINGS,
            ShaderFamily::ChannelGain.entry_points(),
        );
        let phase_mm = Stage::new(
            &device,
            "phase_mm",
            &ShaderVariant::phase(None, false, 1).source(),
            &PHASE_MM_BINDINGS,
            ShaderFamily::Streaming.entry_points(),
        );
        let phase_kernel = PhaseKernel::for_device(info.device_type);
        let context = Context {
            info,
            device,
            queue,
            limits,
            channel_gain,
            phase_mm,
            phase_kernel,
            variants: Arc::default(),
            updates_per_dispatch: None,
            errors,
            workspace: Mutex::new(Workspace::new()),
        };
        context.check("pipeline creation")?;
        Ok(context)
    }

    /// Turns errors wgpu reported since the last check into one.
    fn check(&self, stage: &str) -> std::result::Result<(), String> {
        let mut errors = self.errors.lock().unwrap_or_else(|p| p.into_inner());
        if errors.is_empty() {
            Ok(())
        } else {
            let message = errors.join("; ");
            errors.clear();
            Err(format!("{stage}: {message}"))
        }
    }

    fn failure(&self, stage: &str) -> Result<()> {
        self.check(stage).map_err(|message| Error::GpuFailure {
            stage: stage.to_string(),
            message,
        })
    }

    fn wait(&self, stage: &str) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::GpuFailure {
                stage: stage.to_string(),
                message: e.to_string(),
            })?;
        self.failure(stage)
    }

    /// The one readback path: copies `sources` (buffer, bytes) into the staging buffer at
    /// the end of `encoder`, submits, maps, and hands the bytes of each to `consume`.
    fn read_back<R>(
        &self,
        staging: &mut Reusable,
        mut encoder: wgpu::CommandEncoder,
        sources: &[(&wgpu::Buffer, u64)],
        consume: impl FnOnce(&[&[u8]]) -> R,
    ) -> Result<R> {
        let mut offsets = Vec::with_capacity(sources.len());
        let mut total = 0u64;
        for &(_, bytes) in sources {
            offsets.push(total);
            total += bytes.next_multiple_of(wgpu::MAP_ALIGNMENT);
        }
        let staging = staging.ensure(&self.device, total, self.limits.buffer_bytes);
        for (&(buffer, bytes), &offset) in sources.iter().zip(&offsets) {
            encoder.copy_buffer_to_buffer(buffer, 0, staging, offset, bytes.next_multiple_of(4));
        }
        self.queue.submit([encoder.finish()]);
        let slice = staging.slice(..total.max(wgpu::MAP_ALIGNMENT));
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait("readback")?;
        rx.recv()
            .map_err(|e| e.to_string())
            .and_then(|r| r.map_err(|e| e.to_string()))
            .map_err(|message| Error::GpuFailure {
                stage: "readback".into(),
                message,
            })?;
        let result = {
            let view = slice.get_mapped_range().map_err(|e| Error::GpuFailure {
                stage: "readback".into(),
                message: e.to_string(),
            })?;
            let parts: Vec<&[u8]> = sources
                .iter()
                .zip(&offsets)
                .map(|(&(_, bytes), &offset)| &view[offset as usize..(offset + bytes) as usize])
                .collect();
            consume(&parts)
        };
        staging.unmap();
        Ok(result)
    }
}

/// u32 words of mapped bytes (copied only if the mapping is not 4-byte aligned).
fn words<T: bytemuck::Pod>(bytes: &[u8]) -> std::borrow::Cow<'_, [T]> {
    match bytemuck::try_cast_slice(bytes) {
        Ok(words) => std::borrow::Cow::Borrowed(words),
        Err(_) => std::borrow::Cow::Owned(bytemuck::pod_collect_to_vec(bytes)),
    }
}

static CONTEXT: OnceLock<std::result::Result<Arc<Context>, String>> = OnceLock::new();

fn context() -> Result<Arc<Context>> {
    CONTEXT
        .get_or_init(|| Context::new().map(Arc::new))
        .clone()
        .map_err(|reason| Error::BackendUnavailable {
            backend: "gpu".into(),
            reason,
        })
}

/// The GPU kernels on the process's best adapter.
#[derive(Clone)]
pub struct GpuKernels {
    context: Arc<Context>,
    /// Slots computed on the host in f64 because f32 could not resolve them
    /// ([`f32_range`]).
    f64_slots: Arc<std::sync::atomic::AtomicUsize>,
}

impl GpuKernels {
    /// The best adapter wgpu finds, software ones included (lavapipe in CI).
    pub fn new() -> Result<GpuKernels> {
        Ok(GpuKernels {
            context: context()?,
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

    fn derived(&self, adjust: impl FnOnce(&mut Context)) -> GpuKernels {
        let c = &self.context;
        let mut context = Context {
            info: c.info.clone(),
            device: c.device.clone(),
            queue: c.queue.clone(),
            limits: c.limits,
            channel_gain: c.channel_gain.clone(),
            phase_mm: c.phase_mm.clone(),
            phase_kernel: c.phase_kernel,
            variants: c.variants.clone(),
            updates_per_dispatch: c.updates_per_dispatch,
            errors: c.errors.clone(),
            workspace: Mutex::new(Workspace::new()),
        };
        adjust(&mut context);
        GpuKernels {
            f64_slots: Default::default(),
            context: Arc::new(context),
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
        let outcomes = phase_mm::run(&self.context, links, tasks, settings, Some(&mut profile))?;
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
            return channel_gain::run(&self.context, links, positions, phases);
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
        let on_device = channel_gain::run(&self.context, links, &q_dev, &t_dev)?;
        let on_host = crate::backend::cpu::channel_gain::channel_gains(links, &q_host, &t_host);
        Ok(f32_range::merge_gains(
            positions.len(),
            (&device, on_device),
            (&host, on_host),
        ))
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
            return phase_mm::run(&self.context, links, tasks, settings, None);
        }
        self.count_f64(exact.len());
        let (device, host) = f32_range::split(tasks.len(), &exact);
        let pick =
            |idx: &[usize]| -> Vec<PhaseTask> { idx.iter().map(|&i| tasks[i].clone()).collect() };
        let on_device = phase_mm::run(&self.context, links, &pick(&device), settings, None)?;
        let on_host = crate::backend::cpu::phase_mm::phase_mm(links, &pick(&host), settings);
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
                let dist = crate::scenario::distance(&links.irs.position, q);
                let bound = links.irs.amplitude_bound(q);
                let largest_sq: f64 = (0..links.jammer_count())
                    .map(|j| {
                        let cascade = rms_j[j] * links.ref_gain.sqrt() / dist * bound * m as f64;
                        let direct = links.direct(Source::Jammer(j), q).norm();
                        links.jammer_power_w[j] * (direct + cascade).powi(2)
                    })
                    .sum();
                links.noise_w < F32_NOISE_FLOOR * (largest_sq + links.noise_w)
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
