//! Field and surface output a researcher can open in ParaView.

pub mod vtk;
