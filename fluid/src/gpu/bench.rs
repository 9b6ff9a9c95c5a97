//! `fluid bench --backend gpu`: the device's copy bandwidth and the bulk kernel's MLUPS on a
//! periodic box, measured in one run, and the roofline fraction MLUPS / (copy bandwidth /
//! bytes per node update: 152 in f32, 76 in f16s), the figure FluidX3D's papers report (Lehmann et al., Computation
//! 10(6) 92, 2022).

use super::{Gpu, GpuLevel, GpuStored};
use crate::bench::{bytes_per_update, median, plate_in_box, roofline_fraction, spec_with};
use crate::error::FluidError;
use crate::level::Level;
use crate::real::F16s;
use serde::Serialize;
use std::sync::Arc;
use std::time::Instant;

/// One timed GPU case.
#[derive(Debug, Clone, Serialize)]
pub struct GpuCase {
    /// What was run.
    pub case: String,
    /// Storage precision.
    pub precision: String,
    /// Node counts.
    pub cells: [usize; 3],
    /// Steps timed per repetition.
    pub steps: u64,
    /// Median MLUPS over the repetitions, and the range.
    pub mlups: f64,
    /// Slowest repetition.
    pub mlups_min: f64,
    /// Fastest repetition.
    pub mlups_max: f64,
    /// Bytes per node update (38 populations moved: 152 in f32, 76 in f16s).
    pub bytes_per_cell_update: usize,
    /// MLUPS over copy bandwidth / bytes per update.
    pub roofline_fraction: f64,
}

/// The GPU bench report.
#[derive(Debug, Clone, Serialize)]
pub struct GpuBenchReport {
    /// Adapter, backend and driver.
    pub device: String,
    /// Whether it is a CPU driver (then the figures say nothing about a GPU).
    pub cpu_driver: bool,
    /// Repetitions of every case.
    pub reps: usize,
    /// Bytes per buffer of the copy probe.
    pub copy_probe_bytes: u64,
    /// Best copy bandwidth over the repetitions (read + written), B/s.
    pub copy_bytes_per_s: f64,
    /// The cases.
    pub cases: Vec<GpuCase>,
    /// What the GPU backend does not run yet, named so a reader does not look for it.
    pub not_yet: Vec<String>,
}

/// Copy probe and periodic box of `size`³ nodes in f32 and, where the device has 16-bit
/// shaders, f16s; `reps` repetitions each, each running enough steps to take about `seconds`.
pub fn run(size: usize, reps: usize, seconds: f64) -> Result<GpuBenchReport, FluidError> {
    let gpu = Arc::new(Gpu::new()?);
    let reps = reps.max(1);
    let limit = gpu
        .limits
        .max_storage_buffer_binding_size
        .min(gpu.limits.max_buffer_size);
    let copy_bytes = (512u64 << 20).min(limit);
    let mut copy = 0.0f64;
    for _ in 0..reps {
        copy = copy.max(gpu.copy_bandwidth(copy_bytes, 20)?);
    }
    let mut cases = vec![
        periodic_box::<f32>(&gpu, size, reps, seconds, copy)?,
        box_with_plate::<f32>(&gpu, size, reps, seconds, copy)?,
    ];
    let mut not_yet = vec!["two grid levels".to_string()];
    if gpu.has_f16() {
        cases.push(periodic_box::<F16s>(&gpu, size, reps, seconds, copy)?);
        cases.push(box_with_plate::<F16s>(&gpu, size, reps, seconds, copy)?);
    } else {
        not_yet.push("f16s: this adapter has no SHADER_F16".into());
    }
    not_yet.push("f16c (no 16-bit type for it on the device)".into());
    Ok(GpuBenchReport {
        device: gpu.name(),
        cpu_driver: gpu.is_cpu(),
        reps,
        copy_probe_bytes: copy_bytes,
        copy_bytes_per_s: copy,
        cases,
        not_yet,
    })
}

/// The periodic box of `size`³ nodes stored as `T`: median MLUPS of `reps` repetitions.
fn periodic_box<T: GpuStored>(
    gpu: &Arc<Gpu>,
    size: usize,
    reps: usize,
    seconds: f64,
    copy: f64,
) -> Result<GpuCase, FluidError> {
    let dims = [size; 3];
    let mut level = Level::<T>::new(dims, 0.01, [0.0; 3]);
    level.init_equilibrium(|p| (0.0, [0.01 * ((p[1] as f64) * 0.1).sin(), 0.0, 0.0]));
    let mut box_ = GpuLevel::from_level(gpu, &level)?;
    drop(level);
    box_.time_steps(2)?;
    let (steps, mut rates) = timed(reps, seconds, dims, |n| Ok(box_.time_steps(n)?))?;
    Ok(case::<T>("periodic_box", dims, steps, &mut rates, copy))
}

/// The CPU bench's plunging plate (`plate_fine_box`) scaled to a periodic box of `size`³
/// nodes stored as `T`, on the device: whole fluid steps, the boundary's round trip to the
/// host included (cut links, refill, bounce-back, nodal forces).
fn box_with_plate<T: GpuStored>(
    gpu: &Arc<Gpu>,
    size: usize,
    reps: usize,
    seconds: f64,
    copy: f64,
) -> Result<GpuCase, FluidError> {
    let n = size as f64;
    let spec = spec_with(
        &[
            "fluid.levels=1",
            &format!("fluid.fine_cells=[{size}, {size}, {size}]"),
            "fluid.fine_offset=[0.0, 0.0, 0.0]",
            &format!("swimmer.length={}", n / 4.0),
            &format!("actuation.amplitude={}", n / 40.0),
            &format!(
                "fluid.standalone.position=[{}, {}, {}]",
                0.375 * n + 0.3,
                0.5 * n + 0.2,
                0.5 * n + 0.1
            ),
        ],
        T::NAME,
    );
    let (mut solver, mut plunge) = plate_in_box::<T>(&spec);
    solver.run_on(Box::new(GpuLevel::from_level(gpu, solver.level())?))?;
    let mut run = |steps: u64| -> Result<f64, FluidError> {
        let t = Instant::now();
        for _ in 0..steps {
            plunge.advance();
            solver.step(&plunge.pos, &plunge.vel)?;
        }
        Ok(t.elapsed().as_secs_f64())
    };
    // Two steps to warm up (the first finds every link).
    run(2)?;
    let dims = spec.fluid.fine_cells;
    let (steps, mut rates) = timed(reps, seconds, dims, run)?;
    Ok(case::<T>("box_with_plate", dims, steps, &mut rates, copy))
}

/// MLUPS of `reps` repetitions of `run(steps)` (seconds for `steps` steps) on `dims` nodes,
/// `steps` even and sized from a 4-step probe to take about `seconds`.
fn timed(
    reps: usize,
    seconds: f64,
    dims: [usize; 3],
    mut run: impl FnMut(u64) -> Result<f64, FluidError>,
) -> Result<(u64, Vec<f64>), FluidError> {
    let probe = run(4)?.max(1e-6) / 4.0;
    let steps = ((seconds / probe) as u64).clamp(2, 2000) / 2 * 2;
    let nodes = dims.iter().product::<usize>() as f64;
    let rates = (0..reps)
        .map(|_| run(steps).map(|t| nodes * steps as f64 / t / 1e6))
        .collect::<Result<_, _>>()?;
    Ok((steps, rates))
}

/// A timed case from its repetitions' MLUPS.
fn case<T: GpuStored>(
    name: &str,
    cells: [usize; 3],
    steps: u64,
    rates: &mut [f64],
    copy: f64,
) -> GpuCase {
    let mlups = median(rates);
    let bytes = bytes_per_update::<T>();
    GpuCase {
        case: name.into(),
        precision: T::NAME.into(),
        cells,
        steps,
        mlups,
        mlups_min: rates[0],
        mlups_max: rates[rates.len() - 1],
        bytes_per_cell_update: bytes,
        roofline_fraction: roofline_fraction(mlups, copy, bytes),
    }
}
