//! Dashpots, eq. (18): F_ij = −α (v_ij · r̂_ij) r̂_ij between neighbours, with the half-step
//! velocity (seed §2.1.2, step 3 of the velocity Verlet scheme).

use super::{add_to, dot, sub};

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
        let d = sub(pos[b], pos[a]);
        let r2 = dot(d, d);
        // Separation speed along the link, (v_b − v_a)·r̂; the force resists it.
        let s = c * dot(sub(vel[b], vel[a]), d) / r2;
        add_to(&mut force[a], d, s);
        add_to(&mut force[b], d, -s);
    }
}
