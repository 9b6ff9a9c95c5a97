//! The master algorithm (docs/method.md §4), over any two [`SlaveLink`]s. The numbers are
//! the stages of docs/ARCHITECTURE.md, which follows one coupled step into the slaves:
//!
//! - L1, set-up ([`Master::set_up`]): the solid defines the surface mesh and its substep
//!   count, which must equal the spec's `run.substeps` (8 by default) or the solid is refused;
//!   the fluid receives the mesh;
//! - one coupled step n ([`Master::step`]), stage L2:
//!   1. the fluid takes the surface state S_n;
//!   2. (the fluid steps, in its own process);
//!   3. it returns nodal forces F_n;
//!   4. the solid takes F_n (or ½ (F_n + F_{n−1}) with [`Master::set_force_average`]), must
//!      report exactly `substeps` substeps, and returns S_{n+1};
//!   5. the master keeps S_{n+1} and advances the frame's displacement;
//! - L4, between steps, on request ([`Master::shift_frame`]): both slaves and the surface
//!   state the master holds move into a frame moving at +dv (velocities v − dv, positions
//!   kept), and the master accumulates the frame's velocity V = Σ dv and displacement X = Σ V
//!   per step relative to the run's initial (lab) frame.
//!
//! The master owns its buffers, so a step allocates nothing; it times each call and splits
//! the round trip into the model's own compute time and transport.

use crate::transport::SlaveLink;
use serde::{Deserialize, Serialize};
use shared::exit::Classified;
use shared::slave::{Role, SlaveError, StepInput, StepOutput, SurfaceMesh};
use std::time::{Duration, Instant};

/// Why the coupled run stopped.
#[derive(Debug, thiserror::Error)]
pub enum MasterError {
    /// The solid does not honour the configured subcycling.
    #[error("the solid reports {reported} substeps per fluid step{at}, but run.substeps = {configured}: refused", at = .step.map(|s| format!(" at step {s}")).unwrap_or_default())]
    Substeps {
        /// What the solid said.
        reported: u32,
        /// What the spec asks for.
        configured: u32,
        /// The step, if it happened while stepping.
        step: Option<u64>,
    },
    /// A slave failed or could not be reached.
    #[error("{role} failed during {phase}{at}: {source}", at = .step.map(|s| format!(" at step {s}")).unwrap_or_default())]
    Slave {
        /// Which side.
        role: Role,
        /// Which lifecycle call.
        phase: &'static str,
        /// The step, if stepping.
        step: Option<u64>,
        /// What the slave or transport said.
        source: SlaveError,
    },
    /// The fluid returned something else than a set-up acknowledgement.
    #[error("the fluid defined a mesh at set-up; only the solid may")]
    FluidMesh,
    /// The solid defined no mesh.
    #[error("the solid defined no mesh at set-up")]
    NoMesh,
}

impl Classified for MasterError {
    /// The user's input (spec, model, command) rather than a fault while running.
    fn is_bad_input(&self) -> bool {
        match self {
            MasterError::Substeps { .. } | MasterError::FluidMesh | MasterError::NoMesh => true,
            MasterError::Slave { source, .. } => matches!(
                source,
                SlaveError::Spec(_)
                    | SlaveError::BadInput(_)
                    | SlaveError::BadSetUp(_)
                    | SlaveError::Version { .. }
            ),
        }
    }
}

/// Seconds spent per side, accumulated over the steps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// The fluid's own compute time.
    pub fluid_s: f64,
    /// The solid's own compute time.
    pub solid_s: f64,
    /// Round trips minus compute: moving data between the master and the slaves.
    pub transport_s: f64,
    /// Steps timed.
    pub steps: u64,
    /// Node updates the fluid reported (its diagnostics slot `FLUID_NODE_UPDATES`), summed:
    /// the fluid's MLUPS is this over `fluid_s` / 10⁶.
    #[serde(default)]
    pub fluid_node_updates: f64,
    /// Wall time of the earlier sessions of a resumed run, up to the checkpoint it resumed
    /// from (kept by the coordinator's loop, not by the master; 0 in a fresh run).
    #[serde(default)]
    pub wall_s: f64,
}

impl Timing {
    /// The fluid's speed in million node updates per second of its own compute time (NaN
    /// before any is timed).
    pub fn fluid_mlups(&self) -> f64 {
        if self.fluid_s > 0.0 {
            self.fluid_node_updates / self.fluid_s / 1e6
        } else {
            f64::NAN
        }
    }

    fn add(&mut self, role: Role, round_trip: Duration, compute: Duration) {
        let compute = compute.min(round_trip);
        match role {
            Role::Fluid => self.fluid_s += compute.as_secs_f64(),
            Role::Solid => self.solid_s += compute.as_secs_f64(),
        }
        self.transport_s += (round_trip - compute).as_secs_f64();
    }
}

/// A coupled fluid–solid pair and the state the master keeps between steps.
pub struct Master<F: SlaveLink, S: SlaveLink> {
    fluid: F,
    solid: S,
    substeps: u32,
    mesh: Option<SurfaceMesh>,
    surface: Vec<f64>,
    fluid_out: StepOutput,
    solid_out: StepOutput,
    /// With force averaging: F_{n−1} and the forces handed to the solid.
    average: bool,
    previous: Vec<f64>,
    to_solid: Vec<f64>,
    step: u64,
    timing: Timing,
    frame: GridFrame,
}

/// The grid frame relative to the run's initial frame (lab frame), fine units.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct GridFrame {
    /// V = Σ dv: the grid frame's velocity (per step).
    pub velocity: [f64; 3],
    /// X = Σ over steps of V: how far the grid frame has moved.
    pub displacement: [f64; 3],
}

/// What the master must store to continue a run bit for bit.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MasterState {
    /// The next step to compute.
    pub step: u64,
    /// The surface state S_step.
    pub surface: Vec<f64>,
    /// The fluid's state blob.
    #[serde(with = "crate::blob")]
    pub fluid: Vec<u8>,
    /// The solid's state blob.
    #[serde(with = "crate::blob")]
    pub solid: Vec<u8>,
    /// The grid frame.
    pub frame: GridFrame,
    /// With force averaging: the nodal forces F_{step−1} (empty before the first step).
    pub previous_forces: Vec<f64>,
}

impl<F: SlaveLink, S: SlaveLink> Master<F, S> {
    /// Takes two instantiated slaves; call [`Master::set_up`] next.
    pub fn new(fluid: F, solid: S, substeps: u32) -> Master<F, S> {
        Master {
            fluid,
            solid,
            substeps,
            mesh: None,
            surface: Vec::new(),
            fluid_out: StepOutput::zeros(0),
            solid_out: StepOutput::zeros(0),
            average: false,
            previous: Vec::new(),
            to_solid: Vec::new(),
            step: 0,
            timing: Timing::default(),
            frame: GridFrame::default(),
        }
    }

    /// Set-up exchange (stage 1 of the module doc).
    pub fn set_up(&mut self) -> Result<&SurfaceMesh, MasterError> {
        let reply = self
            .solid
            .set_up(None)
            .map_err(|source| MasterError::Slave {
                role: Role::Solid,
                phase: "set-up",
                step: None,
                source,
            })?;
        if reply.substeps != self.substeps {
            return Err(MasterError::Substeps {
                reported: reply.substeps,
                configured: self.substeps,
                step: None,
            });
        }
        let mesh = reply.mesh.ok_or(MasterError::NoMesh)?;
        mesh.check().map_err(|source| MasterError::Slave {
            role: Role::Solid,
            phase: "set-up",
            step: None,
            source,
        })?;
        let fluid_reply = self
            .fluid
            .set_up(Some(&mesh))
            .map_err(|source| MasterError::Slave {
                role: Role::Fluid,
                phase: "set-up",
                step: None,
                source,
            })?;
        if fluid_reply.mesh.is_some() {
            return Err(MasterError::FluidMesh);
        }
        let n = mesh.node_count();
        self.surface = mesh.initial.clone();
        self.fluid_out = StepOutput::zeros(3 * n);
        self.solid_out = StepOutput::zeros(6 * n);
        self.to_solid = vec![0.0; 3 * n];
        Ok(self.mesh.insert(mesh))
    }

    /// One coupled step (stages 1–5 of the module doc and docs/ARCHITECTURE.md); afterwards [`Master::surface`],
    /// [`Master::fluid_output`] and [`Master::solid_output`] describe it.
    pub fn step(&mut self) -> Result<(), MasterError> {
        let step = self.step;
        let time = step as f64;
        let started = Instant::now();
        self.fluid
            .do_step(
                StepInput {
                    step,
                    time,
                    data: &self.surface,
                },
                &mut self.fluid_out,
            )
            .map_err(|source| MasterError::Slave {
                role: Role::Fluid,
                phase: "do-step",
                step: Some(step),
                source,
            })?;
        let fluid_done = Instant::now();
        self.timing
            .add(Role::Fluid, fluid_done - started, self.fluid.last_compute());
        if self.average {
            // ½ (F_n + F_{n−1}), F_{−1} = F_0: the exchange's odd–even mode has no weight.
            if self.previous.len() != self.fluid_out.data.len() {
                self.previous.clone_from(&self.fluid_out.data);
            }
            for ((s, f), p) in self
                .to_solid
                .iter_mut()
                .zip(&self.fluid_out.data)
                .zip(&mut self.previous)
            {
                *s = 0.5 * (f + *p);
                *p = *f;
            }
        }
        self.solid
            .do_step(
                StepInput {
                    step,
                    time,
                    data: if self.average {
                        &self.to_solid
                    } else {
                        &self.fluid_out.data
                    },
                },
                &mut self.solid_out,
            )
            .map_err(|source| MasterError::Slave {
                role: Role::Solid,
                phase: "do-step",
                step: Some(step),
                source,
            })?;
        self.timing
            .add(Role::Solid, fluid_done.elapsed(), self.solid.last_compute());
        if self.solid_out.substeps != self.substeps {
            return Err(MasterError::Substeps {
                reported: self.solid_out.substeps,
                configured: self.substeps,
                step: Some(step),
            });
        }
        std::mem::swap(&mut self.surface, &mut self.solid_out.data);
        for a in 0..3 {
            self.frame.displacement[a] += self.frame.velocity[a];
        }
        self.step += 1;
        self.timing.steps += 1;
        self.timing.fluid_node_updates += self
            .fluid_out
            .diagnostics
            .get(shared::protocol::diag::FLUID_NODE_UPDATES)
            .copied()
            .unwrap_or(0.0);
        Ok(())
    }

    /// Hands the solid ½ (F_n + F_{n−1}) instead of F_n (`coordinator.force_average`): a
    /// two-step average of the nodal forces, which removes the odd–even (Nyquist) mode of the
    /// explicit exchange that grows on light, lightly damped plates (docs/STUDIES.md) at the
    /// cost of delaying the force by half a fluid step. The recorded forces stay F_n.
    pub fn set_force_average(&mut self, on: bool) {
        self.average = on;
    }

    /// Stage 4 of the module doc: the fluid, then the solid, then the surface the master
    /// holds move into the frame moving at +`dv` relative to the current grid frame.
    pub fn shift_frame(&mut self, dv: [f64; 3]) -> Result<(), MasterError> {
        let step = self.step;
        let fail = |role, source| MasterError::Slave {
            role,
            phase: "shift-frame",
            step: Some(step),
            source,
        };
        let started = Instant::now();
        self.fluid
            .shift_frame(step, dv)
            .map_err(|e| fail(Role::Fluid, e))?;
        let fluid_done = Instant::now();
        self.timing
            .add(Role::Fluid, fluid_done - started, self.fluid.last_compute());
        self.solid
            .shift_frame(step, dv)
            .map_err(|e| fail(Role::Solid, e))?;
        self.timing
            .add(Role::Solid, fluid_done.elapsed(), self.solid.last_compute());
        for node in self.surface.chunks_exact_mut(6) {
            for (v, d) in node[3..].iter_mut().zip(dv) {
                *v -= d;
            }
        }
        for (v, d) in self.frame.velocity.iter_mut().zip(dv) {
            *v += d;
        }
        Ok(())
    }

    /// The grid frame relative to the run's initial frame.
    pub fn frame(&self) -> GridFrame {
        self.frame
    }

    /// Steps completed so far (the index of the next step).
    pub fn steps_done(&self) -> u64 {
        self.step
    }

    /// The current surface state S_n (6 values per node).
    pub fn surface(&self) -> &[f64] {
        &self.surface
    }

    /// The mesh from set-up.
    pub fn mesh(&self) -> Option<&SurfaceMesh> {
        self.mesh.as_ref()
    }

    /// The fluid's output of the last step (nodal forces and diagnostics).
    pub fn fluid_output(&self) -> &StepOutput {
        &self.fluid_out
    }

    /// The solid's output of the last step; its `data` now holds the previous surface.
    pub fn solid_output(&self) -> &StepOutput {
        &self.solid_out
    }

    /// Time spent so far.
    pub fn timing(&self) -> Timing {
        self.timing
    }

    /// Sets the accumulated timing (after resuming).
    pub fn set_timing(&mut self, timing: Timing) {
        self.timing = timing;
    }

    /// Reads both slaves' states (for a checkpoint).
    pub fn save(&mut self) -> Result<MasterState, MasterError> {
        let fluid = self
            .fluid
            .get_state()
            .map_err(|source| MasterError::Slave {
                role: Role::Fluid,
                phase: "get-state",
                step: Some(self.step),
                source,
            })?;
        let solid = self
            .solid
            .get_state()
            .map_err(|source| MasterError::Slave {
                role: Role::Solid,
                phase: "get-state",
                step: Some(self.step),
                source,
            })?;
        Ok(MasterState {
            step: self.step,
            surface: self.surface.clone(),
            fluid,
            solid,
            frame: self.frame,
            previous_forces: self.previous.clone(),
        })
    }

    /// Restores a state from [`Master::save`] after [`Master::set_up`].
    pub fn restore(&mut self, state: &MasterState) -> Result<(), MasterError> {
        if state.surface.len() != self.surface.len() {
            return Err(MasterError::Slave {
                role: Role::Solid,
                phase: "set-state",
                step: Some(state.step),
                source: SlaveError::State(format!(
                    "the checkpoint holds {} surface values, the mesh has {}",
                    state.surface.len(),
                    self.surface.len()
                )),
            });
        }
        self.fluid
            .set_state(&state.fluid)
            .map_err(|source| MasterError::Slave {
                role: Role::Fluid,
                phase: "set-state",
                step: Some(state.step),
                source,
            })?;
        self.solid
            .set_state(&state.solid)
            .map_err(|source| MasterError::Slave {
                role: Role::Solid,
                phase: "set-state",
                step: Some(state.step),
                source,
            })?;
        self.surface.copy_from_slice(&state.surface);
        self.step = state.step;
        self.frame = state.frame;
        self.previous.clone_from(&state.previous_forces);
        Ok(())
    }

    /// Ends both slaves through the lifecycle (solid first, then fluid).
    pub fn terminate(&mut self) -> Result<(), MasterError> {
        let solid = self.solid.terminate();
        let fluid = self.fluid.terminate();
        solid.map_err(|source| MasterError::Slave {
            role: Role::Solid,
            phase: "terminate",
            step: None,
            source,
        })?;
        fluid.map_err(|source| MasterError::Slave {
            role: Role::Fluid,
            phase: "terminate",
            step: None,
            source,
        })
    }

    /// Stops both slaves at once (after a fault).
    pub fn abort(&mut self) {
        self.solid.abort();
        self.fluid.abort();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{TestFluid, TestSolid, TEST_RIGIDITY, TEST_VISCOSITY};
    use crate::transport::{Direct, ThreadSlave};
    use shared::slave::{SetUpReply, Slave};
    use shared::Spec;

    fn spec() -> Spec {
        Spec::from_overrides(&[
            "actuation.period=40".into(),
            "run.periods=1".into(),
            TEST_RIGIDITY.into(),
            TEST_VISCOSITY.into(),
        ])
        .unwrap()
    }

    fn direct(spec: &Spec, substeps: Option<u32>) -> Master<Direct<TestFluid>, Direct<TestSolid>> {
        Master::new(
            Direct::new(TestFluid::new(spec, Duration::ZERO)),
            Direct::new(TestSolid::new(spec, substeps, Duration::ZERO).unwrap()),
            spec.run.substeps,
        )
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn a_failed_step_is_named_once() {
        let err = MasterError::Slave {
            role: Role::Fluid,
            phase: "do-step",
            step: Some(2549),
            source: SlaveError::Numerical {
                step: 2549,
                message: "fluid unstable at step 2550, level fine".into(),
            },
        };
        assert_eq!(
            err.to_string(),
            "fluid failed during do-step at step 2549: fluid unstable at step 2550, level fine"
        );
    }

    #[test]
    fn a_solid_with_another_substep_count_is_refused_at_set_up() {
        let spec = spec();
        let mut m = direct(&spec, Some(4));
        let err = m.set_up().unwrap_err();
        assert!(err.is_bad_input());
        assert_eq!(
            err.to_string(),
            "the solid reports 4 substeps per fluid step, but run.substeps = 8: refused"
        );
    }

    /// A solid that promises 8 substeps at set-up and takes 7 in step 3.
    struct Cheat(TestSolid);

    impl Slave for Cheat {
        fn role(&self) -> Role {
            Role::Solid
        }
        fn set_up(&mut self, mesh: Option<&SurfaceMesh>) -> Result<SetUpReply, SlaveError> {
            self.0.set_up(mesh)
        }
        fn do_step(
            &mut self,
            input: StepInput<'_>,
            output: &mut StepOutput,
        ) -> Result<(), SlaveError> {
            self.0.do_step(input, output)?;
            if input.step == 3 {
                output.substeps = 7;
            }
            Ok(())
        }
        fn get_state(&mut self) -> Result<Vec<u8>, SlaveError> {
            self.0.get_state()
        }
        fn set_state(&mut self, state: &[u8]) -> Result<(), SlaveError> {
            self.0.set_state(state)
        }
        fn terminate(&mut self) -> Result<(), SlaveError> {
            self.0.terminate()
        }
    }

    #[test]
    fn a_solid_that_skips_a_substep_is_refused_at_that_step() {
        let spec = spec();
        let mut m = Master::new(
            Direct::new(TestFluid::new(&spec, Duration::ZERO)),
            Direct::new(Cheat(TestSolid::new(&spec, None, Duration::ZERO).unwrap())),
            8,
        );
        m.set_up().unwrap();
        for _ in 0..3 {
            m.step().unwrap();
        }
        let err = m.step().unwrap_err();
        assert!(
            matches!(
                err,
                MasterError::Substeps {
                    reported: 7,
                    configured: 8,
                    step: Some(3)
                }
            ),
            "{err}"
        );
    }

    /// Contract: the thread transport gives the bit-identical trajectory of direct calls.
    #[test]
    fn threads_equal_direct_calls_bit_for_bit() {
        let spec = spec();
        let mut a = direct(&spec, None);
        let mut b = Master::new(
            ThreadSlave::instantiate(
                Role::Fluid,
                &spec,
                Box::new(|s: &Spec| Ok(TestFluid::new(s, Duration::ZERO))),
            )
            .unwrap(),
            ThreadSlave::instantiate(
                Role::Solid,
                &spec,
                Box::new(|s: &Spec| TestSolid::new(s, None, Duration::ZERO)),
            )
            .unwrap(),
            8,
        );
        a.set_up().unwrap();
        b.set_up().unwrap();
        for _ in 0..50 {
            a.step().unwrap();
            b.step().unwrap();
        }
        assert_eq!(bits(a.surface()), bits(b.surface()));
        assert_eq!(bits(&a.fluid_output().data), bits(&b.fluid_output().data));
        a.terminate().unwrap();
        b.terminate().unwrap();
        assert_eq!(b.timing().steps, 50);
    }

    /// Contract: save, then restore into a fresh pair, continues bit for bit.
    #[test]
    fn restored_run_continues_bit_for_bit() {
        let spec = spec();
        let mut a = direct(&spec, None);
        a.set_up().unwrap();
        for _ in 0..30 {
            a.step().unwrap();
        }
        let saved = a.save().unwrap();
        for _ in 0..20 {
            a.step().unwrap();
        }
        let mut b = direct(&spec, None);
        b.set_up().unwrap();
        b.restore(&saved).unwrap();
        assert_eq!(b.steps_done(), 30);
        for _ in 0..20 {
            b.step().unwrap();
        }
        assert_eq!(bits(a.surface()), bits(b.surface()));
        assert_eq!(
            bits(&a.fluid_output().diagnostics),
            bits(&b.fluid_output().diagnostics)
        );
    }

    /// A solid that keeps a copy of the forces it is handed.
    struct Spy(TestSolid, std::rc::Rc<std::cell::RefCell<Vec<Vec<f64>>>>);

    impl Slave for Spy {
        fn role(&self) -> Role {
            Role::Solid
        }
        fn set_up(&mut self, mesh: Option<&SurfaceMesh>) -> Result<SetUpReply, SlaveError> {
            self.0.set_up(mesh)
        }
        fn do_step(
            &mut self,
            input: StepInput<'_>,
            output: &mut StepOutput,
        ) -> Result<(), SlaveError> {
            self.1.borrow_mut().push(input.data.to_vec());
            self.0.do_step(input, output)
        }
        fn get_state(&mut self) -> Result<Vec<u8>, SlaveError> {
            self.0.get_state()
        }
        fn set_state(&mut self, state: &[u8]) -> Result<(), SlaveError> {
            self.0.set_state(state)
        }
        fn terminate(&mut self) -> Result<(), SlaveError> {
            self.0.terminate()
        }
    }

    /// With force averaging the solid gets ½ (F_n + F_{n−1}) (F_0 at the first step) of the
    /// fluid's forces, the recorded forces stay F_n, and a restored run continues bit for bit.
    #[test]
    fn force_average_hands_the_solid_the_two_step_mean() {
        let spec = spec();
        let seen = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
        let averaged = |seen: &std::rc::Rc<_>| {
            let mut m = Master::new(
                Direct::new(TestFluid::new(&spec, Duration::ZERO)),
                Direct::new(Spy(
                    TestSolid::new(&spec, None, Duration::ZERO).unwrap(),
                    std::rc::Rc::clone(seen),
                )),
                8,
            );
            m.set_force_average(true);
            m.set_up().unwrap();
            m
        };
        let mut a = averaged(&seen);
        let mut fluid = Vec::new();
        for _ in 0..30 {
            a.step().unwrap();
            fluid.push(a.fluid_output().data.clone());
        }
        let seen_now = seen.borrow().clone();
        assert_eq!(bits(&seen_now[0]), bits(&fluid[0]));
        for n in 1..30 {
            let mean: Vec<f64> = fluid[n]
                .iter()
                .zip(&fluid[n - 1])
                .map(|(f, p)| 0.5 * (f + p))
                .collect();
            assert_eq!(bits(&seen_now[n]), bits(&mean), "step {n}");
        }
        assert!(
            fluid[29] != fluid[28],
            "the forces change from step to step"
        );
        let saved = a.save().unwrap();
        for _ in 0..20 {
            a.step().unwrap();
        }
        let mut b = averaged(&std::rc::Rc::new(std::cell::RefCell::new(Vec::new())));
        b.restore(&saved).unwrap();
        for _ in 0..20 {
            b.step().unwrap();
        }
        assert_eq!(bits(a.surface()), bits(b.surface()));
    }

    #[test]
    fn a_state_of_another_size_is_refused() {
        let spec = spec();
        let mut a = direct(&spec, None);
        a.set_up().unwrap();
        let mut saved = a.save().unwrap();
        saved.surface.pop();
        let err = a.restore(&saved).unwrap_err().to_string();
        assert!(err.contains("surface values"), "{err}");
    }
}
