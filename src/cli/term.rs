//! Writes to standard output and standard error that never panic.
//!
//! `print!` and `eprint!` panic when a write fails (stdout on /dev/full, a
//! log disk that filled, a closed pipe where SIGPIPE is ignored). A study's
//! files are its result, so a failed terminal write must not undo them: the
//! first failure of a stream is recorded, later writes to it are skipped,
//! and [`exit_code`] turns it into exit 1 (where nothing else failed) with
//! one line on stderr, if stderr still takes it.

use std::fmt;
use std::io::Write;
use std::process::ExitCode;
use std::sync::OnceLock;

/// Standard output or standard error.
#[derive(Clone, Copy)]
pub(crate) enum Stream {
    Out,
    Err,
}

/// The first failed write of each stream (its error's text).
static FAILED: [OnceLock<String>; 2] = [OnceLock::new(), OnceLock::new()];
/// What a command finished before its terminal output (e.g. `the study in
/// DIR is complete`), for the line that reports a failed write.
static RESULTS: OnceLock<String> = OnceLock::new();

impl Stream {
    fn failed(self) -> &'static OnceLock<String> {
        &FAILED[self as usize]
    }

    fn try_write(self, args: fmt::Arguments) -> std::io::Result<()> {
        // flushed at once: a buffered error would surface only at exit,
        // where Rust drops it
        match self {
            Stream::Out => {
                let mut out = std::io::stdout().lock();
                out.write_fmt(args)?;
                out.flush()
            }
            Stream::Err => std::io::stderr().lock().write_fmt(args),
        }
    }
}

/// Writes `args` to `stream` unless a write to it failed before; a failure
/// is recorded, not raised (see the module docs).
pub(crate) fn write(stream: Stream, args: fmt::Arguments) {
    if stream.failed().get().is_some() {
        return;
    }
    if let Err(e) = stream.try_write(args) {
        let _ = stream.failed().set(e.to_string());
    }
}

/// Records what the command has finished (`the study in DIR is complete`):
/// the report of a failed write says it, so that nobody runs it again.
pub(crate) fn results(done: String) {
    let _ = RESULTS.set(done);
}

/// The line that reports a failed write to stdout: its error and, where
/// the command recorded them, its finished results.
fn stdout_failure(error: &str) -> String {
    let mut line = format!("error: could not write to standard output: {error}");
    if let Some(done) = RESULTS.get() {
        line.push_str("; ");
        line.push_str(done);
    }
    line
}

/// The process's exit code for a command that returned `code`: a failed
/// write to stdout is said once on stderr; a failed write to either stream
/// turns success into 1 and leaves any other code as it is.
pub(crate) fn exit_code(code: ExitCode) -> ExitCode {
    if let Some(e) = Stream::Out.failed().get() {
        write(Stream::Err, format_args!("{}\n", stdout_failure(e)));
    }
    let failed = FAILED.iter().any(|f| f.get().is_some());
    if failed && code == ExitCode::SUCCESS {
        ExitCode::from(1)
    } else {
        code
    }
}

/// `print!` that never panics (see [`write`]).
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::term::write($crate::cli::term::Stream::Out, format_args!($($arg)*))
    };
}

/// `println!` that never panics (see [`write`]).
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cli::term::write(
            $crate::cli::term::Stream::Out,
            format_args!("{}\n", format_args!($($arg)*)),
        )
    };
}

/// `eprintln!` that never panics (see [`write`]).
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::cli::term::write(
            $crate::cli::term::Stream::Err,
            format_args!("{}\n", format_args!($($arg)*)),
        )
    };
}
