//! Stretching springs, eq. (13): F_ij = −k_s (r_ij − r_0) r̂_ij on the pair, energy ½ k_s (r − r_0)².

use super::{add, at};

/// Adds the spring forces of `links` at positions `pos` into `force`.
pub fn add_stretch_forces(
    links: &[[u32; 2]],
    rest: &[f64],
    k: &[f64],
    pos: &[[f64; 3]],
    force: &mut [[f64; 3]],
) {
    for ((l, &r0), &ks) in links.iter().zip(rest).zip(k) {
        let (a, b) = (l[0] as usize, l[1] as usize);
        let d = at(pos, b) - at(pos, a);
        let r = d.norm();
        // Pull a toward b when stretched.
        let s = ks * (r - r0) / r;
        add(&mut force[a], d * s);
        add(&mut force[b], d * -s);
    }
}

/// Energy stored in the springs.
pub fn stretch_energy(links: &[[u32; 2]], rest: &[f64], k: &[f64], pos: &[[f64; 3]]) -> f64 {
    let mut e = 0.0;
    for ((l, &r0), &ks) in links.iter().zip(rest).zip(k) {
        let d = at(pos, l[1] as usize) - at(pos, l[0] as usize);
        let dr = d.norm() - r0;
        e += 0.5 * ks * dr * dr;
    }
    e
}
