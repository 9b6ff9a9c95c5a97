//! `fluid run`: the standalone mode. Moves the prescribed body of `[fluid.standalone]` through
//! the fluid for the run's steps and writes into `<out>.partial`, renamed to `<out>` only when
//! the run succeeds (a failed run leaves `<out>.partial` with the reason in `FAILED`; see
//! [`shared::files`]):
//! - `forces.csv` (the `csv` crate): step, time, total force (fx, fy, fz) on the body and
//!   moment (mx, my, mz) about its reference point, every `run.output_interval` steps;
//! - `fluid_NNNNNN.vti` (velocity, density, vorticity magnitude on the fine level; part 1 of
//!   `fluid.pvd`), with two levels also `coarse_NNNNNN.vti` (the coarse level, part 0), and
//!   `surface_NNNNNN.vtp` (the mesh with nodal force and velocity) every `run.field_interval`
//!   steps, listed in `fluid.pvd` and `surface.pvd` for ParaView;
//! - `summary.json`: steps, wall time, MLUPS and the mean force over the last tenth of the run.

use crate::api::FluidSolver;
use crate::error::FluidError;
use crate::output::vtk::{self, ArrayData, DataArray, PolyData, PvdCollection, VtkWriteError};
use crate::standalone::PrescribedBody;
use serde::Serialize;
use shared::spec::Spec;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Why a standalone run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The output folder exists already.
    #[error("{0}: output folder already exists; choose another --out or remove it")]
    Exists(PathBuf),
    /// The fluid refused the case or became unstable.
    #[error(transparent)]
    Fluid(#[from] FluidError),
    /// A VTK file could not be written.
    #[error(transparent)]
    Vtk(#[from] VtkWriteError),
    /// Any other file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
}

impl shared::exit::Classified for RunError {
    /// The input (spec, grid, output path) rather than the run.
    fn is_bad_input(&self) -> bool {
        match self {
            RunError::Exists(_) => true,
            RunError::Fluid(e) => !matches!(e, FluidError::Unstable { .. }),
            _ => false,
        }
    }
}

/// What a finished run reports (also written as `summary.json`).
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// Fluid steps taken.
    pub steps: u64,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Million node updates per second (fine nodes + half the coarse nodes per fine step),
    /// whole step including boundaries, interface and output.
    pub mlups: f64,
    /// Mean force on the body over the last tenth of the run.
    pub mean_force_last_tenth: [f64; 3],
    /// Field snapshots written.
    pub snapshots: usize,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Runs the standalone case of `spec` into folder `out` (which must not exist).
/// `progress(step, total)` is called every output sample.
pub fn run_standalone(
    spec: &Spec,
    out: &Path,
    mut progress: impl FnMut(u64, u64),
) -> Result<RunSummary, RunError> {
    if out.exists() {
        return Err(RunError::Exists(out.to_path_buf()));
    }
    for w in spec.warnings() {
        eprintln!("fluid: warning: {w}");
    }
    let body = PrescribedBody::from_spec(spec);
    let mut solver = FluidSolver::from_spec(spec, &body.triangles, body.rest.len())?;
    // A failed run keeps what it wrote in `<out>.partial`, with the reason, for inspection.
    shared::files::publish_dir(
        out,
        false,
        |dir| run_into(spec, &body, &mut solver, dir, &mut progress),
        |source| RunError::Io {
            path: out.to_path_buf(),
            source,
        },
    )
}

fn run_into(
    spec: &Spec,
    body: &PrescribedBody,
    solver: &mut FluidSolver,
    dir: &Path,
    progress: &mut impl FnMut(u64, u64),
) -> Result<RunSummary, RunError> {
    let steps = spec.fluid.standalone_steps(spec);
    let csv_path = dir.join("forces.csv");
    let file = std::fs::File::create(&csv_path).map_err(io_err(&csv_path))?;
    let csv_err = |e: csv::Error| io_err(&csv_path)(e.into());
    let mut csv = csv::Writer::from_writer(file);
    csv.write_record(["step", "time", "fx", "fy", "fz", "mx", "my", "mz"])
        .map_err(csv_err)?;
    let (mut pos, mut vel, mut force_buf) = (Vec::new(), Vec::new(), Vec::new());
    let (mut fluid_pvd, mut surface_pvd) = (PvdCollection::new(), PvdCollection::new());
    let tail_from = steps - steps.div_ceil(10);
    let (mut tail_sum, mut tail_n) = ([0.0; 3], 0u64);
    let cells = solver.updates_per_step();
    let start = Instant::now();
    let mut snapshots = 0;
    for n in 0..steps {
        let t = n as f64;
        body.state_at(t, &mut pos, &mut vel);
        force_buf.clear();
        force_buf.extend_from_slice(solver.step(&pos, &vel)?);
        let forces = &force_buf[..];
        let r = body.reference_at(t);
        let (mut f, mut m) = ([0.0; 3], [0.0; 3]);
        for (p, fk) in pos.iter().zip(forces) {
            let d = [p[0] - r[0], p[1] - r[1], p[2] - r[2]];
            for a in 0..3 {
                f[a] += fk[a];
            }
            m[0] += d[1] * fk[2] - d[2] * fk[1];
            m[1] += d[2] * fk[0] - d[0] * fk[2];
            m[2] += d[0] * fk[1] - d[1] * fk[0];
        }
        let field_now = spec.run.field_interval > 0 && (n + 1) % spec.run.field_interval == 0;
        if field_now {
            write_snapshot(
                solver,
                &pos,
                &body.triangles,
                forces,
                &vel,
                dir,
                n + 1,
                &mut fluid_pvd,
                &mut surface_pvd,
            )?;
            snapshots += 1;
        }
        if n >= tail_from {
            for a in 0..3 {
                tail_sum[a] += f[a];
            }
            tail_n += 1;
        }
        if (n + 1) % spec.run.output_interval == 0 || n + 1 == steps {
            let (step, time) = ((n + 1).to_string(), (t + 1.0).to_string());
            let fm = [f[0], f[1], f[2], m[0], m[1], m[2]].map(|v| format!("{v:e}"));
            csv.write_record([step, time].iter().chain(&fm))
                .map_err(csv_err)?;
            progress(n + 1, steps);
        }
    }
    csv.flush().map_err(io_err(&csv_path))?;
    let seconds = start.elapsed().as_secs_f64();
    if snapshots > 0 {
        fluid_pvd.write(&dir.join("fluid.pvd"))?;
        surface_pvd.write(&dir.join("surface.pvd"))?;
    }
    let summary = RunSummary {
        steps,
        seconds,
        mlups: cells * steps as f64 / seconds / 1e6,
        mean_force_last_tenth: tail_sum.map(|v| v / tail_n.max(1) as f64),
        snapshots,
    };
    let path = dir.join("summary.json");
    let text = serde_json::to_string_pretty(&summary).expect("summary serialises");
    std::fs::write(&path, text + "\n").map_err(io_err(&path))?;
    Ok(summary)
}

#[allow(clippy::too_many_arguments)]
fn write_snapshot(
    solver: &mut FluidSolver,
    pos: &[[f64; 3]],
    triangles: &[[u32; 3]],
    forces: &[[f64; 3]],
    vel: &[[f64; 3]],
    dir: &Path,
    step: u64,
    fluid_pvd: &mut PvdCollection,
    surface_pvd: &mut PvdCollection,
) -> Result<(), RunError> {
    let snap = solver.fine_fields()?;
    let vti = format!("fluid_{step:06}.vti");
    vtk::write_vti(&dir.join(&vti), &snap.to_image())?;
    fluid_pvd.push(step as f64, 1, vti);
    if let Some(c) = solver.coarse_fields() {
        let name = format!("coarse_{step:06}.vti");
        vtk::write_vti(&dir.join(&name), &c.to_image())?;
        fluid_pvd.push(step as f64, 0, name);
    }
    let fl: Vec<f64> = forces.iter().flatten().copied().collect();
    let vl: Vec<f64> = vel.iter().flatten().copied().collect();
    let vtp = format!("surface_{step:06}.vtp");
    vtk::write_vtp(
        &dir.join(&vtp),
        &PolyData {
            points: pos,
            triangles,
            arrays: vec![
                DataArray {
                    name: "force",
                    components: 3,
                    data: ArrayData::F64(&fl),
                },
                DataArray {
                    name: "velocity",
                    components: 3,
                    data: ArrayData::F64(&vl),
                },
            ],
        },
    )?;
    surface_pvd.push(step as f64, 0, vtp);
    Ok(())
}
