//! TEMPORARY probe of adapter arithmetic (removed before hand-back).
use wgpu::util::DeviceExt;

const SRC: &str = r#"
@group(0) @binding(0) var<storage, read> a: array<f32>;
@group(0) @binding(1) var<storage, read> b: array<f32>;
@group(0) @binding(2) var<storage, read> c: array<f32>;
@group(0) @binding(3) var<storage, read_write> o: array<f32>;
struct U { one: f32, zero: f32, p0: f32, p1: f32 }
@group(0) @binding(4) var<uniform> u: U;
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&a)) { return; }
    let x = a[i]; let y = b[i]; let z = c[i];
    o[8u*i+0u] = x * y + z;
    o[8u*i+1u] = x / y;
    o[8u*i+2u] = sqrt(abs(x));
    o[8u*i+3u] = sin(x * 10.0);
    o[8u*i+4u] = pow(abs(x), 0.25);
    let zz = z * 1e-4; let t = x + zz; o[8u*i+5u] = (t - x * u.one) - zz;
    let zz2 = z * 1e-4; let t2 = x + zz2; o[8u*i+6u] = (t2 - x) - zz2;
    o[8u*i+7u] = x / 6.0;
}
"#;

fn run(adapter: &wgpu::Adapter) {
    let info = adapter.get_info();
    let (device, queue) =
        pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default())).unwrap();
    let n = 1 << 16;
    let mut s = 12345u64;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    };
    let a: Vec<f32> = (0..n).map(|_| rnd() * 3.0).collect();
    let b: Vec<f32> = (0..n).map(|_| rnd() + 1.5).collect();
    let c: Vec<f32> = (0..n).map(|_| rnd()).collect();
    let mk = |d: &[f32]| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: None,
            contents: bytemuck::cast_slice(d),
            usage: wgpu::BufferUsages::STORAGE,
        })
    };
    let (ba, bb, bc) = (mk(&a), mk(&b), mk(&c));
    let size = (n * 8 * 4) as u64;
    let bu = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&[1.0f32, 0.0, 0.0, 0.0]),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let bo = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let rb = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: None,
        source: wgpu::ShaderSource::Wgsl(SRC.into()),
    });
    let pipe = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: None,
        layout: None,
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipe.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: ba.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: bb.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: bc.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: bo.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 4,
                resource: bu.as_entire_binding(),
            },
        ],
    });
    let mut enc = device.create_command_encoder(&Default::default());
    {
        let mut p = enc.begin_compute_pass(&Default::default());
        p.set_pipeline(&pipe);
        p.set_bind_group(0, &bg, &[]);
        p.dispatch_workgroups(n as u32 / 64, 1, 1);
    }
    enc.copy_buffer_to_buffer(&bo, 0, &rb, 0, size);
    queue.submit([enc.finish()]);
    rb.slice(..).map_async(wgpu::MapMode::Read, |r| r.unwrap());
    device
        .poll(wgpu::PollType::Wait {
            submission_index: None,
            timeout: Some(std::time::Duration::from_secs(30)),
        })
        .unwrap();
    let o: Vec<f32> = bytemuck::cast_slice(&rb.slice(..).get_mapped_range().unwrap()).to_vec();
    let mut mism = [0usize; 8];
    let mut fused = [0usize; 8];
    let mut maxulp = [0i64; 8];
    for i in 0..n {
        let (x, y, z) = (a[i], b[i], c[i]);
        let exp = [
            x * y + z,
            x / y,
            x.abs().sqrt(),
            (x * 10.0).sin(),
            x.abs().powf(0.25),
            {
                let t = x + z * 1e-4;
                (t - x) - z * 1e-4
            },
            {
                let t = x + z * 1e-4;
                (t - x) - z * 1e-4
            },
            x / 6.0,
        ];
        let fus = [
            x.mul_add(y, z),
            x / y,
            0.0,
            0.0,
            0.0,
            x.mul_add(y, -(z * x)),
            0.0,
            x.mul_add(z, y),
        ];
        for k in 0..8 {
            let g = o[8 * i + k];
            if g.to_bits() != exp[k].to_bits() {
                mism[k] += 1;
                if g.to_bits() == fus[k].to_bits() {
                    fused[k] += 1;
                }
            }
            let ulp = (g.to_bits() as i64 - exp[k].to_bits() as i64).abs();
            if ulp > maxulp[k] && ulp < 1000000 {
                maxulp[k] = ulp;
            }
        }
    }
    println!(
        "{:?} {} {:?}: mismatches {:?}\n   of which fused {:?}\n   max ulp {:?}",
        info.backend, info.name, info.device_type, mism, fused, maxulp
    );
}

#[test]
fn probe() {
    for backends in [wgpu::Backends::GL, wgpu::Backends::VULKAN] {
        let inst = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        for ad in pollster::block_on(inst.enumerate_adapters(backends)) {
            let i = ad.get_info();
            println!(
                "adapter {:?} {} {:?} f64={}",
                i.backend,
                i.name,
                i.device_type,
                ad.features().contains(wgpu::Features::SHADER_F64)
            );
            run(&ad);
        }
    }
}
