//! The test-double structural model (see the module doc of `testing`): a spring net with a
//! plunged leading edge. Deterministic, cheap, and not a plate model.

use serde::{Deserialize, Serialize};
use shared::protocol::diag;
use shared::slave::{
    MovingFrame, Role, SetUpReply, Slave, SlaveError, StepInput, StepOutput, SurfaceMesh,
};
use shared::Spec;
use std::time::Duration;

/// Spring constant of the net (force per unit stretch, lattice units).
const SPRING: f64 = 5.0;

/// A spring net standing in for the plate.
pub struct TestSolid {
    nx: usize,
    ny: usize,
    rest: Vec<f64>,
    springs: Vec<(u32, u32, f64)>,
    mass: f64,
    amplitude: f64,
    omega: f64,
    substeps: u32,
    state: NetState,
    delay: Duration,
}

#[derive(Serialize, Deserialize)]
struct NetState {
    positions: Vec<f64>,
    velocities: Vec<f64>,
    steps: u64,
    /// The grid frame: the leading edge is prescribed in the lab frame.
    frame: MovingFrame,
}

impl TestSolid {
    /// Builds the net from `[swimmer] length`, `aspect_ratio`, `node_spacing` and
    /// `[actuation] amplitude`, `period`. `substeps` is what it reports and takes (the spec's
    /// `run.substeps` unless a test asks for another count); `delay` is slept per step so
    /// fault tests can catch it mid-run.
    pub fn new(
        spec: &Spec,
        substeps: Option<u32>,
        delay: Duration,
    ) -> Result<TestSolid, SlaveError> {
        let s = &spec.swimmer;
        let nx = (s.length / s.node_spacing).round() as usize + 1;
        let ny = (s.leading_width() / s.node_spacing).round() as usize + 1;
        if nx < 2 || ny < 2 {
            return Err(SlaveError::BadInput(format!(
                "the test solid needs at least 2 x 2 nodes, the spec gives {nx} x {ny}"
            )));
        }
        let dx = s.length / (nx - 1) as f64;
        let dy = s.leading_width() / (ny - 1) as f64;
        let mut rest = Vec::with_capacity(nx * ny * 3);
        for j in 0..ny {
            for i in 0..nx {
                rest.extend_from_slice(&[i as f64 * dx, j as f64 * dy, 0.0]);
            }
        }
        let id = |i: usize, j: usize| (j * nx + i) as u32;
        let mut springs = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                if i + 1 < nx {
                    springs.push((id(i, j), id(i + 1, j), dx));
                }
                if j + 1 < ny {
                    springs.push((id(i, j), id(i, j + 1), dy));
                }
            }
        }
        let mut velocities = vec![0.0; nx * ny * 3];
        // The leading edge starts at z = A0 with zero velocity (A0 cos 0); the rest at rest.
        let mut positions = rest.clone();
        for j in 0..ny {
            positions[3 * id(0, j) as usize + 2] = spec.actuation.amplitude;
            velocities[3 * id(0, j) as usize + 2] = 0.0;
        }
        Ok(TestSolid {
            nx,
            ny,
            rest,
            springs,
            mass: spec.swimmer.mean_areal_density(spec.fluid.density()) * dx * dy,
            amplitude: spec.actuation.amplitude,
            omega: spec.actuation.omega(),
            substeps: substeps.unwrap_or(spec.run.substeps),
            state: NetState {
                positions,
                velocities,
                steps: 0,
                frame: MovingFrame::default(),
            },
            delay,
        })
    }

    fn node_count(&self) -> usize {
        self.nx * self.ny
    }

    fn spring_forces(&self, forces: &mut [f64]) {
        forces.fill(0.0);
        let p = &self.state.positions;
        for &(a, b, len) in &self.springs {
            let (a, b) = (a as usize, b as usize);
            let d = [
                p[3 * b] - p[3 * a],
                p[3 * b + 1] - p[3 * a + 1],
                p[3 * b + 2] - p[3 * a + 2],
            ];
            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let f = SPRING * (r - len) / r;
            for k in 0..3 {
                forces[3 * a + k] += f * d[k];
                forces[3 * b + k] -= f * d[k];
            }
        }
    }
}

impl Slave for TestSolid {
    fn role(&self) -> Role {
        Role::Solid
    }

    fn set_up(&mut self, mesh: Option<&SurfaceMesh>) -> Result<SetUpReply, SlaveError> {
        if mesh.is_some() {
            return Err(SlaveError::BadSetUp(
                "the solid defines the mesh, it takes none".into(),
            ));
        }
        let nx = self.nx as u32;
        let mut triangles = Vec::new();
        for j in 0..self.ny as u32 - 1 {
            for i in 0..nx - 1 {
                let a = j * nx + i;
                triangles.push([a, a + 1, a + nx + 1]);
                triangles.push([a, a + nx + 1, a + nx]);
            }
        }
        let mut initial = Vec::with_capacity(self.node_count() * 6);
        for n in 0..self.node_count() {
            initial.extend_from_slice(&self.state.positions[3 * n..3 * n + 3]);
            initial.extend_from_slice(&self.state.velocities[3 * n..3 * n + 3]);
        }
        Ok(SetUpReply {
            mesh: Some(SurfaceMesh { triangles, initial }),
            substeps: self.substeps,
        })
    }

    fn do_step(&mut self, input: StepInput<'_>, output: &mut StepOutput) -> Result<(), SlaveError> {
        let n = self.node_count();
        if input.data.len() != 3 * n {
            return Err(SlaveError::Length {
                what: "nodal forces",
                expected: 3 * n,
                got: input.data.len(),
            });
        }
        if !self.delay.is_zero() {
            std::thread::sleep(self.delay);
        }
        let dt = 1.0 / f64::from(self.substeps);
        let mut springs = vec![0.0; 3 * n];
        let (mut power, mut drive) = (0.0, [0.0; 3]);
        for k in 0..self.substeps {
            let t = input.time + f64::from(k + 1) * dt;
            self.spring_forces(&mut springs);
            let st = &mut self.state;
            for node in 0..n {
                if node % self.nx == 0 {
                    // Prescribed: the force that holds it is minus what acts on it.
                    let vz = -self.amplitude * self.omega * (self.omega * t).sin();
                    for c in 0..3 {
                        drive[c] -= (springs[3 * node + c] + input.data[3 * node + c]) * dt;
                    }
                    power -= (springs[3 * node + 2] + input.data[3 * node + 2]) * vz * dt;
                    let x = st.frame.displacement(t);
                    let v = st.frame.velocity;
                    st.positions[3 * node] = self.rest[3 * node] - x[0];
                    st.positions[3 * node + 1] = self.rest[3 * node + 1] - x[1];
                    st.positions[3 * node + 2] = self.amplitude * (self.omega * t).cos() - x[2];
                    st.velocities[3 * node..3 * node + 3].copy_from_slice(&[
                        -v[0],
                        -v[1],
                        vz - v[2],
                    ]);
                    continue;
                }
                for c in 0..3 {
                    let a = (springs[3 * node + c] + input.data[3 * node + c]) / self.mass;
                    st.velocities[3 * node + c] += a * dt;
                    st.positions[3 * node + c] += st.velocities[3 * node + c] * dt;
                }
            }
        }
        let st = &self.state;
        for node in 0..n {
            output.data[6 * node..6 * node + 3]
                .copy_from_slice(&st.positions[3 * node..3 * node + 3]);
            output.data[6 * node + 3..6 * node + 6]
                .copy_from_slice(&st.velocities[3 * node..3 * node + 3]);
            if !st.positions[3 * node..3 * node + 3]
                .iter()
                .all(|v| v.is_finite())
            {
                return Err(SlaveError::Numerical {
                    step: input.step,
                    message: format!("node {node} left the finite numbers"),
                });
            }
        }
        self.state.steps += 1;
        output.substeps = self.substeps;
        output.diagnostics = [0.0; shared::protocol::DIAGNOSTIC_SLOTS];
        output.diagnostics[diag::SOLID_INPUT_POWER] = power;
        output.diagnostics[diag::SOLID_DRIVE_FORCE_X..diag::SOLID_DRIVE_FORCE_X + 3]
            .copy_from_slice(&drive);
        let t_end = input.time + 1.0;
        output.diagnostics[diag::SOLID_LEADING_EDGE_DISPLACEMENT] =
            self.amplitude * (self.omega * t_end).cos();
        Ok(())
    }

    fn get_state(&mut self) -> Result<Vec<u8>, SlaveError> {
        bincode::serde::encode_to_vec(&self.state, super::state_config())
            .map_err(|e| SlaveError::State(e.to_string()))
    }

    fn set_state(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        let (s, _): (NetState, usize) =
            bincode::serde::decode_from_slice(state, super::state_config())
                .map_err(|e| SlaveError::State(format!("test solid: {e}")))?;
        if s.positions.len() != self.state.positions.len()
            || s.velocities.len() != s.positions.len()
        {
            return Err(SlaveError::State(format!(
                "test solid: the state has {} position values, this net {}",
                s.positions.len(),
                self.state.positions.len()
            )));
        }
        self.state = s;
        Ok(())
    }

    fn terminate(&mut self) -> Result<(), SlaveError> {
        Ok(())
    }

    /// Free nodes: v − dv. The leading edge keeps its lab-frame motion (see [`MovingFrame`]).
    fn shift_frame(&mut self, _steps_done: u64, dv: [f64; 3]) -> Result<(), SlaveError> {
        let t = self.state.steps as f64;
        self.state.frame.shift(t, dv);
        for v in self.state.velocities.chunks_exact_mut(3) {
            for (c, d) in v.iter_mut().zip(dv) {
                *c -= d;
            }
        }
        Ok(())
    }
}
