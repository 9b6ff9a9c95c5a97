//! One run from a validated spec to a published output directory: choose and start the
//! slaves (child processes over iceoryx2, or test doubles in threads), drive the master
//! loop, record, checkpoint on schedule or on SIGINT, and on any fault stop both slaves,
//! reap them and clean iceoryx2's dead-node resources before reporting.

use crate::checkpoint::{Checkpoint, CheckpointError};
use crate::launch::{LaunchPlan, Slaves};
use crate::master::{Master, MasterError};
use crate::progress::Progress;
use crate::record::live::LiveFiles;
use crate::record::outdir::OutputDir;
use crate::record::{self, Recorder};
use crate::settings::CoordinatorSpec;
use crate::supervise::SlaveCommand;
use crate::swimmer::col;
use crate::testing::{TestFluid, TestSolid};
use crate::transport::{IpcSession, SlaveLink, ThreadSlave};
use shared::exit::Classified;
use shared::slave::{Role, Slave, SlaveError, SlaveFactory};
use shared::Spec;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A run to execute.
pub struct RunRequest {
    /// The validated spec (what the slaves are sent).
    pub spec: Spec,
    /// The `[coordinator]` section.
    pub settings: CoordinatorSpec,
    /// Output directory (must not exist).
    pub out: PathBuf,
    /// Slaves and supervision.
    pub plan: LaunchPlan,
    /// Unique id in service names.
    pub run_id: String,
    /// Continue from this checkpoint.
    pub resume: Option<Checkpoint>,
    /// No progress output.
    pub quiet: bool,
}

/// How a run ended without error.
#[derive(Debug)]
pub enum Outcome {
    /// All steps done; results published in `dir`.
    Finished {
        /// The output directory.
        dir: PathBuf,
        /// The summary that was written.
        summary: serde_json::Value,
    },
    /// Stopped by SIGINT/SIGTERM after writing a checkpoint.
    Interrupted {
        /// The checkpoint.
        checkpoint: PathBuf,
        /// Steps done.
        step: u64,
    },
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// The request cannot be run as given.
    #[error("{0}")]
    BadInput(String),
    /// The coupled run failed.
    #[error(transparent)]
    Master(#[from] MasterError),
    /// Writing results or checkpoints failed.
    #[error("{0}")]
    Output(String),
    /// A checkpoint failed.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
}

impl Classified for AppError {
    fn is_bad_input(&self) -> bool {
        match self {
            AppError::BadInput(_) => true,
            AppError::Master(m) => m.is_bad_input(),
            _ => false,
        }
    }
}

/// The fluid steps a run of `spec` takes: `run.periods` × τ, rounded. The run loop, the
/// resume's length check, the memory check and the study's progress all count with it.
pub fn total_steps(spec: &Spec) -> u64 {
    (spec.run.periods * spec.actuation.period).round() as u64
}

fn launch_error(role: Role, phase: &'static str, source: SlaveError) -> AppError {
    AppError::Master(MasterError::Slave {
        role,
        phase,
        step: None,
        source,
    })
}

/// Runs `req` to the end, to an interruption (`stop` set) or to a fault.
pub fn execute(req: RunRequest, stop: &AtomicBool) -> Result<Outcome, AppError> {
    match req.plan.slaves.clone() {
        Slaves::InProcessTestDoubles => execute_in_process(
            &req,
            Box::new(|s: &Spec| Ok(TestFluid::new(s, Duration::ZERO))),
            Box::new(|s: &Spec| TestSolid::new(s, None, Duration::ZERO)),
            stop,
        ),
        Slaves::Processes { fluid, solid } => execute_processes(&req, &fluid, &solid, stop),
        Slaves::InProcessSolvers { solid } => {
            // Field snapshots go where the process transport puts them: DIR/fluid/.
            let field_dir = (req.spec.run.field_interval > 0)
                .then(|| OutputDir::new(&req.out).work.join(Role::Fluid.name()));
            let fluid = crate::solvers::fluid_factory(field_dir);
            match solid {
                crate::solvers::SolidModel::Plate => {
                    execute_in_process(&req, fluid, crate::solvers::plate_factory(), stop)
                }
                crate::solvers::SolidModel::Rigid(c) => {
                    execute_in_process(&req, fluid, crate::solvers::rigid_factory(c), stop)
                }
            }
        }
        Slaves::InProcess { fluid, solid } => Err(AppError::BadInput(format!(
            "the in-process models {fluid:?} and {solid:?} are built by the program that \
             embeds the coordinator: it calls app::execute_in_process"
        ))),
    }
}

/// The output directories of `req`, after checking that the run may write them.
fn prepare(req: &RunRequest) -> Result<OutputDir, AppError> {
    let out = OutputDir::new(&req.out);
    if out.target.exists() {
        return Err(AppError::BadInput(format!(
            "{}: already exists; choose another --out or remove it",
            out.target.display()
        )));
    }
    if req.resume.is_none() && out.work.exists() {
        return Err(AppError::BadInput(format!(
            "{} exists (an interrupted run?): continue it with `coordinator resume {}` or remove it",
            out.work.display(),
            out.target.display()
        )));
    }
    Ok(out)
}

/// Runs `req` with the models built by `fluid` and `solid`, each in a thread of this process
/// (the in-process transport; also the entry point for embedding the coordinator).
pub fn execute_in_process<F: Slave + 'static, S: Slave + 'static>(
    req: &RunRequest,
    fluid: SlaveFactory<F>,
    solid: SlaveFactory<S>,
    stop: &AtomicBool,
) -> Result<Outcome, AppError> {
    let out = prepare(req)?;
    let fluid = ThreadSlave::instantiate(Role::Fluid, &req.spec, fluid)
        .map_err(|e| launch_error(Role::Fluid, "instantiate", e))?;
    let solid = ThreadSlave::instantiate(Role::Solid, &req.spec, solid)
        .map_err(|e| launch_error(Role::Solid, "instantiate", e))?;
    let fresh_work = !out.work.exists();
    let mut master = Master::new(fluid, solid, req.spec.run.substeps);
    let result = drive(&mut master, req, &out, "in-process", stop);
    if result.is_err() {
        master.abort();
    }
    discard_unresumable(&out, fresh_work, &result);
    result
}

/// A failed fresh run leaves nothing, unless a checkpoint to resume from (then its work
/// directory keeps the checkpoints, the results up to the failure and the reason).
fn discard_unresumable(out: &OutputDir, fresh_work: bool, result: &Result<Outcome, AppError>) {
    if let Err(e) = result {
        if fresh_work && !out.has_checkpoint() {
            let _ = std::fs::remove_dir_all(&out.work);
        } else if out.work.exists() {
            shared::files::record_failure(&out.work, &e.to_string());
        }
    }
}

/// Runs `req` with `fluid` and `solid` as child processes over iceoryx2.
pub fn execute_processes(
    req: &RunRequest,
    fluid: &SlaveCommand,
    solid: &SlaveCommand,
    stop: &AtomicBool,
) -> Result<Outcome, AppError> {
    let out = prepare(req)?;
    let timeout = Duration::from_secs_f64(req.plan.timeout_s);
    let session = IpcSession::new(&req.run_id)
        .map_err(|e| AppError::Output(format!("cannot start iceoryx2: {e}")))?;
    let fresh_work = !out.work.exists();
    let dirs = if req.spec.run.field_interval > 0 {
        let dirs = [Role::Fluid, Role::Solid].map(|r| out.work.join(r.name()));
        for d in &dirs {
            std::fs::create_dir_all(d)
                .map_err(|e| AppError::Output(format!("{}: {e}", d.display())))?;
        }
        Some(dirs)
    } else {
        None
    };
    let dir = |k: usize| dirs.as_ref().map(|d| d[k].as_path());
    let result = (|| {
        let fluid = session
            .launch(Role::Fluid, fluid, &req.spec, timeout, dir(0))
            .map_err(|e| launch_error(Role::Fluid, "instantiate", e))?;
        let solid = session
            .launch(Role::Solid, solid, &req.spec, timeout, dir(1))
            .map_err(|e| launch_error(Role::Solid, "instantiate", e))?;
        let mut master = Master::new(fluid, solid, req.spec.run.substeps);
        let result = drive(&mut master, req, &out, "iceoryx2", stop);
        if result.is_err() {
            // Stop the survivor and reap both before anything is cleaned.
            master.abort();
        }
        result
    })();
    // Every child is reaped and every link dropped by now, so iceoryx2 sees the dead ones as
    // dead; the run's services are gone when this returns (or after 3 s, if another
    // process holds them half-removed).
    session.clean_up_run(Duration::from_secs(3));
    discard_unresumable(&out, fresh_work, &result);
    result
}

fn commands_json(plan: &LaunchPlan) -> serde_json::Value {
    match &plan.slaves {
        Slaves::Processes { fluid, solid } => serde_json::json!({
            "fluid": fluid.display(), "solid": solid.display()
        }),
        Slaves::InProcessTestDoubles => serde_json::json!({
            "fluid": "test double (coordinator::testing::TestFluid)",
            "solid": "test double (coordinator::testing::TestSolid)"
        }),
        Slaves::InProcess { fluid, solid } => serde_json::json!({
            "fluid": fluid, "solid": solid
        }),
        Slaves::InProcessSolvers { solid } => serde_json::json!({
            "fluid": "fluid::slave::FluidSlave (lattice Boltzmann), in-process",
            "solid": solid.describe(),
        }),
    }
}

/// When checkpoints are written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CheckpointPolicy {
    /// The default (no `--checkpoint-every`): at period ends, as often as costs at most
    /// [`AUTO_OVERHEAD`] of the wall time, and never so rarely that more than
    /// max(one period, [`MAX_LOSS`]) of work would be lost.
    Auto,
    /// Every this many fluid steps.
    Every(u64),
    /// None (`--checkpoint-every 0`); SIGINT/SIGTERM still write one.
    Off,
}

/// Largest share of the wall time the default policy spends writing checkpoints. 5 %: the
/// built-in default case's 175 MB checkpoint takes about 1 s per 33-s period on the 2-core
/// machine (3 %), so it is checkpointed every period; with 2 % it was every other one. The
/// seed's grid (1.1 GB, periods of a quarter of an hour) costs about 1 %.
pub const AUTO_OVERHEAD: f64 = 0.05;

/// Most wall time of work a kill may cost under the default policy (unless one period takes
/// longer: checkpoints are only written at period ends).
pub const MAX_LOSS: Duration = Duration::from_secs(600);

impl CheckpointPolicy {
    /// The policy of `--checkpoint-every` (periods; `None`: the default, 0: off) for a
    /// period of `period` fluid steps.
    pub fn from_periods(every: Option<f64>, period: f64) -> CheckpointPolicy {
        match every {
            None => CheckpointPolicy::Auto,
            Some(p) if p <= 0.0 => CheckpointPolicy::Off,
            Some(p) => CheckpointPolicy::Every(((p * period).round() as u64).max(1)),
        }
    }
}

/// The default policy's rule at a period end (see [`AutoSchedule::due`]): `last_cost` is
/// what writing the last checkpoint took (`None`: none written yet in this session), `since`
/// the wall time since it was written, `period_wall` what the period just ended took.
fn auto_due(last_cost: Option<Duration>, since: Duration, period_wall: Duration) -> bool {
    match last_cost {
        None => true,
        Some(cost) => {
            cost.as_secs_f64() <= AUTO_OVERHEAD * since.as_secs_f64()
                || since + period_wall > MAX_LOSS
        }
    }
}

/// The default policy's memory: when the last checkpoint was written and what it cost.
struct AutoSchedule {
    last_written: Instant,
    last_cost: Option<Duration>,
    last_period_end: Instant,
}

impl AutoSchedule {
    fn new() -> AutoSchedule {
        AutoSchedule {
            last_written: Instant::now(),
            last_cost: None,
            last_period_end: Instant::now(),
        }
    }

    /// At a period end: whether to write a checkpoint now. The first period end of a session
    /// always writes (that also measures the cost); later ones write when the cost is at most
    /// [`AUTO_OVERHEAD`] of the time since the last, or when waiting one more period would
    /// put more than [`MAX_LOSS`] at risk.
    fn due(&mut self) -> bool {
        let period_wall = self.last_period_end.elapsed();
        self.last_period_end = Instant::now();
        auto_due(self.last_cost, self.last_written.elapsed(), period_wall)
    }

    fn written(&mut self, started: Instant) {
        self.last_cost = Some(started.elapsed());
        self.last_written = Instant::now();
    }
}

fn drive<F: SlaveLink, S: SlaveLink>(
    master: &mut Master<F, S>,
    req: &RunRequest,
    out: &OutputDir,
    transport: &str,
    stop: &AtomicBool,
) -> Result<Outcome, AppError> {
    let wall = Instant::now();
    // Wall time of the sessions before this one, up to the checkpoint resumed from.
    let earlier_wall = req.resume.as_ref().map_or(0.0, |cp| cp.timing.wall_s);
    let spec = &req.spec;
    let period = spec.actuation.period;
    // The outer loop, stages L1–L6 of docs/ARCHITECTURE.md. L1: set up, or resume.
    let mesh = master.set_up()?.clone();
    master.set_force_average(req.settings.force_average);
    let mut recorder = match &req.resume {
        Some(cp) => {
            if cp.recorder.triangles != mesh.triangles {
                return Err(AppError::BadInput(
                    "the checkpoint was written for another mesh than the solid defines now".into(),
                ));
            }
            master.restore(&cp.master)?;
            master.set_timing(cp.timing);
            cp.recorder.clone()
        }
        None => Recorder::new(&mesh, period, spec.run.output_interval),
    };
    let output = |e: &dyn std::fmt::Display| AppError::Output(e.to_string());
    out.ensure_work()
        .map_err(|e| AppError::Output(format!("{}: {e}", out.work.display())))?;
    // The files on disk restart from what the checkpoint holds (a resumed run) or from the
    // initial frame, and grow with the run.
    let mut live = LiveFiles::create(&out.work, &recorder, spec).map_err(|e| output(&e))?;
    let total = total_steps(spec);
    let policy = CheckpointPolicy::from_periods(req.plan.checkpoint_every, period);
    let mut schedule = AutoSchedule::new();
    let mut progress = Progress::new(total, master.steps_done(), period, req.quiet);
    let save = |master: &mut Master<F, S>,
                recorder: &Recorder,
                live: &mut LiveFiles|
     -> Result<PathBuf, AppError> {
        let state = master.save()?;
        // The series on disk reaches at least as far as the checkpoint.
        live.sync().map_err(|e| output(&e))?;
        let cp = Checkpoint::new(
            spec.to_toml_string(),
            req.settings.clone(),
            req.plan.clone(),
            state,
            recorder.clone(),
            crate::master::Timing {
                wall_s: earlier_wall + wall.elapsed().as_secs_f64(),
                ..master.timing()
            },
        );
        Ok(crate::checkpoint::save_rotating(&cp, out)?)
    };
    let u0 = spec.swimmer.length / period;
    let period_steps = period.round().max(1.0) as u64;
    let follows = req.settings.follows(spec);
    let start_x = recorder.geometry.centroid(&mesh.initial)[0];
    // Lab-frame centroid x after `steps` steps (0: the mesh as set up, in the lab frame).
    let lab_x = |rec: &Recorder, steps: u64| match steps {
        0 => start_x,
        s => {
            let r = &rec.rows[s as usize - 1].values;
            r[col::CM_X] + r[col::FRAME_X]
        }
    };
    while master.steps_done() < total {
        if stop.load(Ordering::SeqCst) {
            let path = save(master, &recorder, &mut live)?;
            let step = master.steps_done();
            progress.finish();
            master.terminate()?;
            return Ok(Outcome::Interrupted {
                checkpoint: path,
                step,
            });
        }
        // L2: one coupled step (stages 1–5).
        master.step()?;
        let done = master.steps_done();
        // L3: record.
        recorder.record(
            done,
            master.surface(),
            master.fluid_output(),
            master.solid_output(),
            &master.frame(),
        );
        live.append(&recorder, spec).map_err(|e| output(&e))?;
        // U over the last period in the lab frame (the far field measured now, in the grid
        // frame, plus the frame's velocity).
        let u = if done >= period_steps {
            let last = &recorder.rows[done as usize - 1].values;
            let far = last[col::FAR_X] + last[col::FRAME_VX];
            -((lab_x(&recorder, done) - lab_x(&recorder, done - period_steps))
                / period_steps as f64
                - far)
                / u0
        } else {
            f64::NAN
        };
        // L4: follow the swimmer at period ends.
        if follows && done < total && crate::follow::is_shift_step(done, period_steps) {
            let grid_x = recorder.rows[done as usize - 1].values[col::CM_X];
            let dv = crate::follow::frame_shift(
                lab_x(&recorder, done),
                lab_x(&recorder, done - period_steps),
                period_steps,
                grid_x,
                start_x,
                master.frame().velocity[0],
                req.settings.recentre_periods,
            );
            master.shift_frame([dv, 0.0, 0.0])?;
        }
        progress.update(done, u, master.timing().fluid_mlups());
        // L5: checkpoint on schedule (and above, on SIGINT).
        let due = done < total
            && match policy {
                CheckpointPolicy::Every(k) => done.is_multiple_of(k),
                CheckpointPolicy::Auto => done.is_multiple_of(period_steps) && schedule.due(),
                CheckpointPolicy::Off => false,
            };
        if due {
            let started = Instant::now();
            save(master, &recorder, &mut live)?;
            schedule.written(started);
        }
    }
    // L6: end both slaves, write the summary, publish the output directory.
    progress.finish();
    master.terminate()?;
    let timing = master.timing();
    let summary = record::summary::build(
        spec,
        &req.settings,
        &recorder,
        &timing,
        earlier_wall + wall.elapsed().as_secs_f64(),
        transport,
        commands_json(&req.plan),
    );
    live.finish().map_err(|e| output(&e))?;
    let summary_path = out.work.join("summary.json");
    let text = serde_json::to_string_pretty(&summary)
        .map_err(|e| AppError::Output(format!("{}: {e}", summary_path.display())))?;
    shared::files::write_atomic(&summary_path, (text + "\n").as_bytes()).map_err(|e| output(&e))?;
    out.publish().map_err(|e| {
        AppError::Output(format!(
            "{} -> {}: {e}",
            out.work.display(),
            out.target.display()
        ))
    })?;
    Ok(Outcome::Finished {
        dir: out.target.clone(),
        summary,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(out: PathBuf, slaves: Slaves) -> RunRequest {
        RunRequest {
            spec: Spec::from_overrides(&[
                "actuation.period=20".into(),
                "run.periods=1".into(),
                crate::testing::TEST_RIGIDITY.into(),
                crate::testing::TEST_VISCOSITY.into(),
            ])
            .unwrap(),
            settings: CoordinatorSpec::default(),
            out,
            plan: LaunchPlan {
                slaves,
                timeout_s: 5.0,
                checkpoint_every: None,
            },
            run_id: "unit".into(),
            resume: None,
            quiet: true,
        }
    }

    /// An embedding program passes its own models; the run publishes the three files and
    /// names the models in the summary.
    #[test]
    fn embedded_models_run_in_process() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let slaves = Slaves::InProcess {
            fluid: "drag".into(),
            solid: "net".into(),
        };
        let req = request(out.clone(), slaves.clone());
        let stop = AtomicBool::new(false);
        let outcome = execute_in_process(
            &req,
            Box::new(|s: &Spec| Ok(TestFluid::new(s, Duration::ZERO))),
            Box::new(|s: &Spec| TestSolid::new(s, None, Duration::ZERO)),
            &stop,
        )
        .unwrap();
        let Outcome::Finished { dir: d, summary } = outcome else {
            panic!("not finished")
        };
        assert_eq!(d, out);
        assert_eq!(summary["slaves"]["solid"], "net");
        assert_eq!(summary["steps"], 20);
        for f in ["timeseries.csv", "recording.mcap", "summary.json"] {
            assert!(out.join(f).exists(), "{f}");
        }
        // The same request through `execute` cannot build the models itself.
        let again = request(dir.path().join("other"), slaves);
        let err = execute(again, &stop).unwrap_err();
        assert_eq!(err.exit(), shared::exit::Exit::BadInput, "{err}");
        // And an existing output directory is refused before anything starts.
        let err = execute_in_process(
            &req,
            Box::new(|s: &Spec| Ok(TestFluid::new(s, Duration::ZERO))),
            Box::new(|s: &Spec| TestSolid::new(s, None, Duration::ZERO)),
            &stop,
        )
        .unwrap_err();
        assert!(err.to_string().contains("already exists"), "{err}");
    }

    /// `--checkpoint-every` maps onto the policies; the default writes at the first period end,
    /// then whenever that costs ≤ 5 % of the time since the last, and in any case before more
    /// than 10 minutes would be at risk.
    #[test]
    fn checkpoint_schedule() {
        use CheckpointPolicy::*;
        assert_eq!(CheckpointPolicy::from_periods(None, 40.0), Auto);
        assert_eq!(CheckpointPolicy::from_periods(Some(0.0), 40.0), Off);
        assert_eq!(CheckpointPolicy::from_periods(Some(0.25), 40.0), Every(10));
        assert_eq!(CheckpointPolicy::from_periods(Some(1e-9), 40.0), Every(1));
        let s = Duration::from_secs;
        // Cheap (3 s per 60 s of run): every period.
        assert!(auto_due(None, s(0), s(60)));
        assert!(auto_due(Some(s(3)), s(60), s(60)));
        // Expensive (30 s, periods of a minute): waits while the next period end keeps the
        // loss within 10 minutes...
        assert!(!auto_due(Some(s(30)), s(60), s(60)));
        assert!(!auto_due(Some(s(30)), s(540), s(60)));
        // ...and writes when it would not.
        assert!(auto_due(Some(s(30)), s(541), s(60)));
        // Periods longer than 10 minutes: every period, whatever the cost.
        assert!(auto_due(Some(s(120)), s(900), s(900)));
    }

    /// A stop request before the first step checkpoints at step 0 and publishes nothing.
    #[test]
    fn a_stop_request_checkpoints() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let req = request(out.clone(), Slaves::InProcessTestDoubles);
        let stop = AtomicBool::new(true);
        match execute(req, &stop).unwrap() {
            Outcome::Interrupted { checkpoint, step } => {
                assert_eq!(step, 0);
                assert!(checkpoint.exists());
            }
            other => panic!("{other:?}"),
        }
        assert!(!out.exists());
    }
}
