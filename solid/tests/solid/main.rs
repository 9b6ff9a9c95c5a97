//! Integration tests of the solid crate (one binary, split by topic): the acceptance cases of
//! issue 2 against references computed here (elastica shooting, circular arcs, Euler–Bernoulli
//! and tapered-beam eigenvalues), conservation laws, and the `solid` command line's outputs and
//! bad-input exits. Each case prints the error it reaches
//! (`cargo test -p solid --release -- --nocapture`).

mod actuation;
mod alloc;
mod bending_damping;
mod cli;
mod common;
mod dynamics;
mod frequency;
mod kirchhoff;
mod lattice;
mod slave;
mod statics;
