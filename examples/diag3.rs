use gearsim::integrate::rk4::Rk4Member;
use gearsim::model::*;
fn main() {
    let mut p = PairParams::paper_pair();
    p.mesh_stiffness = MeshStiffnessMode::Constant;
    p.restitution.mode = DampingMode::None;
    let v0 = 0.94;
    p.initial_omega_rad_s = [v0 / p.mesh.base_radius_m[0], 0.0];
    let w = p.contact_angular_frequency(p.hertz_stiffness_n_m);
    let t_on = p.backlash_m / v0;
    for dt in [2e-7, 1e-7] {
    let mut m = Rk4Member::<f64>::new(&p);
    for _ in 0..560 { m.step(dt, true);
      let t = m.step as f64 * dt;
      if t > t_on { let exact = p.backlash_m + v0 / w * (w * (t - t_on)).sin(); eprintln!("dt {dt:e} t {t:e} err {:e} v {:e} side {:?}", m.state.s - exact, m.state.v, m.mode); break; }
    }
    }
}
