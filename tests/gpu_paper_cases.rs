//! The paper's three cases (MODEL.md §8) on the GPU against the CPU path.
mod gpu_support;

use gearsim::gpu::{AdapterReport, Precision};
use gearsim::integrate::rk4::run_rk4;
use gearsim::integrate::TrajectoryPoint;
use gearsim::metrics::Metrics;
use gpu_support::{adapters, engine, engine_with, paper_case};
use std::time::Instant;

fn cpu<T: gearsim::model::Real>(case: u32) -> (Vec<TrajectoryPoint>, Metrics) {
    let (p, sim) = paper_case(case);
    let mut rows = Vec::new();
    let m = run_rk4::<T>(&p, &sim, &mut |x| rows.push(*x));
    (rows, m)
}

/// max |dS| / B between two trajectories with the same rows.
fn max_ds(a: &[TrajectoryPoint], b: &[TrajectoryPoint], backlash: f64) -> f64 {
    assert_eq!(a.len(), b.len(), "row counts");
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            assert_eq!(x.t_s, y.t_s);
            (x.s_m - y.s_m).abs() / backlash
        })
        .fold(0.0, f64::max)
}

fn compare(precision: Precision) {
    for adapter in adapters(precision == Precision::F64) {
        let label = AdapterReport::of(&adapter).label();
        let mut gpu = engine(adapter, precision);
        for case in 1..=3 {
            let (p, sim) = paper_case(case);
            let started = Instant::now();
            let mut rows = Vec::new();
            let m = gpu.run_single(&p, &sim, &mut |x| rows.push(*x)).unwrap();
            let took = started.elapsed();
            let (rows32, m32) = cpu::<f32>(case);
            let (rows64, m64) = cpu::<f64>(case);
            let d32 = max_ds(&rows, &rows32, p.backlash_m);
            let d64 = max_ds(&rows, &rows64, p.backlash_m);
            let bits = rows.iter().zip(&rows32).filter(|(a, b)| a != b).count();
            println!(
                "{label} {} case {case}: max|dS| vs CPU f32 {d32:.3e} B, vs CPU f64 {d64:.3e} B; rows differing from CPU f32: {bits}/{}; impacts gpu {}/{} cpu32 {}/{} cpu64 {}/{}; {took:?}",
                precision.name(), rows.len(), m.impacts_drive, m.impacts_back, m32.impacts_drive, m32.impacts_back, m64.impacts_drive, m64.impacts_back
            );
            match precision {
                Precision::F32 => {
                    assert!(
                        d32 <= 1e-4,
                        "{label} case {case}: GPU f32 vs CPU f32 {d32:e} B"
                    );
                    assert!(
                        d64 <= 1e-3,
                        "{label} case {case}: GPU f32 vs CPU f64 {d64:e} B"
                    );
                    assert_eq!(
                        (m.impacts_drive, m.impacts_back),
                        (m32.impacts_drive, m32.impacts_back),
                        "{label} case {case}"
                    );
                }
                Precision::F64 => {
                    assert!(
                        d64 <= 1e-6,
                        "{label} case {case}: GPU f64 vs CPU f64 {d64:e} B"
                    );
                    assert_eq!(
                        (m.impacts_drive, m.impacts_back),
                        (m64.impacts_drive, m64.impacts_back),
                        "{label} case {case}"
                    );
                }
            }
        }
    }
}

/// The configs are the cases as the brief states them (to round-off of the
/// unit conversions).
#[test]
fn configs_are_the_paper_cases() {
    for case in 1..=3 {
        let (p, sim) = paper_case(case);
        let (q, sim_q) = gpu_support::paper_case_built(case);
        assert_eq!(sim, sim_q, "case {case}");
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
        assert!(
            close(p.hertz_stiffness_n_m, q.hertz_stiffness_n_m),
            "case {case}"
        );
        assert!(close(p.backlash_m, q.backlash_m), "case {case}");
        for g in 0..2 {
            assert!(close(p.inertia_kg_m2[g], q.inertia_kg_m2[g]), "case {case}");
            assert!(
                close(p.initial_omega_rad_s[g], q.initial_omega_rad_s[g]),
                "case {case}"
            );
            assert_eq!(p.torque[g], q.torque[g], "case {case}");
        }
        assert_eq!(
            (p.geometry, p.mesh_stiffness),
            (q.geometry, q.mesh_stiffness),
            "case {case}"
        );
    }
}

/// Runs `p` on `gpu` and on the CPU path with its trajectory, prints how
/// many rows differ, and on a software adapter asserts that none does and
/// that the metrics are equal.
fn same_as_cpu(
    gpu: &mut gearsim::gpu::GpuEngine,
    p: &gearsim::model::PairParams,
    sim: &gearsim::integrate::SimSettings,
    precision: Precision,
    software: bool,
    what: &str,
) {
    let mut rows = Vec::new();
    let m = gpu.run_single(p, sim, &mut |x| rows.push(*x)).unwrap();
    let mut cpu_rows = Vec::new();
    let cpu_m = match precision {
        Precision::F32 => run_rk4::<f32>(p, sim, &mut |x| cpu_rows.push(*x)),
        Precision::F64 => run_rk4::<f64>(p, sim, &mut |x| cpu_rows.push(*x)),
    };
    // Debug text tells every two floats apart that differ in a bit (-0 from
    // +0 too), which `==` does not
    let same =
        |a: &dyn std::fmt::Debug, b: &dyn std::fmt::Debug| format!("{a:?}") == format!("{b:?}");
    let differing = rows
        .iter()
        .zip(&cpu_rows)
        .filter(|(a, b)| !same(a, b))
        .count();
    let metrics_same = same(&m, &cpu_m);
    println!(
        "{what}: {differing} of {} rows differ from the CPU path, metrics {}",
        rows.len(),
        if metrics_same { "equal" } else { "differ" }
    );
    if software {
        assert_eq!(rows.len(), cpu_rows.len(), "{what}");
        assert_eq!(differing, 0, "{what}");
        assert!(metrics_same, "{what}: {m:?} against {cpu_m:?}");
    }
}

/// The kernel and the CPU path compute sin, cos and pow with the same functions
/// (src/model/elementary.rs), so on the software adapters, which round like
/// the CPU, every trajectory row and metric of all three paper cases is the
/// same to the bit, in f32 and f64, with the configured damping, without
/// it, (case 3) with the kernel's other switches: constant mesh
/// stiffness, a restitution exponent other than 1/4, a varying T2, and
/// (case 1) at rest with signed zeros. (A hardware GPU that contracts a*b + c into an FMA would not: this
/// checks the kernel and its guards against the shader compilers' rewrites,
/// see the head of shaders/gearsim.wgsl.)
#[test]
fn bit_for_bit_on_software_adapters() {
    for precision in [Precision::F32, Precision::F64] {
        for adapter in adapters(precision == Precision::F64) {
            let label = AdapterReport::of(&adapter).label();
            let software = adapter.get_info().device_type == wgpu::DeviceType::Cpu;
            let mut gpu = engine(adapter, precision);
            let variants = [1, 2, 3]
                .into_iter()
                .flat_map(|c| [(c, "restitution"), (c, "none")])
                .chain([(3, "switches"), (1, "signed zeros")]);
            for (case, variant) in variants {
                let (mut p, sim) = paper_case(case);
                match variant {
                    "none" => p.restitution.mode = gearsim::model::DampingMode::None,
                    // the kernel's other branches (src/gpu/specialize.rs):
                    // constant mesh, the general pow, a varying T2
                    "switches" => {
                        p.mesh_stiffness = gearsim::model::MeshStiffnessMode::Constant;
                        p.restitution.exponent = 0.3;
                        p.torque[1].amplitude = 0.05;
                        p.torque[1].frequency = 700.0;
                    }
                    // at rest with T1, T2 and the speeds -0: omega1 stays -0
                    // on the CPU path, so on the GPU too if the kernel's
                    // `keep(x)` (x plus a uniform the compiler cannot see)
                    // adds -0, which changes no bit (+0 turns -0 into +0)
                    "signed zeros" => {
                        p.initial_omega_rad_s = [-0.0, -0.0];
                        p.torque[0].mean = -0.0;
                        p.torque[1].mean = -0.0;
                    }
                    _ => {}
                }
                let what = format!("{label} {} case {case}, {variant}", precision.name());
                same_as_cpu(&mut gpu, &p, &sim, precision, software, &what);
            }
        }
    }
}

#[test]
fn paper_cases_f32() {
    compare(Precision::F32);
}

#[test]
fn paper_cases_f64() {
    compare(Precision::F64);
}

/// With the phase table (`GpuOptions::phase_table`, the default) whole-step
/// trials read sin/cos(w t) from the host's table, and without it they
/// compute them: either way, on the software adapters the numbers are the
/// CPU path's, bit for bit, for a sine T1 (case 3), a varying T2 as well,
/// and many members with varied phases, one of them at another frequency
/// (which computes its own, through the kernel's general path, when the
/// run has a table).
#[test]
fn phase_table_gives_the_same_bits() {
    use gearsim::integrate::rk4::run_rk4_group;
    for (precision, phase_table) in [
        (Precision::F32, true),
        (Precision::F32, false),
        (Precision::F64, true),
        (Precision::F64, false),
    ] {
        for adapter in adapters(precision == Precision::F64) {
            let label = AdapterReport::of(&adapter).label();
            let software = adapter.get_info().device_type == wgpu::DeviceType::Cpu;
            let options = gearsim::gpu::GpuOptions {
                precision,
                phase_table: Some(phase_table),
                ..Default::default()
            };
            let mut gpu = engine_with(adapter, &options);
            for varying_t2 in [false, true] {
                let (mut p, sim) = paper_case(3);
                if varying_t2 {
                    p.torque[1].amplitude = 0.05;
                    p.torque[1].frequency = 700.0;
                }
                let what = format!(
                    "{label} {} case 3 (T2 varies: {varying_t2}), phase table: {phase_table}",
                    precision.name()
                );
                same_as_cpu(&mut gpu, &p, &sim, precision, software, &what);
            }
            let mut members = gearsim::bench::bench_members(96);
            members[7].torque[0].frequency = 6000.0;
            let sim = gearsim::bench::bench_sim(3000);
            let gpu_m = gpu.run_members(&members, &sim).unwrap();
            let cpu_m = match precision {
                Precision::F32 => run_rk4_group::<f32>(&members, &sim, &|| false),
                Precision::F64 => run_rk4_group::<f64>(&members, &sim, &|| false),
            }
            .unwrap();
            let differing = gpu_m.iter().zip(&cpu_m).filter(|(a, b)| a != b).count();
            println!(
                "{label} {}, phase table {phase_table}: {differing} of 96 bench members differ",
                precision.name()
            );
            if software {
                assert_eq!(differing, 0, "{label}");
            }
        }
    }
}
