//! The `fluid` executable: a thin command line over the `fluid` library (see `fluid --help`
//! and `fluid::cli`).

fn main() {
    std::process::exit(fluid::cli::main());
}
