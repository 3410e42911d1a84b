use gearsim::integrate::{rk4::run_rk4, SimSettings, TrajectoryPoint};
use gearsim::model::*;
fn traj(p: &PairParams, dt: f64, every: u64) -> Vec<TrajectoryPoint> {
    let sim = SimSettings { dt_s: dt, steps: (0.02 / dt).round() as u64, record_from_step: 0, output_every_steps: every };
    let mut v = vec![];
    run_rk4::<f64>(p, &sim, &mut |x| v.push(*x));
    v
}
fn main() {
    let mut p = PairParams::paper_pair();
    p.initial_omega_rad_s = [50.0, 0.0];
    let a = traj(&p, 2e-7, 1); let b = traj(&p, 1e-7, 2);
    let mut worst = 1e-13;
    for (x, y) in a.iter().zip(&b) {
        let d = (x.s_m - y.s_m).abs();
        if d > 2.0 * worst { worst = d; eprintln!("t {:.7e} d {:.3e} s {:.6e} v {:.4e} side {} {} pairs {} {} w1 {:.4}", x.t_s, d, x.s_m, x.ds_m_s, x.side, y.side, x.pairs, y.pairs, x.omega1_rad_s); }
    }
}
