//! The fluid library's error type: every message names the field, the count or the place.

/// Why the fluid solver could not be built or could not go on.
#[derive(Debug, thiserror::Error)]
pub enum FluidError {
    /// The grid would not fit in memory.
    #[error("fluid grid needs an estimated {needed_gib:.2} GiB ({what}), but only {available_gib:.2} GiB are available")]
    OutOfMemory {
        /// What was being allocated.
        what: String,
        /// Estimated need, GiB.
        needed_gib: f64,
        /// Available, GiB.
        available_gib: f64,
    },
    /// An input has the wrong size or content.
    #[error("{field}: {reason}")]
    Input {
        /// The argument or spec key.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The flow became NaN or too fast.
    #[error("fluid unstable at step {step}, level {level}, node ({}, {}, {}): {what}", cell[0], cell[1], cell[2])]
    Unstable {
        /// Fluid step at which it was detected.
        step: u64,
        /// Grid level (`fine` or `coarse`).
        level: String,
        /// Node (x, y, z) on that level.
        cell: [usize; 3],
        /// NaN or Mach number found.
        what: String,
    },
    /// The device holding the level (the GPU backend) failed.
    #[error("{0}")]
    Device(String),
    /// A part of the method this build does not provide.
    #[error("{0}")]
    Unsupported(String),
}

impl FluidError {
    /// Shorthand for [`FluidError::Input`].
    pub fn input(field: impl Into<String>, reason: impl Into<String>) -> Self {
        FluidError::Input {
            field: field.into(),
            reason: reason.into(),
        }
    }
}
