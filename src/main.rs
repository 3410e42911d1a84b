//! The `gearsim` command line: a thin layer over the library.

use clap::{Parser, Subcommand};
use gearsim::cli;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "gearsim",
    version,
    about = "Spur-gear pairs with backlash (Yang & Sun 1985): single runs and Monte-Carlo studies on the GPU or CPU"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate one gear pair from a config; print or write its metrics and trajectory.
    Run(cli::RunArgs),
    /// List the GPU adapters, what each offers, and what --device auto would take.
    Info(cli::InfoArgs),
    /// Run a Monte-Carlo study (or one shard): members.csv, summary.csv/json, study.toml.
    Ensemble(gearsim::ensemble::command::EnsembleArgs),
    /// Run one member of a study again (its row of members.csv, exactly), with
    /// its trajectory, plot or single-run config on request.
    Member(cli::MemberArgs),
    /// Join the shard directories of one study into one.
    Merge(gearsim::ensemble::command::MergeArgs),
    /// Measure member-steps per second on the CPU and the GPU adapters (a table, or --json).
    Bench(cli::BenchArgs),
    /// Draw a trajectory (the paper's figures 8-10) or a study's plots.
    #[command(subcommand)]
    Plot(cli::PlotCommand),
}

/// Mesa's Vulkan and EGL drivers print "error: XDG_RUNTIME_DIR is invalid or
/// not set" on a headless machine without one, which users read as gearsim
/// failing: point it at a private directory (this user's, mode 0700, under
/// the temporary directory) when it is unset or not a directory. One that
/// another user owns or that others may write is left alone.
#[cfg(unix)]
fn private_runtime_dir() {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt};
    let set = std::env::var_os("XDG_RUNTIME_DIR");
    if set.is_some_and(|d| std::path::Path::new(&d).is_dir()) {
        return;
    }
    // SAFETY: getuid cannot fail and has no preconditions.
    let uid = unsafe { libc::getuid() };
    let dir = std::env::temp_dir().join(format!("gearsim-runtime-{uid}"));
    let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
    let private = std::fs::symlink_metadata(&dir)
        .is_ok_and(|m| m.is_dir() && m.uid() == uid && m.mode() & 0o077 == 0);
    if private {
        // still one thread: nothing reads the environment concurrently
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}

#[cfg(not(unix))]
fn private_runtime_dir() {}

/// A closed stdout (`gearsim member DIR 3 | head -1`) ends the process
/// quietly, as it does other Unix tools, instead of a panic in `println!`
/// (Rust ignores SIGPIPE by default).
#[cfg(unix)]
fn default_sigpipe() {
    // SAFETY: called before any other thread exists; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn default_sigpipe() {}

fn main() -> ExitCode {
    default_sigpipe();
    private_runtime_dir();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => cli::run(&args),
        Command::Plot(command) => cli::plot(&command),
        Command::Info(args) => cli::info(&args),
        Command::Ensemble(args) => gearsim::ensemble::command::ensemble(&args),
        Command::Merge(args) => gearsim::ensemble::command::merge(&args),
        Command::Member(args) => cli::member(&args),
        Command::Bench(args) => cli::bench(&args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    }
}
