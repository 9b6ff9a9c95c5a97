//! The one error type of spec loading and validation. Every message names the file or the
//! dotted key that is wrong and why, e.g. `swimmer.aspect_ratio: must be > 0, got -1`.

use std::path::PathBuf;

/// Why a spec could not be loaded or is not acceptable.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// The spec file could not be read.
    #[error("{path}: cannot read spec file: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The file is not valid TOML.
    #[error("{origin}: not valid TOML: {message}")]
    Syntax { origin: String, message: String },
    /// A key is unknown, missing or of the wrong type.
    #[error("{origin}: {key}: {message}")]
    Shape {
        origin: String,
        key: String,
        message: String,
    },
    /// A `--set key=value` argument is malformed.
    #[error("--set {arg}: {reason}")]
    Override { arg: String, reason: String },
    /// A value has the right type but is not acceptable.
    #[error("{key}: {reason}")]
    Invalid { key: String, reason: String },
}

impl SpecError {
    /// Shorthand for [`SpecError::Invalid`].
    pub fn invalid(key: impl Into<String>, reason: impl Into<String>) -> Self {
        SpecError::Invalid {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// Checks shared by every section: each returns an `Invalid` error naming `key`.
pub mod check {
    use super::SpecError;

    /// `value` must be a finite number.
    pub fn finite(key: &str, value: f64) -> Result<(), SpecError> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(SpecError::invalid(
                key,
                format!("must be a finite number, got {value}"),
            ))
        }
    }

    /// `value` must be finite and `> 0`.
    pub fn positive(key: &str, value: f64) -> Result<(), SpecError> {
        finite(key, value)?;
        if value > 0.0 {
            Ok(())
        } else {
            Err(SpecError::invalid(key, format!("must be > 0, got {value}")))
        }
    }

    /// `value` must be finite and `>= 0`.
    pub fn non_negative(key: &str, value: f64) -> Result<(), SpecError> {
        finite(key, value)?;
        if value >= 0.0 {
            Ok(())
        } else {
            Err(SpecError::invalid(
                key,
                format!("must be >= 0, got {value}"),
            ))
        }
    }

    /// `value` must be finite and `>= min`.
    pub fn at_least(key: &str, value: f64, min: f64) -> Result<(), SpecError> {
        finite(key, value)?;
        if value >= min {
            Ok(())
        } else {
            Err(SpecError::invalid(
                key,
                format!("must be >= {min}, got {value}"),
            ))
        }
    }

    /// `value` must be finite and in the half-open range `lo < value <= hi`.
    pub fn in_left_open(key: &str, value: f64, lo: f64, hi: f64) -> Result<(), SpecError> {
        finite(key, value)?;
        if value > lo && value <= hi {
            Ok(())
        } else {
            Err(SpecError::invalid(
                key,
                format!("must satisfy {lo} < value <= {hi}, got {value}"),
            ))
        }
    }
}
