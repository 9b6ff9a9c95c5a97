//! Regularized two-relaxation-time collision (seed eqs. 6–9) with a Guo-type body force, on
//! populations stored as deviations g_i = f_i − a_i (ρ0 = 1).
//!
//! Post-collision populations are rebuilt from ρ, j and a relaxed non-equilibrium flux (eq. 6):
//! f_i* = a_i [ρ + j*·c_i/c_s² + (ρuu + Π*_neq) : (c_i c_i − c_s² I)/(2 c_s⁴)], with
//! Π*_neq = (1+λ) Π̄_neq + ⅓ (1+λ_ν)(Π_neq : I) I (eq. 7), λ = −1/(μ/(ρ c_s² Δt) + ½) (eq. 8)
//! and λ_ν = −1 (eq. 9), so the trace of Π_neq is removed entirely.
//!
//! Body force F (force density, lattice units) enters second-order accurately as in Guo et al.
//! (2002), written in moment space: u = (j + F/2)/ρ, the non-equilibrium flux is measured as
//! Q = Π − Π_eq(u) + ½(uF + Fu) before relaxation and ½(uF + Fu) is added back after, and the
//! post-collision momentum is j* = ρu + F/2. With F = 0 this is exactly eqs. 6–7.

use crate::lattice::CS2;
use crate::real::Real;

/// Relaxation parameters and body force of one grid level.
#[derive(Debug, Clone, Copy)]
pub struct Relaxation<T> {
    /// 1 + λ, multiplier of the traceless non-equilibrium flux.
    pub shear: T,
    /// 1 + λ_ν, multiplier of the trace (0 for the seed's λ_ν = −1).
    pub bulk: T,
    /// Body-force density (x, y, z).
    pub force: [T; 3],
}

/// λ of eq. 8 for kinematic viscosity `nu` (ρ = 1, Δt = 1 in the level's own units).
pub fn lambda(nu: f64) -> f64 {
    -1.0 / (nu / CS2 + 0.5)
}

/// τ_LB = ν / c_s² + ½ (so λ = −1/τ).
pub fn tau(nu: f64) -> f64 {
    nu / CS2 + 0.5
}

impl<T: Real> Relaxation<T> {
    /// Parameters for viscosity `nu` and body force `force`, with λ_ν = −1 (eq. 9).
    pub fn new(nu: f64, force: [f64; 3]) -> Self {
        Relaxation {
            shear: T::from_f64(1.0 + lambda(nu)),
            bulk: T::from_f64(0.0),
            force: force.map(T::from_f64),
        }
    }
}

/// Macroscopic state of one node from its deviations: (δρ, u) with u = (j + F/2)/ρ.
#[inline(always)]
pub fn moments<T: Real>(g: &[T; 19], force: [T; 3]) -> (T, [T; 3]) {
    let drho = g.iter().fold(T::default(), |a, &b| a + b);
    let jx = g[1] - g[2] + g[7] - g[8] + g[9] - g[10] + g[11] - g[12] + g[13] - g[14];
    let jy = g[3] - g[4] + g[7] - g[8] - g[9] + g[10] + g[15] - g[16] + g[17] - g[18];
    let jz = g[5] - g[6] + g[11] - g[12] - g[13] + g[14] + g[15] - g[16] - g[17] + g[18];
    let half = T::from_f64(0.5);
    let rho = T::from_f64(1.0) + drho;
    let inv = T::from_f64(1.0) / rho;
    (
        drho,
        [
            (jx + half * force[0]) * inv,
            (jy + half * force[1]) * inv,
            (jz + half * force[2]) * inv,
        ],
    )
}

/// One node's collision, eqs. 6–7, written out for D3Q19 so the compiler can vectorise it
/// across nodes. `g` holds pre-collision deviations in direction order; the result is the
/// post-collision deviations in the same order.
#[inline(always)]
pub fn collide<T: Real>(g: &[T; 19], p: &Relaxation<T>) -> [T; 19] {
    let one = T::from_f64(1.0);
    let half = T::from_f64(0.5);
    let third = T::from_f64(1.0 / 3.0);
    let drho = g[0]
        + g[1]
        + g[2]
        + g[3]
        + g[4]
        + g[5]
        + g[6]
        + g[7]
        + g[8]
        + g[9]
        + g[10]
        + g[11]
        + g[12]
        + g[13]
        + g[14]
        + g[15]
        + g[16]
        + g[17]
        + g[18];
    let jx = g[1] - g[2] + g[7] - g[8] + g[9] - g[10] + g[11] - g[12] + g[13] - g[14];
    let jy = g[3] - g[4] + g[7] - g[8] - g[9] + g[10] + g[15] - g[16] + g[17] - g[18];
    let jz = g[5] - g[6] + g[11] - g[12] - g[13] + g[14] + g[15] - g[16] - g[17] + g[18];
    // Second moments Σ g_i c_i c_i of the deviations; Π = P + c_s² I.
    let d_xy = g[7] + g[8] + g[9] + g[10];
    let d_xz = g[11] + g[12] + g[13] + g[14];
    let d_yz = g[15] + g[16] + g[17] + g[18];
    let pxx = g[1] + g[2] + d_xy + d_xz;
    let pyy = g[3] + g[4] + d_xy + d_yz;
    let pzz = g[5] + g[6] + d_xz + d_yz;
    let pxy = g[7] + g[8] - g[9] - g[10];
    let pxz = g[11] + g[12] - g[13] - g[14];
    let pyz = g[15] + g[16] - g[17] - g[18];

    let rho = one + drho;
    let inv = one / rho;
    let [fx, fy, fz] = p.force;
    let ux = (jx + half * fx) * inv;
    let uy = (jy + half * fy) * inv;
    let uz = (jz + half * fz) * inv;
    // ρuu and the symmetric force term S = uF + Fu.
    let ruxx = rho * ux * ux;
    let ruyy = rho * uy * uy;
    let ruzz = rho * uz * uz;
    let ruxy = rho * ux * uy;
    let ruxz = rho * ux * uz;
    let ruyz = rho * uy * uz;
    let sxx = ux * fx + ux * fx;
    let syy = uy * fy + uy * fy;
    let szz = uz * fz + uz * fz;
    let sxy = ux * fy + uy * fx;
    let sxz = ux * fz + uz * fx;
    let syz = uy * fz + uz * fy;
    // Q = Π − Π_eq + S/2 with Π − Π_eq = P − δρ c_s² I − ρuu.
    let cd = drho * third;
    let qxx = pxx - cd - ruxx + half * sxx;
    let qyy = pyy - cd - ruyy + half * syy;
    let qzz = pzz - cd - ruzz + half * szz;
    let qxy = pxy - ruxy + half * sxy;
    let qxz = pxz - ruxz + half * sxz;
    let qyz = pyz - ruyz + half * syz;
    // Eq. 7: relax the traceless part by (1+λ), the trace by (1+λ_ν).
    let tr3 = (qxx + qyy + qzz) * third;
    let (w1, w2) = (p.shear, p.bulk);
    let iso = w2 * tr3 - w1 * tr3;
    // A = ρuu + Π*_neq + S/2: the second Hermite coefficient of the post-collision state.
    let axx = ruxx + w1 * qxx + iso + half * sxx;
    let ayy = ruyy + w1 * qyy + iso + half * syy;
    let azz = ruzz + w1 * qzz + iso + half * szz;
    let axy = ruxy + w1 * qxy + half * sxy;
    let axz = ruxz + w1 * qxz + half * sxz;
    let ayz = ruyz + w1 * qyz + half * syz;
    // Post-collision momentum j* = ρu + F/2, times 1/c_s² = 3.
    let three = T::from_f64(3.0);
    let jxs = three * (rho * ux + half * fx);
    let jys = three * (rho * uy + half * fy);
    let jzs = three * (rho * uz + half * fz);
    // Eq. 6: a_i [δρ + 3 c·j* + 4.5 A:cc − 1.5 tr A].
    let k = T::from_f64(4.5);
    let base = drho - T::from_f64(1.5) * (axx + ayy + azz);
    let w0 = T::from_f64(1.0 / 3.0);
    let w1s = T::from_f64(1.0 / 18.0);
    let w2s = T::from_f64(1.0 / 36.0);
    let bx = base + k * axx;
    let by = base + k * ayy;
    let bz = base + k * azz;
    let bxy = base + k * (axx + ayy);
    let bxz = base + k * (axx + azz);
    let byz = base + k * (ayy + azz);
    let kxy = k * (axy + axy);
    let kxz = k * (axz + axz);
    let kyz = k * (ayz + ayz);
    [
        w0 * base,
        w1s * (bx + jxs),
        w1s * (bx - jxs),
        w1s * (by + jys),
        w1s * (by - jys),
        w1s * (bz + jzs),
        w1s * (bz - jzs),
        w2s * (bxy + kxy + jxs + jys),
        w2s * (bxy + kxy - jxs - jys),
        w2s * (bxy - kxy + jxs - jys),
        w2s * (bxy - kxy - jxs + jys),
        w2s * (bxz + kxz + jxs + jzs),
        w2s * (bxz + kxz - jxs - jzs),
        w2s * (bxz - kxz + jxs - jzs),
        w2s * (bxz - kxz - jxs + jzs),
        w2s * (byz + kyz + jys + jzs),
        w2s * (byz + kyz - jys - jzs),
        w2s * (byz - kyz + jys - jzs),
        w2s * (byz - kyz - jys + jzs),
    ]
}

/// Equilibrium deviations g_i^eq(ρ, u) = a_i[δρ + ρ(3 c·u + 4.5 (c·u)² − 1.5 u²)] (eq. 6 with
/// Π_neq = 0), used to initialise and refill nodes.
pub fn equilibrium(drho: f64, u: [f64; 3]) -> [f64; 19] {
    use crate::lattice::{C, W};
    let rho = 1.0 + drho;
    let uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    let mut out = [0.0; 19];
    for i in 0..19 {
        let cu = f64::from(C[i][0]) * u[0] + f64::from(C[i][1]) * u[1] + f64::from(C[i][2]) * u[2];
        out[i] = W[i] * (drho + rho * (3.0 * cu + 4.5 * cu * cu - 1.5 * uu));
    }
    out
}
