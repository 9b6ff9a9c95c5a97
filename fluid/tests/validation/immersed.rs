//! The immersed boundary (`fluid.surface_method = "immersed"`, docs/method.md, "Immersed
//! boundary"): against Stokes' first problem, the momentum balance, and the smoothness of the
//! force on a plate that crosses lattice nodes (issue 14).

use crate::common::{shifted_x, solver_in_stream};
use fluid::solver::SurfaceSolver;
use fluid::surface::mesh;
use shared::spec::SurfaceMethod;

fn immersed(s: &mut SurfaceSolver<f64>) {
    s.set_surface_method(SurfaceMethod::Immersed, 4);
}

/// erfc by its continued-fraction-free series/asymptotics is not needed: Abramowitz & Stegun
/// 7.1.26 is good to 1.5e-7, far below the tolerances here.
fn erfc(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.3275911 * x);
    let poly = t
        * (0.254829592
            + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
    poly * (-x * x).exp()
}

/// Stokes' first problem: a sheet filling the periodic x–y plane starts at t = 0 to slide at
/// U x̂ through fluid at rest; u(z, t) = U erfc(|z − z0| / (2√(νt))) on both sides, and the
/// fluid's momentum per area is 4 ρ U √(νt/π) (no images: the box's half-height is 5 diffusion
/// lengths). The sheet sits between nodes (z0 = 64.3). The immersed boundary is a diffuse
/// interface: it moves the fluid within its kernel's support (|z − z0| < 2) with the sheet, so
/// the flow is that of a slab of some thickness w between 0 and the support's 4 nodes. Outside
/// the support the profile must lie between the sheet's and the thickest slab's,
/// U erfc(d/(2√νt)) ≤ u ≤ U erfc((d − 2)/(2√νt)) (2 % of U slack for the lattice's own error),
/// and the momentum between 4 ρU√(νt/π) and that plus ρU·4.
#[test]
fn immersed_sheet_follows_stokes_first_problem() {
    let (dims, nu, u, steps) = ([8usize, 8, 128], 0.1, 0.01, 400usize);
    let z0 = 64.3;
    let (pos, tris) = mesh::rectangle([0.0, 0.0, z0], [8.0, 0.0, 0.0], [0.0, 8.0, 0.0], 8, 8);
    let n = pos.len();
    let mut s = solver_in_stream::<f64>(dims, [0.0; 3], nu, [0.0; 3], tris, n);
    immersed(&mut s);
    let vel = vec![[u, 0.0, 0.0]; n];
    for _ in 0..steps {
        s.step(&pos, &vel).unwrap();
    }
    let t = steps as f64;
    let width = 2.0 * (nu * t).sqrt();
    let mut nodes = 0;
    for z in 0..dims[2] as i64 {
        let d = (z as f64 - z0).abs();
        if d < 2.0 {
            continue;
        }
        let ux = s.level().node_moments([3, 3, z]).1[0];
        let (lo, hi) = (u * erfc(d / width), u * erfc((d - 2.0) / width));
        assert!(
            ux >= lo - 0.02 * u && ux <= hi + 0.02 * u,
            "z = {z}: u = {ux:.6e} outside [{lo:.6e}, {hi:.6e}]"
        );
        nodes += 1;
    }
    assert!(nodes > 100);
    let area = (dims[0] * dims[1]) as f64;
    let momentum = s.field_stats().unwrap().momentum[0] / area;
    let sheet = 4.0 * u * (nu * t / std::f64::consts::PI).sqrt();
    let slab = (momentum - sheet) / u;
    println!(
        "Stokes: momentum per area {momentum:.6e}, sheet {sheet:.6e}: the flow of a slab {slab:.3} nodes thick"
    );
    assert!((0.0..=4.0).contains(&slab), "slab thickness {slab}");
}

/// The plate of the Galilean check (8 × 8, normal x̂) moving at −U x̂ through still fluid: the
/// fluid's momentum gain is minus the impulse of the nodal forces to round-off (f64).
#[test]
fn immersed_boundary_closes_the_momentum_balance() {
    let (dims, u, steps) = ([64usize, 24, 24], 0.02, 300usize);
    let (verts0, tris) =
        mesh::rectangle([40.37, 8.13, 7.91], [0.0, 8.0, 0.0], [0.0, 0.0, 8.0], 8, 8);
    let n = verts0.len();
    let mut s = solver_in_stream::<f64>(dims, [0.0; 3], 0.02, [0.0; 3], tris, n);
    immersed(&mut s);
    let vel = vec![[-u, 0.0, 0.0]; n];
    let before = s.field_stats().unwrap().momentum;
    let mut impulse = [0.0; 3];
    let mut scale = 0.0;
    for step in 0..steps {
        let pos = shifted_x(&verts0, -u * step as f64);
        for f in s.step(&pos, &vel).unwrap() {
            for a in 0..3 {
                impulse[a] += f[a];
                scale += f[a].abs();
            }
        }
    }
    let after = s.field_stats().unwrap().momentum;
    for a in 0..3 {
        let gap = (after[a] - before[a] + impulse[a]).abs() / scale;
        println!(
            "momentum balance axis {a}: gain {:.6e}, impulse {:.6e}, gap {gap:.2e} of Σ|F|",
            after[a] - before[a],
            impulse[a]
        );
        assert!(gap < 1e-12, "axis {a}: gap {gap}");
    }
}

/// Drag on the Galilean check's plate moving through still fluid at U = 0.02 (one node crossed
/// every 50 steps) by `method`: (mean drag, amplitude of its first four crossing harmonics,
/// periods 50, 25, 50/3 and 12.5 steps, root-sum-square) over steps 600–1199 (12 crossings).
fn crossing_content(method: SurfaceMethod) -> (f64, f64) {
    let (dims, u, steps) = ([96usize, 24, 24], 0.02, 1200usize);
    let (verts0, tris) =
        mesh::rectangle([70.37, 8.13, 7.91], [0.0, 8.0, 0.0], [0.0, 0.0, 8.0], 8, 8);
    let n = verts0.len();
    let mut s = solver_in_stream::<f64>(dims, [0.0; 3], 0.02, [0.0; 3], tris, n);
    s.set_surface_method(method, 4);
    let vel = vec![[-u, 0.0, 0.0]; n];
    let mut drag = Vec::with_capacity(steps);
    for step in 0..steps {
        let pos = shifted_x(&verts0, -u * step as f64);
        drag.push(
            s.step(&pos, &vel)
                .unwrap()
                .iter()
                .map(|f| f[0])
                .sum::<f64>(),
        );
    }
    let window = &drag[steps / 2..];
    let m = window.len() as f64;
    let mean = window.iter().sum::<f64>() / m;
    let mut power = 0.0;
    for harmonic in 1..=4 {
        let w = 2.0 * std::f64::consts::PI * harmonic as f64 * u;
        let (c, sn) = window
            .iter()
            .enumerate()
            .fold((0.0, 0.0), |(c, sn), (k, d)| {
                (c + d * (w * k as f64).cos(), sn + d * (w * k as f64).sin())
            });
        power += (2.0 * c / m).powi(2) + (2.0 * sn / m).powi(2);
    }
    (mean, power.sqrt())
}

/// Issue 14's fault at its simplest: each time the plate crosses a plane of nodes its force
/// jumps. The immersed boundary's force at the crossing frequency and its harmonics must stay
/// within 3 % of the mean drag (the bound for the free swimmer's F_x) and below a fifth
/// of what the cut links give on the same run.
#[test]
fn immersed_plate_force_is_smooth_as_it_crosses_nodes() {
    let (mean_l, links) = crossing_content(SurfaceMethod::Links);
    let (mean_i, ib) = crossing_content(SurfaceMethod::Immersed);
    println!(
        "crossing harmonics: links {:.2} % of the mean drag {mean_l:.4e}; immersed {:.2} % of {mean_i:.4e}",
        100.0 * links / mean_l.abs(),
        100.0 * ib / mean_i.abs()
    );
    assert!(
        ib <= 0.03 * mean_i.abs(),
        "immersed: {ib} against mean {mean_i}"
    );
    assert!(ib <= 0.2 * links, "immersed {ib} against links {links}");
}
