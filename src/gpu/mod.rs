//! The GPU path: shaders/gearsim.wgsl runs the event-aware fixed-step RK4 of
//! [`crate::integrate::rk4`] for thousands to millions of members at once,
//! one invocation per member, step for step the same algorithm (and, on
//! adapters that round like the CPU, the same numbers; see below).
//!
//! # Use
//! ```no_run
//! use gearsim::gpu::{GpuEngine, GpuOptions};
//! # fn f(members: &[gearsim::model::PairParams], sim: &gearsim::integrate::SimSettings) -> Result<(), gearsim::gpu::GpuError> {
//! let mut engine = GpuEngine::new(&GpuOptions::default())?;
//! let metrics = engine.run_members(members, sim)?;
//! # Ok(()) }
//! ```
//!
//! # How a run goes
//! - The device, the pipelines and the buffers are made once per engine and
//!   reused; buffers grow when a larger chunk needs them. `advance` has one
//!   pipeline per combination of the run-wide switches a chunk needs
//!   ([`specialize::Specialization`]: the branches no member takes are
//!   compiled out), built on first use.
//! - Members with B <= 0 are not simulated ([`Metrics::jammed`]). The others
//!   run in chunks of at most [`GpuOptions::chunk_members`] (and what one
//!   storage binding and one dispatch can hold). Members of one run share the
//!   geometry, mesh-stiffness mode and restitution law (checked).
//! - Each chunk is advanced by dispatches of a bounded number of steps; the
//!   state stays on the GPU between them. Every dispatch is waited for with
//!   [`GpuOptions::poll_timeout`], so a desktop driver's watchdog (about 2 s on
//!   Windows) is never reached when the steps per dispatch are sized for it:
//!   by default they adapt to [`GpuOptions::dispatch_target`].
//! - Only the metrics are read back, except for traced members, whose
//!   trajectory rows are read back after each dispatch.
//! - Chunks are double-buffered so that the GPU does not wait for the host
//!   between them: chunk k runs in buffer set k % 2, its initialisation is
//!   queued with its first dispatch, and chunk k - 1's results are mapped
//!   and converted while that dispatch runs (waiting for chunk k - 1's copy
//!   only). On the software adapters, where "GPU" and host share the cores,
//!   this changes nothing measurable; on a hardware GPU it has not been
//!   measured.
//!
//! # Agreement with the CPU path
//! The kernel is written to round exactly as `run_rk4` does, and on llvmpipe
//! (GL) and lavapipe (Vulkan) it does: no FMA contraction, correctly rounded
//! division and sqrt (measured), and guards against the shader compiler's
//! algebraic rewrites (see the head of shaders/gearsim.wgsl). What is left is
//! sin (the torques) and pow (the restitution law): the kernel computes them
//! from basic operations, and the CPU path calls the same functions
//! ([`elementary`], its Rust twin, equal to the bit) instead of libm, so the
//! two paths round alike there too. Hardware GPUs contract a*b + c into FMA,
//! which changes last bits too; the tests' tolerances allow for that.
//!
//! # Software adapters
//! llvmpipe and lavapipe end all loops of an invocation after 65535
//! iterations in total, so a dispatch there takes at most
//! [`SOFTWARE_MAX_STEPS_PER_DISPATCH`] steps; and the kernel leaves loops only
//! through their condition, as a `break` let stores leak between SIMD lanes
//! on llvmpipe through GL (both found here; see shaders/gearsim.wgsl).

pub mod adapter;
pub use crate::model::elementary;
pub mod layout;
pub mod shader;
pub mod specialize;

pub use adapter::{enumerate_adapters, list_adapters, matches_filter, AdapterReport};

use crate::integrate::step_metrics::StepMetrics;
use crate::integrate::torques::PhaseTable;
use crate::integrate::{SimSettings, TrajectoryPoint};
use crate::metrics::{Metrics, Status};
use crate::model::{Forcing, Mode, PairParams, Real, Side, State};
use layout::{
    MemberMetrics, MemberParams, MemberState, Sample, Uniforms, STATUS_CUT_SHORT, STATUS_OK,
};
use specialize::Specialization;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The working precision of the kernel: f32 (the GPU default) or f64 (the
/// same shader with `alias real = f64;`, needs SHADER_F64).
pub use crate::simulate::Precision;

/// A precision the kernel runs in: f32 or f64 (sealed).
pub trait GpuReal: Real + bytemuck::Pod + sealed::Sealed {
    /// The matching [`Precision`].
    const PRECISION: Precision;
}

impl GpuReal for f32 {
    const PRECISION: Precision = Precision::F32;
}

impl GpuReal for f64 {
    const PRECISION: Precision = Precision::F64;
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// Members per workgroup: 64, a whole number of warps (32) and wavefronts
/// (64) on hardware GPUs. On the software adapters the size does not matter
/// (measured: docs/PERFORMANCE.md, "Workgroup size").
pub const DEFAULT_WORKGROUP_SIZE: u32 = 64;

/// How the engine picks its adapter and slices its work.
#[derive(Clone, Debug, PartialEq)]
pub struct GpuOptions {
    /// Adapter filter: a case-insensitive substring of the adapter's name, or a
    /// backend name (`vulkan`, `gl`). None: the best adapter (hardware first).
    pub adapter: Option<String>,
    /// Working precision.
    pub precision: Precision,
    /// Steps per dispatch; 0: adapt them so that a dispatch takes about
    /// [`GpuOptions::dispatch_target`]. Either way at most what the phase
    /// table holds (512 steps with [`PHASE_TABLE_VEC4S`]) and, on software
    /// adapters, [`SOFTWARE_MAX_STEPS_PER_DISPATCH`].
    pub steps_per_dispatch: u32,
    /// Target duration of one dispatch when `steps_per_dispatch` is 0.
    pub dispatch_target: Duration,
    /// Most members in one chunk (one dispatch; two chunks' buffers are
    /// held at a time, see the module docs).
    pub chunk_members: u32,
    /// Members per workgroup.
    pub workgroup_size: u32,
    /// Longest wait for one dispatch or read-back before giving up.
    pub poll_timeout: Duration,
    /// Whether the first trial of each step reads sin(w t), cos(w t) from a
    /// phase table the host builds per dispatch (`PHASE_TABLE`, as the CPU
    /// path's [`crate::integrate::torques::PhaseTable`]) instead of computing
    /// three sin/cos pairs. None: yes, on every adapter (the table's length
    /// fits the adapter's uniform bindings), since the kernel's
    /// plain steps (see shaders/gearsim.wgsl, "Three loops") then hold no
    /// sin/cos code at all; a member whose torque is at another frequency
    /// than the table's takes every step through the general path. The
    /// numbers are the same either way (tests/it/gpu_paper_cases.rs,
    /// `phase_table_gives_the_same_bits`).
    pub phase_table: Option<bool>,
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            adapter: None,
            precision: Precision::F32,
            steps_per_dispatch: 0,
            dispatch_target: Duration::from_millis(200),
            chunk_members: 1 << 20,
            workgroup_size: DEFAULT_WORKGROUP_SIZE,
            poll_timeout: Duration::from_secs(60),
            phase_table: None,
        }
    }
}

/// Most steps one dispatch takes when they adapt.
pub const MAX_STEPS_PER_DISPATCH: u32 = 1 << 16;

/// Loop iterations one step may cost in the kernel, at most. A round of
/// `advance` (see "Three loops" in shaders/gearsim.wgsl) takes at least one
/// step of each member and costs at most one iteration of the rounds' loop,
/// [`PLAIN_STEPS_PER_ROUND`] + 1 of each of the two plain steps' loops (in
/// the gap, in contact) and [`PASSES_PER_STEP`] + 1 of the general path's.
pub const LOOP_ITERATIONS_PER_STEP: u32 = 2 * PLAIN_STEPS_PER_ROUND + PASSES_PER_STEP + 4;

/// Most plain steps (steps without events, taken whole) in one round of the
/// kernel (`PLAIN_STEPS_PER_ROUND` in the shader; tests/it/gpu_layout.rs
/// checks the two). More plain steps per round spread the general path's
/// masked code thinner, but a lane that leaves them early waits longer; 32
/// was the fastest measured (docs/PERFORMANCE.md, "Plain steps per round").
pub const PLAIN_STEPS_PER_ROUND: u32 = 32;

/// Most passes (RK4 evaluations) of one step in the kernel's general path
/// (`PASSES_PER_STEP` in the shader): a trial step for each of
/// MAX_EVENTS_PER_STEP events and the last piece, and MAX_LOCATE_ITERATIONS
/// Newton iterates per event.
pub const PASSES_PER_STEP: u32 = crate::integrate::rk4::MAX_EVENTS_PER_STEP
    + 1
    + crate::integrate::rk4::MAX_EVENTS_PER_STEP * crate::integrate::rk4::MAX_LOCATE_ITERATIONS;

/// Mesa's llvmpipe and lavapipe stop all loops of a shader invocation after
/// 65535 iterations in total (LP_MAX_TGSI_LOOP_ITERATIONS, counting loops no
/// lane enters), which would cut a long dispatch short in mid-step. So on
/// software adapters (device type Cpu) a dispatch takes at most this many
/// steps; the kernel's `steps_done` check reports a dispatch cut short anyway.
pub const SOFTWARE_MAX_STEPS_PER_DISPATCH: u32 = (65535 - 1) / LOOP_ITERATIONS_PER_STEP;
/// On software adapters (no watchdog) a dispatch may take this long at
/// least when the steps adapt, and a chunk holds at most
/// [`SOFTWARE_MAX_CHUNK_MEMBERS`] members: both keep the steps per dispatch
/// many, since every dispatch loads and stores all members' state, which
/// costs llvmpipe about as much as a step (262144 members in one chunk at a
/// 200 ms target ran at half the speed of 32768-member chunks).
pub const SOFTWARE_DISPATCH_TARGET: Duration = Duration::from_secs(2);
/// See [`SOFTWARE_DISPATCH_TARGET`].
pub const SOFTWARE_MAX_CHUNK_MEMBERS: u32 = 1 << 15;

/// Steps of the first dispatch when they adapt.
const FIRST_ADAPTIVE_STEPS: u32 = 16;

const INSTALL_HINT: &str = "to use a software adapter on Debian/Ubuntu: `apt-get install -y mesa-vulkan-drivers` \
     (Vulkan, lavapipe), or `apt-get install -y libegl-mesa0 libgl1-mesa-dri` and WGPU_BACKEND=gl (Mesa's \
     llvmpipe); or run on the CPU (--device cpu)";

/// Why the GPU path could not run. Every message names the adapter (where
/// there is one) and what to do.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter at all.
    #[error("no GPU adapter found (backends {backends}); {hint}", hint = INSTALL_HINT)]
    NoAdapter {
        /// Backends searched.
        backends: String,
    },
    /// Adapters exist, none matches.
    #[error(
        "no adapter matches {filter:?}; available: {available}. Change the adapter filter \
         (see `gearsim info`), or {hint}",
        hint = INSTALL_HINT
    )]
    NoMatchingAdapter {
        /// The filter.
        filter: String,
        /// Labels of all adapters.
        available: String,
    },
    /// f64 requested where SHADER_F64 is not offered.
    #[error(
        "adapter {adapter} does not offer SHADER_F64, so the f64 kernel cannot run there; use \
         precision f32, or pick an adapter with f64 (e.g. Vulkan lavapipe: WGPU_BACKEND=vulkan, \
         `apt-get install -y mesa-vulkan-drivers`)"
    )]
    NoF64 {
        /// The adapter.
        adapter: String,
    },
    /// The device could not be created.
    #[error("adapter {adapter}: could not create a device: {message}; try another adapter or update its driver")]
    RequestDevice {
        /// The adapter.
        adapter: String,
        /// wgpu's error.
        message: String,
    },
    /// The shader did not compile (a bug: please report it with the message).
    #[error("adapter {adapter}: the {precision} kernel failed to build: {message}; please report this, and use --device cpu meanwhile")]
    Shader {
        /// The adapter.
        adapter: String,
        /// f32 or f64.
        precision: &'static str,
        /// Compiler messages.
        message: String,
    },
    /// wgpu rejected an operation (a bug, or a limit of the adapter).
    #[error("adapter {adapter}: wgpu rejected {what}: {message}; try a smaller chunk (chunk_members) or another adapter")]
    Validation {
        /// The adapter.
        adapter: String,
        /// What was being done.
        what: String,
        /// wgpu's message.
        message: String,
    },
    /// Out of GPU memory.
    #[error("adapter {adapter}: out of memory for {what}; use a smaller chunk (chunk_members)")]
    OutOfMemory {
        /// The adapter.
        adapter: String,
        /// What was being allocated.
        what: String,
    },
    /// A wait ran past [`GpuOptions::poll_timeout`].
    #[error(
        "adapter {adapter}: {what} did not finish within {timeout:?}; use fewer steps per dispatch \
         or a smaller chunk, or a longer poll timeout"
    )]
    Timeout {
        /// The adapter.
        adapter: String,
        /// What was waited for.
        what: String,
        /// The wait.
        timeout: Duration,
    },
    /// The device was lost (driver reset, watchdog).
    #[error("adapter {adapter}: device lost ({reason}); if a driver watchdog reset it, use fewer steps per dispatch or a smaller chunk")]
    DeviceLost {
        /// The adapter.
        adapter: String,
        /// wgpu's reason.
        reason: String,
    },
    /// Mapping a read-back buffer failed.
    #[error(
        "adapter {adapter}: reading back {what} failed: {message}; retry, or use another adapter"
    )]
    Map {
        /// The adapter.
        adapter: String,
        /// What was read.
        what: String,
        /// Details.
        message: String,
    },
    /// The members of one run do not share what the kernel shares.
    #[error(
        "adapter {adapter}: member {index} has another {what} than member {first}; one GPU run needs the \
         same geometry, mesh stiffness mode and restitution law for all members: run them separately"
    )]
    MixedMembers {
        /// The adapter.
        adapter: String,
        /// First simulated member.
        first: usize,
        /// The member that differs.
        index: usize,
        /// What differs.
        what: &'static str,
    },
    /// A dispatch ended early (a loop limit of the adapter).
    #[error(
        "adapter {adapter}: the kernel was cut short (member {member} stopped after {steps} steps), \
         probably by a loop-iteration limit of the driver; set fewer steps per dispatch"
    )]
    CutShort {
        /// The adapter.
        adapter: String,
        /// A member that stopped early.
        member: usize,
        /// Its steps taken.
        steps: u32,
    },
    /// The caller's stop flag ([`Watch`]) was set: the run stopped between
    /// two dispatches and its results are discarded.
    #[error(
        "adapter {adapter}: stopped between dispatches, as asked; the run's results are discarded"
    )]
    Interrupted {
        /// The adapter.
        adapter: String,
    },
    /// Settings the kernel cannot take.
    #[error("adapter {adapter}: {message}")]
    Settings {
        /// The adapter.
        adapter: String,
        /// What is wrong and what to do.
        message: String,
    },
}

impl GpuError {
    /// Whether the error is the user's choice of adapter or precision
    /// (an `--adapter` that matches none of the adapters found, f64 on an
    /// adapter without SHADER_F64): bad input, exit 2 on the command line;
    /// every other error is a device failure (exit 1), a missing adapter
    /// included.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            GpuError::NoMatchingAdapter { .. } | GpuError::NoF64 { .. }
        )
    }
}

/// Finds the adapter that [`GpuEngine::new`] would take for `options`
/// without building a device: its error is the one `new` would give.
pub fn find_adapter(options: &GpuOptions) -> Result<wgpu::AdapterInfo, GpuError> {
    let adapters = enumerate_adapters(adapter::env_backends());
    let f64 = options.precision == Precision::F64;
    let adapter = adapter::pick(adapters, options.adapter.as_deref(), f64)?;
    if f64 && !adapter.features().contains(wgpu::Features::SHADER_F64) {
        return Err(GpuError::NoF64 {
            adapter: AdapterReport::of(&adapter).label(),
        });
    }
    Ok(adapter.get_info())
}

/// What the caller of [`GpuEngine::run_watched`] sees and controls while a
/// run goes: a run is many dispatches (each a slice of the steps of one
/// chunk of members, sized to [`GpuOptions::dispatch_target`]), and between
/// two of them the engine reports its progress and looks at the stop flag.
/// The engine neither prints nor reads signals: the caller does, e.g. a
/// signal handler that sets the flag and a callback that draws a bar.
#[derive(Default)]
pub struct Watch<'a> {
    /// When set (from another thread or a signal handler), the run stops
    /// after the dispatch in flight with [`GpuError::Interrupted`].
    pub stop: Option<&'a AtomicBool>,
    /// Called after each dispatch with the member-steps done so far and
    /// in all (simulated members x steps; jammed members count nothing).
    pub progress: Option<&'a mut dyn FnMut(u64, u64)>,
    done: u64,
    total: u64,
}

impl<'a> Watch<'a> {
    /// A watch with this stop flag and progress callback.
    pub fn new(
        stop: Option<&'a AtomicBool>,
        progress: Option<&'a mut dyn FnMut(u64, u64)>,
    ) -> Self {
        Watch {
            stop,
            progress,
            done: 0,
            total: 0,
        }
    }

    fn stopped(&self) -> bool {
        self.stop.is_some_and(|s| s.load(Ordering::SeqCst))
    }

    /// `member_steps` more are done; reports them.
    fn advance(&mut self, member_steps: u64) {
        self.done = (self.done + member_steps).min(self.total);
        if let Some(progress) = self.progress.as_mut() {
            progress(self.done, self.total);
        }
    }
}

/// A chunk whose results are being copied to its read buffers.
struct PendingChunk {
    /// Its buffer set.
    set: usize,
    /// Its members' indices.
    part: Vec<usize>,
    /// The submission that copies its results.
    submission: wgpu::SubmissionIndex,
}

/// One chunk of a run: members `part` of `members` (the `traced` ones with
/// their trajectories) in buffer set `set`.
struct ChunkJob<'a, R: GpuReal> {
    set: usize,
    members: &'a [PairParams],
    part: &'a [usize],
    traced: &'a [usize],
    uniforms: Uniforms<R>,
    sim: &'a SimSettings,
}

/// The traced members of a chunk and their sample rows: `capacity` rows
/// each per dispatch, one every `every` steps.
struct Trace<'a, R: GpuReal> {
    members: &'a [usize],
    consts: Vec<crate::model::MemberConsts<R>>,
    capacity: u32,
    every: u32,
}

impl<R: GpuReal> Trace<'_, R> {
    /// Sample rows of one dispatch.
    fn rows(&self) -> u64 {
        self.members.len() as u64 * self.capacity as u64
    }

    /// Hands the rows of the dispatch over steps `begin..end` (of `dt_s`
    /// each) that the kernel wrote to `sink`, member by member.
    fn emit(
        &self,
        rows: &[Sample<R>],
        begin: u32,
        end: u32,
        dt_s: f64,
        sink: &mut dyn FnMut(usize, &TrajectoryPoint),
    ) {
        let first = begin / self.every + 1;
        for (slot, &i) in self.members.iter().enumerate() {
            let c = &self.consts[slot];
            let mut k = first;
            while (k as u64) * (self.every as u64) <= end as u64 {
                let step = k * self.every;
                let row = &rows[slot * self.capacity as usize + (k - first) as usize];
                if row.step != step {
                    break;
                }
                let mode = Mode {
                    side: side_of(row.side),
                    pairs: row.pairs,
                    lambda: row.lambda,
                };
                let state = State {
                    s: row.y.s,
                    v: row.y.v,
                    q: row.y.q,
                    omega1: row.y.omega1,
                };
                let t_s = step as f64 * dt_s;
                let cycles = row.mesh_cycles as i64;
                sink(i, &TrajectoryPoint::observe(c, &mode, &state, cycles, t_s));
                k += 1;
            }
        }
    }
}

/// Buffers of one capacity, reused across chunks and runs.
struct Buffers {
    members: u32,
    sample_rows: u64,
    uniforms: wgpu::Buffer,
    params: wgpu::Buffer,
    states: wgpu::Buffer,
    metrics: wgpu::Buffer,
    samples: wgpu::Buffer,
    read_states: wgpu::Buffer,
    read_metrics: wgpu::Buffer,
    read_samples: wgpu::Buffer,
    // the phase table: PHASE_TABLE_VEC4S vec4 (see `phase_table_rows`)
    phases: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

/// The GPU path: one device, its pipelines and buffers, reused across runs.
pub struct GpuEngine {
    info: wgpu::AdapterInfo,
    label: String,
    device: wgpu::Device,
    queue: wgpu::Queue,
    limits: wgpu::Limits,
    options: GpuOptions,
    bind_group_layout: wgpu::BindGroupLayout,
    init_pipeline: wgpu::ComputePipeline,
    // Built on first use for each combination of the kernel's switches.
    module: wgpu::ShaderModule,
    pipeline_layout: wgpu::PipelineLayout,
    advance_pipelines: HashMap<Specialization, wgpu::ComputePipeline>,
    // Two sets, for chunks in turn (double buffering, see `run_typed`).
    buffers: [Option<Buffers>; 2],
    lost: Arc<Mutex<Option<String>>>,
    uncaptured: Arc<Mutex<Option<String>>>,
    adaptive_steps: u32,
    // the kernel's phase table length (see `phase_table_vec4s`)
    phase_table_vec4s: u32,
}

/// Length of the kernel's phase table in vec4 of the working precision
/// (`PHASE_TABLE_VEC4S` in the shader; tests/it/gpu_layout.rs checks the two):
/// 32 KiB in f32 and 64 KiB in f64, within the 64 KiB of a uniform binding
/// that WebGPU guarantees. An adapter with less gets a shorter table
/// ([`phase_table_vec4s`]) and shorter dispatches. It is a uniform buffer
/// because llvmpipe and lavapipe load from a storage buffer at a per-lane index one lane at a
/// time, and from a uniform buffer with a vector gather: a bare RK4 kernel
/// that reads three (sin, cos) pairs a step ran at 1.0e8 member-steps/s from
/// storage and 1.5e8 from a uniform buffer (2.3e8 without the reads;
/// lavapipe, 65536 members x 1000 steps, f32).
pub const PHASE_TABLE_VEC4S: u32 = 2048;

/// vec4 of the phase table per step: for T1 and for T2, (sin, cos)(w t) at
/// t and t + h/2, then at t + h and two zeros.
const PHASE_VEC4S_PER_STEP: u32 = 4;

/// The phase table's length in vec4 of `real_bytes`-byte reals on an
/// adapter whose uniform bindings hold `max_binding_bytes`: at most
/// [`PHASE_TABLE_VEC4S`], whole steps.
pub fn phase_table_vec4s(max_binding_bytes: u64, real_bytes: u64) -> u32 {
    let fits = (max_binding_bytes / (4 * real_bytes)).min(PHASE_TABLE_VEC4S as u64) as u32;
    (fits - fits % PHASE_VEC4S_PER_STEP).max(PHASE_VEC4S_PER_STEP)
}

/// Storage buffers the kernel binds, in binding order after the uniforms
/// (binding 5, the phase table, is a uniform buffer too).
const STORAGE_BINDINGS: [(u32, bool); 4] = [(1, true), (2, false), (3, false), (4, false)];

impl GpuEngine {
    /// Picks the adapter `options.adapter` names (or the best one: hardware
    /// first, then software; with f64, one that offers it), among the
    /// backends `WGPU_BACKEND` allows, and builds the device and pipelines.
    pub fn new(options: &GpuOptions) -> Result<GpuEngine, GpuError> {
        let adapters = enumerate_adapters(adapter::env_backends());
        let adapter = adapter::pick(
            adapters,
            options.adapter.as_deref(),
            options.precision == Precision::F64,
        )?;
        GpuEngine::from_adapter(adapter, options)
    }

    /// Builds the engine on `adapter` (ignores `options.adapter`).
    pub fn from_adapter(
        adapter: wgpu::Adapter,
        options: &GpuOptions,
    ) -> Result<GpuEngine, GpuError> {
        let info = adapter.get_info();
        let label = AdapterReport::of(&adapter).label();
        let features = required_features(&adapter, options, &label)?;
        let limits = adapter.limits();
        let wg = options.workgroup_size;
        let descriptor = wgpu::DeviceDescriptor {
            label: Some("gearsim"),
            required_features: features,
            required_limits: limits.clone(),
            ..Default::default()
        };
        let (device, queue) =
            pollster::block_on(adapter.request_device(&descriptor)).map_err(|e| {
                GpuError::RequestDevice {
                    adapter: label.clone(),
                    message: e.to_string(),
                }
            })?;
        let (lost, uncaptured) = watch_device(&device);

        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let real_bytes = match options.precision {
            Precision::F32 => 4,
            Precision::F64 => 8,
        };
        let phase_table_vec4s =
            phase_table_vec4s(limits.max_uniform_buffer_binding_size, real_bytes);
        let source = shader::source(options.precision, phase_table_vec4s);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("gearsim.wgsl"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let bind_group_layout = bind_group_layout(&device);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("gearsim"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        let init_pipeline = build_pipeline(
            &device,
            &module,
            &pipeline_layout,
            "init",
            &Specialization::GENERAL.constants(wg),
        );
        // the general kernel at once, so that a shader error shows here
        let general = build_pipeline(
            &device,
            &module,
            &pipeline_layout,
            "advance",
            &Specialization::GENERAL.constants(wg),
        );
        if let Some(error) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Shader {
                adapter: label,
                precision: options.precision.name(),
                message: error.to_string(),
            });
        }
        Ok(GpuEngine {
            info,
            label,
            device,
            queue,
            limits,
            options: options.clone(),
            bind_group_layout,
            init_pipeline,
            module,
            pipeline_layout,
            advance_pipelines: HashMap::from([(Specialization::GENERAL, general)]),
            buffers: [None, None],
            lost,
            uncaptured,
            adaptive_steps: FIRST_ADAPTIVE_STEPS,
            phase_table_vec4s,
        })
    }

    /// The adapter this engine runs on.
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// "name (backend, device type)" of the adapter.
    pub fn adapter_label(&self) -> &str {
        &self.label
    }

    /// Whether the adapter is a software one (device type Cpu: llvmpipe, lavapipe).
    fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// The options in force.
    pub fn options(&self) -> &GpuOptions {
        &self.options
    }

    /// Metrics of every member (B <= 0 members: [`Metrics::jammed`], not
    /// simulated), in order.
    pub fn run_members(
        &mut self,
        members: &[PairParams],
        sim: &SimSettings,
    ) -> Result<Vec<Metrics>, GpuError> {
        self.run_traced(members, sim, &[], &mut |_, _| {})
    }

    /// One member with its trajectory: the same rows as
    /// [`crate::integrate::rk4::run_rk4`] hands its sink.
    pub fn run_single(
        &mut self,
        member: &PairParams,
        sim: &SimSettings,
        sink: &mut dyn FnMut(&TrajectoryPoint),
    ) -> Result<Metrics, GpuError> {
        let metrics =
            self.run_traced(std::slice::from_ref(member), sim, &[0], &mut |_, point| {
                sink(point)
            })?;
        Ok(metrics[0])
    }

    /// Metrics of every member, and the trajectories of the members whose
    /// indices are in `traced`, handed to `sink` as (member index, row): each
    /// member's rows in time order, as the CPU path gives them.
    pub fn run_traced(
        &mut self,
        members: &[PairParams],
        sim: &SimSettings,
        traced: &[usize],
        sink: &mut dyn FnMut(usize, &TrajectoryPoint),
    ) -> Result<Vec<Metrics>, GpuError> {
        self.run_traced_watched(members, sim, traced, sink, &mut Watch::default())
    }

    /// [`GpuEngine::run_members`] with a [`Watch`]: progress after every
    /// dispatch, and a stop between dispatches ([`GpuError::Interrupted`];
    /// the results of the whole call are then discarded). The results do
    /// not depend on the watch.
    pub fn run_watched(
        &mut self,
        members: &[PairParams],
        sim: &SimSettings,
        watch: &mut Watch,
    ) -> Result<Vec<Metrics>, GpuError> {
        self.run_traced_watched(members, sim, &[], &mut |_, _| {}, watch)
    }

    /// [`GpuEngine::run_traced`] with a [`Watch`] (see [`GpuEngine::run_watched`]).
    pub fn run_traced_watched(
        &mut self,
        members: &[PairParams],
        sim: &SimSettings,
        traced: &[usize],
        sink: &mut dyn FnMut(usize, &TrajectoryPoint),
        watch: &mut Watch,
    ) -> Result<Vec<Metrics>, GpuError> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let result = match self.options.precision {
            Precision::F32 => self.run_typed::<f32>(members, sim, traced, sink, watch),
            Precision::F64 => self.run_typed::<f64>(members, sim, traced, sink, watch),
        };
        let oom = pollster::block_on(oom.pop());
        let validation = pollster::block_on(scope.pop());
        if let Some(e) = oom {
            return Err(GpuError::OutOfMemory {
                adapter: self.label.clone(),
                what: e.to_string(),
            });
        }
        if let Some(e) = validation {
            return Err(GpuError::Validation {
                adapter: self.label.clone(),
                what: "a command".into(),
                message: e.to_string(),
            });
        }
        result
    }

    fn settings_error(&self, message: String) -> GpuError {
        GpuError::Settings {
            adapter: self.label.clone(),
            message,
        }
    }

    fn run_typed<R: GpuReal>(
        &mut self,
        members: &[PairParams],
        sim: &SimSettings,
        traced: &[usize],
        sink: &mut dyn FnMut(usize, &TrajectoryPoint),
        watch: &mut Watch,
    ) -> Result<Vec<Metrics>, GpuError> {
        if sim.steps > u32::MAX as u64 {
            return Err(self.settings_error(format!(
                "{} steps are more than the kernel's step counter holds ({}); use a larger dt or a shorter run",
                sim.steps,
                u32::MAX
            )));
        }
        if sim.dt_s.is_nan() || sim.dt_s <= 0.0 {
            return Err(self.settings_error(format!("dt {} s is not positive", sim.dt_s)));
        }
        let mut out = vec![Metrics::jammed(); members.len()];
        let active: Vec<usize> = (0..members.len())
            .filter(|&i| members[i].backlash_m > 0.0)
            .collect();
        let Some(&first) = active.first() else {
            return Ok(out);
        };
        self.check_shared(members, &active)?;
        watch.done = 0;
        watch.total = active.len() as u64 * sim.steps;
        let is_traced = |i: usize| traced.contains(&i);
        // t = 0 rows of the traced members, as the CPU path gives them
        for &i in active.iter().filter(|&&i| is_traced(i)) {
            sink(i, &crate::integrate::initial_point::<R>(&members[i]));
        }
        let uniforms = self.uniforms::<R>(&members[first], sim);
        let per_member = size_of::<MemberParams<R>>()
            .max(size_of::<MemberState<R>>())
            .max(size_of::<MemberMetrics<R>>()) as u64;
        let binding = self
            .limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size);
        let dispatch_members = self.limits.max_compute_workgroups_per_dimension as u64
            * self.limits.max_compute_workgroups_per_dimension as u64
            * self.options.workgroup_size as u64;
        let chunk_limit = if self.is_software() {
            self.options.chunk_members.min(SOFTWARE_MAX_CHUNK_MEMBERS)
        } else {
            self.options.chunk_members
        };
        let chunk = (chunk_limit.max(1) as u64)
            .min(binding / per_member)
            .min(dispatch_members);
        let chunk = chunk.min(u32::MAX as u64) as usize;
        // Double-buffered: chunk k runs in buffer set k % 2, and chunk k - 1's
        // results are read back while chunk k's first dispatch runs.
        let mut pending = None;
        for (k, part) in active.chunks(chunk).enumerate() {
            let traced_here: Vec<usize> = part.iter().copied().filter(|&i| is_traced(i)).collect();
            let job = ChunkJob {
                set: k % 2,
                members,
                part,
                traced: &traced_here,
                uniforms,
                sim,
            };
            pending = Some(self.run_chunk::<R>(job, &mut out, sink, pending.take(), watch)?);
        }
        if let Some(last) = pending {
            self.collect::<R>(last, sim, &mut out)?;
        }
        Ok(out)
    }

    /// The `advance` pipeline for the switches of the members `part`
    /// (built on first use, then kept).
    fn advance_pipeline<R: GpuReal>(
        &mut self,
        members: &[PairParams],
        part: &[usize],
        tracing: bool,
    ) -> (wgpu::ComputePipeline, Specialization) {
        let chunk: Vec<&PairParams> = part.iter().map(|&i| &members[i]).collect();
        let mut spec = Specialization::of::<R>(&chunk);
        spec.phase_table = self.options.phase_table.unwrap_or(true)
            && (spec.torque1_varies || spec.torque2_varies);
        spec.tracing = tracing;
        let wg = self.options.workgroup_size;
        let (device, module, layout) = (&self.device, &self.module, &self.pipeline_layout);
        let pipeline = self
            .advance_pipelines
            .entry(spec)
            .or_insert_with(|| {
                build_pipeline(device, module, layout, "advance", &spec.constants(wg))
            })
            .clone();
        (pipeline, spec)
    }

    fn check_shared(&self, members: &[PairParams], active: &[usize]) -> Result<(), GpuError> {
        let first = active[0];
        let a = &members[first];
        for &index in &active[1..] {
            let b = &members[index];
            let what = if a.geometry != b.geometry || a.mesh != b.mesh {
                "gear geometry"
            } else if a.mesh_stiffness != b.mesh_stiffness {
                "mesh stiffness mode"
            } else if a.restitution != b.restitution {
                "restitution law (damping mode, coefficient, exponent, V_min)"
            } else {
                continue;
            };
            return Err(GpuError::MixedMembers {
                adapter: self.label.clone(),
                first,
                index,
                what,
            });
        }
        Ok(())
    }

    fn uniforms<R: GpuReal>(&self, p: &PairParams, sim: &SimSettings) -> Uniforms<R> {
        let c = p.consts::<R>();
        // an interval longer than the run gives no rows after t = 0, as 0 does
        let output_every = if sim.output_every_steps > sim.steps {
            0
        } else {
            sim.output_every_steps as u32
        };
        Uniforms {
            rb1: c.rb1,
            rb2: c.rb2,
            x0_over_pb: c.zones.x0_over_pb,
            inv_base_pitch: c.zones.inv_base_pitch,
            base_pitch: c.zones.base_pitch,
            two_pair_share: c.zones.two_pair_share,
            restitution_coefficient: c.restitution.coefficient,
            restitution_exponent: c.restitution.exponent,
            min_impact_velocity: c.restitution.min_impact_velocity_m_s,
            max_penetration: c.max_penetration,
            dt: R::c(sim.dt_s),
            locate_tolerance: R::epsilon() * R::c(64.0),
            one: R::one(),
            max_finite: R::max_value(),
            // -0: x + (-0) is x for every x, +0 and -0 included
            zero: -R::zero(),
            phase_frequency1: R::zero(),
            phase_frequency2: R::zero(),
            _pad_real1: R::zero(),
            _pad_real2: R::zero(),
            _pad_real3: R::zero(),
            member_count: 0,
            step_begin: 0,
            step_end: 0,
            record_from_step: sim.record_from_step.min(u32::MAX as u64) as u32,
            output_every_steps: output_every,
            sample_capacity: 0,
            phase_rows: 0,
            _pad_u1: 0,
        }
    }

    /// Makes sure the buffers hold `members` members and `sample_rows` trajectory rows.
    fn ensure_buffers<R: GpuReal>(
        &mut self,
        set: usize,
        members: u32,
        sample_rows: u64,
    ) -> Result<(), GpuError> {
        if let Some(b) = &self.buffers[set] {
            if b.members >= members && b.sample_rows >= sample_rows {
                return Ok(());
            }
        }
        let (members, sample_rows) = match &self.buffers[set] {
            Some(b) => (members.max(b.members), sample_rows.max(b.sample_rows)),
            None => (members, sample_rows),
        };
        self.buffers[set] = None;
        let n = members as u64;
        let storage = wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST;
        let read = wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST;
        let make = |label: &str, size: u64, usage: wgpu::BufferUsages| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size.max(16).next_multiple_of(16),
                usage,
                mapped_at_creation: false,
            })
        };
        let state_bytes = n * size_of::<MemberState<R>>() as u64;
        let metric_bytes = n * size_of::<MemberMetrics<R>>() as u64;
        let sample_bytes = sample_rows.max(1) * size_of::<Sample<R>>() as u64;
        let uniforms = make(
            "uniforms",
            size_of::<Uniforms<R>>() as u64,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        let params = make("params", n * size_of::<MemberParams<R>>() as u64, storage);
        let states = make("states", state_bytes, storage);
        let metrics = make("metrics", metric_bytes, storage);
        let samples = make("samples", sample_bytes, storage);
        let read_states = make("read states", state_bytes, read);
        let read_metrics = make("read metrics", metric_bytes, read);
        let read_samples = make("read samples", sample_bytes, read);
        let phases = make(
            "phases",
            self.phase_table_vec4s as u64 * 4 * size_of::<R>() as u64,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("gearsim"),
            layout: &self.bind_group_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: states.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: metrics.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: samples.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: phases.as_entire_binding(),
                },
            ],
        });
        self.buffers[set] = Some(Buffers {
            members,
            sample_rows,
            uniforms,
            params,
            states,
            metrics,
            samples,
            read_states,
            read_metrics,
            read_samples,
            phases,
            bind_group,
        });
        Ok(())
    }

    fn dispatch_size(&self, members: u32) -> (u32, u32) {
        let groups = members.div_ceil(self.options.workgroup_size).max(1);
        let x = groups.min(self.limits.max_compute_workgroups_per_dimension);
        (x, groups.div_ceil(x))
    }

    /// Runs the chunk `job` to its last step, dispatch by dispatch (the
    /// `previous` chunk's results read back while its first dispatch runs),
    /// and submits the copies of its results.
    fn run_chunk<R: GpuReal>(
        &mut self,
        job: ChunkJob<'_, R>,
        out: &mut [Metrics],
        sink: &mut dyn FnMut(usize, &TrajectoryPoint),
        mut previous: Option<PendingChunk>,
        watch: &mut Watch,
    ) -> Result<PendingChunk, GpuError> {
        let ChunkJob {
            set,
            members,
            part,
            traced,
            mut uniforms,
            sim,
        } = job;
        let n = part.len() as u32;
        let steps = sim.steps as u32;
        let every = uniforms.output_every_steps;
        // no rows after t = 0 without an interval
        let traced = if every == 0 { &[][..] } else { traced };
        let (advance, spec) = self.advance_pipeline::<R>(members, part, !traced.is_empty());
        let max_steps = self.max_steps_per_dispatch::<R>(spec.phase_table, traced.len(), every)?;
        let capacity = if traced.is_empty() {
            0
        } else {
            max_steps / every.max(1) + 1
        };
        let trace = Trace {
            members: traced,
            consts: traced.iter().map(|&i| members[i].consts::<R>()).collect(),
            capacity,
            every,
        };
        self.ensure_buffers::<R>(set, n, trace.rows())?;
        uniforms.member_count = n;
        uniforms.sample_capacity = capacity;
        self.start_chunk(set, members, part, traced, &uniforms);

        // T1's and T2's forcing for the phase table
        let table_forcings = [0, 1].map(|i| {
            Forcing::first_varying(part.iter().map(|&m| members[m].torque[i].forcing::<R>()))
        });
        let no_table = R::c(f64::NAN);
        uniforms.phase_frequency1 = table_forcings[0].map_or(no_table, |f| f.frequency);
        uniforms.phase_frequency2 = table_forcings[1].map_or(no_table, |f| f.frequency);
        let mut begin = 0u32;
        let mut adaptive = self.adaptive_steps.min(max_steps);
        let target = if self.is_software() {
            self.options.dispatch_target.max(SOFTWARE_DISPATCH_TARGET)
        } else {
            self.options.dispatch_target
        };
        while begin < steps {
            if watch.stopped() {
                return Err(GpuError::Interrupted {
                    adapter: self.label.clone(),
                });
            }
            let slice = if self.options.steps_per_dispatch == 0 {
                adaptive
            } else {
                max_steps
            };
            let end = begin.saturating_add(slice.min(max_steps).max(1)).min(steps);
            uniforms.step_begin = begin;
            uniforms.step_end = end;
            uniforms.phase_rows = end - begin;
            if spec.phase_table {
                let rows = phase_table_rows(&table_forcings, R::c(sim.dt_s), begin, end);
                let buffers = buffers_of(&self.buffers[set]);
                self.queue
                    .write_buffer(&buffers.phases, 0, bytemuck::cast_slice(&rows));
            }
            let started = Instant::now();
            self.submit_steps::<R>(set, &advance, &uniforms, trace.rows());
            // The previous chunk's results are read while this dispatch runs.
            // So the chunk's first dispatch (which also runs its
            // initialisation) is not a measure for the adaptation.
            let first_of_chunk = begin == 0;
            if let Some(previous) = previous.take() {
                self.collect::<R>(previous, sim, out)?;
            }
            self.wait("a dispatch of steps")?;
            let elapsed = started.elapsed();
            if trace.rows() > 0 {
                let rows: Vec<Sample<R>> = self.read_back(
                    &buffers_of(&self.buffers[set]).read_samples,
                    trace.rows(),
                    "trajectory rows",
                    None,
                )?;
                trace.emit(&rows, begin, end, sim.dt_s, sink);
            }
            watch.advance(n as u64 * (end - begin) as u64);
            if self.options.steps_per_dispatch == 0 && !first_of_chunk {
                adaptive = adapt(adaptive, end - begin, elapsed, target, max_steps);
            }
            begin = end;
        }
        self.adaptive_steps = adaptive;
        let submission = self.copy_results::<R>(set, n);
        if let Some(previous) = previous {
            // one dispatch: nothing to overlap with
            self.collect::<R>(previous, sim, out)?;
        }
        Ok(PendingChunk {
            set,
            part: part.to_vec(),
            submission,
        })
    }

    /// Steps one dispatch may take: fixed, or adapted; bounded by the loop
    /// budget of software adapters, the phase table and, with `traced`
    /// members sampled every `every` steps, by what one trajectory binding
    /// holds.
    fn max_steps_per_dispatch<R: GpuReal>(
        &self,
        phase_table: bool,
        traced: usize,
        every: u32,
    ) -> Result<u32, GpuError> {
        let mut max_steps = match self.options.steps_per_dispatch {
            0 => MAX_STEPS_PER_DISPATCH,
            s => s,
        };
        if self.is_software() {
            max_steps = max_steps.min(SOFTWARE_MAX_STEPS_PER_DISPATCH);
        }
        if phase_table {
            max_steps = max_steps.min(self.phase_table_vec4s / PHASE_VEC4S_PER_STEP);
        }
        if traced > 0 {
            let binding = self
                .limits
                .max_storage_buffer_binding_size
                .min(self.limits.max_buffer_size);
            let rows_per_member = binding / size_of::<Sample<R>>() as u64 / traced as u64;
            if rows_per_member < 2 {
                return Err(self.settings_error(format!(
                    "{traced} traced members do not fit one trajectory buffer; trace fewer"
                )));
            }
            let cap = (rows_per_member - 1)
                .saturating_mul(every as u64)
                .min(u32::MAX as u64) as u32;
            max_steps = max_steps.min(cap.max(1));
        }
        Ok(max_steps)
    }

    /// Uploads the chunk `part`'s parameters (the `traced` ones with their
    /// trajectory slots) and `uniforms` into buffer set `set`, and submits
    /// the initialisation of its states and metrics (no wait: the queue runs
    /// it before the first dispatch of steps).
    fn start_chunk<R: GpuReal>(
        &self,
        set: usize,
        members: &[PairParams],
        part: &[usize],
        traced: &[usize],
        uniforms: &Uniforms<R>,
    ) {
        let mut slots = vec![-1i32; part.len()];
        for (slot, &i) in traced.iter().enumerate() {
            let at = part
                .iter()
                .position(|&m| m == i)
                .expect("traced member in its chunk");
            slots[at] = slot as i32;
        }
        let params: Vec<MemberParams<R>> = part
            .iter()
            .zip(&slots)
            .map(|(&i, &slot)| MemberParams::<R>::from_pair(&members[i], slot))
            .collect();
        let buffers = buffers_of(&self.buffers[set]);
        self.queue
            .write_buffer(&buffers.params, 0, bytemuck::cast_slice(&params));
        self.queue
            .write_buffer(&buffers.uniforms, 0, bytemuck::bytes_of(uniforms));
        self.submit_pass(set, &self.init_pipeline, part.len() as u32, |_| {}, |_| {});
    }

    /// Submits one dispatch of steps with `uniforms` on buffer set `set`,
    /// clearing the `sample_rows` trajectory rows before it and copying them
    /// out after.
    fn submit_steps<R: GpuReal>(
        &self,
        set: usize,
        advance: &wgpu::ComputePipeline,
        uniforms: &Uniforms<R>,
        sample_rows: u64,
    ) {
        let buffers = buffers_of(&self.buffers[set]);
        self.queue
            .write_buffer(&buffers.uniforms, 0, bytemuck::bytes_of(uniforms));
        let sample_bytes = sample_rows * size_of::<Sample<R>>() as u64;
        let members = uniforms.member_count;
        self.submit_pass(
            set,
            advance,
            members,
            |encoder| {
                if sample_rows > 0 {
                    let bytes = sample_bytes.next_multiple_of(4);
                    encoder.clear_buffer(&buffers.samples, 0, Some(bytes));
                }
            },
            |encoder| {
                if sample_rows > 0 {
                    let (from, to) = (&buffers.samples, &buffers.read_samples);
                    encoder.copy_buffer_to_buffer(from, 0, to, 0, sample_bytes);
                }
            },
        );
    }

    /// Submits one compute pass of `pipeline` over `members` members on
    /// buffer set `set`, with `before` and `after` recorded around it.
    fn submit_pass(
        &self,
        set: usize,
        pipeline: &wgpu::ComputePipeline,
        members: u32,
        before: impl FnOnce(&mut wgpu::CommandEncoder),
        after: impl FnOnce(&mut wgpu::CommandEncoder),
    ) {
        let buffers = buffers_of(&self.buffers[set]);
        let (gx, gy) = self.dispatch_size(members);
        let mut encoder = self.device.create_command_encoder(&Default::default());
        before(&mut encoder);
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &buffers.bind_group, &[]);
            pass.dispatch_workgroups(gx, gy, 1);
        }
        after(&mut encoder);
        self.queue.submit([encoder.finish()]);
    }

    /// Submits the copies of the `n` states and metrics of buffer set `set`
    /// into their read-back buffers.
    fn copy_results<R: GpuReal>(&self, set: usize, n: u32) -> wgpu::SubmissionIndex {
        let buffers = buffers_of(&self.buffers[set]);
        let state_bytes = n as u64 * size_of::<MemberState<R>>() as u64;
        let metric_bytes = n as u64 * size_of::<MemberMetrics<R>>() as u64;
        let mut encoder = self.device.create_command_encoder(&Default::default());
        encoder.copy_buffer_to_buffer(&buffers.states, 0, &buffers.read_states, 0, state_bytes);
        encoder.copy_buffer_to_buffer(&buffers.metrics, 0, &buffers.read_metrics, 0, metric_bytes);
        self.queue.submit([encoder.finish()])
    }

    /// Reads back the results of a chunk (waiting for its copies only) and
    /// puts its members' metrics into `out`.
    fn collect<R: GpuReal>(
        &self,
        chunk: PendingChunk,
        sim: &SimSettings,
        out: &mut [Metrics],
    ) -> Result<(), GpuError> {
        let buffers = buffers_of(&self.buffers[chunk.set]);
        let n = chunk.part.len() as u64;
        let states: Vec<MemberState<R>> = self.read_back(
            &buffers.read_states,
            n,
            "member states",
            Some(chunk.submission.clone()),
        )?;
        let metrics: Vec<MemberMetrics<R>> = self.read_back(
            &buffers.read_metrics,
            n,
            "member metrics",
            Some(chunk.submission),
        )?;
        let steps = sim.steps as u32;
        let cut = states.iter().position(|s| {
            s.status == STATUS_CUT_SHORT || (s.status == STATUS_OK && s.steps_done != steps)
        });
        if let Some(k) = cut {
            return Err(GpuError::CutShort {
                adapter: self.label.clone(),
                member: chunk.part[k],
                steps: states[k].steps_done,
            });
        }
        let dt = R::c(sim.dt_s).to_f64();
        for ((&i, st), m) in chunk.part.iter().zip(&states).zip(&metrics) {
            out[i] = finish(st, m, dt);
        }
        Ok(())
    }

    /// Waits for all submitted work, at most `poll_timeout`.
    fn wait(&self, what: &str) -> Result<(), GpuError> {
        self.wait_for(None, what)
    }

    /// Waits for the work up to `submission` (None: all submitted work), at
    /// most `poll_timeout`.
    fn wait_for(
        &self,
        submission: Option<wgpu::SubmissionIndex>,
        what: &str,
    ) -> Result<(), GpuError> {
        let result = self.device.poll(wgpu::PollType::Wait {
            submission_index: submission,
            timeout: Some(self.options.poll_timeout),
        });
        if let Some(reason) = self.lost.lock().unwrap_or_else(|e| e.into_inner()).clone() {
            return Err(GpuError::DeviceLost {
                adapter: self.label.clone(),
                reason,
            });
        }
        if let Some(message) = self
            .uncaptured
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take()
        {
            return Err(GpuError::Validation {
                adapter: self.label.clone(),
                what: what.to_string(),
                message,
            });
        }
        match result {
            Ok(_) => Ok(()),
            Err(wgpu::PollError::Timeout) => Err(GpuError::Timeout {
                adapter: self.label.clone(),
                what: what.to_string(),
                timeout: self.options.poll_timeout,
            }),
            Err(e) => Err(GpuError::Validation {
                adapter: self.label.clone(),
                what: what.to_string(),
                message: e.to_string(),
            }),
        }
    }

    /// Maps the first `count` elements of `buffer` and copies them out.
    fn read_back<T: bytemuck::Pod>(
        &self,
        buffer: &wgpu::Buffer,
        count: u64,
        what: &str,
        submission: Option<wgpu::SubmissionIndex>,
    ) -> Result<Vec<T>, GpuError> {
        let bytes = (count * size_of::<T>() as u64).max(4).next_multiple_of(4);
        let slice = buffer.slice(0..bytes);
        let (sender, receiver) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = sender.send(r);
        });
        self.wait_for(submission, what)?;
        let map_error = |message: String| GpuError::Map {
            adapter: self.label.clone(),
            what: what.to_string(),
            message,
        };
        match receiver.try_recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(map_error(e.to_string())),
            Err(_) => return Err(map_error("the mapping did not complete".into())),
        }
        let data = slice
            .get_mapped_range()
            .map_err(|e| map_error(e.to_string()))?;
        let values: Vec<T> = bytemuck::pod_collect_to_vec(&data[..count as usize * size_of::<T>()]);
        drop(data);
        buffer.unmap();
        Ok(values)
    }
}

/// The phase table of the steps `begin .. end` of a dispatch, as the kernel's
/// `table_torques` reads it: for T1 then T2, each step's (sin, cos)(w t) at
/// its three instants ([`PhaseTable`], the CPU path's) in
/// two vec4, the last two reals zero; zeros for a torque without a table.
fn phase_table_rows<R: GpuReal>(
    forcings: &[Option<Forcing<R>>; 2],
    dt: R,
    begin: u32,
    end: u32,
) -> Vec<[R; 8]> {
    let steps = (end - begin) as usize;
    let mut rows = Vec::with_capacity(2 * steps);
    for forcing in forcings {
        match forcing {
            Some(f) => {
                let table = PhaseTable::new(f, dt, begin as u64, steps as u64);
                rows.extend(table.rows().iter().map(|&[(s0, c0), (s1, c1), (s2, c2)]| {
                    [s0, c0, s1, c1, s2, c2, R::zero(), R::zero()]
                }));
            }
            None => rows.extend(std::iter::repeat_n([R::zero(); 8], steps)),
        }
    }
    rows
}

/// The features the engine needs of `adapter` for `options` (SHADER_F64 for
/// f64), with `options`' workgroup size checked against its limits.
fn required_features(
    adapter: &wgpu::Adapter,
    options: &GpuOptions,
    label: &str,
) -> Result<wgpu::Features, GpuError> {
    let mut features = wgpu::Features::empty();
    if options.precision == Precision::F64 {
        if !adapter.features().contains(wgpu::Features::SHADER_F64) {
            return Err(GpuError::NoF64 {
                adapter: label.to_owned(),
            });
        }
        features |= wgpu::Features::SHADER_F64;
    }
    let limits = adapter.limits();
    let wg = options.workgroup_size;
    let most = limits
        .max_compute_workgroup_size_x
        .min(limits.max_compute_invocations_per_workgroup);
    if wg == 0 || wg > most {
        return Err(GpuError::Settings {
            adapter: label.to_owned(),
            message: format!("workgroup size {wg} is outside 1..={most}; choose a smaller one"),
        });
    }
    Ok(features)
}

/// Slots that the device's lost callback and its uncaptured-error handler
/// fill with their first message.
type MessageSlot = Arc<Mutex<Option<String>>>;

/// Installs the device's lost callback and uncaptured-error handler; the
/// engine reads their slots after each wait.
fn watch_device(device: &wgpu::Device) -> (MessageSlot, MessageSlot) {
    let lost: MessageSlot = Arc::new(Mutex::new(None));
    let lost_slot = lost.clone();
    device.set_device_lost_callback(move |reason, message| {
        *lost_slot.lock().unwrap_or_else(|e| e.into_inner()) =
            Some(format!("{reason:?}: {message}"));
    });
    let uncaptured: MessageSlot = Arc::new(Mutex::new(None));
    let uncaptured_slot = uncaptured.clone();
    device.on_uncaptured_error(Arc::new(move |error: wgpu::Error| {
        let mut slot = uncaptured_slot.lock().unwrap_or_else(|e| e.into_inner());
        if slot.is_none() {
            *slot = Some(error.to_string());
        }
    }));
    (lost, uncaptured)
}

/// The kernel's bind group layout: uniforms at 0 and 5 (the phase table),
/// [`STORAGE_BINDINGS`] as storage.
fn bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let entry = |binding: u32, ty: wgpu::BufferBindingType| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    let mut entries: Vec<wgpu::BindGroupLayoutEntry> = [0, 5]
        .map(|binding| entry(binding, wgpu::BufferBindingType::Uniform))
        .into();
    for (binding, read_only) in STORAGE_BINDINGS {
        entries.push(entry(
            binding,
            wgpu::BufferBindingType::Storage { read_only },
        ));
    }
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("gearsim"),
        entries: &entries,
    })
}

fn buffers_of(b: &Option<Buffers>) -> &Buffers {
    b.as_ref().expect("buffers are made before use")
}

fn side_of(sigma: i32) -> Side {
    match sigma {
        1 => Side::Drive,
        -1 => Side::Back,
        _ => Side::Gap,
    }
}

/// Next adaptive slice: scale by target/elapsed, at most 4x up or down,
/// and at most `cap` (the chunk's most steps per dispatch: a slice above it
/// would never be taken whole, and so never adapt again).
fn adapt(current: u32, taken: u32, elapsed: Duration, target: Duration, cap: u32) -> u32 {
    if taken < current {
        return current; // the last, short slice says little
    }
    let ratio = target.as_secs_f64() / elapsed.as_secs_f64().max(1e-6);
    let next = (taken as f64 * ratio.clamp(0.25, 4.0)).round();
    (next as u32).clamp(1, cap)
}

/// The metrics of one member from the kernel's state and accumulators, as
/// `Rk4Member::finish` makes them.
fn finish<R: GpuReal>(st: &MemberState<R>, m: &MemberMetrics<R>, dt: f64) -> Metrics {
    let step_metrics = StepMetrics::<R> {
        impacts: m.impacts,
        max_impact_velocity: m.max_impact_velocity,
        max_force: m.max_force,
        max_penetration: m.max_penetration,
        whole_steps: m.whole_steps,
        partial_steps: m.partial_steps,
        dte_count: m.dte_count,
        dte_mean: m.dte_mean,
        dte_mean_carry: m.dte_mean_carry,
        dte_m2: m.dte_m2,
        dte_m2_carry: m.dte_m2_carry,
        dissipated: m.dissipated,
        dissipated_carry: m.dissipated_carry,
    };
    let status = if st.status == STATUS_OK {
        Status::Ok
    } else {
        Status::Diverged {
            time_s: st.diverged_step as f64 * dt,
        }
    };
    Metrics {
        status,
        diverged_at_s: status.diverged_at_s(),
        ..step_metrics.finish()
    }
}

/// The compute pipeline of `entry` with the override `constants`.
fn build_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    entry: &str,
    constants: &[(&str, f64)],
) -> wgpu::ComputePipeline {
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout: Some(layout),
        module,
        entry_point: Some(entry),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants,
            zero_initialize_workgroup_memory: false,
        },
        cache: None,
    })
}
