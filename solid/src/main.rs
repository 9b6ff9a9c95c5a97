//! The `solid` executable: a thin command line over the `solid` library (see `solid --help`).

fn main() {
    std::process::exit(solid::cli::main());
}
