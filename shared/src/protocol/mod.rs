//! The wire protocol between the coordinator and its slaves: message layouts, lifecycle
//! states and service naming. `docs/PROTOCOL.md` is the normative description; this module
//! is its Rust rendering. With the `transport` feature it also holds the slave-side iceoryx2
//! server loop ([`server`]) that every slave executable runs.

mod codec;
mod lifecycle;
mod messages;
mod naming;
#[cfg(feature = "transport")]
pub mod server;

pub use codec::{
    decode_f64s, decode_mesh, encode_f64s, encode_mesh, CodecError, STATE_CHUNK_BYTES,
};
pub use lifecycle::{LifecycleError, LifecycleState};
pub use messages::{
    diag, MessageKind, RequestHeader, ResponseHeader, Status, DIAGNOSTIC_SLOTS, PROTOCOL_VERSION,
};
pub use naming::{
    ServiceNames, ENV_OUTPUT_DIR, ENV_PROTOCOL_VERSION, ENV_SERVICE_PREFIX, SERVICE_ROOT,
};
