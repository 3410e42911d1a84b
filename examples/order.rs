use gearsim::integrate::{rk4::run_rk4, SimSettings};
use gearsim::model::*;
fn traj(p: &PairParams, dt: f64, every: u64) -> Vec<f64> {
    let sim = SimSettings { dt_s: dt, steps: (0.02 / dt).round() as u64, record_from_step: 0, output_every_steps: every };
    let mut v = vec![];
    let m = run_rk4::<f64>(p, &sim, &mut |x| v.push(x.s_m));
    eprintln!("  dt {dt:e}: impacts {} {}", m.impacts_drive, m.impacts_back);
    v
}
fn main() {
    for case in 1..=3 {
        let mut p = PairParams::paper_pair();
        match case {
            1 => p.initial_omega_rad_s = [50.0, 0.0],
            2 => { p.initial_omega_rad_s = [50.0, 0.0]; p.torque[0].mean = 10.0; p.torque[1].mean = -10.0; }
            _ => { p.torque[0].amplitude = 0.1; p.torque[0].frequency = 1000.0; }
        }
        let dt: f64 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(2e-7);
        let a = traj(&p, dt, 5); let b = traj(&p, dt/2.0, 10); let c = traj(&p, dt/4.0, 20); let r = traj(&p, dt/16.0, 80);
        let md = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a,b)| (a-b).abs()).fold(0.0, f64::max);
        let (e1, e2) = (md(&a,&b), md(&b,&c));
        eprintln!("case {case}: |dt - dt/2| {e1:e} |dt/2-dt/4| {e2:e} order {:.2}; vs dt/16: {:e} {:e} {:e} (B units {:e})", (e1/e2).log2(), md(&a,&r), md(&b,&r), md(&c,&r), md(&a,&r)/p.backlash_m);
    }
}
