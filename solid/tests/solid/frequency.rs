//! First natural frequencies in vacuum against Euler–Bernoulli and the tapered-beam eigenproblem.

use crate::common::{beta, plate, LAMBDA1};
use solid::modal;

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
