//! What the command line and the benchmark need to know of GPU adapters and kernels, in every
//! build: with the `gpu` feature off there are no adapters, and a GPU request is refused
//! with [`NO_GPU`].

/// The reason a CPU-only build gives for every GPU request.
pub const NO_GPU: &str = "this build of irs-uav has no GPU backend (it was built without the \
    `gpu` feature; rebuild with the default features)";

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

/// `adapters` as `irs-uav devices` prints them: one line each, best first, then what
/// `--backend gpu` and `--backend auto` use (and how to get an adapter when there is none).
pub fn listing(adapters: &[AdapterSummary]) -> String {
    let mut out = String::new();
    if cfg!(not(feature = "gpu")) {
        out += &format!("no adapters: {}\n", NO_GPU);
    } else if adapters.is_empty() {
        out += &format!(
            "no adapters (WGPU_BACKEND={})\n",
            std::env::var("WGPU_BACKEND").unwrap_or_default()
        );
        out += "install a Vulkan driver, e.g. `apt-get install mesa-vulkan-drivers` (lavapipe)\n";
    }
    for (i, a) in adapters.iter().enumerate() {
        out += &format!(
            "{i}: {} | backend {} | type {}{} | driver {} {}\n",
            a.name,
            a.backend,
            a.device_type,
            if a.software { " (software)" } else { "" },
            a.driver,
            a.driver_info
        );
    }
    let best = adapters.first();
    out += &format!(
        "--backend gpu uses: {}\n",
        best.map_or("none (error)".to_string(), |a| a.name.clone())
    );
    out += &format!(
        "--backend auto uses: {}\n",
        match best {
            Some(a) if !a.software => a.name.clone(),
            _ => "the CPU (no hardware adapter)".to_string(),
        }
    );
    out
}

irs_uav_model::named_enum! {
    /// Which kernel runs the phase update.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum PhaseKernel as "phase_kernel" {
        /// `start`, `iterate`, `finish`: the iterate and both responses go through storage
        /// buffers every iteration, a few registers per invocation. For real GPUs.
        Streaming = "streaming",
        /// `iterate_resident`: each invocation holds its elements in private arrays for a whole
        /// dispatch, which starts the slots and writes their phases too. For CPU adapters, where
        /// a storage-buffer access is a bounds-checked gather or scatter per lane.
        Resident = "resident",
    }
}
