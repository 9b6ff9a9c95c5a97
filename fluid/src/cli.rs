//! Command-line arguments of the `fluid` executable (parsed by clap, validated by the library).

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// The lattice Boltzmann fluid of flexswim, runnable without the solid.
#[derive(Debug, Parser)]
#[command(name = "fluid", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Standalone mode: move the `[fluid.standalone]` body through the fluid and write forces
    /// (CSV) and field snapshots (VTK) into a new folder.
    Run {
        /// The spec file (TOML).
        #[arg(long)]
        spec: PathBuf,
        /// Override a spec key, e.g. `--set fluid.precision=\"f64\"` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output folder; must not exist.
        #[arg(long)]
        out: PathBuf,
        /// Print nothing while running.
        #[arg(long)]
        quiet: bool,
    },
    /// Serve the fluid as a co-simulation slave over iceoryx2 (launched by the coordinator,
    /// which passes the service names in the environment; docs/PROTOCOL.md).
    Slave,
    /// Memory bandwidth and solver MLUPS, every storage precision, with the roofline fraction.
    Bench {
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
        /// Small sizes (for CI, under 30 s).
        #[arg(long)]
        quick: bool,
        /// Rayon threads (default: 2).
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Interleaved repetitions of every case; medians are reported.
        #[arg(long, default_value_t = 3)]
        reps: usize,
        /// Only these cases and precisions, comma-separated (e.g. `periodic_box,f32,f64`).
        #[arg(long)]
        only: Option<String>,
    },
}
