//! The hovering validation case (docs/method.md §6.1; Wang, Birch & Dickinson 2004): its
//! `coordinator run` arguments for a chord of `c` lattice units, the force coefficients
//! from a run's `timeseries.csv`, and the published reference histories in `tests/data/`.
//!
//! Case: x(t) = (A0/2) cos 2πft, α(t) = π/2 + (π/4) sin 2πft, A0 = 2.8 c, Re = π f A0 c / ν
//! = 75, in a periodic box of `box_cells` × 6 × `box_cells` fine nodes (the bar spans the
//! periodic y direction, so the flow is 2D); U_max = π f A0 = 0.06 (Mach 0.10). C_L = F_z /
//! (½ ρ U_max² c s) / 1.2 and C_D = −sign(ẋ) F_x / (½ ρ U_max² c s) / 1.4, s the box's span
//! (6), 1.2 and 1.4 the quasi-steady maxima the references divide by.

use std::collections::HashMap;
use std::path::Path;

/// Span of the periodic box (fine nodes); the rigid mesh reaches one node past each face so
/// every link of the box that crosses the bar finds it.
pub const SPAN: usize = 6;

/// Span of the rigid bar's mesh: with cut links it reaches one node past each face of the
/// periodic box so every link that crosses the bar finds it; an immersed boundary's markers
/// (inside the triangles) must tile the period exactly, or the overlap would force the fluid
/// there twice.
pub fn mesh_span(immersed: bool) -> usize {
    if immersed {
        SPAN
    } else {
        SPAN + 2
    }
}

/// Largest plate speed, fine units per step (Mach 0.10).
pub const U_MAX: f64 = 0.06;

/// The hovering case for chord `c` in a `box_cells`² box, `periods` strokes.
pub struct Hovering {
    /// Chord, fine units.
    pub chord: usize,
    /// Box edge in x and z, fine nodes.
    pub box_cells: usize,
    /// Strokes to run.
    pub periods: f64,
}

impl Hovering {
    /// Stroke period τ (whole fluid steps) giving U_max.
    pub fn period(&self) -> f64 {
        (std::f64::consts::PI * 2.8 * self.chord as f64 / U_MAX).round()
    }

    /// Stroke amplitude A0 = 2.8 c.
    pub fn a0(&self) -> f64 {
        2.8 * self.chord as f64
    }

    /// The actual U_max = π A0 / τ.
    pub fn u_max(&self) -> f64 {
        std::f64::consts::PI * self.a0() / self.period()
    }

    /// `--set` values of the case. The `[swimmer]` keys only keep the (unused) lattice spring
    /// plate of the spec valid and inside the box; the rigid model takes its own geometry.
    pub fn sets(&self) -> Vec<String> {
        let (c, n) = (self.chord as f64, self.box_cells);
        let nu = self.u_max() * c / 75.0;
        vec![
            "fluid.levels=1".into(),
            format!("fluid.fine_cells=[{n}, {SPAN}, {n}]"),
            format!("fluid.coarse_cells=[{n}, {SPAN}, {n}]"),
            "fluid.fine_offset=[0.0, 0.0, 0.0]".into(),
            format!("fluid.viscosity={nu}"),
            "fluid.free_stream=[0.0, 0.0, 0.0]".into(),
            // Stroke centre (the pivot at mid-chord) in the middle of the box.
            format!(
                "fluid.standalone.position=[{}, {}, {}]",
                n as f64 / 2.0 - c / 2.0,
                SPAN as f64 / 2.0,
                n as f64 / 2.0
            ),
            format!("swimmer.length={c}"),
            "swimmer.aspect_ratio=20.0".into(),
            "swimmer.node_spacing=0.5".into(),
            "swimmer.bending_rigidity=0.01".into(),
            format!("actuation.period={}", self.period()),
            format!("run.periods={}", self.periods),
            "run.output_interval=100".into(),
        ]
    }

    /// Arguments of `<solid> slave …` for the rigid hovering plate (cut links).
    pub fn solid_args(&self) -> String {
        self.solid_args_for(false)
    }

    /// [`Hovering::solid_args`] for cut links or the immersed boundary ([`mesh_span`]).
    pub fn solid_args_for(&self, immersed: bool) -> String {
        format!(
            "slave --model rigid --hovering --chord {} --span {} --spacing 1",
            self.chord,
            mesh_span(immersed)
        )
    }

    /// (t/T, C_L, C_D) of every step of a finished run in `dir`. The force of step n acts
    /// while the bar moves from t = n to n + 1; it is dated at the middle, n + ½.
    pub fn coefficients(&self, dir: &Path) -> Result<Vec<[f64; 3]>, String> {
        let rows = timeseries_columns(dir, &["time", "force_x", "force_z"])?;
        Ok(rows
            .iter()
            .map(|v| self.coefficient(v[0] - 0.5, v[1], v[2]))
            .collect())
    }

    /// (t/T, C_L, C_D) of the force (F_x, F_z) on the whole bar dated at step time `t`.
    pub fn coefficient(&self, t: f64, fx: f64, fz: f64) -> [f64; 3] {
        let tau = self.period();
        let w = 2.0 * std::f64::consts::PI / tau;
        let q = 0.5 * self.u_max().powi(2) * self.chord as f64 * SPAN as f64;
        let xdot = -0.5 * self.a0() * w * (w * t).sin();
        [t / tau, fz / q / 1.2, -xdot.signum() * fx / q / 1.4]
    }
}

/// One step of [`Hovering::run_in_process`]: the force on the bar and the boundary's changes.
#[derive(Debug, Clone, Copy)]
pub struct StepRecord {
    /// Total force (F_x, F_z).
    pub force: [f64; 2],
    /// (t/T, C_L, C_D), dated at the step's middle.
    pub coefficients: [f64; 3],
    /// Nodes refilled, links created, links destroyed (cut links only).
    pub changes: (usize, usize, usize),
    /// Force booked on refilled nodes and on created links ([`fluid::FluidSolver::last_force_parts`]).
    pub parts: [[f64; 3]; 2],
}

impl Hovering {
    /// The case driven in one process: the rigid plate's prescribed motion (the same spec,
    /// mesh and motion as `coordinator run` with `solid slave --model rigid --hovering`)
    /// straight into the fluid solver, with `extra` `--set`s after the case's own. Its means
    /// and noise agree with the coupled run to 4 digits (docs/method.md).
    pub fn run_in_process(&self, extra: &[String]) -> Result<Vec<StepRecord>, String> {
        use shared::slave::Slave;
        use solid::rigid::{RigidConfig, RigidSlave};
        let mut sets = self.sets();
        sets.extend(extra.iter().cloned());
        let spec = shared::Spec::from_overrides(&sets).map_err(|e| e.to_string())?;
        let immersed = spec.fluid.surface_method == shared::spec::SurfaceMethod::Immersed;
        let span = mesh_span(immersed) as f64;
        let config = RigidConfig::hovering(&spec, self.chord as f64, span, 1.0);
        let mut plate = RigidSlave::new(config).map_err(|e| e.to_string())?;
        let mesh = plate
            .set_up(None)
            .map_err(|e| e.to_string())?
            .mesh
            .ok_or("the rigid plate has no mesh")?;
        let n = mesh.initial.len() / 6;
        let mut fluid =
            fluid::FluidSolver::from_spec(&spec, &mesh.triangles, n).map_err(|e| e.to_string())?;
        let place = spec.fluid.standalone_position();
        let (mut pos, mut vel) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
        let mut state = vec![0.0; 6 * n];
        let steps = (self.periods * self.period()).round() as u64;
        let mut out = Vec::with_capacity(steps as usize);
        for step in 0..steps {
            // Fluid step n sees the plate at t = n, as in the coupled run.
            plate.lab_surface(step as f64, &mut state);
            for (k, s) in state.chunks_exact(6).enumerate() {
                pos[k] = [s[0] + place[0], s[1] + place[1], s[2] + place[2]];
                vel[k] = [s[3], s[4], s[5]];
            }
            let f = fluid.step(&pos, &vel).map_err(|e| e.to_string())?;
            let (fx, fz) = f.iter().fold((0.0, 0.0), |(x, z), v| (x + v[0], z + v[2]));
            out.push(StepRecord {
                force: [fx, fz],
                coefficients: self.coefficient(step as f64 + 0.5, fx, fz),
                changes: fluid.last_boundary_changes(),
                parts: fluid.last_force_parts(),
            });
        }
        Ok(out)
    }
}

/// Residual RMS of (C_L, C_D) over t/T = 1–3.95 about a centred running mean over T/10
/// ([`residual_rms`]) from (t/T, C_L, C_D) rows. C_D's sign flips with the stroke, so its
/// residual is taken on the unsigned F_x/(q · 1.4), where a reversal is no jump.
pub fn residuals(rows: &[[f64; 3]]) -> [f64; 2] {
    residuals_over(rows, 0.1)
}

/// [`residuals`] about a running mean over `window` (t/T) instead of T/10. T/10 keeps some of
/// the stroke's own sharp peaks in the residual (Li et al.'s curve scores 0.053 and 0.058 on
/// it); over T/50 the reference scores 0.003, so what remains is the step-to-step noise.
pub fn residuals_over(rows: &[[f64; 3]], window: f64) -> [f64; 2] {
    let lift: Vec<[f64; 2]> = rows.iter().map(|r| [r[0], r[1]]).collect();
    let fx: Vec<[f64; 2]> = rows
        .iter()
        .map(|r| {
            [
                r[0],
                r[2] * (2.0 * std::f64::consts::PI * r[0]).sin().signum(),
            ]
        })
        .collect();
    [
        residual_rms(&lift, 1.0, 3.95, window),
        residual_rms(&fx, 1.0, 3.95, window),
    ]
}

/// (t/T, value) rows of a reference file (`#` comment lines skipped).
pub fn reference(path: &Path) -> Result<Vec<[f64; 2]>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    text.lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let mut it = l.split_whitespace().map(str::parse::<f64>);
            match (it.next(), it.next()) {
                (Some(Ok(t)), Some(Ok(v))) => Ok([t, v]),
                _ => Err(format!("{}: bad line {l:?}", path.display())),
            }
        })
        .collect()
}

/// Time average of a sampled history over [t0, t1] (trapezoid rule on the samples inside).
pub fn window_mean(samples: &[[f64; 2]], t0: f64, t1: f64) -> f64 {
    let inside: Vec<&[f64; 2]> = samples
        .iter()
        .filter(|s| s[0] >= t0 && s[0] <= t1)
        .collect();
    let (mut area, mut span) = (0.0, 0.0);
    for w in inside.windows(2) {
        let dt = w[1][0] - w[0][0];
        area += 0.5 * dt * (w[0][1] + w[1][1]);
        span += dt;
    }
    area / span
}

/// RMS over the samples with t ∈ [t0, t1] of the residual of a history about its centred
/// running mean over `window` (the measure of issue 14: with `window` = T/10 it keeps the
/// stroke's own variation and leaves the step-to-step fluctuation). Samples must be sorted in t.
pub fn residual_rms(samples: &[[f64; 2]], t0: f64, t1: f64, window: f64) -> f64 {
    let (mut lo, mut hi, mut sum) = (0, 0, 0.0);
    let (mut sq, mut n) = (0.0, 0usize);
    for s in samples {
        // Slide the window [t − w/2, t + w/2] along, keeping a running sum.
        while hi < samples.len() && samples[hi][0] <= s[0] + 0.5 * window {
            sum += samples[hi][1];
            hi += 1;
        }
        while samples[lo][0] < s[0] - 0.5 * window {
            sum -= samples[lo][1];
            lo += 1;
        }
        if s[0] >= t0 && s[0] <= t1 {
            let r = s[1] - sum / (hi - lo) as f64;
            sq += r * r;
            n += 1;
        }
    }
    (sq / n.max(1) as f64).sqrt()
}

/// Every column of `dir/timeseries.csv`, by its header's name. A line whose field count is not
/// the header's, or a field that is not a number, is an error naming the file and line.
pub fn timeseries_table(dir: &Path) -> Result<HashMap<String, Vec<f64>>, String> {
    let path = dir.join("timeseries.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let head: Vec<&str> = lines
        .next()
        .ok_or(format!("{}: empty", path.display()))?
        .split(',')
        .collect();
    let mut cols = vec![Vec::new(); head.len()];
    for (k, l) in lines.enumerate() {
        let at = |e: String| format!("{}: line {}: {e}", path.display(), k + 2);
        let v: Vec<&str> = l.split(',').collect();
        if v.len() != head.len() {
            return Err(at(format!(
                "{} fields, the header has {}",
                v.len(),
                head.len()
            )));
        }
        for (c, f) in cols.iter_mut().zip(v) {
            c.push(f.parse::<f64>().map_err(|e| at(format!("{f:?}: {e}")))?);
        }
    }
    Ok(head.into_iter().map(String::from).zip(cols).collect())
}

/// The named columns of every row of `dir/timeseries.csv`, in the order asked for.
pub fn timeseries_columns(dir: &Path, names: &[&str]) -> Result<Vec<Vec<f64>>, String> {
    let mut table = timeseries_table(dir)?;
    let cols = names
        .iter()
        .map(|n| {
            table.remove(*n).ok_or(format!(
                "{}: no column {n}",
                dir.join("timeseries.csv").display()
            ))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let rows = cols.first().map_or(0, Vec::len);
    Ok((0..rows)
        .map(|r| cols.iter().map(|c| c[r]).collect())
        .collect())
}

/// Directory of this crate's reference data.
pub fn data_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data")
}
