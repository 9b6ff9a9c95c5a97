//! Factories of the project's real solvers for in-process runs (`coordinator run
//! --in-process`, embedding): the lattice Boltzmann fluid ([`fluid::slave::FluidSlave`]), the
//! lattice spring plate ([`solid::slave::PlateSlave`]) and the rigid plate with prescribed
//! kinematics ([`solid::rigid::RigidSlave`]). The same types serve the child processes of
//! `fluid slave` and `solid slave`, so both transports step identical code.

use fluid::slave::FluidSlave;
use serde::{Deserialize, Serialize};
use shared::slave::SlaveFactory;
use shared::Spec;
use solid::rigid::{RigidOptions, RigidSlave};
use solid::slave::PlateSlave;
use std::path::PathBuf;

/// Which structural model an in-process run uses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SolidModel {
    /// The lattice spring plate of the spec.
    Plate,
    /// The rigid plate with prescribed translation and pitch.
    Rigid(RigidOptions),
}

impl SolidModel {
    /// For the summary's `slaves` entry.
    pub fn describe(&self) -> String {
        match self {
            SolidModel::Plate => {
                "solid::slave::PlateSlave (lattice spring plate), in-process".into()
            }
            SolidModel::Rigid(o) => format!("solid::rigid::RigidSlave {o:?}, in-process"),
        }
    }
}

/// The fluid, writing VTK snapshots into `field_dir` (created at instantiation) if given.
pub fn fluid_factory(field_dir: Option<PathBuf>) -> SlaveFactory<FluidSlave> {
    Box::new(move |spec: &Spec| {
        if let Some(d) = &field_dir {
            std::fs::create_dir_all(d).map_err(|e| {
                shared::slave::SlaveError::BadInput(format!("{}: {e}", d.display()))
            })?;
        }
        FluidSlave::new(spec, field_dir)
    })
}

/// The lattice spring plate.
pub fn plate_factory() -> SlaveFactory<PlateSlave> {
    Box::new(|spec: &Spec| PlateSlave::new(spec))
}

/// The rigid plate.
pub fn rigid_factory(options: RigidOptions) -> SlaveFactory<RigidSlave> {
    Box::new(move |spec: &Spec| RigidSlave::new(options.config(spec)))
}
