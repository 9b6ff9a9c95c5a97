//! The fast stream-collide kernel: in-place AA-pattern streaming (Bailey et al. 2009) with the
//! collision of eqs. 6–7 vectorised across 16 nodes of a row, rayon over z planes.
//!
//! One array set, no second copy: an even step reads f_i at x from slot i and writes f_i* back
//! at x into slot ī; an odd step reads f_i at x from slot ī of x − c_i and writes f_i* into slot
//! i of x + c_i. Each population is read once and written once per update, the traffic floor
//! (NOTES.md). Odd steps touch neighbours, so the halo is filled before and folded after them
//! (crate::halo). Every memory location an odd-step node reads is one only that node writes,
//! so z planes run in parallel without races.

use crate::collision::{collide, Relaxation};
use crate::field::Populations;
use crate::lattice::{opposite, C, Q};
use crate::real::Real;
use rayon::prelude::*;

/// Nodes per vector chunk: two AVX-512 vectors of f32, four of f64.
const LANES: usize = 16;

#[derive(Clone, Copy)]
struct SyncPtr<T>(*mut T);
// SAFETY: the kernel hands each z plane to one task and every memory location is written by
// exactly one node (see the module doc), so sharing the base pointer cannot race.
unsafe impl<T> Send for SyncPtr<T> {}
unsafe impl<T> Sync for SyncPtr<T> {}

/// Runs one AA step on every interior node. `odd` selects the parity; an odd step needs the
/// halo filled before and folded after (the caller does both).
pub fn stream_collide<T: Real>(pop: &mut Populations<T>, relax: &Relaxation<T>, odd: bool) {
    let [nx, ny, nz] = pop.dims();
    let stride = pop.stride() as isize;
    let mut src = [0isize; Q];
    let mut dst = [0isize; Q];
    for q in 0..Q {
        let o = opposite(q) as isize;
        if odd {
            src[q] = o * stride - pop.offset(C[q]);
            dst[q] = q as isize * stride + pop.offset(C[q]);
        } else {
            src[q] = q as isize * stride;
            dst[q] = o * stride;
        }
    }
    let row_len = pop.padded()[0];
    let plane_len = row_len * pop.padded()[1];
    let base = SyncPtr(pop.raw_mut().as_mut_ptr());
    let relax = *relax;
    let simd = Simd::detect();
    (1..=nz).into_par_iter().for_each(move |z| {
        let base = base;
        for y in 1..=ny {
            let c0 = 1 + row_len * y + plane_len * z;
            // SAFETY: c0 .. c0+nx plus every src/dst offset stays inside the padded arrays
            // (offsets reach at most one node into the halo), and rows never race (module doc).
            unsafe { simd.row(base.0, c0, nx, &src, &dst, &relax) };
        }
    });
}

/// Which instruction set the row loop was compiled for, chosen once per call.
#[derive(Clone, Copy)]
enum Simd {
    Avx512,
    Avx2,
    Plain,
}

impl Simd {
    fn detect() -> Simd {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Simd::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Simd::Avx2;
            }
        }
        Simd::Plain
    }

    /// # Safety
    /// As [`row_generic`].
    #[inline]
    unsafe fn row<T: Real>(
        self,
        base: *mut T,
        c0: usize,
        n: usize,
        src: &[isize; Q],
        dst: &[isize; Q],
        p: &Relaxation<T>,
    ) {
        // SAFETY: forwarded contract; the feature variants run only where detected.
        unsafe {
            match self {
                #[cfg(target_arch = "x86_64")]
                Simd::Avx512 => row_avx512(base, c0, n, src, dst, p),
                #[cfg(target_arch = "x86_64")]
                Simd::Avx2 => row_avx2(base, c0, n, src, dst, p),
                _ => row_generic(base, c0, n, src, dst, p),
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn row_avx512<T: Real>(
    base: *mut T,
    c0: usize,
    n: usize,
    src: &[isize; Q],
    dst: &[isize; Q],
    p: &Relaxation<T>,
) {
    // SAFETY: forwarded contract.
    unsafe { row_generic(base, c0, n, src, dst, p) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn row_avx2<T: Real>(
    base: *mut T,
    c0: usize,
    n: usize,
    src: &[isize; Q],
    dst: &[isize; Q],
    p: &Relaxation<T>,
) {
    // SAFETY: forwarded contract.
    unsafe { row_generic(base, c0, n, src, dst, p) }
}

/// Collides one chunk of `LANES` nodes held as `f[q][lane]`.
#[inline(always)]
fn collide_chunk<T: Real>(f: &[[T; LANES]; Q], out: &mut [[T; LANES]; Q], p: &Relaxation<T>) {
    for l in 0..LANES {
        let mut g = [T::default(); Q];
        for q in 0..Q {
            g[q] = f[q][l];
        }
        let o = collide(&g, p);
        for q in 0..Q {
            out[q][l] = o[q];
        }
    }
}

/// Loads, collides and stores the `n` nodes of one row starting at padded cell `c0`.
///
/// # Safety
/// `base` must point to the population arrays; for every `q` and `0 <= x < n`,
/// `base + src[q] + c0 + x` and `base + dst[q] + c0 + x` must be in bounds, and no other thread
/// may touch those locations during the call.
#[inline(always)]
unsafe fn row_generic<T: Real>(
    base: *mut T,
    c0: usize,
    n: usize,
    src: &[isize; Q],
    dst: &[isize; Q],
    p: &Relaxation<T>,
) {
    let mut f = [[T::default(); LANES]; Q];
    let mut out = [[T::default(); LANES]; Q];
    let mut x = 0;
    while x < n {
        let m = (n - x).min(LANES);
        let at = (c0 + x) as isize;
        // SAFETY: in bounds by the function's contract.
        unsafe {
            if m == LANES {
                for (fq, &sq) in f.iter_mut().zip(src) {
                    let s = base.offset(sq + at);
                    for (l, v) in fq.iter_mut().enumerate() {
                        *v = *s.add(l);
                    }
                }
            } else {
                for (fq, &sq) in f.iter_mut().zip(src) {
                    let s = base.offset(sq + at);
                    for (l, v) in fq.iter_mut().enumerate() {
                        *v = if l < m { *s.add(l) } else { T::default() };
                    }
                }
            }
        }
        collide_chunk(&f, &mut out, p);
        // SAFETY: as above; all loads of this chunk are done before its stores, which matters
        // in even steps where node x reads and writes the same slots.
        unsafe {
            for (oq, &dq) in out.iter().zip(dst) {
                let d = base.offset(dq + at);
                for (l, v) in oq.iter().take(m).enumerate() {
                    *d.add(l) = *v;
                }
            }
        }
        x += LANES;
    }
}
