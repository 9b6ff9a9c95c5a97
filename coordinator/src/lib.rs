//! The `coordinator` crate (see DESIGN in README.md for what it owns).
