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
}

impl Default for RunSpec {
    fn default() -> Self {
        RunSpec {
            periods: 50.0,
            substeps: 8,
            output_interval: 10,
            field_interval: 0,
        }
    }
}

impl RunSpec {
    /// Checks each key on its own.
    pub fn validate(&self) -> Result<(), SpecError> {
        check::positive("run.periods", self.periods)?;
        if self.substeps == 0 {
            return Err(SpecError::invalid("run.substeps", "must be >= 1, got 0"));
        }
        if self.output_interval == 0 {
            return Err(SpecError::invalid(
                "run.output_interval",
                "must be >= 1, got 0",
            ));
        }
        Ok(())
    }

    /// The solid time step Δt_s = 1 / substeps in fluid time units.
    pub fn solid_time_step(&self) -> f64 {
        1.0 / f64::from(self.substeps)
    }
}
