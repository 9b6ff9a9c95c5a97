//! Swimmer diagnostics the coordinator computes from what crosses the wire: leading edge,
//! trailing edge and centroid of the surface, the total hydrodynamic force, and the slaves'
//! diagnostic slots, one [`Row`] per step. The leading (trailing) edge is the set of nodes
//! with the smallest (largest) x in the set-up mesh.

use serde::{Deserialize, Serialize};
use shared::protocol::diag;
use shared::slave::{StepOutput, SurfaceMesh};

/// Column names of a [`Row`] after `step`, in order (also the CSV header).
pub const COLUMNS: [&str; 21] = [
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
];

/// One sample of the time series: the state after step `step` (time = step + 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Steps completed.
    pub step: u64,
    /// Values in the order of [`COLUMNS`].
    pub values: [f64; 21],
}

/// Which nodes are the edges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurfaceGeometry {
    leading: Vec<u32>,
    trailing: Vec<u32>,
    nodes: usize,
}

impl SurfaceGeometry {
    /// Classifies the nodes of the set-up mesh by their initial x (tolerance 1e-9 of the
    /// chord, so rounding in the solid's lattice builder does not split an edge).
    pub fn from_mesh(mesh: &SurfaceMesh) -> SurfaceGeometry {
        let n = mesh.node_count();
        let x = |i: usize| mesh.initial[6 * i];
        let (lo, hi) = (0..n).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), i| {
            (lo.min(x(i)), hi.max(x(i)))
        });
        let tol = 1e-9 * (hi - lo).abs().max(1.0);
        SurfaceGeometry {
            leading: (0..n)
                .filter(|&i| x(i) <= lo + tol)
                .map(|i| i as u32)
                .collect(),
            trailing: (0..n)
                .filter(|&i| x(i) >= hi - tol)
                .map(|i| i as u32)
                .collect(),
            nodes: n,
        }
    }

    fn mean(&self, surface: &[f64], nodes: &[u32], out: &mut [f64]) {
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

    /// The row after step `step`, from the new surface and both slaves' outputs.
    pub fn sample(
        &self,
        step: u64,
        period: f64,
        surface: &[f64],
        fluid: &StepOutput,
        solid: &StepOutput,
    ) -> Row {
        let mut v = [0.0; 21];
        let time = step as f64;
        v[0] = time;
        v[1] = time / period;
        self.mean(surface, &self.leading, &mut v[2..5]);
        self.mean(surface, &self.trailing, &mut v[5..8]);
        let mut cm = [0.0; 3];
        for i in 0..self.nodes {
            for (c, m) in cm.iter_mut().enumerate() {
                *m += surface[6 * i + c];
            }
        }
        for (c, m) in cm.iter().enumerate() {
            v[8 + c] = m / self.nodes as f64;
        }
        let mut f = [0.0; 3];
        for i in 0..self.nodes {
            for (c, fc) in f.iter_mut().enumerate() {
                *fc += fluid.data[3 * i + c];
            }
        }
        v[11..14].copy_from_slice(&f);
        v[14] = solid.diagnostics[diag::SOLID_INPUT_POWER];
        v[15] = solid.diagnostics[diag::SOLID_DRIVE_FORCE_X + 2];
        v[16..19].copy_from_slice(
            &fluid.diagnostics[diag::FLUID_MOMENTUM_X..diag::FLUID_MOMENTUM_X + 3],
        );
        v[19] = fluid.diagnostics[diag::FLUID_FAR_FIELD_X];
        v[20] = fluid.diagnostics[diag::FLUID_MAX_MACH];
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
