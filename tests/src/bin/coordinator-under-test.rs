//! The `coordinator` command line, built in the system-tests crate so the tests can locate it
//! (`CARGO_BIN_EXE_…`); it is the same library entry point as the `coordinator` binary.
fn main() {
    std::process::exit(coordinator::cli::main_with_args(std::env::args_os()));
}
