//! Lattice links crossing a triangulated surface: for every fluid node x and direction i whose
//! link x → x + c_i passes through a triangle, the wall fraction q (crossing at x + q c_i),
//! the triangle and the barycentric weights of the crossing point (seed §2.1.4, docs/method.md §4).
//!
//! Both sides are searched, so a thin plate gets links from either side and a closed body gets
//! links from outside and inside alike. Links through a triangle edge or vertex are found by
//! every triangle sharing it (the test is inclusive with a 1e-9 tolerance, so none slip through
//! the gap between two triangles) and then deduplicated: one crossing per link, the nearest
//! (smallest q), ties to the lower triangle index. Node coordinates wrap periodically, so a
//! surface may span the box.
//!
//! The vector algebra is nalgebra's; the segment–triangle test (Möller–Trumbore) is written
//! here because its inclusive edge tolerance and its rule for nodes on the surface
//! ([`link_crossing`]) decide which links are found, and a geometry crate's ray cast brings
//! tolerances of its own.

use crate::lattice::{C, Q};
use nalgebra::Vector3;
use rayon::prelude::*;
use std::cell::RefCell;
use std::thread::LocalKey;

/// One link that crosses the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// Fluid node the link leaves (wrapped into the box).
    pub node: [i64; 3],
    /// Linear index of `node` (x fastest), the sort key with `dir`.
    pub key: usize,
    /// Direction i of the link.
    pub dir: u8,
    /// Wall fraction q ∈ [0, 1]: the crossing is at node + q c_i (0 or 1 only for a node lying
    /// on the surface, see [`link_crossing`]).
    pub q: f64,
    /// Triangle crossed.
    pub triangle: u32,
    /// Barycentric weights of the crossing point on that triangle (sum 1, each ≥ 0).
    pub bary: [f64; 3],
}

/// Tolerance of the inside-triangle test, in barycentric units.
const EDGE_TOL: f64 = 1e-9;

/// Möller–Trumbore: where the segment o → o + d meets triangle (a, b, c), as (t, u, v) with the
/// point o + t d = (1−u−v) a + u b + v c; `None` if parallel or outside.
pub fn segment_triangle(
    o: [f64; 3],
    d: [f64; 3],
    a: [f64; 3],
    b: [f64; 3],
    c: [f64; 3],
) -> Option<(f64, f64, f64)> {
    let [o, d, a, b, c] = [o, d, a, b, c].map(Vector3::from);
    let e1 = b - a;
    let e2 = c - a;
    let p = d.cross(&e2);
    let det = e1.dot(&p);
    if det.abs() < 1e-14 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - a;
    let u = s.dot(&p) * inv;
    if !(-EDGE_TOL..=1.0 + EDGE_TOL).contains(&u) {
        return None;
    }
    let qv = s.cross(&e1);
    let v = d.dot(&qv) * inv;
    if v < -EDGE_TOL || u + v > 1.0 + EDGE_TOL {
        return None;
    }
    let t = e2.dot(&qv) * inv;
    Some((t, u, v))
}

/// Wall fractions this close to 0 or 1 count as a node lying on the surface.
const ON_SURFACE_TOL: f64 = 1e-12;

/// Where the link o → o + d crosses triangle (a, b, c), as (q, u, v), or `None`.
///
/// A node lying exactly on the triangle's plane (q = 0 at the link's start, or q = 1 at its end)
/// belongs to the side the normal (b − a) × (c − a) points to, as in the refill's sign test
/// (distance ≥ 0), so such a link counts only when it leaves that side: the node's own links
/// into the other side (q = 0) and the other side's links onto it (q = 1). Taking q ∈ [0, 1) for
/// every link instead let a plate lying on a node plane leak both ways through those nodes: a
/// held plate there felt no drag at all.
pub fn link_crossing(
    o: [f64; 3],
    d: [f64; 3],
    a: [f64; 3],
    b: [f64; 3],
    c: [f64; 3],
) -> Option<(f64, f64, f64)> {
    let (q, u, v) = segment_triangle(o, d, a, b, c)?;
    let [d, a, b, c] = [d, a, b, c].map(Vector3::from);
    let towards_normal = d.dot(&(b - a).cross(&(c - a))) > 0.0;
    if q.abs() <= ON_SURFACE_TOL {
        // Start on the surface, so on the normal side: a crossing only when heading away.
        (!towards_normal).then_some((0.0, u, v))
    } else if (q - 1.0).abs() <= ON_SURFACE_TOL {
        // End on the surface, so on the normal side: a crossing only when arriving from behind.
        towards_normal.then_some((1.0, u, v))
    } else {
        (0.0..1.0).contains(&q).then_some((q, u, v))
    }
}

/// Clamps barycentric weights found with tolerance onto the triangle.
pub fn clamp_bary(u: f64, v: f64) -> [f64; 3] {
    let b = [(1.0 - u - v).max(0.0), u.max(0.0), v.max(0.0)];
    let s = b[0] + b[1] + b[2];
    [b[0] / s, b[1] / s, b[2] / s]
}

/// Triangles per parallel task of the link search and the sweep test: enough work per task to
/// hide rayon's overhead, enough tasks to balance two or more threads.
pub(crate) const TRIANGLES_PER_TASK: usize = 8;

thread_local! {
    static CROSSING_PARTS: RefCell<Vec<Vec<Crossing>>> = const { RefCell::new(Vec::new()) };
}

/// Runs `per_triangle(t, part)` for every triangle index `t < count` in parallel, tasks of
/// [`TRIANGLES_PER_TASK`] consecutive triangles each appending to their own part, and
/// concatenates the parts into `out` (cleared first) in triangle order: the same sequence a
/// serial loop gives, whatever the thread count.
///
/// The parts live in the calling thread's `parts` so a warm step allocates nothing; a nested call
/// on the same thread (a rayon worker stealing another search) uses fresh parts instead.
pub(crate) fn gather_by_triangle<E: Send + Copy>(
    count: usize,
    parts: &'static LocalKey<RefCell<Vec<Vec<E>>>>,
    out: &mut Vec<E>,
    per_triangle: impl Fn(usize, &mut Vec<E>) + Sync,
) {
    let tasks = count.div_ceil(TRIANGLES_PER_TASK);
    let mut run = |parts: &mut Vec<Vec<E>>| {
        if parts.len() < tasks {
            parts.resize_with(tasks, Vec::new);
        }
        parts[..tasks]
            .par_iter_mut()
            .enumerate()
            .for_each(|(k, part)| {
                part.clear();
                let t0 = k * TRIANGLES_PER_TASK;
                for t in t0..(t0 + TRIANGLES_PER_TASK).min(count) {
                    per_triangle(t, part);
                }
            });
        out.clear();
        for part in &parts[..tasks] {
            out.extend_from_slice(part);
        }
    };
    parts.with(|cell| match cell.try_borrow_mut() {
        Ok(mut own) => run(&mut own),
        Err(_) => run(&mut Vec::new()),
    });
}

/// Finds every crossing of `triangles` (vertices `positions`, lattice coordinates of a box of
/// `dims` nodes) into `out` (cleared first; its capacity is reused), sorted by (node, dir).
///
/// Triangles are searched in parallel; the result is independent of the thread count because
/// the candidates are put in a total order (node, dir, q, triangle) before the dedup keeps the
/// first of each link.
pub fn find_crossings(
    dims: [usize; 3],
    triangles: &[[u32; 3]],
    positions: &[[f64; 3]],
    out: &mut Vec<Crossing>,
) {
    gather_by_triangle(triangles.len(), &CROSSING_PARTS, out, |t, part| {
        triangle_crossings(dims, t, triangles[t].map(|k| positions[k as usize]), part)
    });
    out.par_sort_unstable_by(|a, b| {
        (a.key, a.dir)
            .cmp(&(b.key, b.dir))
            .then(a.q.total_cmp(&b.q))
            .then(a.triangle.cmp(&b.triangle))
    });
    out.dedup_by(|later, first| later.key == first.key && later.dir == first.dir);
}

/// Appends to `out` every link of the lattice that crosses triangle `t` with vertices `[a, b, c]`.
///
/// Möller–Trumbore decides each link; a plane test first skips the links that cannot reach the
/// triangle's plane, with a margin (1e-9 of the normal's length, ≫ the rounding of either test)
/// so that nothing Möller–Trumbore would accept is skipped: a node farther from the plane than
/// any link reaches, or a link with both ends on the same side.
fn triangle_crossings(
    dims: [usize; 3],
    t: usize,
    [a, b, c]: [[f64; 3]; 3],
    out: &mut Vec<Crossing>,
) {
    let mut lo = [0i64; 3];
    let mut hi = [0i64; 3];
    // A link spans at most one node along each axis, so only nodes within 1 of the triangle's
    // box can start one that cuts it; the margin covers Möller–Trumbore's edge tolerance
    // (`EDGE_TOL` of an edge, ≪ 1e-6 for any plate on the lattice).
    for k in 0..3 {
        let mn = a[k].min(b[k]).min(c[k]);
        let mx = a[k].max(b[k]).max(c[k]);
        lo[k] = (mn - 1.0 - 1e-6).ceil() as i64;
        hi[k] = (mx + 1.0 + 1e-6).floor() as i64;
    }
    let va = Vector3::from(a);
    let n = (Vector3::from(b) - va).cross(&(Vector3::from(c) - va));
    let margin = 1e-9 * n.norm();
    let dirs: [[f64; 3]; Q] = C.map(|ci| ci.map(f64::from));
    let reach_dir: [f64; Q] = dirs.map(|d| n.dot(&Vector3::from(d)));
    let reach = reach_dir.iter().fold(0.0f64, |m, r| m.max(r.abs())) + margin;
    for z in lo[2]..=hi[2] {
        for y in lo[1]..=hi[1] {
            for x in lo[0]..=hi[0] {
                let o = [x as f64, y as f64, z as f64];
                let d0 = n.dot(&(Vector3::from(o) - va));
                if d0.abs() > reach {
                    continue;
                }
                for (i, d) in dirs.iter().enumerate().skip(1) {
                    let d1 = d0 + reach_dir[i];
                    if (d0 > margin && d1 > margin) || (d0 < -margin && d1 < -margin) {
                        continue;
                    }
                    if let Some((q, u, v)) = link_crossing(o, *d, a, b, c) {
                        let node = wrap(dims, [x, y, z]);
                        out.push(Crossing {
                            node,
                            key: linear(dims, node),
                            dir: i as u8,
                            q,
                            triangle: t as u32,
                            bary: clamp_bary(u, v),
                        });
                    }
                }
            }
        }
    }
}

/// Node coordinates wrapped into a box of `dims`.
#[inline]
pub fn wrap(dims: [usize; 3], n: [i64; 3]) -> [i64; 3] {
    [0, 1, 2].map(|a| crate::field::wrap_coord(n[a], dims[a] as i64))
}

/// Linear index (x fastest) of a wrapped node.
#[inline]
pub fn linear(dims: [usize; 3], n: [i64; 3]) -> usize {
    n[0] as usize + dims[0] * (n[1] as usize + dims[1] * n[2] as usize)
}

/// Coordinates of the node with linear index `l` ([`linear`]'s inverse).
#[inline]
pub fn node_of(dims: [usize; 3], l: usize) -> [i64; 3] {
    [
        (l % dims[0]) as i64,
        ((l / dims[0]) % dims[1]) as i64,
        (l / (dims[0] * dims[1])) as i64,
    ]
}

/// Whether the link (node, dir) is in the sorted crossing list.
pub fn is_crossing(list: &[Crossing], key: usize, dir: u8) -> bool {
    list.binary_search_by(|c| (c.key, c.dir).cmp(&(key, dir)))
        .is_ok()
}

/// Triangle meshes the tests and the standalone mode use.
pub mod mesh {
    use nalgebra::Vector3;

    /// A flat rectangle from `corner` spanned by `edge_a` and `edge_b`, split into `na × nb`
    /// cells of two triangles each. Returns (vertices, triangles).
    pub fn rectangle(
        corner: [f64; 3],
        edge_a: [f64; 3],
        edge_b: [f64; 3],
        na: usize,
        nb: usize,
    ) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let mut verts = Vec::with_capacity((na + 1) * (nb + 1));
        for j in 0..=nb {
            for i in 0..=na {
                let (s, t) = (i as f64 / na as f64, j as f64 / nb as f64);
                verts.push([
                    corner[0] + s * edge_a[0] + t * edge_b[0],
                    corner[1] + s * edge_a[1] + t * edge_b[1],
                    corner[2] + s * edge_a[2] + t * edge_b[2],
                ]);
            }
        }
        let id = |i: usize, j: usize| (i + (na + 1) * j) as u32;
        let mut tris = Vec::with_capacity(2 * na * nb);
        for j in 0..nb {
            for i in 0..na {
                tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        (verts, tris)
    }

    /// A closed sphere of radius `r` about `centre`: an icosahedron refined `levels` times,
    /// vertices projected onto the sphere.
    pub fn sphere(centre: [f64; 3], r: f64, levels: usize) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let p = (1.0 + 5f64.sqrt()) / 2.0;
        let mut v: Vec<[f64; 3]> = vec![
            [-1.0, p, 0.0],
            [1.0, p, 0.0],
            [-1.0, -p, 0.0],
            [1.0, -p, 0.0],
            [0.0, -1.0, p],
            [0.0, 1.0, p],
            [0.0, -1.0, -p],
            [0.0, 1.0, -p],
            [p, 0.0, -1.0],
            [p, 0.0, 1.0],
            [-p, 0.0, -1.0],
            [-p, 0.0, 1.0],
        ];
        let mut t: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        let unit = |a: [f64; 3]| -> [f64; 3] { Vector3::from(a).normalize().into() };
        for x in v.iter_mut() {
            *x = unit(*x);
        }
        for _ in 0..levels {
            let mut cache = std::collections::HashMap::new();
            let mut mid = |a: u32, b: u32, v: &mut Vec<[f64; 3]>| -> u32 {
                let key = (a.min(b), a.max(b));
                *cache.entry(key).or_insert_with(|| {
                    let (pa, pb) = (v[a as usize], v[b as usize]);
                    v.push(unit(((Vector3::from(pa) + Vector3::from(pb)) / 2.0).into()));
                    (v.len() - 1) as u32
                })
            };
            let mut next = Vec::with_capacity(4 * t.len());
            for &[a, b, c] in &t {
                let ab = mid(a, b, &mut v);
                let bc = mid(b, c, &mut v);
                let ca = mid(c, a, &mut v);
                next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            }
            t = next;
        }
        let verts = v
            .iter()
            .map(|x| {
                [
                    centre[0] + r * x[0],
                    centre[1] + r * x[1],
                    centre[2] + r * x[2],
                ]
            })
            .collect();
        (verts, t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plate_links_from_both_sides_with_complementary_q() {
        // A plate at z = 3.3 spanning a periodic 4 × 4 × 8 box.
        let (v, t) = mesh::rectangle([0.0, 0.0, 3.3], [4.0, 0.0, 0.0], [0.0, 4.0, 0.0], 3, 3);
        let mut out = Vec::new();
        find_crossings([4, 4, 8], &t, &v, &mut out);
        // Every node of the z = 3 plane links upward through 5 directions, z = 4 downward.
        assert_eq!(out.len(), 2 * 16 * 5);
        for c in &out {
            let want = if c.node[2] == 3 { 0.3 } else { 0.7 };
            assert!((c.q - want).abs() < 1e-12, "{c:?}");
        }
    }

    /// Every link of every triangle tested by [`link_crossing`] alone, serially, stable-sorted:
    /// the plane pre-test and the parallel gather must not change the result.
    fn brute_force(dims: [usize; 3], tris: &[[u32; 3]], pos: &[[f64; 3]]) -> Vec<Crossing> {
        let mut out = Vec::new();
        for (t, tri) in tris.iter().enumerate() {
            let [a, b, c] = tri.map(|k| pos[k as usize]);
            let lo = [0, 1, 2].map(|k| a[k].min(b[k]).min(c[k]).floor() as i64 - 1);
            let hi = [0, 1, 2].map(|k| a[k].max(b[k]).max(c[k]).ceil() as i64 + 1);
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        let o = [x as f64, y as f64, z as f64];
                        for (i, ci) in C.iter().enumerate().skip(1) {
                            let d = ci.map(f64::from);
                            if let Some((q, u, v)) = link_crossing(o, d, a, b, c) {
                                let node = wrap(dims, [x, y, z]);
                                out.push(Crossing {
                                    node,
                                    key: linear(dims, node),
                                    dir: i as u8,
                                    q,
                                    triangle: t as u32,
                                    bary: clamp_bary(u, v),
                                });
                            }
                        }
                    }
                }
            }
        }
        out.sort_by(|a, b| {
            (a.key, a.dir)
                .cmp(&(b.key, b.dir))
                .then(a.q.total_cmp(&b.q))
                .then(a.triangle.cmp(&b.triangle))
        });
        out.dedup_by(|later, first| later.key == first.key && later.dir == first.dir);
        out
    }

    #[test]
    fn pruned_parallel_search_equals_brute_force() {
        // A tilted plate through lattice nodes (q = 0 links, edges on nodes) and a sphere.
        let (pv, pt) = mesh::rectangle([3.0, 2.0, 4.0], [9.0, 0.0, 3.0], [0.0, 7.0, 0.0], 5, 4);
        let (sv, st) = mesh::sphere([8.2, 8.1, 7.9], 3.7, 2);
        for (v, t) in [(pv, pt), (sv, st)] {
            let want = brute_force([16; 3], &t, &v);
            for threads in [1, 3] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let mut got = Vec::new();
                pool.install(|| find_crossings([16; 3], &t, &v, &mut got));
                assert!(!got.is_empty());
                assert_eq!(got, want, "{threads} threads");
            }
        }
    }

    #[test]
    fn a_plate_on_a_node_plane_cuts_each_link_pair_once() {
        // Plate z = 4 with normal +z: nodes at z = 4 belong to the upper side.
        let (v, t) = mesh::rectangle([1.3, 1.2, 4.0], [6.0, 0.0, 0.0], [0.0, 6.0, 0.0], 3, 3);
        let mut out = Vec::new();
        find_crossings([8, 8, 8], &t, &v, &mut out);
        let find = |node: [i64; 3], c: [i32; 3]| {
            let dir = C.iter().position(|&d| d == c).unwrap() as u8;
            out.iter()
                .find(|x| x.node == node && x.dir == dir)
                .map(|x| x.q)
        };
        let (down, up) = ([0, 0, -1], [0, 0, 1]);
        assert_eq!(find([4, 4, 4], down), Some(0.0));
        assert_eq!(find([4, 4, 4], up), None);
        assert_eq!(find([4, 4, 3], up), Some(1.0));
        assert_eq!(find([4, 4, 5], down), None);
        // Every cut link has its reverse cut too, so no population leaks through.
        for x in &out {
            let c = C[x.dir as usize];
            let back = wrap(
                [8; 3],
                [
                    x.node[0] + i64::from(c[0]),
                    x.node[1] + i64::from(c[1]),
                    x.node[2] + i64::from(c[2]),
                ],
            );
            let rev = crate::lattice::opposite(x.dir as usize) as u8;
            assert!(
                is_crossing(&out, linear([8; 3], back), rev),
                "link {:?} dir {} has no reverse",
                x.node,
                x.dir
            );
        }
    }

    #[test]
    fn closed_sphere_is_watertight() {
        // Every link from the centre outwards crosses exactly once.
        let (v, t) = mesh::sphere([8.2, 8.1, 7.9], 3.7, 2);
        let mut out = Vec::new();
        find_crossings([16, 16, 16], &t, &v, &mut out);
        let inside = |n: [i64; 3]| {
            let d = [n[0] as f64 - 8.2, n[1] as f64 - 8.1, n[2] as f64 - 7.9];
            Vector3::from(d).norm()
        };
        // Count links leaving a node inside and arriving outside the polyhedron's inscribed
        // radius: each must be in the list.
        let mut missing = 0;
        for z in 0..16i64 {
            for y in 0..16i64 {
                for x in 0..16i64 {
                    for (i, c) in C.iter().enumerate().skip(1) {
                        let a = inside([x, y, z]);
                        let b = inside([x + c[0] as i64, y + c[1] as i64, z + c[2] as i64]);
                        if (a < 3.4 && b > 3.71) || (a > 3.71 && b < 3.4) {
                            let key = linear([16; 3], [x, y, z]);
                            if !is_crossing(&out, key, i as u8) {
                                missing += 1;
                            }
                        }
                    }
                }
            }
        }
        assert_eq!(missing, 0);
    }
}
