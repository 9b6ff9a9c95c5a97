//! The two 16-bit population formats of Lehmann et al. (2022), computed in f32
//! (docs/method.md, "16-bit population storage", eqs. H1–H3).
//!
//! Both store the deviation g_i = f_i − a_i ρ0, as f32 does, whose magnitude stays below ~2/3
//! in any flow the solver accepts:
//!
//! - [`F16s`]: IEEE 754 binary16 of g · 2¹⁵ (eq. H1). The scale moves the format's range
//!   (±65504) onto |g| < 2 and its subnormal threshold from 6.1e-5 down to 1.9e-9, so the
//!   relative rounding error is 2⁻¹¹ for every |g| the flow produces.
//! - [`F16c`]: a 1-4-11 format (sign, 4 exponent bits with bias 15, 11 mantissa bits), no
//!   scale (eq. H2): range ±1.9995, relative error 2⁻¹² above 6.1e-5 and an absolute one of
//!   2⁻²⁶ below. It has no infinities or NaN: larger values and NaN saturate to ±1.9995, so a
//!   blow-up shows as a Mach-limit violation rather than as a non-finite value.
//!
//! Both round to nearest, ties to even. The conversions are written here, branch-free, rather
//! than taken from the `half` crate: they run inside the kernel's vector loops and the field
//! sweeps, where a call with run-time feature dispatch per value would not vectorise. The
//! tests check them bit for bit against `half` (binary16) and against exact rational
//! rounding (1-4-11), and the x86 F16C path against the portable one.

use super::{load_each, store_each, Stored, AVX2, AVX512};

/// 2¹⁵, the scale of [`F16s`] (eq. H1).
pub(crate) const SCALE: f32 = 32768.0;

/// Population stored as IEEE binary16 of g · 2¹⁵ (FP16S of Lehmann et al. 2022).
#[derive(Clone, Copy, Default, PartialEq, Eq, Debug)]
#[repr(transparent)]
pub struct F16s(pub u16);

/// Population stored in the 1-4-11 format (FP16C of Lehmann et al. 2022).
#[derive(Clone, Copy, Default, PartialEq, Eq, Debug)]
#[repr(transparent)]
pub struct F16c(pub u16);

/// Both formats have exponent bias 15 and keep `23 − DROP` of f32's 23 mantissa bits
/// (DROP = 13 for binary16, 12 for 1-4-11). The helpers below hold what they share.
///
/// Widening: the sign moved to f32's place, the magnitude bits moved into f32's fields, and
/// the finite value's f32 bits. A normal code only needs its exponent rebiased (15 → 127), an
/// integer addition; a subnormal one is its mantissa, an exact integer, times the format's
/// subnormal spacing 2^(DROP − 37). Both are exact, and neither touches an f32 subnormal
/// (multiplying the moved bits by 2¹¹² would, for every |g| < 6.1e-5, and subnormal operands
/// cost a microcode assist per value on x86: the 1-4-11 kernel ran at a tenth of its speed).
#[inline(always)]
fn widen_parts<const DROP: u32>(h: u16) -> (u32, u32, u32) {
    let h = u32::from(h);
    let sign = (h & 0x8000) << 16;
    let m = h & 0x7FFF;
    let shifted = m << DROP;
    let finite = if m < (1 << (23 - DROP)) {
        (m as f32 * f32::from_bits((DROP + 127 - 37) << 23)).to_bits()
    } else {
        shifted + (112 << 23)
    };
    (sign, shifted, finite)
}

/// Narrowing: the sign in the format's place, |x| as f32 bits, and |x| rounded to nearest even
/// as a normal code and as a subnormal code (each right only in its own range).
#[inline(always)]
fn narrow_parts<const DROP: u32>(x: f32) -> (u32, u32, u32, u32) {
    let b = x.to_bits();
    let sign = (b >> 16) & 0x8000;
    let a = b & 0x7FFF_FFFF;
    // Rebias the exponent (127 → 15) and round away the low DROP bits, ties to the even
    // neighbour. A carry out of the mantissa correctly bumps the exponent.
    let half_ulp = (1 << (DROP - 1)) - 1;
    let normal = a
        .wrapping_sub(112 << 23)
        .wrapping_add(half_ulp + ((a >> DROP) & 1))
        >> DROP;
    // Below 2⁻¹⁴ the result is subnormal: adding 2^(DROP − 14), whose ulp is the format's
    // subnormal spacing (2⁻²⁴, 2⁻²⁵), lets the FPU round; the low bits of the sum are then the
    // result's mantissa.
    let magic = (113 + DROP) << 23;
    let subnormal = (f32::from_bits(a) + f32::from_bits(magic))
        .to_bits()
        .wrapping_sub(magic);
    (sign, a, normal, subnormal)
}

/// IEEE binary16 bits → f32, exact. Overflowed values and NaN come back as ±inf and NaN.
#[inline(always)]
pub fn ieee16_to_f32(h: u16) -> f32 {
    let (sign, shifted, finite) = widen_parts::<13>(h);
    let mag = if h & 0x7C00 == 0x7C00 {
        shifted | 0x7F80_0000
    } else {
        finite
    };
    f32::from_bits(mag | sign)
}

/// f32 → IEEE binary16 bits, round to nearest even; beyond the range ±inf, NaN a quiet NaN.
#[inline(always)]
pub fn f32_to_ieee16(x: f32) -> u16 {
    let (sign, a, normal, subnormal) = narrow_parts::<13>(x);
    let beyond = if a > 0x7F80_0000 { 0x7E00 } else { 0x7C00 };
    let mag = if a >= (143 << 23) {
        beyond
    } else if a < (113 << 23) {
        subnormal
    } else {
        normal
    };
    (mag | sign) as u16
}

/// 1-4-11 bits → f32, exact.
#[inline(always)]
pub fn fp16c_to_f32(h: u16) -> f32 {
    let (sign, _, finite) = widen_parts::<12>(h);
    f32::from_bits(finite | sign)
}

/// f32 → 1-4-11 bits, round to nearest even; beyond ±1.9995 and NaN saturate to ±1.9995.
#[inline(always)]
pub fn f32_to_fp16c(x: f32) -> u16 {
    let (sign, a, normal, subnormal) = narrow_parts::<12>(x);
    let mag = if a >= (128 << 23) {
        0x7FFF
    } else if a < (113 << 23) {
        subnormal
    } else {
        normal.min(0x7FFF)
    };
    (mag | sign) as u16
}

impl Stored for F16s {
    type Compute = f32;
    const BYTES: usize = 2;
    const NAME: &'static str = "f16s";
    #[inline(always)]
    fn widen(self) -> f32 {
        ieee16_to_f32(self.0) * (1.0 / SCALE)
    }
    #[inline(always)]
    fn narrow(v: f32) -> Self {
        F16s(f32_to_ieee16(v * SCALE))
    }

    #[inline(always)]
    unsafe fn load<const N: usize, const HW: u32>(p: *const Self) -> [f32; N] {
        #[cfg(target_arch = "x86_64")]
        if HW >= AVX2 && N.is_multiple_of(8) {
            use std::arch::x86_64::*;
            let mut out = [0.0f32; N];
            for k in (0..N).step_by(8) {
                // SAFETY: p + k .. p + k + 8 is readable by the contract; F16C is enabled
                // in the caller when HW is AVX2 or wider.
                unsafe {
                    let h = _mm_loadu_si128(p.add(k).cast());
                    let v = _mm256_mul_ps(_mm256_cvtph_ps(h), _mm256_set1_ps(1.0 / SCALE));
                    _mm256_storeu_ps(out.as_mut_ptr().add(k), v);
                }
            }
            return out;
        }
        // SAFETY: by the contract.
        unsafe { load_each(p) }
    }

    #[inline(always)]
    unsafe fn store<const N: usize, const HW: u32>(v: [f32; N], p: *mut Self) {
        #[cfg(target_arch = "x86_64")]
        if HW >= AVX2 && N.is_multiple_of(8) {
            use std::arch::x86_64::*;
            for k in (0..N).step_by(8) {
                // SAFETY: as in `load`; p + k .. p + k + 8 is writable by the contract.
                unsafe {
                    let x =
                        _mm256_mul_ps(_mm256_loadu_ps(v.as_ptr().add(k)), _mm256_set1_ps(SCALE));
                    let h = _mm256_cvtps_ph::<_MM_FROUND_TO_NEAREST_INT>(x);
                    _mm_storeu_si128(p.add(k).cast(), h);
                }
            }
            return;
        }
        // SAFETY: by the contract.
        unsafe { store_each(v, p) }
    }
}

impl Stored for F16c {
    type Compute = f32;
    const BYTES: usize = 2;
    const NAME: &'static str = "f16c";
    #[inline(always)]
    fn widen(self) -> f32 {
        fp16c_to_f32(self.0)
    }
    #[inline(always)]
    fn narrow(v: f32) -> Self {
        F16c(f32_to_fp16c(v))
    }

    #[inline(always)]
    unsafe fn load<const N: usize, const HW: u32>(p: *const Self) -> [f32; N] {
        #[cfg(target_arch = "x86_64")]
        if HW >= AVX512 && N.is_multiple_of(16) {
            let mut out = [0.0f32; N];
            for k in (0..N).step_by(16) {
                // SAFETY: p + k .. p + k + 16 is readable by the contract; AVX-512F is enabled
                // in the caller when HW is AVX512.
                unsafe { avx512::fp16c_to_f32x16(p.add(k).cast(), out.as_mut_ptr().add(k)) };
            }
            return out;
        }
        #[cfg(target_arch = "x86_64")]
        if HW >= AVX2 && N.is_multiple_of(8) {
            let mut out = [0.0f32; N];
            for k in (0..N).step_by(8) {
                // SAFETY: p + k .. p + k + 8 is readable by the contract; AVX2 is enabled in
                // the caller when HW is AVX2 or wider.
                unsafe { avx2::fp16c_to_f32x8(p.add(k).cast(), out.as_mut_ptr().add(k)) };
            }
            return out;
        }
        // SAFETY: by the contract.
        unsafe { load_each(p) }
    }

    #[inline(always)]
    unsafe fn store<const N: usize, const HW: u32>(v: [f32; N], p: *mut Self) {
        #[cfg(target_arch = "x86_64")]
        if HW >= AVX512 && N.is_multiple_of(16) {
            for k in (0..N).step_by(16) {
                // SAFETY: as in `load`; p + k .. p + k + 16 is writable by the contract.
                unsafe { avx512::f32x16_to_fp16c(v.as_ptr().add(k), p.add(k).cast()) };
            }
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if HW >= AVX2 && N.is_multiple_of(8) {
            for k in (0..N).step_by(8) {
                // SAFETY: as in `load`; p + k .. p + k + 8 is writable by the contract.
                unsafe { avx2::f32x8_to_fp16c(v.as_ptr().add(k), p.add(k).cast()) };
            }
            return;
        }
        // SAFETY: by the contract.
        unsafe { store_each(v, p) }
    }
}

/// The 1-4-11 conversions of [`fp16c_to_f32`] and [`f32_to_fp16c`], eight values at a time
/// in AVX2 integer operations (there is no hardware conversion for this format): the same
/// steps, so the same bits. They carry their own `target_feature`, so that a caller without
/// it (a closure inside an AVX2 function does not inherit its features) makes one call per
/// eight values instead of one per intrinsic; within AVX2 callers they inline.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    /// # Safety
    /// The CPU must support AVX2; `src .. src + 8` readable, `dst .. dst + 8` writable.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub unsafe fn fp16c_to_f32x8(src: *const u16, dst: *mut f32) {
        // SAFETY: by the contract.
        unsafe {
            let h = _mm256_cvtepu16_epi32(_mm_loadu_si128(src.cast()));
            let sign = _mm256_slli_epi32::<16>(_mm256_and_si256(h, _mm256_set1_epi32(0x8000)));
            let m = _mm256_and_si256(h, _mm256_set1_epi32(0x7FFF));
            let normal = _mm256_add_epi32(_mm256_slli_epi32::<12>(m), _mm256_set1_epi32(112 << 23));
            let spacing = _mm256_castsi256_ps(_mm256_set1_epi32((12 + 127 - 37) << 23));
            let sub = _mm256_castps_si256(_mm256_mul_ps(_mm256_cvtepi32_ps(m), spacing));
            let tiny = _mm256_cmpgt_epi32(_mm256_set1_epi32(1 << 11), m);
            let mag = _mm256_blendv_epi8(normal, sub, tiny);
            _mm256_storeu_si256(dst.cast(), _mm256_or_si256(mag, sign));
        }
    }

    /// # Safety
    /// As [`fp16c_to_f32x8`].
    #[inline]
    #[target_feature(enable = "avx2")]
    pub unsafe fn f32x8_to_fp16c(src: *const f32, dst: *mut u16) {
        // SAFETY: by the contract.
        unsafe {
            let b = _mm256_castps_si256(_mm256_loadu_ps(src));
            let sign = _mm256_and_si256(_mm256_srli_epi32::<16>(b), _mm256_set1_epi32(0x8000));
            let a = _mm256_and_si256(b, _mm256_set1_epi32(0x7FFF_FFFF));
            let odd = _mm256_and_si256(_mm256_srli_epi32::<12>(a), _mm256_set1_epi32(1));
            let bias = _mm256_set1_epi32(0x7FF - (112 << 23));
            let normal = _mm256_srli_epi32::<12>(_mm256_add_epi32(_mm256_add_epi32(a, bias), odd));
            // Beyond the range (and NaN) `normal` only grows, so the clamp saturates it too.
            let normal = _mm256_min_epu32(normal, _mm256_set1_epi32(0x7FFF));
            let quarter = _mm256_set1_ps(0.25);
            let sub = _mm256_sub_epi32(
                _mm256_castps_si256(_mm256_add_ps(_mm256_castsi256_ps(a), quarter)),
                _mm256_set1_epi32(125 << 23),
            );
            let tiny = _mm256_cmpgt_epi32(_mm256_set1_epi32(113 << 23), a);
            let mag = _mm256_blendv_epi8(normal, sub, tiny);
            let out = _mm256_or_si256(mag, sign);
            // 32 → 16 bits: pack within each 128-bit half, then put the halves' results together.
            let packed = _mm256_packus_epi32(out, out);
            let ordered = _mm256_permute4x64_epi64::<0b1000>(packed);
            _mm_storeu_si128(dst.cast(), _mm256_castsi256_si128(ordered));
        }
    }
}

/// The same 1-4-11 conversions sixteen values at a time in AVX-512F integer operations (the
/// kernel's AVX-512 rows hold sixteen f32 per register): the same steps as [`avx2`], so the
/// same bits.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use std::arch::x86_64::*;

    /// # Safety
    /// The CPU must support AVX-512F; `src .. src + 16` readable, `dst .. dst + 16` writable.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub unsafe fn fp16c_to_f32x16(src: *const u16, dst: *mut f32) {
        // SAFETY: by the contract.
        unsafe {
            let h = _mm512_cvtepu16_epi32(_mm256_loadu_si256(src.cast()));
            let sign = _mm512_slli_epi32::<16>(_mm512_and_si512(h, _mm512_set1_epi32(0x8000)));
            let m = _mm512_and_si512(h, _mm512_set1_epi32(0x7FFF));
            let normal = _mm512_add_epi32(_mm512_slli_epi32::<12>(m), _mm512_set1_epi32(112 << 23));
            let spacing = _mm512_castsi512_ps(_mm512_set1_epi32((12 + 127 - 37) << 23));
            let sub = _mm512_castps_si512(_mm512_mul_ps(_mm512_cvtepi32_ps(m), spacing));
            let tiny = _mm512_cmplt_epi32_mask(m, _mm512_set1_epi32(1 << 11));
            let mag = _mm512_mask_blend_epi32(tiny, normal, sub);
            _mm512_storeu_si512(dst.cast(), _mm512_or_si512(mag, sign));
        }
    }

    /// # Safety
    /// The CPU must support AVX-512F; `src .. src + 16` readable, `dst .. dst + 16` writable.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub unsafe fn f32x16_to_fp16c(src: *const f32, dst: *mut u16) {
        // SAFETY: by the contract.
        unsafe {
            let b = _mm512_castps_si512(_mm512_loadu_ps(src));
            let sign = _mm512_and_si512(_mm512_srli_epi32::<16>(b), _mm512_set1_epi32(0x8000));
            let a = _mm512_and_si512(b, _mm512_set1_epi32(0x7FFF_FFFF));
            let odd = _mm512_and_si512(_mm512_srli_epi32::<12>(a), _mm512_set1_epi32(1));
            let bias = _mm512_set1_epi32(0x7FF - (112 << 23));
            let normal = _mm512_srli_epi32::<12>(_mm512_add_epi32(_mm512_add_epi32(a, bias), odd));
            // Beyond the range (and NaN) `normal` only grows, so the clamp saturates it too.
            let normal = _mm512_min_epu32(normal, _mm512_set1_epi32(0x7FFF));
            let quarter = _mm512_set1_ps(0.25);
            let sub = _mm512_sub_epi32(
                _mm512_castps_si512(_mm512_add_ps(_mm512_castsi512_ps(a), quarter)),
                _mm512_set1_epi32(125 << 23),
            );
            let tiny = _mm512_cmplt_epi32_mask(a, _mm512_set1_epi32(113 << 23));
            let mag = _mm512_mask_blend_epi32(tiny, normal, sub);
            // 32 → 16 bits: every value fits (≤ 0xFFFF), so truncation is exact.
            let out = _mm512_cvtepi32_epi16(_mm512_or_si512(mag, sign));
            _mm256_storeu_si256(dst.cast(), out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::PLAIN;

    /// Every f32 whose rounding the tests must see: all binary16 / 1-4-11 values, the midpoints
    /// between neighbours (the ties) and one f32 ulp either side of each, plus a spread of others.
    fn probes(to_f32: impl Fn(u16) -> f32) -> Vec<f32> {
        let mut v = Vec::new();
        for h in 0..0x7FFFu16 {
            let a = to_f32(h);
            let b = to_f32(h + 1);
            if !a.is_finite() || !b.is_finite() {
                continue;
            }
            let mid = ((f64::from(a) + f64::from(b)) / 2.0) as f32;
            for x in [
                a,
                mid,
                f32::from_bits(mid.to_bits() - 1),
                f32::from_bits(mid.to_bits() + 1),
            ] {
                v.push(x);
                v.push(-x);
            }
        }
        let mut s = 0x9E37_79B9u32;
        for _ in 0..200_000 {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            v.push(f32::from_bits(s));
        }
        v.extend([
            0.0,
            -0.0,
            1.0,
            2.0,
            65504.0,
            65520.0,
            1e30,
            f32::INFINITY,
            f32::NAN,
        ]);
        v
    }

    /// The binary16 conversions agree bit for bit with the `half` crate, both ways.
    #[test]
    fn ieee16_matches_the_half_crate() {
        for h in 0..=u16::MAX {
            let want = half::f16::from_bits(h).to_f32();
            let got = ieee16_to_f32(h);
            if want.is_nan() {
                assert!(got.is_nan(), "{h:#06x}");
            } else {
                assert_eq!(got.to_bits(), want.to_bits(), "{h:#06x}");
            }
        }
        for x in probes(ieee16_to_f32) {
            let want = half::f16::from_f32(x).to_bits();
            let got = f32_to_ieee16(x);
            if x.is_nan() {
                assert_eq!(got & 0x7C00, 0x7C00);
                assert_ne!(got & 0x3FF, 0);
            } else {
                assert_eq!(got, want, "{x:e} ({:#010x})", x.to_bits());
            }
        }
    }

    /// The value of 1-4-11 bits from the format's definition (eq. H2), in f64.
    fn fp16c_value(h: u16) -> f64 {
        let e = i32::from((h >> 11) & 0xF);
        let m = f64::from(h & 0x7FF);
        let mag = if e == 0 {
            m * 2f64.powi(-25)
        } else {
            (1.0 + m / 2048.0) * 2f64.powi(e - 15)
        };
        if h & 0x8000 != 0 {
            -mag
        } else {
            mag
        }
    }

    /// 1-4-11 widening is the format's definition; narrowing picks the nearest code (the even
    /// one on a tie), saturating beyond the range.
    #[test]
    fn fp16c_rounds_to_the_nearest_code() {
        for h in 0..=u16::MAX {
            assert_eq!(f64::from(fp16c_to_f32(h)), fp16c_value(h), "{h:#06x}");
        }
        let values: Vec<f64> = (0..0x8000u16).map(fp16c_value).collect();
        for x in probes(fp16c_to_f32) {
            let got = f32_to_fp16c(x);
            if x.is_nan() || x.abs() >= 2.0 {
                assert_eq!(got & 0x7FFF, 0x7FFF, "{x:e}");
                continue;
            }
            // The nearest of the (sign-matched) codes by exact f64 comparison.
            let target = f64::from(x).abs();
            let lo = (values.partition_point(|&v| v <= target) - 1) as u16;
            let hi = (lo + 1).min(0x7FFF);
            let (dl, dh) = (target - fp16c_value(lo), fp16c_value(hi) - target);
            let pick = if hi == lo || dl < dh || (dl == dh && lo.is_multiple_of(2)) {
                lo
            } else {
                hi
            };
            assert_eq!(got & 0x7FFF, pick, "{x:e}");
            if got & 0x7FFF != 0 {
                assert_eq!(got & 0x8000 != 0, x.is_sign_negative(), "{x:e}");
            }
        }
    }

    /// The hardware paths (F16C for f16s, AVX2 and AVX-512 integer code for f16c) give the
    /// portable paths' bits: loads of every code, stores of every probe, 8 to 32 at a time.
    #[test]
    fn hardware_conversion_equals_the_portable_one() {
        #[cfg(target_arch = "x86_64")]
        {
            // One pair of helpers per instruction set, each compiled with its features (the
            // conversions inline only into callers that have them).
            macro_rules! helpers {
                ($loads:ident, $stores:ident, $features:literal, $hw:expr) => {
                    #[target_feature(enable = $features)]
                    unsafe fn $loads<S: Stored<Compute = f32>, const N: usize>(
                        p: &[S],
                    ) -> [[u32; N]; 2] {
                        // SAFETY: p holds at least N values; features checked by the caller.
                        let (hw, sw) = unsafe {
                            (
                                S::load::<N, { $hw }>(p.as_ptr()),
                                S::load::<N, PLAIN>(p.as_ptr()),
                            )
                        };
                        [hw.map(f32::to_bits), sw.map(f32::to_bits)]
                    }
                    #[target_feature(enable = $features)]
                    unsafe fn $stores<S: Stored<Compute = f32>, const N: usize>(
                        v: [f32; N],
                    ) -> [[S; N]; 2] {
                        let mut out = [[S::default(); N]; 2];
                        // SAFETY: both hold N values; features checked by the caller.
                        unsafe {
                            S::store::<N, { $hw }>(v, out[0].as_mut_ptr());
                            S::store::<N, PLAIN>(v, out[1].as_mut_ptr());
                        }
                        out
                    }
                };
            }
            helpers!(loads_avx2, stores_avx2, "avx2,f16c", AVX2);
            helpers!(loads_avx512, stores_avx512, "avx512f,avx2,f16c", AVX512);
            fn check<S: Stored<Compute = f32>>(
                code: fn(u16) -> S,
                finite: fn(u16) -> bool,
                wide: bool,
            ) {
                let codes: Vec<S> = (0..=u16::MAX).filter(|&h| finite(h)).map(code).collect();
                for w in codes.chunks_exact(32) {
                    // SAFETY: features detected by the caller (AVX-512 only when `wide`).
                    unsafe {
                        let [hw, sw] = loads_avx2::<S, 16>(w);
                        assert_eq!(hw, sw, "{}", S::NAME);
                        let [hw, sw] = loads_avx2::<S, 8>(w);
                        assert_eq!(hw, sw, "{}", S::NAME);
                        if wide {
                            let [hw, sw] = loads_avx512::<S, 32>(w);
                            assert_eq!(hw, sw, "{} AVX-512", S::NAME);
                            let [hw, sw] = loads_avx512::<S, 16>(w);
                            assert_eq!(hw, sw, "{} AVX-512", S::NAME);
                        }
                    }
                }
                let xs = probes(|h| code(h).widen());
                for w in xs.chunks_exact(16) {
                    let v: [f32; 16] = std::array::from_fn(|i| w[i]);
                    if S::NAME == "f16s" && v.iter().any(|x| x.is_nan()) {
                        // NaN payloads may differ; that the result is NaN is checked above.
                        continue;
                    }
                    // SAFETY: features detected by the caller (AVX-512 only when `wide`).
                    unsafe {
                        let [hw, sw] = stores_avx2::<S, 16>(v);
                        assert_eq!(hw, sw, "{} {v:?}", S::NAME);
                        if wide {
                            let [hw, sw] = stores_avx512::<S, 16>(v);
                            assert_eq!(hw, sw, "{} AVX-512 {v:?}", S::NAME);
                        }
                    }
                }
            }
            if std::arch::is_x86_feature_detected!("f16c")
                && std::arch::is_x86_feature_detected!("avx2")
            {
                let wide = std::arch::is_x86_feature_detected!("avx512f");
                check(F16s, |h| h & 0x7C00 != 0x7C00, wide);
                check(F16c, |_| true, wide);
            }
        }
    }

    /// Stored values round-trip through the compute type unchanged, so a node that only
    /// streams keeps its bits.
    #[test]
    fn widen_then_narrow_is_the_identity() {
        for h in 0..=u16::MAX {
            if h & 0x7C00 != 0x7C00 {
                assert_eq!(F16s::narrow(F16s(h).widen()), F16s(h));
            }
            let c = F16c::narrow(F16c(h).widen());
            assert!(c == F16c(h) || (h & 0x7FFF == 0 && c.0 & 0x7FFF == 0));
        }
    }
}
