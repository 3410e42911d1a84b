//! The paper's three cases (MODEL.md §8) on the GPU against the CPU path.
mod gpu_support;

use gearsim::gpu::{AdapterReport, Precision};
use gearsim::integrate::rk4::run_rk4;
use gearsim::integrate::TrajectoryPoint;
use gearsim::metrics::Metrics;
use gpu_support::{adapters, engine, paper_case};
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

#[test]
fn paper_cases_f32() {
    compare(Precision::F32);
}

#[test]
fn paper_cases_f64() {
    compare(Precision::F64);
}
