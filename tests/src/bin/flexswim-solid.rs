//! The `solid` command line (the very same `solid::cli::main`), built in the system-tests
//! crate so tests can locate it (`CARGO_BIN_EXE_…`); tests run `flexswim-solid slave …`.
fn main() {
    std::process::exit(solid::cli::main());
}
