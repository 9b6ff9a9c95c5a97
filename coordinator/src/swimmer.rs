//! Swimmer diagnostics the coordinator computes from what crosses the wire: leading edge,
//! trailing edge and centroid of the surface, the total hydrodynamic force, and the slaves'
//! diagnostic slots, one [`Row`] per step. The leading (trailing) edge is the set of nodes
//! with the smallest (largest) x in the set-up mesh. Positions and velocities are in the grid
//! frame; the last two columns give the grid frame's motion relative to the lab frame when the
//! coordinator follows the swimmer ([`crate::master::GridFrame`]).

use crate::master::GridFrame;
use serde::{Deserialize, Serialize};
use shared::protocol::diag;
use shared::slave::{StepOutput, SurfaceMesh};

/// Column names of a [`Row`] after `step`, in order (also the CSV header).
pub const COLUMNS: [&str; NCOL] = [
    "time",
    "t_over_T",
    "le_x",
    "le_y",
    "le_z",
    "te_x",
    "te_y",
    "te_z",
    "cm_x",
    "cm_y",
    "cm_z",
    "force_x",
    "force_y",
    "force_z",
    "power",
    "drive_force_z",
    "fluid_momentum_x",
    "fluid_momentum_y",
    "fluid_momentum_z",
    "far_field_x",
    "max_mach",
    "te_angle",
    "moment_x",
    "moment_y",
    "moment_z",
    "frame_velocity_x",
    "frame_x",
];

/// Number of values in a [`Row`].
pub const NCOL: usize = 27;

/// Index of each column in [`Row::values`].
pub mod col {
    /// t, fluid steps.
    pub const TIME: usize = 0;
    /// Leading-edge z.
    pub const LE_Z: usize = 4;
    /// Trailing-edge z.
    pub const TE_Z: usize = 7;
    /// Centroid x.
    pub const CM_X: usize = 8;
    /// Centroid z.
    pub const CM_Z: usize = 10;
    /// Total hydrodynamic force, x (y, z follow).
    pub const FORCE_X: usize = 11;
    /// Input power.
    pub const POWER: usize = 14;
    /// Driving force z.
    pub const DRIVE_Z: usize = 15;
    /// Fluid momentum x (y, z follow).
    pub const MOMENTUM_X: usize = 16;
    /// Far-field velocity x.
    pub const FAR_X: usize = 19;
    /// Largest Mach number.
    pub const MACH: usize = 20;
    /// Trailing-edge angle α_t, radians.
    pub const TE_ANGLE: usize = 21;
    /// Moment about the centroid, x (y, z follow).
    pub const MOMENT_X: usize = 22;
    /// The grid frame's velocity V_x relative to the lab frame during this step (0 unless the
    /// coordinator follows the swimmer).
    pub const FRAME_VX: usize = 25;
    /// The grid frame's displacement X_x after this step: lab x = grid x + X_x.
    pub const FRAME_X: usize = 26;
}

/// One sample of the time series: the state after step `step` (time = step + 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Steps completed.
    pub step: u64,
    /// Values in the order of [`COLUMNS`].
    pub values: [f64; NCOL],
}

/// Which nodes are the edges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurfaceGeometry {
    leading: Vec<u32>,
    trailing: Vec<u32>,
    /// Nodes of some triangle, ascending.
    body: Vec<u32>,
    /// Triangles with a trailing-edge vertex.
    trailing_triangles: Vec<[u32; 3]>,
}

impl SurfaceGeometry {
    /// Classifies the nodes of the set-up mesh by their initial x (tolerance 1e-9 of the
    /// chord, so rounding in the solid's lattice builder does not split an edge).
    pub fn from_mesh(mesh: &SurfaceMesh) -> SurfaceGeometry {
        let n = mesh.node_count();
        let mut in_body = vec![false; n];
        for t in &mesh.triangles {
            for &i in t {
                in_body[i as usize] = true;
            }
        }
        let body: Vec<u32> = (0..n as u32).filter(|&i| in_body[i as usize]).collect();
        let x = |i: u32| mesh.initial[6 * i as usize];
        let (lo, hi) = body
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &i| {
                (lo.min(x(i)), hi.max(x(i)))
            });
        let tol = 1e-9 * (hi - lo).abs().max(1.0);
        let trailing: Vec<u32> = body.iter().copied().filter(|&i| x(i) >= hi - tol).collect();
        let trailing_triangles = mesh
            .triangles
            .iter()
            .copied()
            .filter(|t| t.iter().any(|&i| x(i) >= hi - tol))
            .collect();
        SurfaceGeometry {
            leading: body.iter().copied().filter(|&i| x(i) <= lo + tol).collect(),
            trailing,
            body,
            trailing_triangles,
        }
    }

    fn mean(surface: &[f64], nodes: &[u32], out: &mut [f64]) {
        let mut s = [0.0; 3];
        for &i in nodes {
            for (c, v) in s.iter_mut().enumerate() {
                *v += surface[6 * i as usize + c];
            }
        }
        for (o, v) in out.iter_mut().zip(s) {
            *o = v / nodes.len() as f64;
        }
    }

    /// The trailing-edge angle atan2(−n_x, n_z) of the summed (area-weighted) normals of the
    /// triangles touching the trailing edge.
    fn te_angle(&self, surface: &[f64]) -> f64 {
        let p = |i: u32| {
            let k = 6 * i as usize;
            [surface[k], surface[k + 1], surface[k + 2]]
        };
        let mut n = [0.0; 3];
        for t in &self.trailing_triangles {
            let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
            let (u, v) = (
                [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
                [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
            );
            n[0] += u[1] * v[2] - u[2] * v[1];
            n[1] += u[2] * v[0] - u[0] * v[2];
            n[2] += u[0] * v[1] - u[1] * v[0];
        }
        (-n[0]).atan2(n[2])
    }

    /// Centroid of the body nodes of `surface` (6 values per node).
    pub fn centroid(&self, surface: &[f64]) -> [f64; 3] {
        let mut c = [0.0; 3];
        Self::mean(surface, &self.body, &mut c);
        c
    }

    /// The row after step `step`, from the new surface, both slaves' outputs and the grid
    /// frame.
    pub fn sample(
        &self,
        step: u64,
        period: f64,
        surface: &[f64],
        fluid: &StepOutput,
        solid: &StepOutput,
        frame: &GridFrame,
    ) -> Row {
        let mut v = [0.0; NCOL];
        let time = step as f64;
        v[0] = time;
        v[1] = time / period;
        Self::mean(surface, &self.leading, &mut v[2..5]);
        Self::mean(surface, &self.trailing, &mut v[5..8]);
        Self::mean(surface, &self.body, &mut v[8..11]);
        // Forces on every node (auxiliary nodes carry none from a fluid that only sees
        // triangles, but a sum over all keeps the momentum balance exact regardless).
        let (mut f, mut m) = ([0.0; 3], [0.0; 3]);
        for (fk, sk) in fluid.data.chunks_exact(3).zip(surface.chunks_exact(6)) {
            let r = [sk[0] - v[8], sk[1] - v[9], sk[2] - v[10]];
            for c in 0..3 {
                f[c] += fk[c];
            }
            m[0] += r[1] * fk[2] - r[2] * fk[1];
            m[1] += r[2] * fk[0] - r[0] * fk[2];
            m[2] += r[0] * fk[1] - r[1] * fk[0];
        }
        v[11..14].copy_from_slice(&f);
        v[14] = solid.diagnostics[diag::SOLID_INPUT_POWER];
        v[15] = solid.diagnostics[diag::SOLID_DRIVE_FORCE_X + 2];
        v[16..19].copy_from_slice(
            &fluid.diagnostics[diag::FLUID_MOMENTUM_X..diag::FLUID_MOMENTUM_X + 3],
        );
        v[19] = fluid.diagnostics[diag::FLUID_FAR_FIELD_X];
        v[20] = fluid.diagnostics[diag::FLUID_MAX_MACH];
        v[col::TE_ANGLE] = self.te_angle(surface);
        v[col::MOMENT_X..col::MOMENT_X + 3].copy_from_slice(&m);
        v[col::FRAME_VX] = frame.velocity[0];
        v[col::FRAME_X] = frame.displacement[0];
        Row { step, values: v }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::TestSolid;
    use shared::slave::Slave;
    use shared::Spec;

    #[test]
    fn edges_of_the_test_net_are_its_first_and_last_columns() {
        let spec = Spec::from_overrides(&[]).unwrap();
        let mut solid = TestSolid::new(&spec, None, std::time::Duration::ZERO).unwrap();
        let mesh = solid.set_up(None).unwrap().mesh.unwrap();
        let g = SurfaceGeometry::from_mesh(&mesh);
        // 50 / 2.325 → 23 columns, 20 / 2.325 → 10 rows.
        assert_eq!(g.leading.len(), 10);
        assert_eq!(g.trailing.len(), 10);
        assert!(g.leading.iter().all(|&i| i % 23 == 0));
        assert!(g.trailing.iter().all(|&i| i % 23 == 22));
    }
}
