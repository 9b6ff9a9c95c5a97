//! Bending units, eqs. (14)–(17): U_b = k_b (cos θ_jik − cos θ_0) with θ_0 = π, on every
//! collinear triplet j–i–k. The forces are −∇U_b:
//! F_j = −k_b/(r_ij r_ik) (r_ik − cos θ (r_ik/r_ij) r_ij), F_k likewise, F_i = −(F_j + F_k).
//! (The seed's eq. 15 prints cos θ / r_ij² where the gradient has cos θ r_ik / r_ij; the
//! energy (14) decides.)

use super::{add, at};

/// Adds the bending forces of `units` (j, i, k) into `force`.
pub fn add_bend_forces(units: &[[u32; 3]], k: &[f64], pos: &[[f64; 3]], force: &mut [[f64; 3]]) {
    for (u, &kb) in units.iter().zip(k) {
        let (j, i, kk) = (u[0] as usize, u[1] as usize, u[2] as usize);
        let a = at(pos, j) - at(pos, i);
        let b = at(pos, kk) - at(pos, i);
        let la2 = a.norm_squared();
        let lb2 = b.norm_squared();
        let inv = 1.0 / (la2 * lb2).sqrt();
        let c = a.dot(&b) * inv;
        // ∂cos/∂r_j = b/(|a||b|) − cos a/|a|²,  ∂cos/∂r_k = a/(|a||b|) − cos b/|b|².
        let fj = b * (-kb * inv) + a * (kb * c / la2);
        let fk = a * (-kb * inv) + b * (kb * c / lb2);
        add(&mut force[j], fj);
        add(&mut force[kk], fk);
        add(&mut force[i], -fj);
        add(&mut force[i], -fk);
    }
}

/// Energy stored in the bending units, Σ k_b (1 + cos θ).
pub fn bend_energy(units: &[[u32; 3]], k: &[f64], pos: &[[f64; 3]]) -> f64 {
    let mut e = 0.0;
    for (u, &kb) in units.iter().zip(k) {
        let a = at(pos, u[0] as usize) - at(pos, u[1] as usize);
        let b = at(pos, u[2] as usize) - at(pos, u[1] as usize);
        e += kb * (1.0 + a.dot(&b) / (a.norm_squared() * b.norm_squared()).sqrt());
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The forces are −∇U to finite-difference accuracy on a bent, stretched triplet.
    #[test]
    fn forces_are_the_energy_gradient() {
        let units = [[0u32, 1, 2]];
        let k = [3.7];
        let pos = [[-1.1, 0.1, 0.3], [0.0, 0.0, 0.0], [0.9, -0.2, 0.5]];
        let mut f = [[0.0; 3]; 3];
        add_bend_forces(&units, &k, &pos, &mut f);
        let h = 1e-6;
        for n in 0..3 {
            for c in 0..3 {
                let mut p = pos;
                p[n][c] += h;
                let up = bend_energy(&units, &k, &p);
                p[n][c] -= 2.0 * h;
                let dn = bend_energy(&units, &k, &p);
                let g = -(up - dn) / (2.0 * h);
                assert!(
                    (g - f[n][c]).abs() < 1e-6,
                    "node {n} comp {c}: {g} vs {}",
                    f[n][c]
                );
            }
        }
    }
}
