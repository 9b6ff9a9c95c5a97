//! Contracts: one rayon thread ≡ two threads, and a run resumed from a checkpoint ≡ the
//! uninterrupted run, bit for bit (a moving plate with refills, on two grid levels).

use crate::common::solver_in_stream;
use fluid::solver::SurfaceSolver;
use fluid::surface::mesh;

fn build() -> (SurfaceSolver<f32>, Vec<[f64; 3]>) {
    let (verts, tris) = mesh::rectangle([20.3, 9.1, 12.2], [8.0, 0.0, 0.0], [0.0, 6.0, 0.0], 4, 3);
    let n = verts.len();
    let mut s = solver_in_stream::<f32>([32, 24, 24], [8.5; 3], 0.02, [0.01, 0.0, 0.0], tris, n);
    s.add_coarse_level([28, 24, 24], [8, 8, 8], [0.01, 0.0, 0.0], None)
        .unwrap();
    (s, verts)
}

/// Steps `from..to` of a plunging plate; returns the forces of the last step (the GPU
/// resume test drives the same motion).
pub(crate) fn advance(
    s: &mut SurfaceSolver<f32>,
    rest: &[[f64; 3]],
    from: usize,
    to: usize,
) -> Vec<[f64; 3]> {
    let mut last = Vec::new();
    for k in from..to {
        let t = k as f64;
        let w = 2.0 * std::f64::consts::PI / 40.0;
        let pos: Vec<[f64; 3]> = rest
            .iter()
            .map(|p| [p[0], p[1], p[2] + 1.5 * (w * t).cos()])
            .collect();
        let vel = vec![[0.0, 0.0, -1.5 * w * (w * t).sin()]; rest.len()];
        last = s.step(&pos, &vel).unwrap().to_vec();
    }
    last
}

#[test]
fn one_thread_equals_two_and_three_threads_bit_for_bit() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let (mut s, rest) = build();
            let f = advance(&mut s, &rest, 0, 30);
            (f, s.state())
        })
    };
    let (f1, s1) = run(1);
    // Two threads is CI's count; three splits every parallel loop unevenly.
    for threads in [2, 3] {
        let (f, s) = run(threads);
        assert_eq!(f1, f, "{threads} threads");
        assert!(s1 == s, "states differ with {threads} threads");
    }
}

#[test]
fn resumed_run_equals_uninterrupted_bit_for_bit() {
    let (mut a, rest) = build();
    advance(&mut a, &rest, 0, 21);
    let checkpoint = a.state();
    let through = advance(&mut a, &rest, 21, 40);
    let (mut b, _) = build();
    b.restore(&checkpoint).unwrap();
    let resumed = advance(&mut b, &rest, 21, 40);
    assert_eq!(through, resumed);
    assert!(a.state() == b.state());
}
