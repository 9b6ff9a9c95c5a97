//! The lattice Boltzmann fluid solver of flexswim (docs/method.md; spec keys in
//! docs/SPEC.md).
//!
//! D3Q19 regularized two-relaxation collision (seed eqs. 6–9) with in-place AA streaming,
//! float32 or float64 storage from one code path, periodic boxes, body forces, a two-level grid
//! with mass-exact coarse–fine coupling, and moving triangulated surfaces (thin plates from
//! both sides, or closed bodies) with interpolated bounce-back and momentum-exchange forces
//! spread to the surface nodes, or as an immersed boundary.
//!
//! # Driving it (the coordinator's fluid slave)
//!
//! ```no_run
//! # fn demo(spec: &shared::spec::Spec, tris: &[[u32; 3]], pos: &[[f64; 3]], vel: &[[f64; 3]]) -> Result<(), fluid::FluidError> {
//! let mut fluid = fluid::FluidSolver::from_spec(spec, tris, pos.len())?;
//! let forces = fluid.step(pos, vel)?; // one fine fluid step; one force per surface node
//! let total_fx: f64 = forces.iter().map(|f| f[0]).sum();
//! let checkpoint = fluid.state()?; // serde-serialisable (read back from a GPU first)
//! fluid.restore(&checkpoint)?;
//! # let _ = total_fx; Ok(()) }
//! ```
//!
//! Positions and velocities are in fine lattice units in the global frame (from the coarse box's
//! lower corner; fine node j at `fine_offset + j + ½`); forces are momentum per fluid step.
//!
//! # One fluid step ([`solver::SurfaceSolver::step`])
//! Stage 2 of the coupled step in docs/ARCHITECTURE.md; the same numbers there and in the code:
//! - 2.1 find the lattice links the surface cuts at its new position ([`surface`]);
//! - 2.2 refill nodes the surface swept over since the last step ([`boundary`]); with the
//!   immersed boundary instead of 2.1, 2.2 and 2.5, impose the surface's velocity on the nodes
//!   around it ([`boundary::ImmersedScratch`]);
//! - 2.3 with two levels, the interface work before the fine kernel: explode, and the coarse
//!   step every other fine step ([`refinement::Refinement::before_fine`]);
//! - 2.4 stream–collide every fine node, halo sync inside ([`kernel::aa`], [`halo`]);
//! - 2.5 bounce back on cut links and accumulate nodal forces ([`boundary`]);
//! - 2.6 with two levels, the interface work after it: ghost populations, coalesce, restrict
//!   ([`refinement::Refinement::after_fine`]);
//! - 2.7 every `check_interval` steps, stop on NaN or Mach > 0.3 ([`safety`]).

pub mod api;
pub mod bandwidth;
pub mod bench;
pub mod boundary;
pub mod cli;
pub mod collision;
pub mod device;
pub mod error;
pub mod field;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod halo;
pub mod kernel;
pub mod lattice;
pub mod level;
pub mod moments;
pub mod nodes;
pub mod output;
pub mod profile;
pub mod real;
pub mod refinement;
pub mod run;
pub mod safety;
pub mod slave;
pub mod solver;
pub mod standalone;
pub mod surface;

pub use api::{FieldSnapshot, FluidSolver};
pub use error::FluidError;
