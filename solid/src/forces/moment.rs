//! Internal actuation moment, eqs. (32)–(34): on each x-parallel bending unit i₋₁–i₀–i₊₁ of the
//! active section, forces F_{±1} = (M / N_r) n_{±1} / r_{±1,0} with n_{±1} = ± r̂_{±1,0} × ŷ,
//! and F_0 = −(F_{−1} + F_{+1}): a self-equilibrated load whose overlapping triangular moment
//! diagrams add up to a uniform bending moment M/N_r per row, M in total.

use super::{add, at};
use nalgebra::Vector3;

/// Adds the moment forces of the `units` (j = i₋₁, i = i₀, k = i₊₁), unit u carrying the couple
/// `weight[u] × m_total` (the weights of one cross-section sum to 1), into `force`.
pub fn add_moment_forces(
    units: &[[u32; 3]],
    weight: &[f64],
    m_total: f64,
    pos: &[[f64; 3]],
    force: &mut [[f64; 3]],
) {
    if m_total == 0.0 {
        return;
    }
    for (u, &wu) in units.iter().zip(weight) {
        let m_unit = wu * m_total;
        let (jm, i0, jp) = (u[0] as usize, u[1] as usize, u[2] as usize);
        let rm = at(pos, jm) - at(pos, i0);
        let rp = at(pos, jp) - at(pos, i0);
        // r × ŷ = (−r_z, 0, r_x); divided by r² (unit vector and the 1/r of eq. 33 together).
        let np = Vector3::new(-rp.z, 0.0, rp.x);
        let nm = Vector3::new(rm.z, 0.0, -rm.x);
        let fp = m_unit / rp.norm_squared();
        let fm = m_unit / rm.norm_squared();
        add(&mut force[jp], np * fp);
        add(&mut force[jm], nm * fm);
        add(&mut force[i0], np * -fp);
        add(&mut force[i0], nm * -fm);
    }
}
