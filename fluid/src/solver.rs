//! The surface-coupled solver one fluid step at a time: the API the coordinator drives and the
//! standalone mode uses. See the crate doc for the step.

use crate::boundary::{
    bounce_back, bounce_stencil, find_swept_nodes, refill_nodes, refill_stencil, BounceScratch,
    GatheredNodes, ImmersedScratch, RefillInputs, Swept,
};
use crate::device::LevelDevice;
use crate::error::FluidError;
use crate::level::Level;
use crate::moments::{FieldStats, Region};
use crate::profile::{Stage, StageClock};
use crate::real::Stored;
use crate::refinement::{CoarseState, Refinement};
use crate::safety;
use crate::surface::{find_crossings, Crossing};
use serde::{Deserialize, Serialize};
use shared::spec::{MomentumExchange, Refill, SurfaceMethod};

/// How to build one level: grid, fluid and frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelConfig {
    /// Node counts.
    pub dims: [usize; 3],
    /// Kinematic viscosity in the level's units.
    pub viscosity: f64,
    /// Body-force density.
    pub force: [f64; 3],
    /// Initial uniform velocity.
    pub free_stream: [f64; 3],
    /// Position of node (0, 0, 0) in the caller's frame.
    pub origin: [f64; 3],
    /// Bytes the populations may take; `None`: 90 % of what the machine has available.
    pub memory_limit: Option<u128>,
}

/// A periodic fluid level with a moving triangulated surface in it.
#[derive(Debug)]
pub struct SurfaceSolver<T: Stored> {
    level: Level<T>,
    /// The level on a device (the GPU backend), when it runs there: `level` is then the host
    /// copy as of the last [`SurfaceSolver::sync_host`].
    device: Option<Box<dyn LevelDevice<T>>>,
    /// Whether the device is ahead of `level`.
    host_stale: bool,
    /// The nodes the boundary reads and writes, gathered from the device.
    gathered: GatheredNodes<T>,
    triangles: Vec<[u32; 3]>,
    nodes: usize,
    /// Position of lattice node (0, 0, 0) in the caller's frame.
    origin: [f64; 3],
    /// Steps between NaN/Mach scans (0: never).
    check_every: u64,
    /// Time per stage of 2.1–2.7, when switched on ([`SurfaceSolver::set_stage_clock`]).
    clock: StageClock,
    crossings: Vec<Crossing>,
    /// The crossings of the step before, to count the links that appeared and vanished.
    old_crossings: Vec<Crossing>,
    /// (created, destroyed) links in the last step.
    link_changes: (usize, usize),
    /// Total force of the last step on refilled nodes and on created links.
    force_parts: [[f64; 3]; 2],
    /// Cut links or the immersed boundary.
    method: SurfaceMethod,
    /// Multi-direct forcing sweeps of the immersed boundary.
    immersed_iterations: u32,
    immersed: ImmersedScratch,
    refill: Refill,
    exchange: MomentumExchange,
    /// Steps over which a link the surface's edge covers is ramped in (0 or 1: at once).
    link_ramp: u32,
    /// Steps each crossing has existed (saturating), parallel to `crossings`, and the old ones.
    ages: Vec<u32>,
    old_ages: Vec<u32>,
    /// Bounce-back weight of each crossing (empty: all 1).
    weights: Vec<f64>,
    /// The surface's nodes in the level's node coordinates (node j at j).
    local: Vec<[f64; 3]>,
    previous: Option<Vec<[f64; 3]>>,
    forces: Vec<[f64; 3]>,
    scratch: BounceScratch,
    swept: Vec<Swept>,
    last_refilled: usize,
    /// Whether `crossings` belong to `previous` (false after a restore).
    crossings_valid: bool,
    /// The coarse level and its coupling when the grid has two levels.
    refinement: Option<Refinement<T>>,
}

/// Everything needed to resume a run bit for bit (checkpoints).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolverState {
    /// Steps taken.
    pub steps: u64,
    /// Raw population storage, widened to f64 (exact for f32).
    pub populations: Vec<f64>,
    /// Surface positions of the last step, if any.
    pub previous: Option<Vec<[f64; 3]>>,
    /// The coarse level, with two levels.
    pub coarse: Option<CoarseState>,
    /// Links of the last step still being ramped in: (node index, direction, age).
    pub young_links: Vec<(usize, u8, u32)>,
}

impl<T: Stored> SurfaceSolver<T> {
    /// A solver as [`LevelConfig`] describes it (memory checked first), with a surface of
    /// `triangles` over `nodes` nodes.
    pub fn with_config(
        config: &LevelConfig,
        triangles: Vec<[u32; 3]>,
        nodes: usize,
    ) -> Result<Self, FluidError> {
        let LevelConfig {
            dims,
            viscosity: nu,
            force,
            free_stream,
            origin,
            memory_limit,
        } = *config;
        if dims.contains(&0) {
            return Err(FluidError::input(
                "fluid grid",
                format!("node counts must be >= 1, got {dims:?}"),
            ));
        }
        if nu <= 0.0 || !nu.is_finite() {
            return Err(FluidError::input(
                "viscosity",
                format!("must be > 0 (τ_LB > 0.5), got {nu}"),
            ));
        }
        for (t, tri) in triangles.iter().enumerate() {
            if let Some(&k) = tri.iter().find(|&&k| k as usize >= nodes) {
                return Err(FluidError::input(
                    "triangles",
                    format!("triangle {t} refers to node {k}, but there are {nodes} nodes"),
                ));
            }
        }
        safety::check_memory::<T>("fluid level", dims, memory_limit)?;
        let mut level = Level::new(dims, nu, force);
        level.init_equilibrium(|_| (0.0, free_stream));
        Ok(SurfaceSolver {
            gathered: GatheredNodes::new(dims, force),
            level,
            device: None,
            host_stale: false,
            triangles,
            nodes,
            origin,
            check_every: 50,
            clock: StageClock::default(),
            crossings: Vec::new(),
            old_crossings: Vec::new(),
            link_changes: (0, 0),
            force_parts: [[0.0; 3]; 2],
            // The spec's defaults (docs/SPEC.md), so solvers built without a spec match.
            method: SurfaceMethod::Links,
            immersed_iterations: 4,
            immersed: ImmersedScratch::default(),
            refill: Refill::Extrapolation,
            exchange: MomentumExchange::Plain,
            link_ramp: 4,
            ages: Vec::new(),
            old_ages: Vec::new(),
            weights: Vec::new(),
            local: vec![[0.0; 3]; nodes],
            previous: None,
            forces: vec![[0.0; 3]; nodes],
            scratch: BounceScratch::default(),
            swept: Vec::new(),
            last_refilled: 0,
            crossings_valid: false,
            refinement: None,
        })
    }

    /// Adds a coarse level of `coarse_dims` nodes around this (fine) level, whose lower faces sit
    /// at the even `fine_offset` (fine units) in the coarse box; memory is checked first.
    /// Call before the first step.
    pub fn add_coarse_level(
        &mut self,
        coarse_dims: [usize; 3],
        fine_offset: [usize; 3],
        free_stream: [f64; 3],
        memory_limit: Option<u128>,
    ) -> Result<(), FluidError> {
        let fine = self.level.dims();
        for a in 0..3 {
            let lo = fine_offset[a];
            if !lo.is_multiple_of(2)
                || !fine[a].is_multiple_of(2)
                || lo < 4
                || lo + fine[a] + 4 > 2 * coarse_dims[a]
            {
                return Err(FluidError::input(
                    "fluid grid",
                    format!("fine box (offset {fine_offset:?}, {fine:?} nodes) must be whole coarse cells inside the coarse box ({coarse_dims:?} nodes) with 2 to spare"),
                ));
            }
        }
        let fine_bytes = crate::field::Populations::<T>::bytes_for(fine);
        let limit = memory_limit.map(|m| m.saturating_sub(fine_bytes));
        safety::check_memory::<T>("coarse level", coarse_dims, limit)?;
        if self.level.force() != [0.0; 3] {
            return Err(FluidError::Unsupported(
                "a body force with two grid levels is not supported; use fluid.levels = 1".into(),
            ));
        }
        self.refinement = Some(Refinement::new(
            coarse_dims,
            &self.level,
            fine_offset,
            free_stream,
        ));
        Ok(())
    }

    /// The coarse level and coupling, if any.
    pub fn refinement(&self) -> Option<&Refinement<T>> {
        self.refinement.as_ref()
    }

    /// Switches the stage clocks (this solver's and the refinement's) on, from zero, or off.
    pub fn set_stage_clock(&mut self, on: bool) {
        self.clock.set_on(on);
        if let Some(r) = &mut self.refinement {
            r.clock_mut().set_on(on);
        }
    }

    /// Seconds per stage since the clocks were switched on, in step order (stages this grid
    /// does not have at 0).
    pub fn stage_seconds(&self) -> Vec<(Stage, f64)> {
        Stage::ALL
            .iter()
            .map(|&s| {
                let r = self
                    .refinement
                    .as_ref()
                    .map_or(0.0, |r| r.clock().seconds(s));
                (s, self.clock.seconds(s) + r)
            })
            .collect()
    }

    /// Sets how often (in steps) the flow is scanned for NaN and Mach > 0.3; 0 disables.
    pub fn set_check_interval(&mut self, every: u64) {
        self.check_every = every;
    }

    /// Chooses how the surface imposes its velocity: cut links (the default) or the immersed
    /// boundary with `iterations` multi-direct forcing sweeps (docs/method.md, "Immersed
    /// boundary").
    pub fn set_surface_method(&mut self, method: SurfaceMethod, iterations: u32) {
        self.method = method;
        self.immersed_iterations = iterations;
    }

    /// Chooses the refill of swept nodes and the momentum exchange (docs/method.md).
    pub fn set_boundary_schemes(
        &mut self,
        refill: Refill,
        exchange: MomentumExchange,
        link_ramp: u32,
    ) {
        self.refill = refill;
        self.exchange = exchange;
        self.link_ramp = link_ramp;
    }

    /// Position of node (0, 0, 0) in the caller's frame.
    pub fn origin(&self) -> [f64; 3] {
        self.origin
    }

    /// The surface triangles.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The fluid level (on a device: its host copy as of the last
    /// [`SurfaceSolver::sync_host`]).
    pub fn level(&self) -> &Level<T> {
        &self.level
    }

    /// The fluid level, mutable (initial conditions in tests; on a device, set them before
    /// [`SurfaceSolver::run_on`]).
    pub fn level_mut(&mut self) -> &mut Level<T> {
        &mut self.level
    }

    /// Links cut by the surface in the last step.
    pub fn crossings(&self) -> &[Crossing] {
        &self.crossings
    }

    /// Nodes refilled in the last step because the surface swept over them.
    pub fn last_refilled(&self) -> usize {
        self.last_refilled
    }

    /// Links (created, destroyed) by the last step's move: cut now but not before, and the
    /// reverse (the diagnostic of docs/method.md, "Refill of swept nodes").
    pub fn last_link_changes(&self) -> (usize, usize) {
        self.link_changes
    }

    /// The last step's total force booked by refilled nodes and by created links (parts of
    /// the sum of the returned forces).
    pub fn last_force_parts(&self) -> [[f64; 3]; 2] {
        self.force_parts
    }

    /// Runs the level on `device` from now on (the GPU backend, one level only): the level's
    /// state is loaded onto it, and the step's bulk kernel runs there while the boundary
    /// conditions gather and scatter the nodes they touch ([`crate::device`]).
    pub fn run_on(&mut self, mut device: Box<dyn LevelDevice<T>>) -> Result<(), FluidError> {
        if self.refinement.is_some() {
            return Err(FluidError::Unsupported(format!(
                "{} runs one grid level; this solver has two",
                device.name()
            )));
        }
        self.sync_host()?;
        device.upload(&self.level)?;
        self.device = Some(device);
        self.host_stale = false;
        Ok(())
    }

    /// Brings the host copy of a device-resident level up to date ([`SurfaceSolver::level`],
    /// [`SurfaceSolver::state`] read it); nothing to do on the CPU.
    pub fn sync_host(&mut self) -> Result<(), FluidError> {
        if let (true, Some(d)) = (self.host_stale, self.device.as_deref()) {
            d.download(&mut self.level)?;
        }
        self.host_stale = false;
        Ok(())
    }

    /// Mean velocity u = (j + F/2)/ρ over the plane z of the level ([`Level::plane_mean_velocity`]);
    /// on a device only that plane's nodes are gathered.
    pub fn plane_mean_velocity(&mut self, z: usize) -> Result<[f64; 3], FluidError> {
        let Some(d) = self.device.as_deref_mut().filter(|_| self.host_stale) else {
            return Ok(self.level.plane_mean_velocity(z));
        };
        let [nx, ny, _] = self.level.dims();
        let plane = (0..ny).flat_map(|y| (0..nx).map(move |x| [x as i64, y as i64, z as i64]));
        self.gathered.select(plane.clone());
        d.gather(&mut self.gathered)?;
        let mut sum = [0.0; 3];
        for x in plane {
            let (_, u) = crate::boundary::LevelAccess::node_moments(&self.gathered, x);
            for a in 0..3 {
                sum[a] += u[a];
            }
        }
        Ok(sum.map(|v| v / (nx * ny) as f64))
    }

    /// The field sweep of the whole level ([`Level::field_stats`]), on the device where it
    /// runs there.
    pub fn field_stats(&mut self) -> Result<FieldStats, FluidError> {
        match self.device.as_deref_mut().filter(|_| self.host_stale) {
            Some(d) => d.field_stats(),
            None => Ok(self.level.field_stats(Region::All)),
        }
    }

    /// Fluid steps taken.
    pub fn steps(&self) -> u64 {
        match self.device.as_deref() {
            Some(d) => d.steps(),
            None => self.level.steps(),
        }
    }

    /// One fluid step with the surface at `positions` moving at `velocities` (caller's frame,
    /// fine lattice units): find cut links → refill swept nodes → stream-collide → bounce-back
    /// and momentum exchange (stages 2.1–2.7 of docs/ARCHITECTURE.md, numbered below). Returns
    /// the force of the fluid on each surface node.
    pub fn step(
        &mut self,
        positions: &[[f64; 3]],
        velocities: &[[f64; 3]],
    ) -> Result<&[[f64; 3]], FluidError> {
        self.clock.restart();
        if positions.len() != self.nodes || velocities.len() != self.nodes {
            return Err(FluidError::input(
                "surface state",
                format!(
                    "expected {} positions and velocities, got {} and {}",
                    self.nodes,
                    positions.len(),
                    velocities.len()
                ),
            ));
        }
        for (k, p) in positions.iter().enumerate() {
            if p.iter().chain(&velocities[k]).any(|v| !v.is_finite()) {
                return Err(FluidError::input(
                    "surface state",
                    format!("node {k} has a non-finite position or velocity"),
                ));
            }
            self.local[k] = [
                p[0] - self.origin[0],
                p[1] - self.origin[1],
                p[2] - self.origin[2],
            ];
        }
        for f in self.forces.iter_mut() {
            *f = [0.0; 3];
        }
        self.link_changes = (0, 0);
        let immersed = self.method == SurfaceMethod::Immersed;
        // 2.1 Links cut by the surface at its new position (kept when the surface did not move).
        if immersed {
            self.crossings.clear();
        } else if !self.crossings_valid || self.previous.as_deref() != Some(&self.local[..]) {
            let had = self.crossings_valid;
            self.crossings_valid = true;
            std::mem::swap(&mut self.crossings, &mut self.old_crossings);
            find_crossings(
                self.level.dims(),
                &self.triangles,
                &self.local,
                &mut self.crossings,
            );
            if had {
                self.link_changes = link_changes(&self.old_crossings, &self.crossings);
            }
            std::mem::swap(&mut self.ages, &mut self.old_ages);
            link_ages(
                &self.old_crossings,
                &self.old_ages,
                &self.crossings,
                had,
                &mut self.ages,
            );
        } else {
            for a in self.ages.iter_mut() {
                *a = a.saturating_add(1);
            }
        }
        self.clock.lap(Stage::Links);
        // 2.2 Nodes that changed side since the last step get the new side's fluid.
        //     On a device, the nodes the refill reads are gathered to the host and what it
        //     writes goes back.
        self.last_refilled = match &self.previous {
            _ if immersed => 0,
            Some(old) => {
                let inputs = RefillInputs {
                    triangles: &self.triangles,
                    old,
                    new: &self.local,
                    velocities,
                    crossings: &self.crossings,
                    scheme: self.refill,
                    exchange: self.exchange,
                };
                find_swept_nodes(self.level.dims(), &inputs, &mut self.swept);
                match self.device.as_deref_mut() {
                    None => refill_nodes(&mut self.level, &inputs, &mut self.forces, &self.swept),
                    Some(_) if self.swept.is_empty() => 0,
                    Some(d) => {
                        self.gathered.select(refill_stencil(&self.swept));
                        d.gather(&mut self.gathered)?;
                        let n = refill_nodes(
                            &mut self.gathered,
                            &inputs,
                            &mut self.forces,
                            &self.swept,
                        );
                        d.scatter(&self.gathered)?;
                        n
                    }
                }
            }
            None => 0,
        };
        self.ramp_weights();
        let mut refill_force = [0.0; 3];
        for f in &self.forces {
            for a in 0..3 {
                refill_force[a] += f[a];
            }
        }
        self.clock.lap(Stage::Refill);
        // 2.2 (immersed boundary, instead of 2.1, 2.2 and 2.5) the surface's velocity imposed
        //     on the nodes around it before they collide.
        if immersed {
            self.immersed
                .prepare(self.level.dims(), &self.triangles, &self.local);
            let sweeps = self.immersed_iterations;
            match self.device.as_deref_mut() {
                None => {
                    self.immersed.apply(
                        &mut self.level,
                        &self.triangles,
                        velocities,
                        sweeps,
                        &mut self.forces,
                    );
                }
                Some(d) => {
                    self.gathered.select(self.immersed.stencil());
                    d.gather(&mut self.gathered)?;
                    self.immersed.apply(
                        &mut self.gathered,
                        &self.triangles,
                        velocities,
                        sweeps,
                        &mut self.forces,
                    );
                    d.scatter(&self.gathered)?;
                }
            }
        }
        self.clock.lap(Stage::Immersed);
        // 2.3 With two levels the coarse level steps every other fine step and the interface
        //     is exchanged around the fine kernel (here and at 2.6).
        if let Some(r) = &mut self.refinement {
            r.before_fine(&self.level);
        }
        self.clock.restart();
        // 2.4 Collide and stream every node (periodic halo inside; with two levels the ghosts
        //     stream without colliding every second fine step).
        match (&self.refinement, self.device.as_deref_mut()) {
            (Some(r), _) => r.stream_collide_fine(&mut self.level),
            (None, Some(d)) => {
                d.stream_collide()?;
                self.host_stale = true;
            }
            (None, None) => self.level.stream_collide(),
        }
        self.clock.lap(Stage::FineKernel);
        // 2.5 Bounce-back on cut links, momentum exchange to the surface nodes.
        let old: &[Crossing] = if self.link_changes.0 > 0 {
            &self.old_crossings
        } else {
            &[]
        };
        let fresh = match self.device.as_deref_mut() {
            _ if immersed => [0.0; 3],
            None => bounce_back(
                &mut self.level,
                &self.crossings,
                &self.triangles,
                velocities,
                &mut self.forces,
                &mut self.scratch,
                self.exchange,
                old,
                &self.weights,
            ),
            Some(d) => {
                self.gathered.select(bounce_stencil(&self.crossings));
                d.gather(&mut self.gathered)?;
                let fresh = bounce_back(
                    &mut self.gathered,
                    &self.crossings,
                    &self.triangles,
                    velocities,
                    &mut self.forces,
                    &mut self.scratch,
                    self.exchange,
                    old,
                    &self.weights,
                );
                d.scatter(&self.gathered)?;
                fresh
            }
        };
        self.force_parts = [refill_force, fresh];
        self.clock.lap(Stage::BounceBack);
        // 2.6 The interface after the fine kernel.
        if let Some(r) = &mut self.refinement {
            r.after_fine(&mut self.level);
        }
        self.clock.restart();
        match &mut self.previous {
            Some(p) => p.copy_from_slice(&self.local),
            None => self.previous = Some(self.local.clone()),
        }
        // 2.7 Stop on NaN or Mach > 0.3 every `check_every` steps.
        if self.check_every > 0 && self.steps().is_multiple_of(self.check_every) {
            let fine = match self.device.as_deref_mut() {
                Some(d) => safety::report_unstable(&d.field_stats()?, d.steps(), "fine"),
                None => safety::check_flow(&self.level, "fine", Region::All),
            };
            fine.map_err(|e| safety::near_surface(e, &self.local))?;
            if let Some(r) = &self.refinement {
                // The fine level holds the flow under the fine box.
                safety::check_flow(r.coarse(), "coarse", Region::Outside(r.interior_box()))?;
            }
        }
        self.clock.lap(Stage::Check);
        Ok(&self.forces)
    }

    /// Bounce-back weights of the link ramp: a link the surface did not cut last step and whose
    /// ends were not refilled (so the surface's edge, not a sweep, covered it) has weight
    /// (age + 1)/N for its first N steps; every other link 1 (docs/method.md, "Links that
    /// appear").
    fn ramp_weights(&mut self) {
        self.weights.clear();
        let n = self.link_ramp;
        if n <= 1 || !self.ages.iter().any(|&a| a.saturating_add(1) < n) {
            return;
        }
        let dims = self.level.dims();
        let swept = &self.swept[..self.last_refilled];
        let refilled = |key: usize| swept.binary_search_by_key(&key, |s| s.key).is_ok();
        for (cr, &age) in self.crossings.iter().zip(&self.ages) {
            let mut w = 1.0;
            if age.saturating_add(1) < n {
                let c = crate::lattice::C[cr.dir as usize];
                let to = crate::surface::wrap(
                    dims,
                    [
                        cr.node[0] + i64::from(c[0]),
                        cr.node[1] + i64::from(c[1]),
                        cr.node[2] + i64::from(c[2]),
                    ],
                );
                if !refilled(cr.key) && !refilled(crate::surface::linear(dims, to)) {
                    w = f64::from(age + 1) / f64::from(n);
                }
            }
            self.weights.push(w);
        }
    }

    /// Changes the frame of reference by `dv` (fine lattice units per step): the fluid's
    /// velocity becomes u − dv everywhere, on both levels. The caller moves the surface into the
    /// same frame (its velocities less dv from the next step on). With two levels only between
    /// coarse steps (after an even number of fine steps), where both levels are at one time.
    pub fn shift_frame(&mut self, dv: [f64; 3]) -> Result<(), FluidError> {
        // On a device: through the host copy (a shift is rare, every few periods).
        self.sync_host()?;
        crate::refinement::shift_frame(&mut self.level, self.refinement.as_mut(), dv)?;
        if let Some(d) = self.device.as_deref_mut() {
            d.upload(&self.level)?;
        }
        Ok(())
    }

    /// A checkpoint of the solver's evolving state (on a device: of the host copy, so call
    /// [`SurfaceSolver::sync_host`] first).
    pub fn state(&self) -> SolverState {
        SolverState {
            steps: self.level.steps(),
            populations: self
                .level
                .populations()
                .raw()
                .iter()
                .map(|v| v.to_f64())
                .collect(),
            previous: self.previous.clone(),
            coarse: self.refinement.as_ref().map(|r| r.state()),
            young_links: self
                .crossings
                .iter()
                .zip(&self.ages)
                .filter(|(_, &a)| a.saturating_add(1) < self.link_ramp)
                .map(|(c, &a)| (c.key, c.dir, a))
                .collect(),
        }
    }

    /// Restores a checkpoint taken from a solver built the same way.
    pub fn restore(&mut self, state: &SolverState) -> Result<(), FluidError> {
        if !self.level.restore(&state.populations, state.steps) {
            return Err(FluidError::input(
                "checkpoint",
                format!(
                    "holds {} values, this grid needs {}",
                    state.populations.len(),
                    self.level.populations().raw().len()
                ),
            ));
        }
        match (&mut self.refinement, &state.coarse) {
            (Some(r), Some(c)) => {
                if !r.restore(c) {
                    return Err(FluidError::input(
                        "checkpoint",
                        "coarse level does not match this grid",
                    ));
                }
            }
            (None, None) => {}
            _ => {
                return Err(FluidError::input(
                    "checkpoint",
                    "number of grid levels does not match",
                ))
            }
        }
        if let Some(d) = self.device.as_deref_mut() {
            d.upload(&self.level)?;
            self.host_stale = false;
        }
        self.previous = state.previous.clone();
        self.crossings_valid = false;
        self.ages.clear();
        if let Some(p) = &self.previous {
            // The last step's links and their ramp ages, so the next step continues the ramp
            // exactly as an uninterrupted run would.
            find_crossings(self.level.dims(), &self.triangles, p, &mut self.crossings);
            self.ages = vec![u32::MAX; self.crossings.len()];
            for &(key, dir, age) in &state.young_links {
                if let Ok(k) = self
                    .crossings
                    .binary_search_by(|c| (c.key, c.dir).cmp(&(key, dir)))
                {
                    self.ages[k] = age;
                }
            }
            self.crossings_valid = true;
        }
        Ok(())
    }
}

/// (created, destroyed): links in `new` and not in `old`, and the reverse; both lists sorted
/// by (node, dir), so one merge pass.
fn link_changes(old: &[Crossing], new: &[Crossing]) -> (usize, usize) {
    let (mut i, mut j, mut created, mut destroyed) = (0, 0, 0, 0);
    while i < old.len() && j < new.len() {
        match (old[i].key, old[i].dir).cmp(&(new[j].key, new[j].dir)) {
            std::cmp::Ordering::Less => {
                destroyed += 1;
                i += 1;
            }
            std::cmp::Ordering::Greater => {
                created += 1;
                j += 1;
            }
            std::cmp::Ordering::Equal => {
                i += 1;
                j += 1;
            }
        }
    }
    (created + new.len() - j, destroyed + old.len() - i)
}

/// Ages of the `new` crossings: one more than in `old` for a link cut before, 0 for a new one,
/// and saturated (fully weighted) for all when there was no `old` list to compare with.
fn link_ages(old: &[Crossing], old_ages: &[u32], new: &[Crossing], had: bool, out: &mut Vec<u32>) {
    out.clear();
    let mut i = 0;
    for cr in new {
        while i < old.len() && (old[i].key, old[i].dir) < (cr.key, cr.dir) {
            i += 1;
        }
        let age = if !had {
            u32::MAX
        } else if i < old.len() && (old[i].key, old[i].dir) == (cr.key, cr.dir) {
            old_ages[i].saturating_add(1)
        } else {
            0
        };
        out.push(age);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link(key: usize, dir: u8) -> Crossing {
        Crossing {
            node: [key as i64, 0, 0],
            key,
            dir,
            q: 0.5,
            triangle: 0,
            bary: [1.0, 0.0, 0.0],
        }
    }

    #[test]
    fn link_changes_and_ages_follow_the_sorted_lists() {
        let old = [link(1, 2), link(1, 5), link(4, 1), link(7, 3)];
        let new = [link(1, 5), link(2, 2), link(4, 1), link(9, 9)];
        // (2, 2) and (9, 9) appear; (1, 2) and (7, 3) vanish.
        assert_eq!(link_changes(&old, &new), (2, 2));
        let mut ages = Vec::new();
        link_ages(&old, &[0, 3, u32::MAX, 1], &new, true, &mut ages);
        assert_eq!(ages, vec![4, 0, u32::MAX, 0]);
        // Without a previous list (first step, restore without positions) every link is old.
        link_ages(&[], &[], &new, false, &mut ages);
        assert!(ages.iter().all(|&a| a == u32::MAX));
    }
}
