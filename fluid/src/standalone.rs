//! The standalone mode's prescribed body: the undeformed `[swimmer]` plate or a sphere, moved
//! rigidly as `[fluid.standalone]` says (fixed, translating, or the leading-edge plunge
//! A(t) = A0 cos ωt with optional rotation α(t) = α0 cos(ωt + ψ) about the x axis through the
//! reference point, applied to the whole undeformed body).

use crate::surface::mesh;
use shared::spec::Spec;

/// A rigid body's reference mesh and motion law.
#[derive(Debug, Clone)]
pub struct PrescribedBody {
    /// Vertices at t = 0, global frame.
    pub rest: Vec<[f64; 3]>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Reference point at t = 0 (plate leading-edge centre, sphere centre).
    pub reference: [f64; 3],
    velocity: [f64; 3],
    amplitude: f64,
    omega: f64,
    rotation: f64,
    phase: f64,
}

/// Vertices of a flat trapezoid in the plane z = p.z: leading edge of width `wl` at x = p.x
/// centred on p.y, trailing edge of width `wt` at x = p.x + `len`, about `spacing` apart.
pub fn trapezoid(
    p: [f64; 3],
    len: f64,
    wl: f64,
    wt: f64,
    spacing: f64,
) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let na = (len / spacing).ceil().max(1.0) as usize;
    let nb = (wl.max(wt) / spacing).ceil().max(1.0) as usize;
    let (mut v, t) = mesh::rectangle([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], na, nb);
    for q in v.iter_mut() {
        let (s, r) = (q[0], q[1]);
        let w = wl + (wt - wl) * s;
        *q = [p[0] + s * len, p[1] + (r - 0.5) * w, p[2]];
    }
    (v, t)
}

impl PrescribedBody {
    /// The body `spec` describes.
    pub fn from_spec(spec: &Spec) -> PrescribedBody {
        let f = &spec.fluid;
        let s = &f.standalone;
        let p = f.standalone_position();
        let (rest, triangles) = if s.body.as_str() == "sphere" {
            // Triangles about one lattice spacing across.
            let mut level = 0;
            while 1.1 * s.sphere_radius / 2f64.powi(level) > 1.0 && level < 5 {
                level += 1;
            }
            mesh::sphere(p, s.sphere_radius, level as usize)
        } else {
            let sw = &spec.swimmer;
            trapezoid(
                p,
                sw.length,
                sw.leading_width(),
                sw.trailing_width(),
                sw.node_spacing,
            )
        };
        let a = &spec.actuation;
        let moving = s.motion.as_str() != "fixed";
        let plunge = s.motion.as_str() == "plunge";
        PrescribedBody {
            rest,
            triangles,
            reference: p,
            velocity: if moving { s.velocity } else { [0.0; 3] },
            amplitude: if plunge { a.amplitude } else { 0.0 },
            omega: a.omega(),
            rotation: if plunge { a.rotation_amplitude } else { 0.0 },
            phase: a.rotation_phase,
        }
    }

    /// Positions and velocities at time `t` (fluid steps), into the given buffers.
    pub fn state_at(&self, t: f64, pos: &mut Vec<[f64; 3]>, vel: &mut Vec<[f64; 3]>) {
        pos.clear();
        vel.clear();
        let w = self.omega;
        // Plunge: z offset A0 (cos ωt − 1), so the body starts where the spec puts it.
        let dz = self.amplitude * ((w * t).cos() - 1.0);
        let vz = -self.amplitude * w * (w * t).sin();
        let alpha = self.rotation * (w * t + self.phase).cos() - self.rotation * self.phase.cos();
        let alpha_dot = -self.rotation * w * (w * t + self.phase).sin();
        let (sa, ca) = alpha.sin_cos();
        let r0 = self.reference;
        for q in &self.rest {
            let (y, z) = (q[1] - r0[1], q[2] - r0[2]);
            let (yr, zr) = (ca * y - sa * z, sa * y + ca * z);
            pos.push([
                q[0] + self.velocity[0] * t,
                r0[1] + yr + self.velocity[1] * t,
                r0[2] + zr + dz + self.velocity[2] * t,
            ]);
            vel.push([
                self.velocity[0],
                self.velocity[1] - alpha_dot * zr,
                self.velocity[2] + vz + alpha_dot * yr,
            ]);
        }
    }

    /// Reference point at time `t`.
    pub fn reference_at(&self, t: f64) -> [f64; 3] {
        let dz = self.amplitude * ((self.omega * t).cos() - 1.0);
        [
            self.reference[0] + self.velocity[0] * t,
            self.reference[1] + self.velocity[1] * t,
            self.reference[2] + dz + self.velocity[2] * t,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plunge_velocity_is_the_time_derivative_of_position() {
        let spec = Spec::from_overrides(&[
            "fluid.levels=1".into(),
            "actuation.rotation_amplitude=0.3".into(),
            "fluid.standalone.velocity=[0.01, 0.0, 0.0]".into(),
            "fluid.standalone.steps=1000".into(),
        ])
        .unwrap();
        let body = PrescribedBody::from_spec(&spec);
        let (mut p0, mut p1, mut v, mut scratch) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (t, h) = (321.0, 1e-3);
        body.state_at(t - h, &mut p0, &mut scratch);
        body.state_at(t + h, &mut p1, &mut scratch);
        body.state_at(t, &mut scratch, &mut v);
        for k in 0..v.len() {
            for a in 0..3 {
                let fd = (p1[k][a] - p0[k][a]) / (2.0 * h);
                assert!(
                    (fd - v[k][a]).abs() < 1e-6,
                    "node {k} axis {a}: {fd} vs {}",
                    v[k][a]
                );
            }
        }
        // At t = 0 the body is where the spec puts it.
        body.state_at(0.0, &mut p0, &mut v);
        assert_eq!(p0, body.rest);
    }
}
