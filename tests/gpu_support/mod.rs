//! Shared by the tests/gpu_*.rs: the adapters to test on, and small helpers.
//!
//! Each test runs on every adapter of Backends::GL and of Backends::VULKAN.
//! With CI=true a backend without an adapter fails the test; otherwise the
//! test prints a loud SKIPPED line for it and goes on.
#![allow(dead_code)]

use gearsim::gpu::{enumerate_adapters, AdapterReport, GpuEngine, GpuOptions, Precision};
use gearsim::integrate::SimSettings;
use gearsim::model::PairParams;

/// Whether CI=true.
pub fn in_ci() -> bool {
    std::env::var("CI").map(|v| v == "true").unwrap_or(false)
}

/// A missing adapter: fails under CI=true, else a loud skip.
pub fn missing(what: &str) {
    let message = format!(
        "no {what} (install the software adapters: apt-get install -y mesa-vulkan-drivers \
         libegl-mesa0 libgl1-mesa-dri)"
    );
    if in_ci() {
        panic!("CI=true and {message}");
    }
    println!("\n********** SKIPPED: {message} **********\n");
    eprintln!("\n********** SKIPPED: {message} **********\n");
}

/// Every GL and Vulkan adapter; `f64`: only those with SHADER_F64 (Vulkan
/// lavapipe here), and then a Vulkan without it counts as missing.
pub fn adapters(f64: bool) -> Vec<wgpu::Adapter> {
    let mut out = Vec::new();
    let backends: &[(wgpu::Backends, &str)] = if f64 {
        &[(wgpu::Backends::VULKAN, "Vulkan")]
    } else {
        &[
            (wgpu::Backends::GL, "GL"),
            (wgpu::Backends::VULKAN, "Vulkan"),
        ]
    };
    for &(backends, name) in backends {
        let found = enumerate_adapters(backends);
        if found.is_empty() {
            missing(&format!("{name} adapter"));
            continue;
        }
        let usable: Vec<wgpu::Adapter> = found
            .into_iter()
            .filter(|a| !f64 || a.features().contains(wgpu::Features::SHADER_F64))
            .collect();
        if usable.is_empty() {
            missing(&format!("{name} adapter with SHADER_F64"));
        }
        out.extend(usable);
    }
    out
}

/// An engine on `adapter` in `precision` with otherwise default options.
pub fn engine(adapter: wgpu::Adapter, precision: Precision) -> GpuEngine {
    engine_with(
        adapter,
        &GpuOptions {
            precision,
            ..GpuOptions::default()
        },
    )
}

/// An engine on `adapter` with `options`.
pub fn engine_with(adapter: wgpu::Adapter, options: &GpuOptions) -> GpuEngine {
    let report = AdapterReport::of(&adapter);
    GpuEngine::from_adapter(adapter, options).unwrap_or_else(|e| panic!("{}: {e}", report.label()))
}

/// The paper's case `n` of MODEL.md §8 as the brief builds it: the paper's
/// pair with case 1 omega1(0) = 50 rad/s; case 2 the same plus T1 = +10,
/// T2 = -10 N m; case 3 at rest with T1 = 0.1 sin(1000 t) N m; 0-20 ms at
/// dt = 2e-7 s, rows every 1 us.
pub fn paper_case_built(n: u32) -> (PairParams, SimSettings) {
    let mut p = PairParams::paper_pair();
    match n {
        1 => p.initial_omega_rad_s = [50.0, 0.0],
        2 => {
            p.initial_omega_rad_s = [50.0, 0.0];
            p.torque[0].mean = 10.0;
            p.torque[1].mean = -10.0;
        }
        3 => {
            p.torque[0].amplitude = 0.1;
            p.torque[0].frequency = 1000.0;
        }
        _ => panic!("no case {n}"),
    }
    let sim = SimSettings {
        dt_s: 2e-7,
        steps: 100_000,
        record_from_step: 0,
        output_every_steps: 5,
    };
    (p, sim)
}

#[path = "../common/mod.rs"]
mod common;

/// The paper's case `n` from configs/paper_case{n}_*.toml.
#[allow(unused_imports)] // used by some of the tests that include this module
pub use common::paper_case;

/// A uniform number in [0, 1) from (member, key): splitmix64.
pub fn uniform(member: usize, key: u64) -> f64 {
    let mut z = (member as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ key.wrapping_mul(0xd1b5_4a32_d192_ed03);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Member `i` of the rattle ensemble: the paper's pair with T1 = 0.02 +
/// (0.1..1) sin((1000..3000) t) N m, T2 = 0, B = 0.02..0.08 mm and
/// omega1(0) = 0..100 rad/s, drawn pseudo-randomly per member.
pub fn rattle_member(i: usize) -> PairParams {
    let mut p = PairParams::paper_pair();
    p.torque[0].mean = 0.02;
    p.torque[0].amplitude = 0.1 + 0.9 * uniform(i, 1);
    p.torque[0].frequency = 1000.0 + 2000.0 * uniform(i, 2);
    p.backlash_m = (0.02 + 0.06 * uniform(i, 3)) * 1e-3;
    p.initial_omega_rad_s = [100.0 * uniform(i, 4), 0.0];
    p
}

/// `steps` steps of 2e-7 s, metrics over the whole run, no trajectory.
pub fn rattle_sim(steps: u64) -> SimSettings {
    SimSettings {
        dt_s: 2e-7,
        steps,
        record_from_step: 0,
        output_every_steps: 0,
    }
}
