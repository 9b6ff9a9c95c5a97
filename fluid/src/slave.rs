//! `fluid slave` (and the coordinator's in-process runs): the fluid as a co-simulation slave ([`shared::slave::Slave`], role `Fluid`): it places the
//! solid's plate-local surface in the fluid, takes one fluid step per `DoStep` with the surface
//! as the moving boundary, returns the force of the fluid on every surface node, and fills the
//! fluid diagnostic slots of docs/PROTOCOL.md §4.3 (fluid momentum, far-field velocity,
//! largest Mach number, node updates); field snapshots (VTK) go to the output directory the
//! coordinator names.
//!
//! Placement: the solid speaks plate-local coordinates (leading edge at x = 0, centre line
//! y = 0, rest plane z = 0); the fluid's global frame is fine units from the coarse box's lower
//! corner. A surface point p is at p + `fluid.standalone_position()` in the fluid (the
//! `[fluid.standalone] position` key, default 50 units behind the fine box's −x face, centred
//! in y and z; coupled runs set it as `coordinator.plate_position`). Forces are
//! frame-independent.
//!
//! Diagnostics that need a pass over the whole field (momentum, Mach; one parallel row sweep,
//! [`crate::moments`]) are refreshed every [`RunSpec::diagnostics_every`] steps (and on the
//! first step, and at a change of frame), and held in between: a sweep costs about as much as
//! a stream-collide step, too much for every output row; the far-field velocity, a plane
//! average, is measured every step.
//!
//! [`RunSpec::diagnostics_every`]: shared::spec::RunSpec::diagnostics_every

use crate::api::FluidSolver;
use crate::error::FluidError;
use crate::output::vtk::{self, ArrayData, DataArray, PolyData};
use shared::protocol::{diag, DIAGNOSTIC_SLOTS};
use shared::slave::{Role, SetUpReply, Slave, SlaveError, StepInput, StepOutput, SurfaceMesh};
use shared::spec::SurfaceMethod;
use shared::Spec;
use std::path::PathBuf;

/// Largest surface velocity component accepted, fine units per step (Mach 0.52): the
/// boundary scheme needs the surface to cross well under one node per step.
pub const MAX_SURFACE_SPEED: f64 = 0.3;

/// The fluid solver behind the slave lifecycle.
pub struct FluidSlave {
    spec: Spec,
    out_dir: Option<PathBuf>,
    placement: [f64; 3],
    solver: Option<FluidSolver>,
    triangles: Vec<[u32; 3]>,
    positions: Vec<[f64; 3]>,
    velocities: Vec<[f64; 3]>,
    held: Held,
}

/// Field-wide diagnostics held between refreshes.
#[derive(Debug, Clone, Copy, Default)]
struct Held {
    momentum: [f64; 3],
    max_mach: f64,
}

impl FluidSlave {
    /// Instantiates from the resolved spec; the solver itself is built at set-up, when the
    /// mesh is known. `out_dir` receives VTK snapshots every `run.field_interval` steps.
    pub fn new(spec: &Spec, out_dir: Option<PathBuf>) -> Result<FluidSlave, SlaveError> {
        Ok(FluidSlave {
            spec: spec.clone(),
            out_dir,
            placement: spec.fluid.standalone_position(),
            solver: None,
            triangles: Vec::new(),
            positions: Vec::new(),
            velocities: Vec::new(),
            held: Held::default(),
        })
    }

    /// The solver (after set-up).
    pub fn solver(&self) -> Option<&FluidSolver> {
        self.solver.as_ref()
    }

    /// Where plate-local (0, 0, 0) sits in the fluid's global frame.
    pub fn placement(&self) -> [f64; 3] {
        self.placement
    }

    fn write_snapshot(&mut self, step: u64, forces: &[[f64; 3]]) -> Result<(), SlaveError> {
        let (Some(dir), Some(solver)) = (&self.out_dir, &mut self.solver) else {
            return Ok(());
        };
        let err = |e: vtk::VtkWriteError| SlaveError::Numerical {
            step,
            message: format!("writing a field snapshot into {}: {e}", dir.display()),
        };
        let fine = solver.fine_fields().map_err(|e| SlaveError::Numerical {
            step,
            message: e.to_string(),
        })?;
        let mut levels = vec![("fluid", fine)];
        if let Some(c) = solver.coarse_fields() {
            levels.push(("coarse", c));
        }
        for (name, snap) in &levels {
            vtk::write_vti(&dir.join(format!("{name}_{step:06}.vti")), &snap.to_image())
                .map_err(err)?;
        }
        let fl: Vec<f64> = forces.iter().flatten().copied().collect();
        vtk::write_vtp(
            &dir.join(format!("surface_{step:06}.vtp")),
            &PolyData {
                points: &self.positions,
                triangles: &self.triangles,
                arrays: vec![DataArray {
                    name: "force",
                    components: 3,
                    data: ArrayData::F64(&fl),
                }],
            },
        )
        .map_err(err)
    }
}

/// (momentum, max |u|) when `field`, and the far-field velocity ([`FluidSolver::field_moments`],
/// [`FluidSolver::far_field_velocity`]).
/// (momentum, largest |u|) of the whole fluid.
type FieldMoments = ([f64; 3], f64);

fn diagnostics(
    solver: &mut FluidSolver,
    field: bool,
) -> Result<(Option<FieldMoments>, [f64; 3]), FluidError> {
    let moments = if field {
        Some(solver.field_moments()?)
    } else {
        None
    };
    Ok((moments, solver.far_field_velocity()?))
}

impl Slave for FluidSlave {
    fn role(&self) -> Role {
        Role::Fluid
    }

    fn set_up(&mut self, mesh: Option<&SurfaceMesh>) -> Result<SetUpReply, SlaveError> {
        let mesh = mesh.ok_or_else(|| {
            SlaveError::BadSetUp("the fluid needs the solid's mesh at set-up".into())
        })?;
        mesh.check()?;
        let n = mesh.node_count();
        let solver = FluidSolver::from_spec(&self.spec, &mesh.triangles, n)
            .map_err(|e| SlaveError::BadInput(e.to_string()))?;
        self.triangles = mesh.triangles.clone();
        self.positions = vec![[0.0; 3]; n];
        self.velocities = vec![[0.0; 3]; n];
        self.solver = Some(solver);
        let (m, _) = diagnostics(self.solver.as_mut().expect("just built"), true)
            .map_err(|e| SlaveError::BadInput(e.to_string()))?;
        if let Some((p, u)) = m {
            self.held = Held {
                momentum: p,
                max_mach: u * 3f64.sqrt(),
            };
        }
        Ok(SetUpReply {
            mesh: None,
            substeps: 0,
        })
    }

    fn do_step(&mut self, input: StepInput<'_>, output: &mut StepOutput) -> Result<(), SlaveError> {
        let n = self.positions.len();
        let Some(solver) = self.solver.as_mut() else {
            return Err(SlaveError::BadSetUp("do_step before set_up".into()));
        };
        Role::Fluid.check_step_lengths(n, &input, output)?;
        for ((p, v), s) in self
            .positions
            .iter_mut()
            .zip(self.velocities.iter_mut())
            .zip(input.data.chunks_exact(6))
        {
            for a in 0..3 {
                p[a] = s[a] + self.placement[a];
                v[a] = s[3 + a];
            }
        }
        // A diverging plate is stopped here with its node and step, before the link search
        // sweeps the lattice over an exploding bounding box.
        if let Some((k, v)) = self
            .velocities
            .iter()
            .enumerate()
            .find(|(_, v)| v.iter().any(|c| c.is_nan() || c.abs() > MAX_SURFACE_SPEED))
        {
            return Err(SlaveError::Numerical {
                step: input.step,
                message: format!(
                    "surface node {k} moves at {v:?} (> {MAX_SURFACE_SPEED} per step, Mach \
                     {:.2}): the plate is unstable (a light plate, T π min(L, w)/(4L) ≳ 1, \
                     needs swimmer.bending_damping, e.g. 0.5: docs/SPEC.md)",
                    MAX_SURFACE_SPEED * 3f64.sqrt()
                ),
            });
        }
        // With two levels only the fine level sees the surface: a plate that swims or drifts
        // out of the fine box's active region (inside its two ghost layers) would vanish from
        // the flow, so the run stops and says where. The immersed boundary's kernel reaches
        // 2 nodes past the surface (eq. 63), so it must stay one node further in: its
        // stencil, floor(p) − 1 … floor(p) + 2, then touches active nodes only.
        if self.spec.fluid.levels == 2 {
            let (o, n) = (self.spec.fluid.fine_origin(), self.spec.fluid.fine_cells);
            let (lo, hi) = match self.spec.fluid.surface_method {
                SurfaceMethod::Links => (2.0, 3.0),
                SurfaceMethod::Immersed => (3.0, 4.0),
            };
            if let Some((k, p)) =
                self.positions.iter().enumerate().find(|(_, p)| {
                    (0..3).any(|a| p[a] < o[a] + lo || p[a] > o[a] + n[a] as f64 - hi)
                })
            {
                return Err(SlaveError::Numerical {
                    step: input.step,
                    message: format!(
                        "surface node {k} at {p:?} left the fine box's active region \
                         ({:?} to {:?}): move the plate (coordinator.plate_position), let \
                         the coordinator follow the swimmer (coordinator.follow_swimmer) or \
                         match fluid.free_stream to the swimming speed",
                        [0, 1, 2].map(|a| o[a] + lo),
                        [0, 1, 2].map(|a| o[a] + n[a] as f64 - hi)
                    ),
                });
            }
        }
        let forces = solver
            .step(&self.positions, &self.velocities)
            .map_err(|e| SlaveError::Numerical {
                step: input.step,
                message: e.to_string(),
            })?;
        for (o, f) in output.data.chunks_exact_mut(3).zip(forces) {
            o.copy_from_slice(f);
        }
        let done = input.step + 1;
        let field = done.is_multiple_of(self.spec.run.diagnostics_every()) || input.step == 0;
        let (m, far) = diagnostics(solver, field).map_err(|e| SlaveError::Numerical {
            step: input.step,
            message: e.to_string(),
        })?;
        if let Some((p, u)) = m {
            self.held = Held {
                momentum: p,
                max_mach: u * 3f64.sqrt(),
            };
        }
        let updates = solver.updates_per_step();
        output.substeps = 0;
        output.diagnostics = [0.0; DIAGNOSTIC_SLOTS];
        output.diagnostics[diag::FLUID_MOMENTUM_X..diag::FLUID_MOMENTUM_X + 3]
            .copy_from_slice(&self.held.momentum);
        output.diagnostics[diag::FLUID_FAR_FIELD_X..diag::FLUID_FAR_FIELD_X + 3]
            .copy_from_slice(&far);
        output.diagnostics[diag::FLUID_MAX_MACH] = self.held.max_mach;
        output.diagnostics[diag::FLUID_NODE_UPDATES] = updates;
        let every = self.spec.run.field_interval;
        if every > 0 && done.is_multiple_of(every) {
            let forces: Vec<[f64; 3]> = output
                .data
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect();
            self.write_snapshot(done, &forces)?;
        }
        Ok(())
    }

    fn get_state(&mut self) -> Result<Vec<u8>, SlaveError> {
        let solver = self
            .solver
            .as_mut()
            .ok_or_else(|| SlaveError::State("get_state before set_up".into()))?;
        let state = solver
            .state()
            .map_err(|e| SlaveError::State(e.to_string()))?;
        bincode::serde::encode_to_vec(
            (state, self.held.momentum, self.held.max_mach),
            bincode::config::standard(),
        )
        .map_err(|e| SlaveError::State(e.to_string()))
    }

    fn set_state(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        let solver = self
            .solver
            .as_mut()
            .ok_or_else(|| SlaveError::State("set_state before set_up".into()))?;
        type Blob = (crate::solver::SolverState, [f64; 3], f64);
        let ((s, momentum, max_mach), _): (Blob, usize) =
            bincode::serde::decode_from_slice(state, bincode::config::standard())
                .map_err(|e| SlaveError::State(e.to_string()))?;
        solver
            .restore(&s)
            .map_err(|e| SlaveError::State(e.to_string()))?;
        self.held = Held { momentum, max_mach };
        Ok(())
    }

    fn terminate(&mut self) -> Result<(), SlaveError> {
        self.solver = None;
        Ok(())
    }

    /// A Galilean change of frame of the whole fluid (`SurfaceSolver::shift_frame`: u − dv at
    /// unchanged density and non-equilibrium part, on both levels). The surface moves into the
    /// same frame through the velocities the solid sends next. The field-wide diagnostics are
    /// refreshed now, so what the next steps report is in the new frame and a checkpoint
    /// taken here resumes to the same numbers.
    fn shift_frame(&mut self, steps_done: u64, dv: [f64; 3]) -> Result<(), SlaveError> {
        let solver = self
            .solver
            .as_mut()
            .ok_or_else(|| SlaveError::BadSetUp("shift_frame before set_up".into()))?;
        solver.shift_frame(dv).map_err(|e| {
            SlaveError::BadInput(format!("frame shift after step {steps_done}: {e}"))
        })?;
        if let (Some((p, u)), _) = diagnostics(solver, true)
            .map_err(|e| SlaveError::BadInput(format!("after the frame shift: {e}")))?
        {
            self.held = Held {
                momentum: p,
                max_mach: u * 3f64.sqrt(),
            };
        }
        Ok(())
    }
}
