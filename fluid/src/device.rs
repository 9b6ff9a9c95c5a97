//! [`LevelDevice`]: a fluid level resident on another device (the GPU backend), as the
//! surface solver drives it: the bulk step runs there; the boundary conditions gather the
//! few nodes they need to the host, run the CPU's code on them ([`crate::boundary`]) and
//! scatter back what they wrote (docs/method.md, "The GPU backend").

use crate::boundary::GatheredNodes;
use crate::error::FluidError;
use crate::level::Level;
use crate::moments::FieldStats;
use crate::real::Stored;

/// A periodic level of `T` populations held by a device.
pub trait LevelDevice<T: Stored>: std::fmt::Debug + Send {
    /// The device, in words (for messages).
    fn name(&self) -> String;
    /// Steps taken.
    fn steps(&self) -> u64;
    /// One stream–collide step of every node.
    fn stream_collide(&mut self) -> Result<(), FluidError>;
    /// Fills `nodes` with the chosen nodes' incoming populations at the current step.
    fn gather(&mut self, nodes: &mut GatheredNodes<T>) -> Result<(), FluidError>;
    /// Writes back the values written into `nodes` since it was gathered.
    fn scatter(&mut self, nodes: &GatheredNodes<T>) -> Result<(), FluidError>;
    /// The field sweep of [`Level::field_stats`] over every node (Σ ρu, largest |u|, the
    /// first node with NaN or Mach above the limit), computed where the level is.
    fn field_stats(&mut self) -> Result<FieldStats, FluidError>;
    /// The whole level into `level` (same grid), step count included.
    fn download(&self, level: &mut Level<T>) -> Result<(), FluidError>;
    /// The whole of `level` (same grid) onto the device, step count included.
    fn upload(&mut self, level: &Level<T>) -> Result<(), FluidError>;
}
