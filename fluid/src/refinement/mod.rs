//! Two-level grid refinement (seed §2.1.3–2.1.4, docs/method.md §2): a coarse level (Δc = 2) over the
//! whole periodic box and a fine level (Δf = 1) over the fine box, cell-centred and staggered
//! (coarse nodes between fine nodes), two fine steps per coarse step, non-equilibrium rescaled
//! between levels so both have the same physical viscosity (τ_f − ½ = 2(τ_c − ½)).
//!
//! The coupling is written so that mass is conserved exactly (the issue asks for 1e-10 over 10⁴
//! fine steps), in the volumetric form of Rohde et al. (2006) with the rescaling of Dupuis &
//! Chopard (2003); docs/method.md gives the derivation. Regions:
//! - *interface* coarse cells I_c: the outermost layer of coarse cells inside the fine box;
//! - *ghost* fine cells F_I: the fine cells inside I_c (the outer two fine layers);
//! - *active* fine cells: the rest of the fine box; *interior* coarse cells: the coarse cells
//!   over them (overwritten by restriction every coarse step).
//!
//! One coarse step (fine time t → t + 2):
//! 1. explode: from each I_c cell's pre-collision populations build fine post-collision values
//!    (regularized, Π_neq scaled by τ_f/(2τ_c) and relaxed with the fine λ), interpolated
//!    linearly to its 8 ghost cells from the neighbouring coarse cells, each population at the
//!    point where it first can enter an active cell (one unit along c_i further when it must
//!    cross the second ghost layer first); the mass this moves is booked in step 5;
//! 2. coarse stream-collide;
//! 3. fine step 1, after which the ghost cells' post-collision populations are the exploded ones;
//! 4. fine step 2 in which ghost cells do not collide (their populations stream on unchanged), so
//!    exploded populations cross the two ghost layers in exactly one coarse step;
//! 5. coalesce: each I_c cell takes, for directions arriving from outside the fine box, the
//!    coarse-streamed value and otherwise the mean of its 8 ghost cells; that fixes its density,
//!    while velocity and non-equilibrium flux are the coarse level's own (step 6 keeps them
//!    consistent with the fine solution); the density is corrected by the difference
//!    between the coarse-scaled populations the cell sent out of the fine box in 2. and the
//!    fine-scaled ones its ghosts lost, which makes the total mass exact;
//! 6. restrict the interior coarse cells from the fine level: mean of their 8 fine cells with the
//!    non-equilibrium flux scaled by 2τ_c/τ_f, the flux taken as the mean over the pair's two
//!    fine steps (docs/method.md eq. 62: a fine flux that alternates every step is not aliased
//!    into the coarse level). They feed the interface cells' flux in 5 and the coarse output;
//!    their mass is the fine level's and is not counted twice.
//!
//! Fine steps alternate between the two halves: `before_fine` / `stream_collide_fine` /
//! `after_fine` do 1–3 around the first fine step of a pair and 4–6 around the second (stages 2.3 and 2.6 of one fluid step;
//! these six are R1–R6 in docs/ARCHITECTURE.md).
//!
//! The coupling costs O(interface): every node list and its population slots are worked out
//! once ([`crate::nodes`]), each stage runs in parallel over interface cells and prefetches
//! the scattered cells it reads a few cells ahead ([`Level::prefetch`]), and only the
//! interior coarse cells the interface reads (those with a D3Q19 neighbour in I_c) are
//! restricted in 6. — deeper interior cells feed nothing outside the fine box, so restricting
//! them every coarse step (a full read of the fine level) changed no result. Their coarse
//! values are left to drift and are never read: output takes them from the fine level
//! ([`Refinement::coarse_macroscopic`]), diagnostics and mass skip them. The node-by-node
//! version is kept as [`mod@reference`] and a test holds this one to it bit for bit.

pub mod reference;

use crate::collision::{collide, equilibrium, moments, tau, Relaxation};
use crate::error::FluidError;
use crate::lattice::{C, Q};
use crate::level::Level;
use crate::nodes::{NodeSet, Slots, PREFETCH_NODES};
use crate::profile::{Stage, StageClock};
use crate::real::Stored;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Interface cells per parallel task.
const CELLS_PER_TASK: usize = 64;

/// How many interface or restricted cells ahead the stages prefetch their eight fine cells
/// (and, in stage 5, the coarse cell with them); passes over single coarse nodes use
/// [`PREFETCH_NODES`].
const PREFETCH_CELLS: usize = 8;

/// Fine layers of ghost cells on each face of the fine box.
const GHOST_LAYERS: usize = 2;

/// Per interface cell: which populations cross the fine box's faces.
#[derive(Debug, Clone, Copy)]
struct Crossings {
    /// Bit i set: the direction-i population arrives from a coarse cell outside the fine box.
    from_outside: u32,
    /// Bit i set: the direction-i population leaves for a coarse cell outside the fine box.
    to_outside: u32,
}

/// What a checkpoint keeps of the coarse level ([`Refinement::state`]). The field order is the
/// checkpoint layout (bincode writes fields in declaration order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoarseState {
    /// Coarse steps taken.
    pub steps: u64,
    /// Raw coarse population storage, widened to f64 (exact for f32).
    pub populations: Vec<f64>,
    /// Per interface cell: the mass imbalance of stage 1, which stage 5 takes back.
    pub imbalance: Vec<f64>,
    /// Per restricted cell: the non-equilibrium part of its fine mean after the first fine step
    /// of the pair, which stage 6 averages with the second's (eq. 62).
    pub first_flux: Vec<[f64; Q]>,
}

/// The coarse level and the coupling data of a two-level grid.
#[derive(Debug, Clone)]
pub struct Refinement<T: Stored> {
    coarse: Level<T>,
    /// Coarse index of the fine box's first coarse cell.
    lo: [i64; 3],
    /// Fine box size in coarse cells.
    n: [i64; 3],
    interface: Vec<Crossings>,
    /// Coarse cells whose exploded populations stage 1 needs: the interface cells first (in
    /// interface order), then their axis neighbours.
    explode_nodes: NodeSet,
    /// Per interface cell and axis: rows of `exploded` of its (+, −) neighbours.
    axis_neighbours: Vec<[[u32; 2]; 3]>,
    exploded: Vec<[f64; Q]>,
    /// Ghost fine cells, eight per interface cell in its sub-cell order (bit a of the sub-cell
    /// number: the +side along axis a).
    ghosts: NodeSet,
    /// Per ghost cell: bit i set when b + c_i is a ghost too, so the direction-i population
    /// crosses a second ghost before it can reach an active cell.
    two_step: Vec<u32>,
    /// Per interface cell: Σ over populations leaving the fine box of (coarse − exploded)
    /// post-collision value, the density the coarse side gains over the fine side's loss.
    imbalance: Vec<f64>,
    /// Per ghost, in `ghosts` order: its exploded post-collision populations, built in stage 1
    /// and written into its post-collision slots after the first fine step (stage 3).
    exploded_ghosts: Vec<[T; Q]>,
    coalesced: Vec<[f64; Q]>,
    /// Interior coarse cells the interface reads, and their eight fine cells each.
    restricted_nodes: NodeSet,
    restrict_sources: NodeSet,
    restricted: Vec<[f64; Q]>,
    /// Per restricted cell: the first fine step's flux ([`CoarseState::first_flux`]).
    first_flux: Vec<[f64; Q]>,
    /// The whole interior box, for output and diagnostics.
    interior_box: crate::moments::NodeBox,
    explode: Relaxation<f64>,
    coarse_relax: Relaxation<f64>,
    coalesce: Relaxation<f64>,
    regularize: Relaxation<f64>,
    /// Time per stage, when switched on ([`Refinement::clock_mut`]).
    clock: StageClock,
}

/// Fine cell of sub-cell `k` (bit a: +side along a) of coarse cell `c`.
fn sub_cell(c: [i64; 3], lo: [i64; 3], k: usize) -> [i64; 3] {
    [0, 1, 2].map(|a| 2 * (c[a] - lo[a]) + ((k >> a) & 1) as i64)
}

fn offset(c: [i64; 3], d: [i32; 3], sign: i64) -> [i64; 3] {
    [0, 1, 2].map(|a| c[a] + sign * i64::from(d[a]))
}

impl<T: Stored> Refinement<T> {
    /// Couples a coarse level of `coarse_dims` nodes, at rest with `free_stream`, to the `fine`
    /// level, whose lower faces sit at `fine_offset` (even, fine units); the viscosity is the
    /// fine level's.
    pub fn new(
        coarse_dims: [usize; 3],
        fine: &Level<T>,
        fine_offset: [usize; 3],
        free_stream: [f64; 3],
    ) -> Self {
        let (fine_dims, nu) = (fine.dims(), fine.viscosity());
        let mut coarse = Level::new(coarse_dims, nu / 2.0, [0.0; 3]);
        coarse.init_equilibrium(|_| (0.0, free_stream));
        let lo = fine_offset.map(|o| (o / 2) as i64);
        let n = fine_dims.map(|d| (d / 2) as i64);
        let inside = |c: [i64; 3]| (0..3).all(|a| c[a] >= lo[a] && c[a] < lo[a] + n[a]);
        let on_layer = |c: [i64; 3]| (0..3).any(|a| c[a] == lo[a] || c[a] == lo[a] + n[a] - 1);
        let mut iface_cells = Vec::new();
        let mut interface = Vec::new();
        let mut ghost_cells = Vec::new();
        let mut interior_needed = Vec::new();
        for z in lo[2]..lo[2] + n[2] {
            for y in lo[1]..lo[1] + n[1] {
                for x in lo[0]..lo[0] + n[0] {
                    let c = [x, y, z];
                    if !on_layer(c) {
                        let near = C.iter().any(|d| on_layer(offset(c, *d, 1)));
                        if near {
                            interior_needed.push(c);
                        }
                        continue;
                    }
                    ghost_cells.extend((0..8).map(|k| sub_cell(c, lo, k)));
                    let (mut from_outside, mut to_outside) = (0u32, 0u32);
                    for (i, ci) in C.iter().enumerate() {
                        if !inside(offset(c, *ci, -1)) {
                            from_outside |= 1 << i;
                        }
                        if !inside(offset(c, *ci, 1)) {
                            to_outside |= 1 << i;
                        }
                    }
                    iface_cells.push(c);
                    interface.push(Crossings {
                        from_outside,
                        to_outside,
                    });
                }
            }
        }
        // Stage 1's cells: the interface, then each new axis neighbour once.
        let mut explode_cells = iface_cells.clone();
        let mut row: HashMap<[i64; 3], u32> = iface_cells
            .iter()
            .enumerate()
            .map(|(k, c)| (*c, k as u32))
            .collect();
        let mut axis_neighbours = Vec::with_capacity(iface_cells.len());
        for c in &iface_cells {
            let mut nb = [[0u32; 2]; 3];
            for (a, pair) in nb.iter_mut().enumerate() {
                for (s, slot) in pair.iter_mut().enumerate() {
                    let mut p = *c;
                    p[a] += if s == 0 { 1 } else { -1 };
                    // Periodic: a fine box spanning the coarse box wraps onto itself.
                    let p = coarse.populations().wrap(p).map(|v| v as i64);
                    *slot = *row.entry(p).or_insert_with(|| {
                        explode_cells.push(p);
                        (explode_cells.len() - 1) as u32
                    });
                }
            }
            axis_neighbours.push(nb);
        }
        let nf = fine_dims.map(|d| d as i64);
        let ghost_at = |f: [i64; 3]| {
            (0..3).all(|a| f[a] >= 0 && f[a] < nf[a])
                && (0..3).any(|a| f[a] < 2 || f[a] >= nf[a] - 2)
        };
        let two_step = ghost_cells
            .iter()
            .map(|f| {
                let mut m = 0u32;
                for (i, c) in C.iter().enumerate() {
                    if ghost_at(offset(*f, *c, 1)) {
                        m |= 1 << i;
                    }
                }
                m
            })
            .collect();
        let restrict_cells: Vec<[i64; 3]> = interior_needed
            .iter()
            .flat_map(|c| (0..8).map(move |k| sub_cell(*c, lo, k)))
            .collect();
        let (tf, tc) = (tau(nu), tau(nu / 2.0));
        let s = 2.0 * tc / tf;
        let box_lo = lo.map(|v| v as usize + 1);
        let box_hi = [0, 1, 2].map(|a| (lo[a] + n[a] - 1) as usize);
        Refinement {
            lo,
            n,
            explode_nodes: NodeSet::new(&coarse, &explode_cells),
            exploded: vec![[0.0; Q]; explode_cells.len()],
            axis_neighbours,
            imbalance: vec![0.0; interface.len()],
            exploded_ghosts: vec![[T::default(); Q]; ghost_cells.len()],
            coalesced: vec![[0.0; Q]; interface.len()],
            ghosts: NodeSet::new(fine, &ghost_cells),
            two_step,
            restricted_nodes: NodeSet::new(&coarse, &interior_needed),
            restrict_sources: NodeSet::new(fine, &restrict_cells),
            restricted: vec![[0.0; Q]; interior_needed.len()],
            first_flux: vec![[0.0; Q]; interior_needed.len()],
            interface,
            interior_box: crate::moments::NodeBox {
                lo: box_lo,
                hi: box_hi,
            },
            coarse,
            explode: Relaxation {
                shear: (tf - 1.0) / (2.0 * tc),
                bulk: 0.0,
                force: [0.0; 3],
            },
            coarse_relax: Relaxation::new(nu / 2.0, [0.0; 3]),
            coalesce: Relaxation {
                shear: s,
                bulk: s,
                force: [0.0; 3],
            },
            regularize: Relaxation {
                shear: 1.0,
                bulk: 1.0,
                force: [0.0; 3],
            },
            clock: StageClock::default(),
        }
    }

    /// Time per stage (R1–R6) of the calls since it was switched on.
    pub fn clock(&self) -> &StageClock {
        &self.clock
    }

    /// The stage clock, to switch it on or off.
    pub fn clock_mut(&mut self) -> &mut StageClock {
        &mut self.clock
    }

    /// The coarse level.
    pub fn coarse(&self) -> &Level<T> {
        &self.coarse
    }

    /// The coarse level's evolving state, for checkpoints.
    pub fn state(&self) -> CoarseState {
        CoarseState {
            steps: self.coarse.steps(),
            populations: self
                .coarse
                .populations()
                .raw()
                .iter()
                .map(|v| v.to_f64())
                .collect(),
            imbalance: self.imbalance.clone(),
            first_flux: self.first_flux.clone(),
        }
    }

    /// Restores [`Refinement::state`]; false if the sizes do not match.
    pub fn restore(&mut self, s: &CoarseState) -> bool {
        if s.imbalance.len() != self.imbalance.len()
            || s.first_flux.len() != self.first_flux.len()
            || !self.coarse.restore(&s.populations, s.steps)
        {
            return false;
        }
        self.imbalance.copy_from_slice(&s.imbalance);
        self.first_flux.copy_from_slice(&s.first_flux);
        true
    }

    /// Whether coarse node `c` lies under the fine box's active region (its values are output
    /// only).
    pub fn is_interior(&self, c: [i64; 3]) -> bool {
        (0..3).all(|a| c[a] > self.lo[a] && c[a] < self.lo[a] + self.n[a] - 1)
    }

    /// The coarse nodes under the fine box's active region, as a box.
    pub fn interior_box(&self) -> crate::moments::NodeBox {
        self.interior_box
    }

    /// Whether fine node `f` is a ghost node (outer two layers of the fine box).
    pub fn is_ghost(&self, f: [i64; 3]) -> bool {
        let g = GHOST_LAYERS as i64;
        (0..3).any(|a| f[a] < g || f[a] >= 2 * self.n[a] - g)
    }

    /// The fine level's active nodes (all but the two ghost layers), as a box.
    pub fn active_box(&self) -> crate::moments::NodeBox {
        crate::moments::NodeBox {
            lo: [2; 3],
            hi: self.n.map(|v| 2 * v as usize - 2),
        }
    }

    /// Work before the fine level's kernel; the fine level's step count says which half.
    pub fn before_fine(&mut self, fine: &Level<T>) {
        self.clock.restart();
        if fine.steps().is_multiple_of(2) {
            // 1. explode (from the pre-collision coarse state): once per cell of the stencil.
            let (coarse, explode, crelax) = (&self.coarse, &self.explode, &self.coarse_relax);
            let set = &self.explode_nodes;
            let (at_interface, beside) = self.exploded.split_at_mut(self.interface.len());
            // The interface cells (the set's first rows) also book what they send out of the
            // fine box, less their own density; the ghosts' part is added below once their
            // values are known.
            at_interface
                .par_iter_mut()
                .zip(self.imbalance.par_iter_mut())
                .zip(&self.interface)
                .with_min_len(CELLS_PER_TASK)
                .enumerate()
                .for_each(|(k, ((e, imb), cell))| {
                    coarse.prefetch(set, Slots::Incoming, k + PREFETCH_NODES);
                    let g = coarse.gather(set, Slots::Incoming, k);
                    *e = collide(&g, explode);
                    let c = collide(&g, crelax);
                    *imb = (0..Q)
                        .filter(|i| cell.to_outside & (1 << i) != 0)
                        .map(|i| c[i])
                        .sum::<f64>()
                        - g.iter().sum::<f64>();
                });
            let first = at_interface.len();
            beside
                .par_iter_mut()
                .with_min_len(CELLS_PER_TASK)
                .enumerate()
                .for_each(|(j, e)| {
                    coarse.prefetch(set, Slots::Incoming, first + j + PREFETCH_NODES);
                    *e = collide(&coarse.gather(set, Slots::Incoming, first + j), explode);
                });
            let (exploded, two_step) = (&self.exploded, &self.two_step);
            self.interface
                .par_iter()
                .zip(&self.axis_neighbours)
                .zip(self.imbalance.par_iter_mut())
                .zip(self.exploded_ghosts.par_chunks_mut(8))
                .with_min_len(CELLS_PER_TASK)
                .enumerate()
                .for_each(|(k, (((cell, nb), imb), ghost_values))| {
                    // Linear in space: exploded populations of the two neighbours along each
                    // axis (outside: coarse; inside: restricted from fine; both valid coarse
                    // states). Sub-cell centres sit ±½ fine unit = ±¼ coarse cell from the
                    // centre, so the change is (e₊ − e₋)/8; the eight offsets sum to zero.
                    let mut slope = [[0.0; Q]; 3];
                    for a in 0..3 {
                        let (eu, ed) = (&exploded[nb[a][0] as usize], &exploded[nb[a][1] as usize]);
                        for i in 0..Q {
                            slope[a][i] = (eu[i] - ed[i]) / 8.0;
                        }
                    }
                    let e = &exploded[k];
                    for (b, out) in ghost_values.iter_mut().enumerate() {
                        let mut side = [-1.0; 3];
                        for (a, s) in side.iter_mut().enumerate() {
                            if (b >> a) & 1 == 1 {
                                *s = 1.0;
                            }
                        }
                        let v = ghost_value(e, &slope, side, two_step[8 * k + b]);
                        // Mass the ghost carries in (X) and out of the fine box (Out):
                        // imbalance = Σ_out f*_c + (X − Out)/8 − δρ_c (docs/method.md), added
                        // in sub-cell order.
                        let x: f64 = v.iter().sum();
                        let o: f64 = (0..Q)
                            .filter(|i| cell.to_outside & (1 << i) != 0)
                            .map(|i| v[i])
                            .sum();
                        *imb += (x - o) / 8.0;
                        for (o, x) in out.iter_mut().zip(&v) {
                            *o = T::from_f64(*x);
                        }
                    }
                });
            self.clock.lap(Stage::Explode);
            // 2. coarse stream-collide.
            self.coarse.stream_collide();
            self.clock.lap(Stage::CoarseKernel);
        }
    }

    /// The fine level's kernel. In the second fine step of a pair the ghosts keep their
    /// pre-collision populations (4.): they stream without colliding, in the kernel's own sweep
    /// (saving them before and writing them back after cost two scattered passes over them).
    pub fn stream_collide_fine(&self, fine: &mut Level<T>) {
        let band = if fine.steps().is_multiple_of(2) {
            0
        } else {
            GHOST_LAYERS
        };
        fine.stream_collide_inside(band);
    }

    /// Work after the fine level's kernel (and its boundaries): after the first fine step of a
    /// pair stage 3 and the first half of stage 6's flux (eq. 62), after the second stages 5
    /// and 6.
    pub fn after_fine(&mut self, fine: &mut Level<T>) {
        self.clock.restart();
        if fine.steps().is_multiple_of(2) {
            self.coalesce(fine);
            self.clock.lap(Stage::Coalesce);
            self.restrict(fine);
            self.clock.lap(Stage::Restrict);
        } else {
            // 3. the ghosts' post-collision populations are the exploded ones.
            fine.scatter_all(&self.ghosts, Slots::Post, &self.exploded_ghosts, |v| v);
            self.clock.lap(Stage::GhostPost);
            // The first half of stage 6's flux (eq. 62).
            let sources = &self.restrict_sources;
            self.first_flux
                .par_iter_mut()
                .with_min_len(CELLS_PER_TASK)
                .enumerate()
                .for_each(|(m, out)| {
                    prefetch_cell(fine, sources, m + PREFETCH_CELLS);
                    *out = flux(&fine_mean(fine, sources, m));
                });
            self.clock.lap(Stage::FirstFlux);
        }
    }

    /// Stage 5: coalesce ghost populations into the interface coarse cells.
    fn coalesce(&mut self, fine: &Level<T>) {
        let (coarse, regularize) = (&self.coarse, &self.regularize);
        let (ghosts, cells) = (&self.ghosts, &self.explode_nodes);
        self.interface
            .par_iter()
            .zip(self.imbalance.par_iter())
            .zip(self.coalesced.par_iter_mut())
            .with_min_len(CELLS_PER_TASK)
            .enumerate()
            .for_each(|(k, ((cell, imb), out))| {
                prefetch_cell(fine, ghosts, k + PREFETCH_CELLS);
                coarse.prefetch(cells, Slots::Incoming, k + PREFETCH_CELLS);
                let mut g = [0.0; Q];
                let mut sums = [0.0; Q];
                for b in 0..8 {
                    let p = fine.gather(ghosts, Slots::Incoming, 8 * k + b);
                    for i in 0..Q {
                        sums[i] += p[i];
                    }
                }
                let coarse_now = coarse.gather(cells, Slots::Incoming, k);
                for i in 0..Q {
                    g[i] = if cell.from_outside & (1 << i) != 0 {
                        coarse_now[i]
                    } else {
                        sums[i] / 8.0
                    };
                }
                // The coarse side sent out coarse-scaled populations where the fine side lost
                // fine-scaled ones; taking the difference back here keeps total mass exact.
                g[0] -= imb;
                // The density is the coalesced one (exact mass balance); velocity and
                // non-equilibrium flux are the coarse level's own streamed state, which its
                // neighbours inside the fine box feed from the restricted fine solution
                // (step 6). Taking j from the coalesced set instead adds a first-order
                // interface diffusion (fine populations that reach a ghost in one step count as
                // two-step coarse ones), and rescaling the mixed set's flux is unstable.
                let zero = [0.0; 3];
                let (d_mix, _) = moments(&g, zero);
                let (d_now, u_now) = moments(&coarse_now, zero);
                let (e_mix, e_now) = (equilibrium(d_mix, u_now), equilibrium(d_now, u_now));
                for i in 0..Q {
                    g[i] = coarse_now[i] + e_mix[i] - e_now[i];
                }
                *out = collide(&g, regularize);
            });
        // The interface cells are the first rows of the stage-1 set.
        self.coarse.scatter_all(
            &self.explode_nodes,
            Slots::Incoming,
            &self.coalesced,
            T::from_f64,
        );
    }

    /// Stage 6: the interior coarse cells the interface reads, from the mean of their fine
    /// cells, flux rescaled.
    fn restrict(&mut self, fine: &Level<T>) {
        let (relax, sources) = (&self.coalesce, &self.restrict_sources);
        self.restricted
            .par_iter_mut()
            .zip(self.first_flux.par_iter())
            .with_min_len(CELLS_PER_TASK)
            .enumerate()
            .for_each(|(m, (out, first))| {
                prefetch_cell(fine, sources, m + PREFETCH_CELLS);
                *out = collide(&two_step_mean(&fine_mean(fine, sources, m), first), relax);
            });
        self.coarse.scatter_all(
            &self.restricted_nodes,
            Slots::Incoming,
            &self.restricted,
            T::from_f64,
        );
    }

    /// Density and velocity of every coarse node, x fastest, those under the fine box's active
    /// region from the mean of their eight fine cells (the coarse level does not keep them).
    pub fn coarse_macroscopic(&self, fine: &Level<T>) -> (Vec<f64>, Vec<[f64; 3]>) {
        let (mut rho, mut vel) = self.coarse.macroscopic();
        let [cx, cy, _] = self.coarse.dims();
        let b = self.interior_box;
        for z in b.lo[2]..b.hi[2] {
            for y in b.lo[1]..b.hi[1] {
                for x in b.lo[0]..b.hi[0] {
                    let c = [x as i64, y as i64, z as i64];
                    let mut mean = [0.0; Q];
                    for k in 0..8 {
                        let p = fine.node_populations(sub_cell(c, self.lo, k));
                        for i in 0..Q {
                            mean[i] += p[i] / 8.0;
                        }
                    }
                    let (d, u) = moments(&mean, [0.0; 3]);
                    let at = x + cx * (y + cy * z);
                    rho[at] = 1.0 + d;
                    vel[at] = u;
                }
            }
        }
        (rho, vel)
    }

    /// Total mass of the two-level system: 8 × coarse density outside the active region plus
    /// the fine density of active nodes, summed in f64 in a fixed order. Exactly conserved by
    /// the coupling. Valid after an even number of fine steps.
    pub fn total_mass(&self, fine: &Level<T>) -> f64 {
        let [cx, cy, cz] = self.coarse.dims();
        let mut m = 0.0;
        for z in 0..cz as i64 {
            for y in 0..cy as i64 {
                for x in 0..cx as i64 {
                    if !self.is_interior([x, y, z]) {
                        let g = self.coarse.node_populations([x, y, z]);
                        m += 8.0 * (1.0 + g.iter().sum::<f64>());
                    }
                }
            }
        }
        let [fx, fy, fz] = fine.dims();
        for z in 0..fz as i64 {
            for y in 0..fy as i64 {
                for x in 0..fx as i64 {
                    if !self.is_ghost([x, y, z]) {
                        let g = fine.node_populations([x, y, z]);
                        m += 1.0 + g.iter().sum::<f64>();
                    }
                }
            }
        }
        m
    }
}

/// Prefetches the incoming populations of the eight fine cells `8m … 8m + 7` of `sources`
/// (the sub-cells of interface or restricted cell `m`).
#[inline(always)]
fn prefetch_cell<T: Stored>(fine: &Level<T>, sources: &NodeSet, m: usize) {
    for k in 0..8 {
        fine.prefetch(sources, Slots::Incoming, 8 * m + k);
    }
}

/// Mean of the incoming populations of restricted cell `m`'s eight fine cells.
fn fine_mean<T: Stored>(fine: &Level<T>, sources: &NodeSet, m: usize) -> [f64; Q] {
    let mut sums = [0.0; Q];
    for k in 0..8 {
        let p = fine.gather(sources, Slots::Incoming, 8 * m + k);
        for i in 0..Q {
            sums[i] += p[i] / 8.0;
        }
    }
    sums
}

/// The non-equilibrium part f − f_eq(ρ, u) of a population set.
pub(crate) fn flux(g: &[f64; Q]) -> [f64; Q] {
    let (d, u) = moments(g, [0.0; 3]);
    let e = equilibrium(d, u);
    std::array::from_fn(|i| g[i] - e[i])
}

/// Eq. (62): the second fine step's populations `second` with their non-equilibrium part
/// replaced by the mean of both steps' (`first` is the first step's, from [`flux`]); ρ and j
/// stay the second step's, so mass and momentum are those of the fine level now.
pub(crate) fn two_step_mean(second: &[f64; Q], first: &[f64; Q]) -> [f64; Q] {
    let now = flux(second);
    std::array::from_fn(|i| second[i] + 0.5 * (first[i] - now[i]))
}

/// Exploded post-collision populations of one ghost: linear in space about its coarse cell's
/// centre (`side`: ±1 per axis), evaluated where each population will be when it can first
/// reach an active cell (one fine unit further along c_i if it crosses a second ghost first).
#[inline(always)]
fn ghost_value(e: &[f64; Q], slope: &[[f64; Q]; 3], side: [f64; 3], two_step: u32) -> [f64; Q] {
    let mut v = [0.0; Q];
    for i in 0..Q {
        // Offsets in half fine units: ±1 for the sub-cell centre, +2 c_i when shifted.
        let shift = if two_step & (1 << i) != 0 { 2.0 } else { 0.0 };
        v[i] = e[i];
        for a in 0..3 {
            v[i] += (side[a] + shift * f64::from(C[i][a])) * slope[a][i];
        }
    }
    v
}

/// Changes the frame of reference of a one- or two-level grid by `dv` (fine lattice units per
/// step): every node's velocity becomes u − dv ([`Level::shift_velocity`]). With two levels
/// only between coarse steps (after an even number of fine steps), where both levels are at the
/// same time and no interface data is in flight.
pub fn shift_frame<T: Stored>(
    fine: &mut Level<T>,
    refinement: Option<&mut Refinement<T>>,
    dv: [f64; 3],
) -> Result<(), FluidError> {
    if dv.iter().any(|v| !v.is_finite()) {
        return Err(FluidError::input(
            "frame shift",
            format!("must be finite, got {dv:?}"),
        ));
    }
    if let Some(r) = refinement {
        if !fine.steps().is_multiple_of(2) {
            return Err(FluidError::input(
                "frame shift",
                format!(
                    "with two grid levels only after an even number of fine steps (step {})",
                    fine.steps()
                ),
            ));
        }
        r.coarse.shift_velocity(dv);
    }
    fine.shift_velocity(dv);
    Ok(())
}

/// A two-level grid without a surface: the fine level and its coarse partner, stepped together
/// (one call = one fine step).
#[derive(Debug, Clone)]
pub struct TwoLevel<T: Stored> {
    /// The fine level.
    pub fine: Level<T>,
    /// The coarse level and coupling.
    pub refinement: Refinement<T>,
}

impl<T: Stored> TwoLevel<T> {
    /// Both levels at rest with `free_stream`; see [`Refinement::new`].
    pub fn new(
        coarse_dims: [usize; 3],
        fine_dims: [usize; 3],
        fine_offset: [usize; 3],
        nu: f64,
        free_stream: [f64; 3],
    ) -> Self {
        let mut fine = Level::new(fine_dims, nu, [0.0; 3]);
        fine.init_equilibrium(|_| (0.0, free_stream));
        let refinement = Refinement::new(coarse_dims, &fine, fine_offset, free_stream);
        TwoLevel { fine, refinement }
    }

    /// Sets both levels to equilibrium at `init(global position in fine units)`.
    pub fn init(&mut self, fine_offset: [usize; 3], init: impl Fn([f64; 3]) -> (f64, [f64; 3])) {
        self.fine.init_equilibrium(|p| {
            init([
                fine_offset[0] as f64 + p[0] as f64 + 0.5,
                fine_offset[1] as f64 + p[1] as f64 + 0.5,
                fine_offset[2] as f64 + p[2] as f64 + 0.5,
            ])
        });
        self.refinement.coarse.init_equilibrium(|p| {
            init([
                2.0 * p[0] as f64 + 1.0,
                2.0 * p[1] as f64 + 1.0,
                2.0 * p[2] as f64 + 1.0,
            ])
        });
    }

    /// One fine step (half a coarse step).
    pub fn step(&mut self) {
        self.refinement.before_fine(&self.fine);
        self.refinement.stream_collide_fine(&mut self.fine);
        self.refinement.after_fine(&mut self.fine);
    }

    /// Changes the frame of reference by `dv` (see [`shift_frame`]).
    pub fn shift_frame(&mut self, dv: [f64; 3]) -> Result<(), FluidError> {
        shift_frame(&mut self.fine, Some(&mut self.refinement), dv)
    }

    /// Total mass (see [`Refinement::total_mass`]).
    pub fn total_mass(&self) -> f64 {
        self.refinement.total_mass(&self.fine)
    }
}

#[cfg(test)]
mod tests {
    use super::reference::ReferenceRefinement;
    use super::*;

    /// A checkpoint lays the coarse state out as the tuple (steps, populations, imbalance,
    /// first_flux): the layout of the tuple it replaced, plus eq. 62's first-step flux (blobs of
    /// checkpoints written before eq. 62 lack it and are refused on resume).
    #[test]
    fn coarse_state_has_the_tuple_layout() {
        let state = CoarseState {
            steps: 7,
            populations: vec![0.5, -1.25],
            imbalance: vec![3.0],
            first_flux: vec![[0.25; Q]],
        };
        let config = bincode::config::standard();
        let tuple = (7u64, vec![0.5, -1.25], vec![3.0], vec![[0.25; Q]]);
        assert_eq!(
            bincode::serde::encode_to_vec(&state, config).unwrap(),
            bincode::serde::encode_to_vec(tuple, config).unwrap()
        );
    }

    /// The fast coupling gives the reference's fine level bit for bit, and its coarse level
    /// everywhere but the interior cells the interface does not read, at both precisions and
    /// over several coarse steps of a flow that crosses the interface.
    #[test]
    fn fast_refinement_equals_the_reference() {
        fn run<T: Stored>() {
            let (cd, fd, off) = ([14, 14, 14], [12, 12, 12], [8, 8, 8]);
            let nu = 0.02;
            let init = |p: [usize; 3], h: f64| {
                let s = ((p[0] as f64 + 0.3) * h * 0.6 + p[1] as f64 * h * 0.9).sin();
                (2e-3 * s, [0.04 * s, -0.02 * (p[2] as f64 * h).cos(), 0.01])
            };
            let mut fine_a = Level::<T>::new(fd, nu, [0.0; 3]);
            fine_a.init_equilibrium(|p| init(p, 0.5));
            let mut fine_b = fine_a.clone();
            let mut fast = Refinement::<T>::new(cd, &fine_a, off, [0.0; 3]);
            let mut slow = ReferenceRefinement::<T>::new(cd, fd, off, nu, [0.0; 3]);
            fast.coarse.init_equilibrium(|p| init(p, 1.0));
            let raw: Vec<f64> = fast
                .coarse
                .populations()
                .raw()
                .iter()
                .map(|v| v.to_f64())
                .collect();
            assert!(slow.coarse_mut().restore(&raw, 0));
            let mut deep_differs = false;
            for step in 0..10 {
                fast.before_fine(&fine_a);
                fast.stream_collide_fine(&mut fine_a);
                fast.after_fine(&mut fine_a);
                slow.before_fine(&fine_b);
                fine_b.stream_collide();
                slow.after_fine(&mut fine_b);
                // Every interior node's populations (the halo is scratch: the fast path's
                // ghosts stream in the kernel, so what it leaves in the x halo differs).
                for z in 0..fd[2] as i64 {
                    for y in 0..fd[1] as i64 {
                        for x in 0..fd[0] as i64 {
                            assert!(
                                fine_a.node_populations([x, y, z])
                                    == fine_b.node_populations([x, y, z]),
                                "fine level differs at {:?} after step {step}",
                                [x, y, z]
                            );
                        }
                    }
                }
                let [cx, cy, cz] = cd;
                for z in 0..cz as i64 {
                    for y in 0..cy as i64 {
                        for x in 0..cx as i64 {
                            let c = [x, y, z];
                            // Between the coarse step and the restriction (odd fine steps) the
                            // restricted cells still hold what the skipped cells streamed in.
                            let depth = if fine_a.steps().is_multiple_of(2) {
                                1
                            } else {
                                0
                            };
                            let deep = (0..3).all(|a| {
                                c[a] > fast.lo[a] + depth
                                    && c[a] < fast.lo[a] + fast.n[a] - 1 - depth
                            });
                            let same = fast.coarse.node_populations(c)
                                == slow.coarse().node_populations(c);
                            deep_differs |= deep && !same;
                            if !deep {
                                assert!(
                                    fast.coarse.node_populations(c)
                                        == slow.coarse().node_populations(c),
                                    "coarse node {c:?} differs after step {step}"
                                );
                            }
                        }
                    }
                }
            }
            assert!(fine_a.populations().raw().iter().any(|v| v.to_f64() != 0.0));
            // The cells it skips are really skipped (the comparison above is not vacuous).
            assert!(deep_differs);
        }
        run::<f32>();
        run::<f64>();
    }
}
