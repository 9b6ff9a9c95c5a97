//! Population storage of one grid block: structure of arrays, one array per direction, each
//! with a one-node halo on every face, and one indexing function for all of it.
//!
//! Array `q` holds the population of direction `q` for every padded node, x fastest. The arrays
//! are laid end to end in one allocation whose stride is padded so consecutive arrays start 3
//! cache lines apart modulo 4 KiB: nineteen arrays whose length is a multiple of 4 KiB would map
//! to the same cache sets and evict each other (docs/method.md, "Notes from other codes").
//! Rows are padded to whole cache lines and the first interior node of every row starts a cache
//! line, so the kernel's vector loads and stores of even steps never straddle two lines.
//! Values are deviations from rest, g_i = f_i − a_i ρ0 with ρ0 = 1, so zero is fluid at rest.

use crate::lattice::Q;
use crate::real::Stored;

/// The populations of one block with a one-node halo.
#[derive(Debug)]
pub struct Populations<T> {
    /// Interior node counts (x, y, z).
    dims: [usize; 3],
    /// Padded node counts, `dims + 2`.
    padded: [usize; 3],
    /// Elements between consecutive rows: `padded[0]` rounded up to whole cache lines.
    row: usize,
    /// Elements between array `q` and array `q + 1`.
    stride: usize,
    /// Where the arrays start in `data`: the element that puts x = 1 on a cache-line boundary.
    start: usize,
    data: Vec<T>,
}

impl<T: Stored> Clone for Populations<T> {
    /// A copy with its own alignment (a cloned `Vec` may start elsewhere in its cache line).
    fn clone(&self) -> Self {
        let mut copy = Populations::new(self.dims);
        copy.raw_mut().copy_from_slice(self.raw());
        copy
    }
}

impl<T: Stored> Populations<T> {
    /// A block of `dims` interior nodes, all at rest.
    pub fn new(dims: [usize; 3]) -> Self {
        let padded = [dims[0] + 2, dims[1] + 2, dims[2] + 2];
        let line = 64 / T::BYTES;
        let row = padded[0].div_ceil(line) * line;
        let stride = Self::stride_for(row * padded[1] * padded[2]);
        let data = vec![T::default(); Q * stride + line];
        ask_for_huge_pages(&data);
        // Every row starts a whole number of lines after the first, so aligning x = 1 of the
        // first row aligns them all.
        let addr = data.as_ptr() as usize + T::BYTES;
        let start = (64 - addr % 64) % 64 / T::BYTES;
        Populations {
            dims,
            padded,
            row,
            stride,
            start,
            data,
        }
    }

    /// Array stride for `cells` padded nodes: rounded up to a cache line, then shifted so the
    /// stride in bytes is 192 modulo 4096.
    fn stride_for(cells: usize) -> usize {
        let line = 64 / T::BYTES;
        let mut stride = cells.div_ceil(line) * line;
        let page = 4096 / T::BYTES;
        let want = 192 / T::BYTES;
        let rem = stride % page;
        stride += (want + page - rem) % page;
        stride
    }

    /// Bytes this storage needs for `dims` interior nodes (used before allocating).
    pub fn bytes_for(dims: [usize; 3]) -> u128 {
        let line = 64 / T::BYTES;
        let row = (dims[0] + 2).div_ceil(line) * line;
        let cells = row as u128 * (dims[1] as u128 + 2) * (dims[2] as u128 + 2);
        cells * Q as u128 * T::BYTES as u128
    }

    /// Interior node counts.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Padded node counts.
    pub fn padded(&self) -> [usize; 3] {
        self.padded
    }

    /// Elements between consecutive rows (padded node rows, `>= padded()[0]`).
    pub fn row(&self) -> usize {
        self.row
    }

    /// Elements between consecutive direction arrays.
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// The one indexing function: padded node (x, y, z), each in `0..dims+2`, to its offset
    /// inside a direction array. Interior node (i, j, k) is padded node (i+1, j+1, k+1).
    #[inline(always)]
    pub fn cell(&self, x: usize, y: usize, z: usize) -> usize {
        x + self.row * (y + self.padded[1] * z)
    }

    /// Offset of padded node `cell` in direction array `q`.
    #[inline(always)]
    pub fn index(&self, q: usize, cell: usize) -> usize {
        q * self.stride + cell
    }

    /// Padded cell of interior node `n` (coordinates wrapped periodically).
    #[inline]
    pub fn interior_cell(&self, n: [i64; 3]) -> usize {
        let w = self.wrap(n);
        self.cell(w[0] + 1, w[1] + 1, w[2] + 1)
    }

    /// Interior coordinates wrapped into `0..dims` (periodic box).
    #[inline]
    pub fn wrap(&self, n: [i64; 3]) -> [usize; 3] {
        let mut out = [0usize; 3];
        for a in 0..3 {
            out[a] = wrap_coord(n[a], self.dims[a] as i64) as usize;
        }
        out
    }

    /// Cell-offset of a unit step along `c`.
    #[inline]
    pub fn offset(&self, c: [i32; 3]) -> isize {
        c[0] as isize
            + self.row as isize * (c[1] as isize + self.padded[1] as isize * c[2] as isize)
    }

    /// Value at flat index `i` (from [`Populations::index`]).
    #[inline(always)]
    pub fn get(&self, i: usize) -> T {
        self.raw()[i]
    }

    /// Sets the value at flat index `i`.
    #[inline(always)]
    pub fn set(&mut self, i: usize, v: T) {
        self.raw_mut()[i] = v;
    }

    /// All stored values (including halo and padding).
    #[inline(always)]
    pub fn raw(&self) -> &[T] {
        &self.data[self.start..self.start + Q * self.stride]
    }

    /// All stored values, mutable.
    #[inline(always)]
    pub fn raw_mut(&mut self) -> &mut [T] {
        let n = Q * self.stride;
        &mut self.data[self.start..self.start + n]
    }
}

/// Asks the kernel to back `data` with transparent huge pages where it does so only on request
/// (`madvise` mode, the common default). The kernel's 19 streams cross a 4 KiB page every 1024
/// f32 values each, so with small pages most steps of a row miss the TLB: huge pages gave +4 %
/// (f32) and +9 % (f64) on the 128³ box. A refusal changes nothing but speed, so it is ignored.
fn ask_for_huge_pages<T>(data: &[T]) {
    #[cfg(target_os = "linux")]
    {
        let page = 4096;
        let start = data.as_ptr() as usize;
        let end = start + std::mem::size_of_val(data);
        let first = start.div_ceil(page) * page;
        if end > first + (2 << 20) {
            // SAFETY: madvise only changes how the kernel backs the pages of this live
            // allocation (page-aligned sub-range); it does not touch their contents.
            unsafe {
                libc::madvise(first as *mut libc::c_void, end - first, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = data;
}

/// Requests the cache line holding `p` (nothing where the target has no prefetch). A prefetch
/// never faults and reads nothing the program can observe, so `p` may point anywhere.
#[inline(always)]
pub fn prefetch_line<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: see above; SSE is part of x86-64.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p as *const i8)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// `v` wrapped into `0..d`. Callers are at most a box length outside, so two compares replace
/// the division of `rem_euclid`, which had made index arithmetic the hottest code of a refined
/// run.
#[inline(always)]
pub fn wrap_coord(v: i64, d: i64) -> i64 {
    if v < 0 {
        if v >= -d {
            v + d
        } else {
            v.rem_euclid(d)
        }
    } else if v < d {
        v
    } else if v < 2 * d {
        v - d
    } else {
        v.rem_euclid(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_do_not_alias_modulo_4k() {
        let p = Populations::<f32>::new([128, 128, 128]);
        assert_eq!((p.stride() * 4) % 4096, 192);
        let p = Populations::<f64>::new([64, 64, 64]);
        assert_eq!((p.stride() * 8) % 4096, 192);
        assert!(p.stride() >= 66 * 66 * 66);
    }

    #[test]
    fn first_interior_node_of_every_row_starts_a_cache_line() {
        for dims in [[5, 3, 2], [128, 4, 4], [37, 2, 3]] {
            let mut p = Populations::<f32>::new(dims);
            let q = p.clone();
            for pop in [&mut p, &mut q.clone()] {
                let base = pop.raw().as_ptr() as usize;
                for q in 0..Q {
                    for (y, z) in [(1, 1), (2, 1), (1, 2), (dims[1], dims[2])] {
                        let at = base + 4 * pop.index(q, pop.cell(1, y, z));
                        assert_eq!(at % 64, 0, "dims {dims:?}, q {q}, y {y}, z {z}");
                    }
                }
            }
        }
    }

    #[test]
    fn wrap_coord_is_rem_euclid() {
        for d in [1i64, 2, 7] {
            for v in -3 * d..3 * d {
                assert_eq!(wrap_coord(v, d), v.rem_euclid(d), "v {v}, d {d}");
            }
        }
    }
}
