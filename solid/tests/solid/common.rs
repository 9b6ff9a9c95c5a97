//! Helpers shared by the topic files: specs and plates from `--set` overrides, the taper profile.

use shared::Spec;
use solid::Plate;

/// λ1 of the clamped–free beam.
pub(crate) const LAMBDA1: f64 = 1.875_104_068_711_961;

pub(crate) fn spec(sets: &[&str]) -> Spec {
    let s: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Spec::from_overrides(&s).unwrap()
}

pub(crate) fn plate(sets: &[&str]) -> Plate {
    Plate::from_spec(&spec(sets)).unwrap()
}

/// b(x)/b̄ of eq. (28) at s = x/L.
pub(crate) fn beta(a: f64, s: f64) -> f64 {
    2.0 / (a + 1.0) * (a - (a - 1.0) * s)
}

/// Mean of β³ over 0 ≤ s ≤ 1.
pub(crate) fn mean_beta3(a: f64) -> f64 {
    let n = 20_000;
    (0..n)
        .map(|k| beta(a, (k as f64 + 0.5) / n as f64).powi(3))
        .sum::<f64>()
        / n as f64
}
