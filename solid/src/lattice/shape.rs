//! Which triangles of the infinite triangular lattice form the plate: a rectangle of any
//! aspect ratio or a trapezoid of width ratio w_R (seed §2.2.1–2.2.2).
//!
//! Rows run along x with pitch h = Δs √3/2; odd rows are shifted by Δs/2. Node x positions
//! are offset by −Δs/4 so that the area-equivalent plate (each node owning the part of its
//! barycentric cell that lies in the plate) spans exactly 0 ≤ x ≤ L: the zig-zag ends of the
//! rows average out.

use shared::spec::{Shape, SwimmerSpec};

/// The plan-form and lattice spacing, resolved to whole numbers of spacings and rows.
#[derive(Debug, Clone, PartialEq)]
pub struct LatticeShape {
    /// Rectangle or trapezoid.
    pub shape: Shape,
    /// Plate length L (area-equivalent, = n Δs).
    pub length: f64,
    /// Leading-edge width asked for, w_l.
    pub leading_width: f64,
    /// Trailing-edge width asked for, w_t.
    pub trailing_width: f64,
    /// Node spacing Δs actually used (L / n).
    pub spacing: f64,
    /// Number of spacings n along L.
    pub columns: usize,
    /// Taper ratio a of eq. (28).
    pub taper_ratio: f64,
    /// Factor on the bending units of the sloped trapezoid edges.
    pub sloped_edge_factor: f64,
}

impl LatticeShape {
    /// Resolves the spec: Δs is rounded so that L is a whole number n ≥ 3 of spacings.
    pub fn from_spec(s: &SwimmerSpec) -> LatticeShape {
        let columns = ((s.length / s.node_spacing).round() as usize).max(3);
        LatticeShape {
            shape: s.shape,
            length: s.length,
            leading_width: s.leading_width(),
            trailing_width: s.trailing_width(),
            spacing: s.length / columns as f64,
            columns,
            taper_ratio: s.taper_ratio,
            sloped_edge_factor: s.sloped_edge_factor,
        }
    }

    /// Row pitch h = Δs √3 / 2.
    pub fn row_pitch(&self) -> f64 {
        self.spacing * 3f64.sqrt() / 2.0
    }

    /// Number of rows that best spans `width` (at least 2).
    pub fn rows_for(&self, width: f64) -> usize {
        ((width / self.row_pitch()).round() as usize + 1).max(2)
    }

    /// Lattice sites as (i, j) → (x, y), the triangles (as site triples) of the plate, and the
    /// ghost triangles that join the plate to one ghost column upstream of the leading edge.
    /// Site (i, j) sits at x = (i − 5/4 + (j mod 2)/2) Δs, y = j h − y_mid; column i = 0 is the
    /// ghost column (x = −1.25 Δs or −0.75 Δs), never part of the plate.
    pub(crate) fn sites_and_triangles(&self) -> SiteSet {
        let h = self.row_pitch();
        let ds = self.spacing;
        let wmax = self.leading_width.max(self.trailing_width);
        let rows = match self.shape {
            Shape::Rectangle => self.rows_for(self.leading_width),
            Shape::Trapezoid => self.rows_for(wmax),
        };
        let cols = self.columns + 2;
        let y_mid = 0.5 * (rows - 1) as f64 * h;
        let pos = |i: usize, j: usize| -> [f64; 2] {
            let shift = if j % 2 == 1 { 0.5 } else { 0.0 };
            [(i as f64 - 1.25 + shift) * ds, j as f64 * h - y_mid]
        };
        let (l, wl, wt) = (self.length, self.leading_width, self.trailing_width);
        let inside = |c: [f64; 2]| -> bool {
            match self.shape {
                Shape::Rectangle => true,
                Shape::Trapezoid => {
                    let t = (c[0] / l).clamp(0.0, 1.0);
                    let half = 0.5 * (wl + (wt - wl) * t);
                    c[0] >= -0.25 * ds && c[0] <= l + 0.25 * ds && c[1].abs() <= half
                }
            }
        };
        let mut triangles = Vec::new();
        let mut ghost_triangles = Vec::new();
        for j in 0..rows.saturating_sub(1) {
            for i in 0..cols {
                // Up triangle (p, E, NE) and down triangle (p, NE, NW), p in row j.
                let (ne, nw) = if j % 2 == 0 {
                    (i as isize, i as isize - 1)
                } else {
                    (i as isize + 1, i as isize)
                };
                let mut push = |a: (usize, usize), b: (usize, isize), c: (usize, isize)| {
                    if b.1 < 0 || c.1 < 0 || b.1 as usize >= cols || c.1 as usize >= cols {
                        return;
                    }
                    let tri = [a, (b.1 as usize, b.0), (c.1 as usize, c.0)];
                    let p: Vec<[f64; 2]> = tri.iter().map(|&(ii, jj)| pos(ii, jj)).collect();
                    let cen = [
                        (p[0][0] + p[1][0] + p[2][0]) / 3.0,
                        (p[0][1] + p[1][1] + p[2][1]) / 3.0,
                    ];
                    if tri.iter().any(|s| s.0 == 0) {
                        ghost_triangles.push(tri);
                    } else if inside(cen) {
                        triangles.push(tri);
                    }
                };
                push((i, j), (j, i as isize + 1), (j + 1, ne));
                push((i, j), (j + 1, ne), (j + 1, nw));
            }
        }
        SiteSet {
            rows,
            cols,
            positions: (0..rows)
                .flat_map(|j| (0..cols).map(move |i| (i, j)))
                .map(|(i, j)| pos(i, j))
                .collect(),
            triangles,
            ghost_triangles,
        }
    }
}

/// All candidate sites (row-major, `cols` per row) and the plate's triangles.
pub(crate) struct SiteSet {
    pub rows: usize,
    pub cols: usize,
    pub positions: Vec<[f64; 2]>,
    /// Each triangle as three (i, j) sites.
    pub triangles: Vec<[(usize, usize); 3]>,
    /// Triangles with a vertex in the ghost column (kept only where their other vertices are
    /// plate nodes).
    pub ghost_triangles: Vec<[(usize, usize); 3]>,
}
