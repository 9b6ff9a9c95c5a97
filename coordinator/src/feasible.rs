//! Values a run cannot survive, refused before anything starts (exit 2, naming the key),
//! beyond what the spec's own validation can know: the cost of the solid's substeps against
//! the slave timeout, and the memory the run's samples will take.
//!
//! (The viscosity against the case's Mach number is checked by the spec itself,
//! `shared::spec::MAX_GRID_REYNOLDS`, since the fluid executable needs it too.)

use crate::launch::Slaves;
use crate::swimmer::NCOL;
use shared::Spec;
use std::time::Instant;

/// Substeps timed to estimate the cost of one (after as many to warm up).
const TIMED_SUBSTEPS: u32 = 64;

/// Whether the solid side is this project's lattice spring plate, whose cost can be measured
/// here: in-process, or the `solid slave` executable (default or given, without `--model`).
fn solid_is_the_plate(slaves: &Slaves) -> bool {
    match slaves {
        Slaves::InProcessSolvers { solid } => *solid == crate::solvers::SolidModel::Plate,
        Slaves::Processes { solid, .. } => {
            let named_solid = solid
                .program
                .file_name()
                .is_some_and(|n| n.to_string_lossy().ends_with("solid"));
            named_solid
                && solid.args.first().is_some_and(|a| a == "slave")
                && !solid.args.iter().any(|a| a.starts_with("--model"))
        }
        _ => false,
    }
}

/// Refuses `run.substeps` when one fluid step's worth of plate substeps would take longer than
/// the slave timeout (the coordinator would declare the solid hung on its first step, after
/// minutes without output). The cost of one substep is measured on the spec's plate.
pub fn check_substeps(spec: &Spec, slaves: &Slaves, timeout_s: f64) -> Result<(), String> {
    if !solid_is_the_plate(slaves) {
        return Ok(());
    }
    // A plate the spec cannot build is reported by the solid itself, with its own message.
    let Ok(mut plate) = solid::pipeline::Plate::from_spec(spec) else {
        return Ok(());
    };
    let n = TIMED_SUBSTEPS.min(spec.run.substeps);
    for _ in 0..n {
        plate.substep();
    }
    let started = Instant::now();
    for _ in 0..n {
        plate.substep();
    }
    let per_substep = started.elapsed().as_secs_f64() / f64::from(n);
    let per_step = per_substep * f64::from(spec.run.substeps);
    if per_step > timeout_s {
        return Err(format!(
            "run.substeps: {} substeps of this plate ({:.2} µs each, measured) make one fluid \
             step take about {}, longer than the slave timeout of {} (--timeout): the solid \
             would be declared hung on its first step; use fewer substeps (the plate's stable \
             step needs far fewer, `solid bench` and docs/SPEC.md) or a longer --timeout",
            spec.run.substeps,
            per_substep * 1e6,
            crate::progress::human_duration(per_step),
            crate::progress::human_duration(timeout_s),
        ));
    }
    Ok(())
}

/// Bytes the coordinator holds per fluid step: one time-series row (step + [`NCOL`] values),
/// about three times over while a checkpoint is encoded (the samples, their copy in the
/// checkpoint, the encoded bytes).
pub const BYTES_PER_STEP: f64 = 3.0 * 8.0 * (NCOL as f64 + 1.0);

/// Memory available to new allocations, from `/proc/meminfo` (`None` where unknown).
fn available_bytes() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// Refuses a run whose samples alone would not fit in memory (`run.periods` × τ steps).
pub fn check_length(spec: &Spec) -> Result<(), String> {
    let steps = crate::app::total_steps(spec) as f64;
    let need = steps * BYTES_PER_STEP;
    match available_bytes() {
        Some(have) if need > have => Err(format!(
            "run.periods: {} periods of {} steps are {steps:.3e} fluid steps, whose samples \
             would take {:.1} GiB of memory in the coordinator, more than the {:.1} GiB \
             available: run fewer periods",
            spec.run.periods,
            spec.actuation.period,
            need / f64::from(1u32 << 30),
            have / f64::from(1u32 << 30),
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::supervise::SlaveCommand;
    use shared::slave::Role;

    fn plate_processes() -> Slaves {
        Slaves::Processes {
            fluid: SlaveCommand::default_for(Role::Fluid),
            solid: SlaveCommand::default_for(Role::Solid),
        }
    }

    /// The case: 10⁸ substeps hung for minutes; now refused, naming the key, while the
    /// default substeps pass and a solid whose cost is unknown is not second-guessed.
    #[test]
    fn endless_substeps_are_refused() {
        let spec = Spec::from_overrides(&["run.substeps=100000000".into()]).unwrap();
        let err = check_substeps(&spec, &plate_processes(), 120.0).unwrap_err();
        assert!(err.starts_with("run.substeps: 100000000 substeps"), "{err}");
        assert!(err.contains("--timeout"), "{err}");
        let fine = Spec::from_overrides(&[]).unwrap();
        check_substeps(&fine, &plate_processes(), 120.0).unwrap();
        let rigid = Slaves::Processes {
            fluid: SlaveCommand::default_for(Role::Fluid),
            solid: SlaveCommand::parse(Role::Solid, "solid slave --model rigid").unwrap(),
        };
        check_substeps(&spec, &rigid, 120.0).unwrap();
        check_substeps(&spec, &Slaves::InProcessTestDoubles, 120.0).unwrap();
    }

    #[test]
    fn a_run_longer_than_memory_is_refused() {
        let spec = Spec::from_overrides(&["run.periods=1e12".into()]).unwrap();
        let err = check_length(&spec).unwrap_err();
        assert!(
            err.starts_with("run.periods: 1000000000000 periods"),
            "{err}"
        );
        check_length(&Spec::from_overrides(&[]).unwrap()).unwrap();
    }
}
