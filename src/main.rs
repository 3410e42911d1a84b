//! The `gearsim` command line: all of it is [`gearsim::cli`], a layer over
//! the library.

fn main() -> std::process::ExitCode {
    gearsim::cli::main()
}
