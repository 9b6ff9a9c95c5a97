//! The slave lifecycle (FMI 3.0 co-simulation in spirit): which request is allowed in which
//! state. Both the slave-side server and the coordinator-side proxies enforce it.

use super::MessageKind;

/// Where a slave is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LifecycleState {
    /// Process running, no model yet: only `Instantiate` (or `Terminate`) is allowed.
    Started,
    /// Model built from the spec: `SetUp` next.
    Instantiated,
    /// Mesh exchanged: `DoStep`, `GetState`, `SetState`, `ShiftFrame`, `Terminate`.
    Ready,
    /// Released; nothing more is answered.
    Terminated,
}

/// A request that is not allowed in the current state.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("{kind:?} is not allowed in state {state:?}")]
pub struct LifecycleError {
    /// The refused request.
    pub kind: MessageKind,
    /// The state it arrived in.
    pub state: LifecycleState,
}

impl LifecycleState {
    /// The state after `kind` succeeds here, or why `kind` is refused.
    pub fn after(self, kind: MessageKind) -> Result<LifecycleState, LifecycleError> {
        use LifecycleState::*;
        use MessageKind as K;
        match (self, kind) {
            (Started, K::Instantiate) => Ok(Instantiated),
            (Instantiated, K::SetUp) => Ok(Ready),
            (Ready, K::DoStep | K::GetState | K::SetState | K::ShiftFrame) => Ok(Ready),
            (Started | Instantiated | Ready, K::Terminate) => Ok(Terminated),
            (state, kind) => Err(LifecycleError { kind, state }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_documented_order_is_the_only_one() {
        let s = LifecycleState::Started;
        assert!(s.after(MessageKind::DoStep).is_err());
        let s = s.after(MessageKind::Instantiate).unwrap();
        assert!(s.after(MessageKind::Instantiate).is_err());
        assert!(s.after(MessageKind::GetState).is_err());
        assert!(s.after(MessageKind::ShiftFrame).is_err());
        let s = s.after(MessageKind::SetUp).unwrap();
        assert_eq!(s.after(MessageKind::ShiftFrame), Ok(LifecycleState::Ready));
        assert_eq!(s.after(MessageKind::DoStep), Ok(LifecycleState::Ready));
        assert!(s.after(MessageKind::SetUp).is_err());
        let s = s.after(MessageKind::Terminate).unwrap();
        assert!(s.after(MessageKind::Terminate).is_err());
    }
}
