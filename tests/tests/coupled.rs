//! System tests of the REAL coupled solvers (lattice Boltzmann fluid, lattice spring plate,
//! rigid plate) through the coordinator, as child processes over iceoryx2 and in-process:
//!
//! - iceoryx2 ≡ in-process, bit for bit (`timeseries.csv`, `recording.mcap`);
//! - a run SIGKILLed at 5 moments and resumed each time ≡ the uninterrupted run, bit for bit
//!   (`timeseries.csv`, `periods.csv`, `recording.mcap`; `summary.json` apart from timing);
//! - the momentum balance of the coupled system (fluid momentum gained = − impulse of the
//!   surface forces, float64);
//! - hovering validation (docs/method.md §6.1) with the rigid plate (`solid slave --model rigid`):
//!   mean C_L and C_D over t/T = 1–4 against Li et al. (2015) and Eldredge (2007).
//!
//! Cases are small (a periodic fine box of ~50 k nodes) so the file stays within the CI
//! budget; the full-size hovering case is `#[ignore]`d with its command in docs/STUDIES.md.

use std::path::Path;
use std::process::Output;
use std::time::Duration;
use system_tests::{
    assert_same_results, kill_after_checkpoint, partial, pgrep, read, resume, run_to_end,
    spawn_quiet, stderr_of, summary_without_timing, unique_run_id, wait_until,
};

const COORDINATOR: &str = env!("CARGO_BIN_EXE_coordinator-under-test");
const SOLID: &str = env!("CARGO_BIN_EXE_flexswim-solid");
const FLUID: &str = env!("CARGO_BIN_EXE_flexswim-fluid");

/// A small free swimmer in a periodic 48 × 32 × 32 fine box, float64: L = 12 (8 lattice
/// columns at Δs = 1.5), A0 = 1.2, τ = 400, ν = 0.02, at rest in still fluid.
const SMALL: &[&str] = &[
    "fluid.levels=1",
    "fluid.fine_cells=[48, 32, 32]",
    "fluid.coarse_cells=[48, 32, 32]",
    "fluid.fine_offset=[0.0, 0.0, 0.0]",
    "fluid.precision=\"f64\"",
    "fluid.viscosity=0.02",
    "fluid.free_stream=[0.0, 0.0, 0.0]",
    "fluid.standalone.position=[16.0, 16.0, 16.0]",
    "swimmer.length=12.0",
    "swimmer.node_spacing=1.5",
    "actuation.period=400.0",
    "actuation.amplitude=1.2",
];

fn sets(case: &[&str], extra: &[&str]) -> Vec<String> {
    case.iter()
        .chain(extra)
        .flat_map(|s| ["--set".to_string(), s.to_string()])
        .collect()
}

fn run_args(out: &Path, case: &[&str], extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = vec!["run".into(), "--out".into(), out.display().to_string()];
    a.extend(sets(case, extra));
    a.push("--quiet".into());
    a
}

fn with_processes(mut a: Vec<String>, run_id: &str, solid: &str) -> Vec<String> {
    a.extend([
        "--fluid-cmd".into(),
        format!("{FLUID} --tag {run_id}"),
        "--solid-cmd".into(),
        format!("{SOLID} slave {solid}"),
        "--run-id".into(),
        run_id.into(),
    ]);
    a
}

fn coordinator(args: &[String]) -> Output {
    run_to_end(COORDINATOR, args)
}

fn ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what} failed ({:?}): {}",
        o.status,
        stderr_of(o)
    );
}

/// Columns of `timeseries.csv` by name.
fn columns(dir: &Path) -> std::collections::HashMap<String, Vec<f64>> {
    system_tests::hovering::timeseries_table(dir).unwrap()
}

/// Contract: the real fluid and plate as child processes over iceoryx2 give the bit-identical
/// time series and recording of the same solvers in threads of the coordinator.
#[test]
fn real_solvers_over_iceoryx2_equal_in_process() {
    let dir = tempfile::tempdir().unwrap();
    // 1.25 periods: the frame shift that follows the swimmer at the end of period 1 is included.
    let extra = ["run.periods=1.25", "run.output_interval=10"];
    let id = unique_run_id("real-parity");
    let ipc = dir.path().join("ipc");
    ok(
        &coordinator(&with_processes(run_args(&ipc, SMALL, &extra), &id, "")),
        "iceoryx2 run",
    );
    let threads = dir.path().join("threads");
    let mut a = run_args(&threads, SMALL, &extra);
    a.push("--in-process".into());
    ok(&coordinator(&a), "in-process run");
    assert_same_results(&ipc, &threads);
    let c = columns(&ipc);
    assert_eq!(c["time"].len(), 500);
    assert!(
        c["frame_velocity_x"][499] != 0.0,
        "the frame was not shifted"
    );
    // The plate really moved the fluid: the force is not zero.
    assert!(c["force_z"].iter().any(|f| f.abs() > 1e-3));
    assert!(pgrep(&format!("--tag {id}( |$)")).is_empty());
}

/// Contract: a real run killed (SIGKILL of the coordinator) after a checkpoint and resumed
/// gives the bit-identical results of the uninterrupted run.
/// Acceptance of "a long run never loses its results": the real solvers as child processes,
/// a checkpoint every quarter period (100 steps), the coordinator SIGKILLed at 5
/// pseudo-random moments (fixed seed; printed) and resumed each time: the final `timeseries.csv`,
/// `periods.csv` and `recording.mcap` equal an uninterrupted run's byte for byte, and
/// `summary.json` too apart from its wall-clock `timing`. After each kill the fluid slave
/// (found by its tag; the plate slave takes no tag, and other tests run plate slaves too) is
/// gone within 5 s.
#[test]
fn real_run_killed_five_times_equals_uninterrupted() {
    let dir = tempfile::tempdir().unwrap();
    // 4 periods of 400 steps, frames every 20 steps.
    let extra = ["run.periods=4", "run.output_interval=20"];
    // One slave command line for both runs (it is recorded in the summary).
    let tag = unique_run_id("five-kills");
    let args = |out: &Path, run_id: &str| {
        let mut a = run_args(out, SMALL, &extra);
        a.extend([
            "--fluid-cmd".into(),
            format!("{FLUID} --tag {tag}"),
            "--solid-cmd".into(),
            format!("{SOLID} slave"),
            "--run-id".into(),
            run_id.into(),
        ]);
        a
    };
    let reference = dir.path().join("reference");
    let started = std::time::Instant::now();
    ok(
        &coordinator(&args(&reference, &unique_run_id("five-ref"))),
        "reference run",
    );
    // Each session is killed 2–8 % of the uninterrupted run's wall time after it wrote its
    // first checkpoint (a quarter period, 6 % of the run, after it resumed): each kill lands
    // mid-run with progress made, and five sessions (at most 14 % each) cannot finish it,
    // whatever the machine's speed.
    let whole = started.elapsed();
    let out = dir.path().join("killed");
    let work = partial(&out);
    let mut seed: u64 = 0x5eed_2026;
    let mut next = || {
        // 64-bit LCG (Knuth's MMIX constants): reproducible moments without a dependency.
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 33) as f64 / (1u64 << 31) as f64
    };
    let mut kills = Vec::new();
    for k in 0..5 {
        let id = unique_run_id(&format!("five-{k}"));
        let session = || {
            let a = if k == 0 {
                let mut a = args(&out, &id);
                a.extend(["--checkpoint-every".into(), "0.25".into()]);
                a
            } else {
                let o = out.display().to_string();
                ["resume", &o, "--quiet", "--run-id", &id]
                    .map(String::from)
                    .to_vec()
            };
            spawn_quiet(COORDINATOR, &a)
        };
        let moment = whole.mul_f64(0.02 + 0.06 * next());
        kill_after_checkpoint(session, &work, Duration::from_secs(60), moment);
        kills.push(moment);
        assert!(
            !out.exists(),
            "the run finished before kill {k}; make it longer"
        );
        assert!(
            wait_until(Duration::from_secs(5), || pgrep(&format!(
                "--tag {tag}( |$)"
            ))
            .is_empty()),
            "slaves outlived the coordinator killed at {moment:?}"
        );
    }
    eprintln!("killed {kills:?} after each session's first checkpoint");
    let o = resume(COORDINATOR, &out, &unique_run_id("five-last"));
    ok(&o, "last resume");
    assert_same_results(&reference, &out);
    assert!(read(&reference.join("periods.csv")) == read(&out.join("periods.csv")));
    assert_eq!(
        summary_without_timing(&reference),
        summary_without_timing(&out)
    );
}

/// Momentum balance of the coupled system over 1000 steps, float64, periodic box, no body
/// force: the fluid's momentum after step 1000 minus after step 1 equals minus the impulse
/// Σ F of the nodal forces of steps 2..1000, to 1e-8 of Σ |F| per component. In the lab frame
/// (no frame shifts: a shift changes the fluid's momentum by −M dv).
#[test]
fn coupled_momentum_balance_float64() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("balance");
    let mut a = run_args(
        &out,
        SMALL,
        &[
            "run.periods=2.5",
            "run.output_interval=1",
            "run.diagnostics_interval=1",
            "coordinator.follow_swimmer=false",
        ],
    );
    a.push("--in-process".into());
    ok(&coordinator(&a), "balance run");
    let c = columns(&out);
    assert_eq!(c["time"].len(), 1000);
    for axis in ["x", "y", "z"] {
        let p = &c[&format!("fluid_momentum_{axis}")];
        let f = &c[&format!("force_{axis}")];
        let gained = p[p.len() - 1] - p[0];
        let impulse: f64 = f[1..].iter().sum();
        let scale: f64 = f[1..].iter().map(|v| v.abs()).sum();
        let rel = (gained + impulse).abs() / scale;
        eprintln!("momentum balance {axis}: gained {gained:e}, impulse {impulse:e}, gap {rel:e}");
        assert!(
            rel < 1e-8,
            "{axis}: fluid gained {gained}, impulse {impulse}, relative gap {rel:e}"
        );
    }
}

/// A two-level box whose free stream (0.83 U0) carries the small plate downstream: L = 12,
/// τ = 400, ν = 0.02, fine box 36 × 24 × 24 in a 40 × 20 × 20 coarse box (80 × 40 × 40 fine
/// units), the plate's trailing edge 9.5 units from the edge of the fine box's active region.
const DRIFTING: &[&str] = &[
    "fluid.levels=2",
    "fluid.coarse_cells=[40, 20, 20]",
    "fluid.fine_cells=[36, 24, 24]",
    "fluid.fine_offset=[22.0, 8.0, 8.0]",
    "fluid.viscosity=0.02",
    "fluid.free_stream=[0.025, 0.0, 0.0]",
    "coordinator.plate_position=[34.0, 20.0, 20.0]",
    "swimmer.length=12.0",
    "swimmer.node_spacing=1.5",
    "actuation.period=400.0",
    "actuation.amplitude=1.2",
    "run.periods=4.0",
];

/// The x of the node that a run's error says left the fine box ("surface node k at [x, y, z]").
fn node_x_that_left(err: &str) -> f64 {
    let tail = &err[err.find("surface node ").expect(err)..];
    let tail = &tail[tail.find('[').expect(err) + 1..];
    tail[..tail.find(',').expect(err)]
        .trim()
        .parse()
        .expect(err)
}

/// The immersed boundary's kernel reaches 2 nodes past the surface (docs/method.md eq. 63), so
/// its plate must keep one node more from the fine box's ghost layers than the cut links': the
/// drifting plate of the fixed frame is stopped, naming the node, once its trailing edge passes
/// fine node index n − 4 (x = 54.5 here), where the links' plate goes on to n − 3 (x = 55.5).
#[test]
fn the_immersed_boundary_keeps_its_kernel_inside_the_fine_box() {
    let dir = tempfile::tempdir().unwrap();
    let mut stopped_at = Vec::new();
    for method in ["links", "immersed"] {
        let set = format!("fluid.surface_method=\"{method}\"");
        let mut a = run_args(
            &dir.path().join(method),
            DRIFTING,
            &["coordinator.follow_swimmer=false", &set],
        );
        a.push("--in-process".into());
        let o = coordinator(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains("left the fine box"), "{err}");
        stopped_at.push(node_x_that_left(&err));
    }
    eprintln!("left the fine box at x = {stopped_at:?} (links, immersed)");
    // Fine node j at fine_offset + j + ½ = 22.5 + j; 36 nodes; one step moves < 0.1.
    assert!((55.5..55.6).contains(&stopped_at[0]), "{stopped_at:?}");
    assert!((54.5..54.6).contains(&stopped_at[1]), "{stopped_at:?}");
}

/// Following the swimmer (`coordinator.follow_swimmer`, the default for a free plate): the
/// plate that the free stream carries out of the fine box within 4 periods when the frame is
/// fixed (the fluid slave stops the run at step 808, naming the node that left) stays within
/// 6 units of where it started when the frame follows it (measured: 3.96), while the grid
/// frame moves downstream with it by more than the 9.5 units that were left (measured: 14.8).
#[test]
fn following_keeps_a_drifting_plate_in_the_fine_box() {
    let dir = tempfile::tempdir().unwrap();
    let fixed = dir.path().join("fixed");
    let mut a = run_args(&fixed, DRIFTING, &["coordinator.follow_swimmer=false"]);
    a.push("--in-process".into());
    let o = coordinator(&a);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("left the fine box"), "{err}");
    let followed = dir.path().join("followed");
    let mut a = run_args(&followed, DRIFTING, &[]);
    a.push("--in-process".into());
    ok(&coordinator(&a), "followed run");
    let c = columns(&followed);
    let x0 = c["cm_x"][0];
    let worst = c["cm_x"].iter().map(|x| (x - x0).abs()).fold(0.0, f64::max);
    let (v, lab) = (
        c["frame_velocity_x"].last().unwrap(),
        c["frame_x"].last().unwrap(),
    );
    eprintln!(
        "followed: largest centroid offset {worst:.2}, frame velocity {v:.4}, frame moved {lab:.1}"
    );
    assert!(worst < 6.0, "the centroid strayed {worst} units");
    // The far field seen from the lab frame (grid-frame plane velocity + V) stays the free
    // stream through every shift (measured: within 1.3e-5 of 0.025; the plate's forces are
    // all that change the fluid's mean velocity).
    let far_gap = c["far_field_x"]
        .iter()
        .zip(&c["frame_velocity_x"])
        .map(|(u, v)| (u + v - 0.025).abs())
        .fold(0.0, f64::max);
    assert!(far_gap < 2.5e-4, "lab-frame far field off by {far_gap}");
    assert!(
        *v > 0.005 && *lab > 9.5,
        "frame velocity {v}, displacement {lab}"
    );
}

/// Galilean invariance of the coupled run: the small free swimmer in a periodic box with a
/// free stream 0.02 (0.67 U0), with the frame fixed (the plate drifts through the grid at
/// ≈ 0.3 U0) and with the frame following it (the plate stays, the grid frame moves at ≈ 0.35
/// U0), swims at the same U/U0 in every period after the first shift, within 3 %.
/// Measured: 0.9, 1.2, 1.9 % (periods 2–4, the followed run faster). The tolerance is not
/// rounding: the scheme is not exactly Galilean invariant — BGK's O(u³) stress error and,
/// larger here, the moving-boundary terms (bounce-back with the wall velocity, refilled nodes)
/// act differently on a plate crossing the grid at 0.01 per step than on one at rest in it,
/// at 8 plate columns per chord; moving the fixed-frame plate by ½ or ¼ cell changes U/U0 by
/// ≤ 0.3 %, so the gap is the frame, not the plate's sub-cell position.
#[test]
fn following_leaves_the_swimming_speed_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let extra = ["fluid.free_stream=[0.02, 0.0, 0.0]", "run.periods=4.0"];
    let run = |name: &str, more: &[&str]| {
        let out = dir.path().join(name);
        let all: Vec<&str> = extra.iter().chain(more).copied().collect();
        let mut a = run_args(&out, SMALL, &all);
        a.push("--in-process".into());
        ok(&coordinator(&a), name);
        let s: serde_json::Value =
            serde_json::from_slice(&read(&out.join("summary.json"))).unwrap();
        s["per_period"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                (
                    p["U_over_U0"].as_f64().unwrap(),
                    p["frame_velocity_over_U0"].as_f64().unwrap(),
                )
            })
            .collect::<Vec<_>>()
    };
    let fixed = run("fixed", &["coordinator.follow_swimmer=false"]);
    let followed = run("followed", &[]);
    for (k, (f, g)) in fixed.iter().zip(&followed).enumerate() {
        eprintln!(
            "period {k}: U/U0 fixed {:.4}, followed {:.4} (frame {:.3} U0)",
            f.0, g.0, g.1
        );
    }
    assert_eq!(
        fixed[0].0.to_bits(),
        followed[0].0.to_bits(),
        "period 1 has no shift yet"
    );
    assert!(followed[3].1.abs() > 0.3, "the frame did not follow");
    for k in 1..4 {
        let (a, b) = (fixed[k].0, followed[k].0);
        assert!((a - b).abs() <= 0.03 * a.abs(), "period {k}: {a} vs {b}");
    }
}

/// The reduced Ch. 3 free swimmer (docs/STUDIES.md's `STUDY` grid, φ = 1.1, U∞ = 0.8 U0) on
/// the finer plate lattice Δs = 1.5 with the default dashpot 0.01 of critical.
const LIGHTLY_DAMPED: &[&str] = &[
    "swimmer.length=16.0",
    "swimmer.node_spacing=1.5",
    "swimmer.dashpot=0.01",
    "actuation.period=640.0",
    "actuation.amplitude=1.6",
    "fluid.viscosity=0.0010053096491487338",
    "fluid.coarse_cells=[112, 48, 64]",
    "fluid.fine_cells=[64, 28, 40]",
    "fluid.fine_offset=[40.0, 34.0, 44.0]",
    "coordinator.plate_position=[56.0, 48.0, 64.0]",
    "fluid.free_stream=[0.02, 0.0, 0.0]",
    "run.output_interval=50",
];

/// The largest Mach number of a run's time series `c` ([`columns`]) and the largest speed of
/// its trailing edge (from the sampled `te_x`, `te_z`, in lattice units per step).
fn largest_mach_and_edge_speed(c: &std::collections::HashMap<String, Vec<f64>>) -> (f64, f64) {
    let mach = c["max_mach"].iter().fold(0.0, |m: f64, v| m.max(*v));
    let (t, x, z) = (&c["time"], &c["te_x"], &c["te_z"]);
    let mut speed: f64 = 0.0;
    for k in 1..t.len() {
        let dt = t[k] - t[k - 1];
        let (dx, dz) = (x[k] - x[k - 1], z[k] - z[k - 1]);
        speed = speed.max((dx * dx + dz * dz).sqrt() / dt);
    }
    (mach, speed)
}

/// The lightly damped plate whose explicit coupling grew an odd–even force oscillation until
/// the fluid's Mach check stopped the run (step 849, with the boundary schemes before issue 14
/// and the last substep's velocity as the wall's) runs through 900 steps now that the wall
/// moves with the step's mean velocity (eq. 61), with those old schemes, with the defaults, and
/// with `coordinator.force_average`. The flow past the plate's sharp edges reaches 1.8 times
/// the plunge speed ω A0 plus the free stream (Mach 0.113; the same with force averaging before
/// eq. 61); the bound is 2.5 times (Mach 0.155), and the oscillation had reached Mach 0.3.
#[test]
fn the_lightly_damped_plate_runs_with_the_step_mean_velocity() {
    let dir = tempfile::tempdir().unwrap();
    let periods = "run.periods=1.40625"; // 900 steps
    let old = [periods, "fluid.refill=\"equilibrium\"", "fluid.link_ramp=0"];
    let mut averaged = old.to_vec();
    averaged.push("coordinator.force_average=true");
    // ω A0 = 2π · 1.6 / 640, U∞ = 0.02; c_s = 1/√3.
    let bound = 2.5 * (2.0 * std::f64::consts::PI * 1.6 / 640.0 + 0.02) * 3f64.sqrt();
    for (name, extra) in [
        ("old-schemes", &old[..]),
        ("default-schemes", &[periods][..]),
        ("averaged", &averaged[..]),
    ] {
        let out = dir.path().join(name);
        let mut a = run_args(&out, LIGHTLY_DAMPED, extra);
        a.push("--in-process".into());
        ok(&coordinator(&a), name);
        let c = columns(&out);
        assert_eq!(c["time"].len(), 900);
        let (mach, _) = largest_mach_and_edge_speed(&c);
        eprintln!("{name}: largest Mach {mach:.4} (bound {bound:.4})");
        assert!(mach < bound, "{name}: largest Mach {mach}");
    }
}

/// The Ch. 6 plate (`studies/ch6_internal_moment.toml`, d/L = 1, φ = 0.8, reduced
/// resolution) has its clamped leading edge on the fine lattice's mid-plane, so the links
/// through it have q ≈ ½ and the wall treatment is a plain bounce-back there. With the last
/// substep's velocity as the wall's, the aliased velocity of the plate's stiffest modes next to
/// the clamp fed a jet that reached Mach 0.17 in 4 periods (0.3 in 6: the study's failures);
/// with the step's mean velocity (eq. 61) the flow stays within twice the trailing edge's
/// largest speed (measured 0.84 of it).
#[test]
fn the_ch6_plate_on_the_lattice_mid_plane_drives_no_jet() {
    let dir = tempfile::tempdir().unwrap();
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../studies/ch6_internal_moment.toml");
    let out = dir.path().join("study");
    let a: Vec<String> = [
        "study",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--case",
        "d=1,phi=0.8",
        "--set",
        "run.periods=4",
        "--in-process",
        "--quiet",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    ok(&coordinator(&a), "ch6 case");
    let (mach, speed) = largest_mach_and_edge_speed(&columns(&out.join("cases/d=1,phi=0.8")));
    let bound = 2.0 * speed * 3f64.sqrt();
    eprintln!("largest Mach {mach:.4}, trailing edge {speed:.5} per step (bound {bound:.4})");
    assert!(speed > 1e-3, "the plate moved: trailing edge {speed}");
    assert!(mach < bound, "largest Mach {mach} against {bound}");
}

/// Runs the hovering case `h` with the rigid plate as `solid slave --model rigid` and
/// returns the mean (C_L, C_D) over t/T = 1–4 with the references' means, and the residual
/// RMS of (C_L, C_D) about their running mean over T/10 (issue 14's measure of the noise).
fn hovering_means(h: &system_tests::hovering::Hovering, name: &str) -> [[f64; 2]; 4] {
    use system_tests::hovering::{data_dir, reference, residuals, window_mean};
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join(name);
    let id = unique_run_id(name);
    let mut a: Vec<String> = vec!["run".into(), "--out".into(), out.display().to_string()];
    for s in h.sets() {
        a.extend(["--set".into(), s]);
    }
    a.extend([
        "--quiet".into(),
        "--fluid-cmd".into(),
        format!("{FLUID} --tag {id}"),
        "--solid-cmd".into(),
        format!("{SOLID} {}", h.solid_args()),
        "--run-id".into(),
        id.clone(),
    ]);
    ok(&coordinator(&a), "hovering run");
    let c = h.coefficients(&out).unwrap();
    let lift: Vec<[f64; 2]> = c.iter().map(|r| [r[0], r[1]]).collect();
    let drag: Vec<[f64; 2]> = c.iter().map(|r| [r[0], r[2]]).collect();
    let ours = [window_mean(&lift, 1.0, 4.0), window_mean(&drag, 1.0, 4.0)];
    let mean_of = |f: &str| window_mean(&reference(&data_dir().join(f)).unwrap(), 1.0, 4.0);
    let li = [
        mean_of("li_et_al_2015_flapping_liftCoefficientRe75.dat"),
        mean_of("li_et_al_2015_flapping_dragCoefficientRe75.dat"),
    ];
    let eldredge = [
        mean_of("eldredge_2007_flapping_liftCoefficientRe75.dat"),
        mean_of("eldredge_2007_flapping_dragCoefficientRe75.dat"),
    ];
    let noise = residuals(&c);
    eprintln!("hovering {name}: C_L, C_D = {ours:?}; Li et al. {li:?}; Eldredge {eldredge:?}; residual RMS {noise:?}");
    [ours, li, eldredge, noise]
}

fn assert_within(ours: [f64; 2], refs: [f64; 2], tol: f64, who: &str) {
    for (k, what) in ["C_L", "C_D"].iter().enumerate() {
        let rel = ours[k] / refs[k] - 1.0;
        assert!(
            rel.abs() <= tol,
            "{what}: {} vs {who} {}: {:+.1} % (tolerance {:.0} %)",
            ours[k],
            refs[k],
            100.0 * rel,
            100.0 * tol
        );
    }
}

/// Hovering validation at the CI size (c = 10, box 16 c, 4 strokes, ~1 min on 2 cores):
/// mean C_L and C_D over t/T = 1–4 within 10 % of Li et al. (2015), and the step-to-step
/// noise held to what the default boundary schemes reach (docs/method.md, "Force noise on a
/// moving thin plate": residual RMS 0.194 in C_L and 0.158 in C_D, from 0.246 and 0.180 with
/// the equilibrium refill and no link ramp). Issue 14's target of 0.05 is not reached.
#[test]
fn hovering_rigid_plate_matches_li_et_al() {
    let h = system_tests::hovering::Hovering {
        chord: 10,
        box_cells: 160,
        periods: 4.0,
    };
    let [ours, li, _, noise] = hovering_means(&h, "hover-ci");
    assert_within(ours, li, 0.10, "Li et al. 2015");
    for (k, (what, bound)) in [("C_L", 0.21), ("C_D", 0.17)].into_iter().enumerate() {
        assert!(
            noise[k] <= bound,
            "{what}: residual RMS {} about the T/10 running mean exceeds {bound}",
            noise[k]
        );
    }
}

/// Issue 14 with the immersed boundary (`fluid.surface_method = "immersed"`, docs/method.md,
/// "Immersed boundary"), driven in process at the CI size (c = 10) and at c = 16:
/// - noise: the residual RMS of C_L and C_D about their running mean over T/50 within issue
///   14's 0.05 at both sizes (over T/10 the stroke's own sharp peaks stay in the residual: Li
///   et al.'s curve itself scores 0.053 and 0.058 there, 0.003 over T/50);
/// - mean C_L within 10 % of Li et al. (2015) at c = 10;
/// - mean C_D, 29 % high at c = 10 (the diffuse interface is a plate 1.7 nodes thick,
///   `immersed_sheet_follows_stokes_first_problem`), converges at the method's first order:
///   its excess over Li et al. at c = 16 is at most 0.7 of that at c = 10 (10/16 = 0.625).
#[test]
fn hovering_with_the_immersed_boundary_is_smooth_and_converges() {
    use system_tests::hovering::{data_dir, reference, residuals_over, window_mean, Hovering};
    let li = |f: &str| window_mean(&reference(&data_dir().join(f)).unwrap(), 1.0, 4.0);
    let (li_l, li_d) = (
        li("li_et_al_2015_flapping_liftCoefficientRe75.dat"),
        li("li_et_al_2015_flapping_dragCoefficientRe75.dat"),
    );
    let set = vec!["fluid.surface_method=\"immersed\"".to_string()];
    let mut excess = Vec::new();
    for (chord, box_cells) in [(10, 160), (16, 256)] {
        let h = Hovering {
            chord,
            box_cells,
            periods: 4.0,
        };
        let c: Vec<[f64; 3]> = h
            .run_in_process(&set)
            .unwrap()
            .iter()
            .map(|r| r.coefficients)
            .collect();
        let lift: Vec<[f64; 2]> = c.iter().map(|r| [r[0], r[1]]).collect();
        let drag: Vec<[f64; 2]> = c.iter().map(|r| [r[0], r[2]]).collect();
        let (cl, cd) = (window_mean(&lift, 1.0, 4.0), window_mean(&drag, 1.0, 4.0));
        let noise = residuals_over(&c, 0.02);
        eprintln!("immersed hovering c = {chord}: C_L {cl:.4}, C_D {cd:.4} (Li et al. {li_l:.4}, {li_d:.4}); residual RMS over T/50 {noise:?}");
        for (k, what) in ["C_L", "C_D"].iter().enumerate() {
            assert!(
                noise[k] <= 0.05,
                "c = {chord}: {what} residual RMS {}",
                noise[k]
            );
        }
        if chord == 10 {
            assert_within([cl, cl], [li_l, li_l], 0.10, "Li et al. 2015 (C_L)");
        }
        excess.push(cd - li_d);
    }
    assert!(
        excess[1] <= 0.7 * excess[0],
        "C_D excess over Li et al.: {} at c = 16 against {} at c = 10",
        excess[1],
        excess[0]
    );
}

/// Hovering validation at the full size of docs/STUDIES.md (c = 16, box 16 c, 4 strokes,
/// about 2 min on 2 cores): within 10 % of both Li et al. (2015) and Eldredge (2007).
/// `cargo test --release -p system-tests --test coupled -- --ignored hovering_full`
#[test]
#[ignore = "about 2 minutes; run it with -- --ignored hovering_full"]
fn hovering_full_size_matches_li_and_eldredge() {
    let h = system_tests::hovering::Hovering {
        chord: 16,
        box_cells: 256,
        periods: 4.0,
    };
    let [ours, li, eldredge, _] = hovering_means(&h, "hover-full");
    assert_within(ours, li, 0.10, "Li et al. 2015");
    assert_within(ours, eldredge, 0.10, "Eldredge 2007");
}

/// The embedding example (`coordinator/examples/rust/embed_spring_plate.rs`: the real fluid
/// with a spring-mounted plate of the program's own, through `app::execute_in_process`) runs
/// a quarter period and publishes its results: the fluid pushes back (the force is finite and
/// not zero), the plate's heave answers both its drive and that force (it leaves the start
/// A0 and stays finite), and the summary names the program's model.
#[test]
fn embedded_structural_model_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("embedded");
    let o = run_to_end(
        env!("CARGO_BIN_EXE_embed-spring-plate"),
        &["--out".into(), out.display().to_string()],
    );
    ok(&o, "embed-spring-plate");
    let c = columns(&out);
    assert_eq!(c["time"].len(), 100);
    assert!(c["force_z"].iter().chain(&c["le_z"]).all(|v| v.is_finite()));
    assert!(c["force_z"].iter().any(|f| f.abs() > 1e-6), "no force");
    let heave = c["le_z"].iter().fold(0.0f64, |m, z| m.max((z - 1.2).abs()));
    assert!(heave > 1e-3, "the plate did not move: {heave}");
    assert_eq!(c["le_z"], c["te_z"], "a rigid plate heaves as one");
    let summary: serde_json::Value =
        serde_json::from_slice(&read(&out.join("summary.json"))).unwrap();
    assert!(
        summary["slaves"]["solid"]
            .as_str()
            .is_some_and(|s| s.contains("SpringPlate")),
        "{}",
        summary["slaves"]
    );
}

/// Issue 12: the held plate (leading edge held in x, so the phase lag of the trailing edge is
/// the flexible plate's response to the fluid) in both 16-bit storage formats: the last
/// period's phase lag within 1 % of the f32 run's, in-process, 3 periods.
#[test]
fn held_plate_phase_lag_in_16_bit_storage_is_that_of_f32() {
    let dir = tempfile::tempdir().unwrap();
    let lag = |precision: &str| {
        let out = dir.path().join(precision);
        let setting = format!("fluid.precision=\"{precision}\"");
        let extra = [
            "run.periods=3.0",
            "actuation.leading_edge=\"held\"",
            setting.as_str(),
        ];
        let mut a = run_args(&out, SMALL, &extra);
        a.push("--in-process".into());
        ok(&coordinator(&a), precision);
        let s = summary_without_timing(&out);
        let periods = s["per_period"].as_array().unwrap();
        periods.last().unwrap()["phase_lag_over_pi"]
            .as_f64()
            .unwrap()
    };
    let reference = lag("f32");
    for precision in ["f16s", "f16c"] {
        let got = lag(precision);
        println!(
            "held plate phase lag/π: f32 {reference:.6}, {precision} {got:.6} ({:+.2e})",
            got / reference - 1.0
        );
        assert!(
            (got / reference - 1.0).abs() < 0.01,
            "{precision}: phase lag {got} against f32 {reference}"
        );
    }
}

/// Issue 13: the coupled free swimmer of [`SMALL`] (f32, one level) with the fluid on the GPU
/// backend swims like the CPU backend: U/U0 of each of 2 periods within 0.5 % (the frame
/// shift after period 1 included). The GPU fluid steps the same boundary code on the same
/// stored values; only the bulk kernel's f32 arithmetic differs (fluid/tests/validation/gpu.rs).
/// Skipped, with a note, where the fluid was built without `--features fluid/gpu` or there
/// is no adapter, except under `CI=true`, where CI installs lavapipe and builds the feature.
#[test]
fn gpu_backend_swims_like_the_cpu() {
    let dir = tempfile::tempdir().unwrap();
    let run = |backend: &str| {
        let out = dir.path().join(backend);
        let extra = [
            "fluid.precision=\"f32\"",
            &format!("fluid.backend=\"{backend}\""),
            "run.periods=2.0",
        ];
        let mut a = run_args(&out, SMALL, &extra);
        a.push("--in-process".into());
        let o = coordinator(&a);
        if !o.status.success() {
            return Err(stderr_of(&o));
        }
        let s: serde_json::Value =
            serde_json::from_slice(&read(&out.join("summary.json"))).unwrap();
        Ok(s["per_period"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["U_over_U0"].as_f64().unwrap())
            .collect::<Vec<_>>())
    };
    let gpu = match run("gpu") {
        Ok(u) => u,
        Err(e) if std::env::var("CI").is_ok_and(|v| v == "true") => {
            panic!("CI=true but the GPU run failed: {e}")
        }
        Err(e) if e.contains("without the GPU backend") || e.contains("no GPU adapter") => {
            eprintln!("skipping the GPU coupled run: {e}");
            return;
        }
        Err(e) => panic!("GPU run failed: {e}"),
    };
    let cpu = run("cpu").unwrap();
    assert_eq!(cpu.len(), 2);
    for (k, (c, g)) in cpu.iter().zip(&gpu).enumerate() {
        let rel = (g - c).abs() / c.abs();
        eprintln!("period {k}: U/U0 CPU {c:.6}, GPU {g:.6}, relative difference {rel:.2e}");
        assert!(rel <= 5e-3, "period {k}: CPU {c}, GPU {g}");
    }
}
