//! The GPU backend against the CPU (issue 13): the bulk kernel on a perturbed periodic box
//! against the slow f64 reference kernel and the CPU's f32 kernel, mass conservation, and
//! the Taylor–Green decay's viscosity; the same for f16s storage where the device has it. Tolerances are the issue's: 1e-5 relative in the
//! populations after 100 steps (f32 rounding over 100 steps is ~1e-6), mass to 1e-6, ν to 1 %.
//!
//! Without an adapter these tests say so and pass, except under `CI=true`, where they fail:
//! CI installs the CPU Vulkan driver (lavapipe), so a missing adapter there is a broken set-up.

use crate::taylor_green::{kinetic_energy, taylor_green_start};
use fluid::gpu::{Gpu, GpuLevel, GpuStored};
use fluid::kernel::reference::ReferenceLattice;
use fluid::lattice::{Q, W};
use fluid::level::Level;
use fluid::solver::SurfaceSolver;
use fluid::surface::mesh;
use shared::spec::SurfaceMethod;
use std::sync::Arc;

/// The device, or `None` (with a note) where there is none and this is not CI.
fn device() -> Option<Arc<Gpu>> {
    match Gpu::new() {
        Ok(g) => {
            println!("GPU: {}", g.name());
            Some(Arc::new(g))
        }
        Err(e) if std::env::var("CI").is_ok_and(|v| v == "true") => {
            panic!("CI=true but no GPU adapter: {e}")
        }
        Err(e) => {
            eprintln!("skipping the GPU test: {e}");
            None
        }
    }
}

/// A 32³ box at rest plus random perturbations of every population (xorshift, fixed seed),
/// of size 1e-3, and a small body force so the force terms are exercised too.
fn perturbed_box<T: GpuStored>() -> Level<T> {
    let dims = [32, 32, 32];
    let mut level = Level::<T>::new(dims, 0.04, [2e-6, -1e-6, 5e-7]);
    level.init_equilibrium(|_| (0.0, [0.0; 3]));
    let mut s = 0x2545_F491u32;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        f64::from(s) / f64::from(u32::MAX) - 0.5
    };
    for z in 0..32 {
        for y in 0..32 {
            for x in 0..32 {
                let idx = level.incoming_indices([x, y, z]);
                for (i, &at) in idx.iter().enumerate() {
                    level.set_value(at, 2e-3 * W[i] * 18.0 * next());
                }
            }
        }
    }
    level
}

/// Largest |f_a − f_b| / f_b over every population of every node (f = g + a_i).
fn worst_relative<T: GpuStored>(a: &Level<T>, full: impl Fn([i64; 3]) -> [f64; Q]) -> f64 {
    let [nx, ny, nz] = a.dims().map(|d| d as i64);
    let mut worst = 0.0f64;
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let g = a.node_populations([x, y, z]);
                let f = full([x, y, z]);
                for i in 0..Q {
                    worst = worst.max(((g[i] + W[i]) - f[i]).abs() / f[i].abs());
                }
            }
        }
    }
    worst
}

/// The reference kernel (f64, full populations) started from `start`'s stored values.
fn reference_from<T: GpuStored>(start: &Level<T>) -> ReferenceLattice {
    let mut reference = ReferenceLattice {
        dims: start.dims(),
        f: Vec::new(),
        lambda: fluid::collision::lambda(start.viscosity()),
        lambda_nu: -1.0,
        force: start.force(),
    };
    let [nx, ny, nz] = start.dims().map(|d| d as i64);
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let g = start.node_populations([x, y, z]);
                reference.f.push(std::array::from_fn(|i| g[i] + W[i]));
            }
        }
    }
    reference
}

#[test]
fn gpu_kernel_matches_the_cpu_reference_on_a_perturbed_box() {
    let Some(gpu) = device() else { return };
    let start = perturbed_box::<f32>();
    let mut on_gpu = GpuLevel::from_level(&gpu, &start).unwrap();
    // An odd and an even count, so both parities are read back.
    on_gpu.stream_collide(99).unwrap();
    let after_99 = on_gpu.to_level().unwrap();
    on_gpu.stream_collide(1).unwrap();
    let gpu_level = on_gpu.to_level().unwrap();
    assert_eq!(gpu_level.steps(), 100);

    let mut cpu = start.clone();
    let mut reference = reference_from(&start);
    let mut worst_99 = 0.0;
    for s in 0..100 {
        cpu.stream_collide();
        reference.step();
        if s == 98 {
            worst_99 = worst_relative(&after_99, |x| reference.f[reference.node(x)]);
        }
    }
    let vs_reference = worst_relative(&gpu_level, |x| reference.f[reference.node(x)]);
    let vs_cpu_f32 = worst_relative(&gpu_level, |x| {
        let g = cpu.node_populations(x);
        std::array::from_fn(|i| g[i] + W[i])
    });
    println!(
        "GPU vs f64 reference: {worst_99:.2e} after 99 steps, {vs_reference:.2e} after 100; \
         vs CPU f32 kernel {vs_cpu_f32:.2e}"
    );
    assert!(worst_99 <= 1e-5, "after 99 steps: {worst_99:e}");
    assert!(vs_reference <= 1e-5, "after 100 steps: {vs_reference:e}");
    assert!(
        vs_cpu_f32 <= 1e-5,
        "against the CPU f32 kernel: {vs_cpu_f32:e}"
    );
}

#[test]
fn gpu_kernel_conserves_mass() {
    let Some(gpu) = device() else { return };
    let start = perturbed_box::<f32>();
    let m0 = start.total_mass();
    let mut on_gpu = GpuLevel::from_level(&gpu, &start).unwrap();
    on_gpu.stream_collide(1000).unwrap();
    let m = on_gpu.to_level().unwrap().total_mass();
    let drift = (m - m0).abs() / m0;
    println!("GPU mass drift over 1000 steps: {drift:.2e}");
    assert!(drift <= 1e-6, "{drift:e}");
}

/// The Taylor–Green decay of taylor_green.rs run on the device, stored as `T`: fitted ν.
fn gpu_fitted_viscosity<T: GpuStored>(gpu: &Arc<Gpu>, tau: f64) -> f64 {
    let (start, decay) = taylor_green_start::<T>(tau, 0.01);
    let mut on_gpu = GpuLevel::from_level(gpu, &start).unwrap();
    decay.fitted_viscosity_of(
        &mut on_gpu,
        |g| kinetic_energy(&g.to_level().unwrap()),
        |g, n| g.stream_collide(n as u64).unwrap(),
    )
}

#[test]
fn gpu_taylor_green_viscosity_within_1_percent() {
    let Some(gpu) = device() else { return };
    for tau in [0.51, 0.6, 1.0] {
        let nu = (tau - 0.5) / 3.0;
        let fit = gpu_fitted_viscosity::<f32>(&gpu, tau);
        let err = (fit - nu).abs() / nu;
        println!(
            "GPU TGV τ = {tau}: ν_fit = {fit:.6e}, ν = {nu:.6e}, error {:.3} %",
            100.0 * err
        );
        assert!(err < 0.01, "τ = {tau}: relative error {err}");
    }
}

/// f16s on the device (issue 13: "the 16-bit storage of the 16-bit issue where the device
/// supports it"): the box against the f64 reference, bounded by the format's rounding (eq. H3)
/// accumulated step by step, and beside the CPU's f16s kernel; Taylor–Green ν within 1 % away
/// from τ = ½, where f16s holds on the CPU too (docs/method.md, "16-bit population storage").
#[test]
fn gpu_f16s_storage_matches_the_reference_within_its_rounding() {
    use fluid::real::F16s;
    let Some(gpu) = device() else { return };
    if !gpu.has_f16() {
        assert!(
            !std::env::var("CI").is_ok_and(|v| v == "true"),
            "CI's lavapipe has SHADER_F16"
        );
        eprintln!("skipping: the adapter has no SHADER_F16");
        return;
    }
    let start = perturbed_box::<F16s>();
    let steps = 100;
    let mut on_gpu = GpuLevel::from_level(&gpu, &start).unwrap();
    on_gpu.stream_collide(steps).unwrap();
    let gpu_level = on_gpu.to_level().unwrap();
    let mut cpu = start.clone();
    let mut reference = reference_from(&start);
    for _ in 0..steps {
        cpu.stream_collide();
        reference.step();
    }
    // The bound: every step rounds each deviation g to a neighbouring binary16 value of g·2¹⁵,
    // within 2⁻¹⁰ |g| (WGSL may round either way; RNE halves it), and the collision does not
    // amplify the errors, so after n steps |Δf| / f ≤ n · 2⁻¹⁰ · max |g| / min f.
    let [nx, ny, nz] = start.dims().map(|d| d as i64);
    let (mut max_g, mut min_f) = (0.0f64, f64::INFINITY);
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let g = start.node_populations([x, y, z]);
                for i in 0..Q {
                    max_g = max_g.max(g[i].abs());
                    min_f = min_f.min(g[i] + W[i]);
                }
            }
        }
    }
    let bound = steps as f64 * 2f64.powi(-10) * max_g / min_f;
    let full = |x| reference.f[reference.node(x)];
    let gpu_err = worst_relative(&gpu_level, full);
    let cpu_err = worst_relative(&cpu, full);
    println!(
        "f16s, 100 steps, against the f64 reference: GPU {gpu_err:.2e}, CPU {cpu_err:.2e}, \
         bound {bound:.2e}"
    );
    assert!(gpu_err <= bound, "{gpu_err:e} > {bound:e}");
    // The sharper check: the CPU's f16s kernel (validated against analytic flows in
    // storage16.rs) makes the same roundings to nearest; WGSL may take either neighbour,
    // which at most doubles each rounding error.
    assert!(
        gpu_err <= 2.0 * cpu_err,
        "GPU {gpu_err:e} against the CPU's f16s {cpu_err:e}"
    );

    for tau in [0.6, 1.0] {
        let nu = (tau - 0.5) / 3.0;
        let fit = gpu_fitted_viscosity::<F16s>(&gpu, tau);
        let err = (fit - nu).abs() / nu;
        println!(
            "GPU f16s TGV τ = {tau}: ν_fit = {fit:.6e}, error {:.3} %",
            100.0 * err
        );
        assert!(err < 0.01, "τ = {tau}: relative error {err}");
    }
}

#[test]
fn gpu_bench_reports_the_copy_bandwidth_and_the_box() {
    if device().is_none() {
        return;
    }
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_fluid"))
        .args([
            "bench",
            "--backend",
            "gpu",
            "--quick",
            "--json",
            "--reps",
            "1",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["copy_bytes_per_s"].as_f64().unwrap() > 0.0, "{v}");
    let case = &v["cases"][0];
    assert_eq!(case["case"], "periodic_box");
    assert_eq!(case["cells"], serde_json::json!([32, 32, 32]));
    assert!(case["mlups"].as_f64().unwrap() > 0.0, "{v}");
    assert_eq!(case["bytes_per_cell_update"], 152);
    let plate = &v["cases"][1];
    assert_eq!(plate["case"], "box_with_plate");
    assert_eq!(plate["precision"], "f32");
    assert!(plate["mlups"].as_f64().unwrap() > 0.0, "{v}");
    for half in v["cases"].as_array().unwrap().iter().skip(2) {
        assert_eq!(half["precision"], "f16s");
        assert_eq!(half["bytes_per_cell_update"], 76);
    }
    let fraction = case["roofline_fraction"].as_f64().unwrap();
    let want =
        case["mlups"].as_f64().unwrap() * 1e6 * 152.0 / v["copy_bytes_per_s"].as_f64().unwrap();
    assert!(
        (fraction - want).abs() <= 1e-9 * want,
        "{fraction} vs {want}"
    );
}

/// Moves `solver` onto the device.
fn on_device<T: GpuStored>(gpu: &Arc<Gpu>, solver: &mut SurfaceSolver<T>) {
    let device = GpuLevel::from_level(gpu, solver.level()).unwrap();
    solver.run_on(Box::new(device)).unwrap();
}

/// Issue 13: Poiseuille flow between the off-lattice plates of channel.rs (q = 0.3 / 0.7) on
/// the device, the surface's bounce-back gathered to the host and scattered back: L2 < 1 % at
/// width 20, as on the CPU.
#[test]
fn gpu_poiseuille_between_off_lattice_plates() {
    let Some(gpu) = device() else { return };
    let (e, _) = crate::channel::poiseuille_error_on::<f32>(crate::channel::Z_LOW, 20.0, |s| {
        on_device(&gpu, s)
    });
    println!("GPU Poiseuille width 20: L2 error {e:.4e}");
    assert!(e < 0.01, "L2 = {e}");
}

/// Issue 13: a plate plunging through a stream (cut links that appear and vanish, refilled
/// nodes, the link ramp) on the device and on the CPU, f32: the total force on the plate
/// agrees within 1e-4 of its size at every one of 200 steps. The boundary runs the same host
/// code on the same stored values; what differs is the bulk kernel's f32 arithmetic (fused
/// or not), ~1e-7 of a population per step. The same with the immersed boundary (its kernel's
/// nodes gathered instead of the links').
#[test]
fn gpu_moving_plate_force_matches_the_cpu() {
    let Some(gpu) = device() else { return };
    for method in [SurfaceMethod::Links, SurfaceMethod::Immersed] {
        moving_plate_on_both(&gpu, method);
    }
}

fn moving_plate_on_both(gpu: &Arc<Gpu>, method: SurfaceMethod) {
    let (rest, tris) = mesh::rectangle([12.3, 9.1, 12.2], [8.0, 0.0, 0.0], [0.0, 6.0, 0.0], 4, 3);
    let n = rest.len();
    let build = || {
        let mut s = crate::common::solver_in_stream::<f32>(
            [32, 24, 24],
            [0.0; 3],
            0.02,
            [0.01, 0.0, 0.0],
            tris.clone(),
            n,
        );
        s.set_surface_method(method, 4);
        s
    };
    let mut cpu = build();
    let mut gpu_solver = build();
    on_device(gpu, &mut gpu_solver);
    let total = |f: &[[f64; 3]]| {
        f.iter()
            .fold([0.0; 3], |a, v| [a[0] + v[0], a[1] + v[1], a[2] + v[2]])
    };
    let (mut worst, mut refilled) = (0.0f64, 0);
    let w = 2.0 * std::f64::consts::PI / 80.0;
    for k in 0..200 {
        let t = k as f64;
        let pos: Vec<[f64; 3]> = rest
            .iter()
            .map(|p| {
                [
                    p[0],
                    p[1],
                    p[2] + 1.5 * (w * t).cos() + 0.02 * p[0] * (w * t).sin(),
                ]
            })
            .collect();
        let vel: Vec<[f64; 3]> = rest
            .iter()
            .map(|p| {
                [
                    0.0,
                    0.0,
                    -1.5 * w * (w * t).sin() + 0.02 * w * p[0] * (w * t).cos(),
                ]
            })
            .collect();
        let a = total(cpu.step(&pos, &vel).unwrap());
        let b = total(gpu_solver.step(&pos, &vel).unwrap());
        refilled += cpu.last_refilled();
        assert_eq!(cpu.last_refilled(), gpu_solver.last_refilled(), "step {k}");
        let size = a.iter().map(|v| v * v).sum::<f64>().sqrt();
        let diff = (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt();
        worst = worst.max(diff / size);
    }
    println!(
        "GPU vs CPU plunging plate, {}: worst relative force difference {worst:.2e} over 200 steps, {refilled} refills",
        method.as_str()
    );
    assert!(
        refilled > 0 || method == SurfaceMethod::Immersed,
        "the test should sweep nodes"
    );
    assert!(worst <= 1e-4, "{worst:e}");
    // And the whole field after 200 steps.
    gpu_solver.sync_host().unwrap();
    let (ra, ua) = cpu.level().macroscopic();
    let (rb, ub) = gpu_solver.level().macroscopic();
    let du = ua
        .iter()
        .zip(&ub)
        .map(|(a, b)| (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    let drho = ra
        .iter()
        .zip(&rb)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    println!("after 200 steps: max |Δu| {du:.2e}, max |Δρ| {drho:.2e}");
    assert!(du < 1e-5 && drho < 1e-5, "{du:e} {drho:e}");
}

/// The field sweep on the device (Σ ρu, largest |u|, the first unstable node) against the
/// CPU's (`Level::field_stats`) on the perturbed box, after an odd number of steps so the odd
/// parity's loads are read. Σ ρu: the device sums each workgroup of 128 nodes in f32, pairwise,
/// so its error is at most log2(128) ε_f32 Σ|ρu| (plus the f32 moments of each node, ~19 ε
/// of its populations): tolerance 1e-5 Σ|ρu|. Then a node at Mach 0.43 and, later in
/// x-fastest order, a NaN: both backends name the same first node and kind.
#[test]
fn gpu_field_sweep_matches_the_cpu() {
    use fluid::moments::{Region, Unstable};
    let Some(gpu) = device() else { return };
    let mut level = perturbed_box::<f32>();
    for _ in 0..7 {
        level.stream_collide();
    }
    let mut on_gpu = GpuLevel::from_level(&gpu, &level).unwrap();
    let cpu = level.field_stats(Region::All);
    let dev = on_gpu.field_stats().unwrap();
    let [nx, ny, nz] = level.dims().map(|d| d as i64);
    let mut abs_sum = 0.0;
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let (rho, u) = level.node_moments([x, y, z]);
                abs_sum += u.iter().map(|c| (rho * c).abs()).sum::<f64>();
            }
        }
    }
    let dm = (0..3)
        .map(|a| (cpu.momentum[a] - dev.momentum[a]).abs())
        .fold(0.0, f64::max);
    let du = (cpu.max_speed - dev.max_speed).abs() / cpu.max_speed;
    println!("GPU field sweep: |ΔΣρu| {dm:.2e} (Σ|ρu| {abs_sum:.2e}), max |u| relative {du:.2e}");
    assert!(dm <= 1e-5 * abs_sum, "{dm:e}");
    assert!(du <= 1e-5, "{du:e}");
    assert_eq!(dev.first_unstable, None);

    let set_node = |level: &mut Level<f32>, x: [i64; 3], g: [f64; Q]| {
        let idx = level.incoming_indices(x);
        for (i, &at) in idx.iter().enumerate() {
            level.set_value(at, g[i]);
        }
    };
    set_node(
        &mut level,
        [20, 3, 1],
        fluid::collision::equilibrium(0.0, [0.25, 0.0, 0.0]),
    );
    let mut nan = level.node_populations([5, 7, 9]);
    nan[3] = f64::NAN;
    set_node(&mut level, [5, 7, 9], nan);
    for with_mach in [true, false] {
        if !with_mach {
            set_node(
                &mut level,
                [20, 3, 1],
                fluid::collision::equilibrium(0.0, [0.0; 3]),
            );
        }
        let cpu = level.field_stats(Region::All).first_unstable;
        let dev = GpuLevel::from_level(&gpu, &level)
            .unwrap()
            .field_stats()
            .unwrap()
            .first_unstable;
        println!("first unstable: CPU {cpu:?}, GPU {dev:?}");
        match (cpu, dev) {
            (Some((a, Unstable::Mach(m))), Some((b, Unstable::Mach(n)))) => {
                assert!(with_mach);
                assert_eq!(a, b);
                assert!((m - n).abs() <= 1e-6 * m, "{m} {n}");
            }
            (Some((a, Unstable::NotFinite)), Some((b, Unstable::NotFinite))) => {
                assert!(!with_mach);
                assert_eq!((a, b), ([5, 7, 9], [5, 7, 9]));
            }
            other => panic!("{other:?}"),
        }
    }
}

/// A run on the device resumed from a checkpoint (read back from the device, loaded onto a
/// fresh one) continues bit for bit like the uninterrupted device run: the plunging plate of
/// [`gpu_moving_plate_force_matches_the_cpu`] driven as contracts.rs drives it, checkpoint
/// after 21 steps, 19 more.
#[test]
fn gpu_resumed_run_equals_uninterrupted_bit_for_bit() {
    let Some(gpu) = device() else { return };
    let (rest, tris) = mesh::rectangle([12.3, 9.1, 12.2], [8.0, 0.0, 0.0], [0.0, 6.0, 0.0], 4, 3);
    let n = rest.len();
    let build = || {
        let mut s = crate::common::solver_in_stream::<f32>(
            [32, 24, 24],
            [0.0; 3],
            0.02,
            [0.01, 0.0, 0.0],
            tris.clone(),
            n,
        );
        on_device(&gpu, &mut s);
        s
    };
    use crate::contracts::advance;
    let mut a = build();
    advance(&mut a, &rest, 0, 21);
    a.sync_host().unwrap();
    let checkpoint = a.state();
    let through = advance(&mut a, &rest, 21, 40);
    let mut b = build();
    b.restore(&checkpoint).unwrap();
    let resumed = advance(&mut b, &rest, 21, 40);
    assert_eq!(through, resumed);
    a.sync_host().unwrap();
    b.sync_host().unwrap();
    assert!(a.state() == b.state());
}
