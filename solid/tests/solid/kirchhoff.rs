//! The Kirchhoff (Ritz) plate reference and the trapezoid/rectangle against it.

use crate::common::{plate, spec};
use solid::{diagnostics, statics};

/// The Kirchhoff (Ritz) reference: with ν = 0 a clamped strip under an end line load bends
/// exactly as a beam of EI = D w (the trial space holds the cubic); with ν = 1/3 the bases
/// converge (increments shrink) and a long strip (AR 10) tends to beam theory with
/// EI = D w (1 − ν²) from above in stiffness (the clamp blocks the anticlastic curvature).
#[test]
fn kirchhoff_reference_reproduces_beam_limits() {
    use solid::kirchhoff::TrapezoidPlate;
    let plate = |w: f64, nu: f64| TrapezoidPlate {
        length: 50.0,
        leading_width: w,
        trailing_width: w,
        rigidity: 1.0,
        poisson: nu,
    };
    let beam0 = 50f64.powi(3) / (3.0 * 20.0);
    let t0 = plate(20.0, 0.0).solve(1.0, 0.0, 8, 3).deflection(50.0, 0.0);
    assert!((t0 / beam0 - 1.0).abs() < 1e-9, "{t0} {beam0}");
    let tips: Vec<f64> = [(10, 4), (12, 6), (14, 8)]
        .iter()
        .map(|&(nx, ny)| {
            plate(5.0, 1.0 / 3.0)
                .solve(1.0, 0.0, nx, ny)
                .deflection(50.0, 0.0)
        })
        .collect();
    let beam = 50f64.powi(3) / (3.0 * 5.0 * (8.0 / 9.0));
    println!(
        "kirchhoff AR 10: tips {tips:?}, beam {beam:.2}, ratio {:.4}",
        tips[2] / beam
    );
    assert!(
        tips[0] < tips[1] && tips[1] < tips[2],
        "Ritz converges from the stiff side"
    );
    assert!(tips[2] - tips[1] < 0.6 * (tips[1] - tips[0]));
    assert!(tips[2] < beam && tips[2] > 0.97 * beam);
    // Uniform pressure p on a ν = 0 strip: beam deflection p w L⁴ / (8 D w).
    let tp = plate(20.0, 0.0).solve(0.0, 1.0, 8, 3).deflection(50.0, 0.0);
    assert!((tp / (50f64.powi(4) / 8.0) - 1.0).abs() < 1e-9, "{tp}");
}

/// Acceptance (§2.2.2, METHOD §6.4): trapezoid w_R = 0.25, AR = L/w_l = 2.5, small end line
/// load. The sloped-edge bending units are calibrated once, as in the seed, so the centre-line
/// tip deflection matches the Kirchhoff plate; then the whole centre line is within 2 % of the
/// plate solution, the corner deflects more than the centre line at the tip (as the plate
/// does), and the same factor carries over to a different load, a uniform pressure (reported,
/// held to 3 %).
#[test]
fn trapezoid_matches_kirchhoff_plate() {
    use solid::kirchhoff::TrapezoidPlate;
    let sets = [
        "swimmer.shape=trapezoid",
        "swimmer.width_ratio=0.25",
        "swimmer.aspect_ratio=2.5",
    ];
    let s = spec(&sets);
    let (factor, before, after) = statics::calibrate_sloped_edges(&s).unwrap();
    println!(
        "trapezoid: sloped_edge_factor = {factor:.3} (tip error {:+.2} % with 1, {:+.3} % after)",
        100.0 * before,
        100.0 * after
    );
    let mut p = plate(
        &[
            &sets[..],
            &[&format!("swimmer.sloped_edge_factor={factor}")],
        ]
        .concat(),
    );
    let r = statics::solve(&mut p, 0.03, None, 1e-7, 5_000_000).unwrap();
    let reference = TrapezoidPlate {
        length: 50.0,
        leading_width: 20.0,
        trailing_width: 80.0,
        rigidity: p.constants().plate_rigidity,
        poisson: 1.0 / 3.0,
    };
    let end = reference.solve(r.tip_load, 0.0, 14, 7);
    let cl = diagnostics::centreline(&p);
    let tip_ref = end.deflection(50.0, 0.0);
    let err = cl
        .iter()
        .map(|c| (c.z - end.deflection(c.x, 0.0)).abs())
        .fold(0.0, f64::max)
        / tip_ref;
    let l = p.lattice();
    let (corner_y, corner_z) = l
        .trailing_edge
        .iter()
        .map(|&v| (l.rest[v as usize][1].abs(), p.positions()[v as usize][2]))
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a });
    let centre_tip = cl.last().unwrap().z;
    println!(
        "trapezoid end load: centre-line max error {:.2} % of the tip deflection; tip {centre_tip:.5} (plate {tip_ref:.5}); corner (|y| = {corner_y:.1}) {corner_z:.5} (plate {:.5})",
        100.0 * err,
        end.deflection(50.0, 40.0)
    );
    assert!(err < 0.02, "{err}");
    assert!(corner_z > centre_tip && end.deflection(50.0, 40.0) > tip_ref);
    // Second load case with the same factor: uniform pressure.
    let pressure = 1e-4;
    let loads = statics::pressure_loads(&p, pressure);
    let scale = pressure * l.area / l.len() as f64;
    statics::solve_loads(&mut p, &loads, 0.0, scale, 1e-7, 5_000_000).unwrap();
    let uni = reference.solve(0.0, pressure, 14, 7);
    let cl = diagnostics::centreline(&p);
    let tip_u = uni.deflection(50.0, 0.0);
    let err_u = cl
        .iter()
        .map(|c| (c.z - uni.deflection(c.x, 0.0)).abs())
        .fold(0.0, f64::max)
        / tip_u;
    println!(
        "trapezoid uniform pressure: centre-line max error {:.2} % of the tip deflection",
        100.0 * err_u
    );
    assert!(err_u < 0.03, "{err_u}");
}

/// The rectangle against the same Kirchhoff plate (no calibration): the small-load centre line
/// of the AR 2.5 plate is within 5 % at Δs = L/22 and the error halves at L/44 (first order:
/// the O(Δs) offset of the lattice clamp, which the sloped-edge calibration of a trapezoid
/// also absorbs).
#[test]
fn rectangle_converges_to_kirchhoff_plate() {
    use solid::kirchhoff::TrapezoidPlate;
    let mut errors = Vec::new();
    for n in [22.0, 44.0] {
        let mut p = plate(&[&format!("swimmer.node_spacing={}", 50.0 / n)]);
        let r = statics::solve(&mut p, 0.03, None, 1e-7, 5_000_000).unwrap();
        let w = p.lattice().width_leading;
        let k = TrapezoidPlate {
            length: 50.0,
            leading_width: w,
            trailing_width: w,
            rigidity: p.constants().plate_rigidity,
            poisson: 1.0 / 3.0,
        }
        .solve(r.tip_load, 0.0, 14, 7);
        let cl = diagnostics::centreline(&p);
        let tip = k.deflection(50.0, 0.0);
        let err = cl
            .iter()
            .map(|c| (c.z - k.deflection(c.x, 0.0)).abs())
            .fold(0.0, f64::max)
            / tip;
        println!(
            "rectangle vs Kirchhoff, Δs = L/{n}: centre-line max error {:.2} % of the tip",
            100.0 * err
        );
        errors.push(err);
    }
    assert!(
        errors[0] < 0.05 && errors[1] < 0.6 * errors[0],
        "{errors:?}"
    );
}
