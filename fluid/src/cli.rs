//! The `fluid` command line: arguments parsed by clap, then one function per subcommand
//! ([`run()`], [`slave()`], [`bench()`]), each a thin call into the library. The `fluid`
//! executable is [`main()`]; the system tests' fluid slave calls [`slave()`]. Exit codes
//! ([`shared::exit::Exit`]): 0 done, 1 the run failed (unstable flow, I/O, transport), 2 bad
//! input (arguments, spec, grid too large, existing output folder, no service names for
//! `slave`).

use crate::slave::FluidSlave;
use clap::{Parser, Subcommand};
use shared::exit::{Classified, Exit};
use shared::protocol::server::serve_from_env;
use shared::protocol::ENV_OUTPUT_DIR;
use shared::slave::Role;
use shared::spec::Spec;
use std::path::{Path, PathBuf};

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
        /// Where the fluid runs: the CPU cases above, or the GPU backend's copy probe and
        /// periodic box (needs a build with `--features gpu`).
        #[arg(long, value_enum, default_value_t = Backend::Cpu)]
        backend: Backend,
        /// Edge of the GPU backend's periodic box, nodes.
        #[arg(long, default_value_t = 256)]
        size: usize,
    },
}

/// `fluid bench --backend`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Backend {
    /// The CPU kernels.
    Cpu,
    /// The wgpu backend.
    Gpu,
}

/// Runs the command line; returns the process exit code.
pub fn main() -> i32 {
    let cli: Cli = match shared::exit::parse_args(std::env::args_os()) {
        Ok(c) => c,
        Err(exit) => return exit.code(),
    };
    match cli.command {
        Command::Run {
            spec,
            set,
            out,
            quiet,
        } => run(&spec, &set, &out, quiet),
        Command::Slave => slave(),
        Command::Bench {
            json,
            quick,
            threads,
            reps,
            only,
            backend: Backend::Cpu,
            ..
        } => bench(json, quick, threads, reps, only.as_deref()),
        Command::Bench {
            json,
            quick,
            reps,
            size,
            backend: Backend::Gpu,
            ..
        } => gpu_bench(json, if quick { size.min(32) } else { size }, reps),
    }
    .code()
}

/// `fluid run`: the standalone mode of the spec at `spec` (with the `set` overrides) into the
/// new folder `out`, with a progress line on stderr unless `quiet`.
pub fn run(spec: &Path, set: &[String], out: &Path, quiet: bool) -> Exit {
    let spec = match Spec::load(spec, set) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("fluid: {e}");
            return Exit::BadInput;
        }
    };
    let result = crate::run::run_standalone(&spec, out, |step, total| {
        if !quiet {
            eprint!("\rfluid: step {step} / {total}");
        }
    });
    if !quiet {
        eprintln!();
    }
    match result {
        Ok(summary) => {
            println!(
                "fluid: {} steps in {:.1} s ({:.1} MLUPS); outputs in {}",
                summary.steps,
                summary.seconds,
                summary.mlups,
                out.display()
            );
            Exit::Done
        }
        Err(e) => {
            eprintln!("fluid: {e}");
            e.exit()
        }
    }
}

/// `fluid slave`: serves the fluid ([`FluidSlave`]) over iceoryx2 under the service names
/// the coordinator passes in the environment, writing field snapshots into the folder
/// `FLEXSWIM_OUTPUT_DIR` names, if any, until the coordinator ends it.
pub fn slave() -> Exit {
    let out = std::env::var_os(ENV_OUTPUT_DIR).map(PathBuf::from);
    match serve_from_env(Role::Fluid, |spec| FluidSlave::new(spec, out)) {
        Ok(()) => Exit::Done,
        Err(e) => {
            eprintln!("fluid slave: {e}");
            e.exit()
        }
    }
}

/// `fluid bench --backend gpu`: the device's copy probe and its periodic box of `size`³
/// nodes ([`crate::gpu::bench::run`]).
#[cfg(feature = "gpu")]
pub fn gpu_bench(json: bool, size: usize, reps: usize) -> Exit {
    if size < 2 || reps == 0 {
        eprintln!("fluid: --size must be >= 2 and --reps >= 1");
        return Exit::BadInput;
    }
    let report = match crate::gpu::bench::run(size, reps, 1.0) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("fluid: {e}");
            return Exit::Failed;
        }
    };
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("report serialises")
        );
        return Exit::Done;
    }
    println!(
        "device: {}{}",
        report.device,
        if report.cpu_driver {
            " (a CPU driver: these figures say nothing about a GPU)"
        } else {
            ""
        }
    );
    println!(
        "copy bandwidth: {:.1} GB/s ({} MiB buffers)",
        report.copy_bytes_per_s / 1e9,
        report.copy_probe_bytes >> 20
    );
    for c in &report.cases {
        println!(
            "{:<14} {} {:?}: {:8.1} MLUPS ({:.1}–{:.1} over {} reps of {} steps), {} B/update, \
             fraction of the copy bandwidth {:.2}",
            c.case,
            c.precision,
            c.cells,
            c.mlups,
            c.mlups_min,
            c.mlups_max,
            report.reps,
            c.steps,
            c.bytes_per_cell_update,
            c.roofline_fraction
        );
    }
    println!("not on the GPU yet: {}", report.not_yet.join("; "));
    Exit::Done
}

/// `fluid bench --backend gpu` in a build without the `gpu` feature: says how to get one.
#[cfg(not(feature = "gpu"))]
pub fn gpu_bench(_json: bool, _size: usize, _reps: usize) -> Exit {
    eprintln!(
        "fluid: --backend gpu: this fluid was built without the GPU backend; build it with \
         `cargo build --release -p fluid --features gpu`"
    );
    Exit::BadInput
}

/// `fluid bench`: the bandwidth probe and the solver cases ([`crate::bench::run`]) on
/// `threads` threads, `reps` interleaved repetitions, printed as a table or as JSON.
pub fn bench(json: bool, quick: bool, threads: usize, reps: usize, only: Option<&str>) -> Exit {
    if threads == 0 || reps == 0 {
        eprintln!("fluid: --threads and --reps must be >= 1");
        return Exit::BadInput;
    }
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("fluid: cannot start {threads} threads: {e}");
            return Exit::Failed;
        }
    };
    let report = pool.install(|| crate::bench::run(quick, reps, only));
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("report serialises")
        );
    } else {
        println!(
            "bandwidth: copy {:.1}, non-temporal copy {:.1}, in-place RMW {:.1} GB/s \
             ({} threads; best: {})",
            report.copy_bytes_per_s / 1e9,
            report.nt_copy_bytes_per_s / 1e9,
            report.rmw_bytes_per_s / 1e9,
            report.threads,
            report.bandwidth_probe
        );
        for c in &report.cases {
            println!(
                "{:<17} {} {:?}: {:7.1} MLUPS ({:.1}–{:.1} over {} reps), {} B/update, \
                 roofline fraction {:.2}, ratio to periodic box {}",
                c.case,
                c.precision,
                c.cells,
                c.mlups,
                c.mlups_min,
                c.mlups_max,
                report.reps,
                c.bytes_per_cell_update,
                c.roofline_fraction,
                c.ratio_to_periodic_box
                    .map_or("–".to_string(), |r| format!("{r:.2}"))
            );
            if !c.stages.is_empty() {
                let parts: Vec<String> = c
                    .stages
                    .iter()
                    .map(|s| {
                        format!(
                            "{} {:.2} ({:.0} %)",
                            s.stage,
                            s.ms_per_step,
                            100.0 * s.share
                        )
                    })
                    .collect();
                println!("    ms per step: {}", parts.join(", "));
            }
        }
    }
    Exit::Done
}
