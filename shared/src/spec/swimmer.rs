//! `[swimmer]`: the plate's shape, size, lattice, mass and stiffness (docs/method.md §2.2).

use super::error::check;
use super::SpecError;
use serde::{Deserialize, Serialize};

/// Plan-form of the plate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// Width w = L / AR.
    Rectangle,
    /// Leading-edge width w_l = L / AR, trailing-edge width w_t = w_l / w_R.
    Trapezoid,
}

/// `[swimmer]` keys. Lengths are in fine-grid lattice units (Δx = 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SwimmerSpec {
    /// Plan-form.
    pub shape: Shape,
    /// Chord length L along x.
    pub length: f64,
    /// AR = L / w (L / w_l for a trapezoid).
    pub aspect_ratio: f64,
    /// w_R = w_l / w_t; 1 for a rectangle.
    pub width_ratio: f64,
    /// LSM node spacing Δs.
    pub node_spacing: f64,
    /// Thickness taper a = b_l / b_t (>= 1).
    pub taper_ratio: f64,
    /// Mass ratio T = ρ L / (ρ_s b̄); give this or `areal_density`.
    pub mass_ratio: Option<f64>,
    /// Mean areal density σ̄ = ρ_s b̄; give this or `mass_ratio`.
    pub areal_density: Option<f64>,
    /// φ = ω / ω_1f (Sader, docs/method.md eq. 43); give this or `bending_rigidity`.
    pub frequency_ratio: Option<f64>,
    /// EI_ref of a uniform plate of the mean thickness; give this or `frequency_ratio`.
    pub bending_rigidity: Option<f64>,
    /// Stretching spring constant k_s; when absent the solid picks a nearly inextensible
    /// value inside the Verlet stability bound.
    pub stretch_stiffness: Option<f64>,
    /// Dashpot coefficient α of eq. (18), in units of the critical value (see docs/SPEC.md).
    pub dashpot: f64,
}

impl Default for SwimmerSpec {
    fn default() -> Self {
        SwimmerSpec {
            shape: Shape::Rectangle,
            length: 50.0,
            aspect_ratio: 2.5,
            width_ratio: 1.0,
            node_spacing: 2.325,
            taper_ratio: 1.0,
            mass_ratio: None,
            areal_density: None,
            frequency_ratio: None,
            bending_rigidity: None,
            stretch_stiffness: None,
            dashpot: 0.01,
        }
    }
}

impl SwimmerSpec {
    /// Checks each key on its own (cross-section checks live in [`super::Spec::validate`]).
    pub fn validate(&self) -> Result<(), SpecError> {
        check::positive("swimmer.length", self.length)?;
        check::positive("swimmer.aspect_ratio", self.aspect_ratio)?;
        check::positive("swimmer.width_ratio", self.width_ratio)?;
        if self.shape == Shape::Rectangle && self.width_ratio != 1.0 {
            return Err(SpecError::invalid(
                "swimmer.width_ratio",
                format!(
                    "a rectangle has width_ratio = 1, got {} (use shape = \"trapezoid\")",
                    self.width_ratio
                ),
            ));
        }
        check::positive("swimmer.node_spacing", self.node_spacing)?;
        if self.node_spacing > self.length / 2.0 {
            return Err(SpecError::invalid(
                "swimmer.node_spacing",
                format!(
                    "must be at most length / 2 = {} so the plate has 3 node columns, got {}",
                    self.length / 2.0,
                    self.node_spacing
                ),
            ));
        }
        check::at_least("swimmer.taper_ratio", self.taper_ratio, 1.0)?;
        match (self.mass_ratio, self.areal_density) {
            (Some(t), None) => check::positive("swimmer.mass_ratio", t)?,
            (None, Some(s)) => check::positive("swimmer.areal_density", s)?,
            _ => {
                return Err(SpecError::invalid(
                    "swimmer.mass_ratio",
                    "give exactly one of swimmer.mass_ratio and swimmer.areal_density",
                ))
            }
        }
        match (self.frequency_ratio, self.bending_rigidity) {
            (Some(phi), None) => check::positive("swimmer.frequency_ratio", phi)?,
            (None, Some(ei)) => check::positive("swimmer.bending_rigidity", ei)?,
            _ => {
                return Err(SpecError::invalid(
                    "swimmer.frequency_ratio",
                    "give exactly one of swimmer.frequency_ratio and swimmer.bending_rigidity",
                ))
            }
        }
        if let Some(ks) = self.stretch_stiffness {
            check::positive("swimmer.stretch_stiffness", ks)?;
        }
        check::non_negative("swimmer.dashpot", self.dashpot)?;
        Ok(())
    }

    /// Mean areal density σ̄ = ρ_s b̄ for fluid density `rho` (σ̄ = ρ L / T).
    pub fn mean_areal_density(&self, rho: f64) -> f64 {
        match (self.mass_ratio, self.areal_density) {
            (_, Some(s)) => s,
            (Some(t), None) => rho * self.length / t,
            (None, None) => f64::NAN,
        }
    }

    /// Leading-edge width w_l = L / AR (the width of a rectangle).
    pub fn leading_width(&self) -> f64 {
        self.length / self.aspect_ratio
    }

    /// Trailing-edge width w_t = w_l / w_R.
    pub fn trailing_width(&self) -> f64 {
        self.leading_width() / self.width_ratio
    }
}
