//! The `coordinator` command line: arguments parsed raw by clap, validated into a
//! [`RunRequest`], executed, and errors mapped to exit codes ([`shared::exit::Exit`]: 2 bad
//! input, 1 a fault while running, 130 interrupted after writing a checkpoint).

use crate::app::{self, Outcome, RunRequest};
use crate::launch::{LaunchPlan, Slaves};
use crate::record::outdir::OutputDir;
use crate::supervise::SlaveCommand;
use clap::{Args, Parser, Subcommand};
use shared::exit::{Classified, Exit};
use shared::slave::Role;
use shared::Spec;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// FMI-style co-simulation master for the flexswim fluid and solid slaves.
#[derive(Debug, Parser)]
#[command(name = "coordinator", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a case from SPEC (or the built-in default) into --out DIR.
    Run(RunArgs),
    /// Continue an interrupted run from the checkpoint in DIR.partial.
    Resume(ResumeArgs),
    /// Run every case of a study file into --out DIR, then its table and figures.
    Study(crate::study::StudyArgs),
    /// Draw DIR/fluid/vorticity_NNNNNN.png (|ω| through the plate) from a run's snapshots.
    Vorticity(VorticityArgs),
}

#[derive(Debug, Args)]
struct VorticityArgs {
    /// The output directory of a `coordinator run` with `run.field_interval` > 0.
    dir: PathBuf,
    /// Only these steps (repeatable; default: every snapshot).
    #[arg(long = "step", value_name = "N")]
    steps: Vec<u64>,
}

#[derive(Debug, Args)]
struct SlaveArgs {
    /// The fluid executable and its arguments (default: `fluid slave` next to this binary).
    #[arg(long, value_name = "\"PROGRAM ARGS\"")]
    fluid_cmd: Option<String>,
    /// The solid executable and its arguments (default: `solid slave` next to this binary).
    #[arg(long, value_name = "\"PROGRAM ARGS\"")]
    solid_cmd: Option<String>,
    /// Seconds a slave may take for one request before it counts as hung.
    #[arg(long, value_name = "SECONDS")]
    timeout: Option<f64>,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
    /// Unique id for service names (default: from the process id and time).
    #[arg(long)]
    run_id: Option<String>,
}

#[derive(Debug, Args)]
struct RunArgs {
    /// Spec file (TOML); without it the built-in default case.
    spec: Option<PathBuf>,
    /// Output directory (must not exist; written atomically).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Override a spec key, e.g. --set run.periods=2 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Run the slaves in threads of this process instead of child processes.
    #[arg(long)]
    in_process: bool,
    /// With --in-process: use the test-double slaves of coordinator::testing (not physics).
    #[arg(long, requires = "in_process")]
    test_double_slaves: bool,
    /// Write a checkpoint every P stroke periods (0: none). Default: at period ends, as
    /// often as costs at most 5 % of the wall time and at least every 10 minutes.
    #[arg(long, value_name = "P")]
    checkpoint_every: Option<f64>,
    #[command(flatten)]
    slaves: SlaveArgs,
}

#[derive(Debug, Args)]
struct ResumeArgs {
    /// The --out DIR of the interrupted run.
    dir: PathBuf,
    /// Change how long the run goes on or what it writes from here, e.g. --set run.periods=60
    /// (extend it) or --set run.field_interval=20 (field snapshots from now on); only these
    /// two keys, which leave the computed state as it is (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    #[command(flatten)]
    slaves: SlaveArgs,
}

/// The built-in case of `coordinator run` without a SPEC (README's main command): the seed's
/// Ch. 3 free swimmer (AR 2.5, T = 1, φ = 1.1) at reduced resolution, every length halved
/// (L = 25, A0 = 2.5, w = 10) with τ = 1000 fluid steps, so U0 = L/τ, the Mach
/// number ω A0 / c_s and Re = ρ ω A0 L / μ = 250 are the seed's; the coarse box is
/// 160 × 64 × 80 (fine units 320 × 128 × 160) with a 100 × 40 × 60 fine box. Five periods:
/// about 3 × 10⁹ node updates, minutes on 2 cores. The plate lattice is Δs = 2.0 (L/Δs = 12.5)
/// with the dashpot at 0.2 of critical: with Δs = 1.5 and the default dashpot 0.01 this
/// coupled plate diverges after about 450 steps, with Δs = 1.5 and 0.2 after about 400 (a
/// high-frequency mode of the explicit coupling; measured, docs/STUDIES.md). `--set` keys
/// given on the command line override these.
pub const DEFAULT_CASE: [&str; 12] = [
    "swimmer.length=25.0",
    "swimmer.node_spacing=2.0",
    "swimmer.dashpot=0.2",
    "actuation.period=1000.0",
    "actuation.amplitude=2.5",
    "fluid.viscosity=0.0015707963267948967",
    "fluid.coarse_cells=[160, 64, 80]",
    "fluid.fine_cells=[100, 40, 60]",
    "fluid.fine_offset=[40.0, 44.0, 50.0]",
    "coordinator.plate_position=[70.0, 64.0, 80.0]",
    "fluid.free_stream=[0.015, 0.0, 0.0]",
    "run.periods=5.0",
];

/// Default seconds per request before a slave counts as hung.
pub const DEFAULT_TIMEOUT_S: f64 = 120.0;

fn bad(msg: impl std::fmt::Display) -> (i32, String) {
    (Exit::BadInput.code(), msg.to_string())
}

fn run_id(args: &SlaveArgs) -> String {
    args.run_id.clone().unwrap_or_else(|| {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        format!("{}-{:x}", std::process::id(), nanos & 0xffff_ffff_ffff)
    })
}

fn processes(args: &SlaveArgs, old: Option<&Slaves>) -> Result<Slaves, (i32, String)> {
    let (old_fluid, old_solid) = match old {
        Some(Slaves::Processes { fluid, solid }) => (Some(fluid.clone()), Some(solid.clone())),
        _ => (None, None),
    };
    let pick = |role: Role, given: &Option<String>, old: Option<SlaveCommand>| match given {
        Some(line) => SlaveCommand::parse(role, line).map_err(bad),
        None => Ok(old.unwrap_or_else(|| SlaveCommand::default_for(role))),
    };
    Ok(Slaves::Processes {
        fluid: pick(Role::Fluid, &args.fluid_cmd, old_fluid)?,
        solid: pick(Role::Solid, &args.solid_cmd, old_solid)?,
    })
}

fn check_timeout(t: f64) -> Result<f64, (i32, String)> {
    if t.is_finite() && t > 0.0 {
        Ok(t)
    } else {
        Err(bad(format!(
            "--timeout: must be a positive number of seconds, got {t}"
        )))
    }
}

fn plan_run(args: RunArgs) -> Result<RunRequest, (i32, String)> {
    let defaults: &[&str] = if args.spec.is_some() {
        &[]
    } else {
        &DEFAULT_CASE
    };
    let (spec, settings) =
        crate::settings::load(args.spec.as_deref(), defaults, &args.sets).map_err(bad)?;
    for w in spec.warnings() {
        eprintln!("coordinator: warning: {w}");
    }
    if let Some(p) = args.checkpoint_every {
        if !(p.is_finite() && p >= 0.0) {
            return Err(bad(format!(
                "--checkpoint-every: must be >= 0 periods (0 turns checkpoints off), got {p}"
            )));
        }
    }
    let slaves = if args.in_process {
        if args.slaves.fluid_cmd.is_some() || args.slaves.solid_cmd.is_some() {
            return Err(bad(
                "--in-process runs no executables: drop --fluid-cmd/--solid-cmd",
            ));
        }
        if args.test_double_slaves {
            Slaves::InProcessTestDoubles
        } else {
            Slaves::InProcessSolvers {
                solid: crate::solvers::SolidModel::Plate,
            }
        }
    } else {
        processes(&args.slaves, None)?
    };
    let timeout_s = check_timeout(args.slaves.timeout.unwrap_or(DEFAULT_TIMEOUT_S))?;
    crate::feasible::check_length(&spec).map_err(bad)?;
    crate::feasible::check_substeps(&spec, &slaves, timeout_s).map_err(bad)?;
    Ok(RunRequest {
        spec,
        settings,
        out: args.out,
        plan: LaunchPlan {
            slaves,
            timeout_s,
            checkpoint_every: args.checkpoint_every,
        },
        run_id: run_id(&args.slaves),
        resume: None,
        quiet: args.slaves.quiet,
    })
}

/// The spec keys `coordinator resume --set` may change: how long the run goes on and which
/// field snapshots it writes. Neither enters the state a checkpoint holds (the time series'
/// sampling, `run.output_interval`, is the checkpoint's recorder's and stays).
pub const RESUMABLE_KEYS: [&str; 2] = ["run.periods", "run.field_interval"];

fn plan_resume(args: ResumeArgs) -> Result<RunRequest, (i32, String)> {
    let out = OutputDir::new(&args.dir);
    let (cp, _, warnings) = crate::checkpoint::read_latest(&out).map_err(bad)?;
    for w in warnings {
        eprintln!("coordinator: warning: {w}");
    }
    for set in &args.sets {
        let key = set.split_once('=').map_or(set.as_str(), |(k, _)| k).trim();
        if !RESUMABLE_KEYS.contains(&key) {
            return Err(bad(format!(
                "--set {set}: a resumed run can change only {}; {key} would change what the \
                 checkpoint was computed with (start a new run with `coordinator run --set`)",
                RESUMABLE_KEYS.join(", ")
            )));
        }
    }
    let spec =
        Spec::from_toml_str(&cp.spec_toml, "the checkpoint's spec", &args.sets).map_err(bad)?;
    let total = app::total_steps(&spec);
    if !args.sets.is_empty() && total <= cp.master.step {
        return Err(bad(format!(
            "run.periods = {}: the run would end at step {total}, and the checkpoint is at step \
             {}: nothing left to run",
            spec.run.periods, cp.master.step
        )));
    }
    let mut plan = cp.launch.clone();
    if matches!(plan.slaves, Slaves::Processes { .. }) {
        plan.slaves = processes(&args.slaves, Some(&plan.slaves))?;
    } else if args.slaves.fluid_cmd.is_some() || args.slaves.solid_cmd.is_some() {
        return Err(bad(
            "this run used in-process slaves: drop --fluid-cmd/--solid-cmd",
        ));
    }
    if let Some(t) = args.slaves.timeout {
        plan.timeout_s = check_timeout(t)?;
    }
    Ok(RunRequest {
        spec,
        settings: cp.settings.clone(),
        out: args.dir,
        plan,
        run_id: run_id(&args.slaves),
        resume: Some(cp),
        quiet: args.slaves.quiet,
    })
}

/// Plans the `coordinator run …` or `coordinator resume …` command line `args` (without the
/// program name) as the command itself does; `coordinator study` plans each case so.
pub(crate) fn plan_command(args: &[String]) -> Result<RunRequest, (i32, String)> {
    let argv = std::iter::once("coordinator".to_string()).chain(args.iter().cloned());
    match Cli::try_parse_from(argv)
        .map_err(|e| bad(e.to_string().trim()))?
        .command
    {
        Command::Run(a) => plan_run(a),
        Command::Resume(a) => plan_resume(a),
        Command::Study(_) | Command::Vorticity(_) => Err(bad("not a run")),
    }
}

/// The stop flag: set by SIGINT or SIGTERM (runs then checkpoint and stop); a second signal
/// while the first is being handled ends the process at once (exit 1), and orphaned slaves
/// then exit by themselves.
pub(crate) fn stop_on_signals() -> Result<Arc<AtomicBool>, String> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // Registered first, so it sees the flag as the first signal left it.
        let hard = signal_hook::flag::register_conditional_shutdown(sig, 1, Arc::clone(&stop));
        hard.and_then(|_| signal_hook::flag::register(sig, Arc::clone(&stop)))
            .map_err(|e| format!("cannot install the signal handler: {e}"))?;
    }
    // A file-size limit (ulimit -f) would otherwise kill the process with SIGXFSZ in the
    // middle of a write; ignored, the write fails with EFBIG and is reported like a full disk,
    // naming the file, with the last checkpoint kept.
    // SAFETY: setting a signal's disposition to SIG_IGN has no preconditions.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    Ok(stop)
}

/// Runs the command line and returns the process exit code.
pub fn main_with_args<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    // iceoryx2 warns that it runs without a config file; only its errors matter here.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let cli: Cli = match shared::exit::parse_args(args) {
        Ok(c) => c,
        Err(exit) => return exit.code(),
    };
    let request = match cli.command {
        Command::Run(a) => plan_run(a),
        Command::Resume(a) => plan_resume(a),
        Command::Study(a) => return crate::study::main(a),
        Command::Vorticity(a) => {
            return match crate::picture::render(&a.dir, &a.steps) {
                Ok(files) => {
                    files.iter().for_each(|f| println!("{}", f.display()));
                    Exit::Done.code()
                }
                Err(e) => {
                    eprintln!("coordinator: {e}");
                    Exit::BadInput.code()
                }
            }
        }
    };
    let request = match request {
        Ok(r) => r,
        Err((code, msg)) => {
            eprintln!("coordinator: {msg}");
            return code;
        }
    };
    let stop = match stop_on_signals() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("coordinator: {e}");
            return Exit::Failed.code();
        }
    };
    let out = OutputDir::new(&request.out);
    match app::execute(request, &stop) {
        Ok(Outcome::Finished { dir, summary }) => {
            println!(
                "{}",
                serde_json::to_string_pretty(&serde_json::json!({
                    "output": dir.display().to_string(),
                    "steady": summary["steady"],
                    "last_period": summary["per_period"].as_array().and_then(|p| p.last()),
                    "timing": summary["timing"],
                }))
                .unwrap_or_default()
            );
            Exit::Done.code()
        }
        Ok(Outcome::Interrupted { checkpoint, step }) => {
            eprintln!(
                "coordinator: interrupted after step {step}; checkpoint {}; continue with `coordinator resume DIR`",
                checkpoint.display()
            );
            Exit::Interrupted.code()
        }
        Err(e) => {
            eprintln!("coordinator: error: {e}");
            if !e.is_bad_input() && out.has_checkpoint() {
                eprintln!(
                    "coordinator: the results so far and the last checkpoint are kept in {}; \
                     continue with `coordinator resume {}`",
                    out.work.display(),
                    out.target.display()
                );
            }
            e.exit().code()
        }
    }
}
