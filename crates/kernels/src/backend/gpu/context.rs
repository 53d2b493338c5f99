//! The per-process GPU state: the device on the best adapter, the limits the kernels size
//! their buffers and grids against, the compiled pipelines, and the one readback path.

use std::sync::{Arc, Mutex, OnceLock};

use super::adapter::{INSTALL_HINT, check_backend_env, enumerate, instance};
use super::buffers::Reusable;
use super::pipelines::{CHANNEL_GAIN_BINDINGS, PHASE_MM_BINDINGS, STORAGE_BUFFERS, Stage};
use super::shaders::{PhaseKernel, ShaderFamily, ShaderVariant, WORKGROUP_SIZE};
use crate::error::{Error, Result};

/// Limits the kernels size their buffers and grids against.
#[derive(Clone, Copy, Debug)]
pub(super) struct DeviceLimits {
    /// The largest storage binding (also bounded by the largest buffer).
    pub(super) binding_bytes: u64,
    /// The largest buffer (the readback staging buffer holds several bindings' worth).
    pub(super) buffer_bytes: u64,
    pub(super) workgroups_per_dimension: u32,
    pub(super) invocations_per_workgroup: u32,
    pub(super) workgroup_storage_bytes: u32,
}

/// The per-process GPU state: the device, its limits and the compiled pipelines.
#[derive(Clone)]
pub(super) struct Context {
    pub(super) info: wgpu::AdapterInfo,
    pub(super) device: wgpu::Device,
    pub(super) queue: wgpu::Queue,
    pub(super) limits: DeviceLimits,
    pub(super) channel_gain: Stage,
    pub(super) phase_mm: Stage,
    /// Which phase kernel runs (the resident one only where a tier fits the array).
    pub(super) phase_kernel: PhaseKernel,
    /// The phase kernels compiled on first use (`iterate_resident` of each tier, and every
    /// kernel for a number of jammers other than one), by label.
    pub(super) variants: Arc<Mutex<Vec<(String, wgpu::ComputePipeline)>>>,
    /// Element updates per workgroup and phase-update dispatch, if not the kernel's default.
    pub(super) updates_per_dispatch: Option<u32>,
    /// Whether the robust phase step runs on these kernels (what `Kernels::profile` reports as `batches_pay`):
    /// on a real GPU; on a software adapter, whose per-call cost is a CPU's, the host's f64
    /// step is faster.
    pub(super) robust_on_device: bool,
    /// Errors wgpu reported outside any call's control (validation, out of memory).
    pub(super) errors: Arc<Mutex<Vec<String>>>,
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
        let robust_on_device = !super::adapter::AdapterSummary::of(&info).software;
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
            robust_on_device,
            errors,
        };
        context.check("pipeline creation")?;
        Ok(context)
    }

    /// Turns errors wgpu reported since the last check into one.
    pub(super) fn check(&self, stage: &str) -> std::result::Result<(), String> {
        let mut errors = self.errors.lock().unwrap_or_else(|p| p.into_inner());
        if errors.is_empty() {
            Ok(())
        } else {
            let message = errors.join("; ");
            errors.clear();
            Err(format!("{stage}: {message}"))
        }
    }

    pub(super) fn failure(&self, stage: &str) -> Result<()> {
        self.check(stage).map_err(|message| Error::GpuFailure {
            stage: stage.to_string(),
            message,
        })
    }

    pub(super) fn wait(&self, stage: &str) -> Result<()> {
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
    pub(super) fn read_back<R>(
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

static CONTEXT: OnceLock<std::result::Result<Arc<Context>, String>> = OnceLock::new();

/// The process's context, built on first use.
pub(super) fn context() -> Result<Arc<Context>> {
    CONTEXT
        .get_or_init(|| Context::new().map(Arc::new))
        .clone()
        .map_err(|reason| Error::BackendUnavailable {
            backend: "gpu".into(),
            reason,
        })
}
