//! Fixed sets of nodes of one level (the refinement's ghost, interface and restricted nodes)
//! with their population slots worked out once, so the per-step gathers and scatters do no
//! index arithmetic and run in parallel. The slow twins are [`Level::incoming_indices`] and
//! [`Level::post_indices`]; a test checks every slot against them at both parities.
//!
//! Where the AA pattern keeps f_i of node x (docs/method.md, "In-place streaming"): with A_i =
//! slot i of x and B_i = slot i of x + c_i (wrapped),
//! - incoming f_i(x, t): A_i at even t, B_ī at odd t;
//! - post-collision f_i*(x) of the last step: B_i at even t, A_ī at odd t.
//!
//! A node inside the box has B_i = A_i + offset(c_i); only nodes on the box's faces, whose
//! neighbours wrap, keep their 19 neighbour cells in a table.

use crate::lattice::{opposite, C, Q};
use crate::level::Level;
use crate::real::Stored;
use rayon::prelude::*;

/// Marks a node whose neighbours are all `cell + offset`.
const INNER: u32 = u32::MAX;

/// Nodes per parallel task: the work per node is a few hundred bytes.
const NODES_PER_TASK: usize = 512;

/// How many nodes ahead a pass over one node per item prefetches (the scatters here, the
/// refinement's stage 1).
pub(crate) const PREFETCH_NODES: usize = 16;

/// A fixed list of distinct nodes of one level and where their populations live.
#[derive(Debug, Clone, Default)]
pub struct NodeSet {
    /// Padded cell of each node.
    cells: Vec<u32>,
    /// Per node: its row of `neighbours`, or [`INNER`].
    face: Vec<u32>,
    /// Padded cells of wrap(x + c_i) for the face nodes.
    neighbours: Vec<[u32; Q]>,
    /// Cell offset of c_i.
    offsets: [isize; Q],
    /// Elements between direction arrays.
    stride: usize,
}

impl NodeSet {
    /// The set of `nodes` (interior coordinates, wrapped periodically) of `level`.
    ///
    /// # Panics
    /// If a node appears twice (the parallel scatters rely on distinct nodes owning distinct
    /// slots) or the grid has more than 2³² padded cells.
    pub fn new<T: Stored>(level: &Level<T>, nodes: &[[i64; 3]]) -> Self {
        let pop = level.populations();
        let dims = pop.dims();
        assert!(
            pop.stride() < INNER as usize,
            "grid too large for 32-bit cells"
        );
        let offsets = C.map(|c| pop.offset(c));
        let mut cells = Vec::with_capacity(nodes.len());
        let mut face = Vec::with_capacity(nodes.len());
        let mut neighbours = Vec::new();
        for &n in nodes {
            let w = pop.wrap(n);
            let cell = pop.cell(w[0] + 1, w[1] + 1, w[2] + 1);
            cells.push(cell as u32);
            let inner = (0..3).all(|a| w[a] >= 1 && w[a] + 1 < dims[a]);
            if inner {
                face.push(INNER);
            } else {
                face.push(neighbours.len() as u32);
                neighbours.push(C.map(|c| {
                    pop.interior_cell([
                        w[0] as i64 + i64::from(c[0]),
                        w[1] as i64 + i64::from(c[1]),
                        w[2] as i64 + i64::from(c[2]),
                    ]) as u32
                }));
            }
        }
        let mut sorted = cells.clone();
        sorted.sort_unstable();
        assert!(
            sorted.windows(2).all(|w| w[0] != w[1]),
            "a node set must not hold a node twice"
        );
        NodeSet {
            cells,
            face,
            neighbours,
            offsets,
            stride: pop.stride(),
        }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Flat index of slot `i` of node `k`'s cell (A_i).
    #[inline(always)]
    fn own(&self, k: usize, i: usize) -> usize {
        i * self.stride + self.cells[k] as usize
    }

    /// Flat index of slot `i` of node `k`'s neighbour along c_i (B_i).
    #[inline(always)]
    fn ahead(&self, k: usize, i: usize) -> usize {
        let f = self.face[k];
        let cell = if f == INNER {
            (self.cells[k] as isize + self.offsets[i]) as usize
        } else {
            self.neighbours[f as usize][i] as usize
        };
        i * self.stride + cell
    }

    /// Flat indices of the 19 incoming f_i(x, t) of node `k` (`even`: t is even).
    #[inline(always)]
    pub fn incoming(&self, k: usize, even: bool) -> [usize; Q] {
        // Plain loops: `array::from_fn` and `array::map` were not inlined here.
        let mut out = [0; Q];
        if even {
            for (i, o) in out.iter_mut().enumerate() {
                *o = self.own(k, i);
            }
        } else {
            for (i, o) in out.iter_mut().enumerate() {
                *o = self.ahead(k, opposite(i));
            }
        }
        out
    }

    /// Flat indices of `slots` of node `k` (`even`: t is even).
    #[inline(always)]
    pub fn slots(&self, slots: Slots, k: usize, even: bool) -> [usize; Q] {
        match slots {
            Slots::Incoming => self.incoming(k, even),
            Slots::Post => self.post(k, even),
        }
    }

    /// Flat indices of the 19 post-collision f_i*(x) of node `k` (`even`: t is even).
    #[inline(always)]
    pub fn post(&self, k: usize, even: bool) -> [usize; Q] {
        let mut out = [0; Q];
        if even {
            for (i, o) in out.iter_mut().enumerate() {
                *o = self.ahead(k, i);
            }
        } else {
            for (i, o) in out.iter_mut().enumerate() {
                *o = self.own(k, opposite(i));
            }
        }
        out
    }

    /// Prefetches node `k`'s `slots` in the storage at `base` (nothing past the set's end).
    #[inline(always)]
    fn prefetch<T>(&self, base: *const T, slots: Slots, k: usize, even: bool) {
        if k < self.len() {
            for &i in &self.slots(slots, k, even) {
                prefetch_line(base.wrapping_add(i));
            }
        }
    }
}

/// Which of a node's two population sets a gather or scatter touches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slots {
    /// f_i(x, t), about to be collided.
    Incoming,
    /// f_i*(x) of the last step.
    Post,
}

#[derive(Clone, Copy)]
struct SyncPtr<T>(*mut T);
// SAFETY: used only by the scatters below, where distinct nodes write distinct slots.
unsafe impl<T> Send for SyncPtr<T> {}
unsafe impl<T> Sync for SyncPtr<T> {}

impl<T> SyncPtr<T> {
    /// The pointer (a method, so closures capture the whole `Send` wrapper).
    fn get(self) -> *mut T {
        self.0
    }
}

/// A software prefetch of the cache line holding `p` (no-op off x86-64).
#[inline(always)]
fn prefetch_line<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint; it never faults, whatever the address.
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>(p.cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

impl<T: Stored> Level<T> {
    /// The 19 values of node `k` of `set`, widened to f64.
    #[inline(always)]
    pub fn gather(&self, set: &NodeSet, slots: Slots, k: usize) -> [f64; Q] {
        let even = self.steps().is_multiple_of(2);
        let idx = set.slots(slots, k, even);
        let raw = self.populations().raw();
        let mut out = [0.0; Q];
        for (o, &i) in out.iter_mut().zip(&idx) {
            *o = raw[i].to_f64();
        }
        out
    }

    /// Asks the caches for node `k`'s slots (a hint; nothing if `k` is past the set's end).
    /// The interface stages read 19 arrays at scattered nodes, more streams than the hardware
    /// prefetchers follow, so without it they wait on memory node by node.
    #[inline(always)]
    pub fn prefetch(&self, set: &NodeSet, slots: Slots, k: usize) {
        let even = self.steps().is_multiple_of(2);
        set.prefetch(self.populations().raw().as_ptr(), slots, k, even);
    }

    /// The values of every node of `set` into `out` (one row per node), in parallel.
    pub fn gather_all(&self, set: &NodeSet, slots: Slots, out: &mut [[T; Q]]) {
        assert_eq!(out.len(), set.len());
        let even = self.steps().is_multiple_of(2);
        let raw = self.populations().raw();
        out.par_iter_mut()
            .with_min_len(NODES_PER_TASK)
            .enumerate()
            .for_each(|(k, o)| {
                let idx = set.slots(slots, k, even);
                for (v, &i) in o.iter_mut().zip(&idx) {
                    *v = raw[i];
                }
            });
    }

    /// Writes `values` (one row per node of `set`, or of its first `values.len()` nodes) into
    /// the given slots, in parallel.
    pub fn scatter_all<V: Copy + Sync>(
        &mut self,
        set: &NodeSet,
        slots: Slots,
        values: &[[V; Q]],
        convert: impl Fn(V) -> T + Sync,
    ) {
        assert!(values.len() <= set.len());
        let even = self.steps().is_multiple_of(2);
        let raw = self.populations_mut().raw_mut();
        let len = raw.len();
        let base = SyncPtr(raw.as_mut_ptr());
        values
            .par_iter()
            .with_min_len(NODES_PER_TASK)
            .enumerate()
            .for_each(|(k, v)| {
                set.prefetch(base.get().cast_const(), slots, k + PREFETCH_NODES, even);
                let idx = set.slots(slots, k, even);
                for (&i, &x) in idx.iter().zip(v) {
                    assert!(i < len);
                    // SAFETY: in bounds (checked); the incoming (and the post) slots of
                    // distinct nodes are distinct — each is a bijection of the slots — and a
                    // set holds no node twice (checked at construction), so no two tasks
                    // write one location, and nothing reads the storage meanwhile.
                    unsafe { *base.get().add(i) = convert(x) };
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every slot of a set equals the slow per-node index functions, at both parities, for
    /// nodes inside the box, on its faces, edges and corners.
    #[test]
    fn slots_equal_the_per_node_index_functions() {
        let mut lvl = Level::<f32>::new([6, 5, 4], 0.1, [0.0; 3]);
        let mut nodes = vec![];
        for z in 0..4 {
            for y in 0..5 {
                for x in 0..6 {
                    nodes.push([x, y, z]);
                }
            }
        }
        let set = NodeSet::new(&lvl, &nodes);
        for _ in 0..2 {
            let even = lvl.steps().is_multiple_of(2);
            for (k, &n) in nodes.iter().enumerate() {
                assert_eq!(set.incoming(k, even), lvl.incoming_indices(n), "{n:?}");
                assert_eq!(set.post(k, even), lvl.post_indices(n), "{n:?}");
            }
            lvl.stream_collide();
        }
    }

    #[test]
    fn gather_and_scatter_round_trip() {
        let mut lvl = Level::<f64>::new([5, 4, 3], 0.1, [0.0; 3]);
        lvl.init_equilibrium(|p| (1e-3 * p[0] as f64, [0.01 * p[1] as f64, 0.0, 0.0]));
        lvl.stream_collide();
        let nodes: Vec<[i64; 3]> = (0..5).map(|x| [x, 3, 2]).collect();
        let set = NodeSet::new(&lvl, &nodes);
        for slots in [Slots::Incoming, Slots::Post] {
            let mut vals = vec![[0.0; Q]; set.len()];
            lvl.gather_all(&set, slots, &mut vals);
            for (k, n) in nodes.iter().enumerate() {
                let slow = match slots {
                    Slots::Incoming => lvl.incoming_indices(*n),
                    Slots::Post => lvl.post_indices(*n),
                }
                .map(|i| lvl.value(i));
                assert_eq!(vals[k], slow);
                assert_eq!(lvl.gather(&set, slots, k), slow);
            }
            let doubled: Vec<[f64; Q]> = vals.iter().map(|r| r.map(|v| 2.0 * v + 1.0)).collect();
            lvl.scatter_all(&set, slots, &doubled, |v| v);
            let mut back = vec![[0.0; Q]; set.len()];
            lvl.gather_all(&set, slots, &mut back);
            assert_eq!(back, doubled);
        }
    }

    #[test]
    #[should_panic(expected = "twice")]
    fn a_node_twice_is_refused() {
        let lvl = Level::<f32>::new([4, 4, 4], 0.1, [0.0; 3]);
        NodeSet::new(&lvl, &[[1, 1, 1], [5, 1, 1]]);
    }
}
