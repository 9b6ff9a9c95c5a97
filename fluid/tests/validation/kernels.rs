//! Contract: the fast AA kernel (f32/f64 storage, any parity, vector chunks and row tails)
//! computes the same populations as the slow reference kernel.

use fluid::kernel::reference::ReferenceLattice;
use fluid::lattice::{Q, W};
use fluid::level::Level;

fn smooth_field(p: [usize; 3]) -> (f64, [f64; 3]) {
    let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
    (
        0.01 * (0.3 * x + 0.7 * y).sin(),
        [
            0.05 * (0.5 * y + 0.2 * z).cos(),
            0.03 * (0.4 * x).sin(),
            0.02 * (0.9 * x + 0.3 * y + 1.1 * z).cos(),
        ],
    )
}

/// Runs both kernels `steps` steps on a 21 × 6 × 5 box (one full 16-node chunk and a tail).
fn max_difference<T: fluid::real::Stored>(steps: usize) -> f64 {
    let dims = [21, 6, 5];
    let nu = 0.05;
    let force = [1e-4, -2e-4, 3e-5];
    let mut fast = Level::<T>::new(dims, nu, force);
    fast.init_equilibrium(smooth_field);
    let mut slow = ReferenceLattice {
        dims,
        f: Vec::new(),
        lambda: fluid::collision::lambda(nu),
        lambda_nu: -1.0,
        force,
    };
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                // Start the reference from exactly the values the fast kernel stores.
                let g = fast.node_populations([x as i64, y as i64, z as i64]);
                let mut f = [0.0; Q];
                for i in 0..Q {
                    f[i] = g[i] + W[i];
                }
                slow.f.push(f);
            }
        }
    }
    for _ in 0..steps {
        fast.stream_collide();
        slow.step();
    }
    let mut worst = 0.0f64;
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let g = fast.node_populations([x as i64, y as i64, z as i64]);
                let f = slow.f[slow.node([x as i64, y as i64, z as i64])];
                for i in 0..Q {
                    worst = worst.max((g[i] + W[i] - f[i]).abs());
                }
            }
        }
    }
    worst
}

#[test]
fn aa_kernel_matches_reference_f64_even_and_odd_steps() {
    for steps in [1, 2, 7] {
        let d = max_difference::<f64>(steps);
        assert!(d < 1e-13, "{steps} steps: max |Δf| = {d:e}");
    }
}

#[test]
fn aa_kernel_matches_reference_f32_to_rounding() {
    let d = max_difference::<f32>(7);
    // Deviations are O(1e-2); f32 rounding of each step is ~1e-9 on them.
    assert!(d < 1e-7, "max |Δf| = {d:e}");
}
