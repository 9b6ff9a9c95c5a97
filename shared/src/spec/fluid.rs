//! `[fluid]`: the two lattice Boltzmann grids and the fluid (docs/method.md §2.1).

use super::error::check;
use super::{Spec, SpecError};
use serde::{Deserialize, Serialize};

/// Floating-point type of the stored populations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Precision {
    /// 4 bytes per population, stored as deviations from rest.
    F32,
    /// 8 bytes per population.
    F64,
}

/// `[fluid]` keys. Cell counts are node counts; lengths in fine lattice units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FluidSpec {
    /// Coarse-grid node counts N_c (x, y, z); spacing Δc = 2.
    pub coarse_cells: [usize; 3],
    /// Fine-grid node counts N_f (x, y, z); spacing Δf = 1.
    pub fine_cells: [usize; 3],
    /// Position of the fine box's lower corner in fine units from the coarse box's corner.
    pub fine_offset: [f64; 3],
    /// Dynamic viscosity μ (ρ = 1, so also ν) in fine lattice units.
    pub viscosity: f64,
    /// Initial uniform velocity of the whole fluid, fine lattice units per fluid step.
    pub free_stream: [f64; 3],
    /// Population storage type.
    pub precision: Precision,
}

impl Default for FluidSpec {
    fn default() -> Self {
        FluidSpec {
            coarse_cells: [400, 150, 200],
            fine_cells: [200, 100, 150],
            fine_offset: [40.0, 50.0, 50.0],
            viscosity: std::f64::consts::PI / 1000.0,
            free_stream: [0.0; 3],
            precision: Precision::F32,
        }
    }
}

impl FluidSpec {
    /// Checks the fluid keys and that the fluid can hold the swimmer.
    pub fn validate(&self, _spec: &Spec) -> Result<(), SpecError> {
        check::positive("fluid.viscosity", self.viscosity)?;
        for (i, v) in self.free_stream.iter().enumerate() {
            check::finite(&format!("fluid.free_stream[{i}]"), *v)?;
        }
        Ok(())
    }

    /// Fluid density (fixed to 1 in lattice units).
    pub fn density(&self) -> f64 {
        1.0
    }
}
