//! Stream-collide kernels: the fast in-place one ([`aa`]) and a slow, obvious twin
//! ([`mod@reference`]) that the tests hold it to.

pub mod aa;
mod lanes;
pub mod reference;
