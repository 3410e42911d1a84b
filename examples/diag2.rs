use gearsim::integrate::{rk4::run_rk4, SimSettings, TrajectoryPoint};
use gearsim::model::*;
fn main() {
    let mut p = PairParams::paper_pair();
    p.mesh_stiffness = MeshStiffnessMode::Constant;
    p.restitution.mode = DampingMode::None;
    let v0 = 0.94;
    p.initial_omega_rad_s = [v0 / p.mesh.base_radius_m[0], 0.0];
    let w = p.contact_angular_frequency(p.hertz_stiffness_n_m);
    let t_on = p.backlash_m / v0;
    for dt in [4e-7, 2e-7, 1e-7, 5e-8] {
        let sim = SimSettings { dt_s: dt, steps: (1e-4 / dt).round() as u64, record_from_step: 0, output_every_steps: 1 };
        let mut v: Vec<TrajectoryPoint> = vec![];
        run_rk4::<f64>(&p, &sim, &mut |x| v.push(*x));
        let mut e: f64 = 0.0;
        for x in &v {
            let t = x.t_s;
            let exact = if t < t_on { v0 * t } else if t < t_on + std::f64::consts::PI / w { p.backlash_m + v0 / w * (w * (t - t_on)).sin() } else { p.backlash_m - v0 * (t - t_on - std::f64::consts::PI / w) };
            if dt == 1e-7 && (x.s_m - exact).abs() > 1e-11 && t < 6e-5 { eprintln!("t {t:e} err {:e} side {}", x.s_m - exact, x.side); }
            e = e.max((x.s_m - exact).abs());
        }
        eprintln!("dt {dt:e} max err {e:e}");
    }
}
