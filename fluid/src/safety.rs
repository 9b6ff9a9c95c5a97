//! Safety checks: a memory estimate before any grid is allocated, and a scan for NaN or
//! Mach > 0.3 that stops the run with the step, level and node (METHOD.md §1).

use crate::error::FluidError;
use crate::field::Populations;
use crate::level::Level;
use crate::real::Real;
use rayon::prelude::*;

/// Largest Mach number u / c_s tolerated before the run is stopped.
pub const MACH_LIMIT: f64 = 0.3;

/// Memory the machine can give us, in bytes: `MemAvailable` from /proc/meminfo, or `None`
/// where that is not readable (then no limit is applied).
pub fn available_memory() -> Option<u128> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u128 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Refuses a grid of `dims` nodes whose storage would exceed `available` bytes (or 90 % of
/// what the machine reports when `available` is `None`).
pub fn check_memory<T: Real>(
    what: &str,
    dims: [usize; 3],
    available: Option<u128>,
) -> Result<u128, FluidError> {
    let need = Populations::<T>::bytes_for(dims);
    let avail = available.or_else(|| available_memory().map(|a| a / 10 * 9));
    if let Some(a) = avail {
        if need > a {
            return Err(FluidError::OutOfMemory {
                what: format!(
                    "{what}: {} × {} × {} nodes × 19 × {} B",
                    dims[0],
                    dims[1],
                    dims[2],
                    T::BYTES
                ),
                needed_gib: need as f64 / (1u128 << 30) as f64,
                available_gib: a as f64 / (1u128 << 30) as f64,
            });
        }
    }
    Ok(need)
}

/// Scans every node of `level` for NaN and Mach > [`MACH_LIMIT`]; the first offender (in
/// x-fastest order) is reported. Planes are scanned in parallel (a serial scan every 50 steps
/// cost as much as the refined run's own stepping); the lowest offending plane wins, so the
/// report does not depend on the thread count.
pub fn check_flow<T: Real>(level: &Level<T>, name: &str) -> Result<(), FluidError> {
    let [nx, ny, nz] = level.dims();
    let cs = (1.0f64 / 3.0).sqrt();
    let scan_plane = |z: usize| {
        for y in 0..ny {
            for x in 0..nx {
                let (rho, u) = level.node_moments([x as i64, y as i64, z as i64]);
                let speed = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
                if !rho.is_finite() || !speed.is_finite() {
                    return Some(([x, y, z], "NaN or infinite density/velocity".to_string()));
                }
                if speed / cs > MACH_LIMIT {
                    let what = format!("Mach number {:.3} > {MACH_LIMIT}", speed / cs);
                    return Some(([x, y, z], what));
                }
            }
        }
        None
    };
    let first = (0..nz).into_par_iter().find_map_first(scan_plane);
    match first {
        Some((cell, what)) => Err(FluidError::Unstable {
            step: level.steps(),
            level: name.to_string(),
            cell,
            what,
        }),
        None => Ok(()),
    }
}
