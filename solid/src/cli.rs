//! The `solid` command line: arguments parsed by clap, validated into a spec, then one library
//! call per subcommand. Bad input (spec, overrides, loads file) exits with code 2 and a message
//! naming the key or file; every output directory is written under a temporary name beside
//! the target and renamed at the end, so a failed run leaves no complete-looking result.

use crate::diagnostics;
use crate::error::SolidError;
use crate::loads::LoadSeries;
use crate::modal;
use crate::pipeline::Plate;
use crate::statics;
use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use shared::exit::{Classified, Exit};
use shared::Spec;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Lattice spring plate solver (flexswim).
#[derive(Debug, Parser)]
#[command(name = "solid", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Static equilibrium under an end line load and/or an internal moment.
    Static(StaticArgs),
    /// Dynamic run under prescribed nodal loads (CSV time series) and the spec's actuation.
    Run(RunArgs),
    /// First natural frequencies in vacuum (linearised stiffness and masses).
    Modal(ModalArgs),
    /// Cost of one substep for the spec's plate and a 4× finer lattice.
    Bench(BenchArgs),
    /// Calibrates swimmer.sloped_edge_factor of a trapezoid against the Kirchhoff plate.
    Calibrate(CalibrateArgs),
    /// Serves the plate (or `--model rigid`) to a coordinator over iceoryx2 (docs/PROTOCOL.md);
    /// started by `coordinator run`, which passes the spec and the service names.
    Slave(SlaveArgs),
}

/// Which structural model `solid slave` serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Model {
    /// The lattice spring plate of the spec's [swimmer] and [actuation].
    Plate,
    /// A rigid flat plate with prescribed translation and pitch (crate::rigid).
    Rigid,
}

#[derive(Debug, Args)]
struct SlaveArgs {
    /// The structural model.
    #[arg(long, value_enum, default_value_t = Model::Plate)]
    model: Model,
    /// Rigid: chord c (default swimmer.length).
    #[arg(long)]
    chord: Option<f64>,
    /// Rigid: span s (default the swimmer's leading-edge width).
    #[arg(long)]
    span: Option<f64>,
    /// Rigid: node spacing (default swimmer.node_spacing).
    #[arg(long)]
    spacing: Option<f64>,
    /// Rigid: pivot as a fraction of the chord from the leading edge.
    #[arg(long, default_value_t = 0.5)]
    pivot: f64,
    /// Rigid: the hovering stroke of docs/method.md §6.1 (x amplitude 1.4 c, α = π/2 + π/4 sin ωt);
    /// the amplitude and pitch options below are then ignored.
    #[arg(long)]
    hovering: bool,
    /// Rigid: x translation amplitude X in x(t) = X cos(ωt + φ_x).
    #[arg(long, default_value_t = 0.0)]
    x_amplitude: f64,
    /// Rigid: φ_x, radians.
    #[arg(long, default_value_t = 0.0)]
    x_phase: f64,
    /// Rigid: z translation amplitude Z in z(t) = Z cos(ωt + φ_z).
    #[arg(long, default_value_t = 0.0)]
    z_amplitude: f64,
    /// Rigid: φ_z, radians.
    #[arg(long, default_value_t = 0.0)]
    z_phase: f64,
    /// Rigid: mean pitch α0 in α(t) = α0 + β sin(ωt + φ), radians.
    #[arg(long, default_value_t = 0.0)]
    pitch_mean: f64,
    /// Rigid: pitch amplitude β, radians.
    #[arg(long, default_value_t = 0.0)]
    pitch_amplitude: f64,
    /// Rigid: pitch phase φ, radians.
    #[arg(long, default_value_t = 0.0)]
    pitch_phase: f64,
}

#[derive(Debug, Args)]
struct CalibrateArgs {
    #[command(flatten)]
    spec: SpecArgs,
}

#[derive(Debug, Args)]
struct SpecArgs {
    /// Swimmer spec (TOML); the built-in reference case when absent.
    #[arg(long)]
    spec: Option<PathBuf>,
    /// Override a spec key, e.g. --set swimmer.taper_ratio=5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

#[derive(Debug, Args)]
struct StaticArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// End line load α = P L_f² / EI̅.
    #[arg(long, default_value_t = 0.0)]
    tip_load: f64,
    /// Constant internal moment with radius of curvature R = R_OVER_L × L_f on the active section.
    #[arg(long, value_name = "R_OVER_L")]
    moment_radius: Option<f64>,
    /// Relative residual force at which the solve stops.
    #[arg(long, default_value_t = 1e-7)]
    tolerance: f64,
    /// Substeps at most.
    #[arg(long, default_value_t = 5_000_000)]
    max_iterations: u64,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Debug, Args)]
struct RunArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// Loads CSV (`step,node,fx,fy,fz`) or `zero`.
    #[arg(long, default_value = "zero")]
    loads: String,
    /// Fluid steps to run.
    #[arg(long)]
    steps: u64,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Debug, Args)]
struct ModalArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Number of frequencies.
    #[arg(long, default_value_t = 3)]
    count: usize,
}

#[derive(Debug, Args)]
struct BenchArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// Substeps to time per lattice.
    #[arg(long, default_value_t = 20_000)]
    substeps: u64,
}

/// Prints a line to stdout; a closed pipe (`solid modal --json | head`) is not an error.
macro_rules! emit {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// A failure and how the command exits with it.
struct Failure {
    exit: Exit,
    error: anyhow::Error,
}

fn input(e: impl Into<anyhow::Error>) -> Failure {
    Failure {
        exit: Exit::BadInput,
        error: e.into(),
    }
}

fn runtime(e: impl Into<anyhow::Error>) -> Failure {
    Failure {
        exit: Exit::Failed,
        error: e.into(),
    }
}

/// A classified error with its own exit.
fn classify<E: Classified + Into<anyhow::Error>>(e: E) -> Failure {
    Failure {
        exit: e.exit(),
        error: e.into(),
    }
}

/// Runs the command line; returns the process exit code.
pub fn main() -> i32 {
    let cli: Cli = match shared::exit::parse_args(std::env::args_os()) {
        Ok(c) => c,
        Err(exit) => return exit.code(),
    };
    match dispatch(cli) {
        Ok(()) => Exit::Done.code(),
        Err(f) => {
            eprintln!("solid: error: {:#}", f.error);
            f.exit.code()
        }
    }
}

fn load_spec(a: &SpecArgs) -> Result<Spec, Failure> {
    let spec = match &a.spec {
        Some(p) => Spec::load(p, &a.set),
        None => Spec::from_overrides(&a.set),
    }
    .map_err(input)?;
    spec.swimmer.validate_with(&spec).map_err(input)?;
    Ok(spec)
}

fn dispatch(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Static(a) => cmd_static(a),
        Command::Run(a) => cmd_run(a),
        Command::Modal(a) => cmd_modal(a),
        Command::Bench(a) => cmd_bench(a),
        Command::Calibrate(a) => cmd_calibrate(a),
        Command::Slave(a) => cmd_slave(a),
    }
}

fn finite_arg(name: &str, v: f64) -> Result<(), Failure> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(input(anyhow::anyhow!(
            "--{name}: must be a finite number, got {v}"
        )))
    }
}

fn cmd_static(a: StaticArgs) -> Result<(), Failure> {
    finite_arg("tip-load", a.tip_load)?;
    if let Some(r) = a.moment_radius {
        finite_arg("moment-radius", r)?;
        if r == 0.0 {
            return Err(input(anyhow::anyhow!(
                "--moment-radius: must be non-zero, got 0"
            )));
        }
    }
    if !(a.tolerance > 0.0 && a.tolerance.is_finite()) {
        return Err(input(anyhow::anyhow!(
            "--tolerance: must be > 0, got {}",
            a.tolerance
        )));
    }
    let spec = load_spec(&a.spec)?;
    let mut plate = Plate::from_spec(&spec).map_err(classify)?;
    let result = statics::solve(
        &mut plate,
        a.tip_load,
        a.moment_radius,
        a.tolerance,
        a.max_iterations,
    )
    .map_err(classify)?;
    write_dir(&a.out, |dir| {
        std::fs::write(dir.join("nodes.csv"), nodes_csv(&plate))?;
        std::fs::write(dir.join("centreline.csv"), centreline_csv(&plate))?;
        let summary = serde_json::json!({
            "tip_deflection_over_length": result.tip_deflection_over_length,
            "tip_deflection_over_free_length": result.tip_deflection_over_free_length,
            "iterations": result.iterations,
            "residual": result.residual,
            "tolerance": result.tolerance,
            "tip_load": result.tip_load,
            "alpha": a.tip_load,
            "moment": result.moment,
            "moment_radius_over_free_length": a.moment_radius,
            "mean_rigidity": result.mean_rigidity,
            "free_length": result.free_length,
            "nodes": plate.lattice().len(),
            "spec": spec,
        });
        std::fs::write(
            dir.join("summary.json"),
            serde_json::to_string_pretty(&summary)?,
        )?;
        Ok(())
    })
    .map_err(runtime)?;
    emit!(
        "tip deflection / L = {:.6} after {} substeps (residual {:.2e})",
        result.tip_deflection_over_length,
        result.iterations,
        result.residual
    );
    Ok(())
}

fn cmd_run(a: RunArgs) -> Result<(), Failure> {
    let spec = load_spec(&a.spec)?;
    let mut plate = Plate::from_spec(&spec).map_err(classify)?;
    let n = plate.lattice().len();
    let series = if a.loads == "zero" {
        LoadSeries::zero(n)
    } else {
        let text = std::fs::read_to_string(&a.loads)
            .with_context(|| format!("{}: cannot read loads file", a.loads))
            .map_err(input)?;
        LoadSeries::parse(&text, &a.loads, n).map_err(classify)?
    };
    let every = spec.run.output_interval;
    let mut ts = CsvText::new(&[
        "step",
        "time",
        "le_fx",
        "le_fy",
        "le_fz",
        "le_power",
        "moment_power",
        "le_z",
        "te_x",
        "te_z",
        "te_angle",
        "com_x",
        "com_y",
        "com_z",
        "ext_fx",
        "ext_fy",
        "ext_fz",
        "ext_mx",
        "ext_my",
        "ext_mz",
    ]);
    let mut frame = usize::MAX;
    let row = |ts: &mut CsvText, step: u64, p: &Plate| {
        let s = diagnostics::sample(p);
        ts.row(
            std::iter::once(step.to_string()).chain(
                [
                    s.time,
                    s.le_force[0],
                    s.le_force[1],
                    s.le_force[2],
                    s.le_power,
                    s.moment_power,
                    s.le_z,
                    s.te[0],
                    s.te[1],
                    s.te_angle,
                    s.com[0],
                    s.com[1],
                    s.com[2],
                    s.ext_force[0],
                    s.ext_force[1],
                    s.ext_force[2],
                    s.ext_moment[0],
                    s.ext_moment[1],
                    s.ext_moment[2],
                ]
                .map(|v| v.to_string()),
            ),
        );
    };
    row(&mut ts, 0, &plate);
    let zero = vec![[0.0; 3]; n];
    for step in 0..a.steps {
        let k = series.frame_at(step);
        let want = k.unwrap_or(usize::MAX - 1);
        if want != frame {
            frame = want;
            plate
                .set_external_nodal_forces(k.map(|k| &series.frames[k][..]).unwrap_or(&zero))
                .map_err(classify)?;
        }
        plate.step_fluid_step();
        if let Some(v) = plate
            .positions()
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(runtime(SolidError::Unstable {
                substep: plate.state().substep,
                node: v,
            }));
        }
        if (step + 1) % every == 0 || step + 1 == a.steps {
            row(&mut ts, step + 1, &plate);
        }
    }
    write_dir(&a.out, |dir| {
        std::fs::write(dir.join("timeseries.csv"), ts.finish()?)?;
        std::fs::write(dir.join("nodes.csv"), nodes_csv(&plate))?;
        std::fs::write(dir.join("centreline.csv"), centreline_csv(&plate))?;
        std::fs::write(
            dir.join("state.json"),
            serde_json::to_string(plate.state())?,
        )?;
        let summary = serde_json::json!({ "steps": a.steps, "nodes": n, "spec": spec });
        std::fs::write(
            dir.join("summary.json"),
            serde_json::to_string_pretty(&summary)?,
        )?;
        Ok(())
    })
    .map_err(runtime)?;
    emit!(
        "ran {} fluid steps ({} substeps) into {}",
        a.steps,
        plate.state().substep,
        a.out.display()
    );
    Ok(())
}

fn cmd_modal(a: ModalArgs) -> Result<(), Failure> {
    if a.count == 0 {
        return Err(input(anyhow::anyhow!("--count: must be >= 1, got 0")));
    }
    let spec = load_spec(&a.spec)?;
    let plate = Plate::from_spec(&spec).map_err(classify)?;
    let modes = modal::bending_modes(plate.lattice(), a.count);
    let omega1_f = spec.actuation.omega();
    if a.json {
        let out = serde_json::json!({
            "omega": modes.omega,
            "method": "linearised out-of-plane stiffness and lumped masses, clamped prescribed nodes",
            "units": "rad per fluid step (lattice units)",
            "nodes": plate.lattice().len(),
            "free_length": plate.lattice().free_length(),
            "width": plate.lattice().width_leading,
            "lattice_rigidity": plate.constants().lattice_rigidity,
            "driving_omega": omega1_f,
        });
        emit!("{}", serde_json::to_string_pretty(&out).map_err(runtime)?);
    } else {
        for (k, w) in modes.omega.iter().enumerate() {
            emit!(
                "omega_{} = {w:.6e} rad/step (period {:.1} steps)",
                k + 1,
                2.0 * std::f64::consts::PI / w
            );
        }
    }
    Ok(())
}

fn cmd_bench(a: BenchArgs) -> Result<(), Failure> {
    let spec = load_spec(&a.spec)?;
    // Half the spacing actually used, so L and the number of row gaps double exactly.
    let used = Plate::from_spec(&spec).map_err(classify)?.lattice().spacing;
    let mut fine_set = a.spec.set.clone();
    fine_set.push(format!("swimmer.node_spacing={}", used / 2.0));
    let fine = match &a.spec.spec {
        Some(p) => Spec::load(p, &fine_set),
        None => Spec::from_overrides(&fine_set),
    }
    .map_err(input)?;
    let mut results = Vec::new();
    for (name, s) in [("spec", &spec), ("4x_finer", &fine)] {
        let mut plate = Plate::from_spec(s).map_err(classify)?;
        for _ in 0..a.substeps / 10 {
            plate.substep();
        }
        let t0 = Instant::now();
        for _ in 0..a.substeps {
            plate.substep();
        }
        let secs = t0.elapsed().as_secs_f64();
        results.push(serde_json::json!({
            "lattice": name,
            "nodes": plate.lattice().len(),
            "links": plate.lattice().links.len(),
            "bending_units": plate.lattice().bends.len(),
            "substeps": a.substeps,
            "seconds_per_substep": secs / a.substeps as f64,
            "nanoseconds_per_node_substep": 1e9 * secs / (a.substeps as f64 * plate.lattice().len() as f64),
        }));
    }
    emit!(
        "{}",
        serde_json::to_string_pretty(&results).map_err(runtime)?
    );
    Ok(())
}

fn cmd_calibrate(a: CalibrateArgs) -> Result<(), Failure> {
    let spec = load_spec(&a.spec)?;
    if spec.swimmer.shape != shared::spec::Shape::Trapezoid {
        return Err(input(anyhow::anyhow!(
            "swimmer.shape: calibrate needs a trapezoid, got rectangle"
        )));
    }
    let (factor, before, after) = statics::calibrate_sloped_edges(&spec).map_err(classify)?;
    let out = serde_json::json!({
        "sloped_edge_factor": factor,
        "tip_error_with_factor_1": before,
        "tip_error_calibrated": after,
        "reference": "Kirchhoff plate, Ritz 14 x 7, end line load alpha = 0.03",
    });
    emit!("{}", serde_json::to_string_pretty(&out).map_err(runtime)?);
    Ok(())
}

/// Publishes directory `out` by the workspace's one policy ([`shared::files::publish_dir`]):
/// `fill` writes into `<out>.partial`, which replaces `out` only when complete; a failed
/// `fill` leaves `<out>.partial` with its reason.
pub fn write_dir(out: &Path, fill: impl FnOnce(&Path) -> anyhow::Result<()>) -> anyhow::Result<()> {
    shared::files::publish_dir(out, true, fill, anyhow::Error::from)
}

/// A CSV file built in memory with the `csv` crate; numbers go in as Rust's shortest
/// round-trip `Display` form, so the file holds the exact values.
struct CsvText(csv::Writer<Vec<u8>>);

impl CsvText {
    fn new(header: &[&str]) -> CsvText {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(header).expect("writing to memory");
        CsvText(w)
    }

    fn row<S: AsRef<[u8]>>(&mut self, fields: impl IntoIterator<Item = S>) {
        self.0.write_record(fields).expect("writing to memory");
    }

    fn finish(self) -> anyhow::Result<String> {
        let bytes = self
            .0
            .into_inner()
            .map_err(|e| anyhow::anyhow!("{}", e.error()))?;
        Ok(String::from_utf8(bytes)?)
    }
}

/// `id,x0,y0,z0,x,y,z` for every node.
pub fn nodes_csv(plate: &Plate) -> String {
    let mut s = CsvText::new(&["id", "x0", "y0", "z0", "x", "y", "z"]);
    for (v, (r0, r)) in plate
        .lattice()
        .rest
        .iter()
        .zip(plate.positions())
        .enumerate()
    {
        s.row(std::iter::once(v.to_string()).chain(r0.iter().chain(r).map(f64::to_string)));
    }
    s.finish().expect("numbers are UTF-8")
}

/// `node,x0,x,z,curvature,moment` along the centre line.
pub fn centreline_csv(plate: &Plate) -> String {
    let mut s = CsvText::new(&["node", "x0", "x", "z", "curvature", "moment"]);
    for p in diagnostics::centreline(plate) {
        s.row(
            std::iter::once(p.node.to_string())
                .chain([p.x0, p.x, p.z, p.curvature, p.moment].map(|v| v.to_string())),
        );
    }
    s.finish().expect("numbers are UTF-8")
}

fn cmd_slave(a: SlaveArgs) -> Result<(), Failure> {
    use shared::protocol::server::serve_from_env;
    use shared::slave::Role;
    let served = match a.model {
        Model::Plate => serve_from_env(Role::Solid, crate::slave::PlateSlave::new),
        Model::Rigid => {
            let o = crate::rigid::RigidOptions {
                chord: a.chord,
                span: a.span,
                spacing: a.spacing,
                pivot: a.pivot,
                hovering: a.hovering,
                x_amplitude: a.x_amplitude,
                x_phase: a.x_phase,
                z_amplitude: a.z_amplitude,
                z_phase: a.z_phase,
                pitch_mean: a.pitch_mean,
                pitch_amplitude: a.pitch_amplitude,
                pitch_phase: a.pitch_phase,
            };
            serve_from_env(Role::Solid, |spec: &Spec| {
                crate::rigid::RigidSlave::new(o.config(spec))
            })
        }
    };
    served.map_err(classify)
}
