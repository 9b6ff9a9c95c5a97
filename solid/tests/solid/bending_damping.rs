//! Bending dashpots (docs/method.md eq. 60): Rayleigh damping of each bending mode, and the
//! explicit exchange's lagged feedback that they keep bounded.

use crate::common::{momenta, plate};
use solid::{modal, Plate};

/// The reduced-resolution Ch. 4 plate that diverged in the coupled run: AR 0.5, T = 2.5,
/// r = 0.6, L/Δs = 8 (docs/STUDIES.md, "Stability of light plates").
const LIGHT_WIDE: [&str; 9] = [
    "swimmer.length=16.0",
    "swimmer.node_spacing=2.0",
    "swimmer.dashpot=0.2",
    "swimmer.aspect_ratio=0.5",
    "swimmer.mass_ratio=2.5",
    "swimmer.frequency_ratio=0.6",
    "actuation.period=640.0",
    "actuation.amplitude=1.6",
    "fluid.viscosity=0.0010053096491487338",
];

fn light(extra: &[&str]) -> Plate {
    let mut s: Vec<&str> = LIGHT_WIDE.to_vec();
    s.extend_from_slice(extra);
    plate(&s)
}

/// Free vibration of mode `k` from a small modal displacement: the damping ratio from the
/// least-squares decay rate of the modal energy E = ½ (q̇² + ω² q²) ∝ exp(−2 ζ ω t) over
/// `periods` periods, sampled every substep.
fn measured_damping(p: &mut Plate, modes: &modal::Modes, k: usize, periods: f64) -> f64 {
    let l = p.lattice().clone();
    let (w, shape) = (modes.omega[k], &modes.shapes[k]);
    let peak = shape.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let amp = 1e-3 * l.length / peak;
    let mut pos = l.rest.clone();
    for (&v, &phi) in modes.nodes.iter().zip(shape) {
        pos[v as usize][2] = amp * phi;
    }
    p.set_positions_velocities(&pos, &vec![[0.0; 3]; l.len()]);
    p.set_external_nodal_forces(&vec![[0.0; 3]; l.len()])
        .unwrap();
    let dt = p.config().dt;
    let samples = (periods * 2.0 * std::f64::consts::PI / w / dt).ceil() as usize;
    let (mut st, mut se, mut stt, mut ste) = (0.0, 0.0, 0.0, 0.0);
    for s in 0..samples {
        p.substep();
        let (mut q, mut qd) = (0.0, 0.0);
        for (&v, &phi) in modes.nodes.iter().zip(shape) {
            let m = l.mass[v as usize];
            q += phi * m * p.positions()[v as usize][2];
            qd += phi * m * p.velocities()[v as usize][2];
        }
        let (t, e) = ((s + 1) as f64 * dt, (0.5 * (qd * qd + w * w * q * q)).ln());
        st += t;
        se += e;
        stt += t * t;
        ste += t * e;
    }
    let n = samples as f64;
    let slope = (n * ste - st * se) / (n * stt - st * st);
    -slope / (2.0 * w)
}

/// Acceptance: the bending dashpots are stiffness-proportional, so mode n of the clamped plate
/// decays at ζ_n = β ω_n / 2 (β = 2 ζ_max / ω_max, eq. 60), from the fundamental (ζ ≈ 0.005)
/// to mode 21 (ζ ≈ 0.14). The reference is that rate as the leapfrog realises it: the damping
/// λ = β ω² taken at the half-step velocity multiplies the energy by 1 − λ Δt_s per substep,
/// so ζ = −ln(1 − λ Δt_s)/(2 ω Δt_s) (→ β ω / 2 as Δt_s → 0; 1.9 % above it for mode 21).
/// The bound, 1.5 %, is for the fit of a modal energy that oscillates at 2ω and the coupling
/// to other modes at amplitude 1e-3 L.
#[test]
fn bending_dashpots_damp_each_mode_at_the_rayleigh_ratio() {
    let mut p = light(&[
        "swimmer.bending_damping=0.5",
        "swimmer.dashpot=0",
        "actuation.kind=none",
    ]);
    let beta = p.config().bending_damping;
    assert!(beta > 0.0);
    let modes = modal::bending_modes(p.lattice(), 21);
    for k in [0, 2, 8, 20] {
        let (w, dt) = (modes.omega[k], p.config().dt);
        let expected = -(1.0 - beta * w * w * dt).ln() / (2.0 * w * dt);
        // Long enough for a decay of e^-2 at least, at least 3 periods.
        let periods = (1.0 / (2.0 * std::f64::consts::PI * expected)).max(3.0);
        let zeta = measured_damping(&mut p, &modes, k, periods);
        println!(
            "mode {}: ω = {w:.4}, ζ measured {zeta:.5}, expected {expected:.5} ({:+.2} %), \
             β ω / 2 = {:.5}",
            k + 1,
            100.0 * (zeta / expected - 1.0),
            0.5 * beta * w
        );
        assert!((zeta / expected - 1.0).abs() < 0.015, "mode {}", k + 1);
    }
}

/// Steps `p` under the lagged added-mass force of an explicit exchange, node by node,
/// F = −κ σ̄ A (Δv_z/Δt) ẑ with Δv_z the velocity change over the previous fluid step (the
/// fluid's pressure reacts to the plate's acceleration one step late); returns max |v_z|.
fn run_lagged(p: &mut Plate, kappa: f64, steps: usize) -> f64 {
    let l = p.lattice().clone();
    let mut prev = p.velocities().to_vec();
    let mut f = vec![[0.0; 3]; l.len()];
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        let v = p.velocities();
        for (i, fi) in f.iter_mut().enumerate() {
            let area_density = if l.plate_node[i] {
                l.mass[i] / l.thickness[i]
            } else {
                0.0
            };
            *fi = [0.0, 0.0, -kappa * area_density * (v[i][2] - prev[i][2])];
        }
        prev.copy_from_slice(v);
        p.set_external_nodal_forces(&f).unwrap();
        p.step_fluid_step();
        worst = p.velocities().iter().fold(worst, |a, v| a.max(v[2].abs()));
        if worst.is_nan() || worst >= 1.0 {
            break;
        }
    }
    worst
}

/// Acceptance: the mechanism of docs/method.md "Stability of light plates". Under a lagged
/// added-mass force of half the plate's own mass, the undamped bending modes above ω ≈ 2π/3
/// per fluid step are pumped and the plunging plate leaves any bound within two periods;
/// with bending dashpots (ζ_max = 0.5) the same plate stays below 3 ωA0 (ωA0 = 0.0157).
#[test]
fn bending_dashpots_keep_the_lagged_exchange_bounded() {
    let plunge_speed = 2.0 * std::f64::consts::PI / 640.0 * 1.6;
    let undamped = run_lagged(&mut light(&[]), 0.5, 1280);
    let damped = run_lagged(&mut light(&["swimmer.bending_damping=0.5"]), 0.5, 1280);
    println!("max |v_z|: undamped {undamped:.3}, damped {damped:.4} (ωA0 = {plunge_speed:.4})");
    assert!(undamped > 50.0 * plunge_speed, "{undamped}");
    assert!(damped < 3.0 * plunge_speed, "{damped}");
}

/// The bending dashpots' forces sum to zero: a free plate's linear momentum is kept.
#[test]
fn bending_dashpots_keep_the_momentum_of_a_free_plate() {
    let mut p = light(&["swimmer.bending_damping=0.5", "actuation.kind=none"]);
    p.release_leading_edge();
    let l = p.lattice().clone();
    let pos: Vec<[f64; 3]> = l
        .rest
        .iter()
        .map(|r| [r[0], r[1], 0.01 * r[0] * r[0] / l.length + 0.02 * r[1]])
        .collect();
    let vel: Vec<[f64; 3]> = l
        .rest
        .iter()
        .map(|r| [0.0, 0.001, 0.01 * (r[0] * 0.9).sin() * (r[1] * 0.7).cos()])
        .collect();
    p.set_positions_velocities(&pos, &vel);
    p.set_external_nodal_forces(&vec![[0.0; 3]; l.len()])
        .unwrap();
    let (m0, _) = momenta(&p);
    let e0 = p.kinetic_energy();
    for _ in 0..200 {
        p.step_fluid_step();
    }
    let (m1, _) = momenta(&p);
    let scale = l.mass.iter().sum::<f64>() * 0.01;
    for k in 0..3 {
        assert!(
            (m1[k] - m0[k]).abs() < 1e-12 * scale,
            "component {k}: {m0:?} → {m1:?}"
        );
    }
    // …while the bending motion is damped.
    assert!(
        p.kinetic_energy() < 0.5 * e0,
        "{} vs {e0}",
        p.kinetic_energy()
    );
}
