//! Natural frequencies in vacuum from the linearised stiffness and the lumped masses.
//!
//! At the flat, unstressed rest state the out-of-plane (z) motion decouples exactly from the
//! in-plane motion (the springs' z-stiffness is second order, in-plane forces do not depend on
//! z to first order), so the bending modes solve K_zz φ = ω² M φ over the nodes whose z is not
//! prescribed. K_zz is built column by column from central differences of the plate's own
//! force routine (the forces are odd in z, so the difference is exact to O(ε²)). The lowest
//! eigenpairs come from a Cholesky factorisation of M^{-1/2} K M^{-1/2} and subspace (inverse)
//! iteration with Rayleigh–Ritz.

use crate::forces;
use crate::lattice::Lattice;

/// The first `count` angular frequencies ω_n (rad per fluid step), ascending, and mode shapes
/// (z per free node, mass-normalised), with the ids of the free nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Modes {
    /// ω_n.
    pub omega: Vec<f64>,
    /// Free (unprescribed) node ids; mode vectors are indexed like this list.
    pub nodes: Vec<u32>,
    /// Mode shapes φ_n (z displacement of each free node).
    pub shapes: Vec<Vec<f64>>,
}

/// Out-of-plane stiffness matrix (dense, row-major) over the free nodes.
pub fn bending_stiffness(lattice: &Lattice, free: &[u32]) -> Vec<f64> {
    let n = free.len();
    let mut k = vec![0.0; n * n];
    let mut pos = lattice.rest.clone();
    let mut fp = vec![[0.0; 3]; lattice.len()];
    let mut fm = vec![[0.0; 3]; lattice.len()];
    let eps = 1e-4 * lattice.spacing;
    let forces_at = |pos: &[[f64; 3]], f: &mut [[f64; 3]]| {
        for v in f.iter_mut() {
            *v = [0.0; 3];
        }
        forces::add_stretch_forces(&lattice.links, &lattice.link_rest, &lattice.link_k, pos, f);
        forces::add_bend_forces(&lattice.bends, &lattice.bend_k, pos, f);
    };
    for (c, &v) in free.iter().enumerate() {
        pos[v as usize][2] = eps;
        forces_at(&pos, &mut fp);
        pos[v as usize][2] = -eps;
        forces_at(&pos, &mut fm);
        pos[v as usize][2] = 0.0;
        for (r, &u) in free.iter().enumerate() {
            k[r * n + c] = -(fp[u as usize][2] - fm[u as usize][2]) / (2.0 * eps);
        }
    }
    // Symmetrise the round-off.
    for r in 0..n {
        for c in 0..r {
            let a = 0.5 * (k[r * n + c] + k[c * n + r]);
            k[r * n + c] = a;
            k[c * n + r] = a;
        }
    }
    k
}

/// The first `count` bending modes of the plate clamped at its prescribed nodes.
pub fn bending_modes(lattice: &Lattice, count: usize) -> Modes {
    let free: Vec<u32> = (0..lattice.len() as u32)
        .filter(|&v| !lattice.prescribed[v as usize])
        .collect();
    let n = free.len();
    let mut a = bending_stiffness(lattice, &free);
    let s: Vec<f64> = free
        .iter()
        .map(|&v| 1.0 / lattice.mass[v as usize].sqrt())
        .collect();
    for r in 0..n {
        for c in 0..n {
            a[r * n + c] *= s[r] * s[c];
        }
    }
    let (values, vectors) = lowest_eigenpairs(&a, n, count);
    let shapes = vectors
        .into_iter()
        .map(|y| y.iter().zip(&s).map(|(yi, si)| yi * si).collect())
        .collect();
    Modes {
        omega: values.iter().map(|l| l.max(0.0).sqrt()).collect(),
        nodes: free,
        shapes,
    }
}

/// Lowest `count` eigenpairs of the symmetric positive definite `a` (n × n, row-major).
pub fn lowest_eigenpairs(a: &[f64], n: usize, count: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    // Cholesky a = L Lᵀ.
    let mut l = a.to_vec();
    for j in 0..n {
        let mut d = l[j * n + j];
        for k in 0..j {
            d -= l[j * n + k] * l[j * n + k];
        }
        let d = d.max(1e-300).sqrt();
        l[j * n + j] = d;
        for i in j + 1..n {
            let mut s = l[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            l[i * n + j] = s / d;
        }
    }
    let solve = |b: &mut [f64]| {
        for i in 0..n {
            let mut s = b[i];
            for k in 0..i {
                s -= l[i * n + k] * b[k];
            }
            b[i] = s / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for k in i + 1..n {
                s -= l[k * n + i] * b[k];
            }
            b[i] = s / l[i * n + i];
        }
    };
    let p = (2 * count).max(count + 4).min(n);
    // Deterministic start vectors.
    let mut x: Vec<Vec<f64>> = (0..p)
        .map(|j| {
            (0..n)
                .map(|i| {
                    ((i + 1) as f64 * (j + 1) as f64 * 0.7548776662).sin()
                        + if j == 0 { 1.0 } else { 0.0 }
                })
                .collect()
        })
        .collect();
    let mut values = vec![0.0; p];
    for _ in 0..300 {
        for v in x.iter_mut() {
            solve(v);
        }
        orthonormalise(&mut x);
        // Rayleigh–Ritz: H = Xᵀ A X.
        let ax: Vec<Vec<f64>> = x.iter().map(|v| matvec(a, n, v)).collect();
        let mut h = vec![0.0; p * p];
        for i in 0..p {
            for j in 0..p {
                h[i * p + j] = dotv(&x[i], &ax[j]);
            }
        }
        let (vals, vecs) = jacobi(&mut h, p);
        let mut order: Vec<usize> = (0..p).collect();
        order.sort_by(|&i, &j| vals[i].total_cmp(&vals[j]));
        let newx: Vec<Vec<f64>> = order
            .iter()
            .map(|&k| {
                let mut v = vec![0.0; n];
                for (i, xi) in x.iter().enumerate() {
                    let c = vecs[i * p + k];
                    for (vv, xv) in v.iter_mut().zip(xi) {
                        *vv += c * xv;
                    }
                }
                v
            })
            .collect();
        let newvals: Vec<f64> = order.iter().map(|&k| vals[k]).collect();
        let done = (0..count).all(|k| (newvals[k] - values[k]).abs() <= 1e-13 * newvals[k].abs());
        x = newx;
        values = newvals;
        if done {
            break;
        }
    }
    x.truncate(count);
    values.truncate(count);
    (values, x)
}

fn matvec(a: &[f64], n: usize, v: &[f64]) -> Vec<f64> {
    (0..n).map(|i| dotv(&a[i * n..(i + 1) * n], v)).collect()
}

fn dotv(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn orthonormalise(x: &mut [Vec<f64>]) {
    for i in 0..x.len() {
        for j in 0..i {
            let d = dotv(&x[i], &x[j]);
            let (head, tail) = x.split_at_mut(i);
            for (a, b) in tail[0].iter_mut().zip(&head[j]) {
                *a -= d * b;
            }
        }
        let norm = dotv(&x[i], &x[i]).sqrt();
        for a in x[i].iter_mut() {
            *a /= norm;
        }
    }
}

/// Cyclic Jacobi eigen-decomposition of the small symmetric `h` (p × p); returns the
/// eigenvalues and the eigenvectors as columns.
fn jacobi(h: &mut [f64], p: usize) -> (Vec<f64>, Vec<f64>) {
    let mut v = vec![0.0; p * p];
    for i in 0..p {
        v[i * p + i] = 1.0;
    }
    for _ in 0..100 {
        let off: f64 = (0..p)
            .flat_map(|i| (0..p).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| h[i * p + j] * h[i * p + j])
            .sum();
        if off < 1e-30 {
            break;
        }
        for pi in 0..p {
            for q in pi + 1..p {
                let apq = h[pi * p + q];
                if apq.abs() < 1e-300 {
                    continue;
                }
                let theta = (h[q * p + q] - h[pi * p + pi]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..p {
                    let hkp = h[k * p + pi];
                    let hkq = h[k * p + q];
                    h[k * p + pi] = c * hkp - s * hkq;
                    h[k * p + q] = s * hkp + c * hkq;
                }
                for k in 0..p {
                    let hpk = h[pi * p + k];
                    let hqk = h[q * p + k];
                    h[pi * p + k] = c * hpk - s * hqk;
                    h[q * p + k] = s * hpk + c * hqk;
                }
                for k in 0..p {
                    let vkp = v[k * p + pi];
                    let vkq = v[k * p + q];
                    v[k * p + pi] = c * vkp - s * vkq;
                    v[k * p + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ((0..p).map(|i| h[i * p + i]).collect(), v)
}
