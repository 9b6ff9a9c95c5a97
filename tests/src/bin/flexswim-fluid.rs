//! The fluid slave executable the system tests launch: `fluid slave` itself
//! (`fluid::cli::slave`, serving `fluid::slave::FluidSlave` over iceoryx2, the same type
//! `--in-process` runs), built in this crate so tests can locate it (`CARGO_BIN_EXE_…`).
//! Arguments after the program name are ignored (tests pass `--tag RUN_ID` to find it).

fn main() {
    std::process::exit(fluid::cli::slave().code());
}
