//! Measurements behind the defaults (ignored: run with
//! `cargo test --test gpu_bench -- --ignored --nocapture --test-threads 1`).
mod gpu_support;

use gearsim::bench::{bench_members, bench_sim};
use gearsim::gpu::{AdapterReport, GpuEngine, GpuOptions};
use gpu_support::adapters;
use std::time::Instant;

/// CPU time of this process so far [s] (Linux: /proc/self/stat, 100 ticks/s);
/// on a shared machine a fairer measure of a software adapter than wall time.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (ticks(11) + ticks(12)) / 100.0
}

/// (member-steps per wall second, per CPU second of this process).
fn member_steps_per_s(
    adapter: &wgpu::Adapter,
    workgroup_size: u32,
    members: usize,
    steps: u64,
) -> (f64, f64) {
    let options = GpuOptions {
        workgroup_size,
        steps_per_dispatch: env_or("GEARSIM_BENCH_STEPS_PER_DISPATCH", 0) as u32,
        ..GpuOptions::default()
    };
    let mut engine = GpuEngine::from_adapter(adapter.clone(), &options).unwrap();
    let list = bench_members(members);
    // warm up: the first dispatch compiles on some drivers
    engine
        .run_members(&list[..members.min(1024)], &bench_sim(10))
        .unwrap();
    let started = Instant::now();
    let cpu = cpu_seconds();
    engine.run_members(&list, &bench_sim(steps)).unwrap();
    let work = members as f64 * steps as f64;
    (
        work / started.elapsed().as_secs_f64(),
        work / (cpu_seconds() - cpu),
    )
}

/// The 1-minute load average (other work on the machine skews wall times).
fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .unwrap_or_default()
        .split_whitespace()
        .next()
        .unwrap_or("?")
        .to_string()
}

/// Member-steps per second by workgroup size (the table in src/gpu/mod.rs):
/// the best of `GEARSIM_BENCH_REPEAT` runs (default 3) each.
#[test]
#[ignore]
fn workgroup_sizes() {
    let members = env_or("GEARSIM_BENCH_MEMBERS", 16384);
    let steps = env_or("GEARSIM_BENCH_STEPS", 1000) as u64;
    let repeat = env_or("GEARSIM_BENCH_REPEAT", 3);
    for adapter in adapters(false) {
        let label = AdapterReport::of(&adapter).label();
        for wg in [8, 16, 32, 64, 128, 256] {
            let (mut wall, mut cpu) = (0.0f64, 0.0f64);
            for _ in 0..repeat {
                let (w, c) = member_steps_per_s(&adapter, wg, members, steps);
                wall = wall.max(w);
                cpu = cpu.max(c);
            }
            println!(
                "{label}: workgroup {wg:4}: {wall:.3e} member-steps/s wall, {cpu:.3e} per CPU second \
                 (best of {repeat}, {members} members x {steps} steps, load {})",
                load()
            );
        }
    }
}

fn env_or(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Member-steps per second at 262144 members x 10000 steps.
#[test]
#[ignore]
fn throughput() {
    let members = env_or("GEARSIM_BENCH_MEMBERS", 262_144);
    let steps = env_or("GEARSIM_BENCH_STEPS", 10_000) as u64;
    for adapter in adapters(false) {
        let label = AdapterReport::of(&adapter).label();
        let (wall, cpu) = member_steps_per_s(
            &adapter,
            gearsim::gpu::DEFAULT_WORKGROUP_SIZE,
            members,
            steps,
        );
        println!(
            "{label}: {wall:.3e} member-steps/s wall, {cpu:.3e} per CPU second ({members} members x {steps} steps, load {})",
            load()
        );
    }
}
