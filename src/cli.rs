//! The commands behind the `gearsim` binary, callable from Rust too.
//!
//! Exit codes (README, "The command line"): 0 success; 1 the run failed
//! (device, I/O, a diverged member in `run`); 2 bad input (config, flags).

use crate::config::Config;
use crate::output::{metrics_json, metrics_table, TrajectoryWriter};
use crate::simulate::{run_cpu, Integrator, Precision};
use std::fmt;
use std::path::PathBuf;
use std::process::ExitCode;

/// A command's failure, with the exit code it maps to.
#[derive(Debug)]
pub enum CliError {
    /// Bad input: config or flags (exit 2).
    Input(String),
    /// The run failed: device, I/O (exit 1).
    Run(String),
}

impl CliError {
    /// 2 for bad input, 1 for a failed run.
    pub fn exit_code(&self) -> ExitCode {
        match self {
            CliError::Input(_) => ExitCode::from(2),
            CliError::Run(_) => ExitCode::from(1),
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Input(m) | CliError::Run(m) => f.write_str(m),
        }
    }
}

/// Where a run is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DeviceChoice {
    /// By rule, not by timing: a hardware GPU if there is one, else the CPU
    /// in f64; software adapters (llvmpipe, lavapipe) only with gpu.
    Auto,
    /// The CPU reference (multi-threaded for studies).
    Cpu,
    /// Any GPU adapter, software ones included.
    Gpu,
}

/// `gearsim run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// The config file (TOML; see the README's config reference).
    pub config: PathBuf,
    /// rk4: event-aware fixed-step RK4 (the GPU's algorithm); adaptive: the
    /// Dormand-Prince 5(4) f64 reference with events located to round-off.
    #[arg(long, value_enum, default_value_t = Integrator::Rk4)]
    pub integrator: Integrator,
    /// Working precision [default: f64 on the CPU, f32 on the GPU].
    #[arg(long, value_enum)]
    pub precision: Option<Precision>,
    /// Write the trajectory, sampled every simulation.output_interval_s, to this CSV
    /// (columns t_s,s_m,ds_m_s,theta1_rad,omega1_rad_s,theta2_rad,omega2_rad_s,force_n,side,pairs).
    #[arg(long, value_name = "FILE.csv")]
    pub trajectory: Option<PathBuf>,
    /// Write the metrics as one JSON object to this file instead of printing a table.
    #[arg(long, value_name = "FILE.json")]
    pub metrics: Option<PathBuf>,
    /// Where to compute: cpu (default for one member), gpu (any adapter,
    /// software ones included), or auto (by rule: a hardware GPU if there is
    /// one, else the CPU in f64; a software adapter only with gpu).
    #[arg(long, value_enum, default_value_t = DeviceChoice::Cpu)]
    pub device: DeviceChoice,
    /// With --device gpu/auto: take the adapter whose name contains this text.
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// Also draw the trajectory (S with the backlash band and contact shading,
    /// force, both speeds) to this PNG or SVG, as `gearsim plot trajectory` does.
    #[arg(long, value_name = "FIG.png|FIG.svg")]
    pub plot: Option<PathBuf>,
    /// Write a trajectory of more than 10 GB, or plot more than 10 million
    /// rows (the estimate is checked before the run; without this flag such
    /// a run is refused with the estimate and the output interval that fits).
    #[arg(long)]
    pub allow_large: bool,
    /// No progress bar (it is shown only on a terminal, for runs of more
    /// than a second or so).
    #[arg(long, short)]
    pub quiet: bool,
}

/// `gearsim plot`.
#[derive(clap::Subcommand, Debug)]
pub enum PlotCommand {
    /// The analogue of the paper's figures 8-10 from a trajectory CSV: S(t) with the
    /// +-B band and contact intervals shaded by flank, the contact force, both speeds.
    Trajectory {
        /// A trajectory CSV written by `gearsim run --trajectory`.
        csv: PathBuf,
        /// The config of the run: draws the +-B band and titles the sheet.
        #[arg(long)]
        config: Option<PathBuf>,
        /// The figure to write: .png or .svg.
        #[arg(long, value_name = "FIG.png|FIG.svg")]
        out: PathBuf,
    },
    /// Histograms, metric-against-parameter scatters with binned means and 5-95 %
    /// bands, and the rattle probability against backlash and every varied
    /// parameter, for a study directory; PNG (SVG too with --svg), with an index.html.
    Study {
        /// A directory written by `gearsim ensemble` or `gearsim merge`.
        dir: PathBuf,
        /// Where to write the plots (created if absent).
        #[arg(long)]
        out: PathBuf,
        /// Each figure as SVG too (its text in the viewer's sans-serif font:
        /// the font is not embedded).
        #[arg(long)]
        svg: bool,
    },
}

/// `gearsim plot ...`.
pub fn plot(command: &PlotCommand) -> Result<ExitCode, CliError> {
    match command {
        PlotCommand::Trajectory { csv, config, out } => {
            crate::plot::check_extension(out).map_err(plot_error)?;
            crate::output::check_output_file("--out", out, &["png", "svg"])
                .map_err(CliError::Input)?;
            let params = config
                .as_deref()
                .map(load_config)
                .transpose()?
                .map(|c| c.pair_params());
            let points = crate::output::read_trajectory(csv).map_err(CliError::Input)?;
            if let (Some(p), Some(path)) = (&params, config) {
                let sim = load_config(path)?.sim_settings();
                crate::plot::check_matches(&points, p, &sim).map_err(|why| {
                    CliError::Input(format!(
                        "{} does not match the trajectory {}: {why}; give the config of the run that wrote it, or no --config",
                        path.display(),
                        csv.display()
                    ))
                })?;
            }
            crate::plot::trajectory(&points, params.as_ref(), out).map_err(plot_error)?;
            eprintln!("wrote {}", out.display());
        }
        PlotCommand::Study { dir, out, svg } => {
            check_study_dir(dir)?;
            let options = crate::plot::StudyPlotOptions { svg: *svg };
            let plots = crate::plot::study_with(dir, out, &options).map_err(plot_error)?;
            for note in &plots.notes {
                eprintln!("note: {note}");
            }
            eprintln!(
                "wrote {} figures; open {}",
                plots.figures.len(),
                plots.index_html.display()
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `plot study DIR`: DIR must be a study directory (exit 2 otherwise).
fn check_study_dir(dir: &std::path::Path) -> Result<(), CliError> {
    let members = dir.join(crate::ensemble::run::MEMBERS_CSV);
    if members.is_file() {
        return Ok(());
    }
    let why = if !dir.is_dir() {
        "no such directory"
    } else {
        "no members.csv"
    };
    Err(CliError::Input(format!(
        "not a study directory: {} ({why}); give a directory written by `gearsim ensemble` or `gearsim merge`",
        dir.display()
    )))
}

fn plot_error(e: crate::plot::PlotError) -> CliError {
    match e {
        crate::plot::PlotError::Draw(m) => {
            CliError::Run(format!("drawing failed: {}", readable(&m)))
        }
        crate::plot::PlotError::Io { .. } => CliError::Run(e.to_string()),
        _ => CliError::Input(e.to_string()),
    }
}

/// plotters' image backend reports an I/O error by its Debug text
/// (`ImageError(IoError(Os { code: 2, kind: NotFound, message: "No such file
/// or directory" }))`): its `message` and `kind`, else the text as it is.
fn readable(message: &str) -> String {
    let field = |name: &str, ends: &[char]| {
        let start = message.find(name)? + name.len();
        let rest = &message[start..];
        let end = rest.find(ends).unwrap_or(rest.len());
        Some(rest[..end].to_owned())
    };
    match (
        field("message: \"", &['"']),
        field("kind: ", &[',', ' ', '}']),
    ) {
        (Some(m), Some(k)) => format!("{m} ({k}) while writing the figure"),
        _ => message.to_owned(),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_plotters_io_error_reads_as_a_sentence() {
        let e = crate::plot::PlotError::Draw(
            "Drawing backend error: ImageError(IoError(Os { code: 28, kind: StorageFull, message: \"No space left on device\" }))"
                .into(),
        );
        let m = super::plot_error(e).to_string();
        assert_eq!(
            m,
            "drawing failed: No space left on device (StorageFull) while writing the figure"
        );
        assert_eq!(
            super::readable("the axis range is empty"),
            "the axis range is empty"
        );
    }
}

fn load_config(path: &std::path::Path) -> Result<Config, CliError> {
    Config::load(path).map_err(|e| {
        let hint = if e.key() == Some("ensemble") {
            "\nhint: this is a study config; run it with `gearsim ensemble`, or drop its [ensemble] tables for a single run"
        } else {
            ""
        };
        CliError::Input(format!("{e}{hint}"))
    })
}

/// `gearsim run`: simulates one member; exit 1 if it diverged.
pub fn run(args: &RunArgs) -> Result<ExitCode, CliError> {
    let config = load_config(&args.config)?;
    for warning in crate::config::warnings(&config) {
        eprintln!("warning: {}", warning.in_file(&args.config));
    }
    let params = config.pair_params();
    let sim = config.sim_settings();
    check_run_outputs(args, &sim)?;
    let mut progress = RunProgress::new(args.quiet, &sim);
    let mut points = Vec::new();
    let keep_points = args.plot.is_some();
    let mut writer = match &args.trajectory {
        Some(path) => {
            let file = std::fs::File::create(path).map_err(|e| {
                CliError::Run(format!(
                    "cannot create the trajectory file {}: {e}",
                    path.display()
                ))
            })?;
            Some(
                TrajectoryWriter::new(std::io::BufWriter::new(file))
                    .map_err(|e| CliError::Run(e.to_string()))?,
            )
        }
        None => None,
    };
    let mut write_error = None;
    let mut sink = |p: &crate::integrate::TrajectoryPoint| {
        progress.row(p.t_s);
        if keep_points {
            points.push(*p);
        }
        if let (Some(w), None) = (writer.as_mut(), &write_error) {
            if let Err(e) = w.write(p) {
                write_error = Some(e.to_string());
            }
        }
    };
    let metrics = match args.device {
        DeviceChoice::Cpu => {
            let precision = args.precision.unwrap_or(Precision::F64);
            run_cpu(&params, &sim, args.integrator, precision, &mut sink)
                .map_err(CliError::Input)?
        }
        DeviceChoice::Gpu | DeviceChoice::Auto => {
            // the adapter --device gpu filters by, or the one auto chose (None: the CPU)
            let gpu_filter = match args.device {
                DeviceChoice::Auto => auto_gpu(args),
                _ => Some(args.adapter.clone()),
            };
            if let Some(gpu_filter) = gpu_filter {
                if args.integrator == Integrator::Adaptive {
                    return Err(CliError::Input(
                        "--integrator adaptive runs on the CPU only; use --device cpu, or --integrator rk4 on the GPU".into(),
                    ));
                }
                let precision = args.precision.unwrap_or(Precision::F32);
                let options = crate::gpu::GpuOptions {
                    adapter: gpu_filter,
                    precision,
                    ..Default::default()
                };
                let mut engine = crate::gpu::GpuEngine::new(&options).map_err(gpu_error)?;
                eprintln!(
                    "running on {} in {}",
                    engine.adapter_label(),
                    precision.name()
                );
                engine
                    .run_single(&params, &sim, &mut sink)
                    .map_err(|e| CliError::Run(e.to_string()))?
            } else {
                let precision = args.precision.unwrap_or(Precision::F64);
                run_cpu(&params, &sim, args.integrator, precision, &mut sink)
                    .map_err(CliError::Input)?
            }
        }
    };
    progress.finish();
    if let Some(e) = write_error {
        return Err(CliError::Run(format!("writing the trajectory failed: {e}")));
    }
    if let Some(w) = writer {
        w.finish()
            .map_err(|e| CliError::Run(format!("writing the trajectory failed: {e}")))?;
    }
    if let Some(fig) = &args.plot {
        crate::plot::trajectory(&points, Some(&params), fig).map_err(plot_error)?;
        eprintln!("wrote {}", fig.display());
    }
    match &args.metrics {
        Some(path) => std::fs::write(path, metrics_json(&metrics) + "\n").map_err(|e| {
            CliError::Run(format!(
                "cannot write the metrics file {}: {e}",
                path.display()
            ))
        })?,
        None => print!("{}", metrics_table(&metrics)),
    }
    if let Some(t) = metrics.diverged_at_s {
        eprintln!("error: the member diverged at t = {t:.6e} s (a non-finite value or a penetration beyond the addendum); reduce simulation.dt_s");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// A GPU error as a command's failure: a bad `--adapter` or f64 where it is
/// not offered is bad input (exit 2), the rest a device failure (exit 1).
fn gpu_error(e: crate::gpu::GpuError) -> CliError {
    if e.is_bad_input() {
        CliError::Input(e.to_string())
    } else {
        CliError::Run(e.to_string())
    }
}

/// Before the run: `--metrics` and `--plot` (and `--trajectory`) can be
/// written where they point, with the right extension, and the trajectory
/// is not too large without `--allow-large` (all exit 2).
fn check_run_outputs(args: &RunArgs, sim: &crate::integrate::SimSettings) -> Result<(), CliError> {
    use crate::output::check_output_file;
    if let Some(path) = &args.metrics {
        check_output_file("--metrics", path, &["json"]).map_err(CliError::Input)?;
    }
    if let Some(path) = &args.plot {
        crate::plot::check_extension(path).map_err(plot_error)?;
        check_output_file("--plot", path, &["png", "svg"]).map_err(CliError::Input)?;
    }
    if let Some(path) = &args.trajectory {
        check_output_file("--trajectory", path, &["csv"]).map_err(CliError::Input)?;
    }
    let size = crate::output::TrajectorySize::of(sim);
    let refusal = size.refusal(args.trajectory.is_some(), args.plot.is_some(), sim);
    match refusal {
        Some(why) if !args.allow_large => Err(CliError::Input(format!(
            "{}: the run is too large: {why}",
            args.config.display()
        ))),
        _ => Ok(()),
    }
}

/// A progress bar for `gearsim run` on stderr: on a terminal only, not
/// with `--quiet`, drawn from the trajectory rows' times (every
/// [`RunProgress::EVERY_ROWS`] rows, so that it costs nothing measurable).
struct RunProgress {
    bar: Option<indicatif::ProgressBar>,
    duration_s: f64,
    rows: u64,
}

impl RunProgress {
    const EVERY_ROWS: u64 = 4096;

    fn new(quiet: bool, sim: &crate::integrate::SimSettings) -> Self {
        use std::io::IsTerminal;
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let bar = indicatif::ProgressBar::with_draw_target(
                Some(1000),
                indicatif::ProgressDrawTarget::stderr(),
            );
            let style = indicatif::ProgressStyle::with_template(
                "{bar:30} {percent:>3} % of the simulated time  elapsed {elapsed}  ETA {eta}",
            )
            .expect("valid template");
            bar.set_style(style);
            bar
        });
        RunProgress {
            bar,
            duration_s: sim.duration_s(),
            rows: 0,
        }
    }

    fn row(&mut self, t_s: f64) {
        self.rows += 1;
        if self.rows % Self::EVERY_ROWS != 0 {
            return;
        }
        if let Some(bar) = &self.bar {
            bar.set_position((1000.0 * t_s / self.duration_s).clamp(0.0, 1000.0) as u64);
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// `run --device auto`: the adapter to pin (`Some(Some(name))`) when the
/// rule takes a hardware GPU, `None` for the CPU; says which on stderr.
/// The adaptive integrator runs on the CPU only, so auto takes the CPU for it.
fn auto_gpu(args: &RunArgs) -> Option<Option<String>> {
    if args.integrator == Integrator::Adaptive {
        eprintln!("device auto: CPU: --integrator adaptive runs on the CPU only");
        return None;
    }
    let choice = crate::ensemble::auto::detect(args.adapter.as_deref(), args.precision);
    eprintln!("{}", choice.describe(args.precision));
    match choice {
        crate::ensemble::auto::Choice::Gpu { adapter, .. } => Some(Some(adapter.name)),
        crate::ensemble::auto::Choice::Cpu { .. } => None,
    }
}

/// `gearsim info`.
#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// Print the adapters and what --device auto takes as a JSON object
    /// ({"adapters": [...], "auto": {device, precision, reason, rule, and
    /// with a GPU adapter (its label) and adapter_name}}) instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `gearsim info`: every adapter wgpu finds (the backends WGPU_BACKEND
/// allows), what each offers, and what `--device auto` would take.
pub fn info(args: &InfoArgs) -> Result<ExitCode, CliError> {
    let adapters = crate::gpu::list_adapters();
    let choice = crate::ensemble::auto::choose_device(&adapters, None, None);
    if args.json {
        let mut auto = serde_json::json!({
            "device": choice.device(),
            "precision": if choice.device() == "gpu" { "f32" } else { "f64" },
            "reason": choice.reason(),
            "rule": crate::ensemble::auto::RULE,
        });
        if let crate::ensemble::auto::Choice::Gpu { adapter, .. } = &choice {
            auto["adapter"] = serde_json::Value::from(adapter.label());
            // what --adapter takes to pick it (scripts/device-check.sh)
            auto["adapter_name"] = serde_json::Value::from(adapter.name.as_str());
        }
        let out = serde_json::json!({ "adapters": adapters, "auto": auto });
        println!("{}", serde_json::to_string_pretty(&out).expect("json"));
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "gearsim {}; CPU reference: {} threads",
        env!("CARGO_PKG_VERSION"),
        rayon::current_num_threads()
    );
    if adapters.is_empty() {
        println!("no GPU adapter found");
    }
    for (i, a) in adapters.iter().enumerate() {
        println!("adapter {i}: {}", a.name);
        println!(
            "  backend {}, device type {}, driver {} {}",
            a.backend, a.device_type, a.driver, a.driver_info
        );
        println!(
            "  f64 kernel (SHADER_F64): {}; max storage buffer {} MiB; workgroup size x <= {}, invocations <= {}, workgroups/dim <= {}",
            if a.shader_f64 { "yes" } else { "no" },
            a.max_storage_buffer_binding_size >> 20,
            a.max_compute_workgroup_size_x,
            a.max_compute_invocations_per_workgroup,
            a.max_compute_workgroups_per_dimension
        );
    }
    println!("{}", choice.describe(None));
    println!(
        "  the rule of --device auto: {}",
        crate::ensemble::auto::RULE
    );
    Ok(ExitCode::SUCCESS)
}

/// Most members `gearsim bench --members` takes (their parameters alone
/// take about 300 bytes each).
pub const BENCH_MAX_MEMBERS: u64 = 1 << 24;
/// Most steps `gearsim bench --steps` takes (as `simulation.duration_s`).
pub const BENCH_MAX_STEPS: u64 = 1_000_000_000_000;
/// Most rounds `gearsim bench --repeat` takes.
pub const BENCH_MAX_REPEAT: u64 = 1000;

/// `gearsim bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// all: the CPU (1 thread and all threads) and every GPU adapter; cpu;
    /// gpu: every GPU adapter (and the CPU reference row, all threads f64).
    #[arg(long, value_enum, default_value_t = crate::bench::DeviceChoice::All)]
    pub device: crate::bench::DeviceChoice,
    /// Only the GPU adapters whose name contains this text (case-insensitive)
    /// or whose backend it names (vulkan, gl, metal, dx12).
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// Working precisions; f64 on a GPU only where the adapter offers SHADER_F64.
    #[arg(long, value_enum, default_value_t = crate::bench::PrecisionChoice::All)]
    pub precision: crate::bench::PrecisionChoice,
    /// Members of the bench study (see `gearsim::bench`).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 65536,
        allow_negative_numbers = true
    )]
    pub members: u64,
    /// Steps of 4e-7 s per member.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 1000,
        allow_negative_numbers = true
    )]
    pub steps: u64,
    /// Rounds: each measures every device once, in turn; the best round of
    /// each device is reported.
    #[arg(
        long = "repeat",
        value_name = "R",
        default_value_t = 1,
        allow_negative_numbers = true
    )]
    pub repeat: u64,
    /// Print the rows as a JSON array of objects (device, adapter, precision,
    /// threads, members, steps, wall_s, member_steps_per_s, ratio_to_cpu,
    /// startup_s) instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn check_bench_count(flag: &str, value: u64, max: u64, example: &str) -> Result<(), CliError> {
    if value == 0 {
        return Err(CliError::Input(format!(
            "--{flag} 0: a benchmark needs at least 1; use e.g. --{flag} {example}"
        )));
    }
    if value > max {
        return Err(CliError::Input(format!(
            "--{flag} {value}: at most {max}; use a smaller value, e.g. --{flag} {example}"
        )));
    }
    Ok(())
}

/// `gearsim bench`: measures member-steps per second of the bench study on
/// the CPU and the GPU adapters (`gearsim::bench`). Progress and the machine
/// on stderr; the table (or `--json`, the rows) on stdout.
pub fn bench(args: &BenchArgs) -> Result<ExitCode, CliError> {
    use crate::bench::{self, DeviceChoice};
    check_bench_count("members", args.members, BENCH_MAX_MEMBERS, "65536")?;
    check_bench_count("steps", args.steps, BENCH_MAX_STEPS, "1000")?;
    check_bench_count("repeat", args.repeat, BENCH_MAX_REPEAT, "3")?;
    if args.device == DeviceChoice::Cpu && args.adapter.is_some() {
        return Err(CliError::Input(
            "--adapter picks GPU adapters, and --device cpu measures none; drop --adapter, or use --device all or gpu".into(),
        ));
    }
    let load = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|l| l.split_whitespace().next().map(str::to_owned))
        .map(|l| format!(", load average {l}"))
        .unwrap_or_default();
    eprintln!(
        "bench: gearsim {} on {}, {} logical CPUs (CPU rows: 1 and {} threads){load}",
        env!("CARGO_PKG_VERSION"),
        bench::cpu_model(),
        bench::logical_cpus(),
        bench::all_threads(),
    );
    let precisions = args.precision.precisions();
    let filter = args.adapter.as_deref();
    let (devices, notes) = bench::bench_devices_with_notes(args.device, filter, &precisions);
    for note in &notes {
        eprintln!("bench: {note}");
    }
    if args.device != DeviceChoice::Cpu && !devices.iter().any(|d| d.kind() == "gpu") {
        let adapters = crate::gpu::list_adapters();
        let available: Vec<String> = adapters.iter().map(|a| a.label()).collect();
        let why = if adapters.is_empty() {
            "no GPU adapter found (install one, e.g. `apt-get install -y mesa-vulkan-drivers` for lavapipe)".to_owned()
        } else if !adapters
            .iter()
            .any(|a| crate::gpu::matches_filter(a, filter))
        {
            format!(
                "--adapter {:?} matches no GPU adapter; available: {}; use part of one of these names or a backend (vulkan, gl)",
                filter.unwrap_or(""),
                available.join("; ")
            )
        } else {
            format!(
                "--precision {}: no matching GPU adapter offers it (available: {}); use --precision f32 or all",
                args.precision.name(),
                available.join("; ")
            )
        };
        match args.device {
            DeviceChoice::Gpu if adapters.is_empty() => {
                return Err(CliError::Run(format!(
                    "--device gpu: {why}, or use --device cpu"
                )))
            }
            DeviceChoice::Gpu => return Err(CliError::Input(why)),
            _ if filter.is_some() => return Err(CliError::Input(why)),
            _ => eprintln!("bench: {why}; measuring the CPU only"),
        }
    }
    eprintln!(
        "bench: the bench study, {} members x {} steps of {:e} s, {} device(s), {} round(s)",
        args.members,
        args.steps,
        bench::BENCH_DT_S,
        devices.len(),
        args.repeat
    );
    let rows = bench::run_bench(
        &devices,
        args.members as usize,
        args.steps,
        args.repeat as usize,
        &mut |line| eprintln!("{line}"),
    )
    .map_err(CliError::Run)?;
    if args.json {
        let text = serde_json::to_string_pretty(&rows)
            .map_err(|e| CliError::Run(format!("cannot write the rows as JSON: {e}")))?;
        println!("{text}");
    } else {
        print!("{}", bench::format_table(&rows));
    }
    Ok(ExitCode::SUCCESS)
}

/// `gearsim member`.
#[derive(clap::Args, Debug)]
pub struct MemberArgs {
    /// A study directory (the --out of `gearsim ensemble` or `gearsim merge`).
    pub dir: PathBuf,
    /// The member's number (members.csv's `member` column, 0-based).
    pub member: u64,
    /// Write its trajectory, sampled every simulation.output_interval_s of
    /// the study's config, to this CSV (the columns of `gearsim run --trajectory`).
    #[arg(long, value_name = "FILE.csv")]
    pub trajectory: Option<PathBuf>,
    /// Write its metrics as one JSON object to this file instead of printing a table.
    #[arg(long, value_name = "FILE.json")]
    pub metrics: Option<PathBuf>,
    /// Draw its trajectory to this PNG or SVG, as `gearsim run --plot` does.
    #[arg(long, value_name = "FIG.png|FIG.svg")]
    pub plot: Option<PathBuf>,
    /// Write its resolved single-run config (varied values and effective
    /// backlash applied) to this TOML file, for `gearsim run`.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
}

/// `gearsim member DIR N`: member N of a study run again on the device and
/// precision that computed it; prints members.csv's header and its row,
/// which must equal the file's (exit 1 if not), then its metrics.
pub fn member(args: &MemberArgs) -> Result<ExitCode, CliError> {
    use crate::ensemble::member::StudyDir;
    if let Some(fig) = &args.plot {
        crate::plot::check_extension(fig).map_err(plot_error)?;
    }
    let study = StudyDir::open(&args.dir)?;
    let n = args.member;
    study.check_member(n)?;
    let device = study.member_device(n)?;
    eprintln!(
        "member {n} of {}: on {} ({}) in {}, as the study computed it",
        args.dir.display(),
        device.device,
        device.adapter,
        device.precision.name()
    );
    let traced = args.trajectory.is_some() || args.plot.is_some();
    let (member, _) = study.study.member_with_config(n)?;
    if member.params.is_none() && (traced || args.config.is_some()) {
        return Err(CliError::Input(format!(
            "member {n} jammed (effective backlash B = {} m <= 0): it is not simulated, so it has no trajectory \
             and no valid single-run config; drop --trajectory, --plot and --config",
            crate::ensemble::members::format_number(member.backlash_m)
        )));
    }
    // the trajectory streams to its file (created before the run); the
    // points are kept only for a plot
    let mut writer = args
        .trajectory
        .as_deref()
        .map(trajectory_writer)
        .transpose()?;
    let (mut points, mut write_error) = (Vec::new(), None);
    let mut sink = |p: &crate::integrate::TrajectoryPoint| {
        if args.plot.is_some() {
            points.push(*p);
        }
        if let (Some(w), None) = (writer.as_mut(), &write_error) {
            write_error = w.write(p).err().map(|e| e.to_string());
        }
    };
    let run = study.run_member(n, &device, traced.then_some(&mut sink as _))?;
    if let (Some(path), Some(w)) = (&args.trajectory, writer) {
        let failed = |e: &dyn fmt::Display| {
            CliError::Run(format!(
                "writing the trajectory {} failed: {e}",
                path.display()
            ))
        };
        if let Some(e) = write_error {
            return Err(failed(&e));
        }
        w.finish().map_err(|e| failed(&e))?;
        eprintln!("wrote {}", path.display());
    }
    write_member_outputs(args, &study, &run, &points)?;
    let header = crate::ensemble::members::header_line(study.study.columns());
    print!("{header}{}", run.row);
    if args.metrics.is_none() && run.member.params.is_some() {
        print!("\n{}", metrics_table(&run.metrics));
    }
    if run.traced_differs {
        eprintln!("warning: the traced run's metrics differ in the last bits from the study's kernel (a hardware GPU compiles the traced kernel separately); the row above is the study's");
    }
    if let Some(t) = run.metrics.status.diverged_at_s() {
        eprintln!("note: member {n} diverged at t = {t:.6e} s, as in the study");
    }
    match study.recorded_row(n)? {
        Some((file, row)) if row == run.row => {
            eprintln!("the row equals row {n} of {} byte for byte", file.display());
            Ok(ExitCode::SUCCESS)
        }
        Some((file, row)) => Err(CliError::Run(format!(
            "member {n} does not reproduce its row of {}:\n  recorded: {}\n  now:      {}",
            file.display(),
            row.trim_end(),
            run.row.trim_end()
        ))),
        None => {
            eprintln!(
                "note: {} holds no row of member {n} (another shard's member): nothing to compare with",
                args.dir.join("members.csv").display()
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// A trajectory CSV writer on a new file at `path`.
fn trajectory_writer(
    path: &std::path::Path,
) -> Result<TrajectoryWriter<std::io::BufWriter<std::fs::File>>, CliError> {
    let file = std::fs::File::create(path).map_err(|e| {
        CliError::Run(format!(
            "cannot create the trajectory file {}: {e}",
            path.display()
        ))
    })?;
    TrajectoryWriter::new(std::io::BufWriter::new(file)).map_err(|e| {
        CliError::Run(format!(
            "writing the trajectory {} failed: {e}",
            path.display()
        ))
    })
}

/// The files of `gearsim member` besides the trajectory: plot, config, metrics.
fn write_member_outputs(
    args: &MemberArgs,
    study: &crate::ensemble::member::StudyDir,
    run: &crate::ensemble::member::MemberRun,
    points: &[crate::integrate::TrajectoryPoint],
) -> Result<(), CliError> {
    let write = |path: &std::path::Path, what: &str, text: &str| {
        std::fs::write(path, text).map_err(|e| {
            CliError::Run(format!("cannot write the {what} {}: {e}", path.display()))
        })?;
        eprintln!("wrote {}", path.display());
        Ok::<(), CliError>(())
    };
    let params = run.member.params.as_ref();
    if let Some(fig) = &args.plot {
        crate::plot::trajectory(points, params, fig).map_err(plot_error)?;
        eprintln!("wrote {}", fig.display());
    }
    if let Some(path) = &args.config {
        write(
            path,
            "config",
            &crate::ensemble::member::member_config_toml(&study.dir, run),
        )?;
    }
    if let Some(path) = &args.metrics {
        write(path, "metrics file", &(metrics_json(&run.metrics) + "\n"))?;
    }
    Ok(())
}
