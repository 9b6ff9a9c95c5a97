//! The fluid crate's integration tests: kernel equivalence and the physics acceptance cases of
//! issue 3, each compared with an analytic solution computed here. Tolerances are the issue's.

mod channel;
mod cli;
mod common;
mod contracts;
mod galilean;
#[cfg(feature = "gpu")]
mod gpu;
mod immersed;
mod kernels;
mod refinement;
mod sphere;
mod storage16;
mod taylor_green;
