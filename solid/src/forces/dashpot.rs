//! Dashpots, eq. (18): F_ij = −α (v_ij · r̂_ij) r̂_ij between neighbours, with the half-step
//! velocity (seed §2.1.2, step 3 of the velocity Verlet scheme).

use super::{add, at};
use nalgebra::Vector3;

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

/// Bending dashpots, eq. (60): each bending unit (j, i, k) resists the normal part of the
/// second difference of its velocities, w = (v_j + v_k − 2 v_i)·n_i with n_i the plate normal
/// at its centre: F_j = F_k = −c w n_i, F_i = 2 c w n_i. For small out-of-plane motion of a flat
/// plate the unit's stiffness is (k_b/Δs²) s sᵀ with s = (1, −2, 1), so c = β k_b/Δs² is
/// stiffness-proportional (Rayleigh) damping of the bending modes, damping ratio ζ = β ω / 2.
/// In-plane motion is left to the dashpots of eq. (18): damping the stiff in-plane modes too
/// would break the Verlet bound they sit close to. The forces sum to zero.
pub fn add_bend_dashpot_forces(
    units: &[[u32; 3]],
    c: &[f64],
    normal: &[[f64; 3]],
    vel: &[[f64; 3]],
    force: &mut [[f64; 3]],
) {
    for (u, &cu) in units.iter().zip(c) {
        let (j, i, k) = (u[0] as usize, u[1] as usize, u[2] as usize);
        let n = at(normal, i);
        let w = (at(vel, j) + at(vel, k) - at(vel, i) * 2.0).dot(&n) * cu;
        add(&mut force[j], n * -w);
        add(&mut force[k], n * -w);
        add(&mut force[i], n * (2.0 * w));
    }
}

/// Unit normals of the nodes: the area-weighted sum of their triangles' normals (the
/// triangles are counter-clockwise seen from +z, so a flat plate at rest has n = +ẑ).
pub fn node_normals(triangles: &[[u32; 3]], pos: &[[f64; 3]], normal: &mut [[f64; 3]]) {
    for n in normal.iter_mut() {
        *n = [0.0; 3];
    }
    for t in triangles {
        let a = at(pos, t[0] as usize);
        let cross = (at(pos, t[1] as usize) - a).cross(&(at(pos, t[2] as usize) - a));
        for &v in t {
            add(&mut normal[v as usize], cross);
        }
    }
    for n in normal.iter_mut() {
        let v = Vector3::from(*n);
        let len = v.norm();
        if len > 0.0 {
            *n = (v / len).into();
        }
    }
}
