//! The fast stream-collide kernel: in-place AA-pattern streaming (Bailey et al. 2009) with the
//! collision of eqs. 6–7 vectorised across the nodes of a row (one AVX-512 register or two
//! AVX2 registers per quantity, `kernel/lanes.rs`), rayon over z planes.
//!
//! One array set, no second copy: an even step reads f_i at x from slot i and writes f_i* back
//! at x into slot ī; an odd step reads f_i at x from slot ī of x − c_i and writes f_i* into slot
//! i of x + c_i. Each population is read once and written once per update, the traffic floor
//! (docs/method.md, "Notes from other codes"). Odd steps touch neighbours, so the halo is filled before and folded after them:
//! the y and z faces by the block's halo exchange (crate::halo), the x faces here, row by row
//! (a block always spans its level's periodic x extent; a split over ranks cuts y and z).
//! Every memory location an odd-step node reads is one only that node writes, so z planes run
//! in parallel without races.

use super::lanes::{collide_lanes, collide_lanes_where, stream_lanes, Coefficients};
use crate::collision::Relaxation;
use crate::field::Populations;
use crate::lattice::{opposite, C, Q};
use crate::real::{Real, Stored, AVX2, AVX512, PLAIN};
use rayon::prelude::*;

#[derive(Clone, Copy)]
struct SyncPtr<T>(*mut T);
// SAFETY: the kernel hands each z plane to one task and every memory location is written by
// exactly one node (see the module doc), so sharing the base pointer cannot race.
unsafe impl<T> Send for SyncPtr<T> {}
unsafe impl<T> Sync for SyncPtr<T> {}

/// Runs one AA step on every interior node. `odd` selects the parity; an odd step needs the
/// halo filled before and folded after (the caller does both).
pub fn stream_collide<T: Stored>(
    pop: &mut Populations<T>,
    relax: &Relaxation<T::Compute>,
    odd: bool,
) {
    stream_collide_with(pop, relax, odd, 0, Simd::detect());
}

/// [`stream_collide`], except that the nodes within `band` nodes of a face of the block stream
/// without colliding (f_i* = f_i): the refinement's ghost layers keep their pre-collision
/// populations through an odd fine step this way, in the kernel's own sweep.
pub fn stream_collide_inside<T: Stored>(
    pop: &mut Populations<T>,
    relax: &Relaxation<T::Compute>,
    odd: bool,
    band: usize,
) {
    stream_collide_with(pop, relax, odd, band, Simd::detect());
}

/// [`stream_collide_inside`] with the instruction set given (`simd` must be supported here).
fn stream_collide_with<T: Stored>(
    pop: &mut Populations<T>,
    relax: &Relaxation<T::Compute>,
    odd: bool,
    band: usize,
    simd: Simd,
) {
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
    let row_len = pop.row();
    let plane_len = row_len * pop.padded()[1];
    let base = SyncPtr(pop.raw_mut().as_mut_ptr());
    let coeffs = Coefficients::new(relax);
    // Padded coordinate of the interior node a halo coordinate stands for.
    let wrap = |v: isize, n: usize| match v {
        0 => n as isize,
        v if v == n as isize + 1 => 1,
        v => v,
    };
    // The x range of row (y, z) that collides (padded y, z).
    let colliding = move |y: usize, z: usize| {
        let inside = |v: usize, n: usize| v > band && v + band <= n;
        if inside(y, ny) && inside(z, nz) {
            (band.min(nx), nx.saturating_sub(band))
        } else {
            (0, 0)
        }
    };
    (1..=nz).into_par_iter().for_each(move |z| {
        let base = base;
        for y in 1..=ny {
            let c0 = 1 + row_len * y + plane_len * z;
            // The x wrap of odd steps, done here while the row's lines are in cache (the halo
            // exchange covers only the y and z faces): before the row, copy into the x halo the
            // values its end nodes will read there; after it, move what its end nodes wrote into
            // the x halo to the wrapped nodes. Neither the copied-from nor the moved-to location
            // is read or written by any interior node of an odd step (their only reader and
            // writer would sit in the x halo), so this cannot race either.
            let mut fix_in = [(0isize, 0isize); X_CROSSING.len()];
            let mut fix_out = [(0isize, 0isize); X_CROSSING.len()];
            if odd {
                for (k, &q) in X_CROSSING.iter().enumerate() {
                    let [cx, cy, cz] = C[q];
                    let at = |x: usize, dy: i32, dz: i32| {
                        let yy = wrap(y as isize + dy as isize, ny);
                        let zz = wrap(z as isize + dz as isize, nz);
                        x as isize + row_len as isize * yy + plane_len as isize * zz
                    };
                    // Node `reader` reads slot ō at reader − c_q, in the x halo; node `writer`
                    // writes slot q at writer + c_q, in the x halo.
                    let (reader, writer) = if cx > 0 { (1, nx) } else { (nx, 1) };
                    let (from_x, to_x) = if cx > 0 { (nx, 1) } else { (1, nx) };
                    let o = opposite(q) as isize;
                    fix_in[k] = (
                        o * stride + at(from_x, -cy, -cz),
                        src[q] + (c0 + reader - 1) as isize,
                    );
                    fix_out[k] = (
                        dst[q] + (c0 + writer - 1) as isize,
                        q as isize * stride + at(to_x, cy, cz),
                    );
                }
            }
            // SAFETY: c0 .. c0+nx plus every src/dst offset stays inside the padded arrays
            // (offsets reach at most one node into the halo), the fix-up locations are nodes of
            // the padded box, and rows never race (module doc and above).
            unsafe {
                if odd {
                    for &(from, to) in &fix_in {
                        *base.0.offset(to) = *base.0.offset(from);
                    }
                }
                simd.row(base.0, c0, nx, colliding(y, z), &src, &dst, &coeffs);
                if odd {
                    for &(from, to) in &fix_out {
                        *base.0.offset(to) = *base.0.offset(from);
                    }
                }
            }
        }
    });
}

/// Directions with c_x ≠ 0: those whose odd-step reads and writes at the row ends cross the
/// x faces.
const X_CROSSING: [usize; 10] = [1, 2, 7, 8, 9, 10, 11, 12, 13, 14];

/// Which instruction set the row loop was compiled for, chosen once per call.
#[derive(Clone, Copy, Debug)]
enum Simd {
    Avx512,
    Avx2,
    Plain,
}

impl Simd {
    fn detect() -> Simd {
        #[cfg(target_arch = "x86_64")]
        {
            // F16C (the 16-bit formats' conversions) came with AVX2 in every x86 CPU.
            let f16c = std::arch::is_x86_feature_detected!("f16c");
            if std::arch::is_x86_feature_detected!("avx512f") && f16c {
                return Simd::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
                && f16c
            {
                return Simd::Avx2;
            }
        }
        Simd::Plain
    }

    /// # Safety
    /// As [`row_lanes`].
    #[inline]
    // The row's parts are passed apart, as the row functions take them, so nothing is packed
    // and unpacked per row.
    #[allow(clippy::too_many_arguments)]
    unsafe fn row<T: Stored>(
        self,
        base: *mut T,
        c0: usize,
        n: usize,
        range: (usize, usize),
        src: &[isize; Q],
        dst: &[isize; Q],
        p: &Coefficients<T::Compute>,
    ) {
        // SAFETY: forwarded contract; the feature variants run only where detected.
        unsafe {
            match (self, p.forced) {
                #[cfg(target_arch = "x86_64")]
                (Simd::Avx512, false) => row_avx512::<T, false>(base, c0, n, range, src, dst, p),
                #[cfg(target_arch = "x86_64")]
                (Simd::Avx512, true) => row_avx512::<T, true>(base, c0, n, range, src, dst, p),
                #[cfg(target_arch = "x86_64")]
                (Simd::Avx2, false) => row_avx2::<T, false>(base, c0, n, range, src, dst, p),
                #[cfg(target_arch = "x86_64")]
                (Simd::Avx2, true) => row_avx2::<T, true>(base, c0, n, range, src, dst, p),
                (_, false) => row_generic::<T, false>(base, c0, n, range, src, dst, p),
                (_, true) => row_generic::<T, true>(base, c0, n, range, src, dst, p),
            }
        }
    }
}

/// Nodes per vector chunk for a `bytes`-wide register of `T`.
const fn lanes_for<T: Real>(bytes: usize) -> usize {
    bytes / T::BYTES
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma,f16c")]
unsafe fn row_avx512<T: Stored, const F: bool>(
    base: *mut T,
    c0: usize,
    n: usize,
    range: (usize, usize),
    src: &[isize; Q],
    dst: &[isize; Q],
    p: &Coefficients<T::Compute>,
) {
    // SAFETY: forwarded contract. One 64-byte register per quantity: 19 inputs fit the 32
    // registers, so nothing spills.
    unsafe {
        if lanes_for::<T::Compute>(64) == 16 {
            row_lanes::<T, 16, F, AVX512>(base, c0, n, range, src, dst, p)
        } else {
            row_lanes::<T, 8, F, AVX512>(base, c0, n, range, src, dst, p)
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
unsafe fn row_avx2<T: Stored, const F: bool>(
    base: *mut T,
    c0: usize,
    n: usize,
    range: (usize, usize),
    src: &[isize; Q],
    dst: &[isize; Q],
    p: &Coefficients<T::Compute>,
) {
    // SAFETY: forwarded contract. Two 32-byte registers per quantity: the two halves' loads
    // and arithmetic overlap, which on the development machine (AMD EPYC, AVX2) was 14 % faster
    // than one register per quantity (f32 and f64) and 40 % faster than four (those spill).
    unsafe {
        if lanes_for::<T::Compute>(32) == 8 {
            row_lanes::<T, 16, F, AVX2>(base, c0, n, range, src, dst, p)
        } else {
            row_lanes::<T, 8, F, AVX2>(base, c0, n, range, src, dst, p)
        }
    }
}

/// Without a known vector unit: short chunks the compiler may still vectorise.
unsafe fn row_generic<T: Stored, const F: bool>(
    base: *mut T,
    c0: usize,
    n: usize,
    range: (usize, usize),
    src: &[isize; Q],
    dst: &[isize; Q],
    p: &Coefficients<T::Compute>,
) {
    // SAFETY: forwarded contract.
    unsafe { row_lanes::<T, 4, F, PLAIN>(base, c0, n, range, src, dst, p) }
}

/// Collides and streams the `n` nodes of one row starting at padded cell `c0`: chunks of `N`
/// nodes through [`collide_lanes`], then the tail in narrower chunks. `N` is at most 16. Only
/// the nodes `range.0 .. range.1` of the row collide; the others stream unchanged.
///
/// # Safety
/// `base` must point to the population arrays; for every `q` and `0 <= x < n`,
/// `base + src[q] + c0 + x` and `base + dst[q] + c0 + x` must be in bounds, and no other thread
/// may touch those locations during the call.
#[inline(always)]
unsafe fn row_lanes<T: Stored, const N: usize, const F: bool, const HW: u32>(
    base: *mut T,
    c0: usize,
    n: usize,
    range: (usize, usize),
    src: &[isize; Q],
    dst: &[isize; Q],
    p: &Coefficients<T::Compute>,
) {
    let mut x = 0;
    while x + N <= n {
        let at = (c0 + x) as isize;
        if (x * T::BYTES).is_multiple_of(64) {
            prefetch(base, src, at);
        }
        // SAFETY: nodes x .. x+N of the row, in bounds by the contract.
        unsafe { chunk::<T, N, F, HW>(base, c0, x, range, src, dst, p) };
        x += N;
    }
    // The tail, n mod N < N nodes, in chunks of 8, 4, 2 and 1 (as many as fit): every chunk a
    // whole number of narrower registers, no staging buffer.
    macro_rules! tail {
        ($w:literal) => {
            if N > $w && n - x >= $w {
                // SAFETY: nodes x .. x+w of the row, in bounds by the contract.
                unsafe { chunk::<T, $w, F, HW>(base, c0, x, range, src, dst, p) };
                x += $w;
            }
        };
    }
    tail!(8);
    tail!(4);
    tail!(2);
    tail!(1);
    debug_assert_eq!(x, n);
}

/// Nodes `x .. x + N` of the row at `c0`: those in `range` collide, the others only stream.
///
/// # Safety
/// As [`row_lanes`], for these nodes.
#[inline(always)]
unsafe fn chunk<T: Stored, const N: usize, const F: bool, const HW: u32>(
    base: *mut T,
    c0: usize,
    x: usize,
    (lo, hi): (usize, usize),
    src: &[isize; Q],
    dst: &[isize; Q],
    p: &Coefficients<T::Compute>,
) {
    let at = (c0 + x) as isize;
    // SAFETY: forwarded contract.
    unsafe {
        if x >= lo && x + N <= hi {
            collide_lanes::<T, N, F, HW>(base, at, src, dst, p)
        } else if x + N <= lo || x >= hi {
            stream_lanes::<T, N>(base, at, src, dst)
        } else {
            let collides = std::array::from_fn(|l| x + l >= lo && x + l < hi);
            collide_lanes_where::<T, N, F, HW>(base, at, src, dst, p, collides)
        }
    }
}

/// How far ahead of the chunk being collided the row's lines are requested. The hardware
/// prefetchers alone keep too few of the 19 streams in flight per core; 512 B (8 lines) was the
/// best of 256 B–2 KiB on the development machine (+10 % over none, `fluid bench`).
const PREFETCH_BYTES: usize = 512;

/// Requests, for every direction, the cache line [`PREFETCH_BYTES`] ahead of `at` (the loads
/// of an AA step and its stores hit the same lines, so the loads' lines are all it needs).
/// The field sweep (`crate::moments`) reads its rows through it too.
#[inline(always)]
pub(crate) fn prefetch<T: Stored>(base: *const T, src: &[isize; Q], at: isize) {
    let ahead = (PREFETCH_BYTES / T::BYTES) as isize;
    for &s in src {
        // Running past the row (into the halo, padding or the next row) is harmless;
        // wrapping_offset keeps the address arithmetic defined.
        crate::field::prefetch_line(base.wrapping_offset(s + at + ahead));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::halo::{HaloExchange, Periodic};
    use crate::real::{F16c, F16s};

    /// Every instruction set this machine has gives the populations of the plain path bit for
    /// bit (rows of 37 nodes: full chunks and every tail width, both parities).
    #[test]
    fn every_vector_path_equals_the_plain_one() {
        fn run<T: Stored>(simd: Simd) -> (Vec<f64>, Vec<f64>) {
            let dims = [37, 5, 4];
            let mut pop = Populations::<T>::new(dims);
            let halo = Periodic::new(&pop);
            for z in 1..=dims[2] {
                for y in 1..=dims[1] {
                    for x in 1..=dims[0] {
                        let cell = pop.cell(x, y, z);
                        for q in 0..Q {
                            let v = 1e-3 * ((q * 7 + x * 3 + y * 5 + z * 11) % 17) as f64;
                            let i = pop.index(q, cell);
                            pop.set(i, T::from_f64(v - 8e-3));
                        }
                    }
                }
            }
            let relax = Relaxation::<T::Compute>::new(0.02, [1e-5, -2e-5, 3e-5]);
            for step in 0..4 {
                let odd = step % 2 == 1;
                if odd {
                    halo.fill(&mut pop);
                }
                stream_collide_with(&mut pop, &relax, odd, 0, simd);
                if odd {
                    halo.fold(&mut pop);
                }
            }
            let raw = pop.raw().iter().map(|v| v.to_f64()).collect();
            // Interior nodes only, in a layout-independent order (rows pad differently per
            // storage width).
            let mut inner = vec![];
            for q in 0..Q {
                for z in 1..=dims[2] {
                    for y in 1..=dims[1] {
                        for x in 1..=dims[0] {
                            inner.push(pop.get(pop.index(q, pop.cell(x, y, z))).to_f64());
                        }
                    }
                }
            }
            (raw, inner)
        }
        let mut paths = vec![];
        #[cfg(target_arch = "x86_64")]
        {
            let f16c = std::arch::is_x86_feature_detected!("f16c");
            if std::arch::is_x86_feature_detected!("avx512f") && f16c {
                paths.push(Simd::Avx512);
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
                && f16c
            {
                paths.push(Simd::Avx2);
            }
        }
        let plain32 = run::<f32>(Simd::Plain);
        let plain64 = run::<f64>(Simd::Plain);
        let plain16s = run::<F16s>(Simd::Plain);
        let plain16c = run::<F16c>(Simd::Plain);
        assert!(plain32.0.iter().any(|&v| v != 0.0));
        // The 16-bit runs are the f32 run to within their rounding: values up to 0.016 carry
        // a relative error of 2⁻¹¹ (f16s) or 2⁻¹² (f16c) from each of four steps.
        for (p16, tol) in [
            (&plain16s.1, 4.0 * 0.016 / 2048.0),
            (&plain16c.1, 4.0 * 0.016 / 4096.0),
        ] {
            let worst = p16
                .iter()
                .zip(&plain32.1)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let at = p16
                .iter()
                .zip(&plain32.1)
                .position(|(a, b)| (a - b).abs() == worst)
                .unwrap();
            assert!(
                worst < tol,
                "16-bit vs f32: {worst:e} at {at}: {} vs {}",
                p16[at],
                plain32.1[at]
            );
        }
        for simd in paths {
            assert!(run::<f32>(simd) == plain32, "{simd:?} f32");
            assert!(run::<f64>(simd) == plain64, "{simd:?} f64");
            assert!(run::<F16s>(simd) == plain16s, "{simd:?} f16s");
            assert!(run::<F16c>(simd) == plain16c, "{simd:?} f16c");
        }
    }
}
