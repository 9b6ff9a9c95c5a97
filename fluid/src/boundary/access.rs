//! [`LevelAccess`]: the population reads and writes of the boundary conditions (bounce-back and
//! momentum exchange, refill), served by a CPU [`Level`] itself or by [`GatheredNodes`], the
//! nodes of a device-resident level that the boundary needs, copied to the host and back. One
//! implementation of the boundary physics thus serves both backends, in the same f64
//! arithmetic on the same stored values.

use crate::lattice::{C, Q};
use crate::level::Level;
use crate::real::Stored;
use crate::surface::{linear, wrap};

/// A level's populations at the current step, by flat index.
pub trait LevelAccess: Sync {
    /// Node counts.
    fn dims(&self) -> [usize; 3];
    /// Body-force density (for the velocity u = (j + F/2)/ρ).
    fn force(&self) -> [f64; 3];
    /// Flat index of f_i(x, t), the population about to be collided at x ([`Level::incoming_index`]).
    fn incoming_index(&self, i: usize, x: [i64; 3]) -> usize;
    /// Value at a flat index.
    fn value(&self, idx: usize) -> f64;
    /// Overwrites the value at a flat index (rounded to the storage format).
    fn set_value(&mut self, idx: usize, v: f64);

    /// Flat index of the post-collision f_i*(x) of the last step: `incoming_index(i, x + c_i)`.
    #[inline]
    fn post_index(&self, i: usize, x: [i64; 3]) -> usize {
        let c = C[i];
        self.incoming_index(
            i,
            [
                x[0] + i64::from(c[0]),
                x[1] + i64::from(c[1]),
                x[2] + i64::from(c[2]),
            ],
        )
    }

    /// Pre-collision deviations g_i(x, t) of one node.
    fn node_populations(&self, x: [i64; 3]) -> [f64; Q] {
        let mut g = [0.0; Q];
        for (i, v) in g.iter_mut().enumerate() {
            *v = self.value(self.incoming_index(i, x));
        }
        g
    }

    /// (ρ, u) of one node, u = (j + F/2)/ρ.
    fn node_moments(&self, x: [i64; 3]) -> (f64, [f64; 3]) {
        let g = self.node_populations(x);
        let (d, u) = crate::collision::moments(&g, self.force());
        (1.0 + d, u)
    }
}

impl<T: Stored> LevelAccess for Level<T> {
    fn dims(&self) -> [usize; 3] {
        Level::dims(self)
    }
    fn force(&self) -> [f64; 3] {
        Level::force(self)
    }
    #[inline]
    fn incoming_index(&self, i: usize, x: [i64; 3]) -> usize {
        Level::incoming_index(self, i, x)
    }
    #[inline]
    fn post_index(&self, i: usize, x: [i64; 3]) -> usize {
        Level::post_index(self, i, x)
    }
    #[inline]
    fn value(&self, idx: usize) -> f64 {
        Level::value(self, idx)
    }
    #[inline]
    fn set_value(&mut self, idx: usize, v: f64) {
        Level::set_value(self, idx, v)
    }
    fn node_populations(&self, x: [i64; 3]) -> [f64; Q] {
        Level::node_populations(self, x)
    }
}

/// The incoming populations of some nodes of a level held elsewhere (a GPU), copied to the
/// host: flat index = slot of the node × 19 + i. Writes are rounded to `T` as the level
/// would round them and marked, so only they go back.
#[derive(Debug, Clone, Default)]
pub struct GatheredNodes<T: Stored> {
    dims: [usize; 3],
    force: [f64; 3],
    /// Linear node indices (x fastest, wrapped), sorted, distinct.
    nodes: Vec<usize>,
    /// Q values per node, the node's f_i(x, t) in direction order.
    values: Vec<f64>,
    dirty: Vec<bool>,
    format: std::marker::PhantomData<T>,
}

impl<T: Stored> GatheredNodes<T> {
    /// An empty set for a level of `dims` nodes under body force `force`.
    pub fn new(dims: [usize; 3], force: [f64; 3]) -> Self {
        GatheredNodes {
            dims,
            force,
            ..Default::default()
        }
    }

    /// Chooses the nodes to gather (coordinates wrapped periodically; repeats are merged); the
    /// values are then to be filled by [`GatheredNodes::fill`].
    pub fn select(&mut self, nodes: impl IntoIterator<Item = [i64; 3]>) {
        let dims = self.dims;
        self.nodes.clear();
        self.nodes
            .extend(nodes.into_iter().map(|x| linear(dims, wrap(dims, x))));
        self.nodes.sort_unstable();
        self.nodes.dedup();
        self.values.clear();
        self.values.resize(self.nodes.len() * Q, 0.0);
        self.dirty.clear();
        self.dirty.resize(self.nodes.len() * Q, false);
    }

    /// The chosen nodes' linear indices, in slot order.
    pub fn nodes(&self) -> &[usize] {
        &self.nodes
    }

    /// Fills every value: `values[slot × 19 + i]` is f_i of node `nodes()[slot]`.
    pub fn fill(&mut self, values: impl IntoIterator<Item = f64>) {
        for (v, w) in self.values.iter_mut().zip(values) {
            *v = w;
        }
    }

    /// The values written since [`GatheredNodes::select`], as (linear node, direction, value).
    pub fn written(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        self.dirty
            .iter()
            .enumerate()
            .filter(|(_, &d)| d)
            .map(|(k, _)| (self.nodes[k / Q], k % Q, self.values[k]))
    }

    fn slot(&self, x: [i64; 3]) -> usize {
        let key = linear(self.dims, wrap(self.dims, x));
        self.nodes
            .binary_search(&key)
            .unwrap_or_else(|_| panic!("node {x:?} was not gathered (boundary stencil too small)"))
    }
}

impl<T: Stored> LevelAccess for GatheredNodes<T> {
    fn dims(&self) -> [usize; 3] {
        self.dims
    }
    fn force(&self) -> [f64; 3] {
        self.force
    }
    #[inline]
    fn incoming_index(&self, i: usize, x: [i64; 3]) -> usize {
        self.slot(x) * Q + i
    }
    #[inline]
    fn value(&self, idx: usize) -> f64 {
        self.values[idx]
    }
    #[inline]
    fn set_value(&mut self, idx: usize, v: f64) {
        self.values[idx] = T::from_f64(v).to_f64();
        self.dirty[idx] = true;
    }
}
