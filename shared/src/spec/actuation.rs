//! `[actuation]`: how the plate is driven (docs/method.md §2.2.3–2.2.4, eq. 47).

use super::error::check;
use super::SpecError;
use serde::{Deserialize, Serialize};

/// The actuation pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActuationKind {
    /// Leading edge plunges as A(t) = A0 cos ωt.
    Plunge,
    /// Half-cosine down-stroke of τ1 and up-stroke of τ2 (eq. 47), v1/v2 = τ2/τ1.
    AsymmetricPlunge,
    /// Plunge plus rotation α(t) = α0 cos(ωt + ψ) of the leading edge about the x axis.
    PlungeRotate,
    /// Internal moment M(t) = M0 sin ωt on the active section 0 <= x < d (eqs. 32–34).
    InternalMoment,
    /// No actuation (the leading edge is still clamped or held as `leading_edge` says).
    None,
}

/// What the leading edge does in x.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LeadingEdge {
    /// Free in x: the plate swims.
    Free,
    /// Held in x (tethered).
    Held,
}

/// `[actuation]` keys; times in fluid steps, lengths in fine lattice units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuationSpec {
    /// The pattern.
    pub kind: ActuationKind,
    /// Stroke period τ; ω = 2π/τ.
    pub period: f64,
    /// Plunge amplitude A0.
    pub amplitude: f64,
    /// Leading edge free or held in x.
    pub leading_edge: LeadingEdge,
    /// v1/v2 = τ2/τ1 of the asymmetric plunge (1 to 10).
    pub velocity_ratio: f64,
    /// Rotation amplitude α0 in radians.
    pub rotation_amplitude: f64,
    /// Rotation phase ψ in radians.
    pub rotation_phase: f64,
    /// Reduced moment amplitude M0' = M0 / (ρ_s b̄ U0² w L).
    pub moment_amplitude: f64,
    /// Active fraction d / L of an internally actuated plate.
    pub active_fraction: f64,
}

impl Default for ActuationSpec {
    fn default() -> Self {
        ActuationSpec {
            kind: ActuationKind::Plunge,
            period: 2000.0,
            amplitude: 5.0,
            leading_edge: LeadingEdge::Free,
            velocity_ratio: 1.0,
            rotation_amplitude: 0.0,
            rotation_phase: 0.0,
            moment_amplitude: 0.176,
            active_fraction: 1.0,
        }
    }
}

impl ActuationSpec {
    /// Checks each key on its own.
    pub fn validate(&self) -> Result<(), SpecError> {
        check::positive("actuation.period", self.period)?;
        check::non_negative("actuation.amplitude", self.amplitude)?;
        check::at_least("actuation.velocity_ratio", self.velocity_ratio, 1.0)?;
        check::finite("actuation.rotation_amplitude", self.rotation_amplitude)?;
        check::finite("actuation.rotation_phase", self.rotation_phase)?;
        check::finite("actuation.moment_amplitude", self.moment_amplitude)?;
        check::in_left_open("actuation.active_fraction", self.active_fraction, 0.0, 1.0)?;
        Ok(())
    }

    /// Driving angular frequency ω = 2π / τ.
    pub fn omega(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.period
    }
}
