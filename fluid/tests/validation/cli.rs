//! The `fluid` executable: every bad-input class exits with code 2 and a message naming the
//! field; an unstable run stops with step, level and node; `fluid bench --json --quick` has
//! the keys issue 3 asks for; a standalone run writes its documented files.

use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_fluid");

/// A small valid standalone spec: 64 × 32 × 32 periodic fine box, sphere of radius 4.
const SMALL: &str = r#"
[swimmer]
mass_ratio = 1.0
frequency_ratio = 1.1
[fluid]
levels = 1
fine_cells = [64, 32, 32]
fine_offset = [40.0, 100.0, 124.0]
free_stream = [0.02, 0.0, 0.0]
viscosity = 0.05
[fluid.standalone]
body = "sphere"
motion = "fixed"
position = [70.0, 116.0, 140.0]
sphere_radius = 4.0
steps = 40
[run]
output_interval = 10
field_interval = 20
"#;

fn run_with(dir: &Path, text: &str, extra: &[&str]) -> (i32, String) {
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, text).unwrap();
    let out = dir.join("out");
    let o = Command::new(BIN)
        .arg("run")
        .arg("--spec")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .args(extra)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn assert_bad(extra: &[&str], needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    let (code, err) = run_with(dir.path(), SMALL, extra);
    assert_eq!(code, 2, "{extra:?}: {err}");
    assert!(
        err.contains(needle),
        "{extra:?}: expected `{needle}` in: {err}"
    );
    assert!(!dir.path().join("out").exists(), "no output for bad input");
}

#[test]
fn bad_inputs_exit_2_naming_the_field() {
    assert_bad(&["--set", "fluid.viscocity=0.1"], "viscocity");
    assert_bad(
        &["--set", "fluid.viscosity=-0.1"],
        "fluid.viscosity: gives τ_LB",
    );
    assert_bad(
        &[
            "--set",
            "fluid.levels=2",
            "--set",
            "fluid.coarse_cells=[40, 80, 80]",
        ],
        "fine box must lie inside the coarse box",
    );
    assert_bad(
        &["--set", "fluid.standalone.position=[44.0, 116.0, 140.0]"],
        "must stay inside the fine box",
    );
    assert_bad(
        &["--set", "fluid.memory_limit_gib=0.001"],
        "fluid grid needs an estimated",
    );
    assert_bad(
        &[
            "--set",
            "fluid.fine_offset=[41.0, 100.0, 124.0]",
            "--set",
            "fluid.levels=2",
        ],
        "fluid.fine_offset[0]",
    );
    assert_bad(
        &[
            "--set",
            "fluid.levels=2",
            "--set",
            "fluid.coarse_cells=[100, 100, 150]",
            "--set",
            "fluid.body_force=[1e-6, 0.0, 0.0]",
        ],
        "body force with two grid levels",
    );
    // The GPU backend stores f32 or f16s only.
    assert_bad(
        &[
            "--set",
            "fluid.backend=\"gpu\"",
            "--set",
            "fluid.precision=\"f64\"",
        ],
        "fluid.backend",
    );
    // A missing spec file and an existing output folder.
    let o = Command::new(BIN)
        .args(["run", "--spec", "/nonexistent/s.toml", "--out", "/tmp/x"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/s.toml"));
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("out")).unwrap();
    let (code, err) = run_with(dir.path(), SMALL, &[]);
    assert_eq!(code, 2);
    assert!(err.contains("already exists"), "{err}");
    // `fluid slave` outside a coordinator has no service names.
    let o = Command::new(BIN)
        .arg("slave")
        .env_remove("FLEXSWIM_SERVICE_PREFIX")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("FLEXSWIM_SERVICE_PREFIX"));
    // clap's own argument errors also exit 2.
    let o = Command::new(BIN).args(["run", "--spec"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn unstable_run_stops_with_step_level_and_node() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err) = run_with(
        dir.path(),
        SMALL,
        &[
            "--set",
            "fluid.body_force=[0.003, 0.0, 0.0]",
            "--set",
            "fluid.check_interval=10",
            "--set",
            "fluid.standalone.steps=400",
        ],
    );
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("fluid unstable at step")
            && err.contains("level fine")
            && err.contains("Mach number"),
        "{err}"
    );
}

#[test]
fn standalone_run_writes_forces_and_snapshots() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err) = run_with(dir.path(), SMALL, &[]);
    assert_eq!(code, 0, "{err}");
    let out = dir.path().join("out");
    let csv = std::fs::read_to_string(out.join("forces.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "step,time,fx,fy,fz,mx,my,mz");
    assert_eq!(lines.len(), 1 + 4);
    // The stream pushes the sphere downstream.
    let fx: f64 = lines[4].split(',').nth(2).unwrap().parse().unwrap();
    assert!(fx > 0.0, "{}", lines[4]);
    for f in [
        "fluid.pvd",
        "surface.pvd",
        "fluid_000020.vti",
        "fluid_000040.vti",
        "surface_000040.vtp",
        "summary.json",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let vti = std::fs::read(out.join("fluid_000040.vti")).unwrap();
    let head = String::from_utf8_lossy(&vti[..vti.len().min(2000)]);
    for name in ["velocity", "density", "vorticity_magnitude"] {
        assert!(head.contains(name), "{name} not in vti");
    }
}

#[test]
fn bench_quick_json_has_the_issue_keys() {
    let o = Command::new(BIN)
        .args(["bench", "--json", "--quick"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["bandwidth_bytes_per_s"].as_f64().unwrap() > 0.0);
    assert!(v["copy_bytes_per_s"].as_f64().unwrap() > 0.0);
    assert!(v["rmw_bytes_per_s"].as_f64().unwrap() > 0.0);
    assert!(v["nt_copy_bytes_per_s"].as_f64().unwrap() > 0.0);
    assert!(["copy", "nt_copy", "rmw"].contains(&v["bandwidth_probe"].as_str().unwrap()));
    let cases = v["cases"].as_array().unwrap();
    // Four cases in four precisions (f32, f64, f16s, f16c).
    assert_eq!(cases.len(), 16);
    for c in cases {
        for k in [
            "mlups",
            "bytes_per_cell_update",
            "roofline_fraction",
            "ratio_to_periodic_box",
            "speedup_over_f32",
            "updates_per_step",
        ] {
            assert!(c[k].as_f64().unwrap() > 0.0, "{k} in {c}");
        }
    }
    let two = cases
        .iter()
        .find(|c| c["case"] == "two_level_quick" && c["precision"] == "f64")
        .unwrap();
    assert!(two["coarse_cells"].is_array());
    let f32_box = cases
        .iter()
        .find(|c| c["case"] == "periodic_box" && c["precision"] == "f32")
        .unwrap();
    assert_eq!(f32_box["bytes_per_cell_update"].as_u64(), Some(152));
    let f16_box = cases
        .iter()
        .find(|c| c["case"] == "periodic_box" && c["precision"] == "f16s")
        .unwrap();
    assert_eq!(f16_box["bytes_per_cell_update"].as_u64(), Some(76));
    let sweep = cases
        .iter()
        .find(|c| c["case"] == "field_sweep" && c["precision"] == "f32")
        .unwrap();
    assert_eq!(sweep["bytes_per_cell_update"].as_u64(), Some(76));
}

#[test]
fn two_level_standalone_run_completes() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err) = run_with(
        dir.path(),
        SMALL,
        &[
            "--set",
            "fluid.levels=2",
            "--set",
            "fluid.coarse_cells=[40, 24, 24]",
            "--set",
            "fluid.fine_offset=[8.0, 8.0, 8.0]",
            "--set",
            "fluid.standalone.position=[40.0, 24.0, 24.0]",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(dir.path().join("out/forces.csv")).unwrap();
    let fx: f64 = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .nth(2)
        .unwrap()
        .parse()
        .unwrap();
    assert!(fx > 0.0, "{csv}");
}
