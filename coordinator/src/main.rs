//! The `coordinator` executable: a thin command line over the `coordinator` library.
fn main() {
    std::process::exit(coordinator::cli::main_with_args(std::env::args_os()));
}
