//! Conservation laws, dashpot insensitivity and bit-exact resume of the dynamic plate.

use crate::common::{momenta, plate, set_free_moving_state};
use shared::Spec;
use solid::{diagnostics, modal, statics, Plate};
use std::f64::consts::PI;

/// Acceptance: undamped free vibration (dashpot 0, leading edge clamped) conserves the total
/// energy to 0.1 % over 10 periods of the first mode. The plate starts from the static shape
/// under a tip load α = 0.3, released at t = 0 (smooth, with its springs in equilibrium).
#[test]
fn undamped_free_vibration_conserves_energy() {
    let mut p = plate(&["swimmer.dashpot=0", "actuation.kind=none"]);
    statics::solve(&mut p, 0.3, None, 1e-7, 3_000_000).unwrap();
    p.set_damping(0.0);
    p.set_external_nodal_forces(&vec![[0.0; 3]; p.lattice().len()])
        .unwrap();
    let e0 = p.kinetic_energy() + p.elastic_energy();
    let w1 = modal::bending_modes(p.lattice(), 1).omega[0];
    let steps = (10.0 * 2.0 * PI / w1).ceil() as u64;
    let mut worst: f64 = 0.0;
    let mut ke_max: f64 = 0.0;
    for _ in 0..steps {
        p.step_fluid_step();
        let e = p.kinetic_energy() + p.elastic_energy();
        worst = worst.max((e - e0).abs() / e0);
        ke_max = ke_max.max(p.kinetic_energy());
    }
    println!(
        "energy: {steps} fluid steps (10 periods), max |E − E0|/E0 = {worst:.2e}, max KE/E0 = {:.3}",
        ke_max / e0
    );
    // The plate really oscillates: most of the energy passes through kinetic form.
    assert!(ke_max > 0.5 * e0);
    assert!(worst < 1e-3, "{worst}");
}

/// Acceptance: with no external force and no prescribed nodes, linear and angular momentum
/// are conserved to round-off (the internal forces are pairwise and rotation invariant).
#[test]
fn free_plate_conserves_momentum() {
    let mut p = plate(&["actuation.kind=none", "swimmer.dashpot=0.05"]);
    p.release_leading_edge();
    let l = p.lattice().clone();
    set_free_moving_state(&mut p);
    let (l0, a0) = momenta(&p);
    for _ in 0..200 {
        p.step_fluid_step();
    }
    let (l1, a1) = momenta(&p);
    let total_mass: f64 = l.mass.iter().sum();
    let scale_l = total_mass * 0.02;
    let scale_a = scale_l * l.length;
    let dl = (0..3).map(|c| (l1[c] - l0[c]).abs()).fold(0.0, f64::max) / scale_l;
    let da = (0..3).map(|c| (a1[c] - a0[c]).abs()).fold(0.0, f64::max) / scale_a;
    println!("momentum: relative change linear {dl:.1e}, angular {da:.1e} over 1600 substeps");
    assert!(dl < 1e-12 && da < 1e-12, "{dl} {da}");
}

/// Trailing-edge z amplitude over the last driving period of a plunge at ω = ω1/2 (ω1 the
/// first natural frequency in vacuum), after `periods` periods.
fn forced_amplitude(dashpot: f64, periods: f64) -> f64 {
    let base = plate(&[]);
    let w1 = modal::bending_modes(base.lattice(), 1).omega[0];
    let tau = 2.0 * PI / (0.5 * w1);
    // The rigidity is fixed (not φ), so changing τ does not change the plate.
    let ei = base.constants().lattice_rigidity * 20.0 / base.lattice().width_leading;
    let text = format!(
        "[swimmer]\nmass_ratio = 1.0\nbending_rigidity = {ei}\ndashpot = {dashpot}\n[actuation]\nperiod = {tau}\n"
    );
    let mut p =
        Plate::from_spec(&Spec::from_toml_str(&text, "dashpot test", &[]).unwrap()).unwrap();
    let w1_here = modal::bending_modes(p.lattice(), 1).omega[0];
    assert!((w1_here / w1 - 1.0).abs() < 1e-9);
    let steps = (periods * tau).ceil() as u64;
    let last = (tau.ceil()) as u64;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..steps {
        p.step_fluid_step();
        if k + last >= steps {
            let z = diagnostics::trailing_edge_z(&p);
            lo = lo.min(z);
            hi = hi.max(z);
        }
    }
    0.5 * (hi - lo)
}

/// Acceptance: a 100× change of the dashpot coefficient (0.001 → 0.1 of critical) moves the
/// trailing-edge amplitude of a plate plunged at half its first natural frequency by < 1 %.
#[test]
fn dashpot_coefficient_barely_changes_forced_response() {
    let a = forced_amplitude(0.001, 4.0);
    let b = forced_amplitude(0.1, 4.0);
    let change = (b - a).abs() / a;
    println!("dashpot: TE amplitude {a:.6} (α = 0.001) vs {b:.6} (α = 0.1): relative change {change:.1e}");
    // Driven below resonance, the trailing edge moves more than the leading edge (A0 = 5).
    assert!(a > 5.0, "the plate must be driven (A0 = 5): {a}");
    assert!(change < 0.01, "{change}");
}

/// Free swimming (leading edge free in x, F_e · x̂ = 0): with no external force the plate's x
/// momentum stays zero to round-off while it plunges, and the leading-edge force has no x
/// component.
#[test]
fn free_leading_edge_conserves_x_momentum() {
    let mut p = plate(&["actuation.leading_edge=free"]);
    let l = p.lattice().clone();
    let total_mass: f64 = l.mass.iter().sum();
    let mut worst: f64 = 0.0;
    for _ in 0..2000 {
        p.step_fluid_step();
        let px: f64 = (0..l.len()).map(|v| l.mass[v] * p.velocities()[v][0]).sum();
        worst = worst.max(px.abs());
        assert_eq!(diagnostics::sample(&p).le_force[0], 0.0);
    }
    // Scale: the plate's mass times the plunge speed A0 ω.
    let rel = worst / (total_mass * 5.0 * 2.0 * PI / 2000.0);
    println!("free LE: max |Σ m v_x| / (M A0 ω) = {rel:.1e} over 2000 fluid steps");
    assert!(rel < 1e-11, "{rel}");
}

/// Newton's second law for the whole free plate: with the leading edge free in x and a uniform
/// x force per unit mass g on every plate node, Σ m v_x = M g t (internal forces cancel, the
/// clamp acts only in y and z). Trapezoids of every width ratio, whose ghost nodes sit on a
/// sloped leading edge, included.
#[test]
fn free_plate_accelerates_under_uniform_x_force() {
    for (wr, ar) in [(0.25, 6.25), (0.5, 3.75), (1.0, 2.5), (4.0, 1.5625)] {
        let mut p = plate(&[
            "swimmer.shape=\"trapezoid\"",
            "swimmer.length=16.0",
            "swimmer.node_spacing=2.0",
            &format!("swimmer.width_ratio={wr}"),
            &format!("swimmer.aspect_ratio={ar}"),
            "actuation.leading_edge=free",
        ]);
        let l = p.lattice().clone();
        let g = 1e-5;
        let f: Vec<[f64; 3]> = (0..l.len())
            .map(|v| {
                if l.plate_node[v] {
                    [g * l.mass[v], 0.0, 0.0]
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        p.set_external_nodal_forces(&f).unwrap();
        // a(0) under the force just set (the first half kick uses the stored a).
        let (pos, vel) = (p.positions().to_vec(), p.velocities().to_vec());
        p.set_positions_velocities(&pos, &vel);
        let total_mass: f64 = l.mass.iter().sum();
        let steps = 200;
        for _ in 0..steps {
            p.step_fluid_step();
        }
        let px: f64 = (0..l.len()).map(|v| l.mass[v] * p.velocities()[v][0]).sum();
        let t = p.time();
        let expected = total_mass * g * t;
        let rel = (px / expected - 1.0).abs();
        println!("w_R {wr}: Σ m v_x / (M g t) - 1 = {rel:.1e}");
        assert!(rel < 1e-9, "w_R {wr}: Σ m v_x = {px}, M g t = {expected}");
    }
}

/// Checkpoints: a run resumed from a saved state (in memory, and through JSON) continues bit
/// for bit like the uninterrupted run.
#[test]
fn resumed_run_equals_uninterrupted() {
    let sets = [
        "actuation.kind=plunge_rotate",
        "actuation.rotation_amplitude=0.5",
        "swimmer.dashpot=0.05",
    ];
    let mut a = plate(&sets);
    for _ in 0..300 {
        a.step_fluid_step();
    }
    let saved = a.state().clone();
    let json = serde_json::to_string(&saved).unwrap();
    for _ in 0..300 {
        a.step_fluid_step();
    }
    let mut b = plate(&sets);
    b.restore(saved).unwrap();
    let mut c = plate(&sets);
    c.restore(serde_json::from_str(&json).unwrap()).unwrap();
    for _ in 0..300 {
        b.step_fluid_step();
        c.step_fluid_step();
    }
    assert_eq!(a.positions(), b.positions());
    assert_eq!(a.velocities(), b.velocities());
    let dev = a
        .positions()
        .iter()
        .zip(c.positions())
        .map(|(x, y)| (0..3).map(|k| (x[k] - y[k]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    println!("checkpoint: in-memory resume bit-exact; JSON resume max deviation {dev:.1e}");
    assert!(dev < 1e-12, "{dev}");
}
