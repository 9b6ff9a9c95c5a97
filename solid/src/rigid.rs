//! A second structural model: a rigid flat plate with prescribed kinematics, translation and
//! rotation as functions of time (docs/method.md §6.1, the hovering validation of Wang, Birch &
//! Dickinson 2004), behind the same [`Slave`] lifecycle as the lattice spring plate.
//!
//! The plate is a rectangle of chord c and span s in the plate-local frame of the coupling
//! (leading edge x = 0, centre line y = 0, rest plane z = 0), triangulated on a square grid.
//! It pitches about the spanwise axis through the pivot (x_p, 0, 0) and translates:
//!
//! - x(t) = X cos(ωt + φ_x), z(t) = Z cos(ωt + φ_z) (pivot displacement),
//! - α(t) = α0 + β sin(ωt + φ) (angle of the chord to +x, rotating +x towards +z),
//!
//! with ω = 2π / `actuation.period`. A node at rest offset r = (r_x, r_y, 0) from the pivot
//! sits at pivot + (r_x cos α, r_y, r_x sin α) and moves at ẋ_pivot + α̇ ŷ' × r', i.e.
//! (−α̇ r_x sin α, 0, α̇ r_x cos α). The hydrodynamic forces do no work on the prescribed
//! motion; the power the actuator delivers is P = −Σ F_i · v_i, reported per step as the mean
//! over the substeps (the substep count is the configured one: the motion is exact at every
//! substep, so the 8:1 ratio is honoured without integrating anything).
//!
//! The motion is prescribed in the lab frame. When the coordinator changes the grid frame
//! (`Slave::shift_frame`, following a swimmer) the plate keeps its lab-frame motion and is
//! reported in the grid frame, p(t) − X(t) and v(t) − V ([`MovingFrame`]); the power stays the
//! lab-frame actuator power.

use crate::slave::{check_time, solid_set_up, SolidReport};
use shared::slave::{
    MovingFrame, Role, SetUpReply, Slave, SlaveError, StepInput, StepOutput, SurfaceMesh,
};
use shared::Spec;
use std::f64::consts::PI;

/// Geometry and kinematics of the rigid plate (lengths in fine lattice units, angles in
/// radians, phases in radians).
#[derive(Debug, Clone, PartialEq)]
pub struct RigidConfig {
    /// Chord c (x extent at rest).
    pub chord: f64,
    /// Span s (y extent).
    pub span: f64,
    /// Target node spacing; the grid uses the nearest spacing that divides c and s.
    pub spacing: f64,
    /// Pivot position along the chord, as a fraction of c from the leading edge.
    pub pivot: f64,
    /// Translation amplitude X in x.
    pub x_amplitude: f64,
    /// Phase φ_x of the x translation.
    pub x_phase: f64,
    /// Translation amplitude Z in z.
    pub z_amplitude: f64,
    /// Phase φ_z of the z translation.
    pub z_phase: f64,
    /// Mean pitch angle α0.
    pub pitch_mean: f64,
    /// Pitch amplitude β.
    pub pitch_amplitude: f64,
    /// Pitch phase φ.
    pub pitch_phase: f64,
    /// Stroke period τ in fluid steps.
    pub period: f64,
    /// Substeps reported per fluid step.
    pub substeps: u32,
}

impl RigidConfig {
    /// The hovering case of docs/method.md §6.1 for chord `chord` and span `span`:
    /// x(t) = (A0/2) cos 2πft with A0 = 2.8 c, α = π/2 + (π/4) sin 2πft, pivot at mid-chord.
    pub fn hovering(spec: &Spec, chord: f64, span: f64, spacing: f64) -> RigidConfig {
        RigidConfig {
            chord,
            span,
            spacing,
            pivot: 0.5,
            x_amplitude: 1.4 * chord,
            x_phase: 0.0,
            z_amplitude: 0.0,
            z_phase: 0.0,
            pitch_mean: PI / 2.0,
            pitch_amplitude: PI / 4.0,
            pitch_phase: 0.0,
            period: spec.actuation.period,
            substeps: spec.run.substeps,
        }
    }

    /// Checks that every number is usable; the message names the field.
    pub fn validate(&self) -> Result<(), SlaveError> {
        let positive = [
            ("chord", self.chord),
            ("span", self.span),
            ("spacing", self.spacing),
            ("period", self.period),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(SlaveError::BadInput(format!(
                    "rigid plate: {name} must be a positive number, got {v}"
                )));
            }
        }
        let finite = [
            ("pivot", self.pivot),
            ("x_amplitude", self.x_amplitude),
            ("x_phase", self.x_phase),
            ("z_amplitude", self.z_amplitude),
            ("z_phase", self.z_phase),
            ("pitch_mean", self.pitch_mean),
            ("pitch_amplitude", self.pitch_amplitude),
            ("pitch_phase", self.pitch_phase),
        ];
        for (name, v) in finite {
            if !v.is_finite() {
                return Err(SlaveError::BadInput(format!(
                    "rigid plate: {name} must be finite, got {v}"
                )));
            }
        }
        if self.substeps == 0 {
            return Err(SlaveError::BadInput(
                "rigid plate: substeps must be at least 1".into(),
            ));
        }
        let cells = (self.chord / self.spacing).round() * (self.span / self.spacing).round();
        if cells > 4.0e6 {
            return Err(SlaveError::BadInput(format!(
                "rigid plate: {cells} grid cells; choose a larger spacing"
            )));
        }
        Ok(())
    }
}

/// How a user chooses the rigid plate: geometry defaults from the spec's swimmer, and either
/// the hovering stroke or explicit amplitudes (the options of `solid slave --model rigid`;
/// serde so a coordinator can store them in checkpoints).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RigidOptions {
    /// Chord (default `swimmer.length`).
    pub chord: Option<f64>,
    /// Span (default the swimmer's leading-edge width).
    pub span: Option<f64>,
    /// Node spacing (default `swimmer.node_spacing`).
    pub spacing: Option<f64>,
    /// Pivot as a fraction of the chord.
    pub pivot: f64,
    /// The hovering stroke of docs/method.md §6.1; the amplitudes below are then ignored.
    pub hovering: bool,
    /// X.
    pub x_amplitude: f64,
    /// φ_x.
    pub x_phase: f64,
    /// Z.
    pub z_amplitude: f64,
    /// φ_z.
    pub z_phase: f64,
    /// α0.
    pub pitch_mean: f64,
    /// β.
    pub pitch_amplitude: f64,
    /// φ.
    pub pitch_phase: f64,
}

impl Default for RigidOptions {
    fn default() -> Self {
        RigidOptions {
            chord: None,
            span: None,
            spacing: None,
            pivot: 0.5,
            hovering: false,
            x_amplitude: 0.0,
            x_phase: 0.0,
            z_amplitude: 0.0,
            z_phase: 0.0,
            pitch_mean: 0.0,
            pitch_amplitude: 0.0,
            pitch_phase: 0.0,
        }
    }
}

impl RigidOptions {
    /// The configuration for `spec`.
    pub fn config(&self, spec: &Spec) -> RigidConfig {
        let chord = self.chord.unwrap_or(spec.swimmer.length);
        let span = self.span.unwrap_or_else(|| spec.swimmer.leading_width());
        let spacing = self.spacing.unwrap_or(spec.swimmer.node_spacing);
        let mut c = RigidConfig::hovering(spec, chord, span, spacing);
        c.pivot = self.pivot;
        if !self.hovering {
            c.x_amplitude = self.x_amplitude;
            c.x_phase = self.x_phase;
            c.z_amplitude = self.z_amplitude;
            c.z_phase = self.z_phase;
            c.pitch_mean = self.pitch_mean;
            c.pitch_amplitude = self.pitch_amplitude;
            c.pitch_phase = self.pitch_phase;
        }
        c
    }
}

/// Pivot displacement, pitch angle and their rates at time t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Pivot displacement (x, z) from its rest position.
    pub offset: [f64; 2],
    /// Pivot velocity (x, z).
    pub velocity: [f64; 2],
    /// Pitch angle α.
    pub angle: f64,
    /// Pitch rate α̇.
    pub rate: f64,
}

impl RigidConfig {
    /// The prescribed motion at time `t` (fluid steps).
    pub fn pose(&self, t: f64) -> Pose {
        let w = 2.0 * PI / self.period;
        let (px, pz) = (w * t + self.x_phase, w * t + self.z_phase);
        let pa = w * t + self.pitch_phase;
        Pose {
            offset: [self.x_amplitude * px.cos(), self.z_amplitude * pz.cos()],
            velocity: [
                -w * self.x_amplitude * px.sin(),
                -w * self.z_amplitude * pz.sin(),
            ],
            angle: self.pitch_mean + self.pitch_amplitude * pa.sin(),
            rate: w * self.pitch_amplitude * pa.cos(),
        }
    }
}

/// The rigid plate behind the slave lifecycle.
#[derive(Debug)]
pub struct RigidSlave {
    config: RigidConfig,
    /// Rest offsets (r_x, r_y) of the nodes from the pivot.
    rest: Vec<[f64; 2]>,
    triangles: Vec<[u32; 3]>,
    steps: u64,
    frame: MovingFrame,
}

/// Bytes of the state blob: the step count and the frame (7 `f64`), little-endian.
const STATE_BYTES: usize = 8 + 7 * 8;

impl RigidSlave {
    /// Builds the plate's grid.
    pub fn new(config: RigidConfig) -> Result<RigidSlave, SlaveError> {
        config.validate()?;
        let nx = ((config.chord / config.spacing).round() as usize).max(1);
        let ny = ((config.span / config.spacing).round() as usize).max(1);
        let (dx, dy) = (config.chord / nx as f64, config.span / ny as f64);
        let xp = config.pivot * config.chord;
        let mut rest = Vec::with_capacity((nx + 1) * (ny + 1));
        for j in 0..=ny {
            for i in 0..=nx {
                rest.push([i as f64 * dx - xp, j as f64 * dy - 0.5 * config.span]);
            }
        }
        let at = |i: usize, j: usize| (i + (nx + 1) * j) as u32;
        let mut triangles = Vec::with_capacity(2 * nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                // Counter-clockwise seen from +z at rest.
                triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        Ok(RigidSlave {
            config,
            rest,
            triangles,
            steps: 0,
            frame: MovingFrame::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &RigidConfig {
        &self.config
    }

    /// Writes the surface state (6 values per node) at time `t` in the grid frame.
    pub fn surface(&self, t: f64, out: &mut [f64]) {
        self.lab_surface(t, out);
        self.frame.apply(t, out);
    }

    /// Writes the surface state at time `t` in the lab frame (the prescribed motion).
    pub fn lab_surface(&self, t: f64, out: &mut [f64]) {
        let p = self.config.pose(t);
        let (s, c) = p.angle.sin_cos();
        let xp = self.config.pivot * self.config.chord;
        for (o, r) in out.chunks_exact_mut(6).zip(&self.rest) {
            o[0] = xp + p.offset[0] + r[0] * c;
            o[1] = r[1];
            o[2] = p.offset[1] + r[0] * s;
            o[3] = p.velocity[0] - p.rate * r[0] * s;
            o[4] = 0.0;
            o[5] = p.velocity[1] + p.rate * r[0] * c;
        }
    }
}

impl Slave for RigidSlave {
    fn role(&self) -> Role {
        Role::Solid
    }

    fn set_up(&mut self, mesh: Option<&SurfaceMesh>) -> Result<SetUpReply, SlaveError> {
        solid_set_up(
            mesh,
            &self.triangles,
            self.rest.len(),
            self.config.substeps,
            |initial| self.surface(0.0, initial),
        )
    }

    fn do_step(&mut self, input: StepInput<'_>, output: &mut StepOutput) -> Result<(), SlaveError> {
        let n = self.rest.len();
        Role::Solid.check_step_lengths(n, &input, output)?;
        check_time(&input, self.steps as f64, "rigid plate")?;
        // Power the actuator delivers against the held hydrodynamic forces, mean over the
        // substeps (eq. 44 with the whole plate prescribed).
        let m = self.config.substeps;
        let mut power = 0.0;
        for k in 1..=m {
            let t = input.time + f64::from(k) / f64::from(m);
            self.lab_surface(t, &mut output.data);
            let p: f64 = input
                .data
                .chunks_exact(3)
                .zip(output.data.chunks_exact(6))
                .map(|(f, s)| f[0] * s[3] + f[1] * s[4] + f[2] * s[5])
                .sum();
            power -= p / f64::from(m);
        }
        let mut drive = [0.0; 3];
        for f in input.data.chunks_exact(3) {
            for (d, v) in drive.iter_mut().zip(f) {
                *d -= v;
            }
        }
        // output.data now holds the lab-frame state at t + 1.
        self.frame.apply(input.time + 1.0, &mut output.data);
        SolidReport {
            substeps: m,
            input_power: power,
            drive_force: drive,
            leading_edge_z: self.config.pose(input.time + 1.0).offset[1],
        }
        .fill(output);
        self.steps += 1;
        Ok(())
    }

    fn get_state(&mut self) -> Result<Vec<u8>, SlaveError> {
        let f = &self.frame;
        let mut out = self.steps.to_le_bytes().to_vec();
        for v in f.velocity.iter().chain(&f.origin).chain([&f.since]) {
            out.extend_from_slice(&v.to_le_bytes());
        }
        Ok(out)
    }

    fn set_state(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        if state.len() != STATE_BYTES {
            return Err(SlaveError::State(format!(
                "a rigid plate state is {STATE_BYTES} bytes (the step count and the frame), got {}",
                state.len()
            )));
        }
        let word = |k: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&state[8 * k..8 * k + 8]);
            b
        };
        let f = |k: usize| f64::from_le_bytes(word(k));
        self.steps = u64::from_le_bytes(word(0));
        self.frame = MovingFrame {
            velocity: [f(1), f(2), f(3)],
            origin: [f(4), f(5), f(6)],
            since: f(7),
        };
        Ok(())
    }

    /// The plate keeps its lab-frame motion; from now on it is reported in the new frame.
    fn shift_frame(&mut self, steps_done: u64, dv: [f64; 3]) -> Result<(), SlaveError> {
        if !dv.iter().all(|v| v.is_finite()) {
            return Err(SlaveError::BadInput(format!(
                "frame shift after step {steps_done}: must be finite, got {dv:?}"
            )));
        }
        self.frame.shift(self.steps as f64, dv);
        Ok(())
    }

    fn terminate(&mut self) -> Result<(), SlaveError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::protocol::diag;

    fn config() -> RigidConfig {
        let spec = Spec::from_overrides(&["actuation.period=400".into()]).unwrap();
        RigidConfig::hovering(&spec, 10.0, 4.0, 1.0)
    }

    /// Velocities are the time derivatives of the positions (central difference, O(h²)).
    #[test]
    fn velocities_are_derivatives_of_positions() {
        let s = RigidSlave::new(config()).unwrap();
        let n = 6 * s.rest.len();
        let (mut a, mut b, mut m) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let (t, h) = (37.3, 1e-3);
        s.surface(t - h, &mut a);
        s.surface(t + h, &mut b);
        s.surface(t, &mut m);
        for k in 0..n / 6 {
            for c in 0..3 {
                let fd = (b[6 * k + c] - a[6 * k + c]) / (2.0 * h);
                assert!((fd - m[6 * k + 3 + c]).abs() < 1e-7, "node {k} axis {c}");
            }
        }
    }

    /// The plate stays rigid (all pairwise distances kept) and the hovering stroke has the
    /// prescribed extent: the pivot moves ±A0/2 = ±1.4 c and the chord is vertical at t = 0.
    #[test]
    fn rigid_motion_and_hovering_kinematics() {
        let mut s = RigidSlave::new(config()).unwrap();
        let mesh = s.set_up(None).unwrap().mesh.unwrap();
        mesh.check().unwrap();
        let n = mesh.node_count();
        let mut later = vec![0.0; 6 * n];
        s.surface(123.0, &mut later);
        let d = |v: &[f64], i: usize, j: usize| {
            (0..3)
                .map(|c| (v[6 * i + c] - v[6 * j + c]).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        for i in (0..n).step_by(7) {
            for j in (0..n).step_by(5) {
                assert!((d(&mesh.initial, i, j) - d(&later, i, j)).abs() < 1e-12);
            }
        }
        let p0 = s.config.pose(0.0);
        assert!((p0.offset[0] - 14.0).abs() < 1e-12);
        assert!((p0.angle - PI / 2.0).abs() < 1e-12);
        let p_half = s.config.pose(200.0);
        assert!((p_half.offset[0] + 14.0).abs() < 1e-9);
        // Chord vertical at t = 0: leading and trailing edge at the same x.
        assert!((mesh.initial[0] - mesh.initial[6 * 10]).abs() < 1e-12);
    }

    /// After a change of frame the plate keeps its lab-frame motion: at the shift its positions
    /// are unchanged, later they lag by V (t − t_shift) and the velocities by V; the power is
    /// the lab-frame one; the frame survives a state round trip.
    #[test]
    fn a_shifted_frame_sees_the_same_lab_motion() {
        let mut a = RigidSlave::new(config()).unwrap();
        let mut b = RigidSlave::new(config()).unwrap();
        let n = a.set_up(None).unwrap().mesh.unwrap().node_count();
        b.set_up(None).unwrap();
        let f: Vec<f64> = (0..n).flat_map(|_| [0.3, 0.0, -0.1]).collect();
        let (mut oa, mut ob) = (StepOutput::zeros(6 * n), StepOutput::zeros(6 * n));
        let dv = [-0.02, 0.0, 0.005];
        for step in 0..60u64 {
            if step == 20 {
                let before = ob.data.clone();
                b.shift_frame(step, dv).unwrap();
                let mut now = vec![0.0; 6 * n];
                b.surface(20.0, &mut now);
                for k in 0..n {
                    assert_eq!(&now[6 * k..6 * k + 3], &before[6 * k..6 * k + 3]);
                }
            }
            if step == 40 {
                let blob = b.get_state().unwrap();
                b = RigidSlave::new(config()).unwrap();
                b.set_up(None).unwrap();
                b.set_state(&blob).unwrap();
            }
            let input = StepInput {
                step,
                time: step as f64,
                data: &f,
            };
            a.do_step(input, &mut oa).unwrap();
            b.do_step(input, &mut ob).unwrap();
        }
        let dt = 60.0 - 20.0;
        for k in 0..n {
            for (c, d) in dv.iter().enumerate() {
                let lag = oa.data[6 * k + c] - ob.data[6 * k + c];
                assert!((lag - d * dt).abs() < 1e-12, "node {k} axis {c}: {lag}");
                let dvel = oa.data[6 * k + 3 + c] - ob.data[6 * k + 3 + c];
                assert!((dvel - d).abs() < 1e-15);
            }
        }
        assert_eq!(
            oa.diagnostics[diag::SOLID_INPUT_POWER],
            ob.diagnostics[diag::SOLID_INPUT_POWER]
        );
    }

    /// A uniform force opposing the motion costs positive power; the state round-trips.
    #[test]
    fn power_and_state() {
        let mut s = RigidSlave::new(config()).unwrap();
        let mesh = s.set_up(None).unwrap().mesh.unwrap();
        let n = mesh.node_count();
        let mut out = StepOutput::zeros(6 * n);
        // At t ≈ 100 the pivot moves in −x at full speed; push back in +x.
        for step in 0..100u64 {
            let f = vec![0.0; 3 * n];
            s.do_step(
                StepInput {
                    step,
                    time: step as f64,
                    data: &f,
                },
                &mut out,
            )
            .unwrap();
        }
        let f: Vec<f64> = (0..n).flat_map(|_| [1.0, 0.0, 0.0]).collect();
        s.do_step(
            StepInput {
                step: 100,
                time: 100.0,
                data: &f,
            },
            &mut out,
        )
        .unwrap();
        assert!(out.diagnostics[diag::SOLID_INPUT_POWER] > 0.0);
        assert_eq!(out.substeps, 8);
        let state = s.get_state().unwrap();
        let mut t = RigidSlave::new(config()).unwrap();
        t.set_state(&state).unwrap();
        assert_eq!(t.steps, 101);
        assert_eq!(state.len(), STATE_BYTES);
        assert!(t.set_state(&[1, 2]).is_err());
        let mut bad = config();
        bad.chord = -1.0;
        assert!(RigidSlave::new(bad)
            .unwrap_err()
            .to_string()
            .contains("chord"));
    }
}
