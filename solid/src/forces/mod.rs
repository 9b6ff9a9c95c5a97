//! Internal forces of the lattice spring model: stretching springs (eq. 13), bending units
//! (eqs. 14–17), dashpots (eq. 18) and the internal actuation moment (eqs. 32–34). Each
//! kernel adds into a force array and returns the energy it stores, where it has one.

mod bend;
mod dashpot;
mod moment;
mod stretch;

pub use bend::{add_bend_forces, bend_energy};
pub use dashpot::add_dashpot_forces;
pub use moment::add_moment_forces;
pub use stretch::{add_stretch_forces, stretch_energy};

#[inline]
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub(crate) fn add_to(f: &mut [f64; 3], v: [f64; 3], s: f64) {
    f[0] += v[0] * s;
    f[1] += v[1] * s;
    f[2] += v[2] * s;
}
