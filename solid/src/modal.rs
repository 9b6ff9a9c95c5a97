//! Natural frequencies in vacuum from the linearised stiffness and the lumped masses.
//!
//! At the flat, unstressed rest state the out-of-plane (z) motion decouples exactly from the
//! in-plane motion (the springs' z-stiffness is second order, in-plane forces do not depend on
//! z to first order), so the bending modes solve K_zz φ = ω² M φ over the nodes whose z is not
//! prescribed. K_zz is built column by column from central differences of the plate's own
//! force routine (the forces are odd in z, so the difference is exact to O(ε²)). The lowest
//! eigenpairs come from a Cholesky factorisation of M^{-1/2} K M^{-1/2} and subspace (inverse)
//! iteration with Rayleigh–Ritz.
//!
//! The factorisation, the orthonormalisation (QR) and the small Ritz eigenproblem are
//! nalgebra's; only the subspace iteration around them is written here, because nalgebra solves
//! the full dense eigenproblem alone, O(n³) in the free nodes, where the few lowest modes are
//! wanted of plates with thousands of nodes.

use crate::forces;
use crate::lattice::Lattice;
use nalgebra::{Cholesky, DMatrix, SymmetricEigen};

/// The first `count` angular frequencies ω_n (rad per fluid step), ascending, and mode shapes
/// (z per free node, mass-normalised), with the ids of the free nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Modes {
    /// ω_n.
    pub omega: Vec<f64>,
    /// Free (unprescribed) node ids; mode vectors are indexed like this list.
    pub nodes: Vec<u32>,
    /// Mode shapes φ_n (z displacement of each free node), signed so that the largest
    /// displacement is positive.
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
        .map(|y| oriented(y.iter().zip(&s).map(|(yi, si)| yi * si).collect()))
        .collect();
    Modes {
        omega: values.iter().map(|l| l.max(0.0).sqrt()).collect(),
        nodes: free,
        shapes,
    }
}

/// Lowest `count` eigenpairs (all n when `count` > n) of the symmetric positive definite `a`
/// (n × n, row-major), eigenvalues ascending, eigenvectors of unit length with their largest-magnitude component
/// positive.
pub fn lowest_eigenpairs(a: &[f64], n: usize, count: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    let count = count.min(n);
    let a = DMatrix::from_row_slice(n, n, a);
    // A plate clamped somewhere has a positive definite stiffness; a pivot that round-off takes
    // to zero or below is replaced by a tiny positive one so the iteration stays finite.
    let l = Cholesky::new_with_substitute(a.clone(), 1e-300)
        .expect("a positive substitute pivot always has a square root");
    let p = (2 * count).max(count + 4).min(n);
    // Deterministic start vectors.
    let mut x = DMatrix::from_fn(n, p, |i, j| {
        ((i + 1) as f64 * (j + 1) as f64 * 0.7548776662).sin() + if j == 0 { 1.0 } else { 0.0 }
    });
    let mut values = vec![0.0; p];
    for _ in 0..300 {
        l.solve_mut(&mut x);
        x = x.qr().q();
        // Rayleigh–Ritz: H = Xᵀ A X, symmetrised against round-off.
        let h = x.transpose() * (&a * &x);
        let h = (&h + h.transpose()) * 0.5;
        let ritz = SymmetricEigen::new(h);
        let mut order: Vec<usize> = (0..p).collect();
        order.sort_by(|&i, &j| ritz.eigenvalues[i].total_cmp(&ritz.eigenvalues[j]));
        let rotation = DMatrix::from_fn(p, p, |i, k| ritz.eigenvectors[(i, order[k])]);
        let newvals: Vec<f64> = order.iter().map(|&k| ritz.eigenvalues[k]).collect();
        let done = (0..count).all(|k| (newvals[k] - values[k]).abs() <= 1e-13 * newvals[k].abs());
        x = &x * rotation;
        values = newvals;
        if done {
            break;
        }
    }
    values.truncate(count);
    let vectors = x
        .column_iter()
        .take(count)
        .map(|c| oriented(c.iter().copied().collect()))
        .collect();
    (values, vectors)
}

/// `v` or −v, whichever has its largest-magnitude component positive: an eigenvector's sign is
/// arbitrary, and this one does not depend on the eigensolver's.
fn oriented(mut v: Vec<f64>) -> Vec<f64> {
    let big = v
        .iter()
        .fold(0.0f64, |m, x| if x.abs() > m.abs() { *x } else { m });
    if big < 0.0 {
        v.iter_mut().for_each(|x| *x = -*x);
    }
    v
}
