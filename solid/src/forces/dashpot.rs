//! Dashpots, eq. (18): F_ij = −α (v_ij · r̂_ij) r̂_ij between neighbours, with the half-step
//! velocity (seed §2.1.2, step 3 of the velocity Verlet scheme).

use super::{add, at};

/// Adds the dashpot forces of `links` (coefficient `alpha[l]`) into `force`.
pub fn add_dashpot_forces(
    links: &[[u32; 2]],
    alpha: &[f64],
    pos: &[[f64; 3]],
    vel: &[[f64; 3]],
    force: &mut [[f64; 3]],
) {
    for (l, &c) in links.iter().zip(alpha) {
        let (a, b) = (l[0] as usize, l[1] as usize);
        let d = at(pos, b) - at(pos, a);
        let r2 = d.norm_squared();
        // Separation speed along the link, (v_b − v_a)·r̂; the force resists it.
        let s = c * (at(vel, b) - at(vel, a)).dot(&d) / r2;
        add(&mut force[a], d * s);
        add(&mut force[b], d * -s);
    }
}
