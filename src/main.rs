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
    /// Join the shard directories of one study into one.
    Merge(gearsim::ensemble::command::MergeArgs),
    /// Measure member-steps per second on the CPU and the GPU adapters (a table, or --json).
    Bench(cli::BenchArgs),
    /// Draw a trajectory (the paper's figures 8-10) or a study's plots.
    #[command(subcommand)]
    Plot(cli::PlotCommand),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => cli::run(&args),
        Command::Plot(command) => cli::plot(&command),
        Command::Info(args) => cli::info(&args),
        Command::Ensemble(args) => gearsim::ensemble::command::ensemble(&args),
        Command::Merge(args) => gearsim::ensemble::command::merge(&args),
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
