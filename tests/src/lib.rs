//! Cross-crate and multi-process system tests live in `tests/tests/`; this library only
//! holds helpers they share (locating the built binaries, unique temporary directories).
