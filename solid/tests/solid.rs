//! Integration tests of the solid crate (one binary): the acceptance cases of issue 2 against
//! references computed here (elastica shooting, circular arcs, Euler–Bernoulli and tapered-beam
//! eigenvalues), conservation laws, and the `solid` command line's outputs and bad-input exits.
//! Each case prints the error it reaches (`cargo test -p solid --release -- --nocapture`).

use shared::Spec;
use solid::{diagnostics, modal, statics, Plate};

/// λ1 of the clamped–free beam.
const LAMBDA1: f64 = 1.875_104_068_711_961;

fn spec(sets: &[&str]) -> Spec {
    let s: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Spec::from_overrides(&s).unwrap()
}

fn plate(sets: &[&str]) -> Plate {
    Plate::from_spec(&spec(sets)).unwrap()
}

/// b(x)/b̄ of eq. (28) at s = x/L.
fn beta(a: f64, s: f64) -> f64 {
    2.0 / (a + 1.0) * (a - (a - 1.0) * s)
}

/// Mean of β³ over 0 ≤ s ≤ 1.
fn mean_beta3(a: f64) -> f64 {
    let n = 20_000;
    (0..n)
        .map(|k| beta(a, (k as f64 + 0.5) / n as f64).powi(3))
        .sum::<f64>()
        / n as f64
}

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
/// `d`) against the circular arc + straight line of METHOD.md §6.3, relative to the exact tip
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
/// (METHOD.md §6.3). The AR 2.5 plate of Ch. 6 is reported and held to 3 %: near the clamp a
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

/// First clamped–free frequency of (EI φ'')'' = ω² m φ (seed eq. 48) with EI(x), m(x) given,
/// by shooting (RK4) on the two clamped-end solutions and bisection on the determinant of
/// (M, V) at the free end.
fn beam_frequency(l: f64, ei: impl Fn(f64) -> f64, m: impl Fn(f64) -> f64, guess: f64) -> f64 {
    let n = 4000;
    let h = l / n as f64;
    let det = |w: f64| -> f64 {
        let rhs = |x: f64, y: [f64; 4]| [y[1], y[2] / ei(x), y[3], w * w * m(x) * y[0]];
        let run = |y0: [f64; 4]| {
            let mut y = y0;
            for k in 0..n {
                let x = k as f64 * h;
                let add = |y: [f64; 4], d: [f64; 4], c: f64| {
                    [
                        y[0] + c * d[0],
                        y[1] + c * d[1],
                        y[2] + c * d[2],
                        y[3] + c * d[3],
                    ]
                };
                let k1 = rhs(x, y);
                let k2 = rhs(x + 0.5 * h, add(y, k1, 0.5 * h));
                let k3 = rhs(x + 0.5 * h, add(y, k2, 0.5 * h));
                let k4 = rhs(x + h, add(y, k3, h));
                for i in 0..4 {
                    y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
            y
        };
        // y = [φ, φ', M = EI φ'', V = M']: clamped φ = φ' = 0, free M = V = 0.
        let a = run([0.0, 0.0, 1.0, 0.0]);
        let b = run([0.0, 0.0, 0.0, 1.0]);
        a[2] * b[3] - a[3] * b[2]
    };
    // Scan up from well below the guess to the first sign change, then bisect.
    let mut lo = 0.2 * guess;
    let d0 = det(lo);
    let mut hi = lo;
    loop {
        hi *= 1.02;
        if det(hi).signum() != d0.signum() {
            break;
        }
        assert!(hi < 5.0 * guess, "no root found");
        lo = hi;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if det(mid).signum() == d0.signum() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Acceptance: first natural frequency in vacuum of clamped strips of AR 5 (uniform and tapered
/// a = 2, 5, 10) within 2 % of Euler–Bernoulli with EI = D w (1 − ν²) (λ1 = 1.8751) and of the
/// tapered-beam eigenproblem (48); AR 2.5 reported.
#[test]
fn first_frequency_matches_beam_theory() {
    for (ar, check) in [(5.0, true), (2.5, false)] {
        for a in [1.0, 2.0, 5.0, 10.0] {
            let p = plate(&[
                &format!("swimmer.aspect_ratio={ar}"),
                &format!("swimmer.taper_ratio={a}"),
            ]);
            let l = p.lattice().length;
            let w = p.lattice().width_leading;
            let ei = p.constants().lattice_rigidity;
            let sigma = p.constants().areal_density;
            let lsm = modal::bending_modes(p.lattice(), 3).omega;
            let eb = LAMBDA1 * LAMBDA1 / (l * l) * (ei / (sigma * w)).sqrt();
            let reference = if a == 1.0 {
                eb
            } else {
                beam_frequency(
                    l,
                    |x| ei * beta(a, x / l).powi(3),
                    |x| sigma * w * beta(a, x / l),
                    eb,
                )
            };
            let err = lsm[0] / reference - 1.0;
            println!(
                "modal AR {ar} a = {a}: ω1 = {:.5e}, beam {:.5e} ({}), error {:+.2} %; ω2, ω3 = {:.4e}, {:.4e}",
                lsm[0],
                reference,
                if a == 1.0 { "Euler–Bernoulli" } else { "tapered eq. 48" },
                100.0 * err,
                lsm[1],
                lsm[2]
            );
            if check {
                assert!(err.abs() < 0.02, "AR {ar}, a = {a}: {err}");
            }
        }
    }
}

/// The tapered-beam reference solver reproduces the uniform beam's λ1 exactly and the
/// Euler–Bernoulli value for a = 1 to 1e-6.
#[test]
fn beam_frequency_solver_reproduces_uniform_beam() {
    let w = beam_frequency(2.0, |_| 3.0, |_| 5.0, 1.0);
    let exact = LAMBDA1 * LAMBDA1 / 4.0 * (3.0f64 / 5.0).sqrt();
    assert!((w / exact - 1.0).abs() < 1e-6, "{w} {exact}");
}
