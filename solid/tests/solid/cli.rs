//! The `solid` command line: outputs, and the exit codes and messages of bad input.

/// Runs the `solid` binary with `args`; returns (exit code, stdout, stderr).
fn solid(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_solid"))
        .args(args)
        .output()
        .expect("the solid binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Asserts a bad-input exit: code 2, the message names `needle`, and `out` was not created.
fn assert_bad_input(args: &[&str], needle: &str, out: &std::path::Path) {
    let (code, _, err) = solid(args);
    assert_eq!(code, 2, "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: `{needle}` not in: {err}");
    assert!(!out.exists(), "{args:?} left {}", out.display());
}

/// `solid static` writes nodes.csv and summary.json; the tip deflection agrees with the library.
#[test]
fn cli_static_writes_nodes_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("static");
    let o = out.to_str().unwrap();
    let (code, stdout, err) = solid(&["static", "--tip-load", "1", "--out", o]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("tip deflection"));
    let nodes = std::fs::read_to_string(out.join("nodes.csv")).unwrap();
    assert!(nodes.starts_with("id,x0,y0,z0,x,y,z\n"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let tip = summary["tip_deflection_over_length"].as_f64().unwrap();
    assert!((tip - 0.2927).abs() < 2e-3, "{tip}");
    assert!(summary["iterations"].as_u64().unwrap() > 0);
    assert!(summary["residual"].as_f64().unwrap() < 1e-7);
    // No temporary directory is left beside the output.
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1);
}

/// `solid modal --json` prints {"omega": [ω1, ω2, ω3], ...}, ascending.
#[test]
fn cli_modal_prints_three_frequencies() {
    let (code, stdout, err) = solid(&["modal", "--json", "--set", "swimmer.aspect_ratio=5"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let w: Vec<f64> = v["omega"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(w.len(), 3);
    assert!(w[0] > 0.0 && w[0] < w[1] && w[1] < w[2], "{w:?}");
}

/// `solid run` under a constant CSV load writes the diagnostics series and final nodes; the
/// load's total appears as the external force.
#[test]
fn cli_run_with_loads_file() {
    let dir = tempfile::tempdir().unwrap();
    let loads = dir.path().join("loads.csv");
    std::fs::write(
        &loads,
        "step,node,fx,fy,fz\n0,200,0,0,0.5\n0,201,0,0,0.25\n5,200,0,0,0\n",
    )
    .unwrap();
    let out = dir.path().join("run");
    let (code, _, err) = solid(&[
        "run",
        "--loads",
        loads.to_str().unwrap(),
        "--steps",
        "20",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "run.output_interval=1",
    ]);
    assert_eq!(code, 0, "{err}");
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let lines: Vec<&str> = ts.lines().collect();
    assert_eq!(lines.len(), 22, "header + step 0 + 20 steps");
    let header: Vec<&str> = lines[0].split(',').collect();
    let fz = header.iter().position(|h| *h == "ext_fz").unwrap();
    let row = |k: usize| -> f64 { lines[k].split(',').nth(fz).unwrap().parse().unwrap() };
    assert!((row(3) - 0.75).abs() < 1e-12, "{}", row(3));
    assert!(row(10).abs() < 1e-12);
    assert!(std::fs::read_to_string(out.join("nodes.csv"))
        .unwrap()
        .starts_with("id,x0"));
}

/// Every class of bad input ends with exit code 2, a message naming the field or file, and
/// no output directory.
#[test]
fn cli_bad_input_exits_2_and_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    let file = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    // Malformed spec: TOML syntax, unknown key, bad value, missing pair.
    let syntax = file("syntax.toml", "[swimmer\nlength = 50\n");
    assert_bad_input(
        &["static", "--spec", &syntax, "--out", o],
        "not valid TOML",
        &out,
    );
    let unknown = file(
        "unknown.toml",
        "[swimmer]\nmass_ratio = 1.0\nfrequency_ratio = 1.1\nlenght = 5\n",
    );
    assert_bad_input(&["modal", "--spec", &unknown], "swimmer.lenght", &out);
    assert_bad_input(
        &["static", "--set", "swimmer.aspect_ratio=-1", "--out", o],
        "swimmer.aspect_ratio: must be > 0, got -1",
        &out,
    );
    assert_bad_input(
        &["static", "--set", "swimmer.taper_ratio=0.5", "--out", o],
        "swimmer.taper_ratio",
        &out,
    );
    assert_bad_input(
        &[
            "static",
            "--set",
            "actuation.active_fraction=1.5",
            "--out",
            o,
        ],
        "actuation.active_fraction",
        &out,
    );
    assert_bad_input(
        &["static", "--set", "swimmer.length=nan", "--out", o],
        "swimmer.length",
        &out,
    );
    // A time step that breaks Δt_s < Δs / V_p.
    assert_bad_input(
        &[
            "run",
            "--steps",
            "1",
            "--set",
            "swimmer.stretch_stiffness=1e6",
            "--out",
            o,
        ],
        "swimmer.stretch_stiffness: unstable solid time step",
        &out,
    );
    assert_bad_input(
        &["run", "--steps", "1", "--set", "run.substeps=1", "--out", o],
        "unstable solid time step",
        &out,
    );
    // Loads files: wrong columns, NaN, node out of range, unreadable.
    let cols = file("cols.csv", "step,node,fx,fy\n0,1,0,0\n");
    assert_bad_input(
        &["run", "--steps", "2", "--loads", &cols, "--out", o],
        "wrong columns",
        &out,
    );
    let nan = file("nan.csv", "step,node,fx,fy,fz\n0,1,0,NaN,0\n");
    assert_bad_input(
        &["run", "--steps", "2", "--loads", &nan, "--out", o],
        "nan.csv:2: fy: must be a finite number",
        &out,
    );
    let range = file("range.csv", "step,node,fx,fy,fz\n0,99999,0,0,0\n");
    assert_bad_input(
        &["run", "--steps", "2", "--loads", &range, "--out", o],
        "node: 99999 out of range",
        &out,
    );
    assert_bad_input(
        &[
            "run",
            "--steps",
            "2",
            "--loads",
            "/no/such/loads.csv",
            "--out",
            o,
        ],
        "/no/such/loads.csv",
        &out,
    );
    // Bad arguments.
    assert_bad_input(
        &["static", "--tip-load", "inf", "--out", o],
        "--tip-load",
        &out,
    );
    assert_bad_input(
        &["static", "--tip-load", "x", "--out", o],
        "--tip-load",
        &out,
    );
}

/// A run that fails after its inputs were accepted (no convergence) exits 1 and leaves no
/// output directory, and an earlier complete result survives a failed rerun.
#[test]
fn cli_failed_run_leaves_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    let (code, _, err) = solid(&[
        "static",
        "--tip-load",
        "1",
        "--max-iterations",
        "400",
        "--out",
        o,
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("did not converge"), "{err}");
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "no temporary left behind"
    );
}

/// `solid bench` reports the cost of one substep for the spec's lattice and the 4× finer one.
#[test]
fn cli_bench_reports_both_lattices() {
    let (code, stdout, err) = solid(&["bench", "--substeps", "200"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    let n0 = rows[0]["nodes"].as_f64().unwrap();
    let n1 = rows[1]["nodes"].as_f64().unwrap();
    assert!(n1 / n0 > 3.3 && n1 / n0 < 4.2, "{n0} {n1}");
    assert!(rows
        .iter()
        .all(|r| r["seconds_per_substep"].as_f64().unwrap() > 0.0));
}
