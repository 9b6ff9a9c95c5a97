//! Measures the machine's memory bandwidth in the same run as a benchmark, so solver speed can
//! be reported as a fraction of what the memory system delivered at that moment (these
//! machines are shared and their bandwidth drifts by 2–3× within minutes).
//!
//! Three kernels over arrays far larger than any cache (1 GiB each in `fluid bench`), each
//! thread sweeping one contiguous share of the array (as each kernel thread sweeps its planes):
//! - copy: `b[i] = a[i]` — counts 8 B read + 8 B written per element, though the store's
//!   write-allocate reads `b` too;
//! - non-temporal copy: the same with streaming stores (x86-64 `movntpd`), no write-allocate;
//! - read-modify-write: `a[i] = s·a[i] + t` in place — also 16 B per element and no
//!   write-allocate: the model of in-place (AA) streaming, run as one: the array is seen as 19
//!   direction arrays that each thread sweeps together, line by line, lines requested 512 B
//!   ahead, AVX2 where present. A single-stream loop stayed ~20 % below what the AA kernel
//!   itself moved (DRAM serves many streams better than one), and a probe below the kernels it
//!   measures is no bound.
//!
//! Each kernel runs `repeats` times and the fastest pass counts (the usual STREAM practice);
//! the best of the three is the bandwidth a D3Q19 kernel is measured against, so a kernel
//! (ours or a peer's) can only exceed it by what the cache serves.

use rayon::prelude::*;
use std::time::Instant;

/// What [`measure`] found; bandwidths are bytes read plus bytes written per second.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Bandwidth {
    /// Best copy-kernel bandwidth, B/s.
    pub copy_bytes_per_s: f64,
    /// Best copy with non-temporal stores, B/s.
    pub nt_copy_bytes_per_s: f64,
    /// Best in-place read-modify-write bandwidth, B/s.
    pub rmw_bytes_per_s: f64,
    /// Bytes per array used.
    pub array_bytes: usize,
    /// Threads of the rayon pool that ran the kernels.
    pub threads: usize,
}

impl Bandwidth {
    /// The fastest kernel and its bandwidth: what a well-written kernel can reach.
    pub fn best(&self) -> (&'static str, f64) {
        [
            ("copy", self.copy_bytes_per_s),
            ("nt_copy", self.nt_copy_bytes_per_s),
            ("rmw", self.rmw_bytes_per_s),
        ]
        .into_iter()
        .fold(("copy", 0.0), |b, k| if k.1 > b.1 { k } else { b })
    }

    /// The larger bandwidth of each kernel over two probes.
    pub fn best_of(a: &Bandwidth, b: &Bandwidth) -> Bandwidth {
        Bandwidth {
            copy_bytes_per_s: a.copy_bytes_per_s.max(b.copy_bytes_per_s),
            nt_copy_bytes_per_s: a.nt_copy_bytes_per_s.max(b.nt_copy_bytes_per_s),
            rmw_bytes_per_s: a.rmw_bytes_per_s.max(b.rmw_bytes_per_s),
            array_bytes: a.array_bytes.max(b.array_bytes),
            threads: a.threads,
        }
    }
}

/// Smallest share of an array one thread sweeps.
const CHUNK: usize = 1 << 16;

/// Copies `src` into `dst` with non-temporal stores where the machine has them.
fn copy_streaming(dst: &mut [f64], src: &[f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_loadu_pd, _mm_sfence, _mm_stream_pd};
        let n = dst.len().min(src.len());
        let head = dst.as_ptr().align_offset(16).min(n);
        dst[..head].copy_from_slice(&src[..head]);
        let pairs = (n - head) / 2;
        for k in 0..pairs {
            let i = head + 2 * k;
            // SAFETY: i + 1 < n for both slices; dst + i is 16-byte aligned (head above), as
            // movntpd needs; SSE2 is part of x86-64.
            unsafe {
                let v = _mm_loadu_pd(src.as_ptr().add(i));
                _mm_stream_pd(dst.as_mut_ptr().add(i), v);
            }
        }
        let tail = head + 2 * pairs;
        dst[tail..n].copy_from_slice(&src[tail..n]);
        // SAFETY: a store fence, always valid; it orders the streaming stores before the timer.
        unsafe { _mm_sfence() };
    }
    #[cfg(not(target_arch = "x86_64"))]
    dst.copy_from_slice(src);
}

/// In-place streams of the read-modify-write probe: as many as a D3Q19 AA step keeps open.
const STREAMS: usize = 19;

/// `v = 0.999999 v + 1e-9` over `a`, seen as [`STREAMS`] equal direction arrays that every
/// thread sweeps together over its share of cells, line by line, as an AA step does.
fn rmw(a: &mut [f64]) {
    let m = a.len() / STREAMS;
    let threads = rayon::current_num_threads();
    let share = m.div_ceil(threads).max(8);
    let mut parts: Vec<Vec<&mut [f64]>> = (0..threads).map(|_| Vec::new()).collect();
    for stream in a.chunks_mut(m).take(STREAMS) {
        for (t, part) in stream.chunks_mut(share).enumerate() {
            parts[t].push(part);
        }
    }
    parts.into_par_iter().for_each(|mut p| {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the features were detected just above.
            return unsafe { rmw_avx2(&mut p) };
        }
        rmw_lines(&mut p);
    });
}

/// [`rmw_lines`] compiled for AVX2 and FMA.
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn rmw_avx2(streams: &mut [&mut [f64]]) {
    rmw_lines(streams)
}

/// The in-place update of `streams`, a cache line (8 values) of each in turn, every line
/// requested 512 B ahead.
#[inline(always)]
fn rmw_lines(streams: &mut [&mut [f64]]) {
    const AHEAD: usize = 512 / 8;
    let len = streams.iter().map(|s| s.len()).min().unwrap_or(0);
    for k in (0..len).step_by(8) {
        for s in streams.iter_mut() {
            crate::field::prefetch_line(s.as_ptr().wrapping_add(k + AHEAD));
            for v in &mut s[k..(k + 8).min(len)] {
                *v = 0.999_999 * *v + 1e-9;
            }
        }
    }
}

/// Runs both kernels on arrays of `array_bytes` bytes each (`repeats` ≥ 1 passes each).
pub fn measure(array_bytes: usize, repeats: usize) -> Bandwidth {
    let n = (array_bytes / 8).max(CHUNK);
    let repeats = repeats.max(1);
    // Touch every page in parallel first, so page faults are not timed and pages are spread
    // over the threads that later use them.
    let mut a = vec![0.0f64; n];
    let mut b = vec![0.0f64; n];
    a.par_chunks_mut(CHUNK).enumerate().for_each(|(c, s)| {
        s.iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v = (c * CHUNK + i) as f64)
    });
    b.par_chunks_mut(CHUNK).for_each(|s| s.fill(1.0));

    let bytes = (16 * n) as f64;
    // One contiguous share per thread.
    let share = n.div_ceil(rayon::current_num_threads()).max(CHUNK);
    let mut best_copy = f64::INFINITY;
    let mut best_nt = f64::INFINITY;
    let mut best_rmw = f64::INFINITY;
    for _ in 0..repeats {
        let t = Instant::now();
        b.par_chunks_mut(share)
            .zip(a.par_chunks(share))
            .for_each(|(dst, src)| dst.copy_from_slice(src));
        best_copy = best_copy.min(t.elapsed().as_secs_f64());

        let t = Instant::now();
        b.par_chunks_mut(share)
            .zip(a.par_chunks(share))
            .for_each(|(dst, src)| copy_streaming(dst, src));
        best_nt = best_nt.min(t.elapsed().as_secs_f64());

        let t = Instant::now();
        a.par_chunks_mut(share).for_each(rmw);
        best_rmw = best_rmw.min(t.elapsed().as_secs_f64());
    }
    // Keep the results observable so neither loop can be optimised away.
    std::hint::black_box((&a[n / 2], &b[n / 3]));
    Bandwidth {
        copy_bytes_per_s: bytes / best_copy,
        nt_copy_bytes_per_s: bytes / best_nt,
        rmw_bytes_per_s: bytes / best_rmw,
        array_bytes: 8 * n,
        threads: rayon::current_num_threads(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernels_report_plausible_bandwidth() {
        let bw = measure(8 << 20, 2);
        // Any machine this runs on moves between 100 MB/s and 10 TB/s.
        for v in [
            bw.copy_bytes_per_s,
            bw.nt_copy_bytes_per_s,
            bw.rmw_bytes_per_s,
        ] {
            assert!(v > 1e8 && v < 1e13, "{bw:?}");
        }
        assert_eq!(bw.array_bytes, 8 << 20);
        let (name, best) = bw.best();
        let all = [
            bw.copy_bytes_per_s,
            bw.nt_copy_bytes_per_s,
            bw.rmw_bytes_per_s,
        ];
        assert_eq!(best, all.iter().cloned().fold(0.0, f64::max), "{name}");
    }

    #[test]
    fn in_place_probe_updates_every_element() {
        // 19 streams of 53 values: whole lines, a partial last line, every share.
        let mut a: Vec<f64> = (0..STREAMS * 53).map(|i| i as f64).collect();
        rmw(&mut a);
        for (i, v) in a.iter().enumerate() {
            assert_eq!(*v, 0.999_999 * i as f64 + 1e-9, "element {i}");
        }
    }

    #[test]
    fn streaming_copy_copies_every_element() {
        let src: Vec<f64> = (0..1001).map(|i| i as f64 * 0.5).collect();
        for skip in 0..3 {
            let mut dst = vec![0.0; 1001 - skip];
            copy_streaming(&mut dst, &src[skip..]);
            assert_eq!(dst, &src[skip..]);
        }
    }
}
