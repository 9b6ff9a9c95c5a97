//! `coordinator study` with the TEST-DOUBLE slaves of `coordinator::testing` as child
//! processes over iceoryx2 (not physics): a study killed mid-way continues without
//! recomputing its finished cases and gives the table of an uninterrupted one; a failing case
//! is reported while the others finish; bad study files exit 2 naming the key; the Slurm
//! script's task command runs one case.

use std::path::{Path, PathBuf};
use std::time::Duration;
use system_tests::{
    read, run_to_end, send_signal, spawn_quiet, stderr_of, unique_run_id, wait_until,
};

const COORDINATOR: &str = env!("CARGO_BIN_EXE_coordinator-under-test");
const SLAVE: &str = env!("CARGO_BIN_EXE_flexswim-test-slave");

/// Three cases of 120 steps (τ = 40, 3 periods), a checkpoint every period, the steady state
/// over the last 2 periods; one figure.
fn study_file(dir: &Path, amplitudes: &str) -> PathBuf {
    let text = format!(
        "[study]\nperiods = 3\ncheckpoint_every = 1\n\
         set = [\"actuation.period=40\", \"{}\", \"{}\", \"run.output_interval=5\", \"coordinator.steady_periods=2\"]\n\
         [base]\nswimmer = {{ mass_ratio = 1.0, frequency_ratio = 1.1 }}\n\
         [[axis]]\nname = \"AR\"\nkey = \"swimmer.aspect_ratio\"\nvalues = [{amplitudes}]\n\
         [[figure]]\nname = \"speed\"\ntitle = \"test doubles\"\nx = \"AR\"\ny = [\"U_over_U0\", \"P_over_P0\"]\n",
        coordinator::testing::TEST_RIGIDITY,
        coordinator::testing::TEST_VISCOSITY
    );
    let path = dir.join("study.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn study_args(file: &Path, out: &Path, tag: &str, delay_ms: u64, extra: &[&str]) -> Vec<String> {
    let slave =
        |role: &str| format!("{SLAVE} --role {role} --tag {tag} --step-delay-ms {delay_ms}");
    let mut a: Vec<String> = vec![
        "study".into(),
        file.display().to_string(),
        "--out".into(),
        out.display().to_string(),
        "--fluid-cmd".into(),
        slave("fluid"),
        "--solid-cmd".into(),
        slave("solid"),
        "--run-id".into(),
        tag.into(),
    ];
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn study(args: &[String]) -> std::process::Output {
    run_to_end(COORDINATOR, args)
}

fn modified(p: &Path) -> std::time::SystemTime {
    std::fs::metadata(p)
        .and_then(|m| m.modified())
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_killed_study_continues_without_recomputing() {
    let tmp = tempfile::tempdir().unwrap();
    let file = study_file(tmp.path(), "2.5, 2.0, 3.0");
    // Uninterrupted, for comparison.
    let whole = tmp.path().join("whole");
    let tag = unique_run_id("study-whole");
    let o = study(&study_args(&file, &whole, &tag, 0, &["--quiet"]));
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    let csv = String::from_utf8(read(&whole.join("results.csv"))).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    assert!(csv.lines().skip(1).all(|l| l.contains(",done,")), "{csv}");
    for f in ["results.json", "figures/speed.svg", "figures/speed.png"] {
        assert!(whole.join(f).exists(), "{f}");
    }
    assert_eq!(&read(&whole.join("figures/speed.png"))[1..4], b"PNG");
    // Killed once the first case is done and the second has a checkpoint.
    let out = tmp.path().join("killed");
    let tag = unique_run_id("study-kill");
    let mut child = spawn_quiet(COORDINATOR, &study_args(&file, &out, &tag, 5, &[]));
    let first = out.join("cases/AR=2.5/summary.json");
    let second = out.join("cases/AR=2.partial/checkpoint.bin");
    let caught = wait_until(Duration::from_secs(60), || {
        first.exists() && second.exists()
    });
    send_signal(child.id(), "KILL");
    let _ = child.wait();
    assert!(
        caught,
        "the first case did not finish with the second checkpointed"
    );
    assert!(!out.join("cases/AR=2/summary.json").exists());
    let stamp = modified(&first);
    // Continued with the same command (another run id: the killed run's slaves may still be
    // on their way out).
    let tag = unique_run_id("study-continue");
    let o = study(&study_args(&file, &out, &tag, 0, &[]));
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("2 cases run now, 1 were finished before"),
        "{err}"
    );
    assert_eq!(modified(&first), stamp, "the finished case was recomputed");
    assert_eq!(
        read(&out.join("results.csv")),
        read(&whole.join("results.csv"))
    );
    system_tests::assert_same_results(&out.join("cases/AR=2"), &whole.join("cases/AR=2"));
    // A third time: nothing to run.
    let o = study(&study_args(&file, &out, &tag, 0, &[]));
    assert!(
        stderr_of(&o).contains("0 cases run now, 3 were finished before"),
        "{}",
        stderr_of(&o)
    );
}

#[test]
fn a_failing_case_is_named_and_the_others_finish() {
    let tmp = tempfile::tempdir().unwrap();
    // AR 50: a plate one node wide, which the test-double solid refuses at set-up.
    let file = study_file(tmp.path(), "2.5, 50.0, 3.0");
    let out = tmp.path().join("out");
    let tag = unique_run_id("study-fail");
    let o = study(&study_args(
        &file,
        &out,
        &tag,
        0,
        &["--jobs", "2", "--quiet"],
    ));
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("case AR=50 failed")
            && err.contains("at least 2 x 2 nodes")
            && err.contains("cases/AR=50"),
        "{err}"
    );
    let csv = String::from_utf8(read(&out.join("results.csv"))).unwrap();
    let status: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(status, ["done", "failed", "done"], "{csv}");
    let json: serde_json::Value = serde_json::from_slice(&read(&out.join("results.json"))).unwrap();
    assert!(
        json["cases"][1]["error"]
            .as_str()
            .unwrap()
            .contains("2 x 2"),
        "{json}"
    );
}

#[test]
fn bad_study_files_exit_2_naming_the_key() {
    let tmp = tempfile::tempdir().unwrap();
    let head =
        "[study]\nperiods = 1\n[base]\nswimmer = { mass_ratio = 1.0, frequency_ratio = 1.1 }\n";
    let cases = [
        (
            "unknown key",
            "[study]\nperods = 1\n[base]\n".to_string(),
            "study.perods",
        ),
        (
            "empty axis",
            format!(
                "{head}[[axis]]\nname = \"phi\"\nkey = \"swimmer.frequency_ratio\"\nvalues = []\n"
            ),
            "axis[0].values",
        ),
        (
            "swept key that does not exist",
            format!("{head}[[axis]]\nname = \"L\"\nkey = \"swimmer.lenght\"\nvalues = [16.0]\n"),
            "swimmer.lenght",
        ),
        (
            "swept coordinator key that does not exist",
            format!(
                "{head}[[axis]]\nname = \"f\"\nkey = \"coordinator.follow\"\nvalues = [true]\n"
            ),
            "coordinator.follow",
        ),
    ];
    for (what, text, key) in cases {
        let file = tmp.path().join("bad.toml");
        std::fs::write(&file, text).unwrap();
        let out = tmp.path().join("out");
        let o = study(&study_args(&file, &out, "unused", 0, &[]));
        let err = stderr_of(&o);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains(key), "{what}: {err}");
        assert!(!out.exists(), "{what}: the study wrote {}", out.display());
    }
}

#[test]
fn the_slurm_task_command_runs_one_case() {
    let tmp = tempfile::tempdir().unwrap();
    let file = study_file(tmp.path(), "2.5, 2.0, 3.0");
    let out = tmp.path().join("out");
    let tag = unique_run_id("study-slurm");
    let o = study(&study_args(&file, &out, &tag, 0, &["--emit-slurm"]));
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    let script = out.join("slurm.sbatch");
    let text = String::from_utf8(read(&script)).unwrap();
    assert!(text.lines().any(|l| l == "#SBATCH --array=0-2"), "{text}");
    assert!(!out.join("cases").exists(), "--emit-slurm ran something");
    // Array task 1, as Slurm would start it (the #SBATCH lines are comments to bash).
    let o = std::process::Command::new("bash")
        .arg(&script)
        .env("SLURM_ARRAY_TASK_ID", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr_of(&o));
    assert!(out.join("cases/AR=2/summary.json").exists());
    assert!(!out.join("cases/AR=2.5").exists() && !out.join("cases/AR=3").exists());
    assert!(!out.join("results.csv").exists(), "a task wrote the table");
    let o = study(&study_args(&file, &out, &tag, 0, &["--collect"]));
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    let csv = String::from_utf8(read(&out.join("results.csv"))).unwrap();
    let status: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(status, ["pending", "done", "pending"], "{csv}");
}

/// Finished cases that came from elsewhere (only their summary.json, as committed under
/// docs/studies/) are taken up, and one run with another spec is refused naming the key.
#[test]
fn summaries_from_another_machine_are_taken_up() {
    let tmp = tempfile::tempdir().unwrap();
    let file = study_file(tmp.path(), "2.5, 2.0, 3.0");
    let there = tmp.path().join("there");
    let o = study(&study_args(
        &file,
        &there,
        &unique_run_id("study-there"),
        0,
        &["--quiet"],
    ));
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    let here = tmp.path().join("here");
    for id in ["AR=2.5", "AR=3"] {
        std::fs::create_dir_all(here.join("cases").join(id)).unwrap();
        std::fs::copy(
            there.join("cases").join(id).join("summary.json"),
            here.join("cases").join(id).join("summary.json"),
        )
        .unwrap();
    }
    // One written before a spec key existed: it lacks the key, which is at its default here.
    // (The line is cut out of the text: a JSON round trip could re-round its numbers.)
    let older = here.join("cases/AR=2.5/summary.json");
    let text = String::from_utf8(read(&older)).unwrap();
    let cut: String = text
        .lines()
        .filter(|l| !l.trim_start().starts_with("\"bending_damping\""))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_eq!(cut.lines().count() + 1, text.lines().count());
    std::fs::write(&older, cut).unwrap();
    let o = study(&study_args(
        &file,
        &here,
        &unique_run_id("study-here"),
        0,
        &[],
    ));
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("1 cases run now, 2 were finished before"),
        "{err}"
    );
    assert_eq!(
        read(&here.join("results.csv")),
        read(&there.join("results.csv"))
    );
    // A summary of another case under this case's name.
    let other = read(&there.join("cases/AR=2/summary.json"));
    std::fs::write(here.join("cases/AR=3/summary.json"), other).unwrap();
    let o = study(&study_args(&file, &here, "unused", 0, &["--collect"]));
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("case AR=3") && err.contains("swimmer.aspect_ratio"),
        "{err}"
    );
}
