//! Builds the plate's springs, bending units, masses and triangles from a [`LatticeShape`]
//! and the material constants (seed eqs. 13–14, 26, 28–31).
//!
//! Edge cells: every node owns one third of each plate triangle it belongs to (its
//! barycentric cell), so interior nodes own (√3/2) Δs² and edge nodes the part of their cell
//! inside the plate; masses follow σ(x) times that area (eq. 31). A stretching spring carries
//! k_s × (number of adjacent triangles)/2. A node's bending units carry k_b(x) (eqs. 29–30)
//! times a factor c: c = 1 inside; on an edge, where some of the three units are missing,
//! c = (9/8) f / Σ cos⁴θ_u over the units u present (f the node's area fraction, θ_u the unit's
//! angle to x), which gives the node exactly its share of the continuum energy D κ²/2 of a
//! chordwise curvature κ (an interior node's three units sum cos⁴θ to 9/8); a node that has
//! no unit along x keeps c = f. Units on the sloped edges of a trapezoid are multiplied by
//! `sloped_edge_factor` (§2.2.2).

use super::shape::LatticeShape;
use serde::{Deserialize, Serialize};
use shared::spec::Shape;

/// Why a lattice could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LatticeError {
    /// The plan-form holds too few triangles for a plate.
    #[error("swimmer: the lattice has only {0} triangles; use a smaller swimmer.node_spacing")]
    TooSmall(usize),
}

/// Material constants of the full (interior, mean-thickness) cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Mean areal density σ̄.
    pub areal_density: f64,
    /// k_b of a full unit at the mean thickness.
    pub bend_stiffness: f64,
    /// k_s of a full spring.
    pub stretch_stiffness: f64,
}

/// The plate's lattice: everything that does not change during a run. Node arrays are
/// indexed by node id, in row-major order (rows along x, increasing y).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Lattice {
    /// Node spacing Δs.
    pub spacing: f64,
    /// Row pitch h.
    pub row_pitch: f64,
    /// Plate length L (area-equivalent).
    pub length: f64,
    /// Width of the lattice at the leading edge (rows − 1) h, and at the trailing edge.
    pub width_leading: f64,
    /// Width at the trailing edge.
    pub width_trailing: f64,
    /// Plate area (sum of triangle areas).
    pub area: f64,
    /// Taper ratio a of eq. (28).
    pub taper_ratio: f64,
    /// Rest positions (the plate in the plane z = 0, leading edge near x = 0).
    pub rest: Vec<[f64; 3]>,
    /// Nodal masses.
    pub mass: Vec<f64>,
    /// b(x)/b̄ at each node (eq. 28).
    pub thickness: Vec<f64>,
    /// Row index of each node.
    pub row: Vec<u32>,
    /// Stretching springs (i, j).
    pub links: Vec<[u32; 2]>,
    /// Rest length of each spring.
    pub link_rest: Vec<f64>,
    /// Spring constant of each spring.
    pub link_k: Vec<f64>,
    /// Bending units (j, i, k), i the centre.
    pub bends: Vec<[u32; 3]>,
    /// k_b of each unit.
    pub bend_k: Vec<f64>,
    /// Whether the unit lies along x (these carry the internal moment, eqs. 32–34).
    pub bend_along_x: Vec<bool>,
    /// The plate's triangles, counter-clockwise seen from +z.
    pub triangles: Vec<[u32; 3]>,
    /// The first two node columns (x0 < Δs/2) and the ghost column: kinematics prescribed
    /// (eq. 27).
    pub prescribed: Vec<bool>,
    /// False for the ghost column: massless, prescribed nodes one column upstream of the
    /// leading edge that complete the bending units of the prescribed columns, so the clamp
    /// has zero slope in every row (not part of the plate's surface or mass).
    pub plate_node: Vec<bool>,
    /// For a ghost node, a plate node downstream of it: the next in its row, or a diagonal
    /// neighbour where a sloped leading edge meets the ghost only there (u32::MAX otherwise):
    /// when the leading edge is free in x the ghost keeps its distance Δs to it and hands it
    /// its x force, so F_e · x̂ = 0 holds for the whole clamp.
    pub ghost_partner: Vec<u32>,
    /// Nodes of the row(s) closest to the centre line, sorted by x.
    pub centreline: Vec<u32>,
    /// The last node of each row (x0 > L − Δs/2) and its share of the edge (sums to 1).
    pub trailing_edge: Vec<u32>,
    /// Share of the trailing edge of each node of `trailing_edge`.
    pub trailing_weight: Vec<f64>,
    /// The clamp line x_c = 0: with the ghost column completing their bending units, the two
    /// prescribed columns (x0 = ∓Δs/4) hold every row at zero slope about x = 0, and the plate
    /// bends as a cantilever of the full length L (checked against beam theory in the tests).
    pub clamp_x: f64,
}

impl Lattice {
    /// Builds the lattice for `shape` with `material`.
    pub fn build(shape: &LatticeShape, material: &Material) -> Result<Lattice, LatticeError> {
        let sites = shape.sites_and_triangles();
        if sites.triangles.len() < 4 {
            return Err(LatticeError::TooSmall(sites.triangles.len()));
        }
        let ds = shape.spacing;
        let h = shape.row_pitch();
        let nsites = sites.rows * sites.cols;
        let site = |(i, j): (usize, usize)| j * sites.cols + i;
        // Node ids for used sites, in row-major order.
        let mut tri_count = vec![0u32; nsites];
        for t in &sites.triangles {
            for &s in t {
                tri_count[site(s)] += 1;
            }
        }
        // Ghost triangles count where all their non-ghost vertices are plate nodes.
        let ghost_tris: Vec<[(usize, usize); 3]> = sites
            .ghost_triangles
            .iter()
            .filter(|t| t.iter().all(|&s| s.0 == 0 || tri_count[site(s)] > 0))
            .cloned()
            .collect();
        let mut is_ghost = vec![false; nsites];
        for t in &ghost_tris {
            for &s in t {
                if s.0 == 0 {
                    is_ghost[site(s)] = true;
                }
            }
        }
        let mut id = vec![u32::MAX; nsites];
        let mut rest = Vec::new();
        let mut row = Vec::new();
        let mut ij = Vec::new();
        for j in 0..sites.rows {
            for i in 0..sites.cols {
                let s = site((i, j));
                if tri_count[s] > 0 || is_ghost[s] {
                    id[s] = rest.len() as u32;
                    let p = sites.positions[s];
                    rest.push([p[0], p[1], 0.0]);
                    row.push(j as u32);
                    ij.push((i, j));
                }
            }
        }
        let n = rest.len();
        let tri_area = 3f64.sqrt() / 4.0 * ds * ds;
        let triangles: Vec<[u32; 3]> = sites
            .triangles
            .iter()
            .map(|t| [id[site(t[0])], id[site(t[1])], id[site(t[2])]])
            .collect();
        let length = shape.length;
        let taper = |x: f64| {
            let a = shape.taper_ratio;
            2.0 / (a + 1.0) * (a - (a - 1.0) * (x / length).clamp(0.0, 1.0))
        };
        let thickness: Vec<f64> = rest.iter().map(|p| taper(p[0])).collect();
        let ghost: Vec<bool> = ij.iter().map(|&s| is_ghost[site(s)]).collect();
        let mut area_of = vec![0.0; n];
        for t in &triangles {
            for &v in t {
                area_of[v as usize] += tri_area / 3.0;
            }
        }
        // The cell fraction that decides the bending-unit factor counts ghost triangles too, so
        // the prescribed columns bend like interior material (a rigid clamp, see below).
        let mut cell_of = area_of.clone();
        for t in &ghost_tris {
            for &s in t {
                cell_of[id[site(s)] as usize] += tri_area / 3.0;
            }
        }
        let mass: Vec<f64> = (0..n)
            .map(|v| material.areal_density * thickness[v] * area_of[v])
            .collect();

        // Neighbour lookup on the site grid: direction d = 0..6 (E, NE, NW, W, SW, SE).
        let neighbour = |v: usize, d: usize| -> Option<usize> {
            let (i, j) = ij[v];
            let (i, j) = (i as isize, j as isize);
            let odd = j % 2 != 0;
            let (di_up_r, di_up_l) = if odd { (1, 0) } else { (0, -1) };
            let (ni, nj) = match d {
                0 => (i + 1, j),
                1 => (i + di_up_r, j + 1),
                2 => (i + di_up_l, j + 1),
                3 => (i - 1, j),
                4 => (i + di_up_l, j - 1),
                _ => (i + di_up_r, j - 1),
            };
            if ni < 0 || nj < 0 || ni as usize >= sites.cols || nj as usize >= sites.rows {
                return None;
            }
            let s = nj as usize * sites.cols + ni as usize;
            (id[s] != u32::MAX).then_some(id[s] as usize)
        };
        // Springs: every edge of a triangle, with its number of adjacent triangles.
        let mut edge_count: std::collections::BTreeMap<(u32, u32), u32> = Default::default();
        let mut all_edges: std::collections::BTreeSet<(u32, u32)> = Default::default();
        for t in ghost_tris.iter() {
            let t: Vec<u32> = t.iter().map(|&s| id[site(s)]).collect();
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                all_edges.insert((a.min(b), a.max(b)));
            }
        }
        for t in &triangles {
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                *edge_count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
                all_edges.insert((a.min(b), a.max(b)));
            }
        }
        let mut links = Vec::new();
        let mut link_k = Vec::new();
        let mut link_rest = Vec::new();
        for (&(a, b), &c) in &edge_count {
            links.push([a, b]);
            link_k.push(material.stretch_stiffness * f64::from(c) / 2.0);
            link_rest.push(ds);
        }
        // Bending units: the three collinear triplets through each node whose two links exist.
        let has_link =
            |a: usize, b: usize| all_edges.contains(&((a.min(b)) as u32, (a.max(b)) as u32));
        let wl = shape.leading_width;
        let wt = shape.trailing_width;
        let mut bends = Vec::new();
        let mut bend_k = Vec::new();
        let mut bend_along_x = Vec::new();
        for v in 0..n {
            if ghost[v] {
                continue;
            }
            let frac = cell_of[v] / (6.0 * tri_area / 3.0);
            let mut units = Vec::new();
            for d in 0..3 {
                if let (Some(a), Some(b)) = (neighbour(v, d + 3), neighbour(v, d)) {
                    if has_link(a, v) && has_link(v, b) {
                        units.push((a, b, d));
                    }
                }
            }
            if units.is_empty() {
                continue;
            }
            // cos⁴ of 0°, 60°, 120°.
            let cos4 = |d: usize| if d == 0 { 1.0 } else { 1.0 / 16.0 };
            let sum: f64 = units.iter().map(|u| cos4(u.2)).sum();
            let has_x = units.iter().any(|u| u.2 == 0);
            let mut c = if has_x { 9.0 / 8.0 * frac / sum } else { frac };
            if shape.shape == Shape::Trapezoid && frac < 1.0 - 1e-9 {
                // On a sloped edge: not the leading/trailing ends, not a straight side row.
                let x = rest[v][0];
                let on_end = x < ds || x > length - ds;
                let straight_side = (wl - wt).abs() < 1e-12;
                if !on_end && !straight_side {
                    c *= shape.sloped_edge_factor;
                }
            }
            let kb = material.bend_stiffness * thickness[v].powi(3) * c;
            for (a, b, d) in units {
                bends.push([a as u32, v as u32, b as u32]);
                bend_k.push(kb);
                bend_along_x.push(d == 0);
            }
        }
        let prescribed: Vec<bool> = rest.iter().map(|p| p[0] < 0.5 * ds).collect();
        let plate_node: Vec<bool> = ghost.iter().map(|g| !g).collect();
        // Each ghost follows a downstream plate node in x: its E neighbour, or, where a sloped
        // leading edge touches the ghost only diagonally, its NE or SE neighbour. A ghost left
        // without one would hold its x and anchor a free plate.
        let ghost_partner: Vec<u32> = (0..n)
            .map(|v| {
                if !ghost[v] {
                    return u32::MAX;
                }
                [0, 1, 5]
                    .into_iter()
                    .filter_map(|d| neighbour(v, d))
                    .find(|&u| !ghost[u])
                    .map_or(u32::MAX, |u| u as u32)
            })
            .collect();
        // Centre line: the row(s) nearest y = 0.
        let dmin = rest
            .iter()
            .map(|p| p[1].abs())
            .fold(f64::INFINITY, f64::min);
        let mut centreline: Vec<u32> = (0..n as u32)
            .filter(|&v| {
                plate_node[v as usize] && (rest[v as usize][1].abs() - dmin).abs() < 1e-6 * h
            })
            .collect();
        centreline.sort_by(|&a, &b| rest[a as usize][0].total_cmp(&rest[b as usize][0]));
        // Trailing edge: x0 > L − Δs/2; each node weighted by its row's spanwise share.
        let rows_used: Vec<u32> = {
            let mut r: Vec<u32> = (0..n).filter(|&v| plate_node[v]).map(|v| row[v]).collect();
            r.sort_unstable();
            r.dedup();
            r
        };
        let (rmin, rmax) = (rows_used[0], rows_used[rows_used.len() - 1]);
        let trailing_edge: Vec<u32> = (0..n as u32)
            .filter(|&v| rest[v as usize][0] > length - 0.5 * ds)
            .collect();
        let raw: Vec<f64> = trailing_edge
            .iter()
            .map(|&v| {
                let r = row[v as usize];
                let up = neighbour(v as usize, 1).is_some() || neighbour(v as usize, 2).is_some();
                let down = neighbour(v as usize, 4).is_some() || neighbour(v as usize, 5).is_some();
                if r == rmin || r == rmax || !(up && down) {
                    0.5
                } else {
                    1.0
                }
            })
            .collect();
        let total: f64 = raw.iter().sum();
        let trailing_weight = raw.iter().map(|w| w / total).collect();
        let width_of = |x0: f64, x1: f64| {
            let ys: Vec<f64> = rest
                .iter()
                .zip(&plate_node)
                .filter(|(p, &k)| k && p[0] >= x0 && p[0] <= x1)
                .map(|(p, _)| p)
                .map(|p| p[1])
                .collect();
            ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                - ys.iter().cloned().fold(f64::INFINITY, f64::min)
        };
        Ok(Lattice {
            spacing: ds,
            row_pitch: h,
            length,
            width_leading: width_of(-ds, 0.5 * ds),
            width_trailing: width_of(length - 0.5 * ds, length + ds),
            area: tri_area * triangles.len() as f64,
            taper_ratio: shape.taper_ratio,
            rest,
            mass,
            thickness,
            row,
            links,
            link_rest,
            link_k,
            bends,
            bend_k,
            bend_along_x,
            triangles,
            prescribed,
            plate_node,
            ghost_partner,
            centreline,
            trailing_edge,
            trailing_weight,
            clamp_x: 0.0,
        })
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.rest.len()
    }

    /// Whether the lattice has no nodes (never, once built).
    pub fn is_empty(&self) -> bool {
        self.rest.is_empty()
    }

    /// Free length L_f = L − x_c of the cantilever beyond the clamp line.
    pub fn free_length(&self) -> f64 {
        self.length - self.clamp_x
    }
}
