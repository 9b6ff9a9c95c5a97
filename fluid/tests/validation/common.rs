//! Helpers shared by the integration tests.

use fluid::real::Stored;
use fluid::solver::{LevelConfig, SurfaceSolver};

/// Least-squares slope of `y` against `x`.
pub fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// The surface `nodes` moved by `dx` along x (the translating plates of the Galilean and
/// immersed-boundary tests).
pub fn shifted_x(nodes: &[[f64; 3]], dx: f64) -> Vec<[f64; 3]> {
    nodes.iter().map(|p| [p[0] + dx, p[1], p[2]]).collect()
}

/// A one-level solver for a body at rest in a uniform stream: no body force, the default
/// memory limit, the fluid started at `free_stream` (the set-up of the sphere, refinement,
/// contract and Galilean tests).
pub fn solver_in_stream<T: Stored>(
    dims: [usize; 3],
    origin: [f64; 3],
    viscosity: f64,
    free_stream: [f64; 3],
    triangles: Vec<[u32; 3]>,
    nodes: usize,
) -> SurfaceSolver<T> {
    let config = LevelConfig {
        dims,
        viscosity,
        force: [0.0; 3],
        free_stream,
        origin,
        memory_limit: None,
    };
    SurfaceSolver::<T>::with_config(&config, triangles, nodes).unwrap()
}
