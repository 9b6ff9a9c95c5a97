//! `coordinator study FILE --out DIR`: every case of a study file ([`mod@file`]) run as an
//! ordinary coupled run — planned by the very code that plans `coordinator run` and
//! `coordinator resume` (`cli::plan_command`) and executed by [`crate::app::execute`]
//! — in `DIR/cases/<case-id>/`, up to `--jobs` at a time, then the table ([`results`]) and
//! the figures ([`figures`]). A study can be stopped at any moment and continued by the same
//! command: a case whose `summary.json` is there is done (whichever machine ran it, as long as
//! its spec is the one planned now), one with a checkpoint resumes from it, the rest start.
//! `--emit-slurm` writes a job array of the same cases ([`slurm`]), `--case` runs one of them
//! and `--collect` builds the table and figures from what the tasks left.

pub mod figures;
pub mod file;
pub mod resolution;
pub mod results;
pub mod slurm;

use crate::app::{self, Outcome, RunRequest};
use crate::record::outdir::OutputDir;
use clap::Args;
use file::{Base, Case, Study};
use resolution::Resolution;
use results::{CaseState, Row};
use serde_json::Value;
use shared::exit::{Classified, Exit};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// `coordinator study` arguments.
#[derive(Debug, Clone, Args)]
pub struct StudyArgs {
    /// The study file (TOML; docs/STUDIES.md).
    pub file: PathBuf,
    /// The study directory (cases/, results.csv, results.json, figures/); continued if it exists.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Cases run at the same time; the cores are shared out among them.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub jobs: usize,
    /// Grids: seed (the spec as given) or reduced (16/50 scaling); overrides the file's.
    #[arg(long, value_name = "seed|reduced")]
    pub resolution: Option<Resolution>,
    /// Override a spec key in every case, after the study's own keys (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Run only this case (its index, from 0, or its id); no table.
    #[arg(long, value_name = "ID")]
    pub case: Option<String>,
    /// Write DIR/slurm.sbatch (one array task per case) and run nothing.
    #[arg(long, conflicts_with_all = ["case", "collect"])]
    pub emit_slurm: bool,
    /// Build results and figures from the cases in DIR; run nothing.
    #[arg(long, conflicts_with = "case")]
    pub collect: bool,
    /// Print the cases (index, id, overrides) and run nothing.
    #[arg(long, conflicts_with_all = ["case", "collect", "emit_slurm"])]
    pub list: bool,
    /// The fluid executable and its arguments (default: `fluid slave` next to this binary).
    #[arg(long, value_name = "\"PROGRAM ARGS\"")]
    pub fluid_cmd: Option<String>,
    /// The solid executable and its arguments (default: `solid slave` next to this binary).
    #[arg(long, value_name = "\"PROGRAM ARGS\"")]
    pub solid_cmd: Option<String>,
    /// Seconds a slave may take for one request before it counts as hung.
    #[arg(long, value_name = "SECONDS")]
    pub timeout: Option<f64>,
    /// Run the slaves in threads instead of child processes.
    #[arg(long)]
    pub in_process: bool,
    /// With --in-process: the test-double slaves of coordinator::testing (not physics).
    #[arg(long, requires = "in_process")]
    pub test_double_slaves: bool,
    /// Prefix of the cases' run ids (service names).
    #[arg(long)]
    pub run_id: Option<String>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

/// Why a study stops before running (exit 2) or cannot write its results (exit 1).
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The study file, an argument or a case's spec is wrong.
    #[error("{0}")]
    BadInput(String),
    /// Files of the study directory.
    #[error("{0}")]
    Output(String),
}

impl Classified for StudyError {
    fn is_bad_input(&self) -> bool {
        matches!(self, StudyError::BadInput(_))
    }
}

fn bad(m: impl std::fmt::Display) -> StudyError {
    StudyError::BadInput(m.to_string())
}

fn io(path: &Path, e: impl std::fmt::Display) -> StudyError {
    StudyError::Output(format!("{}: {e}", path.display()))
}

/// A case ready to run: its directory and its `coordinator run` command line.
#[derive(Debug, Clone)]
pub struct PlannedCase {
    /// The case.
    pub case: Case,
    /// `DIR/cases/<id>`.
    pub dir: PathBuf,
    /// Arguments of `coordinator run` (without the program name).
    pub run_args: Vec<String>,
    /// The spec it runs, as `summary.json` records it.
    pub spec: Value,
    /// Fluid steps of the whole run.
    pub steps: u64,
}

/// A study with every case planned.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The study file.
    pub study: Study,
    /// The resolution used.
    pub resolution: Resolution,
    /// The study directory.
    pub out: PathBuf,
    /// The cases, in file order.
    pub cases: Vec<PlannedCase>,
}

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

fn slave_flags(args: &StudyArgs) -> Vec<String> {
    let mut f = Vec::new();
    if args.in_process {
        f.push("--in-process".into());
        if args.test_double_slaves {
            f.push("--test-double-slaves".into());
        }
    } else {
        // Always explicit, so a checkpoint written on another machine resumes with this one's.
        let fluid = args.fluid_cmd.clone().unwrap_or_else(|| {
            crate::supervise::SlaveCommand::default_for(shared::slave::Role::Fluid).display()
        });
        let solid = args.solid_cmd.clone().unwrap_or_else(|| {
            crate::supervise::SlaveCommand::default_for(shared::slave::Role::Solid).display()
        });
        f.extend(["--fluid-cmd".into(), fluid, "--solid-cmd".into(), solid]);
    }
    if let Some(t) = args.timeout {
        f.extend(["--timeout".into(), t.to_string()]);
    }
    f
}

fn sets_args(sets: &[String]) -> impl Iterator<Item = String> + '_ {
    sets.iter().flat_map(|s| ["--set".to_string(), s.clone()])
}

/// Whether the base spec file gives `swimmer.dashpot` itself.
fn base_gives_dashpot(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .is_some_and(|t| t.get("swimmer").and_then(|s| s.get("dashpot")).is_some())
}

fn sets_key(sets: &[String], key: &str) -> bool {
    sets.iter()
        .any(|s| s.split_once('=').is_some_and(|(k, _)| k.trim() == key))
}

/// Loads the study file and plans every case; any mistake is bad input naming its key.
pub fn plan(args: &StudyArgs) -> Result<Plan, StudyError> {
    if args.jobs == 0 {
        return Err(bad("--jobs: must be >= 1"));
    }
    let study = Study::load(&args.file).map_err(bad)?;
    let resolution = args
        .resolution
        .or(study.resolution)
        .unwrap_or(Resolution::Seed);
    let out = absolute(&args.out);
    let base = match &study.base {
        Base::Path(p) => absolute(p),
        // The inline base becomes a spec file of the study directory, so each case is a
        // `coordinator run FILE` like any other (written when the study runs).
        Base::Inline(_) => out.join("base.toml"),
    };
    let base_text = match &study.base {
        Base::Inline(t) => t.clone(),
        Base::Path(p) => {
            std::fs::read_to_string(p).map_err(|e| bad(format!("{}: {e}", p.display())))?
        }
    };
    // settings::load reads a file: check the inline base through a scratch copy.
    let scratch = tempfile::NamedTempFile::new().map_err(|e| StudyError::Output(e.to_string()))?;
    std::fs::write(scratch.path(), &base_text).map_err(|e| StudyError::Output(e.to_string()))?;
    let check_path = scratch.path().to_path_buf();
    let mut common: Vec<String> = study.set.clone();
    if let Some(p) = study.periods {
        common.push(format!("run.periods={p:?}"));
    }
    let load = |sets: &[String]| crate::settings::load(Some(&check_path), &[], sets);
    load(&common).map_err(|e| {
        bad(format!(
            "{}: the base spec with study.set: {e}",
            args.file.display()
        ))
    })?;
    // Each axis on its own (its keys together), so a key the spec does not have is named with
    // its axis.
    for a in &study.axes {
        let mut sets = common.clone();
        sets.extend(
            a.keys
                .iter()
                .zip(&a.values[0])
                .map(|(key, v)| format!("{key}={}", file::value_text(v))),
        );
        if let Err(e) = load(&sets) {
            return Err(bad(format!(
                "{}: axis {:?} (swept keys {}): {e}",
                args.file.display(),
                a.name,
                a.keys.join(", ")
            )));
        }
    }
    let dashpot_in_base = base_gives_dashpot(&check_path);
    let cases = study.cases();
    let mut planned = Vec::with_capacity(cases.len());
    for case in cases {
        let mut sets = common.clone();
        sets.extend(case.sets.iter().cloned());
        let fail = |e: &dyn std::fmt::Display| {
            bad(format!("{}: case {}: {e}", args.file.display(), case.id))
        };
        let (seed_spec, seed_settings) = load(&sets).map_err(|e| fail(&e))?;
        let dashpot_given = dashpot_in_base
            || sets_key(&sets, "swimmer.dashpot")
            || sets_key(&args.sets, "swimmer.dashpot");
        let scaled = resolution::overrides(resolution, &seed_spec, &seed_settings, dashpot_given)
            .map_err(|e| fail(&e))?;
        sets.extend(scaled);
        sets.extend(args.sets.iter().cloned());
        let (mut spec, _) = load(&sets).map_err(|e| fail(&e))?;
        if study.vorticity {
            // One field snapshot, at the last step (the steady state).
            let steps = crate::app::total_steps(&spec);
            sets.push(format!("run.field_interval={}", steps.max(1)));
            spec = load(&sets).map_err(|e| fail(&e))?.0;
        }
        let dir = out.join("cases").join(&case.id);
        let mut run_args = vec![
            "run".to_string(),
            base.display().to_string(),
            "--out".into(),
            dir.display().to_string(),
        ];
        run_args.extend(sets_args(&sets));
        run_args.extend([
            "--checkpoint-every".into(),
            format!("{:?}", study.checkpoint_every),
        ]);
        run_args.extend(slave_flags(args));
        planned.push(PlannedCase {
            steps: crate::app::total_steps(&spec),
            spec: serde_json::to_value(&spec).map_err(|e| StudyError::Output(e.to_string()))?,
            case,
            dir,
            run_args,
        });
    }
    Ok(Plan {
        study,
        resolution,
        out,
        cases: planned,
    })
}

/// The first key where two JSON documents differ, as a dotted path.
fn first_difference(a: &Value, b: &Value, at: &str) -> Option<String> {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            keys.into_iter().find_map(|k| {
                let path = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                first_difference(
                    x.get(k).unwrap_or(&Value::Null),
                    y.get(k).unwrap_or(&Value::Null),
                    &path,
                )
            })
        }
        _ if a == b => None,
        _ => Some(at.to_string()),
    }
}

fn failed_marker(dir: &Path) -> PathBuf {
    let mut s = dir.as_os_str().to_owned();
    s.push(".failed");
    PathBuf::from(s)
}

/// What is on disk for a case: its summary if finished (checked against the plan), or the
/// error it failed with.
fn state_on_disk(pc: &PlannedCase) -> Result<CaseState, StudyError> {
    let summary = pc.dir.join("summary.json");
    if summary.exists() {
        let text = std::fs::read_to_string(&summary).map_err(|e| io(&summary, e))?;
        let s: Value = serde_json::from_str(&text).map_err(|e| io(&summary, e))?;
        // Through the spec type, so a key added since (absent there, at its default here)
        // does not count as a difference; a summary whose spec no longer parses does.
        let ran = serde_json::from_value::<shared::Spec>(s["spec"].clone())
            .ok()
            .and_then(|spec| serde_json::to_value(spec).ok())
            .unwrap_or(Value::Null);
        if let Some(key) = first_difference(&ran, &pc.spec, "") {
            return Err(bad(format!(
                "case {}: {} was run with another spec (it differs at {key}): remove {} to run it again",
                pc.case.id,
                summary.display(),
                pc.dir.display()
            )));
        }
        return Ok(CaseState::Done(s));
    }
    if pc.dir.exists() {
        return Err(bad(format!(
            "case {}: {} has no summary.json: remove it to run the case again",
            pc.case.id,
            pc.dir.display()
        )));
    }
    let marker = failed_marker(&pc.dir);
    if let Ok(e) = std::fs::read_to_string(&marker) {
        return Ok(CaseState::Failed(e.trim().to_string()));
    }
    Ok(CaseState::Pending)
}

/// Plans the case's run: a resume where it left a checkpoint, else a fresh run.
fn request(pc: &PlannedCase, args: &StudyArgs, run_id: &str) -> Result<RunRequest, StudyError> {
    let out = OutputDir::new(&pc.dir);
    let common = ["--quiet".to_string(), "--run-id".into(), run_id.into()];
    let fail = |(_, m): (i32, String)| bad(format!("case {}: {m}", pc.case.id));
    if out.checkpoint().exists() {
        let mut a = vec!["resume".to_string(), pc.dir.display().to_string()];
        a.extend(
            slave_flags(args)
                .into_iter()
                .filter(|f| f != "--in-process" && f != "--test-double-slaves"),
        );
        a.extend(common);
        let req = crate::cli::plan_command(&a).map_err(fail)?;
        let spec = serde_json::to_value(&req.spec).unwrap_or(Value::Null);
        if let Some(key) = first_difference(&spec, &pc.spec, "") {
            return Err(bad(format!(
                "case {}: its checkpoint in {} holds another spec (it differs at {key}): remove it to run the case again",
                pc.case.id,
                out.work.display()
            )));
        }
        return Ok(req);
    }
    if out.work.exists() {
        // Stopped before its first checkpoint: nothing to keep.
        std::fs::remove_dir_all(&out.work).map_err(|e| io(&out.work, e))?;
    }
    let mut a = pc.run_args.clone();
    a.extend(common);
    crate::cli::plan_command(&a).map_err(fail)
}

/// The outcome of running some cases.
#[derive(Debug, Default)]
pub struct RunReport {
    /// Cases finished before this run.
    pub skipped: usize,
    /// Cases finished now.
    pub finished: usize,
    /// Cases that failed now: id, error, directory.
    pub failed: Vec<(String, String, PathBuf)>,
    /// Whether a stop request interrupted the run.
    pub interrupted: bool,
}

struct Shown {
    bar: Option<indicatif::ProgressBar>,
    quiet: bool,
}

impl Shown {
    fn say(&self, line: &str) {
        if self.quiet {
            return;
        }
        match &self.bar {
            Some(b) => b.println(line),
            None => eprintln!("{line}"),
        }
    }
}

/// Runs the cases `which` of `plan` (skipping finished ones), up to `args.jobs` at a time,
/// until done or `stop` is set.
pub fn run_cases(
    plan: &Plan,
    which: &[usize],
    args: &StudyArgs,
    stop: &AtomicBool,
) -> Result<RunReport, StudyError> {
    use std::io::IsTerminal;
    let mut report = RunReport::default();
    let mut queue = VecDeque::new();
    let mut done_steps = 0u64;
    for &i in which {
        match state_on_disk(&plan.cases[i])? {
            CaseState::Done(_) => {
                report.skipped += 1;
                done_steps += plan.cases[i].steps;
            }
            _ => queue.push_back(i),
        }
    }
    // Every case's spec and checkpoint is checked before anything runs.
    let base_id = args.run_id.clone().unwrap_or_else(|| {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        format!("s{}-{:x}", std::process::id(), nanos & 0xff_ffff_ffff)
    });
    let mut requests = Vec::new();
    for &i in &queue {
        requests.push((i, request(&plan.cases[i], args, &format!("{base_id}-{i}"))?));
    }
    std::fs::create_dir_all(plan.out.join("cases")).map_err(|e| io(&plan.out, e))?;
    let total: u64 = which.iter().map(|&i| plan.cases[i].steps).sum();
    let shown = Shown {
        bar: (!args.quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(total);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} steps (ETA {eta}) {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.set_position(done_steps);
            b.reset_eta();
            b
        }),
        quiet: args.quiet,
    };
    let n_cases = which.len();
    let jobs = args.jobs.min(requests.len()).max(1);
    let work = Mutex::new(VecDeque::from(requests));
    let slots: Vec<Arc<AtomicU64>> = (0..jobs).map(|_| Arc::new(AtomicU64::new(0))).collect();
    let finished_steps = AtomicU64::new(done_steps);
    let running = AtomicU64::new(0);
    let results = Mutex::new(Vec::<(usize, Result<Outcome, app::AppError>)>::new());
    let finished_count = AtomicU64::new(report.skipped as u64);
    let failed_count = AtomicU64::new(0);
    std::thread::scope(|scope| {
        let mut handles = Vec::new();
        for slot in &slots {
            let (work, results, finished_steps, running, shown) =
                (&work, &results, &finished_steps, &running, &shown);
            let (finished_count, failed_count) = (&finished_count, &failed_count);
            let slot = Arc::clone(slot);
            handles.push(scope.spawn(move || {
                crate::progress::observe_steps(Some(Arc::clone(&slot)));
                loop {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let Some((i, req)) = work.lock().map(|mut q| q.pop_front()).unwrap_or(None)
                    else {
                        break;
                    };
                    let pc = &plan.cases[i];
                    if req.resume.is_some() {
                        shown.say(&format!(
                            "study: case {}: resuming from its checkpoint",
                            pc.case.id
                        ));
                    }
                    slot.store(0, Ordering::SeqCst);
                    running.fetch_add(1, Ordering::SeqCst);
                    let outcome = app::execute(req, stop);
                    running.fetch_sub(1, Ordering::SeqCst);
                    // A finished or failed case counts whole (a failed one's rest never runs);
                    // an interrupted one keeps its steps on the bar.
                    if !matches!(outcome, Ok(Outcome::Interrupted { .. })) {
                        slot.store(0, Ordering::SeqCst);
                        finished_steps.fetch_add(pc.steps, Ordering::SeqCst);
                    }
                    match &outcome {
                        Ok(Outcome::Finished { .. }) => {
                            if plan.study.vorticity {
                                picture_of(plan, pc, shown);
                            }
                            finished_count.fetch_add(1, Ordering::SeqCst);
                            let _ = std::fs::remove_file(failed_marker(&pc.dir));
                        }
                        Ok(Outcome::Interrupted { .. }) => {}
                        Err(e) => {
                            failed_count.fetch_add(1, Ordering::SeqCst);
                            let _ = std::fs::write(failed_marker(&pc.dir), format!("{e}\n"));
                            shown.say(&format!(
                                "study: case {} failed: {e} (directory {})",
                                pc.case.id,
                                OutputDir::new(&pc.dir).work.display()
                            ));
                        }
                    }
                    if let Ok(mut r) = results.lock() {
                        r.push((i, outcome));
                    }
                }
                crate::progress::observe_steps(None);
            }));
        }
        let mut last_log = Instant::now();
        let started = Instant::now();
        loop {
            let all_done = handles.iter().all(|h| h.is_finished());
            let pos = finished_steps.load(Ordering::SeqCst)
                + slots.iter().map(|s| s.load(Ordering::SeqCst)).sum::<u64>();
            let msg = format!(
                "cases {}/{n_cases} done, {} running, {} failed",
                finished_count.load(Ordering::SeqCst),
                running.load(Ordering::SeqCst),
                failed_count.load(Ordering::SeqCst)
            );
            if let Some(b) = &shown.bar {
                b.set_position(pos.min(total));
                b.set_message(msg);
            } else if !args.quiet && (last_log.elapsed() >= crate::progress::LOG_EVERY || all_done)
            {
                last_log = Instant::now();
                // Rate over the steps run by this command (finished cases skipped excluded).
                let rate = pos.saturating_sub(done_steps) as f64 / started.elapsed().as_secs_f64();
                let eta = if rate > 0.0 {
                    format!("{:.0} s", total.saturating_sub(pos) as f64 / rate)
                } else {
                    "–".into()
                };
                eprintln!("study: step {pos}/{total}, {msg}, ETA {eta}");
            }
            if all_done {
                break;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    });
    if let Some(b) = &shown.bar {
        b.finish_and_clear();
    }
    for (i, outcome) in results.into_inner().unwrap_or_default() {
        let pc = &plan.cases[i];
        match outcome {
            Ok(Outcome::Finished { .. }) => report.finished += 1,
            Ok(Outcome::Interrupted { .. }) => report.interrupted = true,
            Err(e) => report.failed.push((
                pc.case.id.clone(),
                e.to_string(),
                OutputDir::new(&pc.dir).work,
            )),
        }
    }
    report.interrupted |= stop.load(Ordering::SeqCst);
    Ok(report)
}

/// Draws the case's vorticity picture into `figures/vorticity/<id>.png`; a failure is
/// reported, not fatal (the case's results stand).
fn picture_of(plan: &Plan, pc: &PlannedCase, shown: &Shown) {
    let dir = plan.out.join("figures").join("vorticity");
    let result = std::fs::create_dir_all(&dir)
        .map_err(|e| e.to_string())
        .and_then(|_| crate::picture::render(&pc.dir, &[pc.steps]).map_err(|e| e.to_string()))
        .and_then(|files| {
            let to = dir.join(format!("{}.png", pc.case.id));
            std::fs::copy(&files[0], &to)
                .map(|_| ())
                .map_err(|e| format!("{}: {e}", to.display()))
        });
    if let Err(e) = result {
        shown.say(&format!(
            "study: case {}: no vorticity picture: {e}",
            pc.case.id
        ));
    }
}

/// The rows of every case as the study directory holds them.
pub fn collect_rows(plan: &Plan) -> Result<Vec<Row>, StudyError> {
    plan.cases
        .iter()
        .map(|pc| {
            Ok(Row {
                case: pc.case.clone(),
                state: state_on_disk(pc)?,
            })
        })
        .collect()
}

/// Writes results.csv, results.json and the figures; returns the rows.
pub fn write_results(plan: &Plan) -> Result<Vec<Row>, StudyError> {
    let rows = collect_rows(plan)?;
    std::fs::create_dir_all(&plan.out).map_err(|e| io(&plan.out, e))?;
    results::write(&plan.out, &plan.study, &rows)
        .map_err(|e| io(&plan.out.join("results.csv"), e))?;
    if !plan.study.figures.is_empty() {
        let dir = plan.out.join("figures");
        std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
        for f in &plan.study.figures {
            figures::write(&dir, &plan.study, f, &rows).map_err(StudyError::Output)?;
        }
    }
    Ok(rows)
}

fn case_index(plan: &Plan, id: &str) -> Result<usize, StudyError> {
    if let Ok(i) = id.parse::<usize>() {
        return if i < plan.cases.len() {
            Ok(i)
        } else {
            Err(bad(format!(
                "--case {i}: the study has cases 0..{}",
                plan.cases.len() - 1
            )))
        };
    }
    plan.cases
        .iter()
        .position(|c| c.case.id == id)
        .ok_or_else(|| bad(format!("--case {id}: no such case (see --list)")))
}

/// Shares the cores among `jobs` cases: each case's fluid gets cores / jobs rayon threads
/// (its slaves inherit the variable), unless the user set RAYON_NUM_THREADS.
fn share_cores(jobs: usize) {
    if std::env::var_os("RAYON_NUM_THREADS").is_some() {
        return;
    }
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    // Called before any thread of this process starts (see `main`).
    std::env::set_var("RAYON_NUM_THREADS", (cores / jobs).max(1).to_string());
}

/// Runs `coordinator study`; returns the exit code (0 all done, 1 a case failed or results
/// could not be written, 2 bad input, 130 interrupted).
pub fn main(args: StudyArgs) -> i32 {
    match execute(&args) {
        Ok(exit) => exit.code(),
        Err(e) => {
            eprintln!("coordinator: {e}");
            e.exit().code()
        }
    }
}

fn execute(args: &StudyArgs) -> Result<Exit, StudyError> {
    let plan = plan(args)?;
    if args.list {
        for (i, pc) in plan.cases.iter().enumerate() {
            println!("{i}\t{}\t{}", pc.case.id, pc.case.sets.join(" "));
        }
        return Ok(Exit::Done);
    }
    if let Base::Inline(text) = &plan.study.base {
        std::fs::create_dir_all(&plan.out).map_err(|e| io(&plan.out, e))?;
        let p = plan.out.join("base.toml");
        std::fs::write(&p, text).map_err(|e| io(&p, e))?;
    }
    if args.emit_slurm {
        let path = slurm::write(&plan, args)?;
        println!("{}", path.display());
        return Ok(Exit::Done);
    }
    if args.collect {
        let rows = write_results(&plan)?;
        print_counts(&plan, &rows);
        return Ok(Exit::Done);
    }
    let which: Vec<usize> = match &args.case {
        Some(id) => vec![case_index(&plan, id)?],
        None => (0..plan.cases.len()).collect(),
    };
    share_cores(args.jobs.min(which.len()).max(1));
    let stop = crate::cli::stop_on_signals().map_err(StudyError::Output)?;
    let report = run_cases(&plan, &which, args, &stop)?;
    for (id, e, dir) in &report.failed {
        eprintln!(
            "coordinator: study: case {id} failed: {e} (directory {})",
            dir.display()
        );
    }
    if args.case.is_none() {
        let rows = write_results(&plan)?;
        if !args.quiet {
            print_counts(&plan, &rows);
        }
    }
    if report.interrupted {
        eprintln!(
            "coordinator: study interrupted; continue with the same command ({} finished now, {} before)",
            report.finished, report.skipped
        );
        return Ok(Exit::Interrupted);
    }
    if !args.quiet {
        eprintln!(
            "coordinator: study: {} cases run now, {} were finished before, {} failed",
            report.finished,
            report.skipped,
            report.failed.len()
        );
    }
    Ok(if report.failed.is_empty() {
        Exit::Done
    } else {
        Exit::Failed
    })
}

fn print_counts(plan: &Plan, rows: &[Row]) {
    let count = |f: &dyn Fn(&CaseState) -> bool| rows.iter().filter(|r| f(&r.state)).count();
    eprintln!(
        "coordinator: study {}: {} cases: {} done, {} failed, {} pending; {}",
        plan.study.name,
        rows.len(),
        count(&|s| matches!(s, CaseState::Done(_))),
        count(&|s| matches!(s, CaseState::Failed(_))),
        count(&|s| matches!(s, CaseState::Pending)),
        plan.out.join("results.csv").display()
    );
}
