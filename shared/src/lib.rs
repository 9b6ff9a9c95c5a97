//! Everything the fluid, solid and coordinator crates must agree on and that holds no solver
//! physics: the swimmer spec (TOML, serde, validation, `--set` overrides), Sader's formula for
//! the frequency ratio, the wire protocol and the slave trait, and the exit codes of the
//! executables.
//!
//! See `docs/SPEC.md` for every spec key and `docs/method.md` for the equations.

pub mod exit;
pub mod files;
pub mod protocol;
pub mod sader;
pub mod slave;
pub mod spec;

pub use spec::{Spec, SpecError};

/// Cases per property of the hostile-input property tests (spec, protocol, checkpoints): 10⁵
/// in CI, or `FLEXSWIM_FUZZ_CASES` when set. One place, so every property test scales alike.
pub fn fuzz_cases() -> u32 {
    std::env::var("FLEXSWIM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100_000)
}
