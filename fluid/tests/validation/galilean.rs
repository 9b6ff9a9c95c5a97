//! Galilean check (issue 3 acceptance): a rigid square plate translating at −U x̂ through still
//! fluid and the same plate held fixed in a uniform stream +U x̂ feel the same mean drag within
//! 1 %. The moving case exercises the refill of nodes the plate sweeps over every step.

use crate::common::{shifted_x, solver_in_stream};
use fluid::solver::SurfaceSolver;
use fluid::surface::mesh;
use shared::spec::{MomentumExchange, Refill, SurfaceMethod};

const U: f64 = 0.02;
const STEPS: usize = 800;

fn mean_drag(moving: bool) -> (f64, usize) {
    mean_drag_with(moving, 4, |_| {})
}

/// Mean drag over the last three quarters of the run and the number of node refills, for the
/// plate meshed as `cells` × `cells` squares and the solver's schemes set by `configure`.
fn mean_drag_with(
    moving: bool,
    cells: usize,
    configure: impl Fn(&mut SurfaceSolver<f64>),
) -> (f64, usize) {
    let dims = [64, 24, 24];
    let (verts0, tris) = mesh::rectangle(
        [40.37, 8.13, 7.91],
        [0.0, 8.0, 0.0],
        [0.0, 0.0, 8.0],
        cells,
        cells,
    );
    let n = verts0.len();
    let stream = if moving { [0.0; 3] } else { [U, 0.0, 0.0] };
    let mut s = solver_in_stream::<f64>(dims, [0.0; 3], 0.02, stream, tris, n);
    configure(&mut s);
    let vel = vec![if moving { [-U, 0.0, 0.0] } else { [0.0; 3] }; n];
    let (mut sum, mut count, mut refilled) = (0.0, 0, 0);
    for step in 0..STEPS {
        let shift = if moving { -U * step as f64 } else { 0.0 };
        let pos = shifted_x(&verts0, shift);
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

/// The immersed boundary (docs/method.md, "Immersed boundary") keeps the Galilean check within
/// the same 1 %: its plate moving at −U against its plate held in the stream.
#[test]
fn immersed_boundary_passes_the_galilean_check() {
    let run = |moving: bool| {
        mean_drag_with(moving, 8, |s| {
            s.set_surface_method(SurfaceMethod::Immersed, 4)
        })
        .0
    };
    let (moving, fixed) = (run(true), run(false));
    let rel = (moving - fixed).abs() / fixed.abs();
    println!(
        "Galilean, immersed boundary: mean drag moving {moving:.6e}, fixed {fixed:.6e}, {:.3} %",
        100.0 * rel
    );
    assert!(rel < 0.01, "relative difference {rel}");
}

/// Every selectable boundary scheme (docs/method.md, comparison table) keeps the Galilean check
/// within its 1 %; prints each difference.
#[test]
fn every_boundary_scheme_passes_the_galilean_check() {
    let (fixed, _) = mean_drag(false);
    for r in [Refill::Equilibrium, Refill::Extrapolation] {
        for e in [MomentumExchange::Plain, MomentumExchange::Galilean] {
            for ramp in [0, 4] {
                let (moving, _) = mean_drag_with(true, 4, |s| s.set_boundary_schemes(r, e, ramp));
                let rel = (moving - fixed).abs() / fixed.abs();
                println!(
                    "Galilean, refill {}, exchange {}, link ramp {ramp}: {:.3} %",
                    r.as_str(),
                    e.as_str(),
                    100.0 * rel
                );
                assert!(rel < 0.01, "relative difference {rel}");
            }
        }
    }
}

/// Frame change (`shift_frame`, used to keep a free swimmer in the fine box) on a two-level
/// grid: a transverse wave u_z = A e^{−ν k² t} sin(k (x − X(t))) carried by a uniform stream U
/// across the coarse–fine interface; halfway through, the frame changes by U, after which the
/// wave must stand still and the stream vanish. Fitted over the coarse level (whose interior
/// nodes are restricted from the fine level): the wave sits at X = U t/2 within one fine lattice
/// unit (30 expected; without the shift it would be 60, with one level left unshifted the
/// levels would disagree by 30), its amplitude follows the viscous decay within 1 %, and the
/// remaining stream is below 1 % of U on both levels.
#[test]
fn frame_shift_mid_run_stops_an_advected_wave() {
    use fluid::refinement::TwoLevel;
    use std::f64::consts::PI;
    let (coarse, fine, offset) = ([48usize, 4, 4], [32usize, 8, 8], [32usize, 0, 0]);
    let (u, a, nu, steps) = (0.05, 0.005, 0.02, 1200);
    let k = 2.0 * PI / (2.0 * coarse[0] as f64);
    let mut g = TwoLevel::<f64>::new(coarse, fine, offset, nu, [0.0; 3]);
    g.init(offset, |p| (0.0, [u, 0.0, a * (k * p[0]).sin()]));
    for step in 0..steps {
        if step == steps / 2 {
            g.shift_frame([u, 0.0, 0.0]).unwrap();
        }
        g.step();
    }
    let t = steps as f64;
    let amp = a * (-nu * k * k * t).exp();
    let moved = u * t / 2.0;
    // Projection of u_z on sin/cos about the expected position: phase → displacement error.
    let c = g.refinement.coarse();
    let (mut s_sum, mut c_sum, mut stream) = (0.0, 0.0, 0.0f64);
    for x in 0..coarse[0] as i64 {
        let (_, v) = c.node_moments([x, 1, 1]);
        let phase = k * (2.0 * x as f64 + 1.0 - moved);
        s_sum += v[2] * phase.sin();
        c_sum += v[2] * phase.cos();
        stream = stream.max(v[0].abs());
    }
    for x in 0..fine[0] as i64 {
        stream = stream.max(g.fine.node_moments([x, 3, 3]).1[0].abs());
    }
    let half = coarse[0] as f64 / 2.0;
    let fitted_amp = (s_sum * s_sum + c_sum * c_sum).sqrt() / half;
    let offset_error = c_sum.atan2(s_sum) / k;
    println!(
        "frame shift: wave at {moved} {offset_error:+.3} fine units, amplitude {:+.3} % of the \
         viscous decay, remaining stream {:.3} % of U",
        100.0 * (fitted_amp / amp - 1.0),
        100.0 * stream / u
    );
    assert!(offset_error.abs() < 1.0, "wave off by {offset_error}");
    assert!(
        (fitted_amp / amp - 1.0).abs() < 0.01,
        "amplitude {fitted_amp} vs {amp}"
    );
    assert!(stream < 0.01 * u, "stream {stream}");
}
