//! The solid library's error type: every message names the field, file or node at fault.

use crate::lattice::LatticeError;
use shared::SpecError;

/// Why the solid could not do what was asked.
#[derive(Debug, thiserror::Error)]
pub enum SolidError {
    /// The spec is not acceptable.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// The lattice could not be built.
    #[error(transparent)]
    Lattice(#[from] LatticeError),
    /// An array has the wrong number of nodes.
    #[error("expected one value per node ({expected} nodes), got {got}")]
    NodeCount { expected: usize, got: usize },
    /// A value is NaN or infinite.
    #[error("{what} is not a finite number")]
    NotFinite { what: String },
    /// A loads file is malformed.
    #[error("{path}: {reason}")]
    Loads { path: String, reason: String },
    /// Static relaxation did not converge.
    #[error("static solve did not converge: residual {residual:e} after {iterations} substeps (tolerance {tolerance:e})")]
    NoConvergence {
        residual: f64,
        iterations: u64,
        tolerance: f64,
    },
    /// The plate blew up (NaN positions).
    #[error("the plate state became non-finite at substep {substep} (node {node}); lower run.substeps' Δt_s or the stiffness")]
    Unstable { substep: u64, node: usize },
}

impl shared::exit::Classified for SolidError {
    /// What the caller gave (spec, lattice, loads, arrays); not the solve's own failures.
    fn is_bad_input(&self) -> bool {
        !matches!(
            self,
            SolidError::NoConvergence { .. } | SolidError::Unstable { .. }
        )
    }
}
