//! Throughput of the ensemble on the CPU and on every GPU adapter, with
//! criterion: member-steps per second (criterion's "elements" are
//! member-steps, `Throughput::Elements(members * steps)`).
//!
//! # What is measured
//! The run of `members` members of the bench study over `steps` steps, as
//! `gearsim bench` measures it (`gearsim::bench`): for a GPU, upload, every
//! dispatch and the read-back of the metrics on an engine built (and run
//! once) before the measurement; for the CPU, the reference RK4 on a rayon
//! pool built before it. Each sample is one such run (flat sampling, 10
//! samples).
//!
//! - group `cpu`: 1 thread and all threads, f64 and f32; 1024, 16384 and
//!   262144 members x 10 000 steps;
//! - group `gpu`: every adapter of the backends `WGPU_BACKEND` allows, f32,
//!   and f64 where the adapter offers SHADER_F64; 1024, 16384, 262144 and
//!   1048576 members x 10 000 steps.
//!
//! # The study
//! `gearsim::bench::bench_members`: the paper's pair at idle,
//! T1 = 0.5 + 0.6 sin(5000 t + phase) N m against T2 = -2 N m, phase uniform
//! in [0, 2 pi), backlash uniform in [20, 80] um, dt = 4e-7 s (the default
//! study of configs/backlash_mc.toml with a simpler backlash spread). Over
//! 10 000 steps 75 % of its members rattle (back-flank impacts) and the
//! pairs are in contact for 1.9 % of the member-steps: mostly free flight in
//! the backlash, with impacts (see `gearsim::bench` for how this was measured).
//!
//! # Running it
//! The full run takes hours on a 2-core machine. A quick one:
//!
//! ```sh
//! GEARSIM_BENCH_MEMBERS=1024,4096 GEARSIM_BENCH_STEPS=500 cargo bench --bench throughput
//! GEARSIM_BENCH_MEMBERS=16384 GEARSIM_BENCH_STEPS=1000 cargo bench --bench throughput -- cpu
//! ```
//!
//! `GEARSIM_BENCH_MEMBERS` (a comma-separated list) and `GEARSIM_BENCH_STEPS`
//! replace the sizes of both groups; criterion's filter (after `--`) picks
//! groups or devices. `gearsim bench` gives the same numbers as one table.

use criterion::{
    criterion_group, criterion_main, BenchmarkId, Criterion, SamplingMode, Throughput,
};
use gearsim::bench::{
    bench_devices, bench_members, bench_sim, prepare_for, BenchDevice, DeviceChoice,
};
use gearsim::simulate::Precision;
use std::time::Duration;

/// Steps per member unless `GEARSIM_BENCH_STEPS` says otherwise.
const STEPS: u64 = 10_000;
/// Members of the `cpu` group's runs.
const CPU_MEMBERS: [usize; 3] = [1024, 16384, 262_144];
/// Members of the `gpu` group's runs.
const GPU_MEMBERS: [usize; 4] = [1024, 16384, 262_144, 1_048_576];

/// A bad environment variable: say so and stop (exit 2).
fn refuse(name: &str, value: &str, expected: &str) -> ! {
    eprintln!("error: {name}={value:?}: expected {expected}");
    std::process::exit(2)
}

/// `GEARSIM_BENCH_MEMBERS` as a list of member counts, else `default`.
fn member_sizes(default: &[usize]) -> Vec<usize> {
    const NAME: &str = "GEARSIM_BENCH_MEMBERS";
    match std::env::var(NAME) {
        Ok(v) if !v.trim().is_empty() => v
            .split(',')
            .map(|s| match s.trim().parse::<usize>() {
                Ok(n) if (1..=1 << 24).contains(&n) => n,
                _ => refuse(
                    NAME,
                    &v,
                    "a comma-separated list of member counts in 1..=16777216, e.g. 1024,16384",
                ),
            })
            .collect(),
        _ => default.to_vec(),
    }
}

/// `GEARSIM_BENCH_STEPS`, else [`STEPS`].
fn steps() -> u64 {
    const NAME: &str = "GEARSIM_BENCH_STEPS";
    match std::env::var(NAME) {
        Ok(v) if !v.trim().is_empty() => match v.trim().parse::<u64>() {
            Ok(n) if n >= 1 => n,
            _ => refuse(NAME, &v, "a number of steps of at least 1, e.g. 1000"),
        },
        _ => STEPS,
    }
}

/// One criterion group: every device of `devices` on every size.
fn measure_group(c: &mut Criterion, name: &str, devices: &[BenchDevice], sizes: &[usize]) {
    let steps = steps();
    let sim = bench_sim(steps);
    let members = bench_members(sizes.iter().copied().max().unwrap_or(0));
    let mut group = c.benchmark_group(name);
    group
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(1));
    for device in devices {
        let label = device.label();
        let id = label
            .strip_prefix(&format!("{} ", device.kind()))
            .unwrap_or(&label)
            .to_owned();
        let mut prepared = match prepare_for(device, &members, &sim) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("SKIPPED {label}: {e}");
                continue;
            }
        };
        for &n in sizes {
            group.throughput(Throughput::Elements(n as u64 * steps));
            group.bench_with_input(BenchmarkId::new(id.as_str(), n), &n, |b, &n| {
                b.iter_custom(|iters| {
                    (0..iters)
                        .map(|_| match prepared.run_timed(&members[..n], &sim) {
                            Ok((_, wall_s)) => Duration::from_secs_f64(wall_s),
                            Err(e) => panic!("{label}, {n} members x {steps} steps: {e}"),
                        })
                        .sum()
                })
            });
        }
    }
    group.finish();
}

/// The `cpu` group: 1 thread and all threads, f64 and f32.
fn cpu(c: &mut Criterion) {
    let devices = bench_devices(DeviceChoice::Cpu, None, &[Precision::F64, Precision::F32]);
    measure_group(c, "cpu", &devices, &member_sizes(&CPU_MEMBERS));
}

/// The `gpu` group: every adapter, f32 and (where offered) f64.
fn gpu(c: &mut Criterion) {
    let devices: Vec<BenchDevice> =
        bench_devices(DeviceChoice::Gpu, None, &[Precision::F32, Precision::F64])
            .into_iter()
            .filter(|d| d.kind() == "gpu")
            .collect();
    if devices.is_empty() {
        eprintln!("SKIPPED group gpu: no GPU adapter found");
    }
    measure_group(c, "gpu", &devices, &member_sizes(&GPU_MEMBERS));
}

criterion_group!(throughput, cpu, gpu);
criterion_main!(throughput);
