//! The `cdsim` binary: the command line with the built-in controller kinds.

fn main() -> std::process::ExitCode {
    cdsim::cli::main_with(&[])
}
