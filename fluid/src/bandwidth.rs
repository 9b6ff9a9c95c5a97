//! Measures the machine's memory bandwidth in the same run as a benchmark, so solver speed can
//! be reported as a fraction of what the memory system delivered at that moment (these
//! machines are shared and their bandwidth drifts by 2–3× within minutes).
//!
//! Two kernels over arrays far larger than any cache, spread over the current rayon pool:
//! - copy: `b[i] = a[i]` — counts 8 B read + 8 B written per element;
//! - read-modify-write: `a[i] = s·a[i] + t` in place — also 16 B per element, but without the
//!   write-allocate traffic a store to a different array costs, which is why it is faster here
//!   (≈ 1.6× the copy on the development machine) and the better model of in-place streaming.
//!
//! Each kernel runs `repeats` times and the fastest pass counts (the usual STREAM practice).

use rayon::prelude::*;
use std::time::Instant;

/// What [`measure`] found; bandwidths are bytes read plus bytes written per second.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Bandwidth {
    /// Best copy-kernel bandwidth, B/s.
    pub copy_bytes_per_s: f64,
    /// Best in-place read-modify-write bandwidth, B/s.
    pub rmw_bytes_per_s: f64,
    /// Bytes per array used.
    pub array_bytes: usize,
    /// Threads of the rayon pool that ran the kernels.
    pub threads: usize,
}

impl Bandwidth {
    /// The larger of the two kernels: the bandwidth a well-written in-place kernel can reach.
    pub fn best_bytes_per_s(&self) -> f64 {
        self.copy_bytes_per_s.max(self.rmw_bytes_per_s)
    }
}

/// Elements per rayon task: large enough that scheduling costs nothing, small enough that
/// both threads get many tasks.
const CHUNK: usize = 1 << 16;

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
    let mut best_copy = f64::INFINITY;
    let mut best_rmw = f64::INFINITY;
    for _ in 0..repeats {
        let t = Instant::now();
        b.par_chunks_mut(CHUNK)
            .zip(a.par_chunks(CHUNK))
            .for_each(|(dst, src)| dst.copy_from_slice(src));
        best_copy = best_copy.min(t.elapsed().as_secs_f64());

        let t = Instant::now();
        a.par_chunks_mut(CHUNK)
            .for_each(|s| s.iter_mut().for_each(|v| *v = 0.999_999 * *v + 1e-9));
        best_rmw = best_rmw.min(t.elapsed().as_secs_f64());
    }
    // Keep the results observable so neither loop can be optimised away.
    std::hint::black_box((&a[n / 2], &b[n / 3]));
    Bandwidth {
        copy_bytes_per_s: bytes / best_copy,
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
        for v in [bw.copy_bytes_per_s, bw.rmw_bytes_per_s] {
            assert!(v > 1e8 && v < 1e13, "{bw:?}");
        }
        assert_eq!(bw.array_bytes, 8 << 20);
        assert_eq!(
            bw.best_bytes_per_s(),
            bw.copy_bytes_per_s.max(bw.rmw_bytes_per_s)
        );
    }
}
