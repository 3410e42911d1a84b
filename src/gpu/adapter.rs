//! Finding adapters: listing them, the choice of `auto` and of `gpu`.
//!
//! `WGPU_BACKEND` (e.g. `gl`, `vulkan`, `vulkan,gl`) restricts the backends
//! searched, through wgpu's own environment helpers.

use super::GpuError;

/// Parts of adapter names that mark a software renderer, whatever device
/// type its driver reports.
const SOFTWARE_NAMES: [&str; 5] = [
    "llvmpipe",
    "lavapipe",
    "softpipe",
    "swiftshader",
    "microsoft basic render",
];

/// What one adapter offers, for `gearsim info` and for choosing one.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct AdapterReport {
    /// Adapter name, e.g. "NVIDIA GeForce RTX 3060" or "llvmpipe (LLVM 15.0.6, 256 bits)".
    pub name: String,
    /// Backend: vulkan, gl, metal, dx12.
    pub backend: String,
    /// DiscreteGpu, IntegratedGpu, VirtualGpu, Cpu (a software adapter) or Other.
    pub device_type: String,
    /// Driver name.
    pub driver: String,
    /// Driver version and details.
    pub driver_info: String,
    /// Whether the f64 kernel can run (wgpu feature SHADER_F64).
    pub shader_f64: bool,
    /// Largest storage buffer binding \[bytes\].
    pub max_storage_buffer_binding_size: u64,
    /// Largest workgroup size in x.
    pub max_compute_workgroup_size_x: u32,
    /// Largest number of invocations per workgroup.
    pub max_compute_invocations_per_workgroup: u32,
    /// Largest number of workgroups per dispatch dimension.
    pub max_compute_workgroups_per_dimension: u32,
}

impl AdapterReport {
    /// The report of `adapter`.
    pub fn of(adapter: &wgpu::Adapter) -> Self {
        let info = adapter.get_info();
        let limits = adapter.limits();
        AdapterReport {
            name: info.name.clone(),
            backend: info.backend.to_str().to_string(),
            device_type: format!("{:?}", info.device_type),
            driver: info.driver.clone(),
            driver_info: info.driver_info.clone(),
            shader_f64: adapter.features().contains(wgpu::Features::SHADER_F64),
            max_storage_buffer_binding_size: limits.max_storage_buffer_binding_size,
            max_compute_workgroup_size_x: limits.max_compute_workgroup_size_x,
            max_compute_invocations_per_workgroup: limits.max_compute_invocations_per_workgroup,
            max_compute_workgroups_per_dimension: limits.max_compute_workgroups_per_dimension,
        }
    }

    /// Whether this is a software adapter: device type `Cpu`, or a name of a
    /// known software renderer (whatever device type its driver reports).
    /// `--device auto` never takes one.
    pub fn is_software(&self) -> bool {
        let name = self.name.to_lowercase();
        self.device_type == "Cpu" || SOFTWARE_NAMES.iter().any(|s| name.contains(s))
    }

    /// "name (backend, device type)".
    pub fn label(&self) -> String {
        format!("{} ({}, {})", self.name, self.backend, self.device_type)
    }
}

/// The backends to search: `WGPU_BACKEND` if set, else all compiled in.
pub fn env_backends() -> wgpu::Backends {
    wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all())
}

/// All adapters of `backends` (ignores `WGPU_BACKEND`).
pub fn enumerate_adapters(backends: wgpu::Backends) -> Vec<wgpu::Adapter> {
    let descriptor = wgpu::InstanceDescriptor {
        backends,
        ..wgpu::InstanceDescriptor::new_without_display_handle_from_env()
    };
    let instance = wgpu::Instance::new(descriptor);
    pollster::block_on(instance.enumerate_adapters(backends))
}

/// Every adapter of the backends `WGPU_BACKEND` allows (all by default).
pub fn list_adapters() -> Vec<AdapterReport> {
    enumerate_adapters(env_backends())
        .iter()
        .map(AdapterReport::of)
        .collect()
}

/// Whether `filter` picks `report`: a case-insensitive substring of its name,
/// or its backend's name (`vulkan`, `gl`, ...).
pub fn matches_filter(report: &AdapterReport, filter: Option<&str>) -> bool {
    match filter {
        None => true,
        Some(f) => {
            let f = f.to_lowercase();
            report.name.to_lowercase().contains(&f) || report.backend.to_lowercase() == f
        }
    }
}

/// Preference among adapters: discrete, integrated, virtual, software, other;
/// then Vulkan, Metal, DX12, GL.
pub(crate) fn rank(report: &AdapterReport) -> (u32, u32) {
    let kind = match report.device_type.as_str() {
        "DiscreteGpu" => 0,
        "IntegratedGpu" => 1,
        "VirtualGpu" => 2,
        "Cpu" => 3,
        _ => 4,
    };
    let backend = match report.backend.as_str() {
        "vulkan" => 0,
        "metal" => 1,
        "dx12" => 2,
        "gl" => 3,
        _ => 4,
    };
    (kind, backend)
}

/// Picks the adapter `gpu` takes: the best (see `rank`) of those that match
/// `filter`, preferring those that offer SHADER_F64 when `need_f64`.
pub(crate) fn pick(
    adapters: Vec<wgpu::Adapter>,
    filter: Option<&str>,
    need_f64: bool,
) -> Result<wgpu::Adapter, GpuError> {
    let reports: Vec<AdapterReport> = adapters.iter().map(AdapterReport::of).collect();
    let available: Vec<String> = reports.iter().map(AdapterReport::label).collect();
    if adapters.is_empty() {
        return Err(GpuError::NoAdapter {
            backends: format!("{:?}", env_backends()),
        });
    }
    let mut candidates: Vec<(AdapterReport, wgpu::Adapter)> = reports
        .into_iter()
        .zip(adapters)
        .filter(|(r, _)| matches_filter(r, filter))
        .collect();
    if candidates.is_empty() {
        return Err(GpuError::NoMatchingAdapter {
            filter: filter.unwrap_or("").to_string(),
            available: available.join("; "),
        });
    }
    candidates.sort_by_key(|(r, _)| (need_f64 && !r.shader_f64, rank(r)));
    Ok(candidates.swap_remove(0).1)
}
