//! The immersed boundary (`fluid.surface_method = "immersed"`, docs/method.md, "Immersed
//! boundary", eqs. 63–66): the surface's velocity is imposed on the lattice nodes around it
//! through Peskin's 4-point kernel instead of on the links it cuts. Markers sample each
//! triangle at the centroids of its n² sub-triangles, n = ⌈longest edge / 1.5⌉, so they are
//! never more than about a lattice spacing apart (coarser markers let the fluid through
//! between them), each with the area A/n² and the triangle's barycentric weights b_k, which
//! give its velocity V_m = Σ b_k v_k and share its force as b_k F_m. Per step, before the
//! collision:
//!
//! 1. interpolate the fluid velocity to each marker, U_m = Σ_x u(x) δ(x − X_m) (eq. 64);
//! 2. multi-direct forcing (Wang, Fan & Luo, Comput. Fluids 37, 2008), `iterations` Jacobi
//!    sweeps of ΔU_m = ω (V_m − U_m), Δu(x) += Σ_m ΔU_m δ(x − X_m) A_m (eq. 65), ω = 2;
//! 3. shift each node's equilibrium by its Δu, g_i += g_i^eq(ρ, u + Δu) − g_i^eq(ρ, u): the
//!    node gains momentum ρΔu exactly and keeps its mass and its non-equilibrium part;
//! 4. the force on marker m is minus the momentum it gave, F_m = −A_m ΔU_m Σ_x ρ(x) δ(x − X_m)
//!    (eq. 66, ΔU_m summed over the sweeps), so the coupled momentum balance closes to
//!    round-off as with the links.
//!
//! The kernel's Σ_j φ(r − j)² = 3/8 for every r makes a marker's self-interaction independent
//! of where it sits between nodes, so the force does not jump when the surface crosses a
//! node (the links' noise, issue 14). One implementation serves the CPU level and the nodes
//! gathered from a GPU ([`LevelAccess`]).

use super::LevelAccess;
use crate::collision::equilibrium;
use crate::lattice::Q;
use crate::surface::{linear, node_of, wrap};
use nalgebra::Vector3;

/// Nodes in a marker's stencil (4 per axis).
const STENCIL: usize = 64;

/// Relaxation of the multi-direct forcing sweep. On a plane the sweep's largest eigenvalue
/// is ω Σ φ² = 2 × 3/8, so each sweep cuts the slip by 4 and none overshoots.
const OMEGA: f64 = 2.0;

/// Peskin's 4-point kernel φ(r) (Peskin, Acta Numerica 11, 2002, eq. 6.27; docs/method.md
/// eq. 63): Σ_j φ(r − j) = 1, Σ_j (r − j) φ(r − j) = 0, Σ_j φ(r − j)² = 3/8 for all r.
pub fn peskin4(r: f64) -> f64 {
    let a = r.abs();
    if a < 1.0 {
        (3.0 - 2.0 * a + (1.0 + 4.0 * a - 4.0 * a * a).sqrt()) / 8.0
    } else if a < 2.0 {
        (5.0 - 2.0 * a - (-7.0 + 12.0 * a - 4.0 * a * a).max(0.0).sqrt()) / 8.0
    } else {
        0.0
    }
}

/// Longest marker spacing, as a triangle edge over its subdivisions (lattice units).
const MARKER_SPACING: f64 = 1.5;

/// One marker: where on which triangle, and its share of the surface.
#[derive(Debug, Clone, Copy, Default)]
struct Marker {
    triangle: u32,
    bary: [f64; 3],
    area: f64,
}

/// Reusable buffers of the immersed boundary, so a step allocates nothing once warm.
#[derive(Debug, Default, Clone)]
pub struct ImmersedScratch {
    markers: Vec<Marker>,
    /// Per marker, [`STENCIL`] (node slot, kernel weight) pairs; the slot is first the node's
    /// linear index, then its index in `nodes`.
    entries: Vec<(usize, f64)>,
    /// Distinct linear indices of the nodes the markers reach, sorted.
    nodes: Vec<usize>,
    /// Per node: density, velocity before forcing, velocity correction.
    rho: Vec<f64>,
    u: Vec<[f64; 3]>,
    du: Vec<[f64; 3]>,
    /// Per marker: velocity, this sweep's correction and the sum over sweeps.
    velocity: Vec<[f64; 3]>,
    step: Vec<[f64; 3]>,
    total: Vec<[f64; 3]>,
    dims: [usize; 3],
}

impl Marker {
    /// A per-node field (positions, velocities) at the marker: Σ b_k value_k.
    fn on(&self, triangles: &[[u32; 3]], values: &[[f64; 3]]) -> [f64; 3] {
        let tri = triangles[self.triangle as usize];
        let mut out = [0.0; 3];
        for (k, &node) in tri.iter().enumerate() {
            for (o, v) in out.iter_mut().zip(values[node as usize]) {
                *o += self.bary[k] * v;
            }
        }
        out
    }
}

// Components (x, y, z) of several arrays are combined side by side.
#[allow(clippy::needless_range_loop)]
impl ImmersedScratch {
    /// Places the markers on the surface at `positions` (node coordinates, lattice units of a
    /// level of `dims` nodes) and builds their stencils: the first half of stage 2.2, which
    /// tells a device which nodes to gather ([`ImmersedScratch::stencil`]).
    pub fn prepare(&mut self, dims: [usize; 3], triangles: &[[u32; 3]], positions: &[[f64; 3]]) {
        self.dims = dims;
        self.markers.clear();
        for (t, tri) in triangles.iter().enumerate() {
            let [a, b, c] = tri.map(|k| Vector3::from(positions[k as usize]));
            let (e1, e2) = (b - a, c - a);
            let longest = e1.norm().max(e2.norm()).max((c - b).norm());
            let n = (longest / MARKER_SPACING).ceil().max(1.0) as usize;
            let area = 0.5 * e1.cross(&e2).norm() / (n * n) as f64;
            // Centroids of the n² sub-triangles: n(n+1)/2 pointing like the triangle, n(n−1)/2
            // the other way; (u, v) are the weights of b and c.
            let inv = 1.0 / n as f64;
            for i in 0..n {
                for j in 0..n - i {
                    for (shift, fits) in [(1.0 / 3.0, true), (2.0 / 3.0, i + j + 2 <= n)] {
                        if !fits {
                            continue;
                        }
                        let (u, v) = ((i as f64 + shift) * inv, (j as f64 + shift) * inv);
                        self.markers.push(Marker {
                            triangle: t as u32,
                            bary: [1.0 - u - v, u, v],
                            area,
                        });
                    }
                }
            }
        }
        self.entries.clear();
        for m in &self.markers {
            let p = m.on(triangles, positions);
            let base = p.map(|v| v.floor() as i64 - 1);
            let w = [0, 1, 2].map(|a| {
                let mut w = [0.0; 4];
                for (j, wj) in w.iter_mut().enumerate() {
                    *wj = peskin4(p[a] - (base[a] + j as i64) as f64);
                }
                w
            });
            for dz in 0..4 {
                for dy in 0..4 {
                    for dx in 0..4 {
                        let x = [base[0] + dx, base[1] + dy, base[2] + dz];
                        let weight = w[0][dx as usize] * w[1][dy as usize] * w[2][dz as usize];
                        self.entries.push((linear(dims, wrap(dims, x)), weight));
                    }
                }
            }
        }
        self.nodes.clear();
        self.nodes.extend(self.entries.iter().map(|e| e.0));
        self.nodes.sort_unstable();
        self.nodes.dedup();
        for e in self.entries.iter_mut() {
            e.0 = self.nodes.binary_search(&e.0).expect("node of the stencil");
        }
    }

    /// Markers placed by the last [`ImmersedScratch::prepare`].
    pub fn marker_count(&self) -> usize {
        self.markers.len()
    }

    /// Coordinates of the nodes the markers reach (valid after [`ImmersedScratch::prepare`]).
    pub fn stencil(&self) -> impl Iterator<Item = [i64; 3]> + '_ {
        let d = self.dims;
        self.nodes.iter().map(move |&l| node_of(d, l))
    }

    /// Stages 2–4 of the module doc on the level (or the gathered nodes) after
    /// [`ImmersedScratch::prepare`] with the same `triangles`: imposes `velocities` (one per
    /// surface node) and adds the force of the fluid on each node to `forces`.
    pub fn apply<L: LevelAccess>(
        &mut self,
        level: &mut L,
        triangles: &[[u32; 3]],
        velocities: &[[f64; 3]],
        iterations: u32,
        forces: &mut [[f64; 3]],
    ) {
        let d = self.dims;
        self.rho.clear();
        self.u.clear();
        for &l in &self.nodes {
            let (rho, u) = level.node_moments(node_of(d, l));
            self.rho.push(rho);
            self.u.push(u);
        }
        self.du.clear();
        self.du.resize(self.nodes.len(), [0.0; 3]);
        self.velocity.clear();
        for m in &self.markers {
            self.velocity.push(m.on(triangles, velocities));
        }
        let count = self.markers.len();
        self.step.clear();
        self.step.resize(count, [0.0; 3]);
        self.total.clear();
        self.total.resize(count, [0.0; 3]);
        // Eq. 65: Jacobi sweeps, all markers interpolate before any spreads.
        for _ in 0..iterations {
            for (m, st) in self.step.iter_mut().enumerate() {
                let mut um = [0.0; 3];
                for &(s, w) in &self.entries[m * STENCIL..(m + 1) * STENCIL] {
                    for a in 0..3 {
                        um[a] += w * (self.u[s][a] + self.du[s][a]);
                    }
                }
                *st = [0, 1, 2].map(|a| OMEGA * (self.velocity[m][a] - um[a]));
            }
            for (m, st) in self.step.iter().enumerate() {
                let am = self.markers[m].area;
                for a in 0..3 {
                    self.total[m][a] += st[a];
                }
                for &(s, w) in &self.entries[m * STENCIL..(m + 1) * STENCIL] {
                    for a in 0..3 {
                        self.du[s][a] += w * am * st[a];
                    }
                }
            }
        }
        // Shift each node's equilibrium by its Δu (momentum ρΔu, mass unchanged).
        for (k, &l) in self.nodes.iter().enumerate() {
            let du = self.du[k];
            if du == [0.0; 3] {
                continue;
            }
            let x = node_of(d, l);
            let (rho, u) = (self.rho[k], self.u[k]);
            let old = equilibrium(rho - 1.0, u);
            let new = equilibrium(rho - 1.0, [u[0] + du[0], u[1] + du[1], u[2] + du[2]]);
            for i in 0..Q {
                let idx = level.incoming_index(i, x);
                level.set_value(idx, level.value(idx) + new[i] - old[i]);
            }
        }
        // Eq. 66: the force is minus the momentum each marker gave, shared by b_k.
        for (m, marker) in self.markers.iter().enumerate() {
            let rho_m: f64 = self.entries[m * STENCIL..(m + 1) * STENCIL]
                .iter()
                .map(|&(s, w)| w * self.rho[s])
                .sum();
            let tri = triangles[marker.triangle as usize];
            for (k, &node) in tri.iter().enumerate() {
                let share = marker.bary[k] * marker.area * rho_m;
                for a in 0..3 {
                    forces[node as usize][a] -= share * self.total[m][a];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Peskin (2002), §6: the kernel's moment conditions, checked at shifts across a cell.
    #[test]
    fn peskin_kernel_has_its_moment_conditions() {
        for k in 0..=100 {
            let r = k as f64 / 100.0;
            let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
            for j in -3..=3 {
                let x = r - j as f64;
                let p = peskin4(x);
                s0 += p;
                s1 += x * p;
                s2 += p * p;
            }
            assert!((s0 - 1.0).abs() < 1e-14, "Σφ = {s0} at r = {r}");
            assert!(s1.abs() < 1e-14, "Σ rφ = {s1} at r = {r}");
            assert!((s2 - 0.375).abs() < 1e-14, "Σφ² = {s2} at r = {r}");
        }
        assert_eq!(peskin4(2.0), 0.0);
        assert!((peskin4(0.0) - 0.5).abs() < 1e-15);
    }

    /// A triangle with its longest edge 4.5 is cut into n = 3 per edge: 9 markers whose areas
    /// add up to the triangle's and whose mean is its centroid (the sub-centroids tile it).
    #[test]
    fn markers_tile_each_triangle() {
        let pos = [[10.2, 10.1, 10.3], [14.7, 10.1, 10.3], [12.45, 11.6, 10.3]];
        let mut s = ImmersedScratch::default();
        s.prepare([32, 32, 32], &[[0, 1, 2]], &pos);
        assert_eq!(s.marker_count(), 9);
        let area: f64 = s.markers.iter().map(|m| m.area).sum();
        assert!((area - 0.5 * 4.5 * 1.5).abs() < 1e-12, "area {area}");
        let mut mean = [0.0; 3];
        for m in &s.markers {
            for (k, b) in m.bary.iter().enumerate() {
                assert!(*b > 0.0 && *b < 1.0);
                mean[k] += b / 9.0;
            }
        }
        for b in mean {
            assert!((b - 1.0 / 3.0).abs() < 1e-12, "mean barycentric {mean:?}");
        }
    }
}
