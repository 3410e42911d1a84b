//! The GPU as a [`MemberRunner`]: [`crate::gpu::GpuEngine`] behind the
//! trait, for `--device gpu` and `--device auto`.

use super::runner::{MemberRunner, RunnerInfo};
use crate::cli::CliError;
use crate::gpu::{self, GpuEngine, GpuOptions};
use crate::integrate::SimSettings;
use crate::metrics::Metrics;
use crate::model::PairParams;
use crate::simulate::Precision;

/// Most members handed to the GPU at once (bounds the study's memory per
/// chunk; a hardware GPU is kept busy well below it).
pub const GPU_CHUNK_MEMBERS: usize = 1 << 18;

/// Members simulated by the GPU kernel (f32 unless asked for f64).
pub struct GpuRunner {
    engine: GpuEngine,
    precision: Precision,
}

fn gpu_precision(p: Precision) -> gpu::Precision {
    match p {
        Precision::F32 => gpu::Precision::F32,
        Precision::F64 => gpu::Precision::F64,
    }
}

impl GpuRunner {
    /// The engine on the adapter `adapter` names (a part of its name or a
    /// backend), or the best one (hardware first).
    pub fn new(precision: Precision, adapter: Option<&str>) -> Result<Self, String> {
        let options = GpuOptions {
            adapter: adapter.map(str::to_owned),
            precision: gpu_precision(precision),
            ..GpuOptions::default()
        };
        let engine = GpuEngine::new(&options).map_err(|e| e.to_string())?;
        Ok(GpuRunner { engine, precision })
    }
}

impl MemberRunner for GpuRunner {
    fn run(&mut self, members: &[PairParams], sim: &SimSettings) -> Result<Vec<Metrics>, String> {
        self.engine
            .run_members(members, sim)
            .map_err(|e| e.to_string())
    }

    fn describe(&self) -> RunnerInfo {
        RunnerInfo {
            device: "gpu".to_owned(),
            adapter: self.engine.adapter_label().to_owned(),
            precision: self.precision,
        }
    }

    fn preferred_chunk(&self) -> usize {
        (self.engine.options().chunk_members as usize).clamp(1, GPU_CHUNK_MEMBERS)
    }
}

/// For `--device auto`: a runner on the best hardware GPU (matching
/// `adapter` where given), or `None` and the reason when there is none
/// (the study then runs on the CPU).
pub fn hardware_runner(
    precision: Option<Precision>,
    adapter: Option<&str>,
) -> Result<Result<Box<dyn MemberRunner>, String>, CliError> {
    match gpu::select_auto(adapter) {
        gpu::DeviceSelection::Gpu(_) => {
            let r = GpuRunner::new(precision.unwrap_or(Precision::F32), adapter)
                .map_err(CliError::Run)?;
            Ok(Ok(Box::new(r)))
        }
        sel @ gpu::DeviceSelection::Cpu { .. } => Ok(Err(sel.describe())),
    }
}

/// For `--device gpu`: a runner on any adapter, software ones included.
pub fn any_runner(
    precision: Option<Precision>,
    adapter: Option<&str>,
) -> Result<Box<dyn MemberRunner>, CliError> {
    let r = GpuRunner::new(precision.unwrap_or(Precision::F32), adapter).map_err(CliError::Run)?;
    Ok(Box::new(r))
}
