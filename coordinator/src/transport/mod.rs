//! How the master reaches a slave. Every transport is itself a [`Slave`] (a proxy), so the
//! master drives a model in the same thread, in a thread, or in another process through one
//! interface; [`SlaveLink`] adds what only a transport knows (the model's own compute time,
//! and how to stop a peer that no longer answers).

pub mod in_process;
pub mod ipc;

use shared::slave::Slave;
use std::time::Duration;

pub use in_process::ThreadSlave;
pub use ipc::{IpcSession, IpcSlave};

/// A slave as the master sees it.
pub trait SlaveLink: Slave {
    /// Time the model itself spent on the last request (the rest of the round trip is
    /// transport).
    fn last_compute(&self) -> Duration;

    /// Stops the peer at once without the lifecycle (used after a fault); idempotent.
    fn abort(&mut self);
}

/// A slave driven directly in the caller's thread (no transport), timed around each call.
pub struct Direct<S: Slave> {
    inner: S,
    last: Duration,
}

impl<S: Slave> Direct<S> {
    /// Wraps an instantiated slave.
    pub fn new(inner: S) -> Direct<S> {
        Direct {
            inner,
            last: Duration::ZERO,
        }
    }

    fn timed<T>(&mut self, f: impl FnOnce(&mut S) -> T) -> T {
        let started = std::time::Instant::now();
        let r = f(&mut self.inner);
        self.last = started.elapsed();
        r
    }
}

impl<S: Slave> Slave for Direct<S> {
    fn role(&self) -> shared::slave::Role {
        self.inner.role()
    }
    fn set_up(
        &mut self,
        mesh: Option<&shared::slave::SurfaceMesh>,
    ) -> Result<shared::slave::SetUpReply, shared::slave::SlaveError> {
        self.timed(|s| s.set_up(mesh))
    }
    fn do_step(
        &mut self,
        input: shared::slave::StepInput<'_>,
        output: &mut shared::slave::StepOutput,
    ) -> Result<(), shared::slave::SlaveError> {
        self.timed(|s| s.do_step(input, output))
    }
    fn get_state(&mut self) -> Result<Vec<u8>, shared::slave::SlaveError> {
        self.timed(|s| s.get_state())
    }
    fn set_state(&mut self, state: &[u8]) -> Result<(), shared::slave::SlaveError> {
        self.timed(|s| s.set_state(state))
    }
    fn terminate(&mut self) -> Result<(), shared::slave::SlaveError> {
        self.timed(|s| s.terminate())
    }
    fn shift_frame(
        &mut self,
        steps_done: u64,
        dv: [f64; 3],
    ) -> Result<(), shared::slave::SlaveError> {
        self.timed(|s| s.shift_frame(steps_done, dv))
    }
}

impl<S: Slave> SlaveLink for Direct<S> {
    fn last_compute(&self) -> Duration {
        self.last
    }
    fn abort(&mut self) {}
}
