//! The slow, obvious twin of the fast kernel: full populations f_i (not deviations), one
//! `[f64; 19]` per node, two arrays, pull streaming with periodic wrap by `rem_euclid`, and the
//! collision of eqs. 6–7 written with tensor loops straight from the equations. It shares no
//! code with the fast path beyond the velocity set, so agreement between the two tests both.

use crate::lattice::{C, CS2, Q, W};

/// A periodic box of full populations.
#[derive(Debug, Clone)]
pub struct ReferenceLattice {
    /// Node counts.
    pub dims: [usize; 3],
    /// f_i per node, x fastest.
    pub f: Vec<[f64; Q]>,
    /// λ of eq. 8.
    pub lambda: f64,
    /// λ_ν of eq. 9.
    pub lambda_nu: f64,
    /// Body-force density.
    pub force: [f64; 3],
}

impl ReferenceLattice {
    /// Node index of (x, y, z), wrapped periodically.
    pub fn node(&self, p: [i64; 3]) -> usize {
        let w: Vec<usize> = (0..3)
            .map(|a| p[a].rem_euclid(self.dims[a] as i64) as usize)
            .collect();
        w[0] + self.dims[0] * (w[1] + self.dims[1] * w[2])
    }

    /// Eq. 6–7 at one node, with the force terms described in crate::collision.
    pub fn collide_node(&self, f: &[f64; Q]) -> [f64; Q] {
        let rho: f64 = f.iter().sum();
        let mut j = [0.0; 3];
        let mut pi = [[0.0; 3]; 3];
        for i in 0..Q {
            for a in 0..3 {
                j[a] += f[i] * f64::from(C[i][a]);
                for b in 0..3 {
                    pi[a][b] += f[i] * f64::from(C[i][a] * C[i][b]);
                }
            }
        }
        let u: Vec<f64> = (0..3).map(|a| (j[a] + 0.5 * self.force[a]) / rho).collect();
        let delta = |a: usize, b: usize| if a == b { 1.0 } else { 0.0 };
        let mut q = [[0.0; 3]; 3];
        for a in 0..3 {
            for b in 0..3 {
                let s = u[a] * self.force[b] + u[b] * self.force[a];
                q[a][b] = pi[a][b] - (rho * CS2 * delta(a, b) + rho * u[a] * u[b]) + 0.5 * s;
            }
        }
        let tr = q[0][0] + q[1][1] + q[2][2];
        let mut a2 = [[0.0; 3]; 3];
        for a in 0..3 {
            for b in 0..3 {
                let dev = q[a][b] - tr / 3.0 * delta(a, b);
                let relaxed =
                    (1.0 + self.lambda) * dev + (1.0 + self.lambda_nu) * tr / 3.0 * delta(a, b);
                let s = u[a] * self.force[b] + u[b] * self.force[a];
                a2[a][b] = rho * u[a] * u[b] + relaxed + 0.5 * s;
            }
        }
        let mut out = [0.0; Q];
        for i in 0..Q {
            let c = [f64::from(C[i][0]), f64::from(C[i][1]), f64::from(C[i][2])];
            let mut jc = 0.0;
            let mut h2 = 0.0;
            for a in 0..3 {
                jc += (rho * u[a] + 0.5 * self.force[a]) * c[a];
                for b in 0..3 {
                    h2 += a2[a][b] * (c[a] * c[b] - CS2 * delta(a, b));
                }
            }
            out[i] = W[i] * (rho + jc / CS2 + h2 / (2.0 * CS2 * CS2));
        }
        out
    }

    /// One step: collide every node (eq. 11), then pull-stream (eq. 12).
    pub fn step(&mut self) {
        let post: Vec<[f64; Q]> = self.f.iter().map(|f| self.collide_node(f)).collect();
        let [nx, ny, nz] = self.dims;
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let here = x + nx * (y + ny * z);
                    for i in 0..Q {
                        let from = self.node([
                            x as i64 - i64::from(C[i][0]),
                            y as i64 - i64::from(C[i][1]),
                            z as i64 - i64::from(C[i][2]),
                        ]);
                        self.f[here][i] = post[from][i];
                    }
                }
            }
        }
    }
}
