//! Two-level refinement (issue 3 acceptance): a decaying shear wave crossing the coarse–fine
//! interface shows no velocity jump above 1 % of its amplitude there; total mass is conserved to
//! 1e-10 (relative, f64) over 10⁴ fine steps; the drag on a sphere inside the fine box agrees
//! with a run where the whole box is fine.

use crate::common::solver_in_stream;
use fluid::refinement::TwoLevel;
use fluid::surface::mesh;
use std::f64::consts::PI;

/// Shear wave u_x = U e^{−ν k² t} sin(kz) through a fine box spanning half the box in z.
/// Returns (jump, coarse error, fine error), each relative to the current amplitude: the jump is
/// the largest difference between the fine level's error at its first active layer and the
/// coarse level's error at the adjacent interface node, over both z faces; the errors are the
/// largest deviations from the analytic wave over each level's own nodes.
fn shear_wave(steps: usize, nu: f64, nz: usize) -> (f64, f64, f64) {
    let coarse = [6usize, 6, nz];
    let fine = [8usize, 8, nz];
    let offset = [2usize, 2, nz / 2];
    let u0 = 0.01;
    let k = 2.0 * PI / (2.0 * coarse[2] as f64);
    let mut g = TwoLevel::<f64>::new(coarse, fine, offset, nu, [0.0; 3]);
    g.init(offset, |p| (0.0, [u0 * (k * p[2]).sin(), 0.0, 0.0]));
    for _ in 0..steps {
        g.step();
    }
    let amp = u0 * (-nu * k * k * steps as f64).exp();
    let exact = |z: f64| amp * (k * z).sin();
    let c = g.refinement.coarse();
    let coarse_err =
        |x: i64, y: i64, z: i64| c.node_moments([x, y, z]).1[0] - exact(2.0 * z as f64 + 1.0);
    let fine_err = |x: i64, y: i64, z: i64| {
        g.fine.node_moments([x, y, z]).1[0] - exact(offset[2] as f64 + z as f64 + 0.5)
    };
    let (lo_c, hi_c) = (
        (offset[2] / 2) as i64,
        ((offset[2] + fine[2]) / 2 - 1) as i64,
    );
    let (lo_f, hi_f) = (2i64, fine[2] as i64 - 3);
    let mut jump = 0.0f64;
    for fx in 2..fine[0] as i64 - 2 {
        for fy in 2..fine[1] as i64 - 2 {
            let (cx, cy) = ((offset[0] as i64 + fx) / 2, (offset[1] as i64 + fy) / 2);
            jump = jump.max((fine_err(fx, fy, lo_f) - coarse_err(cx, cy, lo_c)).abs());
            jump = jump.max((fine_err(fx, fy, hi_f) - coarse_err(cx, cy, hi_c)).abs());
        }
    }
    let (mut ce, mut fe) = (0.0f64, 0.0f64);
    for z in 0..coarse[2] as i64 {
        for y in 0..coarse[1] as i64 {
            for x in 0..coarse[0] as i64 {
                if !g.refinement.is_interior([x, y, z]) {
                    ce = ce.max(coarse_err(x, y, z).abs());
                }
            }
        }
    }
    for z in 2..fine[2] as i64 - 2 {
        for y in 2..fine[1] as i64 - 2 {
            for x in 2..fine[0] as i64 - 2 {
                fe = fe.max(fine_err(x, y, z).abs());
            }
        }
    }
    (jump / amp, ce / amp, fe / amp)
}

#[test]
fn shear_wave_crosses_the_interface_without_a_jump() {
    // Wavelength 128 fine units (64 coarse cells). At wavelength 64 the jump is 1.6 % (ν = 0.01)
    // and 0.8 % (ν = 0.05): the interface error is first order in k Δc (docs/method.md).
    for (nu, nz, steps) in [(0.01, 64, 2000), (0.05, 64, 2000)] {
        let (jump, ce, fe) = shear_wave(steps, nu, nz);
        println!(
            "shear wave ν = {nu}, wavelength {}: interface jump {:.3} %, max error coarse {:.3} %, fine {:.3} % of the amplitude",
            2 * nz,
            100.0 * jump,
            100.0 * ce,
            100.0 * fe
        );
        assert!(jump < 0.01, "ν = {nu}: jump {jump}");
        assert!(ce < 0.02 && fe < 0.02, "ν = {nu}: coarse {ce}, fine {fe}");
    }
}

#[test]
fn two_level_mass_is_conserved_to_1e_10() {
    let coarse = [12usize, 12, 12];
    let fine = [8usize, 8, 8];
    let offset = [8usize, 8, 8];
    let mut g = TwoLevel::<f64>::new(coarse, fine, offset, 0.02, [0.0; 3]);
    let k = 2.0 * PI / 24.0;
    g.init(offset, |p| {
        (
            0.001 * (k * p[0]).cos(),
            [
                0.02 * (k * p[1]).sin() * (k * p[2]).cos(),
                0.015 * (k * p[2]).sin() + 0.01,
                0.01 * (k * p[0]).cos() * (k * p[1]).sin(),
            ],
        )
    });
    let m0 = g.total_mass();
    for _ in 0..10_000 {
        g.step();
    }
    let m1 = g.total_mass();
    let rel = (m1 - m0).abs() / m0;
    println!("two-level mass: relative change {rel:.3e} over 10^4 fine steps");
    assert!(rel < 1e-10, "{rel}");
}

/// Mean drag over the last quarter of `steps` on a sphere (radius 3, Re = U D / ν = 6) in a
/// 64 × 32 × 32 periodic box, either all fine or with a 32 × 16 × 16 fine box around it.
fn sphere_drag(two_level: bool, steps: usize) -> f64 {
    let (u, nu) = (0.02, 0.02);
    let (verts, tris) = mesh::sphere([32.0, 16.0, 16.0], 3.0, 3);
    let n = verts.len();
    let vel = vec![[0.0; 3]; n];
    // The fine level: the whole box, or the box around the sphere inside a coarse level.
    let (dims, origin) = if two_level {
        ([32, 16, 16], [16.5, 8.5, 8.5])
    } else {
        ([64, 32, 32], [0.5, 0.5, 0.5])
    };
    let mut s = solver_in_stream::<f64>(dims, origin, nu, [u, 0.0, 0.0], tris, n);
    if two_level {
        s.add_coarse_level([32, 16, 16], [16, 8, 8], [u, 0.0, 0.0], None)
            .unwrap();
    }
    let mut sum = 0.0;
    for step in 0..steps {
        let fx: f64 = s.step(&verts, &vel).unwrap().iter().map(|f| f[0]).sum();
        if step >= 3 * steps / 4 {
            sum += fx;
        }
    }
    sum / (steps - 3 * steps / 4) as f64
}

#[test]
fn sphere_drag_with_fine_box_matches_all_fine() {
    let steps = 2000;
    let all_fine = sphere_drag(false, steps);
    let two = sphere_drag(true, steps);
    let rel = (two - all_fine).abs() / all_fine;
    println!(
        "sphere drag: all fine {all_fine:.6e}, two-level {two:.6e}, difference {:.3} %",
        100.0 * rel
    );
    assert!(rel < 0.01, "{rel}");
}

/// A plate plunging gently (A = 0.16, τ = 640) in still fluid on the reduced Ch. 6 grid, at
/// the studies' viscosity (ν = 0.001, τ_f = 0.503, τ_c = 0.5015): the flow it drives stays
/// below the plate's own speed ω A over 12 800 steps (20 periods). With the restriction's flux
/// taken from the second fine step alone, the fine flux, which alternates sign every fine step
/// at this τ, was aliased into the coarse level and fed back: the same run (`fluid run`) grew a
/// fine-box acoustic mode from step ~8000, to |u| = 0.0072 at step 12 800 (4.6 ω A),
/// against 0.0004 before it (docs/method.md eq. 62).
#[test]
fn a_gently_plunging_plate_at_low_viscosity_drives_no_interface_mode() {
    use fluid::standalone::PrescribedBody;
    let sets: Vec<String> = [
        "fluid.levels=2",
        "fluid.coarse_cells=[128, 48, 64]",
        "fluid.fine_cells=[64, 32, 48]",
        "fluid.fine_offset=[12.0, 32.0, 40.0]",
        "fluid.viscosity=0.001005309649148734",
        "fluid.precision=\"f32\"",
        "fluid.free_stream=[0.0, 0.0, 0.0]",
        "fluid.standalone.position=[28.0, 48.0, 64.0]",
        "swimmer.length=16.0",
        "swimmer.node_spacing=2.0",
        "actuation.period=640.0",
        "actuation.amplitude=0.16",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let spec = shared::Spec::from_overrides(&sets).unwrap();
    let body = PrescribedBody::from_spec(&spec);
    let mut solver =
        fluid::FluidSolver::from_spec(&spec, &body.triangles, body.rest.len()).unwrap();
    let (mut pos, mut vel) = (Vec::new(), Vec::new());
    let plate_speed = 2.0 * PI / 640.0 * 0.16;
    let mut largest = Vec::new();
    for step in 0..12_800u64 {
        body.state_at(step as f64, &mut pos, &mut vel);
        solver.step(&pos, &vel).unwrap();
        if (step + 1) % 3200 == 0 {
            largest.push(solver.field_moments().unwrap().1);
        }
    }
    println!("largest |u| every 3200 steps: {largest:?} (plate speed ω A = {plate_speed:.5})");
    for (k, u) in largest.iter().enumerate() {
        assert!(
            *u < plate_speed,
            "step {}: |u| {u} against ω A = {plate_speed}",
            3200 * (k + 1)
        );
    }
}
