//! The moving thin-surface boundary: linear interpolated bounce-back with the moving-wall term
//! (Bouzidi, Firdaouss & Lallemand 2001) on every crossing link, the momentum exchanged there
//! as plain momentum exchange (the fluid's own momentum change, so the coupled system conserves
//! momentum to round-off), spread to the triangle's three nodes by the
//! crossing point's barycentric weights (seed §2.1.4; docs/method.md), and the refill of
//! nodes the surface sweeps over between two steps; or, instead of all three, the immersed
//! boundary ([`ImmersedScratch`]).

mod access;
mod immersed;
mod refill;

pub use access::{GatheredNodes, LevelAccess};
pub use immersed::{peskin4, ImmersedScratch};
pub use refill::{
    find_swept_nodes, refill_nodes, refill_stencil, refill_swept_nodes, RefillInputs, Swept,
};

use crate::lattice::{opposite, C, W};
use crate::surface::{is_crossing, linear, wrap, Crossing};
use rayon::prelude::*;
use shared::spec::MomentumExchange;

/// Reusable buffer of per-link results, so a step allocates nothing once warm.
#[derive(Debug, Default, Clone)]
pub struct BounceScratch {
    /// Per crossing: (flat index of the bounced population, its new value, f_i* + f_ī,
    /// f_i* − f_ī).
    links: Vec<(usize, f64, f64, f64)>,
}

/// Applies bounce-back on every link of `crossings` after a stream-collide step and adds the
/// force the fluid exerts on the surface to `forces` (one vector per surface node). Returns the
/// part of the total force on links not in `old` (the last step's crossings; empty: none).
///
/// For a link leaving fluid node x in direction i with wall fraction q and wall velocity u_w,
/// with deviations g (the rest parts cancel because the coefficients sum to one):
/// - q < ½: g_ī(x) = 2q g_i*(x) + (1 − 2q) g_i*(x − c_i) − 6 a_i c_i·u_w, if the link from
///   x − c_i is not itself cut; otherwise simple bounce-back g_i*(x) − 6 a_i c_i·u_w;
/// - q ≥ ½: g_ī(x) = g_i*(x)/(2q) + (2q − 1)/(2q) g_ī*(x) − 3 a_i c_i·u_w / q.
///
/// Force on the wall: F = c_i (f_i* + f_ī) (eq. 55), exactly the momentum the fluid loses on the link
/// (docs/method.md, "Momentum exchange"). With [`MomentumExchange::Galilean`] Wen et al.'s
/// (2014) correction −u_w (f_i* − f_ī) is added (eq. 56); it is not momentum the fluid loses, so the
/// coupled momentum balance then closes only as far as the mass the links move is carried
/// back by the refill (docs/method.md).
///
/// The links are evaluated in parallel (they only read the streamed state); the forces are then
/// summed and the new values written in crossing order on one thread, so the result is the
/// same bit for bit whatever the thread count.
#[allow(clippy::too_many_arguments)]
pub fn bounce_back<L: LevelAccess>(
    level: &mut L,
    crossings: &[Crossing],
    triangles: &[[u32; 3]],
    velocities: &[[f64; 3]],
    forces: &mut [[f64; 3]],
    scratch: &mut BounceScratch,
    exchange: MomentumExchange,
    old: &[Crossing],
    weights: &[f64],
) -> [f64; 3] {
    let lvl = &*level;
    scratch.links.resize(crossings.len(), (0, 0.0, 0.0, 0.0));
    scratch
        .links
        .par_iter_mut()
        .zip(crossings.par_iter())
        .enumerate()
        .with_min_len(LINKS_PER_TASK)
        .for_each(|(k, (out, cr))| {
            let w = weights.get(k).copied().unwrap_or(1.0);
            *out = bounce_link(lvl, crossings, triangles, velocities, cr, w)
        });
    let galilean = exchange == MomentumExchange::Galilean;
    let mut fresh = [0.0; 3];
    for (cr, &(_, _, sum, diff)) in crossings.iter().zip(&scratch.links) {
        let c = C[cr.dir as usize];
        let cf = [f64::from(c[0]), f64::from(c[1]), f64::from(c[2])];
        let tri = triangles[cr.triangle as usize];
        let mut link = cf.map(|v| v * sum);
        if galilean {
            for k in 0..3 {
                for a in 0..3 {
                    link[a] -= cr.bary[k] * velocities[tri[k] as usize][a] * diff;
                }
            }
        }
        for k in 0..3 {
            let f = &mut forces[tri[k] as usize];
            for a in 0..3 {
                f[a] += cr.bary[k] * link[a];
            }
        }
        if !old.is_empty() && !is_crossing(old, cr.key, cr.dir) {
            for a in 0..3 {
                fresh[a] += link[a];
            }
        }
    }
    // All reads above saw the streamed state; write only now.
    for &(idx, v, _, _) in &scratch.links {
        level.set_value(idx, v);
    }
    fresh
}

/// The nodes [`bounce_back`] reads and writes: x, x + c_i and x − c_i of every crossing.
pub fn bounce_stencil(crossings: &[Crossing]) -> impl Iterator<Item = [i64; 3]> + '_ {
    crossings.iter().flat_map(|cr| {
        let c = C[cr.dir as usize].map(i64::from);
        let x = cr.node;
        [
            x,
            [x[0] + c[0], x[1] + c[1], x[2] + c[2]],
            [x[0] - c[0], x[1] - c[1], x[2] - c[2]],
        ]
    })
}

/// Links per parallel task of [`bounce_back`].
const LINKS_PER_TASK: usize = 256;

/// One link of [`bounce_back`]: (flat index of f_ī(x), its new value, f_i* + f_ī, f_i* − f_ī).
/// A link of weight w < 1 (one the surface's edge has just covered) returns w times the
/// bounced value plus 1 − w times the population streamed through it (docs/method.md, "Links
/// that appear", eq. 59); its force c_i (f_i* + f_ī) (eq. 55) is still what the fluid loses on it.
#[inline]
fn bounce_link<L: LevelAccess>(
    level: &L,
    crossings: &[Crossing],
    triangles: &[[u32; 3]],
    velocities: &[[f64; 3]],
    cr: &Crossing,
    weight: f64,
) -> (usize, f64, f64, f64) {
    let dims = level.dims();
    let i = cr.dir as usize;
    let o = opposite(i);
    let c = C[i];
    let cf = [f64::from(c[0]), f64::from(c[1]), f64::from(c[2])];
    let tri = triangles[cr.triangle as usize];
    let mut uw = [0.0; 3];
    for k in 0..3 {
        let v = velocities[tri[k] as usize];
        for a in 0..3 {
            uw[a] += cr.bary[k] * v[a];
        }
    }
    let cu = cf[0] * uw[0] + cf[1] * uw[1] + cf[2] * uw[2];
    let x = cr.node;
    let gi = level.value(level.post_index(i, x));
    let q = cr.q;
    let new = if q < 0.5 {
        let back = wrap(
            dims,
            [
                x[0] - i64::from(c[0]),
                x[1] - i64::from(c[1]),
                x[2] - i64::from(c[2]),
            ],
        );
        if is_crossing(crossings, linear(dims, back), cr.dir) {
            gi - 6.0 * W[i] * cu
        } else {
            let gb = level.value(level.post_index(i, back));
            2.0 * q * gi + (1.0 - 2.0 * q) * gb - 6.0 * W[i] * cu
        }
    } else {
        let go = level.value(level.post_index(o, x));
        gi / (2.0 * q) + (2.0 * q - 1.0) / (2.0 * q) * go - 3.0 * W[i] * cu / q
    };
    let idx = level.incoming_index(o, x);
    // The streamed state: f_ī*(x + c_i) arrived here through the link.
    let new = if weight < 1.0 {
        weight * new + (1.0 - weight) * level.value(idx)
    } else {
        new
    };
    (idx, new, gi + new + 2.0 * W[i], gi - new)
}
