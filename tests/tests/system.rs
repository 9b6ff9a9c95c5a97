//! Multi-process system tests of the coordinator, with the TEST-DOUBLE slaves of
//! `coordinator::testing` run as real child processes (`flexswim-test-slave`) over iceoryx2.
//! They test the coupling machinery (transports, supervision, checkpoints, recording), not
//! physics. Each test uses its own run id, so they run in parallel without meeting.
//!
//! Contracts tested, bit for bit where stated:
//! - in-process ≡ iceoryx2 (`timeseries.csv` and `recording.mcap` byte-identical);
//! - resumed after SIGKILL (and after SIGINT) ≡ uninterrupted;
//! - SIGKILL / SIGSTOP of either slave: non-zero exit naming the side and the step within
//!   timeout + 5 s, no child left, no service of the run left, and the next run succeeds;
//! - bad input: exit 2, a message naming the problem, nothing left behind.

use coordinator::transport::IpcSession;
use std::path::Path;
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};
use system_tests::{
    assert_same_results, cpu_ticks, kill_after_checkpoint, partial, pgrep, read, run_to_end,
    send_signal, spawn_quiet, stderr_of, summary_without_timing, unique_run_id, wait_until,
};

const COORDINATOR: &str = env!("CARGO_BIN_EXE_coordinator-under-test");
const SLAVE: &str = env!("CARGO_BIN_EXE_flexswim-test-slave");

/// 80 steps: τ = 40 fluid steps, 2 periods, a frame every 5 steps.
const SHORT: &[&str] = &[
    "--set",
    "actuation.period=40",
    "--set",
    coordinator::testing::TEST_RIGIDITY,
    "--set",
    coordinator::testing::TEST_VISCOSITY,
    "--set",
    "run.periods=2",
    "--set",
    "run.output_interval=5",
];

/// 120 steps: τ = 40, 3 periods; resume tests interrupt it early and compare with a run of
/// it uninterrupted.
const MEDIUM: &[&str] = &[
    "--set",
    "actuation.period=40",
    "--set",
    coordinator::testing::TEST_RIGIDITY,
    "--set",
    coordinator::testing::TEST_VISCOSITY,
    "--set",
    "run.periods=3",
    "--set",
    "run.output_interval=5",
];

/// Long enough (4000 steps at ≥ 4 ms each) that a signal always lands mid-run.
const LONG: &[&str] = &[
    "--set",
    "actuation.period=40",
    "--set",
    coordinator::testing::TEST_RIGIDITY,
    "--set",
    coordinator::testing::TEST_VISCOSITY,
    "--set",
    "run.periods=100",
    "--set",
    "run.output_interval=5",
];

/// Slave processes of run `run_id` (`role` or any): the pattern is anchored at the start of
/// the command line, so the coordinator, whose arguments quote the slave command, is not
/// counted.
fn slaves_of(run_id: &str, role: Option<&str>) -> Vec<u32> {
    let role = role.map_or(String::from(".*"), |r| format!(" --role {r}"));
    pgrep(&format!("^{SLAVE}{role} --tag {run_id}( |$)"))
}

fn slave_cmd(role: &str, run_id: &str, extra: &str) -> String {
    format!("{SLAVE} --role {role} --tag {run_id} {extra}")
}

/// Arguments of `coordinator run` into `out` with test-double child processes.
fn process_args(out: &Path, run_id: &str, case: &[&str], extra_slave: &str) -> Vec<String> {
    let mut a: Vec<String> = vec!["run".into(), "--out".into(), out.display().to_string()];
    a.extend(case.iter().map(|s| s.to_string()));
    a.extend([
        "--fluid-cmd".into(),
        slave_cmd("fluid", run_id, extra_slave),
        "--solid-cmd".into(),
        slave_cmd("solid", run_id, extra_slave),
        "--run-id".into(),
        run_id.into(),
        "--quiet".into(),
    ]);
    a
}

fn coordinator(args: &[String]) -> Output {
    run_to_end(COORDINATOR, args)
}

fn spawn_coordinator(args: &[String]) -> Child {
    spawn_quiet(COORDINATOR, args)
}

/// Nothing of run `run_id` is left: no slave process, no iceoryx2 service.
fn assert_nothing_left(run_id: &str) {
    let pattern = format!("--tag {run_id}( |$)");
    assert!(
        wait_until(Duration::from_secs(3), || pgrep(&pattern).is_empty()),
        "processes of run {run_id} are still alive: {:?}",
        pgrep(&pattern)
    );
    // Another test's coordinator may be removing this run's dead-node resources at this very
    // moment (every session cleans dead nodes of any run at start), and a half-removed service
    // reads as existing; so poll, as for the processes. 10 s, not 3: with the suite's other
    // binaries loading both cores, a once-seen flake outlasted 3 s; a real leak never clears.
    assert!(
        wait_until(Duration::from_secs(10), || !IpcSession::run_services_exist(
            run_id
        )),
        "iceoryx2 services of run {run_id} are left behind"
    );
}

/// Runs `case` with test-double child processes into `out` and checks it succeeds.
fn reference_run(out: &Path, name: &str, case: &[&str]) {
    let id = unique_run_id(name);
    let o = coordinator(&process_args(out, &id, case, ""));
    assert!(
        o.status.success(),
        "reference run failed: {}",
        stderr_of(&o)
    );
    assert_nothing_left(&id);
}

/// Contract: the iceoryx2 transport with child processes gives the bit-identical time series
/// and recording of the in-process transport.
#[test]
fn in_process_and_iceoryx2_are_bitwise_identical() {
    let dir = tempfile::tempdir().unwrap();
    let ipc = dir.path().join("ipc");
    reference_run(&ipc, "parity", SHORT);
    let threads = dir.path().join("threads");
    let mut args: Vec<String> = vec!["run".into(), "--out".into(), threads.display().to_string()];
    args.extend(SHORT.iter().map(|s| s.to_string()));
    args.extend(["--in-process", "--test-double-slaves", "--quiet"].map(String::from));
    let o = coordinator(&args);
    assert!(
        o.status.success(),
        "in-process run failed: {}",
        stderr_of(&o)
    );
    assert_same_results(&ipc, &threads);
    let csv = String::from_utf8(read(&ipc.join("timeseries.csv"))).unwrap();
    assert_eq!(csv.lines().count(), 1 + 80, "header + one line per step");
    let summary: serde_json::Value =
        serde_json::from_slice(&read(&ipc.join("summary.json"))).unwrap();
    assert_eq!(summary["transport"], "iceoryx2");
    assert_eq!(summary["steps"], 80);
    assert_eq!(summary["per_period"].as_array().unwrap().len(), 2);
}

/// Contract: a run killed (SIGKILL of the coordinator) after a checkpoint and resumed gives
/// the bit-identical results of an uninterrupted run; the orphaned slaves exit by themselves.
#[test]
fn resume_after_sigkill_equals_uninterrupted() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("reference");
    reference_run(&reference, "resume-ref", MEDIUM);
    let out = dir.path().join("killed");
    let id = unique_run_id("resume-kill");
    let mut args = process_args(&out, &id, MEDIUM, "--step-delay-ms 15");
    args.extend(["--checkpoint-every".into(), "0.25".into()]);
    kill_after_checkpoint(
        || spawn_coordinator(&args),
        &partial(&out),
        Duration::from_secs(30),
        Duration::ZERO,
    );
    assert!(!out.exists(), "a killed run must not publish its output");
    assert!(
        wait_until(Duration::from_secs(3), || slaves_of(&id, None).is_empty()),
        "the orphaned slaves did not exit"
    );
    let o = resume(&out, "resume-continue");
    assert!(o.status.success(), "resume failed: {}", stderr_of(&o));
    assert!(!partial(&out).exists(), "the work directory is published");
    assert_same_results(&reference, &out);
    // The killed coordinator could not clean up; the next one removes what its dead nodes
    // left in shared memory.
    assert_nothing_left(&id);
}

/// Runs `case` into `out` with test-double slaves stepping every 15 ms, SIGINTs the
/// coordinator 300 ms after both slaves are up, and checks that it exits with 130.
fn interrupt_mid_run(out: &Path, id: &str, case: &[&str]) {
    let mut child = spawn_coordinator(&process_args(out, id, case, "--step-delay-ms 15"));
    assert!(
        wait_until(Duration::from_secs(10), || slaves_of(id, None).len() == 2),
        "the slaves did not start"
    );
    std::thread::sleep(Duration::from_millis(300));
    send_signal(child.id(), "INT");
    assert_eq!(child.wait().unwrap().code(), Some(130));
}

/// Contract: SIGINT writes a checkpoint, stops the slaves and exits with 130; resuming gives
/// the uninterrupted results bit for bit.
#[test]
fn sigint_checkpoints_and_resume_completes() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("reference");
    reference_run(&reference, "sigint-ref", MEDIUM);
    let out = dir.path().join("interrupted");
    let id = unique_run_id("sigint");
    interrupt_mid_run(&out, &id, MEDIUM);
    assert!(partial(&out).join("checkpoint.bin").exists());
    assert_nothing_left(&id);
    let o = resume(&out, "sigint-continue");
    assert!(o.status.success(), "resume failed: {}", stderr_of(&o));
    assert_same_results(&reference, &out);
}

/// Contract: `coordinator resume DIR --set run.periods=P` extends an interrupted run to the
/// longer run's results, bit for bit; a key that would change the computed state, or a length
/// that ends before the checkpoint, is refused with exit 2 naming the key, the checkpoint kept.
#[test]
fn resume_extends_a_run_and_refuses_other_keys() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("reference");
    reference_run(&reference, "extend-ref", MEDIUM);
    let out = dir.path().join("extended");
    let id = unique_run_id("extend");
    // SHORT is MEDIUM with run.periods = 2 instead of 3.
    interrupt_mid_run(&out, &id, SHORT);
    for (set, key) in [
        ("fluid.free_stream=[0.01, 0.0, 0.0]", "fluid.free_stream"),
        ("run.output_interval=1", "run.output_interval"),
        ("run.periods=0.01", "run.periods"),
    ] {
        let o = system_tests::resume_with(COORDINATOR, &out, &unique_run_id("extend-no"), &[set]);
        let err = stderr_of(&o);
        assert_eq!(o.status.code(), Some(2), "--set {set}: {err}");
        assert!(err.contains(key), "--set {set}: {err}");
        assert!(partial(&out).join("checkpoint.bin").exists(), "--set {set}");
    }
    let o = system_tests::resume_with(
        COORDINATOR,
        &out,
        &unique_run_id("extend-go"),
        &["run.periods=3"],
    );
    assert!(o.status.success(), "resume failed: {}", stderr_of(&o));
    assert_same_results(&reference, &out);
    assert!(read(&reference.join("periods.csv")) == read(&out.join("periods.csv")));
    let spec = |d: &Path| summary_without_timing(d)["spec"].clone();
    assert_eq!(
        spec(&reference),
        spec(&out),
        "the summary records the extended spec"
    );
    assert_nothing_left(&id);
}

/// Signals `role`'s process mid-run and checks the coordinator's reaction, then that the
/// same command works again right after.
fn fault(role: &str, signal: &str) {
    const TIMEOUT_S: u64 = 3;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let id = unique_run_id(&format!("fault-{role}-{signal}"));
    let mut args = process_args(&out, &id, LONG, "--step-delay-ms 2");
    args.extend(["--timeout".into(), TIMEOUT_S.to_string()]);
    let child = spawn_coordinator(&args);
    assert!(
        wait_until(Duration::from_secs(10), || slaves_of(&id, None).len() == 2),
        "the slaves did not start"
    );
    std::thread::sleep(Duration::from_millis(300));
    let victim = slaves_of(&id, Some(role));
    assert_eq!(victim.len(), 1, "one {role} process: {victim:?}");
    let signalled = Instant::now();
    send_signal(victim[0], signal);
    if signal == "STOP" {
        // While it waits for the stopped slave, the coordinator must sleep, not spin.
        let before = cpu_ticks(child.id());
        std::thread::sleep(Duration::from_millis(1500));
        let used = cpu_ticks(child.id()) - before;
        assert!(
            used <= 15,
            "the waiting coordinator used {used} ticks of CPU in 1.5 s"
        );
    }
    let o = child.wait_with_output().unwrap();
    let took = signalled.elapsed();
    let err = stderr_of(&o);
    assert!(!o.status.success(), "the coordinator must fail: {err}");
    assert_ne!(o.status.code(), Some(2), "a fault is not bad input: {err}");
    assert!(
        took < Duration::from_secs(TIMEOUT_S + 5),
        "took {took:?} to notice"
    );
    let line = err
        .lines()
        .find(|l| l.starts_with("coordinator: error:"))
        .unwrap_or_else(|| panic!("no error line in: {err}"));
    assert!(line.contains(&format!("{role} failed")), "{line}");
    assert!(line.contains("at step"), "{line}");
    let expected = if signal == "KILL" {
        "killed by signal 9"
    } else {
        "stopped (SIGSTOP)"
    };
    assert!(err.contains(expected), "{err}");
    assert!(!out.exists(), "a failed run publishes nothing");
    // By default a checkpoint is written at the first period end (80 steps, well before the
    // signal): the work directory keeps it and the results so far, and says how to go on.
    let work = partial(&out);
    assert!(
        work.join("checkpoint.bin").exists(),
        "no checkpoint kept: {err}"
    );
    assert!(work.join("timeseries.csv").exists());
    let reason = std::fs::read_to_string(work.join(shared::files::FAILURE_FILE)).unwrap();
    assert!(
        reason.contains(expected),
        "the work directory keeps the reason: {reason}"
    );
    assert!(err.contains("coordinator resume"), "{err}");
    assert_nothing_left(&id);

    let again = dir.path().join("again");
    let id2 = unique_run_id(&format!("fault-{role}-{signal}-again"));
    let o = coordinator(&process_args(&again, &id2, SHORT, "--step-delay-ms 2"));
    assert!(o.status.success(), "the next run failed: {}", stderr_of(&o));
    assert_nothing_left(&id2);
}

#[test]
fn sigkill_of_fluid_is_reported_and_cleaned_up() {
    fault("fluid", "KILL");
}

#[test]
fn sigkill_of_solid_is_reported_and_cleaned_up() {
    fault("solid", "KILL");
}

#[test]
fn sigstop_of_fluid_is_reported_and_cleaned_up() {
    fault("fluid", "STOP");
}

#[test]
fn sigstop_of_solid_is_reported_and_cleaned_up() {
    fault("solid", "STOP");
}

/// Runs a bad command: exit 2, `needle` in the message, nothing left behind.
fn refused(args: Vec<String>, out: &Path, run_id: &str, needle: &str) {
    let o = coordinator(&args);
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(needle), "expected {needle:?} in: {err}");
    assert!(
        !out.exists() && !partial(out).exists(),
        "nothing is written"
    );
    assert_nothing_left(run_id);
}

#[test]
fn unknown_set_key_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let id = unique_run_id("bad-key");
    let mut args = process_args(&out, &id, SHORT, "");
    args.extend(["--set".into(), "swimmer.lenght=5".into()]);
    refused(args, &out, &id, "swimmer.lenght");
}

#[test]
fn malformed_spec_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("broken.toml");
    std::fs::write(&spec, "[swimmer\nlength = \n").unwrap();
    let out = dir.path().join("out");
    let id = unique_run_id("bad-spec");
    let mut args = process_args(&out, &id, SHORT, "");
    args.insert(1, spec.display().to_string());
    refused(args, &out, &id, "broken.toml");
}

#[test]
fn missing_executable_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let id = unique_run_id("missing-exe");
    let mut args = process_args(&out, &id, SHORT, "");
    let at = args.iter().position(|a| a == "--solid-cmd").unwrap();
    args[at + 1] = "/nonexistent/solid slave".into();
    refused(
        args,
        &out,
        &id,
        "solid: cannot start `/nonexistent/solid slave`",
    );
}

#[test]
fn wrong_protocol_version_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let id = unique_run_id("bad-version");
    let mut args = process_args(&out, &id, SHORT, "");
    let at = args.iter().position(|a| a == "--solid-cmd").unwrap();
    args[at + 1] = slave_cmd("solid", &id, "--protocol-version 99");
    refused(
        args,
        &out,
        &id,
        "protocol version mismatch: coordinator speaks 2, slave speaks 99",
    );
}

#[test]
fn solid_with_other_substep_count_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let id = unique_run_id("bad-substeps");
    let mut args = process_args(&out, &id, SHORT, "");
    let at = args.iter().position(|a| a == "--solid-cmd").unwrap();
    args[at + 1] = slave_cmd("solid", &id, "--substeps 4");
    refused(
        args,
        &out,
        &id,
        "the solid reports 4 substeps per fluid step, but run.substeps = 8",
    );
}

#[test]
fn a_run_into_the_work_directory_of_an_interrupted_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(partial(&out)).unwrap();
    let id = unique_run_id("partial-exists");
    let o = coordinator(&process_args(&out, &id, SHORT, ""));
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("coordinator resume"), "{err}");
    assert!(!out.exists());
    assert_nothing_left(&id);
}

#[test]
fn resume_without_a_checkpoint_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let o = coordinator(&[
        "resume".into(),
        dir.path().join("none").display().to_string(),
    ]);
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("checkpoint.bin"), "{err}");
}

/// A structural model written in Python against iceoryx2's Python bindings from
/// docs/PROTOCOL.md alone (`coordinator/examples/python/rigid_plunge_solid.py`, a rigid
/// plate following z = A0 cos ωt) plugs in as the solid, checkpoints included. Needs a Python
/// with `iceoryx2==0.10.0`, so it is ignored by default:
/// `FLEXSWIM_PYTHON=/path/to/venv/bin/python cargo test --release -p system-tests -- --ignored python`
#[test]
#[ignore = "needs a Python with the iceoryx2 0.10 bindings (FLEXSWIM_PYTHON)"]
fn python_structural_model_plugs_in() {
    let python = std::env::var("FLEXSWIM_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../coordinator/examples/python/rigid_plunge_solid.py"
    );
    rigid_plunge_plugs_in("python", &format!("{python} {script}"));
}

/// The same model as a minimal slave executable in Rust
/// (`coordinator/examples/rust/rigid_plunge_solid.rs`: a `Slave` served by
/// `serve_from_env`) plugs in as the solid, checkpoints included.
#[test]
fn rust_slave_executable_plugs_in() {
    rigid_plunge_plugs_in("rust-slave", env!("CARGO_BIN_EXE_rigid-plunge-solid"));
}

/// Runs the test-double fluid with `solid` (a command line) as the rigid plunging plate and
/// checks the motion it reports: every node at A0 cos(2π t/τ), at rest in the lab frame.
fn rigid_plunge_plugs_in(name: &str, solid: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join(name);
    let id = unique_run_id(name);
    let mut args = process_args(&out, &id, SHORT, "");
    let at = args.iter().position(|a| a == "--solid-cmd").unwrap();
    args[at + 1] = format!("{solid} --tag {id}");
    args.extend([
        "--checkpoint-every".into(),
        "0.5".into(),
        "--timeout".into(),
        "20".into(),
    ]);
    let o = coordinator(&args);
    assert!(o.status.success(), "{}", stderr_of(&o));
    let rows = system_tests::hovering::timeseries_columns(
        &out,
        &["step", "le_x", "le_z", "te_z", "frame_x"],
    )
    .unwrap();
    let summary: serde_json::Value =
        serde_json::from_slice(&read(&out.join("summary.json"))).unwrap();
    let a0 = summary["spec"]["actuation"]["amplitude"].as_f64().unwrap();
    for v in &rows {
        let &[step, le_x, le_z, te_z, frame_x] = v.as_slice() else {
            unreachable!("five columns asked for")
        };
        // τ = 40: the rigid plate's every node is at A0 cos(2π t/τ) (A0 of the built-in case).
        let expected = a0 * (2.0 * std::f64::consts::PI * step / 40.0).cos();
        assert!((le_z - expected).abs() < 1e-12, "{v:?}");
        assert!((te_z - expected).abs() < 1e-12, "{v:?}");
        // The frame follows (free leading edge): the plate stays at rest in the lab frame,
        // grid x = lab x − X, so the leading edge is at −X in the grid.
        assert!((le_x + frame_x).abs() < 1e-9, "{v:?}");
    }
    assert_eq!(rows.len(), 80);
    assert_nothing_left(&id);
}

/// With `run.field_interval` > 0 each slave gets an output directory inside the work
/// directory, published with the results as `<DIR>/<role>/`.
#[test]
fn slave_output_directories_are_published() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let id = unique_run_id("slave-dirs");
    let mut args = process_args(&out, &id, SHORT, "");
    args.extend(["--set".into(), "run.field_interval=10".into()]);
    let o = coordinator(&args);
    assert!(o.status.success(), "{}", stderr_of(&o));
    for role in ["fluid", "solid"] {
        let text = String::from_utf8(read(&out.join(role).join(format!("{role}.txt")))).unwrap();
        assert_eq!(text, "written by the test-double slave\n");
    }
    assert_nothing_left(&id);
}

/// The C header for foreign slaves (`coordinator/include/flexswim_protocol.h`) declares the
/// headers with the Rust layout: gcc checks every size and field offset, taken from the Rust
/// types here, with `_Static_assert`.
#[test]
fn c_header_matches_the_rust_layout() {
    use shared::protocol::{RequestHeader, ResponseHeader, PROTOCOL_VERSION};
    use std::mem::{offset_of, size_of};
    let header = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../coordinator/include/flexswim_protocol.h"
    );
    let mut c = format!("#include <stddef.h>\n#include \"{header}\"\n");
    let mut check = |expr: String, value: usize| {
        c.push_str(&format!("_Static_assert({expr} == {value}, \"{expr}\");\n"));
    };
    check(
        "sizeof(flexswim_request_header)".into(),
        size_of::<RequestHeader>(),
    );
    check(
        "sizeof(flexswim_response_header)".into(),
        size_of::<ResponseHeader>(),
    );
    check(
        "FLEXSWIM_PROTOCOL_VERSION".into(),
        PROTOCOL_VERSION as usize,
    );
    {
        use shared::protocol::MessageKind as K;
        for (name, kind) in [
            ("FLEXSWIM_INSTANTIATE", K::Instantiate),
            ("FLEXSWIM_SET_UP", K::SetUp),
            ("FLEXSWIM_DO_STEP", K::DoStep),
            ("FLEXSWIM_GET_STATE", K::GetState),
            ("FLEXSWIM_SET_STATE", K::SetState),
            ("FLEXSWIM_TERMINATE", K::Terminate),
            ("FLEXSWIM_SHIFT_FRAME", K::ShiftFrame),
        ] {
            check(name.into(), kind as usize);
        }
    }
    macro_rules! fields {
        ($ty:ty, $c:literal: $($f:ident),*) => {
            $(check(format!("offsetof({}, {})", $c, stringify!($f)), offset_of!($ty, $f));)*
        };
    }
    fields!(RequestHeader, "flexswim_request_header": protocol_version, kind, step, time,
        offset, total_len, node_count, triangle_count);
    fields!(ResponseHeader, "flexswim_response_header": protocol_version, kind, status,
        substeps, step, offset, total_len, compute_ns, node_count, triangle_count, diagnostics);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("layout.c");
    std::fs::write(&file, c).unwrap();
    let o = Command::new("gcc")
        .args(["-std=c11", "-fsyntax-only", "-Wall", "-Werror"])
        .arg(&file)
        .output()
        .expect("gcc runs");
    assert!(o.status.success(), "{}", stderr_of(&o));
}

/// Steps of the test-double cases' stroke period.
const PERIOD_STEPS: usize = 40;

/// The `step` column of `timeseries.csv` in `dir` (complete lines only).
fn steps_on_disk(dir: &Path) -> Vec<u64> {
    let text = String::from_utf8(read(&dir.join("timeseries.csv"))).unwrap();
    // Empty for a moment after the file is created, until the header is written out.
    assert!(
        text.is_empty() || text.starts_with("step,"),
        "no header: {text:.80}"
    );
    text.lines()
        .skip(1)
        .filter(|l| l.split(',').count() == coordinator::swimmer::NCOL + 1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect()
}

fn resume(out: &Path, name: &str) -> Output {
    system_tests::resume(COORDINATOR, out, &unique_run_id(name))
}

/// Contract (issue 10): with default settings a SIGKILL leaves in `DIR.partial` the time
/// series up to the last flush (a period end: whole lines, steps 1, 2, … without a gap), the
/// per-period rows, and a checkpoint at most one period older than the series; resuming
/// continues it without gap or duplicate and gives the uninterrupted results, summary
/// included (apart from timing).
#[test]
fn default_settings_keep_results_and_a_recent_checkpoint_after_sigkill() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("reference");
    reference_run(&reference, "keep-ref", MEDIUM);
    let out = dir.path().join("killed");
    let id = unique_run_id("keep-kill");
    let mut child = spawn_coordinator(&process_args(&out, &id, MEDIUM, "--step-delay-ms 15"));
    let work = partial(&out);
    // Wait for the second period end's flush (80 steps, about 1.2 s), then kill mid-period.
    assert!(
        wait_until(Duration::from_secs(30), || work
            .join("timeseries.csv")
            .exists()
            && steps_on_disk(&work).len() >= 2 * PERIOD_STEPS),
        "the series did not reach the disk"
    );
    std::thread::sleep(Duration::from_millis(200));
    send_signal(child.id(), "KILL");
    child.wait().unwrap();
    let steps = steps_on_disk(&work);
    assert_eq!(
        steps,
        (1..=steps.len() as u64).collect::<Vec<_>>(),
        "gap or duplicate"
    );
    assert!(
        steps.len().is_multiple_of(PERIOD_STEPS),
        "flushed at period ends: {}",
        steps.len()
    );
    let periods = String::from_utf8(read(&work.join("periods.csv"))).unwrap();
    assert_eq!(
        periods.lines().count(),
        1 + steps.len() / PERIOD_STEPS,
        "{periods}"
    );
    let cp = coordinator::checkpoint::Checkpoint::read(&work.join("checkpoint.bin")).unwrap();
    let at = cp.master.step as usize;
    assert!(
        at + PERIOD_STEPS >= steps.len() && at <= steps.len(),
        "checkpoint at step {at}, series to {}",
        steps.len()
    );
    assert!(
        wait_until(Duration::from_secs(5), || slaves_of(&id, None).is_empty()),
        "slaves outlived their coordinator"
    );
    let o = resume(&out, "keep-continue");
    assert!(o.status.success(), "resume failed: {}", stderr_of(&o));
    assert_same_results(&reference, &out);
    assert!(read(&reference.join("periods.csv")) == read(&out.join("periods.csv")));
    // The slave command lines differ (tags, the delay); everything else is the same.
    let without_slaves = |d: &Path| {
        let mut v = summary_without_timing(d);
        v.as_object_mut().unwrap().remove("slaves");
        v
    };
    assert_eq!(without_slaves(&reference), without_slaves(&out));
    assert_nothing_left(&id);
}

/// Contract: a coordinator SIGKILLed while a slave is inside a step that would take ten
/// minutes leaves no process of its run after 5 s (the kernel's parent-death signal; the
/// slave's own liveness check only runs between requests).
#[test]
fn slaves_die_with_a_coordinator_killed_mid_step() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let id = unique_run_id("orphan");
    let mut args = process_args(&out, &id, SHORT, "--step-delay-ms 600000");
    args.extend(["--timeout".into(), "1200".into()]);
    let mut child = spawn_coordinator(&args);
    assert!(
        wait_until(Duration::from_secs(10), || slaves_of(&id, None).len() == 2),
        "the slaves did not start"
    );
    // Let the fluid enter its first (ten-minute) step.
    std::thread::sleep(Duration::from_millis(500));
    send_signal(child.id(), "KILL");
    child.wait().unwrap();
    let killed = Instant::now();
    let pattern = format!("--tag {id}( |$)");
    assert!(
        wait_until(Duration::from_secs(5), || pgrep(&pattern).is_empty()),
        "processes of the run alive 5 s after the coordinator died: {:?}",
        pgrep(&pattern)
    );
    eprintln!(
        "no process of the run left {:?} after the kill",
        killed.elapsed()
    );
}

/// Contract: a damaged newest checkpoint is passed over with a warning and the run resumes
/// from the previous one, to the uninterrupted results; both damaged: exit 2 naming both.
#[test]
fn a_damaged_checkpoint_falls_back_to_the_previous_one() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("reference");
    reference_run(&reference, "damaged-ref", MEDIUM);
    let out = dir.path().join("killed");
    let id = unique_run_id("damaged");
    let mut args = process_args(&out, &id, MEDIUM, "--step-delay-ms 10");
    args.extend(["--checkpoint-every".into(), "0.5".into()]);
    let mut child = spawn_coordinator(&args);
    let work = partial(&out);
    assert!(
        wait_until(Duration::from_secs(30), || work
            .join("checkpoint.prev.bin")
            .exists()),
        "no second checkpoint appeared"
    );
    send_signal(child.id(), "KILL");
    child.wait().unwrap();
    assert!(!out.exists(), "finished before the kill");
    // A second copy of the work directory, to damage both checkpoints there.
    let other = dir.path().join("both");
    std::fs::create_dir(partial(&other)).unwrap();
    for e in std::fs::read_dir(&work).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), partial(&other).join(e.file_name())).unwrap();
    }
    let flip = |p: &Path| {
        let mut b = read(p);
        let at = b.len() / 2;
        b[at] ^= 0x40;
        std::fs::write(p, b).unwrap();
    };
    flip(&work.join("checkpoint.bin"));
    let o = resume(&out, "damaged-continue");
    let err = stderr_of(&o);
    assert!(o.status.success(), "resume failed: {err}");
    assert!(
        err.contains("warning") && err.contains("checksum mismatch"),
        "{err}"
    );
    assert!(err.contains("checkpoint.prev.bin"), "{err}");
    assert_same_results(&reference, &out);

    flip(&partial(&other).join("checkpoint.bin"));
    std::fs::write(partial(&other).join("checkpoint.prev.bin"), b"half a file").unwrap();
    let o = resume(&other, "damaged-both");
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no usable checkpoint"), "{err}");
    assert!(
        err.contains("checkpoint.bin") && err.contains("checkpoint.prev.bin"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert_nothing_left(&id);
}

/// Contract: the disk filling up mid-run (here a file-size limit, `prlimit --fsize`, the
/// same EFBIG/ENOSPC path as a full disk) is an error naming the file, exit 1, no panic; the
/// last good checkpoint is kept and `resume`, with room again, gives the uninterrupted
/// results. In-process test doubles: the limit would also stop iceoryx2 from sizing its
/// shared-memory files, and the results of both transports are the same bit for bit.
#[test]
fn a_full_disk_mid_run_keeps_the_checkpoint_and_resume_completes() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("reference");
    reference_run(&reference, "full-ref", MEDIUM);
    let out = dir.path().join("full");
    // timeseries.csv passes 40 kB in the second period (about 550 bytes a line).
    let mut args: Vec<String> = ["--fsize=40000", COORDINATOR, "run", "--out"]
        .map(String::from)
        .to_vec();
    args.push(out.display().to_string());
    args.extend(MEDIUM.iter().map(|s| s.to_string()));
    args.extend(["--in-process", "--test-double-slaves", "--quiet"].map(String::from));
    let o = run_to_end("prlimit", &args);
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let work = partial(&out).display().to_string();
    assert!(
        err.contains(&work) && err.contains("File too large"),
        "{err}"
    );
    assert!(err.contains("coordinator resume"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let (cp, _, warnings) =
        coordinator::checkpoint::read_latest(&coordinator::record::outdir::OutputDir::new(&out))
            .unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(
        cp.master.step, PERIOD_STEPS as u64,
        "the first period's checkpoint"
    );
    let o = resume(&out, "full-continue");
    assert!(o.status.success(), "resume failed: {}", stderr_of(&o));
    assert_same_results(&reference, &out);
}

/// Bad values a run cannot survive are refused at start (exit 2, the key named): a viscosity
/// whose τ is too close to ½ for the case's speed, and substeps whose cost exceeds the
/// slave timeout (measured on the real plate, so the real `solid slave` is named).
#[test]
fn values_a_run_cannot_survive_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let id = unique_run_id("unsurvivable");
    let mut a = process_args(&out, &id, SHORT, "");
    a.extend(["--set".into(), "fluid.viscosity=1e-12".into()]);
    refused(
        a,
        &out,
        &id,
        "fluid.viscosity: 0.000000000001 gives τ = ½ + 1.500e-12",
    );
    let solid = env!("CARGO_BIN_EXE_flexswim-solid");
    let a: Vec<String> = [
        "run",
        "--out",
        &out.display().to_string(),
        "--set",
        "run.substeps=100000000",
        "--solid-cmd",
        &format!("{solid} slave"),
        "--timeout",
        "10",
        "--run-id",
        &id,
    ]
    .map(String::from)
    .to_vec();
    refused(a, &out, &id, "run.substeps: 100000000 substeps");
}

/// The fault tests 20 times in a row (issue 10: cleanup must be deterministic). Ignored by
/// default (208 s on the 2-core machine); `FLEXSWIM_FAULT_REPEATS=N` changes the count:
/// `cargo test --release -p system-tests --test system -- --ignored --nocapture twenty`
#[test]
#[ignore = "about 4 minutes; run with -- --ignored twenty"]
fn fault_tests_twenty_times_in_a_row() {
    let n: usize = std::env::var("FLEXSWIM_FAULT_REPEATS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20);
    for round in 1..=n {
        for (role, signal) in [
            ("fluid", "KILL"),
            ("solid", "KILL"),
            ("fluid", "STOP"),
            ("solid", "STOP"),
        ] {
            fault(role, signal);
        }
        eprintln!("round {round}/{n}: the four fault tests passed");
    }
}
