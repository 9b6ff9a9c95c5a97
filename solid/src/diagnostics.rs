//! Plate diagnostics for the coupled runs (docs/method.md §5): leading-edge force and input power
//! (eqs. 44–46), trailing-edge and centre-of-mass displacement, trailing-edge angle, centre-line
//! curvature and local moment EI(x) κ(x), and total external force and moment.

use crate::pipeline::Plate;
use nalgebra::Vector3;
use serde::Serialize;

/// One sample of the scalar diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Time in fluid steps.
    pub time: f64,
    /// Σ F_e over the prescribed nodes (eq. 27).
    pub le_force: [f64; 3],
    /// Instantaneous input power Σ F_e · v of the leading edge (integrand of eqs. 44–45).
    pub le_power: f64,
    /// Instantaneous internal-actuation power Σ F_M · v (integrand of eq. 46).
    pub moment_power: f64,
    /// Mean z of the leading-edge (prescribed) nodes.
    pub le_z: f64,
    /// Trailing-edge centre-line position (x, z).
    pub te: [f64; 2],
    /// Trailing-edge angle atan(dz/dx) of the last centre-line segment, radians.
    pub te_angle: f64,
    /// Centre of mass.
    pub com: [f64; 3],
    /// Centre-of-mass velocity.
    pub com_velocity: [f64; 3],
    /// Σ F_b (the external/hydrodynamic force).
    pub ext_force: [f64; 3],
    /// Σ (r_i − c0) × F_b,i: the external moment about the plate's centroid at rest c0.
    pub ext_moment: [f64; 3],
}

/// The scalar diagnostics of `plate` now.
pub fn sample(plate: &Plate) -> Sample {
    let l = plate.lattice();
    let pos = plate.positions();
    let vel = plate.velocities();
    let fe = plate.leading_edge_forces();
    let fm = plate.moment_forces();
    let ext = &plate.state().external;
    let mut le_force = [0.0; 3];
    let mut le_power = 0.0;
    let mut le_z = 0.0;
    let mut n_le = 0.0;
    for v in 0..l.len() {
        if l.prescribed[v] {
            // Ghost nodes carry part of the clamp reaction: count their force, not their z.
            for c in 0..3 {
                le_force[c] += fe[v][c];
            }
            le_power += Vector3::from(fe[v]).dot(&Vector3::from(vel[v]));
            if l.plate_node[v] {
                le_z += pos[v][2];
                n_le += 1.0;
            }
        }
    }
    let moment_power = fm
        .iter()
        .zip(vel)
        .map(|(f, v)| Vector3::from(*f).dot(&Vector3::from(*v)))
        .sum();
    let total_mass: f64 = l.mass.iter().sum();
    let mut com = [0.0; 3];
    let mut comv = [0.0; 3];
    for v in 0..l.len() {
        for c in 0..3 {
            com[c] += l.mass[v] * pos[v][c] / total_mass;
            comv[c] += l.mass[v] * vel[v][c] / total_mass;
        }
    }
    let c0 = rest_centroid(plate);
    let mut ext_force = [0.0; 3];
    let mut ext_moment = [0.0; 3];
    for v in 0..l.len() {
        let arm = Vector3::from(pos[v]) - Vector3::from(c0);
        let m = arm.cross(&Vector3::from(ext[v]));
        for c in 0..3 {
            ext_force[c] += ext[v][c];
            ext_moment[c] += m[c];
        }
    }
    let cl = &l.centreline;
    let (a, b) = (
        pos[cl[cl.len() - 2] as usize],
        pos[cl[cl.len() - 1] as usize],
    );
    Sample {
        time: plate.time(),
        le_force,
        le_power,
        moment_power,
        le_z: if n_le > 0.0 { le_z / n_le } else { 0.0 },
        te: [b[0], b[2]],
        te_angle: (b[2] - a[2]).atan2(b[0] - a[0]),
        com,
        com_velocity: comv,
        ext_force,
        ext_moment,
    }
}

/// Area-weighted centroid of the plate at rest.
pub fn rest_centroid(plate: &Plate) -> [f64; 3] {
    let l = plate.lattice();
    let total: f64 = l.mass.iter().sum();
    let mut c = [0.0; 3];
    for (m, r) in l.mass.iter().zip(&l.rest) {
        for (ck, rk) in c.iter_mut().zip(r) {
            *ck += m * rk / total;
        }
    }
    c
}

/// One point of the centre-line profile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CentrePoint {
    /// Node id.
    pub node: u32,
    /// Rest x.
    pub x0: f64,
    /// Current x.
    pub x: f64,
    /// Current z.
    pub z: f64,
    /// Curvature κ = z''/(1 + z'²)^{3/2} (central differences in x; 0 at the ends).
    pub curvature: f64,
    /// Local moment EI(x) κ(x), EI(x) = EI_lattice (b(x)/b̄)³.
    pub moment: f64,
}

/// The centre line with curvature and local moment (docs/method.md §5).
pub fn centreline(plate: &Plate) -> Vec<CentrePoint> {
    let l = plate.lattice();
    let pos = plate.positions();
    let cl = &l.centreline;
    let ei = plate.constants().lattice_rigidity;
    (0..cl.len())
        .map(|k| {
            let v = cl[k] as usize;
            let mut curvature = 0.0;
            if k > 0 && k + 1 < cl.len() {
                let (a, b, c) = (pos[cl[k - 1] as usize], pos[v], pos[cl[k + 1] as usize]);
                let (h1, h2) = (b[0] - a[0], c[0] - b[0]);
                let d1 = (b[2] - a[2]) / h1;
                let d2 = (c[2] - b[2]) / h2;
                let zpp = 2.0 * (d2 - d1) / (h1 + h2);
                let zp = (c[2] - a[2]) / (h1 + h2);
                curvature = zpp / (1.0 + zp * zp).powf(1.5);
            }
            CentrePoint {
                node: v as u32,
                x0: l.rest[v][0],
                x: pos[v][0],
                z: pos[v][2],
                curvature,
                moment: ei * l.thickness[v].powi(3) * curvature,
            }
        })
        .collect()
}

/// Mean z of the trailing-edge nodes weighted by their edge share.
pub fn trailing_edge_z(plate: &Plate) -> f64 {
    let l = plate.lattice();
    l.trailing_edge
        .iter()
        .zip(&l.trailing_weight)
        .map(|(&v, w)| w * plate.positions()[v as usize][2])
        .sum()
}
