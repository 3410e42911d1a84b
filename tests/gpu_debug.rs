#[test]
fn debug() {
    let source = gearsim::gpu::shader::source(gearsim::gpu::Precision::F32).replace(
        "override WORKGROUP_SIZE: u32 = 64u;",
        "const WORKGROUP_SIZE: u32 = 64u;",
    );
    let module = naga::front::wgsl::parse_str(&source).unwrap();
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .unwrap();
    let options = naga::back::glsl::Options {
        version: naga::back::glsl::Version::Embedded {
            version: 310,
            is_webgl: false,
        },
        ..Default::default()
    };
    let po = naga::back::glsl::PipelineOptions {
        shader_stage: naga::ShaderStage::Compute,
        entry_point: "advance".into(),
        multiview: None,
    };
    let mut out = String::new();
    let mut w = naga::back::glsl::Writer::new(
        &mut out,
        &module,
        &info,
        &options,
        &po,
        naga::proc::BoundsCheckPolicies::default(),
    )
    .unwrap();
    w.write().unwrap();
    std::fs::write("/tmp/gpu_helper_scratch/advance.glsl", out).unwrap();
}
