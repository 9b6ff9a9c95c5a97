//! Actuation and its power diagnostics (eqs. 27, 44–47): work of the forces against energy change.

use crate::common::{plate, spec};
use solid::{diagnostics, Plate};
use std::f64::consts::PI;

/// Integrates the input power over `steps` substeps (trapezoid rule) and returns
/// (∫ P dt, ΔE) where P = Σ F_e·v + Σ F_M·v and E = kinetic + elastic energy.
fn work_and_energy(p: &mut Plate, substeps: u64) -> (f64, f64) {
    let dt = p.config().dt;
    let e0 = p.kinetic_energy() + p.elastic_energy();
    let power = |p: &Plate| {
        let s = diagnostics::sample(p);
        s.le_power + s.moment_power
    };
    let mut work = 0.0;
    let mut prev = power(p);
    for _ in 0..substeps {
        p.substep();
        let now = power(p);
        work += 0.5 * dt * (prev + now);
        prev = now;
    }
    (work, p.kinetic_energy() + p.elastic_energy() - e0)
}

/// The prescribed plunge: the leading edge follows A0 cos ωt exactly, and the work of the
/// leading-edge force F_e of eq. (27), ∫ Σ F_e·v dt (eqs. 44–45), equals the plate's energy
/// change (dashpot off), to 0.5 % of the energy moved.
#[test]
fn plunge_leading_edge_work_balances_energy() {
    let mut p = plate(&["swimmer.dashpot=0", "actuation.leading_edge=held"]);
    let (work, de) = work_and_energy(&mut p, 8 * 700);
    let t = p.time();
    let w = 2.0 * PI / 2000.0;
    let le = diagnostics::sample(&p).le_z;
    println!(
        "plunge: ∫P dt = {work:.6e}, ΔE = {de:.6e}, LE z = {le:.9} vs {:.9}",
        5.0 * (w * t).cos()
    );
    assert!((le - 5.0 * (w * t).cos()).abs() < 1e-9);
    assert!((work - de).abs() < 5e-3 * de.abs(), "{work} {de}");
}

/// The internal moment (eqs. 32–34, 46): the work of the moment forces equals the energy
/// change when the leading edge is fixed, and the forces of each unit sum to zero.
#[test]
fn internal_moment_work_balances_energy() {
    let mut p = plate(&[
        "swimmer.dashpot=0",
        "actuation.kind=internal_moment",
        "actuation.active_fraction=0.6",
        "actuation.leading_edge=held",
    ]);
    let (work, de) = work_and_energy(&mut p, 8 * 600);
    let total: [f64; 3] = p
        .moment_forces()
        .iter()
        .fold([0.0; 3], |a, f| [a[0] + f[0], a[1] + f[1], a[2] + f[2]]);
    println!("moment: ∫P dt = {work:.6e}, ΔE = {de:.6e}, Σ F_M = {total:?}");
    assert!(de > 0.0);
    assert!((work - de).abs() < 5e-3 * de, "{work} {de}");
    assert!(total.iter().all(|c| c.abs() < 1e-9));
}

/// Eq. (47): the asymmetric plunge is continuous, reaches −A0 at τ1, and its peak down/up
/// speeds are v1 = π A0/τ1, v2 = π A0/τ2 with v1/v2 = velocity_ratio.
#[test]
fn asymmetric_plunge_follows_eq_47() {
    let s = spec(&[
        "actuation.kind=asymmetric_plunge",
        "actuation.velocity_ratio=4",
    ]);
    let k = solid::actuation::Kinematics::from_spec(&s, 0.0);
    let (tau, a0) = (2000.0, 5.0);
    let tau1 = tau / 5.0;
    let at = |t: f64| k.at([0.0; 3], t);
    assert!((at(tau1).pos[2] + a0).abs() < 1e-12);
    assert!((at(0.0).pos[2] - a0).abs() < 1e-12 && (at(tau).pos[2] - a0).abs() < 1e-9);
    let (mut vmin, mut vmax) = (0.0f64, 0.0f64);
    for i in 0..20_000 {
        let t = i as f64 * tau / 20_000.0;
        let v = at(t).vel[2];
        vmin = vmin.min(v);
        vmax = vmax.max(v);
        // Continuity of position across the switch points.
        let d = (at(t + 1e-6).pos[2] - at(t).pos[2]).abs();
        assert!(d < 1e-4, "jump at t = {t}");
    }
    assert!((-vmin - PI * a0 / tau1).abs() < 1e-6);
    assert!((vmin.abs() / vmax - 4.0).abs() < 1e-3, "{vmin} {vmax}");
}

/// Plunge with rotation: the prescribed nodes move rigidly, rotated by α(t) = α0 cos(ωt + ψ)
/// about the x axis through the leading edge's centre, and the work balance holds.
#[test]
fn plunge_rotate_moves_the_leading_edge_rigidly() {
    let mut p = plate(&[
        "actuation.kind=plunge_rotate",
        "actuation.rotation_amplitude=0.7853981633974483",
        "actuation.rotation_phase=0.5235987755982988",
        "actuation.leading_edge=held",
        "swimmer.dashpot=0",
    ]);
    let (work, de) = work_and_energy(&mut p, 8 * 300);
    let l = p.lattice().clone();
    let t = p.time();
    let alpha = std::f64::consts::FRAC_PI_4 * (2.0 * PI / 2000.0 * t + PI / 6.0).cos();
    let plunge = 5.0 * (2.0 * PI / 2000.0 * t).cos();
    for v in 0..l.len() {
        if !l.prescribed[v] {
            continue;
        }
        let r0 = l.rest[v];
        let r = p.positions()[v];
        let expect = [r0[0], r0[1] * alpha.cos(), r0[1] * alpha.sin() + plunge];
        for c in 0..3 {
            assert!(
                (r[c] - expect[c]).abs() < 1e-9,
                "node {v}: {r:?} vs {expect:?}"
            );
        }
    }
    println!("plunge+rotate: ∫P dt = {work:.6e}, ΔE = {de:.6e}");
    assert!((work - de).abs() < 5e-3 * de.abs(), "{work} {de}");
}
