//! The kernel's sin, cos and pow (shaders/gearsim.wgsl) and their Rust twins in
//! src/model/elementary.rs give the same bits, and both are accurate: what a
//! shared sin/pow for the CPU path would rest on. Also how often each
//! differs from libm, which is why GPU and CPU differ in the last bit in
//! the paper's case 3 (sin) and at some impacts (pow). Same bits on Mesa's
//! software adapters; on other adapters within 4 eps of the twin.
use crate::gpu_support;

use gearsim::gpu::{elementary, shader, AdapterReport, GpuReal, Precision};
use gearsim::model::Real;
use wgpu::util::DeviceExt;

const PROBE: &str = r#"
@group(0) @binding(7) var<storage, read_write> probe: array<real>;

@compute @workgroup_size(64)
fn probe_elementary(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n = arrayLength(&probe) / 6u;
    let i = gid.x;
    if (i >= n) {
        return;
    }
    let sc = sin_cos_real(probe[i]);
    probe[3u * n + i] = sc.x;
    probe[4u * n + i] = sc.y;
    probe[5u * n + i] = pow_real(probe[n + i], probe[2u * n + i]);
}
"#;

/// Inputs: sin arguments over the torque range and beyond, pow over impact
/// speeds 1 mm/s .. 100 m/s in mm/s with the exponents 1/4 (the fit's) and others.
fn inputs<T: Real>(n: usize) -> (Vec<T>, Vec<T>, Vec<T>) {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut x = Vec::with_capacity(n);
    let mut a = Vec::with_capacity(n);
    let mut p = Vec::with_capacity(n);
    for i in 0..n {
        x.push(T::c(
            (next() - 0.5) * 2.0 * if i % 2 == 0 { 70.0 } else { 3000.0 },
        ));
        a.push(T::c(10f64.powf(5.0 * next())));
        p.push(T::c([0.25, 0.25, 0.3, 0.5, 0.125, 1.0 / 3.0][i % 6]));
    }
    (x, a, p)
}

/// The kernel's sin, cos and pow of `x` and `a^p` on `adapter`: the probe
/// buffer's last three sixths.
fn run_probe<T: GpuReal>(adapter: &wgpu::Adapter, x: &[T], a: &[T], p: &[T]) -> Vec<T> {
    let n = x.len();
    let mut features = wgpu::Features::empty();
    if T::PRECISION == Precision::F64 {
        features |= wgpu::Features::SHADER_F64;
    }
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        required_features: features,
        ..Default::default()
    }))
    .unwrap();
    let mut data = Vec::with_capacity(6 * n);
    data.extend(x);
    data.extend(a);
    data.extend(p);
    data.extend(std::iter::repeat_n(T::zero(), 3 * n));
    let bytes = std::mem::size_of_val(&data[..]) as u64;
    let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&data),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
    });
    let read = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: bytes,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let source = shader::source(T::PRECISION, gearsim::gpu::PHASE_TABLE_VEC4S) + PROBE;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: None,
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: None,
        layout: None,
        module: &module,
        entry_point: Some("probe_elementary"),
        compilation_options: Default::default(),
        cache: None,
    });
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry {
            binding: 7,
            resource: buffer.as_entire_binding(),
        }],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.dispatch_workgroups((n as u32).div_ceil(64), 1, 1);
    }
    encoder.copy_buffer_to_buffer(&buffer, 0, &read, 0, bytes);
    queue.submit([encoder.finish()]);
    read.slice(..)
        .map_async(wgpu::MapMode::Read, |r| r.unwrap());
    device
        .poll(wgpu::PollType::Wait {
            submission_index: None,
            timeout: Some(std::time::Duration::from_secs(60)),
        })
        .unwrap();
    let out: Vec<T> = bytemuck::pod_collect_to_vec(&read.slice(..).get_mapped_range().unwrap());
    out[3 * n..].to_vec()
}

/// How the kernel, its Rust twin and libm differ on the probe's inputs.
#[derive(Default)]
struct Gaps {
    /// Results where kernel and twin differ (counts).
    sin_twin: usize,
    cos_twin: usize,
    pow_twin: usize,
    /// Results where the twin differs from libm in T (counts).
    sin_libm: usize,
    pow_libm: usize,
    /// The twin's error against f64 libm [eps].
    sin_err: f64,
    cos_err: f64,
    pow_err: f64,
    /// The kernel's own distance from the twin and from f64 libm [eps].
    twin_gap: f64,
    kernel_err: f64,
}

fn gaps<T: GpuReal>(x: &[T], a: &[T], p: &[T], kernel: &[T]) -> Gaps {
    let n = x.len();
    let (gpu_sin, gpu_cos, gpu_pow) = (&kernel[..n], &kernel[n..2 * n], &kernel[2 * n..]);
    let mut g = Gaps::default();
    let eps = T::epsilon().to_f64();
    for i in 0..n {
        let (s, c) = elementary::sin_cos(x[i]);
        let q = elementary::pow(a[i], p[i]);
        g.sin_twin += (s.to_f64().to_bits() != gpu_sin[i].to_f64().to_bits()) as usize;
        g.cos_twin += (c.to_f64().to_bits() != gpu_cos[i].to_f64().to_bits()) as usize;
        g.cos_err = g
            .cos_err
            .max((c.to_f64() - x[i].to_f64().cos()).abs() / T::epsilon().to_f64());
        g.pow_twin += (q.to_f64().to_bits() != gpu_pow[i].to_f64().to_bits()) as usize;
        g.sin_libm += (s != x[i].sin()) as usize;
        g.pow_libm += (q != a[i].powf(p[i])) as usize;
        // error in units of the type's epsilon, against f64 libm
        let exact_sin = x[i].to_f64().sin();
        let exact_pow = a[i].to_f64().powf(p[i].to_f64());
        g.sin_err = g
            .sin_err
            .max((s.to_f64() - exact_sin).abs() / T::epsilon().to_f64());
        g.pow_err = g
            .pow_err
            .max(((q.to_f64() - exact_pow) / exact_pow).abs() / T::epsilon().to_f64());
        let (ks, kc, kq) = (
            gpu_sin[i].to_f64(),
            gpu_cos[i].to_f64(),
            gpu_pow[i].to_f64(),
        );
        g.twin_gap = g
            .twin_gap
            .max((ks - s.to_f64()).abs() / eps)
            .max((kc - c.to_f64()).abs() / eps)
            .max(((kq - q.to_f64()) / q.to_f64()).abs() / eps);
        g.kernel_err = g
            .kernel_err
            .max((ks - exact_sin).abs() / eps)
            .max((kc - x[i].to_f64().cos()).abs() / eps)
            .max(((kq - exact_pow) / exact_pow).abs() / eps);
    }
    g
}

fn check<T: GpuReal>() {
    for adapter in gpu_support::adapters(T::PRECISION == Precision::F64) {
        let label = AdapterReport::of(&adapter).label();
        let info = adapter.get_info();
        let n = 1 << 14;
        let (x, a, p) = inputs::<T>(n);
        let kernel = run_probe(&adapter, &x, &a, &p);
        let Gaps {
            sin_twin,
            cos_twin,
            pow_twin,
            sin_libm,
            pow_libm,
            sin_err,
            cos_err,
            pow_err,
            twin_gap,
            kernel_err,
        } = gaps(&x, &a, &p, &kernel);
        println!(
            "{label} {}: kernel vs twin: sin {sin_twin}, cos {cos_twin}, pow {pow_twin} of {n} differ; twin vs libm: \
             sin {sin_libm}, pow {pow_libm} differ; twin error: sin {sin_err:.2}, cos {cos_err:.2} eps (absolute), pow {pow_err:.2} eps",
            T::PRECISION.name()
        );
        println!(
            "{label} {}: kernel vs twin at most {twin_gap:.2} eps; kernel vs f64 libm at most {kernel_err:.2} eps",
            T::PRECISION.name()
        );
        if gpu_support::rounds_like_the_cpu(&info) {
            assert_eq!(
                (sin_twin, cos_twin, pow_twin),
                (0, 0, 0),
                "{label}: kernel and twin differ"
            );
        } else {
            // a hardware GPU may contract a*b + c in the polynomials and the
            // range reduction, which moves a result by an ulp or two: the
            // kernel within 4 eps of the twin, and as accurate as the
            // twin's bounds below allow plus those 4 eps
            assert!(
                twin_gap <= 4.0,
                "{label}: kernel {twin_gap} eps from the twin"
            );
            assert!(kernel_err < 12.0, "{label}: kernel error {kernel_err} eps");
        }
        // sin to about 1 eps (absolute, |x| < 3000); pow to |p ln x| eps, as
        // exp(p ln x) must (about 4 eps for x < 1e5)
        assert!(
            sin_err < 2.0 && cos_err < 2.0 && pow_err < 8.0,
            "{label}: {sin_err} {cos_err} {pow_err}"
        );
    }
}

#[test]
fn f32_kernel_functions_equal_their_twins() {
    check::<f32>();
}

#[test]
fn f64_kernel_functions_equal_their_twins() {
    check::<f64>();
}
