//! The FMI-3-like lifecycle trait every slave (fluid, solid, other structural models) implements.
