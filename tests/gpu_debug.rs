mod gpu_support;
use gearsim::gpu::{GpuEngine, GpuOptions, Precision, AdapterReport};
use gearsim::integrate::rk4::run_rk4;
use gearsim::model::DampingMode;
fn go<T: gearsim::model::Real>(ad: &wgpu::Adapter, prec: Precision, damping: DampingMode) {
    for case in [1, 2, 3] {
        let (mut p, sim) = gpu_support::paper_case(case);
        p.restitution.mode = damping;
        let mut e = GpuEngine::from_adapter(ad.clone(), &GpuOptions { precision: prec, ..Default::default() }).unwrap();
        let mut rows = Vec::new();
        let m = e.run_single(&p, &sim, &mut |x| rows.push(*x)).unwrap();
        let mut cpu = Vec::new();
        let mc = run_rk4::<T>(&p, &sim, &mut |x| cpu.push(*x));
        let diff = rows.iter().zip(&cpu).filter(|(a, b)| a != b).count();
        let first = rows.iter().zip(&cpu).position(|(a, b)| a != b);
        println!("{} {prec:?} {damping:?} case {case}: rows differ {diff}/{} first {first:?}; metrics equal {}", AdapterReport::of(ad).label(), rows.len(), m == mc);
        if let Some(f) = first { println!("  gpu {:?}\n  cpu {:?}", rows[f], cpu[f]); }
    }
}
#[test]
fn debug() {
    for ad in gpu_support::adapters(false) {
        go::<f32>(&ad, Precision::F32, DampingMode::None);
        go::<f32>(&ad, Precision::F32, DampingMode::Restitution);
        if ad.features().contains(wgpu::Features::SHADER_F64) {
            go::<f64>(&ad, Precision::F64, DampingMode::None);
            go::<f64>(&ad, Precision::F64, DampingMode::Restitution);
        }
    }
}
