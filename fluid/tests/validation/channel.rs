//! Flows between two triangulated plates spanning a periodic box off-lattice (wall fractions
//! q = 0.3 / 0.7): body-force Poiseuille flow (L2 < 1 % at width 20, second order), Couette flow
//! with one plate sliding in its plane (linear within 1 %), and float32 ≡ float64 to 1e-4; and
//! Poiseuille flow between plates lying exactly on node planes (q = 0 / 1, L2 < 1 %).

use fluid::real::Stored;
use fluid::solver::{LevelConfig, SurfaceSolver};
use fluid::surface::mesh;

/// Lower plate height (fraction 0.3 off the lattice) and the gap below it.
pub(crate) const Z_LOW: f64 = 3.3;
/// Lower plate height on a node plane (nodes sit at whole numbers here).
const Z_ON_NODES: f64 = 3.0;

pub(crate) struct Channel {
    /// Node heights inside the channel and their velocities u_x.
    z: Vec<f64>,
    u: Vec<f64>,
}

/// Runs the two-plate channel of width `h`, lower plate at `z_low`, to steady state. `force`
/// drives Poiseuille flow, `wall_speed` moves the upper plate in x (Couette).
fn run_channel<T: Stored>(z_low: f64, h: f64, nu: f64, force: f64, wall_speed: f64) -> Channel {
    run_channel_on::<T>(z_low, h, nu, force, wall_speed, |_| {})
}

/// [`run_channel`] with `prepare` applied to the solver before the first step (the GPU tests
/// move it onto the device there).
pub(crate) fn run_channel_on<T: Stored>(
    z_low: f64,
    h: f64,
    nu: f64,
    force: f64,
    wall_speed: f64,
    prepare: impl FnOnce(&mut SurfaceSolver<T>),
) -> Channel {
    let (nx, ny) = (2usize, 2usize);
    let nz = (h + 8.0) as usize;
    let z_high = z_low + h;
    let (mut verts, mut tris) = mesh::rectangle(
        [0.0, 0.0, z_low],
        [nx as f64, 0.0, 0.0],
        [0.0, ny as f64, 0.0],
        2,
        2,
    );
    let (v2, t2) = mesh::rectangle(
        [0.0, 0.0, z_high],
        [nx as f64, 0.0, 0.0],
        [0.0, ny as f64, 0.0],
        2,
        2,
    );
    let off = verts.len() as u32;
    let lower = verts.len();
    verts.extend(v2);
    tris.extend(t2.iter().map(|t| t.map(|k| k + off)));
    let vel: Vec<[f64; 3]> = (0..verts.len())
        .map(|k| {
            if k < lower {
                [0.0; 3]
            } else {
                [wall_speed, 0.0, 0.0]
            }
        })
        .collect();
    let n = verts.len();
    let mut s = SurfaceSolver::<T>::with_config(
        &LevelConfig {
            dims: [nx, ny, nz],
            viscosity: nu,
            force: [force, 0.0, 0.0],
            free_stream: [0.0; 3],
            origin: [0.0; 3],
            memory_limit: None,
        },
        tris,
        n,
    )
    .unwrap();
    prepare(&mut s);
    let profile = |s: &mut SurfaceSolver<T>| -> Vec<f64> {
        s.sync_host().unwrap();
        (0..nz)
            .map(|z| s.level().node_moments([0, 0, z as i64]).1[0])
            .collect()
    };
    let mut last = profile(&mut s);
    // Steady when a further 500 steps change no velocity by more than 1e-9 of the peak.
    for _ in 0..200 {
        for _ in 0..500 {
            s.step(&verts, &vel).unwrap();
        }
        let now = profile(&mut s);
        let peak = now.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        let change = now
            .iter()
            .zip(&last)
            .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        last = now;
        if change < 1e-9 * peak {
            break;
        }
    }
    let mut out = Channel {
        z: Vec::new(),
        u: Vec::new(),
    };
    for (z, u) in last.iter().enumerate() {
        let zf = z as f64;
        if zf > z_low && zf < z_high {
            out.z.push(zf);
            out.u.push(*u);
        }
    }
    out
}

/// Relative L2 error of a profile against `exact(z)`.
fn l2(c: &Channel, exact: impl Fn(f64) -> f64) -> f64 {
    let num: f64 =
        c.z.iter()
            .zip(&c.u)
            .map(|(z, u)| (u - exact(*z)).powi(2))
            .sum();
    let den: f64 = c.z.iter().map(|z| exact(*z).powi(2)).sum();
    (num / den).sqrt()
}

/// Poiseuille error at width `h`, lower wall at `z_low`, for u_max = 0.01 (Ma ≈ 0.017).
fn poiseuille_error(z_low: f64, h: f64) -> f64 {
    poiseuille_error_in::<f64>(z_low, h).0
}

/// [`poiseuille_error`] in storage `T`, with the profile.
fn poiseuille_error_in<T: Stored>(z_low: f64, h: f64) -> (f64, Channel) {
    poiseuille_error_on::<T>(z_low, h, |_| {})
}

/// [`poiseuille_error_in`] with `prepare` applied to the solver before the first step.
pub(crate) fn poiseuille_error_on<T: Stored>(
    z_low: f64,
    h: f64,
    prepare: impl FnOnce(&mut SurfaceSolver<T>),
) -> (f64, Channel) {
    let nu = 0.1;
    let force = 8.0 * nu * 0.01 / (h * h);
    let c = run_channel_on::<T>(z_low, h, nu, force, 0.0, prepare);
    let e = l2(&c, |z| force / (2.0 * nu) * (z - z_low) * (z_low + h - z));
    (e, c)
}

/// Issue 12: both 16-bit formats against the width-20 Poiseuille tolerance and the f32
/// profile. They fail it (measured L2 3.5 % in f16s, 1.8 % in f16c): the flow accelerates
/// from rest, and once the net change per step falls below half a storage ulp nothing changes
/// any more, short of the steady state. The spec refuses a body force with 16-bit storage
/// (shared/src/spec/fluid.rs); the test stays to measure it (docs/method.md, "16-bit
/// population storage").
#[test]
#[ignore = "fails by design: 16-bit storage stagnates short of a forced steady state"]
fn poiseuille_16_bit_width_20() {
    use fluid::real::{F16c, F16s};
    let (_, f32_profile) = poiseuille_error_in::<f32>(Z_LOW, 20.0);
    let runs = [
        ("f16s", poiseuille_error_in::<F16s>(Z_LOW, 20.0)),
        ("f16c", poiseuille_error_in::<F16c>(Z_LOW, 20.0)),
    ];
    let mut from_f32 = vec![];
    for (name, (e, c)) in &runs {
        let num: f64 =
            c.u.iter()
                .zip(&f32_profile.u)
                .map(|(x, y)| (x - y).powi(2))
                .sum();
        let den: f64 = f32_profile.u.iter().map(|x| x * x).sum();
        let rel = (num / den).sqrt();
        println!("Poiseuille width 20 {name}: L2 error {e:.4e}, {rel:.3e} from f32");
        from_f32.push(rel);
    }
    for ((name, (e, _)), rel) in runs.iter().zip(from_f32) {
        assert!(*e < 0.01, "{name}: L2 = {e}");
        assert!(rel < 0.01, "{name}: {rel} from f32");
    }
}

#[test]
fn poiseuille_between_off_lattice_plates_is_second_order() {
    let e20 = poiseuille_error(Z_LOW, 20.0);
    let e40 = poiseuille_error(Z_LOW, 40.0);
    println!(
        "Poiseuille L2 error: width 20 {:.4e}, width 40 {:.4e}, ratio {:.2}",
        e20,
        e40,
        e20 / e40
    );
    assert!(e20 < 0.01, "width 20: L2 = {e20}");
    assert!(e20 / e40 >= 3.0, "ratio {}", e20 / e40);
}

/// Both plates exactly on node planes: the nodes on a plate belong to the side its normal (+z)
/// points to, so the lower plate's nodes are channel nodes at the wall and the upper plate's are
/// outside (docs/method.md, "Nodes lying on the surface"). Before that rule such plates leaked.
#[test]
fn poiseuille_between_plates_on_node_planes() {
    let e = poiseuille_error(Z_ON_NODES, 20.0);
    println!("Poiseuille L2 error, plates on node planes, width 20: {e:.4e}");
    assert!(e < 0.01, "L2 = {e}");
}

#[test]
fn couette_with_sliding_plate_is_linear() {
    let (h, speed) = (20.0, 0.01);
    let c = run_channel::<f64>(Z_LOW, h, 0.1, 0.0, speed);
    let worst = c.z.iter().zip(&c.u).fold(0.0f64, |a, (z, u)| {
        a.max((u - speed * (z - Z_LOW) / h).abs())
    });
    println!("Couette max error {:.3e} of the wall speed", worst / speed);
    assert!(worst < 0.01 * speed, "max error {worst}");
}

#[test]
fn float32_matches_float64_on_the_channel() {
    let (h, nu) = (20.0, 0.1);
    let force = 8.0 * nu * 0.01 / (h * h);
    let a = run_channel::<f64>(Z_LOW, h, nu, force, 0.0);
    let b = run_channel::<f32>(Z_LOW, h, nu, force, 0.0);
    let num: f64 = a.u.iter().zip(&b.u).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = a.u.iter().map(|x| x * x).sum();
    let rel = (num / den).sqrt();
    println!("channel f32 vs f64 relative L2 difference {rel:.3e}");
    assert!(rel < 1e-4, "{rel}");
}
