//! The fixed-step RK4 path against the adaptive f64 reference:
//! the paper's three cases over 0-20 ms, and single impacts.

use crate::common;
use common::*;
use gearsim::integrate::adaptive::{run_adaptive, AdaptiveOptions};
use gearsim::integrate::rk4::run_rk4;
use gearsim::model::damping::exact_restitution;
use gearsim::model::DampingMode;

/// RK4 (f64) at each config's dt against the reference: max |dS| <= 1e-3 B
/// over 0-20 ms and identical impact counts per flank; RK4 in f32 too.
#[test]
fn paper_cases_rk4_against_adaptive() {
    for case in 1..=3 {
        let (p, sim) = paper_case(case);
        let (reference, t_ref) =
            collect(|sink| run_adaptive(&p, &sim, &AdaptiveOptions::default(), sink));
        for (name, (m, t)) in [
            ("f64", collect(|sink| run_rk4::<f64>(&p, &sim, sink))),
            ("f32", collect(|sink| run_rk4::<f32>(&p, &sim, sink))),
        ] {
            let d = max_ds(&t_ref, &t) / p.backlash_m;
            println!(
                "case {case}: RK4 {name} at dt = {:e} s vs adaptive: max |dS| = {d:.2e} B, impacts {}/{} vs {}/{}",
                sim.dt_s, m.impacts_drive, m.impacts_back, reference.impacts_drive, reference.impacts_back
            );
            assert!(d <= 1e-3, "case {case} {name}: {d} B");
            assert_eq!(
                m.impacts_drive, reference.impacts_drive,
                "case {case} {name}"
            );
            assert_eq!(m.impacts_back, reference.impacts_back, "case {case} {name}");
            // the metrics agree too (peaks are O(dt^3) or better, means O(dt^2))
            let rel = |a: f64, b: f64| ((a - b) / b).abs();
            for (got, want, tolerance) in [
                (m.max_penetration_m, reference.max_penetration_m, 1e-3),
                (m.max_force_n, reference.max_force_n, 2e-5),
                (m.dte_rms_m, reference.dte_rms_m, 1e-3),
                (m.dissipated_energy_j, reference.dissipated_energy_j, 1e-3),
            ] {
                assert!(rel(got, want) < tolerance, "case {case} {name}");
            }
        }
    }
}

/// The reference's single impact: the simulated coefficient of restitution
/// equals the exact one (eq. 32-34) to 1e-6, and e(V0) (eq. 36) to 0.5 % for
/// V0 <= 1 m/s; elastic: exit speed, duration and peak penetration.
#[test]
fn adaptive_single_impact() {
    for v0 in [1e-3, 1e-2, 0.1, 0.43, 1.0, 3.0, 10.0] {
        let (p, sim) = single_impact(v0, DampingMode::Restitution, 2e-7);
        let (m, traj) = collect(|sink| run_adaptive(&p, &sim, &AdaptiveOptions::default(), sink));
        assert_eq!((m.impacts_drive, m.impacts_back), (1, 0));
        let restitution = -traj.last().unwrap().ds_m_s / v0;
        let exact = exact_restitution(p.restitution.lambda(v0), v0);
        assert!(
            (restitution / exact - 1.0).abs() < 1e-6,
            "v0 {v0}: {restitution} vs {exact}"
        );
        if v0 <= 1.0 {
            let fit = p.restitution.coefficient_of_restitution(v0);
            assert!((restitution / fit - 1.0).abs() < 5e-3, "v0 {v0}");
        }
        let (p, sim) = single_impact(v0, DampingMode::None, 2e-7);
        let (m, traj) = collect(|sink| run_adaptive(&p, &sim, &AdaptiveOptions::default(), sink));
        let omega_c = p.contact_angular_frequency(p.hertz_stiffness_n_m);
        assert!((-traj.last().unwrap().ds_m_s / v0 - 1.0).abs() < 1e-9);
        let duration = m.drive_contact_fraction * sim.duration_s();
        assert!((duration * omega_c / std::f64::consts::PI - 1.0).abs() < 1e-6);
        assert!((m.max_penetration_m * omega_c / v0 - 1.0).abs() < 1e-6);
    }
}
