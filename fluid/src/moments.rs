//! Field-wide moments in one parallel sweep over rows: total momentum, largest speed and the
//! first node with NaN or Mach > 0.3, over the whole level or a box of it. The fluid slave's
//! diagnostics and the safety scan both use it; its slow twin is [`Level::node_moments`] node by
//! node, which the tests compare it with.
//!
//! A row is read as the kernel reads it: at even parity each direction's row is contiguous, at
//! odd parity it is the neighbouring row shifted by c_i, wrapped at the row's two ends. The
//! nodes between the ends go in chunks of eight, 19 short contiguous loads each, so δρ and j
//! vectorise; the two end nodes take the wrapped per-node path.

use crate::lattice::{opposite, C};
use crate::level::Level;
use crate::real::{Real, Stored, AVX2, PLAIN};
use rayon::prelude::*;

/// Lattice speed of sound, c_s = 1/√3.
const CS: f64 = 0.577_350_269_189_625_8;

/// A box of a level's nodes, `lo` inclusive, `hi` exclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NodeBox {
    /// Lowest node.
    pub lo: [usize; 3],
    /// One past the highest node.
    pub hi: [usize; 3],
}

/// Which nodes a sweep covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Region {
    /// Every node.
    All,
    /// The nodes inside the box.
    Inside(NodeBox),
    /// The nodes outside the box.
    Outside(NodeBox),
}

impl Region {
    /// The x ranges of row (y, z) the region covers (at most two).
    fn row_ranges(&self, nx: usize, y: usize, z: usize) -> [(usize, usize); 2] {
        let in_yz = |b: &NodeBox| y >= b.lo[1] && y < b.hi[1] && z >= b.lo[2] && z < b.hi[2];
        match self {
            Region::All => [(0, nx), (0, 0)],
            Region::Inside(b) if in_yz(b) => [(b.lo[0], b.hi[0].min(nx)), (0, 0)],
            Region::Inside(_) => [(0, 0), (0, 0)],
            Region::Outside(b) if in_yz(b) => [(0, b.lo[0].min(nx)), (b.hi[0].min(nx), nx)],
            Region::Outside(_) => [(0, nx), (0, 0)],
        }
    }
}

/// Why a node stops the run.
#[derive(Debug, Clone, PartialEq)]
pub enum Unstable {
    /// ρ or u is NaN or infinite.
    NotFinite,
    /// u / c_s above [`crate::safety::MACH_LIMIT`]; the Mach number.
    Mach(f64),
}

/// What a sweep found.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldStats {
    /// Σ ρu over the region (summed row by row, rows and planes in order, so the result does
    /// not depend on the thread count).
    pub momentum: [f64; 3],
    /// Largest |u| over the region.
    pub max_speed: f64,
    /// The first unstable node in x-fastest order, if any.
    pub first_unstable: Option<([usize; 3], Unstable)>,
}

/// Nodes per vector chunk of a row.
const LANES: usize = 8;

/// Where one row's 19 incoming populations are: f_i(x) = `raw[start[i] + x − shift[i]]` for
/// the nodes 1 ≤ x ≤ nx − 2, and at the row's ends with x − shift wrapped into 0..nx.
struct RowSource {
    start: [usize; 19],
    shift: [i64; 19],
    /// `start[i] − shift[i]`: f_i(x) = `raw[offset[i] + x]` between the ends.
    offset: [isize; 19],
    nx: usize,
}

impl RowSource {
    fn new<T: Stored>(level: &Level<T>, y: usize, z: usize) -> RowSource {
        let pop = level.populations();
        let [nx, ny, nz] = pop.dims();
        let even = level.steps().is_multiple_of(2);
        let wrap = |v: i64, n: usize| crate::field::wrap_coord(v, n as i64) as usize;
        let mut start = [0; 19];
        let mut shift = [0; 19];
        for (i, c) in C.iter().enumerate() {
            // Even t: f_i(x) in slot i of x. Odd t: in slot ī of x − c_i.
            if even {
                start[i] = pop.index(i, pop.cell(1, y + 1, z + 1));
            } else {
                let sy = wrap(y as i64 - i64::from(c[1]), ny);
                let sz = wrap(z as i64 - i64::from(c[2]), nz);
                start[i] = pop.index(opposite(i), pop.cell(1, sy + 1, sz + 1));
                shift[i] = i64::from(c[0]);
            }
        }
        let offset = std::array::from_fn(|i| start[i] as isize - shift[i] as isize);
        RowSource {
            start,
            shift,
            offset,
            nx,
        }
    }

    /// (δρ, j) of node x, any x of the row.
    #[inline(always)]
    fn node<T: Stored>(&self, raw: &[T], x: usize) -> [f64; 4] {
        let mut g = [0.0; 19];
        for (i, v) in g.iter_mut().enumerate() {
            let sx = crate::field::wrap_coord(x as i64 - self.shift[i], self.nx as i64);
            *v = raw[self.start[i] + sx as usize].to_f64();
        }
        sums(&g)
    }

    /// (δρ, j) of nodes x0 .. x0 + LANES, all within 1 ..= nx − 2: each lane is [`sums`] of
    /// its node, so the bits are those of [`Self::node`]. `HW`: as [`Stored::load`].
    #[inline(always)]
    fn chunk<T: Stored, const HW: u32>(&self, raw: &[T], x0: usize) -> [Chunk; 4] {
        // The kernel's software prefetch: the hardware prefetchers alone keep too few of the
        // 19 streams in flight (on 18 Dec's Skylake-SP VM: f64 25 % faster, f32 within the
        // noise; docs/method.md).
        crate::kernel::aa::prefetch(raw.as_ptr(), &self.offset, x0 as isize);
        let g: [Chunk; 19] = std::array::from_fn(|i| {
            let s = (self.offset[i] + x0 as isize) as usize;
            let row = &raw[s..s + LANES];
            // SAFETY: `row` holds LANES values; HW only where the caller enabled F16C.
            unsafe { T::load::<LANES, HW>(row.as_ptr()) }.map(Real::to_f64)
        });
        let mut out = [[0.0; LANES]; 4];
        for l in 0..LANES {
            let node = sums(&std::array::from_fn(|i| g[i][l]));
            for (o, v) in out.iter_mut().zip(node) {
                o[l] = v;
            }
        }
        out
    }
}

/// One quantity of LANES consecutive nodes.
type Chunk = [f64; LANES];

/// δρ = Σ g_i and j = Σ c_i g_i of one node (as in `collision::moments`).
#[inline(always)]
fn sums(g: &[f64; 19]) -> [f64; 4] {
    let d = g.iter().sum::<f64>();
    let jx = g[1] - g[2] + g[7] - g[8] + g[9] - g[10] + g[11] - g[12] + g[13] - g[14];
    let jy = g[3] - g[4] + g[7] - g[8] - g[9] + g[10] + g[15] - g[16] + g[17] - g[18];
    let jz = g[5] - g[6] + g[11] - g[12] - g[13] + g[14] + g[15] - g[16] - g[17] + g[18];
    [d, jx, jy, jz]
}

/// Calls `f(x, [δρ, jx, jy, jz])` for x in `a..b` of one row, in order, in vector chunks
/// where the row does not wrap.
#[inline(always)]
fn for_each_node<T: Stored>(
    src: &RowSource,
    raw: &[T],
    (a, b): (usize, usize),
    mut f: impl FnMut(usize, [f64; 4]),
) {
    let nx = src.nx;
    let mut x = a;
    while x < b {
        if x >= 1 && x + LANES < nx && x + LANES <= b {
            let c = src.chunk::<T, PLAIN>(raw, x);
            for (l, d) in c[0].iter().enumerate() {
                f(x + l, [*d, c[1][l], c[2][l], c[3][l]]);
            }
            x += LANES;
        } else {
            f(x, src.node(raw, x));
            x += 1;
        }
    }
}

/// What one row contributed: Σ ρu, the largest u² and whether any node may be unstable.
struct RowStats {
    momentum: [f64; 3],
    umax2: f64,
    suspect: bool,
}

/// The constants of a sweep.
#[derive(Clone, Copy)]
struct Limits {
    half_f: [f64; 3],
    mach2: f64,
}

impl Limits {
    /// ρu = j + F/2, u² and whether the node is stable (finite, Mach within the limit), from
    /// its (δρ, j).
    #[inline(always)]
    fn node(&self, [d, jx, jy, jz]: [f64; 4]) -> ([f64; 3], f64, bool) {
        let rho = 1.0 + d;
        let m = [
            jx + self.half_f[0],
            jy + self.half_f[1],
            jz + self.half_f[2],
        ];
        let u2 = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]) / (rho * rho);
        (m, u2, u2 <= self.mach2 && rho.is_finite())
    }
}

/// Σ ρu, max u² and the instability flag over x in `a..b` of one row. The chunk nodes keep one
/// partial sum per lane (added in x order within a lane, the lanes then in order), so the
/// result is the same for any thread count; the arithmetic per node is whole-chunk, without
/// branches, and the exact first unstable node is found afterwards, only in a suspect row.
#[inline(always)]
fn row_stats<T: Stored, const HW: u32>(
    src: &RowSource,
    raw: &[T],
    (a, b): (usize, usize),
    k: Limits,
) -> RowStats {
    let mut lane_p = [[0.0f64; LANES]; 3];
    let mut lane_u2 = [0.0f64; LANES];
    let mut lane_ok = [true; LANES];
    let mut out = RowStats {
        momentum: [0.0; 3],
        umax2: 0.0,
        suspect: false,
    };
    let one = |out: &mut RowStats, moments: [f64; 4]| {
        let (m, u2, stable) = k.node(moments);
        for (p, v) in out.momentum.iter_mut().zip(m) {
            *p += v;
        }
        out.umax2 = out.umax2.max(u2);
        out.suspect |= !stable;
    };
    let nx = src.nx;
    let mut x = a;
    while x < b {
        // A chunk of interior nodes (1 ..= nx − 2) that starts at x, or earlier where the row
        // ends within it; its lanes outside x..b are masked off, so only the two end nodes
        // of a row, which wrap, go node by node.
        let x0 = x.min(nx.saturating_sub(LANES + 1));
        if x >= 1 && x + 1 < nx && x0 >= 1 {
            let (lo, hi) = (x - x0, (b - x0).min(LANES));
            let c = src.chunk::<T, HW>(raw, x0);
            for l in 0..LANES {
                let inside = l >= lo && l < hi;
                let (m, u2, stable) = k.node([c[0][l], c[1][l], c[2][l], c[3][l]]);
                for (p, v) in lane_p.iter_mut().zip(m) {
                    p[l] += if inside { v } else { 0.0 };
                }
                lane_u2[l] = lane_u2[l].max(if inside { u2 } else { 0.0 });
                lane_ok[l] &= stable || !inside;
            }
            x = x0 + hi;
        } else {
            one(&mut out, src.node(raw, x));
            x += 1;
        }
    }
    for l in 0..LANES {
        for (p, lanes) in out.momentum.iter_mut().zip(&lane_p) {
            *p += lanes[l];
        }
        out.umax2 = out.umax2.max(lane_u2[l]);
        out.suspect |= !lane_ok[l];
    }
    out
}

/// What one z plane contributed: (Σ ρu, max u², first unstable node).
type PlaneStats = ([f64; 3], f64, Option<([usize; 3], Unstable)>);

/// One z plane of [`Level::field_stats`].
#[inline(always)]
fn plane_stats<T: Stored, const HW: u32>(
    level: &Level<T>,
    region: Region,
    z: usize,
    k: Limits,
) -> PlaneStats {
    let [nx, ny, _] = level.dims();
    let raw = level.populations().raw();
    let mut p = [0.0; 3];
    let mut umax2 = 0.0f64;
    let mut bad = None;
    for y in 0..ny {
        let ranges = region.row_ranges(nx, y, z);
        if ranges.iter().all(|r| r.0 >= r.1) {
            continue;
        }
        let src = RowSource::new(level, y, z);
        for range in ranges {
            let r = row_stats::<T, HW>(&src, raw, range, k);
            for (pa, v) in p.iter_mut().zip(r.momentum) {
                *pa += v;
            }
            umax2 = umax2.max(r.umax2);
            if r.suspect && bad.is_none() {
                bad = first_unstable_in_row(&src, raw, range, k, y, z);
            }
        }
    }
    (p, umax2, bad)
}

/// The first node of x in `a..b` of a suspect row with NaN or Mach above the limit (node by node).
fn first_unstable_in_row<T: Stored>(
    src: &RowSource,
    raw: &[T],
    (a, b): (usize, usize),
    k: Limits,
    y: usize,
    z: usize,
) -> Option<([usize; 3], Unstable)> {
    (a..b).find_map(|x| {
        let moments = src.node(raw, x);
        let (_, u2, stable) = k.node(moments);
        if stable {
            None
        } else if u2.is_finite() && (1.0 + moments[0]).is_finite() {
            Some(([x, y, z], Unstable::Mach(u2.sqrt() / CS)))
        } else {
            Some(([x, y, z], Unstable::NotFinite))
        }
    })
}

/// [`plane_stats`] compiled for AVX2, FMA and F16C (the chunk arithmetic then runs four f64
/// lanes per instruction, and the 16-bit formats load through the hardware conversion).
///
/// # Safety
/// The CPU must support AVX2, FMA and F16C.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
unsafe fn plane_stats_avx2<T: Stored>(
    level: &Level<T>,
    region: Region,
    z: usize,
    k: Limits,
) -> PlaneStats {
    plane_stats::<T, AVX2>(level, region, z, k)
}

impl<T: Stored> Level<T> {
    /// Momentum, largest speed and the first unstable node over `region` (module doc).
    /// ρu = j + F/2 (u = (j + F/2)/ρ), so the momentum needs no division.
    pub fn field_stats(&self, region: Region) -> FieldStats {
        let nz = self.dims()[2];
        let k = Limits {
            half_f: self.force().map(|f| 0.5 * f),
            mach2: (crate::safety::MACH_LIMIT * CS).powi(2),
        };
        #[cfg(target_arch = "x86_64")]
        let wide = std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
            && std::arch::is_x86_feature_detected!("f16c");
        #[cfg(not(target_arch = "x86_64"))]
        let wide = false;
        let plane = |z: usize| {
            #[cfg(target_arch = "x86_64")]
            if wide {
                // SAFETY: AVX2, FMA and F16C were detected just above.
                return unsafe { plane_stats_avx2(self, region, z, k) };
            }
            let _ = wide;
            plane_stats::<T, PLAIN>(self, region, z, k)
        };
        let planes: Vec<_> = (0..nz).into_par_iter().map(plane).collect();
        let mut stats = FieldStats {
            momentum: [0.0; 3],
            max_speed: 0.0,
            first_unstable: None,
        };
        let mut umax2 = 0.0f64;
        for (p, u2, bad) in planes {
            for (m, pa) in stats.momentum.iter_mut().zip(p) {
                *m += pa;
            }
            umax2 = umax2.max(u2);
            if stats.first_unstable.is_none() {
                stats.first_unstable = bad;
            }
        }
        stats.max_speed = umax2.sqrt();
        stats
    }

    /// Mean velocity over the plane z = `z` (summed in x-fastest order).
    pub fn plane_mean_velocity(&self, z: usize) -> [f64; 3] {
        let [nx, ny, _] = self.dims();
        let raw = self.populations().raw();
        let half_f = self.force().map(|f| 0.5 * f);
        let mut s = [0.0; 3];
        for y in 0..ny {
            let src = RowSource::new(self, y, z);
            for_each_node(&src, raw, (0, nx), |_, [d, jx, jy, jz]| {
                let rho = 1.0 + d;
                s[0] += (jx + half_f[0]) / rho;
                s[1] += (jy + half_f[1]) / rho;
                s[2] += (jz + half_f[2]) / rho;
            });
        }
        s.map(|v| v / (nx * ny) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stirred<T: Stored>(dims: [usize; 3], steps: usize) -> Level<T> {
        let mut lvl = Level::<T>::new(dims, 0.02, [1e-5, 0.0, -2e-5]);
        lvl.init_equilibrium(|p| {
            let s = (p[0] as f64 * 0.7 + p[1] as f64 * 1.3 + p[2] as f64 * 0.4).sin();
            (
                1e-3 * s,
                [0.03 * s, -0.02 * (p[2] as f64).cos(), 0.01 * s * s],
            )
        });
        for _ in 0..steps {
            lvl.stream_collide();
        }
        lvl
    }

    /// The slow twin: node_moments node by node, x fastest.
    fn slow<T: Stored>(lvl: &Level<T>, keep: impl Fn([usize; 3]) -> bool) -> ([f64; 3], f64) {
        let [nx, ny, nz] = lvl.dims();
        let (mut p, mut umax) = ([0.0; 3], 0.0f64);
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    if !keep([x, y, z]) {
                        continue;
                    }
                    let (rho, u) = lvl.node_moments([x as i64, y as i64, z as i64]);
                    for a in 0..3 {
                        p[a] += rho * u[a];
                    }
                    umax = umax.max((u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt());
                }
            }
        }
        (p, umax)
    }

    #[test]
    fn sweep_equals_node_by_node_at_both_parities_and_for_each_region() {
        sweep_equals_node_by_node::<f32>();
        sweep_equals_node_by_node::<f64>();
        // The 16-bit formats load through the hardware conversion where there is one.
        sweep_equals_node_by_node::<crate::real::F16s>();
        sweep_equals_node_by_node::<crate::real::F16c>();
    }

    fn sweep_equals_node_by_node<T: Stored>() {
        // Rows of 21: the wrapping end nodes, two whole chunks and one that starts early and
        // is masked; the box's rows a whole chunk and a masked one.
        let b = NodeBox {
            lo: [2, 1, 1],
            hi: [15, 4, 3],
        };
        let inside = |n: [usize; 3]| (0..3).all(|a| n[a] >= b.lo[a] && n[a] < b.hi[a]);
        for steps in [2, 3] {
            let lvl = stirred::<T>([21, 5, 4], steps);
            for (region, keep) in [
                (
                    Region::All,
                    Box::new(|_| true) as Box<dyn Fn([usize; 3]) -> bool>,
                ),
                (Region::Inside(b), Box::new(inside)),
                (Region::Outside(b), Box::new(move |n| !inside(n))),
            ] {
                let fast = lvl.field_stats(region);
                let (p, umax) = slow(&lvl, keep);
                assert!(
                    (fast.max_speed - umax).abs() <= 1e-14,
                    "{region:?}, {steps} steps: {} vs {umax}",
                    fast.max_speed
                );
                for a in 0..3 {
                    assert!(
                        (fast.momentum[a] - p[a]).abs() <= 1e-12 * p[a].abs().max(1e-3),
                        "{region:?}: {:?} vs {p:?}",
                        fast.momentum
                    );
                }
                assert!(fast.first_unstable.is_none());
            }
            let mut s = [0.0; 3];
            for y in 0..5 {
                for x in 0..21 {
                    let u = lvl.node_moments([x, y, 2]).1;
                    for a in 0..3 {
                        s[a] += u[a];
                    }
                }
            }
            let mean = lvl.plane_mean_velocity(2);
            for a in 0..3 {
                assert!((mean[a] - s[a] / 105.0).abs() < 1e-15, "{mean:?}");
            }
        }
    }

    #[test]
    fn first_unstable_node_is_the_lowest_in_x_fastest_order() {
        let mut lvl = stirred::<f32>([6, 5, 4], 2);
        let put = |lvl: &mut Level<f32>, n: [i64; 3], v: f64| {
            let i = lvl.incoming_indices(n)[1];
            lvl.set_value(i, v);
        };
        put(&mut lvl, [4, 3, 3], f64::NAN);
        put(&mut lvl, [5, 1, 2], 0.4);
        let s = lvl.field_stats(Region::All);
        match s.first_unstable {
            Some(([5, 1, 2], Unstable::Mach(m))) => assert!(m > 0.3),
            other => panic!("{other:?}"),
        }
        let outside = Region::Outside(NodeBox {
            lo: [0, 0, 2],
            hi: [6, 5, 3],
        });
        assert_eq!(
            lvl.field_stats(outside).first_unstable,
            Some(([4, 3, 3], Unstable::NotFinite))
        );
    }
}
