//! Which adapter the backend runs on: wgpu's adapters ranked (real GPUs first, the explicit
//! APIs before GL), the instance honouring WGPU_BACKEND, and the Vulkan loader's environment.

/// What to install when no adapter exists.
pub(super) const INSTALL_HINT: &str = "install a Vulkan driver: on Debian/Ubuntu `apt-get install \
    mesa-vulkan-drivers libvulkan1` gives lavapipe (software), or install your GPU's driver; \
    WGPU_BACKEND (vulkan, metal, dx12, gl) restricts which APIs are tried";

pub use crate::backend::adapters::AdapterSummary;

impl AdapterSummary {
    pub(super) fn of(info: &wgpu::AdapterInfo) -> AdapterSummary {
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
pub(super) fn is_hardware(kind: wgpu::DeviceType) -> bool {
    matches!(
        kind,
        wgpu::DeviceType::DiscreteGpu
            | wgpu::DeviceType::IntegratedGpu
            | wgpu::DeviceType::VirtualGpu
    )
}

/// Lower is better: hardware before software, then the explicit APIs before GL.
pub(super) fn rank(info: &wgpu::AdapterInfo) -> (u8, u8) {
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
pub(super) fn backends() -> wgpu::Backends {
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
pub(super) fn check_backend_env() -> std::result::Result<(), String> {
    match std::env::var("WGPU_BACKEND") {
        Ok(requested) if wgpu::Backends::from_comma_list(&requested).is_empty() => Err(format!(
            "WGPU_BACKEND={requested} names no wgpu backend; use a comma-separated list of \
             vulkan, metal, dx12 and gl, or unset it"
        )),
        _ => Ok(()),
    }
}

/// The instance, honouring WGPU_BACKEND (and WGPU_DEBUG, WGPU_VALIDATION, ...).
pub(super) fn instance() -> wgpu::Instance {
    let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    descriptor.backends = backends();
    wgpu::Instance::new(descriptor)
}

pub(super) fn enumerate(instance: &wgpu::Instance) -> Vec<wgpu::Adapter> {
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
