//! Issue 12: what the 16-bit population formats do to a long periodic run: mass over 10⁴ steps.
//! (Their accuracy cases sit beside the f32/f64 ones: taylor_green.rs, channel.rs, sphere.rs.)

use fluid::level::Level;
use fluid::real::{F16c, F16s, Stored};
use std::f64::consts::PI;

/// Relative change of the total mass over 10⁴ steps of a three-dimensional flow of several
/// shear modes with unrelated phases (so rounding errors do not line up with a symmetry of
/// the flow), τ = 0.51, |u| ≤ 0.03.
fn mass_drift<T: Stored>() -> f64 {
    let dims = [32, 32, 16];
    let mut lvl = Level::<T>::new(dims, 0.01 / 3.0, [0.0; 3]);
    let k = |n: usize| 2.0 * PI / n as f64;
    lvl.init_equilibrium(|p| {
        let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
        (
            0.0,
            [
                0.012 * (k(32) * y + 0.3).sin() + 0.006 * (k(16) * z + 1.1).cos(),
                0.010 * (k(32) * z * 2.0 + 2.3).sin() + 0.005 * (k(32) * x + 0.7).sin(),
                0.008 * (k(32) * x + 0.9).cos() + 0.004 * (k(16) * y * 2.0 + 2.9).sin(),
            ],
        )
    });
    let m0 = lvl.total_mass();
    for _ in 0..10_000 {
        lvl.stream_collide();
    }
    lvl.total_mass() / m0 - 1.0
}

/// Mass over 10⁴ steps. f32 conserves it to round-off (measured −9e-9). The 16-bit formats
/// do not: every store rounds 19 populations, and the sums drift (measured −3.4e-5 in f16s,
/// −1.8e-5 in f16c, docs/method.md). The bound, 1e-4 per 10⁴ steps, keeps the mean density
/// of a seed-length run (10⁵ steps) within 0.1 %: a uniform offset drives no flow (only ∇p
/// acts), and the forces, linear in ρ, change by the same 0.1 %.
#[test]
fn mass_drift_over_ten_thousand_steps() {
    let drift32 = mass_drift::<f32>();
    let s = mass_drift::<F16s>();
    let c = mass_drift::<F16c>();
    println!("mass drift over 1e4 steps: f32 {drift32:+.3e}, f16s {s:+.3e}, f16c {c:+.3e}");
    assert!(drift32.abs() < 1e-7, "f32 drift {drift32}");
    assert!(s.abs() < 1e-4, "f16s drift {s}");
    assert!(c.abs() < 1e-4, "f16c drift {c}");
}
