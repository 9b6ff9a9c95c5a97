//! A minimal slave executable in Rust: the structural model of
//! `coordinator/examples/python/rigid_plunge_solid.py` (a rigid plate whose every node follows
//! the prescribed plunge z = A0 cos ωt, ω = 2π / `actuation.period`), served over iceoryx2 by
//! `shared::protocol::server::serve_from_env`. The Python version speaks docs/PROTOCOL.md byte
//! by byte; here the server does that, and a model is only an implementation of
//! `shared::slave::Slave`. It is a demonstration, not the project's rigid model
//! (`solid::rigid`).
//!
//! Built as the `rigid-plunge-solid` binary of the `system-tests` crate; a coupled run uses it
//! as the solid with
//! `coordinator run --solid-cmd "target/release/rigid-plunge-solid" ...`
//! (the test `rust_slave_executable_plugs_in` in tests/tests/system.rs does so).

use shared::protocol::{diag, DIAGNOSTIC_SLOTS};
use shared::slave::{
    MovingFrame, Role, SetUpReply, Slave, SlaveError, StepInput, StepOutput, SurfaceMesh,
};
use shared::Spec;

/// The plate: nodes on a grid over L × L/AR at rest in z = 0, all plunging together.
struct RigidPlunge {
    rest: Vec<[f64; 2]>,
    triangles: Vec<[u32; 3]>,
    amplitude: f64,
    omega: f64,
    substeps: u32,
    steps: u64,
    /// The grid frame after the coordinator's shifts (following a free swimmer): the motion is
    /// prescribed in the lab frame, so the grid sees p − X(t), v − V.
    frame: MovingFrame,
}

impl RigidPlunge {
    fn new(spec: &Spec) -> Result<RigidPlunge, SlaveError> {
        let (length, spacing) = (spec.swimmer.length, spec.swimmer.node_spacing);
        let width = length / spec.swimmer.aspect_ratio;
        let (nx, ny) = (
            (length / spacing).round() as usize + 1,
            (width / spacing).round() as usize + 1,
        );
        if nx < 2 || ny < 2 {
            return Err(SlaveError::BadInput(format!(
                "a plate of {length} × {width} at spacing {spacing} has fewer than 2 × 2 nodes"
            )));
        }
        let rest = (0..ny)
            .flat_map(|j| (0..nx).map(move |i| (i, j)))
            .map(|(i, j)| {
                [
                    i as f64 * length / (nx - 1) as f64,
                    j as f64 * width / (ny - 1) as f64,
                ]
            })
            .collect();
        let mut triangles = Vec::new();
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let a = (j * nx + i) as u32;
                let (nx1, nx) = (nx as u32 + 1, nx as u32);
                triangles.push([a, a + 1, a + nx1]);
                triangles.push([a, a + nx1, a + nx]);
            }
        }
        Ok(RigidPlunge {
            rest,
            triangles,
            amplitude: spec.actuation.amplitude,
            omega: 2.0 * std::f64::consts::PI / spec.actuation.period,
            substeps: spec.run.substeps,
            steps: 0,
            frame: MovingFrame::default(),
        })
    }

    /// The surface state at time `t`, seen from the grid frame.
    fn surface(&self, t: f64, out: &mut [f64]) {
        let (s, c) = (self.omega * t).sin_cos();
        let (z, vz) = (self.amplitude * c, -self.amplitude * self.omega * s);
        let (d, v) = (self.frame.displacement(t), self.frame.velocity);
        for (o, r) in out.chunks_exact_mut(6).zip(&self.rest) {
            o.copy_from_slice(&[r[0] - d[0], r[1] - d[1], z - d[2], -v[0], -v[1], vz - v[2]]);
        }
    }
}

impl Slave for RigidPlunge {
    fn role(&self) -> Role {
        Role::Solid
    }

    fn set_up(&mut self, mesh: Option<&SurfaceMesh>) -> Result<SetUpReply, SlaveError> {
        if mesh.is_some() {
            return Err(SlaveError::BadSetUp("the solid defines the mesh".into()));
        }
        let mut initial = vec![0.0; 6 * self.rest.len()];
        self.surface(0.0, &mut initial);
        Ok(SetUpReply {
            mesh: Some(SurfaceMesh {
                triangles: self.triangles.clone(),
                initial,
            }),
            substeps: self.substeps,
        })
    }

    fn do_step(&mut self, input: StepInput<'_>, output: &mut StepOutput) -> Result<(), SlaveError> {
        Role::Solid.check_step_lengths(self.rest.len(), &input, output)?;
        self.surface(input.time + 1.0, &mut output.data);
        // The actuator holds the plate against the whole hydrodynamic force.
        let fz: f64 = input.data.chunks_exact(3).map(|f| f[2]).sum();
        output.substeps = self.substeps;
        output.diagnostics = [0.0; DIAGNOSTIC_SLOTS];
        output.diagnostics[diag::SOLID_INPUT_POWER] = -fz * output.data[5];
        output.diagnostics[diag::SOLID_DRIVE_FORCE_X + 2] = -fz;
        output.diagnostics[diag::SOLID_LEADING_EDGE_DISPLACEMENT] = output.data[2];
        self.steps += 1;
        Ok(())
    }

    /// The step count and the frame, as little-endian words (the Python version's layout).
    fn get_state(&mut self) -> Result<Vec<u8>, SlaveError> {
        let f = &self.frame;
        let mut out = self.steps.to_le_bytes().to_vec();
        for v in f.velocity.iter().chain(&f.origin).chain([&f.since]) {
            out.extend_from_slice(&v.to_le_bytes());
        }
        Ok(out)
    }

    fn set_state(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        if state.len() != 64 {
            return Err(SlaveError::State(format!(
                "the plate's state is 64 bytes, got {}",
                state.len()
            )));
        }
        let words: Vec<[u8; 8]> = state
            .chunks_exact(8)
            .map(|w| w.try_into().expect("chunks of 8"))
            .collect();
        let f = |k: usize| f64::from_le_bytes(words[k]);
        self.steps = u64::from_le_bytes(words[0]);
        self.frame = MovingFrame {
            velocity: [f(1), f(2), f(3)],
            origin: [f(4), f(5), f(6)],
            since: f(7),
        };
        Ok(())
    }

    fn terminate(&mut self) -> Result<(), SlaveError> {
        Ok(())
    }

    fn shift_frame(&mut self, _steps_done: u64, dv: [f64; 3]) -> Result<(), SlaveError> {
        self.frame.shift(self.steps as f64, dv);
        Ok(())
    }
}

fn main() {
    // `--tag WORD` is ignored: it lets tests find the process by its command line.
    if let Err(e) = shared::protocol::server::serve_from_env(Role::Solid, RigidPlunge::new) {
        eprintln!("rigid-plunge-solid: {e}");
        std::process::exit(shared::exit::Classified::exit(&e).code());
    }
}
