//! Internal forces of the lattice spring model: stretching springs (eq. 13), bending units
//! (eqs. 14–17), dashpots (eq. 18) and the internal actuation moment (eqs. 32–34). Each
//! kernel adds into a force array and returns the energy it stores, where it has one.

mod bend;
mod dashpot;
mod moment;
mod stretch;

pub use bend::{add_bend_forces, bend_energy};
pub use dashpot::{add_bend_dashpot_forces, add_dashpot_forces, node_normals};
pub use moment::add_moment_forces;
pub use stretch::{add_stretch_forces, stretch_energy};

use nalgebra::Vector3;

/// Node `n` of `pos`: the kernels compute in nalgebra vectors, the plate stores `[f64; 3]`.
#[inline]
fn at(pos: &[[f64; 3]], n: usize) -> Vector3<f64> {
    Vector3::from(pos[n])
}

/// Adds `f` to the stored force `acc`.
#[inline]
fn add(acc: &mut [f64; 3], f: Vector3<f64>) {
    *acc = (Vector3::from(*acc) + f).into();
}
