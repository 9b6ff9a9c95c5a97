//! The test-double fluid (see the module doc of `testing`): linear drag relative to the
//! free stream, and the reaction booked as fluid momentum. Not a flow solver.

use serde::{Deserialize, Serialize};
use shared::protocol::diag;
use shared::slave::{Role, SetUpReply, Slave, SlaveError, StepInput, StepOutput, SurfaceMesh};
use shared::Spec;
use std::time::Duration;

/// Drag per node: c = DRAG_PER_VISCOSITY · μ (lattice units).
const DRAG_PER_VISCOSITY: f64 = 100.0;

/// Linear drag standing in for the fluid.
pub struct TestFluid {
    drag: f64,
    free_stream: [f64; 3],
    node_count: usize,
    state: DragState,
    delay: Duration,
}

#[derive(Serialize, Deserialize)]
struct DragState {
    momentum: [f64; 3],
    steps: u64,
    /// Σ dv of the frame shifts: the free stream is `free_stream − frame` in the grid frame.
    frame: [f64; 3],
}

impl TestFluid {
    /// Drag from `[fluid] viscosity`, free stream from `[fluid] free_stream`; `delay` is slept
    /// per step so fault tests can catch it mid-run.
    pub fn new(spec: &Spec, delay: Duration) -> TestFluid {
        TestFluid {
            drag: DRAG_PER_VISCOSITY * spec.fluid.viscosity,
            free_stream: spec.fluid.free_stream,
            node_count: 0,
            state: DragState {
                momentum: [0.0; 3],
                steps: 0,
                frame: [0.0; 3],
            },
            delay,
        }
    }
}

impl Slave for TestFluid {
    fn role(&self) -> Role {
        Role::Fluid
    }

    fn set_up(&mut self, mesh: Option<&SurfaceMesh>) -> Result<SetUpReply, SlaveError> {
        let mesh =
            mesh.ok_or_else(|| SlaveError::BadSetUp("the fluid needs the solid's mesh".into()))?;
        mesh.check()?;
        self.node_count = mesh.node_count();
        Ok(SetUpReply {
            mesh: None,
            substeps: 0,
        })
    }

    fn do_step(&mut self, input: StepInput<'_>, output: &mut StepOutput) -> Result<(), SlaveError> {
        let n = self.node_count;
        if input.data.len() != 6 * n {
            return Err(SlaveError::Length {
                what: "surface state",
                expected: 6 * n,
                got: input.data.len(),
            });
        }
        if !self.delay.is_zero() {
            std::thread::sleep(self.delay);
        }
        let stream: [f64; 3] = [0, 1, 2].map(|c| self.free_stream[c] - self.state.frame[c]);
        let mut max_speed: f64 = 0.0;
        for node in 0..n {
            let mut speed2 = 0.0;
            for (c, s) in stream.iter().enumerate() {
                let rel = input.data[6 * node + 3 + c] - s;
                let f = -self.drag * rel;
                output.data[3 * node + c] = f;
                self.state.momentum[c] -= f;
                speed2 += rel * rel;
            }
            max_speed = max_speed.max(speed2.sqrt());
        }
        self.state.steps += 1;
        output.substeps = 0;
        output.diagnostics = [0.0; shared::protocol::DIAGNOSTIC_SLOTS];
        output.diagnostics[diag::FLUID_MOMENTUM_X..diag::FLUID_MOMENTUM_X + 3]
            .copy_from_slice(&self.state.momentum);
        output.diagnostics[diag::FLUID_FAR_FIELD_X..diag::FLUID_FAR_FIELD_X + 3]
            .copy_from_slice(&stream);
        output.diagnostics[diag::FLUID_MAX_MACH] = max_speed * 3f64.sqrt();
        Ok(())
    }

    fn get_state(&mut self) -> Result<Vec<u8>, SlaveError> {
        bincode::serde::encode_to_vec(&self.state, super::state_config())
            .map_err(|e| SlaveError::State(e.to_string()))
    }

    fn set_state(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        let (s, _): (DragState, usize) =
            bincode::serde::decode_from_slice(state, super::state_config())
                .map_err(|e| SlaveError::State(format!("test fluid: {e}")))?;
        self.state = s;
        Ok(())
    }

    fn terminate(&mut self) -> Result<(), SlaveError> {
        Ok(())
    }

    /// The free stream is seen at u∞ − V in a frame moving at V; the booked momentum is the
    /// reaction impulse only and does not change.
    fn shift_frame(&mut self, _steps_done: u64, dv: [f64; 3]) -> Result<(), SlaveError> {
        for (f, d) in self.state.frame.iter_mut().zip(dv) {
            *f += d;
        }
        Ok(())
    }
}
