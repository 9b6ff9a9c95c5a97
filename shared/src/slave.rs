//! The FMI-3-like lifecycle trait every slave (fluid, solid, another structural model)
//! implements, and the data it exchanges. A slave is first instantiated from the spec by its
//! own constructor (the [`SlaveFactory`] a server runs), then driven through
//! [`Slave::set_up`] → [`Slave::do_step`]… → [`Slave::terminate`], with
//! [`Slave::get_state`]/[`Slave::set_state`] for checkpoints, and [`Slave::shift_frame`]
//! between steps when the coordinator moves the frame of reference with a free swimmer. The transport (threads or
//! iceoryx2) is not the slave's concern: the coordinator's proxies implement this same trait.
//!
//! Array layouts (fixed for every implementation, and on the wire, docs/PROTOCOL.md §4):
//! - surface state: N × `[x, y, z, vx, vy, vz]` (`f64`, node-major), 6N values;
//! - nodal forces: N × `[fx, fy, fz]`, 3N values.

use crate::protocol::{LifecycleError, DIAGNOSTIC_SLOTS};
use crate::{Spec, SpecError};

/// Which side of the coupling a slave is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// Takes the surface state, returns nodal forces.
    Fluid,
    /// Takes nodal forces, takes `substeps` substeps, returns the new surface state.
    Solid,
}

impl Role {
    /// `"fluid"` or `"solid"`, as used in service names and messages.
    pub fn name(self) -> &'static str {
        match self {
            Role::Fluid => "fluid",
            Role::Solid => "solid",
        }
    }

    /// Values per node the slave receives in `do_step` (6 for the fluid, 3 for the solid).
    pub fn input_per_node(self) -> usize {
        match self {
            Role::Fluid => 6,
            Role::Solid => 3,
        }
    }

    /// Values per node the slave returns from `do_step` (3 for the fluid, 6 for the solid).
    pub fn output_per_node(self) -> usize {
        match self {
            Role::Fluid => 3,
            Role::Solid => 6,
        }
    }
}

impl Role {
    /// Checks that a step's input and output hold `nodes` × this role's values per node
    /// (input first), naming the array that is wrong.
    pub fn check_step_lengths(
        self,
        nodes: usize,
        input: &StepInput<'_>,
        output: &StepOutput,
    ) -> Result<(), SlaveError> {
        let name = |per_node| match per_node {
            3 => "nodal forces",
            _ => "surface state",
        };
        for (per_node, got) in [
            (self.input_per_node(), input.data.len()),
            (self.output_per_node(), output.data.len()),
        ] {
            if got != per_node * nodes {
                return Err(SlaveError::Length {
                    what: name(per_node),
                    expected: per_node * nodes,
                    got,
                });
            }
        }
        Ok(())
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Role {
    type Err = String;
    fn from_str(s: &str) -> Result<Role, String> {
        match s {
            "fluid" => Ok(Role::Fluid),
            "solid" => Ok(Role::Solid),
            other => Err(format!("role must be fluid or solid, got {other:?}")),
        }
    }
}

/// The plate surface as the solid defines it at set-up: its triangles (sent once) and the
/// initial state of its nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceMesh {
    /// Node indices of each triangle (counter-clockwise seen from +z at rest).
    pub triangles: Vec<[u32; 3]>,
    /// Initial surface state, 6 values per node (see the module doc).
    pub initial: Vec<f64>,
}

impl SurfaceMesh {
    /// Number of nodes N.
    pub fn node_count(&self) -> usize {
        self.initial.len() / 6
    }

    /// Checks lengths and indices; the message says what is wrong.
    pub fn check(&self) -> Result<(), SlaveError> {
        if !self.initial.len().is_multiple_of(6) || self.initial.is_empty() {
            return Err(SlaveError::BadSetUp(format!(
                "the initial surface state has {} values, not a positive multiple of 6",
                self.initial.len()
            )));
        }
        let n = self.node_count();
        if self.triangles.is_empty() {
            return Err(SlaveError::BadSetUp("the mesh has no triangles".into()));
        }
        for (k, t) in self.triangles.iter().enumerate() {
            if t.iter().any(|&i| i as usize >= n) {
                return Err(SlaveError::BadSetUp(format!(
                    "triangle {k} = {t:?} names a node beyond the {n} nodes"
                )));
            }
        }
        Ok(())
    }
}

/// What a slave answers at set-up.
#[derive(Debug, Clone, PartialEq)]
pub struct SetUpReply {
    /// The solid: the surface mesh it defines. The fluid: `None`.
    pub mesh: Option<SurfaceMesh>,
    /// The solid: substeps it takes per fluid step. The fluid: 0.
    pub substeps: u32,
}

/// Input of one step.
#[derive(Debug, Clone, Copy)]
pub struct StepInput<'a> {
    /// Index of the fluid step being computed (0-based).
    pub step: u64,
    /// Fluid time at the start of the step, in fluid steps.
    pub time: f64,
    /// Surface state (to the fluid) or nodal forces (to the solid).
    pub data: &'a [f64],
}

/// Output of one step. `data` is sized by the caller (3N or 6N values) and overwritten.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutput {
    /// Nodal forces (from the fluid) or the new surface state (from the solid).
    pub data: Vec<f64>,
    /// The solid: substeps actually taken this step. The fluid: 0.
    pub substeps: u32,
    /// Diagnostics, slot meanings in [`crate::protocol::diag`].
    pub diagnostics: [f64; DIAGNOSTIC_SLOTS],
}

impl StepOutput {
    /// An output buffer of `len` zeros.
    pub fn zeros(len: usize) -> StepOutput {
        StepOutput {
            data: vec![0.0; len],
            substeps: 0,
            diagnostics: [0.0; DIAGNOSTIC_SLOTS],
        }
    }
}

/// Why a slave refused or failed a request.
#[derive(Debug, thiserror::Error)]
pub enum SlaveError {
    /// The spec is not acceptable to this model.
    #[error("spec refused: {0}")]
    Spec(#[from] SpecError),
    /// The model cannot be built for an otherwise valid spec.
    #[error("cannot instantiate: {0}")]
    BadInput(String),
    /// The set-up data (mesh, node count) is not acceptable.
    #[error("bad set-up: {0}")]
    BadSetUp(String),
    /// The request arrived in the wrong lifecycle state.
    #[error(transparent)]
    Lifecycle(#[from] LifecycleError),
    /// The peer speaks another protocol version.
    #[error("protocol version mismatch: coordinator speaks {expected}, slave speaks {got}")]
    Version {
        /// The version this side speaks.
        expected: u32,
        /// The version the peer announced.
        got: u32,
    },
    /// The model failed during a step. The message leaves the step out: the coordinator's
    /// error names it once ("fluid failed during do-step at step N: …"), where it had been
    /// written three times, once per layer the error passed.
    #[error("{message}")]
    Numerical {
        /// The fluid step that failed.
        step: u64,
        /// What went wrong and where.
        message: String,
    },
    /// A step input or output has the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        /// Which array.
        what: &'static str,
        /// Expected number of `f64`.
        expected: usize,
        /// Actual number.
        got: usize,
    },
    /// A state blob cannot be written or read.
    #[error("state: {0}")]
    State(String),
    /// The transport failed (the peer died, hung or sent garbage).
    #[error("transport: {0}")]
    Transport(String),
    /// The peer reported an error of its own (its message).
    #[error("{0}")]
    Remote(String),
}

/// One side of the coupled problem, after instantiation.
pub trait Slave {
    /// Which side this is.
    fn role(&self) -> Role;

    /// Set-up exchange. The solid is called with `None` and returns its mesh and substep
    /// count; the fluid is called with the solid's mesh and returns no mesh.
    fn set_up(&mut self, mesh: Option<&SurfaceMesh>) -> Result<SetUpReply, SlaveError>;

    /// Advances one fluid step. `input.data` and `output.data` have the lengths of the
    /// module doc; the implementation overwrites `output` entirely.
    fn do_step(&mut self, input: StepInput<'_>, output: &mut StepOutput) -> Result<(), SlaveError>;

    /// Serialises everything needed to continue bit for bit after [`Slave::set_state`].
    fn get_state(&mut self) -> Result<Vec<u8>, SlaveError>;

    /// Restores a state produced by [`Slave::get_state`] of the same model and spec.
    fn set_state(&mut self, state: &[u8]) -> Result<(), SlaveError>;

    /// Releases resources; no other call follows.
    fn terminate(&mut self) -> Result<(), SlaveError>;

    /// Changes the frame of reference between two steps (`steps_done` of them so far) to one
    /// moving at +`dv` relative to the current one (fine lattice units per step): every
    /// velocity the model holds becomes v − dv, positions and everything else unchanged (a
    /// Galilean change of frame). The next `do_step` continues in the new frame. A model that
    /// cannot do this (its motion is tied to the grid) refuses with [`SlaveError::BadInput`],
    /// which is also what this default does.
    fn shift_frame(&mut self, steps_done: u64, dv: [f64; 3]) -> Result<(), SlaveError> {
        let _ = (steps_done, dv);
        Err(SlaveError::BadInput(format!(
            "this {} model cannot change its frame of reference (coordinator.follow_swimmer)",
            self.role()
        )))
    }
}

/// The accumulated change of frame of a slave whose motion is prescribed in the original
/// (lab) frame: after shifts by dv₁, dv₂, … the frame moves at V = Σ dv and has moved by
/// X(t) = ∫ V dt, so a prescribed point p(t), v(t) is at p(t) − X(t) moving at v(t) − V.
/// X is kept as its value at the last shift plus V (t − t_last), so that at the moment of a
/// shift the positions are bit for bit those before it. Serialisable for state blobs.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MovingFrame {
    /// V, the frame's velocity relative to the lab frame.
    pub velocity: [f64; 3],
    /// X at `since`.
    pub origin: [f64; 3],
    /// Time of the last shift, fluid steps.
    pub since: f64,
}

impl MovingFrame {
    /// X(t), the displacement of the frame at time `t`.
    pub fn displacement(&self, t: f64) -> [f64; 3] {
        let dt = t - self.since;
        [0, 1, 2].map(|a| self.origin[a] + self.velocity[a] * dt)
    }

    /// A shift by `dv` at time `t`.
    pub fn shift(&mut self, t: f64, dv: [f64; 3]) {
        self.origin = self.displacement(t);
        self.since = t;
        for (v, d) in self.velocity.iter_mut().zip(dv) {
            *v += d;
        }
    }

    /// Whether the frame is still the lab frame (no shift or only zero shifts).
    pub fn is_lab(&self) -> bool {
        self.velocity == [0.0; 3] && self.origin == [0.0; 3]
    }

    /// Moves a surface state (6 values per node, lab frame at time `t`) into this frame.
    pub fn apply(&self, t: f64, surface: &mut [f64]) {
        if self.is_lab() {
            return;
        }
        let x = self.displacement(t);
        for node in surface.chunks_exact_mut(6) {
            for a in 0..3 {
                node[a] -= x[a];
                node[3 + a] -= self.velocity[a];
            }
        }
    }
}

/// Builds a slave from the resolved spec (FMI's "instantiate"). Servers and the in-process
/// transport take one of these.
pub type SlaveFactory<S> = Box<dyn FnOnce(&Spec) -> Result<S, SlaveError> + Send>;

impl<S: Slave + ?Sized> Slave for Box<S> {
    fn role(&self) -> Role {
        (**self).role()
    }
    fn set_up(&mut self, mesh: Option<&SurfaceMesh>) -> Result<SetUpReply, SlaveError> {
        (**self).set_up(mesh)
    }
    fn do_step(&mut self, input: StepInput<'_>, output: &mut StepOutput) -> Result<(), SlaveError> {
        (**self).do_step(input, output)
    }
    fn get_state(&mut self) -> Result<Vec<u8>, SlaveError> {
        (**self).get_state()
    }
    fn set_state(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        (**self).set_state(state)
    }
    fn terminate(&mut self) -> Result<(), SlaveError> {
        (**self).terminate()
    }
    fn shift_frame(&mut self, steps_done: u64, dv: [f64; 3]) -> Result<(), SlaveError> {
        (**self).shift_frame(steps_done, dv)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mesh_check_names_the_problem() {
        let good = SurfaceMesh {
            triangles: vec![[0, 1, 2]],
            initial: vec![0.0; 18],
        };
        assert!(good.check().is_ok());
        let bad = SurfaceMesh {
            triangles: vec![[0, 1, 3]],
            initial: vec![0.0; 18],
        };
        let msg = bad.check().unwrap_err().to_string();
        assert!(
            msg.contains("triangle 0") && msg.contains("3 nodes"),
            "{msg}"
        );
        let ragged = SurfaceMesh {
            triangles: vec![[0, 1, 2]],
            initial: vec![0.0; 17],
        };
        assert!(ragged.check().is_err());
    }

    /// A point prescribed in the lab frame keeps its position at the moment of a shift and
    /// then moves at v − V; two shifts add up.
    #[test]
    fn moving_frame_displaces_prescribed_motion() {
        let mut f = MovingFrame::default();
        let mut s = vec![1.0, 2.0, 3.0, 0.5, 0.0, 0.0];
        f.apply(10.0, &mut s);
        assert_eq!(s, vec![1.0, 2.0, 3.0, 0.5, 0.0, 0.0]);
        f.shift(10.0, [0.25, 0.0, 0.0]);
        assert_eq!(f.displacement(10.0), [0.0; 3]);
        assert_eq!(f.displacement(14.0), [1.0, 0.0, 0.0]);
        f.shift(14.0, [0.25, 0.0, -0.5]);
        assert_eq!(f.velocity, [0.5, 0.0, -0.5]);
        assert_eq!(f.displacement(16.0), [2.0, 0.0, -1.0]);
        let mut s = vec![1.0, 2.0, 3.0, 0.5, 0.0, 0.0];
        f.apply(16.0, &mut s);
        assert_eq!(s, vec![-1.0, 2.0, 4.0, 0.0, 0.0, 0.5]);
    }

    #[test]
    fn roles_parse_and_size() {
        assert_eq!("solid".parse::<Role>().unwrap(), Role::Solid);
        assert!("air".parse::<Role>().is_err());
        assert_eq!(Role::Fluid.input_per_node(), Role::Solid.output_per_node());
    }
}
