//! [`FluidSolver`]: the fluid slave's whole surface, precision chosen at run time from the
//! spec, so callers (the coordinator, `fluid run`, tests) need no generics.

use crate::error::FluidError;
use crate::moments::Region;
use crate::real::{F16c, F16s};
use crate::solver::{LevelConfig, SolverState, SurfaceSolver};
use shared::spec::{Precision, Spec};

/// The fluid solver built from a spec: f32, f64 or one of the 16-bit storage formats.
#[derive(Debug)]
pub enum FluidSolver {
    /// Populations stored as f32 deviations.
    F32(SurfaceSolver<f32>),
    /// Populations stored as f64 deviations.
    F64(SurfaceSolver<f64>),
    /// Populations stored as scaled IEEE binary16 deviations, computed in f32.
    F16s(SurfaceSolver<F16s>),
    /// Populations stored as 1-4-11 deviations, computed in f32.
    F16c(SurfaceSolver<F16c>),
}

/// One level's fields on its nodes, x fastest, ready for output.
#[derive(Debug, Clone)]
pub struct FieldSnapshot {
    /// Node counts.
    pub dims: [usize; 3],
    /// Position of node (0, 0, 0), global fine units.
    pub origin: [f64; 3],
    /// Node spacing, fine units.
    pub spacing: f64,
    /// Density ρ.
    pub density: Vec<f32>,
    /// Velocity (interleaved x, y, z), fine units per fluid step.
    pub velocity: Vec<f32>,
    /// |∇ × u| by periodic central differences.
    pub vorticity: Vec<f32>,
}

impl FieldSnapshot {
    /// The snapshot as VTK image data (velocity, density, vorticity magnitude), borrowing it.
    pub fn to_image(&self) -> crate::output::vtk::ImageData<'_> {
        use crate::output::vtk::{ArrayData, DataArray, ImageData};
        ImageData {
            dims: self.dims,
            origin: self.origin,
            spacing: self.spacing,
            arrays: vec![
                DataArray {
                    name: "velocity",
                    components: 3,
                    data: ArrayData::F32(&self.velocity),
                },
                DataArray {
                    name: "density",
                    components: 1,
                    data: ArrayData::F32(&self.density),
                },
                DataArray {
                    name: "vorticity_magnitude",
                    components: 1,
                    data: ArrayData::F32(&self.vorticity),
                },
            ],
        }
    }
}

/// Why a spec with `fluid.backend = "gpu"` cannot run in a build without the GPU backend.
#[cfg(not(feature = "gpu"))]
const NO_GPU_BUILD: &str = "fluid.backend = \"gpu\": this fluid was built without the GPU \
     backend; build it with `cargo build --release --features fluid/gpu`, or use \
     fluid.backend = \"cpu\"";

/// Moves a freshly built single-level solver onto the first GPU adapter.
#[cfg(feature = "gpu")]
fn onto_gpu<T: crate::gpu::GpuStored>(s: &mut SurfaceSolver<T>) -> Result<(), FluidError> {
    let gpu = std::sync::Arc::new(crate::gpu::Gpu::new()?);
    let level = crate::gpu::GpuLevel::from_level(&gpu, s.level())?;
    s.run_on(Box::new(level))
}

macro_rules! both {
    ($self:expr, $s:ident => $e:expr) => {
        match $self {
            FluidSolver::F32($s) => $e,
            FluidSolver::F64($s) => $e,
            FluidSolver::F16s($s) => $e,
            FluidSolver::F16c($s) => $e,
        }
    };
}

impl FluidSolver {
    /// Builds the fluid of `spec` around a surface of `triangles` over `node_count` nodes
    /// (positions in the global frame: fine units from the coarse box's lower corner).
    ///
    /// `fluid.levels = 1` gives the fine box alone, periodic; `fluid.levels = 2` the seed's
    /// periodic coarse box with the fine box inside (crate::refinement).
    pub fn from_spec(
        spec: &Spec,
        triangles: &[[u32; 3]],
        node_count: usize,
    ) -> Result<Self, FluidError> {
        let f = &spec.fluid;
        let on_gpu = f.backend == shared::spec::Backend::Gpu;
        #[cfg(not(feature = "gpu"))]
        if on_gpu {
            return Err(FluidError::Unsupported(NO_GPU_BUILD.into()));
        }
        let config = LevelConfig {
            dims: f.fine_cells,
            viscosity: f.viscosity / f.density(),
            force: f.body_force,
            free_stream: f.free_stream,
            origin: f.fine_origin(),
            memory_limit: f
                .memory_limit_gib
                .map(|g| (g * (1u64 << 30) as f64) as u128),
        };
        let tris = triangles.to_vec();
        let mut solver = match f.precision {
            Precision::F32 => {
                FluidSolver::F32(SurfaceSolver::with_config(&config, tris, node_count)?)
            }
            Precision::F64 => {
                FluidSolver::F64(SurfaceSolver::with_config(&config, tris, node_count)?)
            }
            Precision::F16s => {
                FluidSolver::F16s(SurfaceSolver::with_config(&config, tris, node_count)?)
            }
            Precision::F16c => {
                FluidSolver::F16c(SurfaceSolver::with_config(&config, tris, node_count)?)
            }
        };
        both!(&mut solver, s => s.set_check_interval(f.check_interval));
        both!(&mut solver, s => s.set_boundary_schemes(f.refill, f.momentum_exchange, f.link_ramp));
        both!(&mut solver, s => s.set_surface_method(f.surface_method, f.immersed_iterations));
        if f.levels == 2 {
            let offset = f.fine_offset.map(|o| o as usize);
            both!(&mut solver, s => s.add_coarse_level(f.coarse_cells, offset, f.free_stream, config.memory_limit))?;
        }
        // The spec allows the GPU with one level and f32 or f16s storage only.
        #[cfg(feature = "gpu")]
        if on_gpu {
            match &mut solver {
                FluidSolver::F32(s) => onto_gpu(s)?,
                FluidSolver::F16s(s) => onto_gpu(s)?,
                _ => {
                    return Err(FluidError::Unsupported(format!(
                        "fluid.backend = \"gpu\" with fluid.precision = \"{}\"",
                        f.precision.as_str()
                    )))
                }
            }
        }
        Ok(solver)
    }

    /// One fluid step of the fine level (docs/method.md §4, item 2): the surface at
    /// `positions` moving at `velocities` is the boundary; returns the force of the fluid on
    /// each surface node.
    pub fn step(
        &mut self,
        positions: &[[f64; 3]],
        velocities: &[[f64; 3]],
    ) -> Result<&[[f64; 3]], FluidError> {
        both!(self, s => s.step(positions, velocities))
    }

    /// Switches the per-stage wall clock on (from zero) or off
    /// ([`SurfaceSolver::set_stage_clock`]).
    pub fn set_stage_clock(&mut self, on: bool) {
        both!(self, s => s.set_stage_clock(on))
    }

    /// Seconds per stage since the clock was switched on, in step order.
    pub fn stage_seconds(&self) -> Vec<(crate::profile::Stage, f64)> {
        both!(self, s => s.stage_seconds())
    }

    /// Changes the frame of reference by `dv` on every level ([`SurfaceSolver::shift_frame`]).
    pub fn shift_frame(&mut self, dv: [f64; 3]) -> Result<(), FluidError> {
        both!(self, s => s.shift_frame(dv))
    }

    /// (refilled nodes, links created, links destroyed) of the last step.
    pub fn last_boundary_changes(&self) -> (usize, usize, usize) {
        both!(self, s => {
            let (c, d) = s.last_link_changes();
            (s.last_refilled(), c, d)
        })
    }

    /// The last step's total force on refilled nodes and on created links.
    pub fn last_force_parts(&self) -> [[f64; 3]; 2] {
        both!(self, s => s.last_force_parts())
    }

    /// Fine steps taken.
    pub fn steps(&self) -> u64 {
        both!(self, s => s.steps())
    }

    /// Checkpoint of the evolving state (on the GPU: read back first).
    pub fn state(&mut self) -> Result<SolverState, FluidError> {
        both!(self, s => {
            s.sync_host()?;
            Ok(s.state())
        })
    }

    /// Restores a checkpoint taken from a solver built from the same spec and surface.
    pub fn restore(&mut self, state: &SolverState) -> Result<(), FluidError> {
        both!(self, s => s.restore(state))
    }

    /// Fine-level fields for output (on the GPU: read back first).
    pub fn fine_fields(&mut self) -> Result<FieldSnapshot, FluidError> {
        both!(self, s => {
            s.sync_host()?;
            Ok(snapshot(s.level().dims(), s.level().macroscopic(), s.origin(), 1.0))
        })
    }

    /// Coarse-level fields for output (two-level grids only). Coarse node i sits at 2i + 1.
    pub fn coarse_fields(&self) -> Option<FieldSnapshot> {
        both!(self, s => s.refinement().map(|r| {
            snapshot(r.coarse().dims(), r.coarse_macroscopic(s.level()), [1.0; 3], 2.0)
        }))
    }

    /// Node updates per fine step: fine nodes plus half the coarse nodes.
    pub fn updates_per_step(&self) -> f64 {
        both!(self, s => {
            let f: usize = s.level().dims().iter().product();
            let c: usize = s.refinement().map(|r| r.coarse().dims().iter().product()).unwrap_or(0);
            f as f64 + c as f64 / 2.0
        })
    }

    /// (momentum, largest |u|) of the whole fluid, one parallel sweep per level
    /// ([`crate::moments`]). With two levels the momentum is the fine level's active nodes
    /// plus 8 × the coarse nodes outside the fine box (a coarse node holds 8 fine volumes;
    /// velocities and densities are the same in both units). On the GPU the sweep runs
    /// there and only its per-workgroup sums come back.
    pub fn field_moments(&mut self) -> Result<([f64; 3], f64), FluidError> {
        both!(self, s => Ok(match s.refinement() {
            None => {
                let f = s.field_stats()?;
                (f.momentum, f.max_speed)
            }
            Some(r) => {
                let f = s.level().field_stats(Region::Inside(r.active_box()));
                let c = r.coarse().field_stats(Region::Outside(r.interior_box()));
                (
                    [0, 1, 2].map(|a| f.momentum[a] + 8.0 * c.momentum[a]),
                    f.max_speed.max(c.max_speed),
                )
            }
        }))
    }

    /// Mean velocity over the z = 0 plane of the outermost level (the far field: with the body
    /// near the box's mid-height, the periodic z boundary is the farthest plane from it).
    /// On the GPU only that plane's nodes come back.
    pub fn far_field_velocity(&mut self) -> Result<[f64; 3], FluidError> {
        both!(self, s => match s.refinement() {
            None => s.plane_mean_velocity(0),
            Some(r) => Ok(r.coarse().plane_mean_velocity(0)),
        })
    }

    /// Total fluid mass on the fine level (on the GPU: read back first).
    pub fn total_mass(&mut self) -> Result<f64, FluidError> {
        both!(self, s => {
            s.sync_host()?;
            Ok(s.level().total_mass())
        })
    }
}

fn snapshot(
    dims: [usize; 3],
    (rho, vel): (Vec<f64>, Vec<[f64; 3]>),
    origin: [f64; 3],
    spacing: f64,
) -> FieldSnapshot {
    let [nx, ny, nz] = dims;
    let at = |x: usize, y: usize, z: usize| x + nx * (y + ny * z);
    let mut vort = Vec::with_capacity(rho.len());
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let (xp, xm) = (at((x + 1) % nx, y, z), at((x + nx - 1) % nx, y, z));
                let (yp, ym) = (at(x, (y + 1) % ny, z), at(x, (y + ny - 1) % ny, z));
                let (zp, zm) = (at(x, y, (z + 1) % nz), at(x, y, (z + nz - 1) % nz));
                let d = |p: usize, m: usize, c: usize| 0.5 * (vel[p][c] - vel[m][c]) / spacing;
                let wx = d(yp, ym, 2) - d(zp, zm, 1);
                let wy = d(zp, zm, 0) - d(xp, xm, 2);
                let wz = d(xp, xm, 1) - d(yp, ym, 0);
                vort.push((wx * wx + wy * wy + wz * wz).sqrt() as f32);
            }
        }
    }
    FieldSnapshot {
        dims,
        origin,
        spacing,
        density: rho.iter().map(|&r| r as f32).collect(),
        velocity: vel.iter().flat_map(|v| v.map(|c| c as f32)).collect(),
        vorticity: vort,
    }
}
