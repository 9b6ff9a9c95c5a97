//! `[run]`: run length, fluid/solid subcycling and output intervals.

use super::error::check;
use super::SpecError;
use serde::{Deserialize, Serialize};

/// `[run]` keys.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunSpec {
    /// Number of stroke periods to simulate.
    pub periods: f64,
    /// Solid substeps per fluid step; Δt_s = 1 / substeps (0.125 for the default 8).
    pub substeps: u32,
    /// Fluid steps between time-series / recording samples.
    pub output_interval: u64,
    /// Fluid steps between VTK field snapshots; 0 writes none.
    pub field_interval: u64,
    /// Fluid steps between the fluid's whole-field diagnostics (fluid momentum, largest Mach
    /// number), rounded up to whole output intervals ([`RunSpec::diagnostics_every`]).
    pub diagnostics_interval: u64,
}

impl Default for RunSpec {
    fn default() -> Self {
        RunSpec {
            periods: 50.0,
            substeps: 8,
            output_interval: 10,
            field_interval: 0,
            diagnostics_interval: 50,
        }
    }
}

impl RunSpec {
    /// Checks each key on its own.
    pub fn validate(&self) -> Result<(), SpecError> {
        check::positive("run.periods", self.periods)?;
        check::at_least("run.substeps", f64::from(self.substeps), 1.0)?;
        check::at_least("run.output_interval", self.output_interval as f64, 1.0)?;
        check::at_least(
            "run.diagnostics_interval",
            self.diagnostics_interval as f64,
            1.0,
        )?;
        Ok(())
    }

    /// Fluid steps between whole-field diagnostic sweeps: `diagnostics_interval` rounded up to
    /// a multiple of `output_interval`, so that every sweep falls on a sampled step. A sweep
    /// reads every population once and costs about as much as a stream-collide step
    /// (docs/method.md, "The field diagnostics every 50 steps"), so it is not done every sample.
    pub fn diagnostics_every(&self) -> u64 {
        let o = self.output_interval.max(1);
        self.diagnostics_interval.max(1).div_ceil(o) * o
    }

    /// The solid time step Δt_s = 1 / substeps in fluid time units.
    pub fn solid_time_step(&self) -> f64 {
        1.0 / f64::from(self.substeps)
    }
}

#[cfg(test)]
mod tests {
    use crate::Spec;

    fn run(sets: &[&str]) -> Result<Spec, String> {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Spec::from_overrides(&sets).map_err(|e| e.to_string())
    }

    /// The sweep falls on a sampled step: the interval is rounded up to whole output intervals.
    #[test]
    fn diagnostics_sweep_falls_on_sampled_steps() {
        let every = |d: u64, o: u64| {
            run(&[
                &format!("run.diagnostics_interval={d}"),
                &format!("run.output_interval={o}"),
            ])
            .unwrap()
            .run
            .diagnostics_every()
        };
        assert_eq!(every(50, 10), 50);
        assert_eq!(every(50, 3), 51);
        assert_eq!(every(1, 1), 1);
        assert_eq!(every(1, 7), 7);
        assert_eq!(every(10, 20), 20);
        assert_eq!(run(&[]).unwrap().run.diagnostics_every(), 50);
    }

    #[test]
    fn zero_intervals_are_named() {
        for key in ["run.output_interval", "run.diagnostics_interval"] {
            let e = run(&[&format!("{key}=0")]).unwrap_err();
            assert!(e.contains(key) && e.contains(">= 1"), "{e}");
        }
    }
}
