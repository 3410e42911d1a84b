//! [`CliError`]: a command's failure, and the one place where a failure
//! becomes an exit code (README, "The command line").

use crate::ensemble::StudyError;
use std::process::ExitCode;

/// A command's failure: the command line's own (a flag, a file it writes)
/// or a library error it wraps, with the exit code it maps to. Its Display
/// is the message after `error: `.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: config or flags (exit 2).
    #[error("{0}")]
    Input(String),
    /// The run failed: device, I/O (exit 1).
    #[error("{0}")]
    Run(String),
    /// A study's failure: bad input exits 2, the rest 1.
    #[error(transparent)]
    Study(#[from] StudyError),
}

impl CliError {
    /// 2 for bad input, 1 for a failed run (an interrupted study included:
    /// the command reports a stop itself, with 130).
    pub fn exit_code(&self) -> ExitCode {
        match self {
            CliError::Input(_) | CliError::Study(StudyError::Input(_)) => ExitCode::from(2),
            CliError::Run(_) | CliError::Study(_) => ExitCode::from(1),
        }
    }
}
