//! The lattice Boltzmann fluid solver of flexswim (docs/method-fluid.md).
//!
//! D3Q19 regularized two-relaxation collision (seed eqs. 6–9) with in-place AA streaming,
//! float32 or float64 storage, periodic boxes, body forces, moving triangulated thin surfaces
//! with interpolated bounce-back and momentum-exchange forces spread to the surface nodes.

pub mod api;
pub mod bandwidth;
pub mod bench;
pub mod boundary;
pub mod collision;
pub mod error;
pub mod field;
pub mod halo;
pub mod kernel;
pub mod lattice;
pub mod level;
pub mod output;
pub mod real;
pub mod safety;
pub mod solver;
pub mod standalone;
pub mod surface;

pub use api::{FieldSnapshot, FluidSolver};
pub use error::FluidError;
pub mod refinement;
pub mod run;
