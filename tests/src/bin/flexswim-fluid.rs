//! The fluid slave executable the system tests launch: serves the lattice Boltzmann fluid
//! (`fluid::slave::FluidSlave`, the same type `fluid slave` and `--in-process` run) over iceoryx2,
//! writing field snapshots into `FLEXSWIM_OUTPUT_DIR` when the coordinator names one.
//! Arguments after the program name are ignored (tests pass `--tag RUN_ID` to find it).
use fluid::slave::FluidSlave;
use shared::protocol::server::serve_from_env;
use shared::protocol::ENV_OUTPUT_DIR;
use shared::slave::Role;

fn main() {
    let out = std::env::var_os(ENV_OUTPUT_DIR).map(std::path::PathBuf::from);
    if let Err(e) = serve_from_env(Role::Fluid, |spec| FluidSlave::new(spec, out)) {
        eprintln!("flexswim-fluid: {e}");
        std::process::exit(shared::exit::Classified::exit(&e).code());
    }
}
