//! The lattice spring model of a thin elastic swimming plate (seed §2.1.2, §2.2): a
//! triangular lattice of point masses with stretching springs, bending units and dashpots,
//! integrated by velocity Verlet at Δt_s = 1/`run.substeps`, with the leading edge driven by
//! prescribed kinematics or an internal moment. It knows nothing of the fluid: the fluid's
//! forces arrive as one force per node.
//!
//! # The API the coordinator drives
//! ```no_run
//! # fn main() -> Result<(), solid::SolidError> {
//! let spec = shared::Spec::from_overrides(&[])?;
//! let mut plate = solid::Plate::from_spec(&spec)?;        // validates Δt_s < Δs / V_p etc.
//! let triangles = plate.triangles().to_vec();              // the fluid's boundary, sent once
//! let hydro = vec![[0.0; 3]; plate.lattice().len()];       // one force per node from the fluid
//! plate.set_external_nodal_forces(&hydro)?;                // held for the next fluid step
//! plate.step_fluid_step();                                 // exactly spec.run.substeps substeps
//! let (x, v) = (plate.positions(), plate.velocities());    // back to the fluid
//! let d = solid::diagnostics::sample(&plate);              // LE force, power, TE, COM, ...
//! let checkpoint = serde_json::to_string(plate.state()).unwrap(); // serde state
//! # let _ = (triangles, x, v, d, checkpoint); Ok(()) }
//! ```
//!
//! Modules: [`lattice`] (shapes, taper, edge cells, triangles), [`forces`] (eqs. 13–18,
//! 32–34), [`actuation`] (eq. 27 kinematics, eq. 47, the moment law), [`integrate`]
//! (eqs. 21–25), [`pipeline`] (the substep as a numbered stage list), [`diagnostics`]
//! (eqs. 44–46 and the plate measures), [`modal`] (natural frequencies), [`statics`]
//! (dynamic relaxation, sloped-edge calibration), [`kirchhoff`] (the independent Ritz plate
//! reference), [`slave`] (the [`shared::slave::Slave`] lifecycle for the coordinator),
//! [`loads`] (the CSV load series of `solid run`), [`rigid`] (a rigid plate with prescribed
//! translation and pitch: the second structural model, `solid slave --model rigid`). The
//! equations are those of docs/method.md, numbered as in the dissertation.

pub mod actuation;
pub mod cli;
pub mod diagnostics;
pub mod error;
pub mod forces;
pub mod integrate;
pub mod kirchhoff;
pub mod lattice;
pub mod loads;
pub mod modal;
pub mod pipeline;
pub mod rigid;
pub mod slave;
pub mod statics;

pub use error::SolidError;
pub use lattice::{Lattice, LatticeShape};
pub use pipeline::{Plate, PlateConfig, PlateConstants, PlateState};
