//! The plate's triangular lattice: node positions, masses, springs, bending units and the
//! triangle list (seed §2.2.1–2.2.3, eqs. 26, 28–31).

mod builder;
mod shape;

pub use builder::{Lattice, LatticeError, Material};
pub use shape::LatticeShape;
