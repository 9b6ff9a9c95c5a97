//! Cross-crate and multi-process system tests live in `tests/tests/`; this library only
//! holds helpers they share (running the built binaries, unique run ids, process queries,
//! comparing run directories, the SIGKILL → resume scenario's steps).
//!
//! Binaries of this crate, used by the tests:
//! - `flexswim-test-slave`: a TEST DOUBLE slave executable (the models of
//!   `coordinator::testing`, not physics) speaking the real iceoryx2 protocol, with knobs to
//!   misbehave (slow steps, a wrong protocol version, a wrong substep count);
//! - `coordinator-under-test`: the `coordinator` command line (the very same
//!   `coordinator::cli::main_with_args`) built in this crate, so tests find it next to the
//!   test-double slave whatever `cargo test` selection built them;
//! - `flexswim-fluid` and `flexswim-solid`: the real slaves (`fluid::cli::slave`, the
//!   `fluid slave` command, and `solid::cli::main`), which the multi-process tests launch;
//! - `embed-spring-plate` and `rigid-plunge-solid`: the extension-point examples of
//!   `coordinator/examples/rust/` (a program embedding the coordinator with its own structural
//!   model, a minimal slave executable), built here so the tests run them.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs `program` with `args` (stdin closed) to the end and returns what it printed.
pub fn run_to_end(program: &str, args: &[String]) -> Output {
    Command::new(program)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("{program} does not start: {e}"))
}

/// Starts `program` with `args` in the background, stderr piped, stdout discarded.
pub fn spawn_quiet(program: &str, args: &[String]) -> Child {
    Command::new(program)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{program} does not start: {e}"))
}

/// The process's stderr as text.
pub fn stderr_of(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The bytes of `path`; panics naming the file.
pub fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Waits up to `limit` for `cond`, checking every 20 ms; the last check decides.
pub fn wait_until(limit: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let until = Instant::now() + limit;
    while Instant::now() < until {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    cond()
}

/// Asserts that the run directories `a` and `b` hold byte-identical `timeseries.csv` and
/// `recording.mcap`.
pub fn assert_same_results(a: &Path, b: &Path) {
    for f in ["timeseries.csv", "recording.mcap"] {
        assert!(
            read(&a.join(f)) == read(&b.join(f)),
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

/// The work directory `DIR.partial` of the output directory `out`, where a run writes until
/// it is complete.
pub fn partial(out: &Path) -> PathBuf {
    PathBuf::from(format!("{}.partial", out.display()))
}

/// `coordinator resume OUT --quiet --run-id RUN_ID` with the coordinator `program`, to the end.
pub fn resume(program: &str, out: &Path, run_id: &str) -> Output {
    resume_with(program, out, run_id, &[])
}

/// [`resume`] with `--set KEY=VALUE` for each of `sets`.
pub fn resume_with(program: &str, out: &Path, run_id: &str, sets: &[&str]) -> Output {
    let mut args: Vec<String> = vec![
        "resume".into(),
        out.display().to_string(),
        "--quiet".into(),
        "--run-id".into(),
        run_id.into(),
    ];
    for s in sets {
        args.extend(["--set".into(), s.to_string()]);
    }
    run_to_end(program, &args)
}

/// The SIGKILL half of the kill → resume scenario: starts a coordinator session with
/// `spawn`, waits up to `limit` for it to write a checkpoint into the work directory `work`
/// (a new one, if a checkpoint is there already), lets it run `after` more, then SIGKILLs and
/// reaps it.
pub fn kill_after_checkpoint(
    spawn: impl FnOnce() -> Child,
    work: &Path,
    limit: Duration,
    after: Duration,
) {
    let written = || {
        std::fs::metadata(work.join("checkpoint.bin"))
            .and_then(|m| m.modified())
            .ok()
    };
    let before = written();
    let mut child = spawn();
    assert!(
        wait_until(limit, || written().is_some() && written() != before),
        "no new checkpoint in {} within {limit:?}",
        work.display()
    );
    std::thread::sleep(after);
    send_signal(child.id(), "KILL");
    child.wait().unwrap();
}

/// `summary.json` of `dir` without its wall-clock `timing`.
pub fn summary_without_timing(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(&read(&dir.join("summary.json")))
        .unwrap_or_else(|e| panic!("{}/summary.json: {e}", dir.display()));
    v.as_object_mut().unwrap().remove("timing");
    v
}

/// Process ids whose full command line matches `pattern` (as `pgrep -f`).
pub fn pgrep(pattern: &str) -> Vec<u32> {
    let out = Command::new("pgrep")
        .arg("-f")
        .arg(pattern)
        .output()
        .expect("pgrep runs");
    String::from_utf8_lossy(&out.stdout)
        .split_whitespace()
        .filter_map(|s| s.parse().ok())
        .collect()
}

/// Sends `signal` (e.g. "KILL", "STOP", "INT") to `pid` with kill(1).
pub fn send_signal(pid: u32, signal: &str) {
    let status = Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(pid.to_string())
        .status()
        .expect("kill runs");
    assert!(status.success(), "kill -{signal} {pid} failed");
}

/// A run id unique to this process and `name`.
pub fn unique_run_id(name: &str) -> String {
    format!("t{}-{name}", std::process::id())
}

/// CPU time (user + system) of process `pid` so far, in clock ticks (1/100 s on Linux),
/// from `/proc/<pid>/stat`.
pub fn cpu_ticks(pid: u32) -> u64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("the process exists");
    let after_name = stat.rsplit_once(')').expect("stat has a command name").1;
    let fields: Vec<&str> = after_name.split_whitespace().collect();
    // Fields 14 and 15 of stat(5) (utime, stime) are the 12th and 13th after the name.
    fields[11].parse::<u64>().unwrap() + fields[12].parse::<u64>().unwrap()
}

pub mod hovering;
