//! The co-simulation coordinator: the master algorithm over the FMI-like slave trait
//! ([`master`]), the transports that reach slaves in threads or other processes
//! ([`transport`]), launching and supervising slave executables ([`supervise`]), checkpoints
//! ([`checkpoint`]) and the launch plan they store ([`launch`]), recording ([`record`]),
//! progress display ([`progress`]), and the run orchestration behind the `coordinator` command
//! ([`app`], [`cli`]), the real solvers' factories for in-process runs ([`solvers`]), the
//! `[coordinator]` spec section ([`settings`]), following a free swimmer with the grid frame
//! ([`follow`]), the values a run cannot survive, refused before it starts ([`feasible`]),
//! parameter studies over many such runs ([`study`]) and vorticity pictures from a run's
//! snapshots ([`picture`]). [`testing`] holds the test-double slaves used by the system tests
//! (not physics). The coupled step, stage by stage: docs/ARCHITECTURE.md.

pub mod app;
mod blob;
pub mod checkpoint;
pub mod cli;
pub mod feasible;
pub mod follow;
pub mod launch;
pub mod master;
pub mod picture;
pub mod progress;
pub mod record;
pub mod settings;
pub mod solvers;
pub mod study;
pub mod supervise;
pub mod swimmer;
pub mod testing;
pub mod transport;
