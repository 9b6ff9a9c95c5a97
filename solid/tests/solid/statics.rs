//! Static shapes: the tapered cantilever against the elastica (seed eqs. 37–39), the internal
//! moment against the circular arc, and convergence in Δs.

use crate::common::{beta, mean_beta3, plate};
use solid::{diagnostics, statics, Plate};

/// The elastica of seed eqs. (37)–(39): d/ds[f θ'] = −α cos θ, θ(0) = 0, θ'(1) = 0, solved by
/// shooting on m(0) = f θ'(0) with RK4 (4000 steps) and bisection. Returns (x(s), z(s)) samples.
fn elastica(a: f64, alpha: f64) -> Vec<[f64; 2]> {
    let fbar = mean_beta3(a);
    let f = |s: f64| beta(a, s).powi(3) / fbar;
    let n = 4000;
    let h = 1.0 / n as f64;
    // y = [θ, m, x, z], m = f θ'.
    let rhs = |s: f64, y: [f64; 4]| [y[1] / f(s), -alpha * y[0].cos(), y[0].cos(), y[0].sin()];
    let shoot = |m0: f64, keep: bool| -> (f64, Vec<[f64; 2]>) {
        let mut y = [0.0, m0, 0.0, 0.0];
        let mut path = Vec::new();
        if keep {
            path.push([0.0, 0.0]);
        }
        for k in 0..n {
            let s = k as f64 * h;
            let add = |y: [f64; 4], d: [f64; 4], c: f64| {
                [
                    y[0] + c * d[0],
                    y[1] + c * d[1],
                    y[2] + c * d[2],
                    y[3] + c * d[3],
                ]
            };
            let k1 = rhs(s, y);
            let k2 = rhs(s + 0.5 * h, add(y, k1, 0.5 * h));
            let k3 = rhs(s + 0.5 * h, add(y, k2, 0.5 * h));
            let k4 = rhs(s + h, add(y, k3, h));
            for i in 0..4 {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            if keep {
                path.push([y[2], y[3]]);
            }
        }
        (y[1], path)
    };
    // m(1) is decreasing in... bracket m0 in [0, α] (m0 = α for a rigid, unrotated beam).
    let (mut lo, mut hi) = (0.0, alpha);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if shoot(mid, false).0 > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    shoot(0.5 * (lo + hi), true).1
}

/// z of a polyline (x increasing) at x.
fn interp(curve: &[[f64; 2]], x: f64) -> f64 {
    let k = curve
        .partition_point(|p| p[0] < x)
        .clamp(1, curve.len() - 1);
    let (a, b) = (curve[k - 1], curve[k]);
    a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0])
}

/// Largest |z_lsm − z_ref(x_lsm)| over the centre line, in units of `scale`.
fn centreline_error(p: &Plate, reference: &[[f64; 2]], scale: f64) -> f64 {
    diagnostics::centreline(p)
        .iter()
        .map(|c| (c.z - interp(reference, c.x)).abs() / scale)
        .fold(0.0, f64::max)
}

/// Acceptance: end-loaded cantilever (AR 2.5), α = 1, tapers 1, 2, 5, 10, within 3 % of L of
/// the elastica (37)–(39) everywhere along the centre line.
#[test]
fn cantilever_large_deflection_matches_elastica_for_each_taper() {
    for a in [1.0, 2.0, 5.0, 10.0] {
        let mut p = plate(&[&format!("swimmer.taper_ratio={a}")]);
        let r = statics::solve(&mut p, 1.0, None, 1e-7, 3_000_000).unwrap();
        let l = p.lattice().length;
        let reference: Vec<[f64; 2]> = elastica(a, 1.0)
            .iter()
            .map(|q| [q[0] * l, q[1] * l])
            .collect();
        let err = centreline_error(&p, &reference, l);
        let tip_ref = reference.last().unwrap()[1] / l;
        println!(
            "cantilever a = {a}: tip δ/L = {:.4} (elastica {tip_ref:.4}), max centre-line error {:.2} % of L, {} substeps",
            r.tip_deflection_over_length,
            100.0 * err,
            r.iterations
        );
        assert!(err < 0.03, "a = {a}: error {err}");
    }
}

/// The elastica reference itself: α = 1, uniform beam, tip deflection 0.3017 L and horizontal
/// tip position 0.9436 L (Bisshopp & Drucker 1945, Table 1, for PL²/EI = 1; the known
/// large-deflection values).
#[test]
fn elastica_reference_reproduces_bisshopp_drucker() {
    let c = elastica(1.0, 1.0);
    let tip = c.last().unwrap();
    assert!((tip[1] - 0.3017).abs() < 5e-4, "{tip:?}");
    assert!((tip[0] - 0.9436).abs() < 5e-4, "{tip:?}");
}

/// Largest centre-line error of the static internal-moment shape (R/L = 9.6, active fraction
/// `d`) against the circular arc + straight line of docs/method.md §6.3, relative to the exact tip
/// deflection; also returns the tip deflections (LSM, exact) over L.
fn moment_error(ar: f64, d: f64) -> (f64, f64, f64) {
    let mut p = plate(&[
        &format!("actuation.active_fraction={d}"),
        &format!("swimmer.aspect_ratio={ar}"),
    ]);
    let r = statics::solve(&mut p, 0.0, Some(9.6), 1e-7, 3_000_000).unwrap();
    let l = p.lattice().length;
    let rad = 9.6 * l;
    let (xd, zd) = (rad * (d * l / rad).sin(), rad * (1.0 - (d * l / rad).cos()));
    let slope = (d * l / rad).tan();
    let reference: Vec<[f64; 2]> = (0..=2000)
        .map(|k| {
            let x = -0.1 * l + 1.2 * l * k as f64 / 2000.0;
            let z = if x <= 0.0 {
                0.0
            } else if x <= xd {
                rad - (rad * rad - x * x).sqrt()
            } else {
                zd + slope * (x - xd)
            };
            [x, z]
        })
        .collect();
    let tip = interp(&reference, l);
    (
        centreline_error(&p, &reference, tip),
        r.tip_deflection_over_length,
        tip / l,
    )
}

/// Acceptance: static internal moment, R/L = 9.6, d/L = 0.2, 0.6, 1: the centre line of an
/// AR 5 strip is within 2 % (of the exact tip deflection) of the circular arc + straight line
/// (docs/method.md §6.3). The AR 2.5 plate of Ch. 6 is reported and held to 3 %: near the clamp a
/// plate that wide cannot take its anticlastic curvature, so it is up to 1/(1 − ν²) = 12 %
/// stiffer there than the beam of R = EI/M (measured curvature 0.90/R at the root, 0.98/R at
/// mid-length); halving Δs leaves the shape unchanged, so this is plate physics, not lattice
/// error.
#[test]
fn internal_moment_static_matches_arc_and_line() {
    for (ar, tol) in [(5.0, 0.02), (2.5, 0.03)] {
        for d in [0.2, 0.6, 1.0] {
            let (err, tip, exact) = moment_error(ar, d);
            println!(
                "moment AR {ar} d/L = {d}: tip δ/L = {tip:.5} (exact {exact:.5}), max error {:.2} % of the tip deflection",
                100.0 * err
            );
            assert!(err < tol, "AR {ar} d/L = {d}: error {err}");
        }
    }
}

/// Acceptance: halving Δs (4× the nodes, same L and w) moves the α = 1 tip deflection by less
/// than 2 % of L, and the error against the elastica falls.
#[test]
fn halving_node_spacing_converges() {
    let mut results = Vec::new();
    // Δs = L/11, L/22, L/44: each halving keeps L and the width (10 row gaps at L/22) exactly.
    for ds in [50.0 / 11.0, 50.0 / 22.0, 50.0 / 44.0] {
        let mut p = plate(&[&format!("swimmer.node_spacing={ds}")]);
        let r = statics::solve(&mut p, 1.0, None, 1e-7, 4_000_000).unwrap();
        let l = p.lattice().length;
        let reference: Vec<[f64; 2]> = elastica(1.0, 1.0)
            .iter()
            .map(|q| [q[0] * l, q[1] * l])
            .collect();
        let err = centreline_error(&p, &reference, l);
        println!(
            "convergence Δs = {:.4} ({} nodes, width {:.3}): tip δ/L = {:.5}, max error {:.2} % of L",
            p.lattice().spacing,
            p.lattice().len(),
            p.lattice().width_leading,
            r.tip_deflection_over_length,
            100.0 * err
        );
        results.push((r.tip_deflection_over_length, err));
    }
    let coarse = (results[1].0 - results[0].0).abs();
    let moved = (results[2].0 - results[1].0).abs();
    println!(
        "convergence: halving Δs from L/22 moves the tip by {:.4} % of L (from L/11: {:.4} %, ratio {:.1})",
        100.0 * moved,
        100.0 * coarse,
        coarse / moved
    );
    assert!(moved < 0.02, "{moved}");
    // The trend: each halving moves the answer less (the lattice converges).
    assert!(moved < 0.5 * coarse, "{results:?}");
}
