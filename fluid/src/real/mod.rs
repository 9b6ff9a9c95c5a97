//! The number types of the populations: [`Real`], what the kernels compute in (`f32` or
//! `f64`), and [`Stored`], what a grid level keeps in memory (those two, or a 16-bit format of
//! [`sixteen`] computed in f32).

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// A floating-point type the kernels are generic over. Populations are stored as deviations
/// from the rest weights (f_i − a_i ρ0), which keeps `f32` accurate at τ_LB ≈ 0.509.
pub trait Real:
    Copy
    + Send
    + Sync
    + Default
    + PartialOrd
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + 'static
{
    /// Bytes per stored value.
    const BYTES: usize;
    /// Name used in output (`f32` / `f64`).
    const NAME: &'static str;
    /// Conversion from f64 (rounding for f32).
    fn from_f64(v: f64) -> Self;
    /// Widening conversion to f64.
    fn to_f64(self) -> f64;
    /// `self * a + b` with one rounding: one instruction where the target has FMA, a
    /// correctly rounded library call elsewhere, so every path gives the same bits.
    fn mul_add(self, a: Self, b: Self) -> Self;
}

impl Real for f32 {
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        f32::mul_add(self, a, b)
    }
    const BYTES: usize = 4;
    const NAME: &'static str = "f32";
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}

impl Real for f64 {
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        f64::mul_add(self, a, b)
    }
    const BYTES: usize = 8;
    const NAME: &'static str = "f64";
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
}

/// How populations are held in memory: the two compute types as themselves, or one of the two
/// 16-bit formats of [`sixteen`], which are widened to f32 on every load and rounded back on
/// every store. Everything a grid level does goes through this trait; arithmetic happens only
/// on [`Stored::Compute`].
pub trait Stored: Copy + Send + Sync + Default + PartialEq + std::fmt::Debug + 'static {
    /// The type loads widen to and stores round from.
    type Compute: Real;
    /// Bytes per stored value.
    const BYTES: usize;
    /// Name used in output and in `fluid.precision` (`f32`, `f64`, `f16s`, `f16c`).
    const NAME: &'static str;
    /// The stored value as a compute value (exact).
    fn widen(self) -> Self::Compute;
    /// A compute value rounded to the storage format.
    fn narrow(v: Self::Compute) -> Self;

    /// The stored value in f64 (exact).
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self.widen().to_f64()
    }

    /// `v` rounded to the storage format (through the compute type).
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        Self::narrow(Self::Compute::from_f64(v))
    }

    /// `N` consecutive stored values from `p`, widened. `HW` names the instructions the caller
    /// runs with ([`PLAIN`], [`AVX2`] or [`AVX512`]); formats that have a vector conversion
    /// for those instructions use it (f16s stays at 256 bits: docs/method.md, "On a
    /// memory-bound VM"), with the same bits as the portable one.
    ///
    /// # Safety
    /// `p .. p + N` must be readable; `HW` only what the CPU has.
    #[inline(always)]
    unsafe fn load<const N: usize, const HW: u32>(p: *const Self) -> [Self::Compute; N] {
        // SAFETY: by the contract.
        unsafe { load_each(p) }
    }

    /// Rounds `v` to the format and writes it to `p .. p + N`.
    ///
    /// # Safety
    /// `p .. p + N` must be writable and unaliased; `HW` as for [`Stored::load`].
    #[inline(always)]
    unsafe fn store<const N: usize, const HW: u32>(v: [Self::Compute; N], p: *mut Self) {
        // SAFETY: by the contract.
        unsafe { store_each(v, p) }
    }
}

/// `HW` of [`Stored::load`] and [`Stored::store`]: no vector instructions assumed.
pub const PLAIN: u32 = 0;
/// `HW`: the caller enabled AVX2, FMA and F16C (256-bit registers).
pub const AVX2: u32 = 256;
/// `HW`: the caller enabled AVX-512F as well (512-bit registers, the kernel's AVX-512 rows):
/// the 1-4-11 conversions then take sixteen values per instruction instead of eight.
pub const AVX512: u32 = 512;

/// [`Stored::load`] value by value through [`Stored::widen`]: the portable path, which the
/// formats with a hardware path fall back to.
///
/// # Safety
/// `p .. p + N` must be readable.
#[inline(always)]
pub(crate) unsafe fn load_each<S: Stored, const N: usize>(p: *const S) -> [S::Compute; N] {
    let mut out = [S::Compute::default(); N];
    for (k, o) in out.iter_mut().enumerate() {
        // SAFETY: by the contract.
        *o = unsafe { p.add(k).read_unaligned() }.widen();
    }
    out
}

/// [`Stored::store`] value by value through [`Stored::narrow`].
///
/// # Safety
/// `p .. p + N` must be writable and unaliased.
#[inline(always)]
pub(crate) unsafe fn store_each<S: Stored, const N: usize>(v: [S::Compute; N], p: *mut S) {
    for (k, &x) in v.iter().enumerate() {
        // SAFETY: by the contract.
        unsafe { p.add(k).write_unaligned(S::narrow(x)) };
    }
}

macro_rules! stored_as_itself {
    ($t:ty) => {
        impl Stored for $t {
            type Compute = $t;
            const BYTES: usize = <$t as Real>::BYTES;
            const NAME: &'static str = <$t as Real>::NAME;
            #[inline(always)]
            fn widen(self) -> $t {
                self
            }
            #[inline(always)]
            fn narrow(v: $t) -> $t {
                v
            }
            #[inline(always)]
            unsafe fn load<const N: usize, const HW: u32>(p: *const $t) -> [$t; N] {
                // SAFETY: by the contract; no alignment is assumed.
                unsafe { std::ptr::read_unaligned(p.cast()) }
            }
            #[inline(always)]
            unsafe fn store<const N: usize, const HW: u32>(v: [$t; N], p: *mut $t) {
                // SAFETY: by the contract; no alignment is assumed.
                unsafe { std::ptr::write_unaligned(p.cast(), v) }
            }
        }
    };
}
stored_as_itself!(f32);
stored_as_itself!(f64);

pub mod sixteen;
pub use sixteen::{F16c, F16s};
