use gearsim::integrate::{rk4::run_rk4, SimSettings};
use gearsim::model::*;
fn main() {
    let mut p = PairParams::paper_pair();
    let args: Vec<String> = std::env::args().collect();
    let case: u32 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(1);
    let dt: f64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(2e-7);
    match case {
        1 => p.initial_omega_rad_s = [50.0, 0.0],
        2 => { p.initial_omega_rad_s = [50.0, 0.0]; p.torque[0].mean = 10.0; p.torque[1].mean = -10.0; }
        _ => { p.torque[0].amplitude = 0.1; p.torque[0].frequency = 1000.0; }
    }
    let steps = (0.02 / dt).round() as u64;
    let sim = SimSettings { dt_s: dt, steps, record_from_step: 0, output_every_steps: 1 };
    let mut traj64 = vec![];
    let t0 = std::time::Instant::now();
    let m = run_rk4::<f64>(&p, &sim, &mut |x| traj64.push(*x));
    eprintln!("f64 {:?} {:?}", t0.elapsed(), m);
    let mut traj32 = vec![];
    let m32 = run_rk4::<f32>(&p, &sim, &mut |x| traj32.push(*x));
    eprintln!("f32 {:?}", m32);
    let d = traj64.iter().zip(&traj32).map(|(a,b)| (a.s_m-b.s_m).abs()).fold(0.0, f64::max);
    let mut worst = 0.0f64;
    for (i,(a,b)) in traj64.iter().zip(&traj32).enumerate() {
        let d=(a.s_m-b.s_m).abs();
        if d > worst * 1.5 || a.side != b.side { if a.side != b.side || d > 1e-10 { eprintln!("t {:.6e} d {:.3e} s {:.4e} v {:.4e} side {} {} pairs {} {}", a.t_s, d, a.s_m, a.ds_m_s, a.side, b.side, a.pairs, b.pairs);} worst = worst.max(d); }
        if i > 0 && a.side != b.side && d > 1e-8 { break; }
    }
    eprintln!("max |dS| f32-f64 = {:e} = {:e} B; last omega1 {}", d, d / p.backlash_m, traj64.last().unwrap().omega1_rad_s);
}
#[allow(dead_code)]
fn unused() {}
