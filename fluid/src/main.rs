//! The `fluid` executable: a thin command line over the `fluid` library (`run`, `slave`,
//! `bench`). Exit codes ([`shared::exit::Exit`]): 0 done, 1 the run failed (unstable flow, I/O,
//! transport), 2 bad input (arguments, spec, grid too large, existing output folder, no
//! service names for `slave`).

mod cli;

use clap::Parser;
use cli::{Cli, Command};
use shared::exit::{Classified, Exit};
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            spec,
            set,
            out,
            quiet,
        } => {
            let spec = match shared::spec::Spec::load(&spec, &set) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("fluid: {e}");
                    return Exit::BadInput.into();
                }
            };
            let result = fluid::run::run_standalone(&spec, &out, |step, total| {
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
                    Exit::Done.into()
                }
                Err(e) => {
                    eprintln!("fluid: {e}");
                    e.exit().into()
                }
            }
        }
        Command::Slave => {
            let out =
                std::env::var_os(shared::protocol::ENV_OUTPUT_DIR).map(std::path::PathBuf::from);
            match shared::protocol::server::serve_from_env(shared::slave::Role::Fluid, |spec| {
                fluid::slave::FluidSlave::new(spec, out)
            }) {
                Ok(()) => Exit::Done.into(),
                Err(e) => {
                    eprintln!("fluid slave: {e}");
                    e.exit().into()
                }
            }
        }
        Command::Bench {
            json,
            quick,
            threads,
            reps,
            only,
        } => {
            if threads == 0 || reps == 0 {
                eprintln!("fluid: --threads and --reps must be >= 1");
                return Exit::BadInput.into();
            }
            let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
                Ok(p) => p,
                Err(e) => {
                    eprintln!("fluid: cannot start {threads} threads: {e}");
                    return Exit::Failed.into();
                }
            };
            let report = pool.install(|| fluid::bench::run(quick, reps, only.as_deref()));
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
                }
            }
            Exit::Done.into()
        }
    }
}
