//! One member on the CPU, by the integrator and precision asked for: the
//! library entry point behind `gearsim run --device cpu`.

use crate::integrate::adaptive::{run_adaptive, AdaptiveOptions};
use crate::integrate::rk4::run_rk4;
use crate::integrate::{SimSettings, TrajectoryPoint};
use crate::metrics::Metrics;
use crate::model::PairParams;

/// Which integrator runs on the CPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Event-aware fixed-step RK4, the algorithm of the GPU kernel.
    Rk4,
    /// Adaptive Dormand-Prince 5(4) in f64 with events located to round-off: the reference.
    Adaptive,
}

/// Working precision.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// 32-bit floats (the GPU default).
    F32,
    /// 64-bit floats (the CPU default).
    F64,
}

impl Precision {
    /// `f32` or `f64`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }

    /// The precision [`Precision::name`] names (`None` for any other text).
    pub fn from_name(name: &str) -> Option<Precision> {
        [Precision::F32, Precision::F64]
            .into_iter()
            .find(|p| p.name() == name)
    }
}

/// Why [`run_cpu`] cannot run a member.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SimulateError {
    /// The adaptive integrator is the f64 reference; it has no f32 path.
    #[error("--integrator adaptive runs in f64 only (it is the reference); use --precision f64 or --integrator rk4")]
    AdaptiveNeedsF64,
}

/// Simulates one member on the CPU, handing trajectory rows to `sink`.
pub fn run_cpu(
    params: &PairParams,
    sim: &SimSettings,
    integrator: Integrator,
    precision: Precision,
    sink: &mut dyn FnMut(&TrajectoryPoint),
) -> Result<Metrics, SimulateError> {
    match (integrator, precision) {
        (Integrator::Rk4, Precision::F64) => Ok(run_rk4::<f64>(params, sim, sink)),
        (Integrator::Rk4, Precision::F32) => Ok(run_rk4::<f32>(params, sim, sink)),
        (Integrator::Adaptive, Precision::F64) => {
            Ok(run_adaptive(params, sim, &AdaptiveOptions::default(), sink))
        }
        (Integrator::Adaptive, Precision::F32) => Err(SimulateError::AdaptiveNeedsF64),
    }
}
