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
use crate::real::Real;
use rayon::prelude::*;

/// Fills and folds a block's y and z halo faces (edges and corners included where they lie on
/// them, x halo excepted).
pub trait HaloExchange<T: Real> {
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
#[derive(Debug, Clone, Default)]
pub struct Periodic {
    /// Per direction q: (halo cell h, interior cell it stands for) with h − c_q interior.
    moves: Vec<Vec<(usize, usize)>>,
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
    pub fn new<T: Real>(pop: &Populations<T>) -> Self {
        let [nx, ny, nz] = pop.dims();
        let inside = |v: i64, n: usize| v >= 1 && v <= n as i64;
        let mut moves = vec![Vec::new(); Q];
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
                    moves[q].push((h, s));
                }
            }
        });
        Periodic { moves }
    }
}

impl<T: Real> HaloExchange<T> for Periodic {
    fn fill(&self, pop: &mut Populations<T>) {
        let stride = pop.stride();
        pop.raw_mut()
            .par_chunks_mut(stride)
            .take(Q)
            .zip(self.moves.par_iter())
            .for_each(|(arr, moves)| {
                for &(h, s) in moves {
                    arr[h] = arr[s];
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
                for &(h, s) in moves {
                    arr[s] = arr[h];
                }
            });
    }
}
