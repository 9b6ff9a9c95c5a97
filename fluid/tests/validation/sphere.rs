//! Sphere drag at Re = 20 and 100 against the Clift–Grace–Weber correlation and the
//! simulations of Johnson & Patel (1999) and Mittal et al. (2008) (tests/data/, with
//! provenance). The sphere sits inside the fine box of a two-level grid in a periodic coarse box.
//!
//! CI runs Re = 20 at D = 8 (box 16 D long, 12 D wide; measured −0.5 % against the correlation)
//! and Re = 100 at D = 16 (box 20 D long, 12 D wide, fine box 5 D × 4 D × 4 D; measured +2.5 %
//! against Clift–Grace–Weber, +1.1 % against Johnson & Patel, +3.3 % against Mittal et al.),
//! each within the 5 %.
//!
//! Resolution is what matters at Re = 100: the boundary layer is about D/√Re thick, 1.2 cells at
//! D = 12, where C_D comes out +4.9 % / +3.4 % / +5.7 % high; D = 16 lowers it by 2.3 %, as
//! second-order convergence towards the references predicts. Blockage: at D = 12 a 12 D wide box
//! and a 16 D wide box (32 D long) give C_D = 1.1409 and 1.1401, 0.07 % apart (measured;
//! docs/method.md), so 12 D keeps it well under the 2 %.
//!
//! The D = 12 cases are `#[ignore]`d (a few minutes each on 2 cores):
//! `cargo test -p fluid --release --test validation sphere_full -- --ignored --nocapture`.

use crate::common::solver_in_stream;
use fluid::surface::mesh;
use std::f64::consts::PI;

/// Clift, Grace & Weber (1978), Table 5.2, 20 ≤ Re ≤ 260.
fn clift_grace_weber(re: f64) -> f64 {
    24.0 / re * (1.0 + 0.1935 * re.powf(0.6305))
}

/// C_D at `re` read from a `Re, CD` file in tests/data (linear interpolation), if in range.
fn reference(file: &str, re: f64) -> Option<f64> {
    let text = std::fs::read_to_string(format!("{}/tests/data/{file}", env!("CARGO_MANIFEST_DIR")))
        .unwrap();
    let pts: Vec<(f64, f64)> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let mut it = l.split(',').map(|v| v.trim().parse::<f64>().unwrap());
            (it.next().unwrap(), it.next().unwrap())
        })
        .collect();
    pts.windows(2)
        .find(|w| w[0].0 <= re && re <= w[1].0)
        .map(|w| {
            let t = (re - w[0].0) / (w[1].0 - w[0].0);
            w[0].1 + t * (w[1].1 - w[0].1)
        })
}

/// Drag coefficient of a sphere of diameter `d` at `re` with free stream `u`, coarse box of
/// `coarse` cells, fine box of `fine` nodes around the sphere. In a periodic box the wake comes
/// back to the sphere after one box length L_x / U and lowers its drag (by 30 % within three
/// passes at Re = 100 in a 12 D box; by 0.6 % already at 0.95 L_x / U in a 20 D box), so the run
/// stops at `until` L_x / U and the mean is taken over its last 40 %, before the wake returns.
/// The window spans about three periods of the sound waves the impulsive start sends round the
/// box (±0.5 % in C_D at Re = 100).
fn sphere_cd(d: f64, re: f64, u: f64, coarse: [usize; 3], fine: [usize; 3], until: f64) -> f64 {
    sphere_cd_in::<f64>(d, re, u, coarse, fine, until)
}

/// [`sphere_cd`] in storage `T`.
fn sphere_cd_in<T: fluid::real::Stored>(
    d: f64,
    re: f64,
    u: f64,
    coarse: [usize; 3],
    fine: [usize; 3],
    until: f64,
) -> f64 {
    let steps = (until * 2.0 * coarse[0] as f64 / u) as usize;
    let nu = u * d / re;
    let offset = [0, 1, 2].map(|a| ((coarse[a] * 2 - fine[a]) / 4) * 2);
    // Sphere a third of the way into the fine box in x, centred in y and z, off-lattice.
    let centre = [
        offset[0] as f64 + fine[0] as f64 / 3.0 + 0.31,
        offset[1] as f64 + fine[1] as f64 / 2.0 + 0.17,
        offset[2] as f64 + fine[2] as f64 / 2.0 + 0.23,
    ];
    let (verts, tris) = mesh::sphere(centre, d / 2.0, 4);
    let n = verts.len();
    let origin = offset.map(|o| o as f64 + 0.5);
    let mut s = solver_in_stream::<T>(fine, origin, nu, [u, 0.0, 0.0], tris, n);
    s.add_coarse_level(coarse, offset, [u, 0.0, 0.0], None)
        .unwrap();
    let vel = vec![[0.0; 3]; n];
    let (mut sum, mut count) = (0.0, 0);
    for step in 0..steps {
        let fx: f64 = s.step(&verts, &vel).unwrap().iter().map(|f| f[0]).sum();
        if step >= steps * 60 / 100 {
            sum += fx;
            count += 1;
        }
    }
    sum / count as f64 / (0.5 * u * u * PI * d * d / 4.0)
}

#[test]
fn sphere_small_re20_drag() {
    let cd = sphere_cd(8.0, 20.0, 0.04, [64, 48, 48], [32, 32, 32], 0.95);
    assert_within_5_percent(20.0, cd);
}

/// Issue 12: the Re = 20 case in both 16-bit formats, against the references and f32.
#[test]
fn sphere_small_re20_drag_16_bit() {
    use fluid::real::{F16c, F16s};
    let case = (8.0, 20.0, 0.04, [64, 48, 48], [32, 32, 32], 0.95);
    let (d, re, u, coarse, fine, until) = case;
    let f32_cd = sphere_cd_in::<f32>(d, re, u, coarse, fine, until);
    for (name, cd) in [
        ("f16s", sphere_cd_in::<F16s>(d, re, u, coarse, fine, until)),
        ("f16c", sphere_cd_in::<F16c>(d, re, u, coarse, fine, until)),
    ] {
        println!(
            "{name}: C_D = {cd:.4}, {:+.3} % from f32 ({f32_cd:.4})",
            100.0 * (cd / f32_cd - 1.0)
        );
        assert_within_5_percent(re, cd);
    }
}

/// Prints C_D against every reference that covers `re` and asserts it is within 5 % of each.
fn assert_within_5_percent(re: f64, cd: f64) {
    let mut refs = vec![("Clift–Grace–Weber", clift_grace_weber(re))];
    for (who, file) in [
        ("Johnson & Patel", "johnson_patel_1999_sphere_cd.csv"),
        ("Mittal et al.", "mittal_et_al_2008_sphere_cd.csv"),
    ] {
        if let Some(v) = reference(file, re) {
            refs.push((who, v));
        }
    }
    let against: Vec<String> = refs
        .iter()
        .map(|(who, v)| format!("{who} {v:.4} ({:+.2} %)", 100.0 * (cd / v - 1.0)))
        .collect();
    println!("sphere Re = {re}: C_D = {cd:.4}; {}", against.join(", "));
    for (who, v) in refs {
        assert!(
            (cd / v - 1.0).abs() < 0.05,
            "Re {re}: C_D = {cd}, {who} {v} ({:+.2} %)",
            100.0 * (cd / v - 1.0)
        );
    }
}

/// Re = 100 at D = 16, τ_f = 0.529, U = 0.06 (Mach 0.10), about 2 minutes on 2 cores.
#[test]
fn sphere_re100_drag() {
    let cd = sphere_cd(16.0, 100.0, 0.06, [160, 96, 96], [80, 64, 64], 0.9);
    assert_within_5_percent(100.0, cd);
}

/// D = 12, box 32 D long and 16 D wide, τ_f = 0.554 (the published simulations start at Re =
/// 25; Clift–Grace–Weber only).
#[test]
#[ignore = "full size, minutes: see the module doc"]
fn sphere_full_re20() {
    let cd = sphere_cd(12.0, 20.0, 0.03, [192, 96, 96], [64, 48, 48], 0.95);
    assert_within_5_percent(20.0, cd);
}

/// D = 12 in a box 32 D long and 16 D wide, τ_f = 0.518: under-resolved at this Reynolds
/// number (+5.7 % against Mittal et al., measured), kept to show the convergence; it fails.
#[test]
#[ignore = "D = 12 is under-resolved at Re = 100: see the module doc"]
fn sphere_full_re100_d12() {
    let cd = sphere_cd(12.0, 100.0, 0.05, [192, 96, 96], [64, 48, 48], 0.95);
    assert_within_5_percent(100.0, cd);
}
