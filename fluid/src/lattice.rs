//! The D3Q19 velocity set: velocities c_i (eq. 1), weights a_i (eq. 10), opposite directions
//! and c_s² = 1/3. One ordering for the whole crate: rest, the six axis directions in ± pairs,
//! then the twelve face diagonals in ± pairs, so the opposite of `i ≥ 1` is its pair partner.

/// Number of discrete velocities.
pub const Q: usize = 19;

/// Lattice speed of sound squared, c_s² = Δx²/(3 Δt²) (§2.1.1).
pub const CS2: f64 = 1.0 / 3.0;

/// Discrete velocities c_i (eq. 1).
pub const C: [[i32; 3]; Q] = [
    [0, 0, 0],
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
    [1, 1, 0],
    [-1, -1, 0],
    [1, -1, 0],
    [-1, 1, 0],
    [1, 0, 1],
    [-1, 0, -1],
    [1, 0, -1],
    [-1, 0, 1],
    [0, 1, 1],
    [0, -1, -1],
    [0, 1, -1],
    [0, -1, 1],
];

/// Weights a_i (eq. 10): 1/3 at rest, 1/18 on axes, 1/36 on diagonals.
pub const W: [f64; Q] = [
    1.0 / 3.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
];

/// Index of the opposite velocity, c_opp(i) = −c_i.
pub const fn opposite(i: usize) -> usize {
    if i == 0 {
        0
    } else if i % 2 == 1 {
        i + 1
    } else {
        i - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_and_moments_are_isotropic() {
        let sum: f64 = W.iter().sum();
        assert!((sum - 1.0).abs() < 1e-15);
        let cf = |i: usize, a: usize| f64::from(C[i][a]);
        for a in 0..3 {
            let m1: f64 = W.iter().enumerate().map(|(i, w)| w * cf(i, a)).sum();
            assert!(m1.abs() < 1e-15);
            for b in 0..3 {
                let m2: f64 = W
                    .iter()
                    .enumerate()
                    .map(|(i, w)| w * cf(i, a) * cf(i, b))
                    .sum();
                let want = if a == b { CS2 } else { 0.0 };
                assert!((m2 - want).abs() < 1e-15, "{a}{b}");
            }
        }
        for (i, c) in C.iter().enumerate() {
            let o = opposite(i);
            assert_eq!(opposite(o), i);
            assert_eq!(C[o], c.map(|v| -v));
        }
    }
}
