//! The wire protocol between the coordinator and its slaves (see docs/PROTOCOL.md).
