//! The one interface through which a block's halo is filled before in-place streaming reads
//! it and folded back after streaming writes into it. Today the only implementation is the
//! periodic box on one block ([`Periodic`]); an MPI or multi-block version implements the same
//! trait by exchanging faces instead of wrapping them, and the kernels do not change.
//!
//! The exchange covers the y and z faces. The x faces are wrapped by the AA kernel itself, row
//! by row while the row is in cache (a block spans its level's whole periodic x extent; a split
//! over ranks cuts y and z): scattered one-value-per-row copies through a separate pass cost
//! about a sixth of a 128³ step.

use crate::field::Populations;
use crate::lattice::{C, Q};
use crate::real::Stored;
use rayon::prelude::*;

/// Fills and folds a block's y and z halo faces (edges and corners included where they lie on
/// them, x halo excepted).
pub trait HaloExchange<T: Stored> {
    /// Copies into every halo node the populations of the node it stands for, so a kernel that
    /// reads neighbours (the odd AA step) finds them there.
    fn fill(&self, pop: &mut Populations<T>);
    /// Moves every population a kernel wrote into a halo node (the odd AA step writes to
    /// neighbours) to the node it stands for.
    fn fold(&self, pop: &mut Populations<T>);
}

/// Fully periodic single block: halo node ≡ interior node at the wrapped position. The copy
/// lists are built once per block shape; fill and fold run one direction array per task.
///
/// One list per direction serves both: an odd step writes slot q of x + c_q and reads slot q
/// of x − c_ī = x + c_q as well (f_ī at x comes from slot q of x − c_ī), so the halo entries of
/// array q that are read are exactly those that are written. Filling only them, not all 19
/// arrays of every halo node, cuts the fill's scattered traffic about fourfold.
///
/// The entries come in runs along x (a face row is contiguous in both the halo and the
/// interior), so each move is a `copy_within` of a run rather than one scattered value.
#[derive(Debug, Clone, Default)]
pub struct Periodic {
    /// Per direction q: runs of (first halo cell h, first interior cell it stands for, length),
    /// with every h − c_q interior.
    moves: Vec<Vec<Run>>,
}

/// `len` consecutive halo cells from `halo` that stand for as many interior cells from `inner`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Run {
    halo: usize,
    inner: usize,
    len: usize,
}

/// Merges (halo, interior) cell pairs, in x-fastest order, into runs.
fn runs(pairs: &[(usize, usize)]) -> Vec<Run> {
    let mut out: Vec<Run> = Vec::new();
    for &(h, s) in pairs {
        match out.last_mut() {
            Some(r) if r.halo + r.len == h && r.inner + r.len == s => r.len += 1,
            _ => out.push(Run {
                halo: h,
                inner: s,
                len: 1,
            }),
        }
    }
    out
}

/// Calls `f(x, y, z)` for every halo node, in padded coordinates.
fn for_each_halo_node(padded: [usize; 3], mut f: impl FnMut(usize, usize, usize)) {
    let [px, py, pz] = padded;
    for z in 0..pz {
        for y in 0..py {
            let face = z == 0 || z == pz - 1 || y == 0 || y == py - 1;
            if face {
                for x in 0..px {
                    f(x, y, z);
                }
            } else {
                f(0, y, z);
                f(px - 1, y, z);
            }
        }
    }
}

/// Padded coordinate of the interior node a halo coordinate stands for.
#[inline]
fn wrap1(v: usize, n: usize) -> usize {
    if v == 0 {
        n
    } else if v == n + 1 {
        1
    } else {
        v
    }
}

impl Periodic {
    /// The copy lists for blocks shaped like `pop`.
    pub fn new<T: Stored>(pop: &Populations<T>) -> Self {
        let [nx, ny, nz] = pop.dims();
        let inside = |v: i64, n: usize| v >= 1 && v <= n as i64;
        let mut pairs = vec![Vec::new(); Q];
        let px = pop.padded()[0];
        for_each_halo_node(pop.padded(), |x, y, z| {
            if x == 0 || x == px - 1 {
                // The kernel wraps x itself (crate::kernel::aa).
                return;
            }
            let h = pop.cell(x, y, z);
            let s = pop.cell(wrap1(x, nx), wrap1(y, ny), wrap1(z, nz));
            for (q, c) in C.iter().enumerate().skip(1) {
                // Only direction q streamed into this halo node from the interior node h − c_q.
                let from = [
                    x as i64 - c[0] as i64,
                    y as i64 - c[1] as i64,
                    z as i64 - c[2] as i64,
                ];
                if inside(from[0], nx) && inside(from[1], ny) && inside(from[2], nz) {
                    pairs[q].push((h, s));
                }
            }
        });
        Periodic {
            moves: pairs.iter().map(|p| runs(p)).collect(),
        }
    }
}

impl<T: Stored> HaloExchange<T> for Periodic {
    fn fill(&self, pop: &mut Populations<T>) {
        let stride = pop.stride();
        pop.raw_mut()
            .par_chunks_mut(stride)
            .take(Q)
            .zip(self.moves.par_iter())
            .for_each(|(arr, moves)| {
                for r in moves {
                    arr.copy_within(r.inner..r.inner + r.len, r.halo);
                }
            });
    }

    fn fold(&self, pop: &mut Populations<T>) {
        let stride = pop.stride();
        pop.raw_mut()
            .par_chunks_mut(stride)
            .take(Q)
            .zip(self.moves.par_iter())
            .for_each(|(arr, moves)| {
                for r in moves {
                    arr.copy_within(r.halo..r.halo + r.len, r.inner);
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_merge_into_runs_only_where_both_sides_are_consecutive() {
        let pairs = [(10, 50), (11, 51), (12, 52), (13, 60), (20, 61), (21, 62)];
        let want = [
            Run {
                halo: 10,
                inner: 50,
                len: 3,
            },
            Run {
                halo: 13,
                inner: 60,
                len: 1,
            },
            Run {
                halo: 20,
                inner: 61,
                len: 2,
            },
        ];
        assert_eq!(runs(&pairs), want);
    }

    /// After a fill, every halo entry an odd step reads (array q at halo node h with h − c_q
    /// interior, x halo excepted) holds the value of the interior node h stands for.
    #[test]
    fn fill_puts_the_wrapped_interior_value_into_every_read_halo_entry() {
        let dims = [7, 4, 3];
        let mut pop = Populations::<f64>::new(dims);
        for (i, v) in pop.raw_mut().iter_mut().enumerate() {
            *v = i as f64;
        }
        Periodic::new(&pop).fill(&mut pop);
        let [px, py, pz] = pop.padded();
        let inside = |v: i64, n: usize| v >= 1 && v <= n as i64;
        let mut checked = 0;
        for z in 0..pz {
            for y in 0..py {
                for x in 1..px - 1 {
                    if inside(y as i64, dims[1]) && inside(z as i64, dims[2]) {
                        continue;
                    }
                    for (q, c) in C.iter().enumerate().skip(1) {
                        let from = [
                            x as i64 - c[0] as i64,
                            y as i64 - c[1] as i64,
                            z as i64 - c[2] as i64,
                        ];
                        if (0..3).all(|a| inside(from[a], dims[a])) {
                            let s =
                                pop.cell(wrap1(x, dims[0]), wrap1(y, dims[1]), wrap1(z, dims[2]));
                            let h = pop.cell(x, y, z);
                            assert_eq!(pop.get(pop.index(q, h)), pop.get(pop.index(q, s)));
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert!(checked > 100, "{checked}");
    }
}
