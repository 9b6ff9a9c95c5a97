//! `fluid bench`: memory bandwidth and solver MLUPS measured in the same run, and the
//! roofline fraction MLUPS / (bandwidth / (38 × bytes per population)) of issue 3 item 6.

use crate::bandwidth;
use crate::level::Level;
use crate::real::Real;
use serde::Serialize;
use std::time::Instant;

/// Bytes the AA scheme moves per node update: each of the 19 populations read once and
/// written once (the halo fill/fold of odd steps is not counted; it is < 3 % at 128³).
pub fn bytes_per_update<T: Real>() -> usize {
    38 * T::BYTES
}

/// One timed case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// What was run.
    pub case: String,
    /// `f32` or `f64`.
    pub precision: String,
    /// Node counts.
    pub cells: [usize; 3],
    /// Steps timed.
    pub steps: u64,
    /// Million lattice (node) updates per second.
    pub mlups: f64,
    /// Bytes moved per node update by this scheme.
    pub bytes_per_cell_update: usize,
    /// MLUPS / (bandwidth / (38 × bytes per population)).
    pub roofline_fraction: f64,
    /// Bytes of population storage the case streams through each step. Where this is below
    /// the last-level cache (480 MiB on the development VM), part of the traffic is served
    /// from it and the fraction can exceed 1: the bandwidth probe's arrays are larger on
    /// purpose, so the denominator stays the DRAM figure.
    pub working_set_bytes: u64,
}

/// MLUPS of `steps` stream-collide steps on a periodic box of `dims` nodes (a few warm-up
/// steps first, so page faults are not timed).
pub fn periodic_box<T: Real>(dims: [usize; 3], steps: u64) -> f64 {
    let mut lvl = Level::<T>::new(dims, 0.01, [0.0; 3]);
    lvl.init_equilibrium(|p| (0.0, [0.02 * ((p[1] as f64) * 0.1).sin(), 0.0, 0.0]));
    for _ in 0..2 {
        lvl.stream_collide();
    }
    let t = Instant::now();
    for _ in 0..steps {
        lvl.stream_collide();
    }
    let secs = t.elapsed().as_secs_f64();
    let cells = (dims[0] * dims[1] * dims[2]) as f64;
    cells * steps as f64 / secs / 1e6
}

/// Roofline fraction for `mlups` at `bandwidth` B/s with `bytes` per population.
pub fn roofline_fraction(mlups: f64, bandwidth: f64, bytes: usize) -> f64 {
    mlups * 1e6 / (bandwidth / (38.0 * bytes as f64))
}

/// MLUPS of the surface-coupled step (crossings, refill, stream-collide, bounce-back, forces)
/// on a `dims` box with a plunging `len × width` plate about 2.3 units between mesh nodes,
/// leading edge 50 units (or a quarter of the box) from the −x face, centred in y and z.
pub fn plate_box<T: Real>(dims: [usize; 3], len: f64, width: f64, steps: u64) -> f64 {
    use crate::solver::SurfaceSolver;
    let le = [
        (dims[0] as f64 / 4.0).min(50.0) + 0.37,
        dims[1] as f64 / 2.0 + 0.21,
        dims[2] as f64 / 2.0 + 0.13,
    ];
    let (rest, tris) = crate::standalone::trapezoid(le, len, width, width, 2.325);
    let n = rest.len();
    let mut s = SurfaceSolver::<T>::new(
        dims,
        std::f64::consts::PI / 1000.0,
        [0.0; 3],
        [0.0; 3],
        [0.0; 3],
        tris,
        n,
    )
    .expect("bench grid fits");
    s.set_check_interval(0);
    // The seed's plunge, A0 = 5, τ = 2000, sped up 10× so the plate visibly moves in few steps.
    let (a0, w) = (
        5.0f64.min(dims[2] as f64 / 8.0),
        2.0 * std::f64::consts::PI / 200.0,
    );
    let mut pos = rest.clone();
    let mut vel = vec![[0.0; 3]; n];
    let mut run = |s: &mut SurfaceSolver<T>, k: u64| {
        let t = k as f64;
        for (p, (q, v)) in rest.iter().zip(pos.iter_mut().zip(vel.iter_mut())) {
            *q = [p[0], p[1], p[2] + a0 * ((w * t).cos() - 1.0)];
            *v = [0.0, 0.0, -a0 * w * (w * t).sin()];
        }
        s.step(&pos, &vel).expect("bench run stays stable");
    };
    for k in 0..2 {
        run(&mut s, k);
    }
    let t = Instant::now();
    for k in 2..2 + steps {
        run(&mut s, k);
    }
    let secs = t.elapsed().as_secs_f64();
    (dims[0] * dims[1] * dims[2]) as f64 * steps as f64 / secs / 1e6
}

/// The whole `fluid bench` report.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Rayon threads used.
    pub threads: usize,
    /// Whether the small CI sizes were used.
    pub quick: bool,
    /// Best copy-kernel bandwidth over the probes, B/s.
    pub copy_bytes_per_s: f64,
    /// Best in-place read-modify-write bandwidth over the probes, B/s.
    pub rmw_bytes_per_s: f64,
    /// The larger of the two: the denominator of the roofline fraction, B/s.
    pub bandwidth_bytes_per_s: f64,
    /// The timed cases.
    pub cases: Vec<CaseResult>,
}

fn case<T: Real>(name: &str, dims: [usize; 3], steps: u64, mlups: f64) -> CaseResult {
    CaseResult {
        case: name.to_string(),
        precision: T::NAME.to_string(),
        cells: dims,
        steps,
        mlups,
        bytes_per_cell_update: bytes_per_update::<T>(),
        roofline_fraction: 0.0,
        working_set_bytes: crate::field::Populations::<T>::bytes_for(dims) as u64,
    }
}

/// Runs the benchmark: bandwidth probe, periodic box (128³, or 48³ with `quick`) and the
/// free-swimming fine box with a plunging plate (200 × 100 × 150, or 64 × 32 × 32), f32 and f64,
/// then a second bandwidth probe; the larger bandwidth seen is the one fractions use, so noise
/// can only lower the reported fraction.
pub fn run(quick: bool) -> BenchReport {
    let (box_n, box_steps, plate_dims, plate, plate_steps, bw_bytes) = if quick {
        (48, 20, [64, 32, 32], (20.0, 8.0), 10, 64usize << 20)
    } else {
        (128, 60, [200, 100, 150], (50.0, 20.0), 20, 512usize << 20)
    };
    let dims = [box_n; 3];
    let bw0 = bandwidth::measure(bw_bytes, 3);
    let mut cases = vec![
        case::<f32>(
            "periodic_box",
            dims,
            box_steps,
            periodic_box::<f32>(dims, box_steps),
        ),
        case::<f64>(
            "periodic_box",
            dims,
            box_steps,
            periodic_box::<f64>(dims, box_steps),
        ),
        case::<f32>(
            "plate_fine_box",
            plate_dims,
            plate_steps,
            plate_box::<f32>(plate_dims, plate.0, plate.1, plate_steps),
        ),
        case::<f64>(
            "plate_fine_box",
            plate_dims,
            plate_steps,
            plate_box::<f64>(plate_dims, plate.0, plate.1, plate_steps),
        ),
    ];
    let bw1 = bandwidth::measure(bw_bytes, 3);
    let copy = bw0.copy_bytes_per_s.max(bw1.copy_bytes_per_s);
    let rmw = bw0.rmw_bytes_per_s.max(bw1.rmw_bytes_per_s);
    let best = copy.max(rmw);
    for c in cases.iter_mut() {
        let bytes = c.bytes_per_cell_update / 38;
        c.roofline_fraction = roofline_fraction(c.mlups, best, bytes);
    }
    BenchReport {
        threads: rayon::current_num_threads(),
        quick,
        copy_bytes_per_s: copy,
        rmw_bytes_per_s: rmw,
        bandwidth_bytes_per_s: best,
        cases,
    }
}
