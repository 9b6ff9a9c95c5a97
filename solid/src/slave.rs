//! The plate as a co-simulation slave ([`shared::slave::Slave`], role `Solid`): set-up sends the
//! triangle list and the initial surface state, each step takes one force per node (held for
//! the `run.substeps` substeps) and returns positions and velocities, and the state blob
//! (bincode of [`crate::PlateState`]) resumes a run bit for bit.

use crate::pipeline::Plate;
use crate::{diagnostics, SolidError};
use shared::protocol::diag;
use shared::slave::{Role, SetUpReply, Slave, SlaveError, StepInput, StepOutput, SurfaceMesh};
use shared::Spec;

/// The lattice spring plate behind the slave lifecycle.
pub struct PlateSlave {
    plate: Plate,
    forces: Vec<[f64; 3]>,
    steps: u64,
}

impl PlateSlave {
    /// Instantiates the plate from the resolved spec.
    pub fn new(spec: &Spec) -> Result<PlateSlave, SlaveError> {
        let plate = Plate::from_spec(spec).map_err(|e| match e {
            SolidError::Spec(s) => SlaveError::Spec(s),
            other => SlaveError::BadInput(other.to_string()),
        })?;
        let n = plate.lattice().len();
        Ok(PlateSlave {
            plate,
            forces: vec![[0.0; 3]; n],
            steps: 0,
        })
    }

    /// The plate (for diagnostics beyond the protocol's slots).
    pub fn plate(&self) -> &Plate {
        &self.plate
    }

    fn surface(&self, out: &mut [f64]) {
        for (k, (x, v)) in self
            .plate
            .positions()
            .iter()
            .zip(self.plate.velocities())
            .enumerate()
        {
            out[6 * k..6 * k + 3].copy_from_slice(x);
            out[6 * k + 3..6 * k + 6].copy_from_slice(v);
        }
    }
}

fn bincode_config() -> bincode::config::Configuration {
    bincode::config::standard()
}

impl Slave for PlateSlave {
    fn role(&self) -> Role {
        Role::Solid
    }

    fn set_up(&mut self, mesh: Option<&SurfaceMesh>) -> Result<SetUpReply, SlaveError> {
        if mesh.is_some() {
            return Err(SlaveError::BadSetUp(
                "the solid defines the mesh; it takes none".into(),
            ));
        }
        let mut initial = vec![0.0; 6 * self.plate.lattice().len()];
        self.surface(&mut initial);
        Ok(SetUpReply {
            mesh: Some(SurfaceMesh {
                triangles: self.plate.triangles().to_vec(),
                initial,
            }),
            substeps: self.plate.config().substeps,
        })
    }

    fn do_step(&mut self, input: StepInput<'_>, output: &mut StepOutput) -> Result<(), SlaveError> {
        let n = self.plate.lattice().len();
        if input.data.len() != 3 * n {
            return Err(SlaveError::Length {
                what: "nodal forces",
                expected: 3 * n,
                got: input.data.len(),
            });
        }
        if output.data.len() != 6 * n {
            return Err(SlaveError::Length {
                what: "surface state",
                expected: 6 * n,
                got: output.data.len(),
            });
        }
        if (input.time - self.plate.time()).abs() > 1e-6 * input.time.abs().max(1.0) {
            return Err(SlaveError::Numerical {
                step: input.step,
                message: format!(
                    "the coordinator's time {} is not the solid's time {}",
                    input.time,
                    self.plate.time()
                ),
            });
        }
        for (f, c) in self.forces.iter_mut().zip(input.data.chunks_exact(3)) {
            f.copy_from_slice(c);
        }
        self.plate
            .set_external_nodal_forces(&self.forces)
            .map_err(|e| SlaveError::Numerical {
                step: input.step,
                message: e.to_string(),
            })?;
        let substeps = self.plate.config().substeps;
        let (mut power, mut drive) = (0.0, [0.0; 3]);
        for _ in 0..substeps {
            self.plate.substep();
            let s = diagnostics::sample(&self.plate);
            power += (s.le_power + s.moment_power) / f64::from(substeps);
            for (d, f) in drive.iter_mut().zip(s.le_force) {
                *d += f / f64::from(substeps);
            }
        }
        if let Some(v) = self
            .plate
            .positions()
            .iter()
            .zip(self.plate.velocities())
            .position(|(x, u)| !x.iter().chain(u).all(|c| c.is_finite()))
        {
            return Err(SlaveError::Numerical {
                step: input.step,
                message: format!("node {v} left the finite numbers (the plate is unstable)"),
            });
        }
        self.surface(&mut output.data);
        output.substeps = substeps;
        output.diagnostics = [0.0; shared::protocol::DIAGNOSTIC_SLOTS];
        output.diagnostics[diag::SOLID_INPUT_POWER] = power;
        output.diagnostics[diag::SOLID_DRIVE_FORCE_X..diag::SOLID_DRIVE_FORCE_X + 3]
            .copy_from_slice(&drive);
        output.diagnostics[diag::SOLID_LEADING_EDGE_DISPLACEMENT] =
            diagnostics::sample(&self.plate).le_z;
        self.steps += 1;
        Ok(())
    }

    fn get_state(&mut self) -> Result<Vec<u8>, SlaveError> {
        bincode::serde::encode_to_vec(self.plate.state(), bincode_config())
            .map_err(|e| SlaveError::State(e.to_string()))
    }

    fn set_state(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        let (s, _): (crate::PlateState, usize) =
            bincode::serde::decode_from_slice(state, bincode_config())
                .map_err(|e| SlaveError::State(e.to_string()))?;
        self.plate
            .restore(s)
            .map_err(|e| SlaveError::State(e.to_string()))
    }

    fn terminate(&mut self) -> Result<(), SlaveError> {
        Ok(())
    }
}
