//! Refill of fluid nodes that change side of the surface between two steps. A node the moving
//! plate sweeps over still holds populations of the fluid on the side it left; they are
//! replaced by fluid of the new side, by one of two schemes ([`Refill`], docs/method.md,
//! "Refill of swept nodes"):
//! - equilibrium at the local wall velocity and the mean density of its neighbours on the new
//!   side (links not cut by the surface);
//! - extrapolation from the new side (Caiazzo 2008): along the lattice direction nearest the
//!   normal, the velocity interpolated between the wall and the first fluid node, that node's
//!   density and non-equilibrium part.
//!
//! The fluid's momentum change at such a node, m_old − m_new, is handed to the surface
//! (covered and uncovered momentum belongs to the body), spread by the barycentric weights of
//! the node's projection; with the Galilean-invariant exchange it is taken relative to the
//! wall, m − ρ u_w.
//!
//! A node is swept when its signed distance to a triangle's plane changes sign between the old
//! and new positions while its projection lies inside the new (or old) triangle. This assumes
//! the surface moves less than one lattice spacing per step, which the Mach limit guarantees.
//!
//! The vector algebra is nalgebra's. The sweep test (signed distance to a triangle's plane,
//! barycentric weights of the projection) is written out because it must share the sign rule
//! of [`crate::surface::link_crossing`]: a node on the plane belongs to the normal side.

use super::LevelAccess;
use crate::collision::equilibrium;
use crate::lattice::{C, Q};
use crate::surface::{clamp_bary, gather_by_triangle, is_crossing, linear, wrap, Crossing};
use nalgebra::Vector3;
use shared::spec::{MomentumExchange, Refill};
use std::cell::RefCell;

/// A node a triangle swept over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Swept {
    /// Linear index of the node.
    pub key: usize,
    /// The node (wrapped).
    pub node: [i64; 3],
    /// The sweeping triangle.
    pub triangle: u32,
    /// Barycentric weights of the node's projection on it.
    pub bary: [f64; 3],
    /// Unit normal of the triangle's new plane, pointing to the side the node is on now.
    pub normal: [f64; 3],
    /// Distance of the node to that plane.
    pub distance: f64,
}

thread_local! {
    static SWEPT_PARTS: RefCell<Vec<Vec<Swept>>> = const { RefCell::new(Vec::new()) };
}

/// Length of a triangle's normal `n`, kept off zero so a degenerate triangle gives no NaN.
fn normal_length(n: &Vector3<f64>) -> f64 {
    n.norm().max(1e-300)
}

/// Signed distance of `p` to the plane of (a, b, c) and the barycentric (u, v) of its projection.
fn plane_and_bary(
    p: Vector3<f64>,
    a: Vector3<f64>,
    b: Vector3<f64>,
    c: Vector3<f64>,
) -> (f64, f64, f64) {
    let e1 = b - a;
    let e2 = c - a;
    let n = e1.cross(&e2);
    let s = p - a;
    let dist = s.dot(&n) / normal_length(&n);
    // Barycentric of the projection by the standard Gram solve.
    let (d11, d12, d22) = (e1.dot(&e1), e1.dot(&e2), e2.dot(&e2));
    let (s1, s2) = (s.dot(&e1), s.dot(&e2));
    let det = d11 * d22 - d12 * d12;
    let u = (d22 * s1 - d12 * s2) / det;
    let v = (d11 * s2 - d12 * s1) / det;
    (dist, u, v)
}

/// What the refill of one step reads: the surface's move and the schemes.
#[derive(Debug, Clone, Copy)]
pub struct RefillInputs<'a> {
    /// The surface triangles (node indices).
    pub triangles: &'a [[u32; 3]],
    /// Node positions at the step before, in the level's lattice coordinates.
    pub old: &'a [[f64; 3]],
    /// Node positions now.
    pub new: &'a [[f64; 3]],
    /// Node velocities now (the wall velocity of the refilled fluid).
    pub velocities: &'a [[f64; 3]],
    /// The links the surface cuts at `new`, sorted as [`crate::surface::find_crossings`]
    /// leaves them.
    pub crossings: &'a [Crossing],
    /// How a swept node is refilled.
    pub scheme: Refill,
    /// How its momentum change is booked.
    pub exchange: MomentumExchange,
}

/// Finds the nodes swept between `inputs.old` and `inputs.new`, refills them by
/// `inputs.scheme`, adds the momentum change (booked as `inputs.exchange` says) to `forces`,
/// lists them in `swept` (sorted by node), and returns how many nodes were refilled. The sweep
/// test runs over the triangles in parallel; the refill itself (a few hundred nodes a step,
/// each adding to the surface forces) stays in node order on one thread, so the result does
/// not depend on the thread count.
pub fn refill_swept_nodes<L: LevelAccess>(
    level: &mut L,
    inputs: &RefillInputs,
    forces: &mut [[f64; 3]],
    swept: &mut Vec<Swept>,
) -> usize {
    find_swept_nodes(level.dims(), inputs, swept);
    refill_nodes(level, inputs, forces, swept)
}

/// The nodes each refill of [`refill_nodes`] reads: every swept node and its 18 neighbours.
pub fn refill_stencil(swept: &[Swept]) -> impl Iterator<Item = [i64; 3]> + '_ {
    swept.iter().flat_map(|s| {
        C.iter().map(move |c| {
            [
                s.node[0] + i64::from(c[0]),
                s.node[1] + i64::from(c[1]),
                s.node[2] + i64::from(c[2]),
            ]
        })
    })
}

/// The sweep test of [`refill_swept_nodes`]: the nodes of a level of `dims` nodes that
/// changed side between `inputs.old` and `inputs.new`, into `swept` (cleared first), sorted by
/// node, each once.
pub fn find_swept_nodes(dims: [usize; 3], inputs: &RefillInputs, swept: &mut Vec<Swept>) {
    let RefillInputs {
        triangles,
        old,
        new,
        ..
    } = *inputs;
    gather_by_triangle(triangles.len(), &SWEPT_PARTS, swept, |t, part| {
        let tri = triangles[t];
        let [a0, b0, c0] = tri.map(|k| Vector3::from(old[k as usize]));
        let [a1, b1, c1] = tri.map(|k| Vector3::from(new[k as usize]));
        if a0 == a1 && b0 == b1 && c0 == c1 {
            return;
        }
        let mut lo = [0i64; 3];
        let mut hi = [0i64; 3];
        for k in 0..3 {
            let m = [a0[k], b0[k], c0[k], a1[k], b1[k], c1[k]];
            lo[k] = m.iter().cloned().fold(f64::INFINITY, f64::min).floor() as i64;
            hi[k] = m.iter().cloned().fold(f64::NEG_INFINITY, f64::max).ceil() as i64;
        }
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    let p = Vector3::new(x as f64, y as f64, z as f64);
                    let (d0, u0, v0) = plane_and_bary(p, a0, b0, c0);
                    let (d1, u1, v1) = plane_and_bary(p, a1, b1, c1);
                    if (d0 >= 0.0) == (d1 >= 0.0) {
                        continue;
                    }
                    let inside = |u: f64, v: f64| u >= -1e-9 && v >= -1e-9 && u + v <= 1.0 + 1e-9;
                    if !(inside(u1, v1) || inside(u0, v0)) {
                        continue;
                    }
                    let node = wrap(dims, [x, y, z]);
                    let n = (b1 - a1).cross(&(c1 - a1));
                    let side = d1.signum() / normal_length(&n);
                    part.push(Swept {
                        key: linear(dims, node),
                        node,
                        triangle: t as u32,
                        bary: clamp_bary(u1, v1),
                        normal: (n * side).into(),
                        distance: d1.abs(),
                    });
                }
            }
        }
    });
    // A node swept by several triangles is refilled once, by the lowest-numbered one (node and
    // triangle make a total order, so an unstable, allocation-free sort is deterministic).
    swept.sort_unstable_by_key(|s| (s.key, s.triangle));
    swept.dedup_by_key(|s| s.key);
}

/// The refill of [`refill_swept_nodes`] for the nodes `swept` that [`find_swept_nodes`] found;
/// returns how many there were.
pub fn refill_nodes<L: LevelAccess>(
    level: &mut L,
    inputs: &RefillInputs,
    forces: &mut [[f64; 3]],
    swept: &[Swept],
) -> usize {
    let RefillInputs {
        triangles,
        velocities,
        crossings,
        scheme,
        exchange,
        ..
    } = *inputs;
    let dims = level.dims();
    for k in 0..swept.len() {
        let Swept {
            key,
            node,
            triangle: t,
            bary,
            ..
        } = swept[k];
        let tri = triangles[t as usize];
        let mut uw = [0.0; 3];
        for m in 0..3 {
            for a in 0..3 {
                uw[a] += bary[m] * velocities[tri[m] as usize][a];
            }
        }
        // Mean density of the neighbours reachable without crossing the surface.
        let (mut sum, mut count) = (0.0, 0);
        for (i, c) in C.iter().enumerate().skip(1) {
            if is_crossing(crossings, key, i as u8) {
                continue;
            }
            let nb = wrap(
                dims,
                [
                    node[0] + i64::from(c[0]),
                    node[1] + i64::from(c[1]),
                    node[2] + i64::from(c[2]),
                ],
            );
            if swept
                .binary_search_by_key(&linear(dims, nb), |s| s.key)
                .is_ok()
            {
                continue;
            }
            sum += level.node_moments(nb).0;
            count += 1;
        }
        let rho = if count > 0 {
            sum / f64::from(count)
        } else {
            1.0
        };
        let g_old = level.node_populations(node);
        let g_new = match scheme {
            Refill::Equilibrium => None,
            Refill::Extrapolation => extrapolated(level, crossings, swept, &swept[k], uw),
        }
        .unwrap_or_else(|| equilibrium(rho - 1.0, uw));
        let mut dm = [0.0; 3];
        let mut drho = 0.0;
        for i in 0..Q {
            for a in 0..3 {
                dm[a] += f64::from(C[i][a]) * (g_old[i] - g_new[i]);
            }
            drho += g_old[i] - g_new[i];
            let idx = level.incoming_index(i, node);
            level.set_value(idx, g_new[i]);
        }
        if exchange == MomentumExchange::Galilean {
            // Momentum relative to the wall: the mass the swept node changes moves with it.
            for a in 0..3 {
                dm[a] -= uw[a] * drho;
            }
        }
        for m in 0..3 {
            let f = &mut forces[tri[m] as usize];
            for a in 0..3 {
                f[a] += bary[m] * dm[a];
            }
        }
    }
    swept.len()
}

/// The extrapolation refill of node `s` (after Lallemand & Luo 2003 and Caiazzo 2008;
/// docs/method.md eq. 58): along the direction c_k
/// closest to the normal on the node's new side whose neighbour x + c_k is fluid of that side
/// (link not cut, not swept itself), u = u_w + (u_1 − u_w) δ/(1 + δ) with δ the distance to
/// the wall in units of |c_k|, ρ = ρ_1, and f_neq copied from x + c_k. `None` when no
/// direction qualifies (the caller then takes the equilibrium).
fn extrapolated<L: LevelAccess>(
    level: &L,
    crossings: &[Crossing],
    swept: &[Swept],
    s: &Swept,
    uw: [f64; 3],
) -> Option<[f64; Q]> {
    let dims = level.dims();
    let mut best: Option<(f64, usize, [i64; 3], f64)> = None;
    for (i, c) in C.iter().enumerate().skip(1) {
        let cf = Vector3::from(c.map(f64::from));
        let along = cf.dot(&Vector3::from(s.normal));
        if along <= 1e-12 || is_crossing(crossings, s.key, i as u8) {
            continue;
        }
        let cosine = along / cf.norm();
        if best.is_some_and(|b| b.0 >= cosine) {
            continue;
        }
        let nb = wrap(
            dims,
            [
                s.node[0] + i64::from(c[0]),
                s.node[1] + i64::from(c[1]),
                s.node[2] + i64::from(c[2]),
            ],
        );
        if swept
            .binary_search_by_key(&linear(dims, nb), |s| s.key)
            .is_ok()
        {
            continue;
        }
        best = Some((cosine, i, nb, (s.distance / along).min(1.0)));
    }
    let (_, _, nb, delta) = best?;
    let g1 = level.node_populations(nb);
    let (rho1, u1) = level.node_moments(nb);
    let eq1 = equilibrium(rho1 - 1.0, u1);
    let w = delta / (1.0 + delta);
    let u = [0, 1, 2].map(|a| uw[a] + (u1[a] - uw[a]) * w);
    let mut g = equilibrium(rho1 - 1.0, u);
    for i in 0..Q {
        g[i] += g1[i] - eq1[i];
    }
    Some(g)
}
