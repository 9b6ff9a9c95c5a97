//! An independent continuum reference for the plate: the linear Kirchhoff plate (rigidity D,
//! Poisson ν) on the trapezoid 0 ≤ x ≤ L, |y| ≤ h(x) = ½ [w_l + (w_t − w_l) x/L], clamped at
//! x = 0 (w = ∂w/∂x = 0) and free on the other edges, solved by the Ritz method.
//!
//! Trial functions φ_mn = ξ² P_m(2ξ − 1) P_2n(y/h(x)) (ξ = x/L, P Legendre polynomials; even in
//! y for the symmetric loads used here) satisfy the clamped conditions; the free-edge
//! conditions are natural. The coefficients minimise
//! U = D/2 ∫ [(w_xx + w_yy)² − 2(1 − ν)(w_xx w_yy − w_xy²)] dA − ∫ q w ds − ∫ p w dA,
//! with Gauss–Legendre quadrature (40 × 40 points) on the mapped square. It shares no code
//! with the lattice model and is used to calibrate the sloped-edge bending units of §2.2.2
//! ([`crate::statics::calibrate_sloped_edges`]) and to test the plate.
//!
//! The dense solve is nalgebra's Cholesky factorisation. The Legendre recurrence is written
//! here because the basis needs P_n with its first two derivatives, and the Gauss–Legendre rule
//! finds its nodes with the same recurrence (Newton on P_40): nalgebra has neither.

use nalgebra::{Cholesky, DMatrix, DVector};

/// Legendre P_n(t) and its first two derivatives.
fn legendre(n: usize, t: f64) -> (f64, f64, f64) {
    if n == 0 {
        return (1.0, 0.0, 0.0);
    }
    let (mut p0, mut p1) = (1.0, t);
    let (mut d0, mut d1) = (0.0, 1.0);
    let (mut s0, mut s1) = (0.0, 0.0);
    for k in 1..n {
        let kf = k as f64;
        let p2 = ((2.0 * kf + 1.0) * t * p1 - kf * p0) / (kf + 1.0);
        let d2 = d0 + (2.0 * kf + 1.0) * p1;
        let s2 = s0 + (2.0 * kf + 1.0) * d1;
        (p0, p1, d0, d1, s0, s1) = (p1, p2, d1, d2, s1, s2);
    }
    (p1, d1, s1)
}

/// Gauss–Legendre nodes and weights on [−1, 1].
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut t = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            for _ in 0..100 {
                let (p, dp, _) = legendre(n, t);
                let dt = p / dp;
                t -= dt;
                if dt.abs() < 1e-16 {
                    break;
                }
            }
            let (_, dp, _) = legendre(n, t);
            (t, 2.0 / ((1.0 - t * t) * dp * dp))
        })
        .collect()
}

/// The plate problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrapezoidPlate {
    /// Length L.
    pub length: f64,
    /// Leading-edge (clamped) width w_l.
    pub leading_width: f64,
    /// Trailing-edge width w_t.
    pub trailing_width: f64,
    /// Plate rigidity D.
    pub rigidity: f64,
    /// Poisson ratio ν.
    pub poisson: f64,
}

/// A solved deflection field.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateSolution {
    plate: TrapezoidPlate,
    nx: usize,
    ny: usize,
    coefficients: Vec<f64>,
}

impl TrapezoidPlate {
    fn half_width(&self, x: f64) -> f64 {
        0.5 * (self.leading_width + (self.trailing_width - self.leading_width) * x / self.length)
    }

    /// (φ, φ_xx, φ_yy, φ_xy) of every trial function at (x, y), with η = y/h(x).
    fn basis(&self, nx: usize, ny: usize, x: f64, y: f64, out: &mut Vec<[f64; 4]>) {
        out.clear();
        let l = self.length;
        let hp = 0.5 * (self.trailing_width - self.leading_width) / l;
        let xi = x / l;
        let h = self.half_width(x);
        let eta = y / h;
        let ex = -eta * hp / h;
        let exx = 2.0 * eta * hp * hp / (h * h);
        for m in 0..nx {
            let (pm, dpm, spm) = legendre(m, 2.0 * xi - 1.0);
            let f = xi * xi * pm;
            let fx = (2.0 * xi * pm + 2.0 * xi * xi * dpm) / l;
            let fxx = (2.0 * pm + 8.0 * xi * dpm + 4.0 * xi * xi * spm) / (l * l);
            for n in 0..ny {
                let (g, ge, gee) = legendre(2 * n, eta);
                let pxx = fxx * g + 2.0 * fx * ge * ex + f * (gee * ex * ex + ge * exx);
                let pyy = f * gee / (h * h);
                let pxy = fx * ge / h + f * (gee * ex / h - ge * hp / (h * h));
                out.push([f * g, pxx, pyy, pxy]);
            }
        }
    }

    /// Solves for a total end line load `end_load` spread uniformly over x = L and a uniform
    /// pressure `pressure`, with `nx` × `ny` trial functions.
    ///
    /// # Panics
    /// When round-off leaves the Ritz stiffness not positive definite (its condition grows with
    /// the number of trial functions).
    pub fn solve(&self, end_load: f64, pressure: f64, nx: usize, ny: usize) -> PlateSolution {
        let nb = nx * ny;
        let (l, d, nu) = (self.length, self.rigidity, self.poisson);
        let q = gauss_legendre(40);
        // Only the lower triangle of K is assembled: the Cholesky factorisation reads no more.
        let mut k = DMatrix::<f64>::zeros(nb, nb);
        let mut f = DVector::<f64>::zeros(nb);
        let mut b = Vec::with_capacity(nb);
        for &(tx, wx) in &q {
            let x = 0.5 * l * (tx + 1.0);
            let h = self.half_width(x);
            for &(ty, wy) in &q {
                let wgt = wx * wy * 0.5 * l * h;
                self.basis(nx, ny, x, h * ty, &mut b);
                for i in 0..nb {
                    let bi = b[i];
                    f[i] += pressure * bi[0] * wgt;
                    for j in i..nb {
                        let bj = b[j];
                        let e = (bi[1] + bi[2]) * (bj[1] + bj[2])
                            - (1.0 - nu) * (bi[1] * bj[2] + bi[2] * bj[1] - 2.0 * bi[3] * bj[3]);
                        k[(j, i)] += d * e * wgt;
                    }
                }
            }
        }
        let wt = self.trailing_width;
        for &(ty, wy) in &q {
            self.basis(nx, ny, l, 0.5 * wt * ty, &mut b);
            for (fi, bi) in f.iter_mut().zip(&b) {
                *fi += end_load / wt * bi[0] * wy * 0.5 * wt;
            }
        }
        // Positive definite: the energy of every trial function is positive because each one is
        // clamped at x = 0 (no rigid-body motion is left).
        let coefficients = Cholesky::new(k)
            .expect("the Ritz stiffness of a clamped plate is positive definite")
            .solve(&f);
        PlateSolution {
            plate: *self,
            nx,
            ny,
            coefficients: coefficients.as_slice().to_vec(),
        }
    }
}

impl PlateSolution {
    /// Deflection w(x, y).
    pub fn deflection(&self, x: f64, y: f64) -> f64 {
        let mut b = Vec::with_capacity(self.coefficients.len());
        self.plate.basis(self.nx, self.ny, x, y, &mut b);
        b.iter()
            .zip(&self.coefficients)
            .map(|(bi, a)| bi[0] * a)
            .sum()
    }
}
