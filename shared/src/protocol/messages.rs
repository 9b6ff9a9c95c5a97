//! The two `#[repr(C)]` user headers that travel with every request and response, the message
//! kinds and status codes, and the diagnostic slots of a step response (docs/PROTOCOL.md §3–§5).
//!
//! Payloads are byte slices (`[u8]`) whose layout the header's `kind` fixes; see
//! [`super::codec`]. Field order is chosen so that no padding exists: a C or Python peer can
//! declare the same struct field by field.

#[cfg(feature = "transport")]
use iceoryx2::prelude::ZeroCopySend;

/// Version of this protocol. Bumped on any change of a layout, kind or meaning; a peer whose
/// version differs is refused at instantiation.
pub const PROTOCOL_VERSION: u32 = 2;

/// Number of `f64` diagnostic slots in a [`ResponseHeader`]; see [`diag`] for their meaning.
pub const DIAGNOSTIC_SLOTS: usize = 16;

/// The meaning of each diagnostic slot a slave fills in its `DoStep` response. Unused slots
/// are 0.
pub mod diag {
    /// Fluid: total momentum of the fluid after the step, x component (y, z follow).
    pub const FLUID_MOMENTUM_X: usize = 0;
    /// Fluid: far-field velocity measured this step, x component (y, z follow).
    pub const FLUID_FAR_FIELD_X: usize = 3;
    /// Fluid: the largest Mach number u / c_s in the domain this step.
    pub const FLUID_MAX_MACH: usize = 6;
    /// Fluid: lattice node updates done this step (for MLUPS).
    pub const FLUID_NODE_UPDATES: usize = 7;
    /// Solid: input power P delivered by the actuation, averaged over the substeps.
    pub const SOLID_INPUT_POWER: usize = 0;
    /// Solid: driving force on the prescribed (leading-edge) nodes, x component (y, z follow).
    pub const SOLID_DRIVE_FORCE_X: usize = 1;
    /// Solid: the prescribed leading-edge displacement A(t) at the end of the step.
    pub const SOLID_LEADING_EDGE_DISPLACEMENT: usize = 4;
}

/// What a request asks for (the `kind` field of both headers).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum MessageKind {
    /// Create the model from the spec (payload: the resolved spec as UTF-8 TOML).
    Instantiate = 1,
    /// Exchange the surface mesh (solid → coordinator → fluid).
    SetUp = 2,
    /// Advance one fluid step (the solid: exactly `substeps` substeps).
    DoStep = 3,
    /// Read one chunk of the serialised state.
    GetState = 4,
    /// Write one chunk of the serialised state.
    SetState = 5,
    /// Release everything; the slave exits after answering.
    Terminate = 6,
    /// Change the frame of reference by dv (payload: 3 `f64`, fine lattice units per step)
    /// between two steps: every velocity the slave holds becomes v − dv, positions unchanged
    /// (a Galilean change of frame, docs/PROTOCOL.md §4.4). Version 2.
    ShiftFrame = 7,
}

impl MessageKind {
    /// Decodes a `kind` field.
    pub fn from_u32(value: u32) -> Option<MessageKind> {
        Some(match value {
            1 => MessageKind::Instantiate,
            2 => MessageKind::SetUp,
            3 => MessageKind::DoStep,
            4 => MessageKind::GetState,
            5 => MessageKind::SetState,
            6 => MessageKind::Terminate,
            7 => MessageKind::ShiftFrame,
            _ => return None,
        })
    }
}

/// Outcome of a request (the `status` field of a response). On any value but `Ok` the
/// payload is a UTF-8 message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Status {
    /// Done.
    Ok = 0,
    /// The spec or the set-up data is not acceptable to this model.
    BadInput = 1,
    /// The request is not allowed in the slave's lifecycle state.
    Lifecycle = 2,
    /// The peer speaks another protocol version.
    Version = 3,
    /// The model failed while stepping (NaN, Mach limit, …).
    Numerical = 4,
    /// A state blob could not be written or read.
    State = 5,
    /// The request is malformed (unknown kind, wrong payload length).
    Malformed = 6,
}

impl Status {
    /// Decodes a `status` field; unknown values read as `Malformed`.
    pub fn from_u32(value: u32) -> Status {
        match value {
            0 => Status::Ok,
            1 => Status::BadInput,
            2 => Status::Lifecycle,
            3 => Status::Version,
            4 => Status::Numerical,
            5 => Status::State,
            _ => Status::Malformed,
        }
    }
}

/// User header of every request (coordinator → slave). 48 bytes, no padding.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "transport", derive(ZeroCopySend))]
#[cfg_attr(feature = "transport", type_name("flexswim::RequestHeader"))]
#[repr(C)]
pub struct RequestHeader {
    /// Always [`PROTOCOL_VERSION`] of the sender.
    pub protocol_version: u32,
    /// A [`MessageKind`].
    pub kind: u32,
    /// Index of the fluid step this `DoStep` computes (0-based); `ShiftFrame`: steps done
    /// (the index of the next step); otherwise 0.
    pub step: u64,
    /// Fluid time t = step (in fluid steps) at the start of the step.
    pub time: f64,
    /// `GetState`/`SetState`: byte offset of this chunk in the whole state.
    pub offset: u64,
    /// `SetState`: length of the whole state in bytes.
    pub total_len: u64,
    /// `SetUp` to the fluid: node count N of the mesh in the payload.
    pub node_count: u32,
    /// `SetUp` to the fluid: triangle count M of the mesh in the payload.
    pub triangle_count: u32,
}

/// User header of every response (slave → coordinator). 184 bytes, no padding.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "transport", derive(ZeroCopySend))]
#[cfg_attr(feature = "transport", type_name("flexswim::ResponseHeader"))]
#[repr(C)]
pub struct ResponseHeader {
    /// Always [`PROTOCOL_VERSION`] of the slave.
    pub protocol_version: u32,
    /// The [`MessageKind`] this answers.
    pub kind: u32,
    /// A [`Status`].
    pub status: u32,
    /// `DoStep` of the solid: substeps actually taken; `SetUp` of the solid: substeps it will
    /// take per step. Otherwise 0.
    pub substeps: u32,
    /// `DoStep`: the step answered.
    pub step: u64,
    /// `GetState`: offset of this chunk.
    pub offset: u64,
    /// `GetState`: length of the whole state in bytes.
    pub total_len: u64,
    /// Wall-clock nanoseconds the model spent on this request (excluding transport).
    pub compute_ns: u64,
    /// `SetUp` of the solid: node count N of the mesh in the payload.
    pub node_count: u32,
    /// `SetUp` of the solid: triangle count M of the mesh in the payload.
    pub triangle_count: u32,
    /// `DoStep`: diagnostics, see [`diag`].
    pub diagnostics: [f64; DIAGNOSTIC_SLOTS],
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A C peer declares these structs field by field, so their sizes must be the sums of
    /// their fields (no padding), as docs/PROTOCOL.md states.
    #[test]
    fn headers_have_the_documented_sizes() {
        assert_eq!(std::mem::size_of::<RequestHeader>(), 48);
        assert_eq!(
            std::mem::size_of::<ResponseHeader>(),
            56 + 8 * DIAGNOSTIC_SLOTS
        );
        assert_eq!(std::mem::align_of::<ResponseHeader>(), 8);
    }

    #[test]
    fn kinds_round_trip() {
        for k in 1..=7 {
            assert_eq!(MessageKind::from_u32(k).unwrap() as u32, k);
        }
        assert!(MessageKind::from_u32(0).is_none());
        assert!(MessageKind::from_u32(8).is_none());
        for s in 0..=6 {
            assert_eq!(Status::from_u32(s) as u32, s);
        }
    }
}
