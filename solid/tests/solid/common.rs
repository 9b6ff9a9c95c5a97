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

/// A deterministic, non-trivial state of a released plate: bent, twisted, moving (the
/// massless ghost nodes at rest).
pub(crate) fn set_free_moving_state(p: &mut Plate) {
    let l = p.lattice();
    let (pos, vel): (Vec<_>, Vec<_>) = l
        .rest
        .iter()
        .zip(&l.plate_node)
        .map(|(r, &node)| {
            if node {
                (
                    [r[0], r[1], 0.002 * r[0] * r[0] + 0.01 * r[0] * r[1]],
                    [0.01 * (r[1] * 0.3).sin(), 0.003, 0.02 * (r[0] * 0.2).cos()],
                )
            } else {
                (*r, [0.0; 3])
            }
        })
        .unzip();
    p.set_positions_velocities(&pos, &vel);
}

/// Linear and angular momentum (about the origin) of the plate's nodes.
pub(crate) fn momenta(p: &Plate) -> ([f64; 3], [f64; 3]) {
    let mut lin = [0.0; 3];
    let mut ang = [0.0; 3];
    for ((&m, r), u) in p
        .lattice()
        .mass
        .iter()
        .zip(p.positions())
        .zip(p.velocities())
    {
        for c in 0..3 {
            lin[c] += m * u[c];
        }
        ang[0] += m * (r[1] * u[2] - r[2] * u[1]);
        ang[1] += m * (r[2] * u[0] - r[0] * u[2]);
        ang[2] += m * (r[0] * u[1] - r[1] * u[0]);
    }
    (lin, ang)
}
