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

/// Nodes of the surface-holding level within this distance of an unstable node are named in
/// its error ([`near_surface`]).
pub const NEAR_SURFACE: f64 = 3.0;

/// Adds to an unstable-flow error on the level that holds the surface the surface node nearest
/// to the offending node, when it is within [`NEAR_SURFACE`] units (`surface`: the nodes in
/// that level's node coordinates). A fast node next to a plate is, in the cases seen, a
/// grid-scale plate mode fed by the explicit exchange (docs/method.md eq. 60), so the error
/// says which key damps it. Other errors pass unchanged.
pub fn near_surface(err: FluidError, surface: &[[f64; 3]]) -> FluidError {
    let FluidError::Unstable {
        step,
        level,
        cell,
        what,
    } = err
    else {
        return err;
    };
    let c = cell.map(|v| v as f64);
    let nearest = surface
        .iter()
        .map(|p| ((0..3).map(|a| (p[a] - c[a]).powi(2)).sum::<f64>()).sqrt())
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let what = match nearest {
        Some((k, d)) if d <= NEAR_SURFACE => format!(
            "{what}, {d:.1} units from surface node {k}: a fast plate mode there (a light \
             plate, or a fine plate lattice) is damped by swimmer.bending_damping (docs/SPEC.md)"
        ),
        _ => what,
    };
    FluidError::Unstable {
        step,
        level,
        cell,
        what,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mach_stop(cell: [usize; 3]) -> FluidError {
        FluidError::Unstable {
            step: 7,
            level: "fine".into(),
            cell,
            what: "Mach number 0.310 > 0.3".into(),
        }
    }

    #[test]
    fn an_unstable_node_next_to_the_surface_names_the_nearest_surface_node() {
        let surface = [[0.0, 0.0, 0.0], [10.2, 5.0, 7.6], [12.0, 5.0, 7.0]];
        let e = near_surface(mach_stop([10, 5, 7]), &surface).to_string();
        assert!(
            e.contains("node (10, 5, 7): Mach number 0.310 > 0.3"),
            "{e}"
        );
        // |(0.2, 0, 0.6)| = 0.63.
        assert!(e.contains("0.6 units from surface node 1"), "{e}");
        assert!(e.contains("swimmer.bending_damping"), "{e}");
        let far = near_surface(mach_stop([30, 5, 7]), &surface).to_string();
        assert!(far.ends_with("Mach number 0.310 > 0.3"), "{far}");
        let other = near_surface(FluidError::Device("lost".into()), &surface).to_string();
        assert_eq!(other, "lost");
    }
}
