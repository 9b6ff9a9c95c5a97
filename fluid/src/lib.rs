//! The `fluid` crate (see DESIGN in README.md for what it owns).
