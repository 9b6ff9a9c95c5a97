//! Galilean check (issue 3 acceptance): a rigid square plate translating at −U x̂ through still
//! fluid and the same plate held fixed in a uniform stream +U x̂ feel the same mean drag within
//! 1 %. The moving case exercises the refill of nodes the plate sweeps over every step.

use fluid::solver::SurfaceSolver;
use fluid::surface::mesh;

const U: f64 = 0.02;
const STEPS: usize = 800;

fn mean_drag(moving: bool) -> (f64, usize) {
    let dims = [64, 24, 24];
    let (verts0, tris) =
        mesh::rectangle([40.37, 8.13, 7.91], [0.0, 8.0, 0.0], [0.0, 0.0, 8.0], 4, 4);
    let n = verts0.len();
    let stream = if moving { [0.0; 3] } else { [U, 0.0, 0.0] };
    let mut s = SurfaceSolver::<f64>::new(dims, 0.02, [0.0; 3], stream, [0.0; 3], tris, n).unwrap();
    let vel = vec![if moving { [-U, 0.0, 0.0] } else { [0.0; 3] }; n];
    let (mut sum, mut count, mut refilled) = (0.0, 0, 0);
    for step in 0..STEPS {
        let shift = if moving { -U * step as f64 } else { 0.0 };
        let pos: Vec<[f64; 3]> = verts0.iter().map(|p| [p[0] + shift, p[1], p[2]]).collect();
        let drag: f64 = s.step(&pos, &vel).unwrap().iter().map(|v| v[0]).sum();
        refilled += s.last_refilled();
        if step >= STEPS / 4 {
            sum += drag;
            count += 1;
        }
    }
    (sum / count as f64, refilled)
}

#[test]
fn moving_plate_and_fixed_plate_in_stream_give_the_same_drag() {
    let (moving, refilled) = mean_drag(true);
    let (fixed, _) = mean_drag(false);
    let rel = (moving - fixed).abs() / fixed.abs();
    println!("Galilean: mean drag moving {moving:.6e}, fixed {fixed:.6e}, difference {:.3} %, {refilled} node refills", 100.0 * rel);
    assert!(refilled > 0);
    assert!(rel < 0.01, "relative difference {rel}");
}
