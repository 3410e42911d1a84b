//! The fixed-step RK4 path against closed forms and invariants
//! (docs/MODEL.md §5, §6, §8), each within a stated tolerance.

use crate::common;
use common::*;
use gearsim::integrate::rk4::run_rk4;
use gearsim::model::damping::exact_restitution;
use gearsim::model::DampingMode;

const DEFAULT_DT: f64 = 2e-7;

/// eq. 32-36: one impact at V0 from 1 mm/s to 10 m/s leaves with the exact
/// restitution of the model to 1e-4, and with e(V0) to 0.5 % up to 1 m/s.
#[test]
fn single_impact_restitution() {
    for v0 in [1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.43, 1.0, 3.0, 10.0] {
        let (p, sim) = single_impact(v0, DampingMode::Restitution, DEFAULT_DT);
        let (m, traj) = collect(|sink| run_rk4::<f64>(&p, &sim, sink));
        assert_eq!((m.impacts_drive, m.impacts_back), (1, 0), "v0 {v0}");
        let last = traj.last().unwrap();
        assert_eq!(last.side, 0, "v0 {v0}: still in contact at the end");
        let restitution = -last.ds_m_s / v0;
        let lambda = p.restitution.lambda(v0);
        let exact = exact_restitution(lambda, v0);
        let fit = p.restitution.coefficient_of_restitution(v0);
        println!("V0 {v0:>6} m/s: simulated {restitution:.9}  exact {exact:.9}  e(V0) {fit:.6}  rel err {:.2e}", restitution / exact - 1.0);
        assert!(
            (restitution / exact - 1.0).abs() < 1e-4,
            "v0 {v0}: {restitution} vs exact {exact}"
        );
        if v0 <= 1.0 {
            assert!(
                (restitution / fit - 1.0).abs() < 5e-3,
                "v0 {v0}: {restitution} vs e(V0) {fit}"
            );
        }
        assert!((m.max_impact_velocity_m_s - v0).abs() < 1e-12 * v0);
    }
}

/// Damping "none": exit speed = entry speed, contact duration pi/omega_c and
/// peak penetration V0/omega_c (harmonic half-wave, MODEL.md §6). Duration and
/// peak to 1e-6 at the default dt. The exit speed of RK4 carries its known
/// amplitude error, |R(i omega h)| per step with
/// |R(iz)|^2 = 1 - z^6/72 + z^8/576: 1.5e-9 over one contact at dt = 2e-7 s
/// (checked against that closed form), below 1e-9 from dt/2 on.
#[test]
fn elastic_impact_duration_and_peak() {
    for v0 in [1e-3, 0.1, 1.0, 10.0] {
        for (dt, exit_bound) in [(DEFAULT_DT, 2e-9), (DEFAULT_DT / 2.0, 1e-9)] {
            let (p, sim) = single_impact(v0, DampingMode::None, dt);
            let (m, traj) = collect(|sink| run_rk4::<f64>(&p, &sim, sink));
            let omega_c = p.contact_angular_frequency(p.hertz_stiffness_n_m);
            let exit = -traj.last().unwrap().ds_m_s;
            let duration = m.drive_contact_fraction * sim.duration_s();
            let duration_exact = std::f64::consts::PI / omega_c;
            let peak_exact = v0 / omega_c;
            let z = omega_c * dt;
            let per_step = (1.0 - z.powi(6) / 72.0 + z.powi(8) / 576.0).sqrt();
            let predicted = per_step.powf(duration_exact / dt) - 1.0;
            println!(
                "V0 {v0} dt {dt:e}: exit {:.2e} (RK4 theory {predicted:.2e}), duration {:.2e}, peak {:.2e} (relative errors)",
                exit / v0 - 1.0,
                duration / duration_exact - 1.0,
                m.max_penetration_m / peak_exact - 1.0
            );
            assert!((exit / v0 - 1.0).abs() < exit_bound, "v0 {v0}: exit {exit}");
            let ratio = (exit / v0 - 1.0) / predicted;
            assert!(
                (0.7..1.3).contains(&ratio),
                "v0 {v0} dt {dt}: exit error is not RK4's: ratio {ratio}"
            );
            assert!(
                (duration / duration_exact - 1.0).abs() < 1e-6,
                "v0 {v0}: duration {duration} vs {duration_exact}"
            );
            assert!(
                (m.max_penetration_m / peak_exact - 1.0).abs() < 1e-6,
                "v0 {v0}: peak {} vs {peak_exact}",
                m.max_penetration_m
            );
            assert!(m.dissipated_energy_j.abs() < 1e-30);
        }
    }
}

/// The largest |q(x) / q(x0) - 1| over `traj`, x0 its first point.
fn max_relative_drift(
    traj: &[gearsim::integrate::TrajectoryPoint],
    q: impl Fn(&gearsim::integrate::TrajectoryPoint) -> f64,
) -> f64 {
    let q0 = q(&traj[0]);
    traj.iter()
        .map(|x| (q(x) / q0 - 1.0).abs())
        .fold(0.0, f64::max)
}

/// Without torque the line-of-action momentum is conserved (RK4 keeps linear
/// invariants exactly, so only round-off remains); with damping "none" and a
/// constant mesh the energy is too, to RK4's truncation error.
#[test]
fn invariants_over_20_ms() {
    let (p, sim) = paper_case(1);
    let (m, traj) = collect(|sink| run_rk4::<f64>(&p, &sim, sink));
    assert!(m.impacts_drive + m.impacts_back > 20);
    let drift = max_relative_drift(&traj, |x| momentum(&p, x));
    println!("RK4 momentum drift over 20 ms: {drift:.2e}");
    assert!(drift < 1e-13, "momentum drift {drift}");

    let mut elastic = p;
    elastic.restitution.mode = DampingMode::None;
    elastic.mesh_stiffness = gearsim::model::MeshStiffnessMode::Constant;
    let every_step = gearsim::integrate::SimSettings {
        output_every_steps: 1,
        ..sim
    };
    let (m, traj) = collect(|sink| run_rk4::<f64>(&elastic, &every_step, sink));
    assert!(m.impacts_drive + m.impacts_back > 20);
    let drift = max_relative_drift(&traj, |x| energy(&elastic, x));
    // RK4 loses about 3e-9 of the energy per contact at this dt (its
    // amplitude error, see elastic_impact_duration_and_peak): the bound stated
    // for this path is 1e-6 over 20 ms at dt = 2e-7 s.
    println!(
        "RK4 energy drift over 20 ms (damping none, constant mesh, {} impacts): {drift:.2e}",
        m.impacts_drive + m.impacts_back
    );
    assert!(drift < 1e-6, "energy drift {drift}");
}

/// Energy balance with damping: the kinetic energy lost in case 1 equals the
/// dissipated energy (no torque, so nothing else does work).
#[test]
fn dissipation_balances_energy_loss() {
    let (p, sim) = paper_case(1);
    let (m, traj) = collect(|sink| run_rk4::<f64>(&p, &sim, sink));
    let last = traj.last().unwrap();
    assert_eq!(last.side, 0);
    let lost = energy(&p, &traj[0]) - energy(&p, last);
    println!(
        "case 1: kinetic energy lost {lost:.9e} J, dissipated {:.9e} J",
        m.dissipated_energy_j
    );
    assert!((m.dissipated_energy_j / lost - 1.0).abs() < 1e-6);
}

/// f32 against f64 on the paper cases: max |dS| <= 1e-3 B over 0-20 ms.
#[test]
fn f32_tracks_f64_on_paper_cases() {
    for case in 1..=3 {
        let (p, sim) = paper_case(case);
        let (m64, t64) = collect(|sink| run_rk4::<f64>(&p, &sim, sink));
        let (m32, t32) = collect(|sink| run_rk4::<f32>(&p, &sim, sink));
        let d = max_ds(&t64, &t32) / p.backlash_m;
        println!("case {case}: RK4 f32 vs f64 max |dS| = {d:.2e} B");
        assert!(d <= 1e-3, "case {case}: {d} B");
        assert_eq!(
            (m64.impacts_drive, m64.impacts_back),
            (m32.impacts_drive, m32.impacts_back),
            "case {case}"
        );
    }
}

/// The observed order of RK4 over dt, dt/2, dt/4 (f64) on cases 1 and 2 is >= 3.
#[test]
fn convergence_order() {
    for case in [1, 2] {
        let (p, sim) = paper_case(case);
        let run = |f: u64| collect(|sink| run_rk4::<f64>(&p, &refine(&sim, f), sink)).1;
        let (a, b, c) = (run(1), run(2), run(4));
        let (e1, e2) = (max_ds(&a, &b), max_ds(&b, &c));
        let order = (e1 / e2).log2();
        println!("case {case}: |S(dt) - S(dt/2)| = {e1:.3e} m, |S(dt/2) - S(dt/4)| = {e2:.3e} m, observed order {order:.2}");
        assert!(order >= 3.0, "case {case}: order {order}");
    }
}

/// MODEL.md §8, case 1 (fig. 8): impacts on alternating flanks, the peak
/// penetration decreasing and the time between impacts growing.
#[test]
fn case1_features() {
    let (p, sim) = paper_case(1);
    let every_step = gearsim::integrate::SimSettings {
        output_every_steps: 1,
        ..sim
    };
    let (m, traj) = collect(|sink| run_rk4::<f64>(&p, &every_step, sink));
    assert!(m.impacts_drive > 5 && m.impacts_back > 5, "{m:?}");
    let events = contact_events(&p, &traj);
    assert_eq!(events.len() as u64, m.impacts_drive + m.impacts_back);
    for w in events.windows(2) {
        assert_ne!(
            w[0].0, w[1].0,
            "two impacts in a row on the same flank at {} s",
            w[1].1
        );
    }
    for w in events.windows(2) {
        assert!(w[1].2 < w[0].2, "peak penetration grew: {w:?}");
    }
    let gaps: Vec<f64> = events.windows(2).map(|w| w[1].1 - w[0].1).collect();
    for w in gaps.windows(2) {
        assert!(w[1] > w[0], "time between impacts shrank: {w:?}");
    }
}

/// Case 2 (fig. 9): drive-flank bounces, then the drive flank stays loaded,
/// with the pair count switching under load; no back-flank contact.
#[test]
fn case2_features() {
    let (p, sim) = paper_case(2);
    let (m, traj) = collect(|sink| run_rk4::<f64>(&p, &sim, sink));
    assert_eq!(m.impacts_back, 0);
    assert!(m.impacts_drive >= 2, "{m:?}");
    let last_gap = traj.iter().rposition(|x| x.side == 0).unwrap();
    let settled = &traj[last_gap + 1..];
    let settled_from = settled[0].t_s;
    println!(
        "case 2: {} drive impacts, in sustained contact from {:.2} ms",
        m.impacts_drive,
        settled_from * 1e3
    );
    assert!(
        settled_from < 0.01,
        "contact settles only at {settled_from} s"
    );
    let switches = settled
        .windows(2)
        .filter(|w| w[0].pairs != w[1].pairs)
        .count();
    assert!(switches > 10, "only {switches} pair switches under load");
    assert!(settled.iter().all(|x| x.side == 1 && x.pairs >= 1));
    let omega_end = traj.last().unwrap().omega1_rad_s;
    assert!(
        (omega_end - 450.0).abs() < 15.0,
        "omega1 at 20 ms: {omega_end}"
    );
}

/// Case 3 (fig. 10): impacts on both flanks on top of a low-frequency motion.
#[test]
fn case3_features() {
    let (p, sim) = paper_case(3);
    let (m, traj) = collect(|sink| run_rk4::<f64>(&p, &sim, sink));
    assert!(m.impacts_drive >= 2 && m.impacts_back >= 2, "{m:?}");
    // the forced motion: omega1 follows the 1000 rad/s drive (period 6.3 ms),
    // changing sign several times over 20 ms
    let sign_changes = traj
        .windows(2)
        .filter(|w| (w[0].omega1_rad_s > 0.0) != (w[1].omega1_rad_s > 0.0))
        .count();
    assert!(
        sign_changes >= 4,
        "omega1 changed sign {sign_changes} times"
    );
    assert!(m.separated_fraction > 0.9);
}
