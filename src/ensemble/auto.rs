//! `--device auto` for a study on a machine without a hardware GPU: the
//! faster of a software adapter (llvmpipe/lavapipe) and the CPU reference,
//! decided by a short calibration.
//!
//! The rule, in order:
//! 1. A hardware GPU (discrete or integrated) is taken at once
//!    ([`crate::gpu::select_auto`]); no calibration.
//! 2. Without one, a study of fewer than [`CALIBRATE_FROM_MEMBER_STEPS`]
//!    member-steps runs on the CPU: it is over in seconds, and a software
//!    adapter's start-up and the calibration would cost more than it could
//!    save.
//! 3. Otherwise the first software adapter (Vulkan before GL; with f64 one
//!    that offers SHADER_F64) and the CPU on all threads each run
//!    [`CALIBRATION_MEMBERS`] members of the bench study
//!    ([`crate::bench::bench_members`]) over [`CALIBRATION_STEPS`] steps, each
//!    in the precision the study would get there (GPU f32, CPU f64 unless
//!    `--precision` says otherwise), and the faster one runs the study. The
//!    calibration takes about a second; stderr says what was measured and
//!    which was taken.
//!
//! Software adapters and the CPU path are within a factor of about 1.5 of each
//! other on the machines measured (see the README's throughput table), so
//! which is faster depends on the machine, and measuring beats a fixed rule.

use crate::bench::{bench_members, bench_sim, prepare, BenchDevice};
use crate::gpu::{self, AdapterReport};
use crate::simulate::Precision;

/// Members of the calibration run (enough to fill the SIMD lanes of all
/// cores of a software adapter many times over).
pub const CALIBRATION_MEMBERS: usize = 8192;
/// Steps of the calibration run.
pub const CALIBRATION_STEPS: u64 = 500;
/// Smallest study (members x steps) that is calibrated for; smaller ones run
/// on the CPU (rule 2 of the module docs). 2e8 member-steps are about 5 s of
/// the CPU path on two cores, ten times the calibration's cost.
pub const CALIBRATE_FROM_MEMBER_STEPS: f64 = 2e8;

/// What the calibration measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The software adapter's label.
    pub adapter: String,
    /// Its backend's name (`vulkan`, `gl`): the adapter filter that picks it.
    pub backend: String,
    /// Member-steps per second of the software adapter.
    pub gpu_member_steps_per_s: f64,
    /// Member-steps per second of the CPU path on all threads.
    pub cpu_member_steps_per_s: f64,
    /// Precision of each side.
    pub gpu_precision: Precision,
    /// Precision of the CPU side.
    pub cpu_precision: Precision,
    /// CPU threads of the CPU side.
    pub cpu_threads: usize,
    /// Wall time of the calibration \[s\].
    pub took_s: f64,
}

impl Calibration {
    /// Whether the software adapter was the faster.
    pub fn gpu_is_faster(&self) -> bool {
        self.gpu_member_steps_per_s > self.cpu_member_steps_per_s
    }

    /// One line for stderr: what was measured and what was taken.
    pub fn describe(&self) -> String {
        let taken = if self.gpu_is_faster() {
            format!("GPU {}", self.adapter)
        } else {
            format!("CPU ({} threads)", self.cpu_threads)
        };
        format!(
            "device auto: {taken}: no hardware GPU; calibration ({} members x {} steps, {:.2} s): \
             {} {} {:.3e} member-steps/s, CPU {} on {} threads {:.3e} member-steps/s",
            CALIBRATION_MEMBERS,
            CALIBRATION_STEPS,
            self.took_s,
            self.adapter,
            self.gpu_precision.name(),
            self.gpu_member_steps_per_s,
            self.cpu_precision.name(),
            self.cpu_threads,
            self.cpu_member_steps_per_s
        )
    }
}

/// The software adapter auto would calibrate: matching `filter`, with
/// SHADER_F64 when `need_f64`, Vulkan before GL.
pub fn software_adapter(filter: Option<&str>, need_f64: bool) -> Option<wgpu::Adapter> {
    let mut found: Vec<(AdapterReport, wgpu::Adapter)> =
        gpu::enumerate_adapters(gpu::adapter::env_backends())
            .into_iter()
            .map(|a| (AdapterReport::of(&a), a))
            .filter(|(r, a)| {
                !r.is_hardware()
                    && gpu::matches_filter(r, filter)
                    && (!need_f64 || a.features().contains(wgpu::Features::SHADER_F64))
            })
            .collect();
    found.sort_by_key(|(r, _)| r.backend.to_lowercase() != "vulkan");
    found.into_iter().next().map(|(_, a)| a)
}

/// Runs the calibration of rule 3 on `adapter` against the CPU on
/// `cpu_threads` threads.
pub fn calibrate(
    adapter: &wgpu::Adapter,
    gpu_precision: Precision,
    cpu_precision: Precision,
    cpu_threads: usize,
) -> Result<Calibration, String> {
    let started = std::time::Instant::now();
    let members = bench_members(CALIBRATION_MEMBERS);
    let sim = bench_sim(CALIBRATION_STEPS);
    let work = CALIBRATION_MEMBERS as f64 * CALIBRATION_STEPS as f64;
    let rate = |device: BenchDevice| -> Result<f64, String> {
        let mut ready = prepare(&device)?;
        let (_, wall_s) = ready.run_timed(&members, &sim)?;
        Ok(work / wall_s.max(1e-9))
    };
    let gpu_rate = rate(BenchDevice::Gpu {
        adapter: adapter.clone(),
        precision: gpu_precision,
    })?;
    let cpu_rate = rate(BenchDevice::Cpu {
        precision: cpu_precision,
        threads: cpu_threads,
    })?;
    let report = AdapterReport::of(adapter);
    Ok(Calibration {
        adapter: report.label(),
        backend: report.backend.to_lowercase(),
        gpu_member_steps_per_s: gpu_rate,
        cpu_member_steps_per_s: cpu_rate,
        gpu_precision,
        cpu_precision,
        cpu_threads,
        took_s: started.elapsed().as_secs_f64(),
    })
}

/// Where auto runs a study without a hardware GPU.
#[derive(Clone, Debug, PartialEq)]
pub enum SoftwareChoice {
    /// On the software adapter this filter picks (the user's, or the
    /// calibrated adapter's backend), with the line for stderr.
    Gpu {
        /// Adapter filter for the GPU runner.
        filter: String,
        /// What was measured and taken.
        note: String,
    },
    /// On the CPU, with the line for stderr.
    Cpu {
        /// Why.
        note: String,
    },
}

/// Rules 2 and 3 of the module docs for a study of `member_steps`;
/// `no_hardware` is the line saying that there is no hardware GPU.
/// `precision`: the study's `--precision`, if any.
pub fn choose_without_hardware(
    member_steps: f64,
    filter: Option<&str>,
    precision: Option<Precision>,
    cpu_threads: usize,
    no_hardware: &str,
) -> SoftwareChoice {
    if member_steps < CALIBRATE_FROM_MEMBER_STEPS {
        return SoftwareChoice::Cpu {
            note: format!(
                "{no_hardware}; the study ({member_steps:.2e} member-steps) is below \
                 {CALIBRATE_FROM_MEMBER_STEPS:.0e}, too small to calibrate a software adapter for"
            ),
        };
    }
    let gpu_precision = precision.unwrap_or(Precision::F32);
    let cpu_precision = precision.unwrap_or(Precision::F64);
    let Some(adapter) = software_adapter(filter, gpu_precision == Precision::F64) else {
        return SoftwareChoice::Cpu {
            note: format!("{no_hardware}; no software adapter to calibrate"),
        };
    };
    match calibrate(&adapter, gpu_precision, cpu_precision, cpu_threads) {
        Ok(c) if c.gpu_is_faster() => SoftwareChoice::Gpu {
            filter: filter.map_or_else(|| c.backend.clone(), str::to_owned),
            note: c.describe(),
        },
        Ok(c) => SoftwareChoice::Cpu { note: c.describe() },
        Err(e) => SoftwareChoice::Cpu {
            note: format!("{no_hardware}; the software adapter's calibration failed ({e})"),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small study goes to the CPU without touching any adapter.
    #[test]
    fn small_studies_run_on_the_cpu() {
        match choose_without_hardware(1e6, None, None, 1, "no hardware GPU") {
            SoftwareChoice::Cpu { note } => {
                assert!(note.contains("too small to calibrate"), "{note}")
            }
            other => panic!("{other:?}"),
        }
    }

    /// The line names both rates and what was taken.
    #[test]
    fn describe_names_both_rates() {
        let c = Calibration {
            adapter: "llvmpipe (vulkan, Cpu)".into(),
            backend: "vulkan".into(),
            gpu_member_steps_per_s: 3e7,
            cpu_member_steps_per_s: 2e7,
            gpu_precision: Precision::F32,
            cpu_precision: Precision::F64,
            cpu_threads: 2,
            took_s: 0.5,
        };
        assert!(c.gpu_is_faster());
        let line = c.describe();
        assert!(line.starts_with("device auto: GPU llvmpipe"), "{line}");
        assert!(
            line.contains("3.000e7") && line.contains("2.000e7"),
            "{line}"
        );
        let slower = Calibration {
            gpu_member_steps_per_s: 1e7,
            ..c
        };
        assert!(slower
            .describe()
            .starts_with("device auto: CPU (2 threads)"));
    }
}
