//! [`GpuStored`]: the population formats the GPU backend stores, as the host writes and reads
//! their bytes and as the shader loads and stores them: f32, and f16s (IEEE binary16 of the
//! deviation times 2¹⁵, eq. H1) where the device has 16-bit shader arithmetic and storage
//! (wgpu's `SHADER_F16`). f16c has no device type: packing two codes into one 32-bit word
//! would race under the AA pattern's scattered writes, so it stays on the CPU.

use crate::real::sixteen::SCALE;
use crate::real::{F16s, Stored};

/// A storage format of the GPU backend.
pub trait GpuStored: Stored<Compute = f32> {
    /// The WGSL element type of the population arrays.
    const WGSL: &'static str;
    /// Whether the shader needs `enable f16;` and the device `SHADER_F16`.
    const NEEDS_F16: bool;
    /// The stored value's little-endian bytes.
    fn to_bytes(self, out: &mut Vec<u8>);
    /// The value at element `k` of `bytes`.
    fn from_bytes(bytes: &[u8], k: usize) -> Self;
    /// WGSL turning a loaded element `e` into the f32 deviation.
    fn wgsl_load(e: &str) -> String;
    /// WGSL turning the f32 deviation `e` into the element to store.
    fn wgsl_store(e: &str) -> String;
}

impl GpuStored for f32 {
    const WGSL: &'static str = "f32";
    const NEEDS_F16: bool = false;
    fn to_bytes(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
    fn from_bytes(bytes: &[u8], k: usize) -> Self {
        f32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().expect("4 bytes"))
    }
    fn wgsl_load(e: &str) -> String {
        e.to_string()
    }
    fn wgsl_store(e: &str) -> String {
        e.to_string()
    }
}

impl GpuStored for F16s {
    const WGSL: &'static str = "f16";
    const NEEDS_F16: bool = true;
    fn to_bytes(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.0.to_le_bytes());
    }
    fn from_bytes(bytes: &[u8], k: usize) -> Self {
        F16s(u16::from_le_bytes(
            bytes[2 * k..2 * k + 2].try_into().expect("2 bytes"),
        ))
    }
    // Eq. H1: the stored value is g · 2¹⁵; both scalings are exact (powers of two).
    fn wgsl_load(e: &str) -> String {
        format!("f32({e}) * {:?}", 1.0 / SCALE)
    }
    fn wgsl_store(e: &str) -> String {
        format!("f16({e} * {SCALE:?})")
    }
}
