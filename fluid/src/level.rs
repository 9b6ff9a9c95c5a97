//! One grid level as one block: its populations, relaxation, step count and halo exchange,
//! and the accessors that know where the AA pattern keeps each population at each parity.

use crate::collision::{equilibrium, Relaxation};
use crate::field::Populations;
use crate::halo::{HaloExchange, Periodic};
use crate::kernel::aa;
use crate::lattice::{opposite, C, Q};
use crate::real::Stored;

/// A fully periodic single-block grid level.
#[derive(Debug, Clone)]
pub struct Level<T: Stored> {
    pop: Populations<T>,
    relax: Relaxation<T::Compute>,
    nu: f64,
    force: [f64; 3],
    steps: u64,
    halo: Periodic,
}

impl<T: Stored> Level<T> {
    /// A level of `dims` nodes at rest, kinematic viscosity `nu`, body force `force`.
    pub fn new(dims: [usize; 3], nu: f64, force: [f64; 3]) -> Self {
        let pop = Populations::new(dims);
        let halo = Periodic::new(&pop);
        Level {
            pop,
            relax: Relaxation::new(nu, force),
            nu,
            force,
            steps: 0,
            halo,
        }
    }

    /// Node counts.
    pub fn dims(&self) -> [usize; 3] {
        self.pop.dims()
    }

    /// Kinematic viscosity.
    pub fn viscosity(&self) -> f64 {
        self.nu
    }

    /// Body-force density.
    pub fn force(&self) -> [f64; 3] {
        self.force
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Raw storage (for checkpoints and output).
    pub fn populations(&self) -> &Populations<T> {
        &self.pop
    }

    /// Raw storage, mutable (the node-set scatters of [`crate::nodes`]).
    pub(crate) fn populations_mut(&mut self) -> &mut Populations<T> {
        &mut self.pop
    }

    /// Sets every node to equilibrium at `init(node) = (δρ, u)`; resets the step count.
    pub fn init_equilibrium(&mut self, init: impl Fn([usize; 3]) -> (f64, [f64; 3])) {
        self.steps = 0;
        let [nx, ny, nz] = self.dims();
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let (d, u) = init([x, y, z]);
                    let g = equilibrium(d, u);
                    let cell = self.pop.cell(x + 1, y + 1, z + 1);
                    for (q, v) in g.iter().enumerate() {
                        let i = self.pop.index(q, cell);
                        self.pop.set(i, T::from_f64(*v));
                    }
                }
            }
        }
    }

    /// Changes the frame of reference by `dv` (lattice units): every node's velocity becomes
    /// u − dv at unchanged density, its non-equilibrium part kept, so the flow is the same flow
    /// seen from a frame moving at +dv (the Galilean invariance of the continuum equations).
    /// Used to keep a free swimmer near the middle of the fine box.
    pub fn shift_velocity(&mut self, dv: [f64; 3]) {
        let [nx, ny, nz] = self.dims();
        for z in 0..nz as i64 {
            for y in 0..ny as i64 {
                for x in 0..nx as i64 {
                    let idx = self.incoming_indices([x, y, z]);
                    let g = self.node_populations([x, y, z]);
                    let (d, u) = crate::collision::moments(&g, self.force);
                    let old = equilibrium(d, u);
                    let new = equilibrium(d, [u[0] - dv[0], u[1] - dv[1], u[2] - dv[2]]);
                    for i in 0..Q {
                        self.set_value(idx[i], g[i] + new[i] - old[i]);
                    }
                }
            }
        }
    }

    /// One stream-collide step on every node (eqs. 11–12), halo handled around odd steps.
    pub fn stream_collide(&mut self) {
        self.stream_collide_inside(0);
    }

    /// [`Level::stream_collide`], except that the nodes within `band` nodes of the level's faces
    /// stream without colliding ([`aa::stream_collide_inside`]).
    pub fn stream_collide_inside(&mut self, band: usize) {
        let odd = self.steps % 2 == 1;
        if odd {
            self.halo.fill(&mut self.pop);
        }
        aa::stream_collide_inside(&mut self.pop, &self.relax, odd, band);
        if odd {
            self.halo.fold(&mut self.pop);
        }
        self.steps += 1;
    }

    /// Flat index of f_i(x, t) for the current time t (the population about to be collided at
    /// node x, after streaming), node coordinates wrapped periodically.
    #[inline]
    pub fn incoming_index(&self, i: usize, x: [i64; 3]) -> usize {
        if self.steps.is_multiple_of(2) {
            self.pop.index(i, self.pop.interior_cell(x))
        } else {
            let c = C[i];
            let from = [
                x[0] - i64::from(c[0]),
                x[1] - i64::from(c[1]),
                x[2] - i64::from(c[2]),
            ];
            self.pop.index(opposite(i), self.pop.interior_cell(from))
        }
    }

    /// Flat index of the post-collision f_i*(x) of the last step (valid once a step was taken):
    /// equal to `incoming_index(i, x + c_i)`.
    #[inline]
    pub fn post_index(&self, i: usize, x: [i64; 3]) -> usize {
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

    /// Value at a flat index.
    #[inline]
    pub fn value(&self, i: usize) -> f64 {
        self.pop.get(i).to_f64()
    }

    /// Overwrites the value at a flat index.
    #[inline]
    pub fn set_value(&mut self, i: usize, v: f64) {
        self.pop.set(i, T::from_f64(v));
    }

    /// Flat indices of all 19 f_i(x, t), as [`Level::incoming_index`] gives them one by one.
    /// The coordinates are wrapped once; only a node on the box's faces needs the per-direction
    /// wrap (the interface code calls this for thousands of nodes every step).
    #[inline]
    pub fn incoming_indices(&self, x: [i64; 3]) -> [usize; Q] {
        let w = self.pop.wrap(x);
        let dims = self.pop.dims();
        let cell = self.pop.cell(w[0] + 1, w[1] + 1, w[2] + 1);
        let even = self.steps.is_multiple_of(2);
        let inner = (0..3).all(|a| w[a] >= 1 && w[a] + 1 < dims[a]);
        let mut out = [0usize; Q];
        for (i, o) in out.iter_mut().enumerate() {
            *o = if even {
                self.pop.index(i, cell)
            } else if inner {
                let from = cell as isize - self.pop.offset(C[i]);
                self.pop.index(opposite(i), from as usize)
            } else {
                self.incoming_index(i, x)
            };
        }
        out
    }

    /// Flat indices of all 19 post-collision f_i*(x) of the last step, as
    /// [`Level::post_index`] gives them one by one.
    #[inline]
    pub fn post_indices(&self, x: [i64; 3]) -> [usize; Q] {
        let w = self.pop.wrap(x);
        let dims = self.pop.dims();
        let cell = self.pop.cell(w[0] + 1, w[1] + 1, w[2] + 1);
        let even = self.steps.is_multiple_of(2);
        let inner = (0..3).all(|a| w[a] >= 1 && w[a] + 1 < dims[a]);
        let mut out = [0usize; Q];
        for (i, o) in out.iter_mut().enumerate() {
            *o = if !even {
                // incoming_index(i, x + c_i) at odd parity reads back at x itself.
                self.pop.index(opposite(i), cell)
            } else if inner {
                let to = cell as isize + self.pop.offset(C[i]);
                self.pop.index(i, to as usize)
            } else {
                self.post_index(i, x)
            };
        }
        out
    }

    /// Pre-collision deviations g_i(x, t) of one node.
    pub fn node_populations(&self, x: [i64; 3]) -> [f64; Q] {
        let idx = self.incoming_indices(x);
        let mut g = [0.0; Q];
        for (v, &k) in g.iter_mut().zip(&idx) {
            *v = self.value(k);
        }
        g
    }

    /// (ρ, u) of one node, u = (j + F/2)/ρ.
    pub fn node_moments(&self, x: [i64; 3]) -> (f64, [f64; 3]) {
        let g = self.node_populations(x);
        let (d, u) = crate::collision::moments(&g, self.force);
        (1.0 + d, u)
    }

    /// Density and velocity of every node, x fastest.
    pub fn macroscopic(&self) -> (Vec<f64>, Vec<[f64; 3]>) {
        let [nx, ny, nz] = self.dims();
        let n = nx * ny * nz;
        let mut rho = Vec::with_capacity(n);
        let mut vel = Vec::with_capacity(n);
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let (r, u) = self.node_moments([x as i64, y as i64, z as i64]);
                    rho.push(r);
                    vel.push(u);
                }
            }
        }
        (rho, vel)
    }

    /// Total mass Σ ρ, summed in f64 in a fixed order.
    pub fn total_mass(&self) -> f64 {
        let [nx, ny, nz] = self.dims();
        let mut m = 0.0;
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let g = self.node_populations([x as i64, y as i64, z as i64]);
                    m += 1.0 + g.iter().sum::<f64>();
                }
            }
        }
        m
    }

    /// Replaces the storage (restoring a checkpoint); `values` in the order of
    /// [`Populations::raw`].
    pub fn restore(&mut self, values: &[f64], steps: u64) -> bool {
        if values.len() != self.pop.raw().len() {
            return false;
        }
        for (d, s) in self.pop.raw_mut().iter_mut().zip(values) {
            *d = T::from_f64(*s);
        }
        self.steps = steps;
        true
    }
}
