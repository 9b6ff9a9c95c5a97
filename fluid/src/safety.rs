//! Safety checks: a memory estimate before any grid is allocated, and a scan for NaN or
//! Mach > 0.3 that stops the run with the step, level and node (docs/method.md §1).

use crate::error::FluidError;
use crate::field::Populations;
use crate::level::Level;
use crate::moments::{FieldStats, Region, Unstable};
use crate::real::Stored;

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
pub fn check_memory<T: Stored>(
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

/// Scans the nodes of `level` in `region` for NaN and Mach > [`MACH_LIMIT`]; the first offender
/// (in x-fastest order) is reported. One parallel row sweep ([`Level::field_stats`]; a serial
/// node-by-node scan every 50 steps had cost as much as the refined run's own stepping).
pub fn check_flow<T: Stored>(
    level: &Level<T>,
    name: &str,
    region: Region,
) -> Result<(), FluidError> {
    report_unstable(&level.field_stats(region), level.steps(), name)
}

/// The error for a sweep's first unstable node (none: `Ok`), on level `name` at `step`.
pub fn report_unstable(stats: &FieldStats, step: u64, name: &str) -> Result<(), FluidError> {
    match &stats.first_unstable {
        Some((cell, why)) => Err(FluidError::Unstable {
            step,
            level: name.to_string(),
            cell: *cell,
            what: match why {
                Unstable::NotFinite => "NaN or infinite density/velocity".to_string(),
                Unstable::Mach(m) => format!("Mach number {m:.3} > {MACH_LIMIT}"),
            },
        }),
        None => Ok(()),
    }
}
