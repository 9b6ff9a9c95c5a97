//! `fluid bench`: memory bandwidth and solver MLUPS measured in the same run, and the
//! roofline fraction MLUPS / (bandwidth / (38 × bytes per population)) of issue 3 item 6.

use crate::level::Level;
use crate::real::Real;
use serde::Serialize;
use std::time::Instant;

/// Bytes the AA scheme moves per node update: each of the 19 populations read once and
/// written once (the halo fill/fold of odd steps is not counted; it is < 5 % at 128³).
pub fn bytes_per_update<T: Real>() -> usize {
    38 * T::BYTES
}

/// One timed case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// What was run.
    pub case: String,
    /// `f32` or `f64`.
    pub precision: String,
    /// Node counts.
    pub cells: [usize; 3],
    /// Steps timed.
    pub steps: u64,
    /// Million lattice (node) updates per second.
    pub mlups: f64,
    /// Bytes moved per node update by this scheme.
    pub bytes_per_cell_update: usize,
    /// MLUPS / (bandwidth / (38 × bytes per population)).
    pub roofline_fraction: f64,
}

/// MLUPS of `steps` stream-collide steps on a periodic box of `dims` nodes (a few warm-up
/// steps first, so page faults are not timed).
pub fn periodic_box<T: Real>(dims: [usize; 3], steps: u64) -> f64 {
    let mut lvl = Level::<T>::new(dims, 0.01, [0.0; 3]);
    lvl.init_equilibrium(|p| (0.0, [0.02 * ((p[1] as f64) * 0.1).sin(), 0.0, 0.0]));
    for _ in 0..2 {
        lvl.stream_collide();
    }
    let t = Instant::now();
    for _ in 0..steps {
        lvl.stream_collide();
    }
    let secs = t.elapsed().as_secs_f64();
    let cells = (dims[0] * dims[1] * dims[2]) as f64;
    cells * steps as f64 / secs / 1e6
}

/// Roofline fraction for `mlups` at `bandwidth` B/s with `bytes` per population.
pub fn roofline_fraction(mlups: f64, bandwidth: f64, bytes: usize) -> f64 {
    mlups * 1e6 / (bandwidth / (38.0 * bytes as f64))
}
