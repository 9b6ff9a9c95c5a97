//! Cross-crate and multi-process system tests live in `tests/tests/`; this library only
//! holds helpers they share (locating the built binaries, unique run ids, process queries).
//!
//! Binaries of this crate, used by the tests:
//! - `flexswim-test-slave`: a TEST DOUBLE slave executable (the models of
//!   `coordinator::testing`, not physics) speaking the real iceoryx2 protocol, with knobs to
//!   misbehave (slow steps, a wrong protocol version, a wrong substep count);
//! - `coordinator-under-test`: the `coordinator` command line (the very same
//!   `coordinator::cli::main_with_args`) built in this crate, so tests find it next to the
//!   test-double slave whatever `cargo test` selection built them.

use std::process::Command;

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
