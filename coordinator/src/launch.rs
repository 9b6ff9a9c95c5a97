//! How a run's slaves are launched and supervised. Checkpoints store a [`LaunchPlan`] (so
//! `resume` repeats it), which makes these types part of the checkpoint format: they live
//! here, apart from the orchestration in [`crate::app`], and a change to them needs a bump of
//! [`crate::checkpoint::CHECKPOINT_FORMAT`] (the golden-bytes test of the checkpoint fails
//! until it is made).

use crate::supervise::SlaveCommand;
use serde::{Deserialize, Serialize};

/// Where the slaves come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Slaves {
    /// Child processes speaking the iceoryx2 protocol.
    Processes {
        /// The fluid executable.
        fluid: SlaveCommand,
        /// The solid executable.
        solid: SlaveCommand,
    },
    /// The test doubles of [`crate::testing`], each in a thread of this process.
    InProcessTestDoubles,
    /// The project's solvers (lattice Boltzmann fluid, and the lattice spring plate or the
    /// rigid plate), each in a thread of this process ([`crate::solvers`]).
    InProcessSolvers {
        /// The structural model.
        solid: crate::solvers::SolidModel,
    },
    /// Models an embedding program builds and passes to
    /// [`crate::app::execute_in_process`]; the names are recorded in the summary and
    /// checkpoints.
    InProcess {
        /// Name of the fluid model.
        fluid: String,
        /// Name of the solid model.
        solid: String,
    },
}

/// How to launch and supervise a run (stored in checkpoints, so `resume` repeats it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaunchPlan {
    /// The slaves.
    pub slaves: Slaves,
    /// Seconds a slave may take to answer one request before it counts as hung.
    pub timeout_s: f64,
    /// `--checkpoint-every`: every this many periods; `None`: the default schedule
    /// ([`crate::app::CheckpointPolicy::Auto`]); 0: none.
    pub checkpoint_every: Option<f64>,
}
