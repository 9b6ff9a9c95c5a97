//! Two-level grid refinement (seed §2.1.3–2.1.4, METHOD.md §2): a coarse level (Δc = 2) over the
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
//!    non-equilibrium flux scaled by 2τ_c/τ_f. They feed the interface cells' flux in 5 and the
//!    coarse output; their mass is the fine level's and is not counted twice.
//!
//! Fine steps alternate between the two halves: `before_fine` / `after_fine` do 1–3 around the
//! first fine step of a pair and 4–6 around the second.

use crate::collision::{collide, equilibrium, moments, tau, Relaxation};
use crate::error::FluidError;
use crate::lattice::{C, Q};
use crate::level::Level;
use crate::real::Real;
use rayon::prelude::*;

/// One interface coarse cell.
#[derive(Debug, Clone)]
struct InterfaceCell {
    coarse: [i64; 3],
    fine: [[i64; 3]; 8],
    /// Bit i set: the direction-i population arrives from a coarse cell outside the fine box.
    from_outside: u32,
    /// Bit i set: the direction-i population leaves for a coarse cell outside the fine box.
    to_outside: u32,
}

/// The coarse level and the coupling data of a two-level grid.
#[derive(Debug, Clone)]
pub struct Refinement<T: Real> {
    coarse: Level<T>,
    /// Coarse index of the fine box's first coarse cell.
    lo: [i64; 3],
    /// Fine box size in coarse cells.
    n: [i64; 3],
    interface: Vec<InterfaceCell>,
    /// Ghost fine cells, the interface cell holding each, and the sub-cell's side (±1) of the
    /// coarse centre along x, y, z.
    ghosts: Vec<([i64; 3], u32, [f64; 3])>,
    /// Per ghost cell: bit i set when b + c_i is a ghost too, so the direction-i population
    /// crosses a second ghost before it can reach an active cell.
    two_step: Vec<u32>,
    interior: Vec<[i64; 3]>,
    exploded: Vec<[f64; Q]>,
    /// Per interface cell and axis: the change of the exploded populations from the coarse
    /// centre to a sub-cell centre (half a fine unit), by central differences of neighbours.
    slopes: Vec<[[f64; Q]; 3]>,
    /// Per interface cell: Σ over populations leaving the fine box of (coarse − exploded)
    /// post-collision value, the density the coarse side gains over the fine side's loss.
    imbalance: Vec<f64>,
    saved: Vec<[f64; Q]>,
    /// Scratch for the coalesced interface cells and the restricted interior cells.
    coalesced: Vec<[f64; Q]>,
    restricted: Vec<[f64; Q]>,
    explode: Relaxation<f64>,
    coarse_relax: Relaxation<f64>,
    coalesce: Relaxation<f64>,
    regularize: Relaxation<f64>,
}

impl<T: Real> Refinement<T> {
    /// Couples a coarse level of `coarse_dims` nodes to a fine level of `fine_dims` nodes whose
    /// lower faces sit at `fine_offset` (even, fine units); `nu` is the fine-unit viscosity.
    pub fn new(
        coarse_dims: [usize; 3],
        fine_dims: [usize; 3],
        fine_offset: [usize; 3],
        nu: f64,
        free_stream: [f64; 3],
    ) -> Self {
        let mut coarse = Level::new(coarse_dims, nu / 2.0, [0.0; 3]);
        coarse.init_equilibrium(|_| (0.0, free_stream));
        let lo = fine_offset.map(|o| (o / 2) as i64);
        let n = fine_dims.map(|d| (d / 2) as i64);
        let inside = |c: [i64; 3]| (0..3).all(|a| c[a] >= lo[a] && c[a] < lo[a] + n[a]);
        let on_layer = |c: [i64; 3]| (0..3).any(|a| c[a] == lo[a] || c[a] == lo[a] + n[a] - 1);
        let mut interface = Vec::new();
        let mut ghosts = Vec::new();
        let mut interior = Vec::new();
        for z in lo[2]..lo[2] + n[2] {
            for y in lo[1]..lo[1] + n[1] {
                for x in lo[0]..lo[0] + n[0] {
                    let c = [x, y, z];
                    if !on_layer(c) {
                        interior.push(c);
                        continue;
                    }
                    let mut fine = [[0i64; 3]; 8];
                    for (k, f) in fine.iter_mut().enumerate() {
                        for a in 0..3 {
                            f[a] = 2 * (c[a] - lo[a]) + ((k >> a) & 1) as i64;
                        }
                        let side = [0, 1, 2].map(|a| if (k >> a) & 1 == 1 { 1.0 } else { -1.0 });
                        ghosts.push((*f, interface.len() as u32, side));
                    }
                    let (mut from_outside, mut to_outside) = (0u32, 0u32);
                    for (i, ci) in C.iter().enumerate() {
                        let d = [i64::from(ci[0]), i64::from(ci[1]), i64::from(ci[2])];
                        if !inside([c[0] - d[0], c[1] - d[1], c[2] - d[2]]) {
                            from_outside |= 1 << i;
                        }
                        if !inside([c[0] + d[0], c[1] + d[1], c[2] + d[2]]) {
                            to_outside |= 1 << i;
                        }
                    }
                    interface.push(InterfaceCell {
                        coarse: c,
                        fine,
                        from_outside,
                        to_outside,
                    });
                }
            }
        }
        let nf = fine_dims.map(|d| d as i64);
        let ghost_at = |f: [i64; 3]| {
            (0..3).all(|a| f[a] >= 0 && f[a] < nf[a])
                && (0..3).any(|a| f[a] < 2 || f[a] >= nf[a] - 2)
        };
        let two_step = ghosts
            .iter()
            .map(|(f, _, _)| {
                let mut m = 0u32;
                for (i, c) in C.iter().enumerate() {
                    if ghost_at([
                        f[0] + i64::from(c[0]),
                        f[1] + i64::from(c[1]),
                        f[2] + i64::from(c[2]),
                    ]) {
                        m |= 1 << i;
                    }
                }
                m
            })
            .collect();
        let (tf, tc) = (tau(nu), tau(nu / 2.0));
        let s = 2.0 * tc / tf;
        Refinement {
            coarse,
            lo,
            n,
            exploded: vec![[0.0; Q]; interface.len()],
            slopes: vec![[[0.0; Q]; 3]; interface.len()],
            imbalance: vec![0.0; interface.len()],
            saved: vec![[0.0; Q]; ghosts.len()],
            coalesced: vec![[0.0; Q]; interface.len()],
            restricted: vec![[0.0; Q]; interior.len()],
            interface,
            ghosts,
            two_step,
            interior,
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
        }
    }

    /// The coarse level.
    pub fn coarse(&self) -> &Level<T> {
        &self.coarse
    }

    /// (steps, raw coarse storage, interface imbalance) for checkpoints.
    pub fn state(&self) -> (u64, Vec<f64>, Vec<f64>) {
        (
            self.coarse.steps(),
            self.coarse
                .populations()
                .raw()
                .iter()
                .map(|v| v.to_f64())
                .collect(),
            self.imbalance.clone(),
        )
    }

    /// Restores [`Refinement::state`]; false if the sizes do not match.
    pub fn restore(&mut self, s: &(u64, Vec<f64>, Vec<f64>)) -> bool {
        if s.2.len() != self.imbalance.len() || !self.coarse.restore(&s.1, s.0) {
            return false;
        }
        self.imbalance.copy_from_slice(&s.2);
        true
    }

    /// Whether coarse node `c` lies under the fine box's active region (its values are output
    /// only).
    pub fn is_interior(&self, c: [i64; 3]) -> bool {
        (0..3).all(|a| c[a] > self.lo[a] && c[a] < self.lo[a] + self.n[a] - 1)
    }

    /// Whether fine node `f` is a ghost node (outer two layers of the fine box).
    pub fn is_ghost(&self, f: [i64; 3]) -> bool {
        (0..3).any(|a| f[a] < 2 || f[a] >= 2 * self.n[a] - 2)
    }

    /// Work before the fine level's kernel; the fine level's step count says which half.
    pub fn before_fine(&mut self, fine: &Level<T>) {
        if fine.steps().is_multiple_of(2) {
            // 1. explode (from the pre-collision coarse state), 2. coarse step.
            let (coarse, explode, crelax) = (&self.coarse, &self.explode, &self.coarse_relax);
            self.interface
                .par_iter()
                .zip(self.exploded.par_iter_mut())
                .zip(self.slopes.par_iter_mut())
                .zip(self.imbalance.par_iter_mut())
                .for_each(|(((cell, e_out), sl_out), imb)| {
                    let g = coarse.node_populations(cell.coarse);
                    let e = collide(&g, explode);
                    let c = collide(&g, crelax);
                    // What the coarse cell sends out of the fine box, less its own density;
                    // the ghosts' part is added below once their values are known.
                    *imb = (0..Q)
                        .filter(|i| cell.to_outside & (1 << i) != 0)
                        .map(|i| c[i])
                        .sum::<f64>()
                        - g.iter().sum::<f64>();
                    *e_out = e;
                    // Linear in space: exploded populations of the two neighbours along each
                    // axis (outside: coarse; inside: restricted from fine; both valid coarse
                    // states). Sub-cell centres sit ±½ fine unit = ±¼ coarse cell from the
                    // centre, so the change is (e₊ − e₋)/8; the eight offsets sum to zero.
                    for a in 0..3 {
                        let (mut up, mut down) = (cell.coarse, cell.coarse);
                        up[a] += 1;
                        down[a] -= 1;
                        let eu = collide(&coarse.node_populations(up), explode);
                        let ed = collide(&coarse.node_populations(down), explode);
                        for i in 0..Q {
                            sl_out[a][i] = (eu[i] - ed[i]) / 8.0;
                        }
                    }
                });
            let (ghosts, two_step, exploded, slopes) =
                (&self.ghosts, &self.two_step, &self.exploded, &self.slopes);
            self.saved.par_iter_mut().enumerate().for_each(|(n, v)| {
                *v = ghost_value(ghosts[n], two_step[n], exploded, slopes);
            });
            // Mass the ghosts carry in (X) and out of the fine box (Out):
            // imbalance = Σ_out f*_c + (X − Out)/8 − δρ_c (docs/method.md). Serial, in a
            // fixed order, so results do not depend on the thread count.
            for ((_, k, _), v) in self.ghosts.iter().zip(&self.saved) {
                let k = *k as usize;
                let out = self.interface[k].to_outside;
                let x: f64 = v.iter().sum();
                let o: f64 = (0..Q).filter(|i| out & (1 << i) != 0).map(|i| v[i]).sum();
                self.imbalance[k] += (x - o) / 8.0;
            }
            self.coarse.stream_collide();
        } else {
            // 4. ghosts keep their pre-collision populations through this step.
            let ghosts = &self.ghosts;
            self.saved.par_iter_mut().enumerate().for_each(|(n, s)| {
                *s = fine.node_populations(ghosts[n].0);
            });
        }
    }

    /// Work after the fine level's kernel (and its boundaries).
    pub fn after_fine(&mut self, fine: &mut Level<T>) {
        // 3. (first half) the ghosts' post-collision populations are the exploded ones;
        // 4. (second half) they are their own pre-collision ones.
        for ((f, _, _), v) in self.ghosts.iter().zip(&self.saved) {
            for (&idx, v) in fine.post_indices(*f).iter().zip(v) {
                fine.set_value(idx, *v);
            }
        }
        if fine.steps().is_multiple_of(2) {
            self.coalesce(fine);
            self.restrict(fine);
        }
    }

    /// 5. coalesce ghost populations into the interface coarse cells.
    fn coalesce(&mut self, fine: &Level<T>) {
        let (coarse, regularize) = (&self.coarse, &self.regularize);
        self.interface
            .par_iter()
            .zip(self.imbalance.par_iter())
            .zip(self.coalesced.par_iter_mut())
            .for_each(|((cell, imb), out)| {
                let mut g = [0.0; Q];
                let mut sums = [0.0; Q];
                for f in &cell.fine {
                    let p = fine.node_populations(*f);
                    for i in 0..Q {
                        sums[i] += p[i];
                    }
                }
                let coarse_now = coarse.node_populations(cell.coarse);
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
        for (cell, out) in self.interface.iter().zip(&self.coalesced) {
            for (&idx, v) in self.coarse.incoming_indices(cell.coarse).iter().zip(out) {
                self.coarse.set_value(idx, *v);
            }
        }
    }

    /// 6. interior coarse cells from the mean of their fine cells, flux rescaled.
    fn restrict(&mut self, fine: &Level<T>) {
        let (lo, relax) = (self.lo, &self.coalesce);
        self.interior
            .par_iter()
            .zip(self.restricted.par_iter_mut())
            .for_each(|(c, out)| {
                let mut sums = [0.0; Q];
                for k in 0..8 {
                    let f = [
                        2 * (c[0] - lo[0]) + (k & 1),
                        2 * (c[1] - lo[1]) + ((k >> 1) & 1),
                        2 * (c[2] - lo[2]) + ((k >> 2) & 1),
                    ];
                    let p = fine.node_populations(f);
                    for i in 0..Q {
                        sums[i] += p[i] / 8.0;
                    }
                }
                *out = collide(&sums, relax);
            });
        for (c, out) in self.interior.iter().zip(&self.restricted) {
            for (&idx, v) in self.coarse.incoming_indices(*c).iter().zip(out) {
                self.coarse.set_value(idx, *v);
            }
        }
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

/// Exploded post-collision populations of one ghost: linear in space about its coarse cell's
/// centre, evaluated where each population will be when it can first reach an active cell
/// (one fine unit further along c_i if it crosses a second ghost first).
fn ghost_value(
    ghost: ([i64; 3], u32, [f64; 3]),
    two_step: u32,
    exploded: &[[f64; Q]],
    slopes: &[[[f64; Q]; 3]],
) -> [f64; Q] {
    let (_, k, side) = ghost;
    let (e, sl) = (&exploded[k as usize], &slopes[k as usize]);
    let mut v = [0.0; Q];
    for i in 0..Q {
        // Offsets in half fine units: ±1 for the sub-cell centre, +2 c_i when shifted.
        let shift = if two_step & (1 << i) != 0 { 2.0 } else { 0.0 };
        v[i] = e[i];
        for a in 0..3 {
            v[i] += (side[a] + shift * f64::from(C[i][a])) * sl[a][i];
        }
    }
    v
}

/// Changes the frame of reference of a one- or two-level grid by `dv` (fine lattice units per
/// step): every node's velocity becomes u − dv ([`Level::shift_velocity`]). With two levels
/// only between coarse steps (after an even number of fine steps), where both levels are at the
/// same time and no interface data is in flight.
pub fn shift_frame<T: Real>(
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
pub struct TwoLevel<T: Real> {
    /// The fine level.
    pub fine: Level<T>,
    /// The coarse level and coupling.
    pub refinement: Refinement<T>,
}

impl<T: Real> TwoLevel<T> {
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
        TwoLevel {
            fine,
            refinement: Refinement::new(coarse_dims, fine_dims, fine_offset, nu, free_stream),
        }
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
        self.fine.stream_collide();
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
