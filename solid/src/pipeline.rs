//! The plate and its substep: the one place where the solid's time step is defined.
//!
//! One substep of Δt_s (velocity Verlet, eqs. 21–25, with prescribed leading edge, eq. 27):
//! 1. half kick: v(t+Δt/2) = v(t) + a(t) Δt/2 for every node;
//! 2. drift: r(t+Δt) = r(t) + v(t+Δt/2) Δt;
//! 3. prescribe: the leading-edge nodes' prescribed components take R_LE(t+Δt) and the
//!    half-step velocity Ṙ_LE(t+Δt/2);
//! 4. internal forces F_s at r(t+Δt): springs (13), bending (14–17), dashpots (18) with the
//!    half-step velocity, bending dashpots (60), optional global damping (statics only); the
//!    internal moment F_M (32–34);
//! 5. leading-edge force F_e = m R̈_LE − F_s − F_b − F_M on the prescribed components (27); zero in
//!    x when the leading edge is free;
//! 6. a(t+Δt) = (F_s + F_b + F_M + F_e)/m, second half kick; prescribed components get Ṙ_LE(t+Δt).
//!
//! F_b are the external (hydrodynamic) nodal forces, held constant between
//! [`Plate::set_external_nodal_forces`] calls. All buffers are allocated at construction, so a
//! substep allocates nothing.

use crate::actuation::{Kinematics, MomentLaw};
use crate::error::SolidError;
use crate::forces;
use crate::integrate;
use crate::lattice::{Lattice, LatticeShape};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use shared::spec::Spec;

/// Poisson ratio of the triangular spring lattice, ν = 1/3 (seed §2.1.2).
pub const POISSON_RATIO: f64 = 1.0 / 3.0;

/// Constants of the plate derived from the spec (lattice units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlateConstants {
    /// Mean areal density σ̄.
    pub areal_density: f64,
    /// k_b of a full unit at the mean thickness.
    pub bend_stiffness: f64,
    /// k_s of a full spring.
    pub stretch_stiffness: f64,
    /// Plate rigidity D = 3√3 k_b / 4 at the mean thickness.
    pub plate_rigidity: f64,
    /// EI of the lattice as built, D w_lattice (1 − ν²) (eq. 26), at the mean thickness.
    pub lattice_rigidity: f64,
    /// Mean width w̄ used for D and the moment scale.
    pub mean_width: f64,
}

/// How the plate is driven and integrated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlateConfig {
    /// Δt_s.
    pub dt: f64,
    /// Substeps per fluid step.
    pub substeps: u32,
    /// Dashpot coefficient α of a full link (eq. 18).
    pub dashpot: f64,
    /// Global viscous damping rate c (force −c m v); 0 except in dynamic relaxation.
    pub damping: f64,
    /// Leading-edge kinematics.
    pub kinematics: Kinematics,
    /// Whether the leading edge is prescribed at all (false only for free-flight tests).
    pub constrained: bool,
    /// Internal moment law.
    pub moment: MomentLaw,
    /// Active section 0 ≤ x0 < d of the internal moment.
    pub active_length: f64,
    /// β of the bending dashpots, eq. (60), in fluid steps; 0 for none.
    pub bending_damping: f64,
}

/// The state that evolves: enough to resume a run bit for bit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlateState {
    /// Time in fluid steps.
    pub time: f64,
    /// Substeps taken.
    pub substep: u64,
    /// Node positions.
    pub pos: Vec<[f64; 3]>,
    /// Node velocities.
    pub vel: Vec<[f64; 3]>,
    /// Node accelerations a(t).
    pub acc: Vec<[f64; 3]>,
    /// External nodal forces F_b now held.
    pub external: Vec<[f64; 3]>,
}

/// A lattice spring plate ready to step.
#[derive(Debug, Clone)]
pub struct Plate {
    lattice: Lattice,
    constants: PlateConstants,
    config: PlateConfig,
    state: PlateState,
    inv_mass: Vec<f64>,
    dashpot: Vec<f64>,
    bend_dashpot: Vec<f64>,
    prescribed: Vec<u32>,
    moment_units: Vec<[u32; 3]>,
    moment_weight: Vec<f64>,
    // Scratch, overwritten every substep.
    internal: Vec<[f64; 3]>,
    moment_force: Vec<[f64; 3]>,
    normal: Vec<[f64; 3]>,
    le_force: Vec<[f64; 3]>,
    total: Vec<[f64; 3]>,
}

impl Plate {
    /// Builds the plate the spec describes (validating the cross-section constraints, e.g. the
    /// stable time step Δt_s < Δs / V_p) and puts it in its initial state.
    pub fn from_spec(spec: &Spec) -> Result<Plate, SolidError> {
        let derived = spec.swimmer.derived(spec)?;
        let shape = LatticeShape::from_spec(&spec.swimmer);
        let material = crate::lattice::Material {
            areal_density: derived.areal_density,
            bend_stiffness: derived.bend_stiffness,
            stretch_stiffness: derived.stretch_stiffness,
        };
        let lattice = Lattice::build(&shape, &material)?;
        let w_lat = 0.5 * (lattice.width_leading + lattice.width_trailing);
        let constants = PlateConstants {
            areal_density: derived.areal_density,
            bend_stiffness: derived.bend_stiffness,
            stretch_stiffness: derived.stretch_stiffness,
            plate_rigidity: derived.plate_rigidity,
            lattice_rigidity: derived.plate_rigidity
                * w_lat
                * (1.0 - POISSON_RATIO * POISSON_RATIO),
            mean_width: derived.mean_width,
        };
        let centre_y = 0.0;
        let config = PlateConfig {
            dt: spec.run.solid_time_step(),
            substeps: spec.run.substeps,
            dashpot: derived.dashpot,
            damping: 0.0,
            kinematics: Kinematics::from_spec(spec, centre_y),
            constrained: true,
            moment: MomentLaw::from_spec(spec, derived.areal_density, derived.mean_width),
            active_length: spec.actuation.active_fraction * spec.swimmer.length,
            bending_damping: derived.bend_dashpot,
        };
        Ok(Plate::new(lattice, constants, config))
    }

    /// Builds a plate from its parts and sets the initial state: every node on the rigid
    /// leading-edge motion at t = 0 (so a plunge starts at +A0 with zero velocity).
    pub fn new(lattice: Lattice, constants: PlateConstants, config: PlateConfig) -> Plate {
        let n = lattice.len();
        let kin = config.kinematics;
        let mut pos = Vec::with_capacity(n);
        let mut vel = Vec::with_capacity(n);
        for &r in &lattice.rest {
            let p = kin.at(r, 0.0);
            pos.push(p.pos);
            vel.push(p.vel);
        }
        let inv_mass = lattice
            .mass
            .iter()
            .map(|&m| if m > 0.0 { 1.0 / m } else { 0.0 })
            .collect();
        let dashpot = lattice
            .link_k
            .iter()
            .map(|k| config.dashpot * k / constants.stretch_stiffness)
            .collect();
        let ds2 = lattice.spacing * lattice.spacing;
        let bend_dashpot = lattice
            .bend_k
            .iter()
            .map(|k| config.bending_damping * k / ds2)
            .collect();
        let prescribed = (0..n as u32)
            .filter(|&v| lattice.prescribed[v as usize])
            .collect();
        let mut plate = Plate {
            constants,
            state: PlateState {
                time: 0.0,
                substep: 0,
                pos,
                vel,
                acc: vec![[0.0; 3]; n],
                external: vec![[0.0; 3]; n],
            },
            inv_mass,
            dashpot,
            bend_dashpot,
            prescribed,
            moment_units: Vec::new(),
            moment_weight: Vec::new(),
            internal: vec![[0.0; 3]; n],
            moment_force: vec![[0.0; 3]; n],
            normal: vec![[0.0; 3]; n],
            le_force: vec![[0.0; 3]; n],
            total: vec![[0.0; 3]; n],
            lattice,
            config,
        };
        plate.set_active_length(plate.config.active_length);
        plate.refresh_acceleration();
        plate
    }

    /// Chooses the active section 0 ≤ x < d of the internal moment on the x-parallel units
    /// (eqs. 32–34). Along x, a unit centred at x_k stands for the segment x_k ± Δs/2 of its row
    /// and carries the fraction of it inside x < d, so each row's moment (the sum of the units'
    /// overlapping triangular moment diagrams) acts exactly on 0 ≤ x < d. Across the width,
    /// a row carries the share of the width its cells cover, h/w (h/(2w) for the two edge rows,
    /// whose cells are half inside): the seed's 1/N_r, made exact for half-width edge rows, so
    /// that M is uniform per unit width as §2.2.4 asks.
    pub fn set_active_length(&mut self, d: f64) {
        self.config.active_length = d;
        let l = &self.lattice;
        let ds = l.spacing;
        let h = l.row_pitch;
        let (rmin, rmax) = l
            .row
            .iter()
            .zip(&l.plate_node)
            .filter(|(_, &p)| p)
            .fold((u32::MAX, 0), |(a, b), (&r, _)| (a.min(r), b.max(r)));
        let (units, weight): (Vec<[u32; 3]>, Vec<f64>) = l
            .bends
            .iter()
            .zip(&l.bend_along_x)
            .filter(|(_, &x)| x)
            .map(|(u, _)| {
                let c = u[1] as usize;
                let x = l.rest[c][0];
                let along = ((d - x) / ds + 0.5).clamp(0.0, 1.0);
                let t = (x / l.length).clamp(0.0, 1.0);
                let width = l.width_leading + (l.width_trailing - l.width_leading) * t;
                let edge = l.row[c] == rmin || l.row[c] == rmax;
                let across = if edge { 0.5 } else { 1.0 } * h / width;
                (*u, along * across)
            })
            .filter(|(_, w)| *w > 0.0)
            .unzip();
        self.moment_units = units;
        self.moment_weight = weight;
    }

    /// Replaces the internal moment law.
    pub fn set_moment(&mut self, law: MomentLaw) {
        self.config.moment = law;
        self.refresh_acceleration();
    }

    /// Sets the global viscous damping rate c (dynamic relaxation).
    pub fn set_damping(&mut self, c: f64) {
        self.config.damping = c;
    }

    /// Releases the leading edge: no node is prescribed and the bending units that reach the
    /// (massless) ghost column are dropped, so the plate is a free body (free-flight tests).
    pub fn release_leading_edge(&mut self) {
        self.config.constrained = false;
        let l = &mut self.lattice;
        let keep: Vec<bool> = l
            .bends
            .iter()
            .map(|u| u.iter().all(|&v| l.plate_node[v as usize]))
            .collect();
        let mut k = keep.iter();
        l.bends.retain(|_| *k.next().expect("one flag per unit"));
        let mut k = keep.iter();
        l.bend_k.retain(|_| *k.next().expect("one flag per unit"));
        let mut k = keep.iter();
        l.bend_along_x
            .retain(|_| *k.next().expect("one flag per unit"));
        let mut k = keep.iter();
        self.bend_dashpot
            .retain(|_| *k.next().expect("one flag per unit"));
        self.set_active_length(self.config.active_length);
        self.refresh_acceleration();
    }

    /// Sets the external (hydrodynamic) nodal forces F_b, one per node, held until the next call.
    pub fn set_external_nodal_forces(&mut self, f: &[[f64; 3]]) -> Result<(), SolidError> {
        if f.len() != self.state.external.len() {
            return Err(SolidError::NodeCount {
                expected: self.state.external.len(),
                got: f.len(),
            });
        }
        if let Some(i) = f.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
            return Err(SolidError::NotFinite {
                what: format!("external force on node {i}"),
            });
        }
        self.state.external.copy_from_slice(f);
        Ok(())
    }

    /// Sets positions and velocities directly (initial conditions for tests), then recomputes a.
    pub fn set_positions_velocities(&mut self, pos: &[[f64; 3]], vel: &[[f64; 3]]) {
        self.state.pos.copy_from_slice(pos);
        self.state.vel.copy_from_slice(vel);
        self.refresh_acceleration();
    }

    /// Exactly `substeps` substeps: one fluid step under the F_b now held.
    pub fn step_fluid_step(&mut self) {
        for _ in 0..self.config.substeps {
            self.substep();
        }
    }

    /// One substep of Δt_s (the numbered stages in the module doc; 4.1–4.6 of the coupled step
    /// in docs/ARCHITECTURE.md).
    pub fn substep(&mut self) {
        let dt = self.config.dt;
        integrate::half_kick(&mut self.state.vel, &self.state.acc, dt);
        integrate::drift(&mut self.state.pos, &self.state.vel, dt);
        self.state.time += dt;
        self.state.substep += 1;
        self.prescribe(self.state.time, self.state.time - 0.5 * dt);
        self.compute_forces();
        integrate::accelerate(&mut self.state.acc, &self.total, &self.inv_mass);
        integrate::half_kick(&mut self.state.vel, &self.state.acc, dt);
        self.prescribe_velocity(self.state.time);
    }

    /// Stage 3: prescribed positions at `t` and half-step velocities at `t_half`.
    fn prescribe(&mut self, t: f64, t_half: f64) {
        if !self.config.constrained {
            return;
        }
        let kin = self.config.kinematics;
        let c0 = if kin.held_x { 0 } else { 1 };
        for &v in &self.prescribed {
            let v = v as usize;
            let r = self.lattice.rest[v];
            let p = kin.at(r, t);
            let ph = kin.at(r, t_half);
            for c in c0..3 {
                self.state.pos[v][c] = p.pos[c];
                self.state.vel[v][c] = ph.vel[c];
            }
        }
        self.follow_in_x();
    }

    /// Free leading edge: each ghost node sits Δs upstream (in rest terms) of its partner.
    fn follow_in_x(&mut self) {
        if self.config.kinematics.held_x {
            return;
        }
        let l = &self.lattice;
        for (g, &partner) in l.ghost_partner.iter().enumerate() {
            if partner != u32::MAX {
                let p = partner as usize;
                self.state.pos[g][0] = self.state.pos[p][0] + (l.rest[g][0] - l.rest[p][0]);
                self.state.vel[g][0] = self.state.vel[p][0];
            }
        }
    }

    /// Stage 6 end: exact prescribed velocities at `t`.
    fn prescribe_velocity(&mut self, t: f64) {
        if !self.config.constrained {
            return;
        }
        let kin = self.config.kinematics;
        let c0 = if kin.held_x { 0 } else { 1 };
        for &v in &self.prescribed {
            let v = v as usize;
            let p = kin.at(self.lattice.rest[v], t);
            for c in c0..3 {
                self.state.vel[v][c] = p.vel[c];
            }
        }
        self.follow_in_x();
    }

    /// Stages 4–5: F_s, F_M, F_e and their sum with F_b into `total`.
    fn compute_forces(&mut self) {
        let l = &self.lattice;
        let pos = &self.state.pos;
        for f in self.internal.iter_mut() {
            *f = [0.0; 3];
        }
        for f in self.moment_force.iter_mut() {
            *f = [0.0; 3];
        }
        forces::add_stretch_forces(&l.links, &l.link_rest, &l.link_k, pos, &mut self.internal);
        forces::add_bend_forces(&l.bends, &l.bend_k, pos, &mut self.internal);
        if self.config.dashpot != 0.0 {
            forces::add_dashpot_forces(
                &l.links,
                &self.dashpot,
                pos,
                &self.state.vel,
                &mut self.internal,
            );
        }
        if self.config.bending_damping != 0.0 {
            forces::node_normals(&l.triangles, pos, &mut self.normal);
            forces::add_bend_dashpot_forces(
                &l.bends,
                &self.bend_dashpot,
                &self.normal,
                &self.state.vel,
                &mut self.internal,
            );
        }
        if self.config.damping != 0.0 {
            let c = self.config.damping;
            for ((f, v), m) in self.internal.iter_mut().zip(&self.state.vel).zip(&l.mass) {
                for k in 0..3 {
                    f[k] -= c * m * v[k];
                }
            }
        }
        let m = self.config.moment.at(self.state.time);
        forces::add_moment_forces(
            &self.moment_units,
            &self.moment_weight,
            m,
            pos,
            &mut self.moment_force,
        );
        for (((t, a), b), c) in self
            .total
            .iter_mut()
            .zip(&self.internal)
            .zip(&self.state.external)
            .zip(&self.moment_force)
        {
            for k in 0..3 {
                t[k] = a[k] + b[k] + c[k];
            }
        }
        for f in self.le_force.iter_mut() {
            *f = [0.0; 3];
        }
        if self.config.constrained {
            let kin = self.config.kinematics;
            let c0 = if kin.held_x { 0 } else { 1 };
            for &v in &self.prescribed {
                let v = v as usize;
                let p = kin.at(l.rest[v], self.state.time);
                for c in c0..3 {
                    let fe = l.mass[v] * p.acc[c] - self.total[v][c];
                    self.le_force[v][c] = fe;
                    self.total[v][c] += fe;
                }
            }
            if !kin.held_x {
                for (g, &partner) in l.ghost_partner.iter().enumerate() {
                    if partner != u32::MAX {
                        let fx = self.total[g][0];
                        self.total[partner as usize][0] += fx;
                        self.total[g][0] = 0.0;
                    }
                }
            }
        }
    }

    /// Recomputes forces and a(t) for the current positions (after a change of state).
    fn refresh_acceleration(&mut self) {
        self.prescribe(self.state.time, self.state.time);
        self.compute_forces();
        integrate::accelerate(&mut self.state.acc, &self.total, &self.inv_mass);
    }

    /// The lattice.
    pub fn lattice(&self) -> &Lattice {
        &self.lattice
    }
    /// Derived constants.
    pub fn constants(&self) -> &PlateConstants {
        &self.constants
    }
    /// Drive and integration settings.
    pub fn config(&self) -> &PlateConfig {
        &self.config
    }
    /// The evolving state (serialisable for checkpoints).
    pub fn state(&self) -> &PlateState {
        &self.state
    }
    /// Restores a state saved from a plate built from the same spec.
    pub fn restore(&mut self, state: PlateState) -> Result<(), SolidError> {
        if state.pos.len() != self.lattice.len() {
            return Err(SolidError::NodeCount {
                expected: self.lattice.len(),
                got: state.pos.len(),
            });
        }
        self.state = state;
        self.compute_forces();
        Ok(())
    }
    /// Node positions.
    pub fn positions(&self) -> &[[f64; 3]] {
        &self.state.pos
    }
    /// Node velocities.
    pub fn velocities(&self) -> &[[f64; 3]] {
        &self.state.vel
    }
    /// The triangle list (the fluid's boundary surface).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.lattice.triangles
    }
    /// Time in fluid steps.
    pub fn time(&self) -> f64 {
        self.state.time
    }
    /// Leading-edge forces F_e of the last substep (eq. 27), per node.
    pub fn leading_edge_forces(&self) -> &[[f64; 3]] {
        &self.le_force
    }
    /// Internal-moment forces F_M of the last substep (eqs. 32–34), per node.
    pub fn moment_forces(&self) -> &[[f64; 3]] {
        &self.moment_force
    }
    /// Internal forces F_s (springs, bending, dashpots) of the last substep, per node.
    pub fn internal_forces(&self) -> &[[f64; 3]] {
        &self.internal
    }

    /// Kinetic energy ½ Σ m v².
    pub fn kinetic_energy(&self) -> f64 {
        self.state
            .vel
            .iter()
            .zip(&self.lattice.mass)
            .map(|(v, m)| 0.5 * m * Vector3::from(*v).norm_squared())
            .sum()
    }

    /// Elastic energy of springs and bending units.
    pub fn elastic_energy(&self) -> f64 {
        let l = &self.lattice;
        forces::stretch_energy(&l.links, &l.link_rest, &l.link_k, &self.state.pos)
            + forces::bend_energy(&l.bends, &l.bend_k, &self.state.pos)
    }
}
