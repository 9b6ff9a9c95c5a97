//! A Rust program that embeds the coordinator with a structural model of its own: a rigid plate
//! on a spring and dashpot whose base plunges z_b = A0 cos ωt (ω = 2π / `actuation.period`),
//! so the plate's heave z answers both the drive and the fluid,
//! m z̈ = k (z_b − z) + c (ż_b − ż) + F_z, with F_z the total hydrodynamic force. The fluid is
//! the project's lattice Boltzmann solver (`coordinator::solvers::fluid_factory`); both run
//! in threads of this process through `coordinator::app::execute_in_process`, which records,
//! checkpoints and publishes the output directory as `coordinator run` does.
//!
//! `embed-spring-plate --out DIR [--set key=value ...]` (the `system-tests` crate's binary;
//! the test `embedded_structural_model_runs` in tests/tests/coupled.rs runs it) writes DIR with
//! `timeseries.csv`, `recording.mcap` and `summary.json`.

use coordinator::app::{execute_in_process, Outcome, RunRequest};
use coordinator::launch::{LaunchPlan, Slaves};
use shared::protocol::{diag, DIAGNOSTIC_SLOTS};
use shared::slave::{Role, SetUpReply, Slave, SlaveError, StepInput, StepOutput, SurfaceMesh};
use shared::Spec;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// A small case (periodic 48 × 32 × 32 box, float64, a quarter period): `--set` goes after it.
const CASE: &[&str] = &[
    "fluid.levels=1",
    "fluid.fine_cells=[48, 32, 32]",
    "fluid.coarse_cells=[48, 32, 32]",
    "fluid.fine_offset=[0.0, 0.0, 0.0]",
    "fluid.precision=\"f64\"",
    "fluid.viscosity=0.02",
    "fluid.free_stream=[0.0, 0.0, 0.0]",
    "fluid.standalone.position=[16.0, 16.0, 16.0]",
    "swimmer.length=12.0",
    "swimmer.node_spacing=1.5",
    "actuation.period=400.0",
    "actuation.amplitude=1.2",
    // The mount holds the plate in x: the coordinator keeps the grid frame (no shift_frame).
    "actuation.leading_edge=\"held\"",
    "run.periods=0.25",
    "run.output_interval=10",
];

/// The spring-mounted plate. Lengths and times in fine lattice units, fluid density 1.
struct SpringPlate {
    rest: Vec<[f64; 2]>,
    triangles: Vec<[u32; 3]>,
    amplitude: f64,
    omega: f64,
    mass: f64,
    stiffness: f64,
    damping: f64,
    substeps: u32,
    /// Heave and heave velocity at `steps` fluid steps.
    z: f64,
    w: f64,
    steps: u64,
}

impl SpringPlate {
    fn new(spec: &Spec) -> Result<SpringPlate, SlaveError> {
        let (length, spacing) = (spec.swimmer.length, spec.swimmer.node_spacing);
        let width = length / spec.swimmer.aspect_ratio;
        let nx = (length / spacing).round() as usize + 1;
        let ny = (width / spacing).round() as usize + 1;
        if nx < 2 || ny < 2 {
            return Err(SlaveError::BadInput(format!(
                "a plate of {length} × {width} at spacing {spacing} has fewer than 2 × 2 nodes"
            )));
        }
        let rest = (0..ny)
            .flat_map(|j| (0..nx).map(move |i| (i, j)))
            .map(|(i, j)| {
                [
                    i as f64 * length / (nx - 1) as f64,
                    j as f64 * width / (ny - 1) as f64 - width / 2.0,
                ]
            })
            .collect();
        let mut triangles = Vec::new();
        let n = nx as u32;
        for j in 0..ny as u32 - 1 {
            for i in 0..n - 1 {
                let a = j * n + i;
                triangles.extend([[a, a + 1, a + n + 1], [a, a + n + 1, a + n]]);
            }
        }
        let omega = 2.0 * std::f64::consts::PI / spec.actuation.period;
        // Ten times the added mass of the fluid a heaving plate carries (ρ π w²/4 per unit
        // chord): the coupling is explicit (forces held over a step), and a plate lighter than
        // its added mass makes it unstable.
        let mass = 10.0 * std::f64::consts::FRAC_PI_4 * width * width * length;
        // Natural frequency twice the drive's, 20 % of critical damping.
        let natural = 2.0 * omega;
        Ok(SpringPlate {
            rest,
            triangles,
            amplitude: spec.actuation.amplitude,
            omega,
            mass,
            stiffness: mass * natural * natural,
            damping: 2.0 * 0.2 * mass * natural,
            substeps: spec.run.substeps,
            z: spec.actuation.amplitude,
            w: 0.0,
            steps: 0,
        })
    }

    fn surface(&self, out: &mut [f64]) {
        for (o, r) in out.chunks_exact_mut(6).zip(&self.rest) {
            o.copy_from_slice(&[r[0], r[1], self.z, 0.0, 0.0, self.w]);
        }
    }
}

impl Slave for SpringPlate {
    fn role(&self) -> Role {
        Role::Solid
    }

    fn set_up(&mut self, mesh: Option<&SurfaceMesh>) -> Result<SetUpReply, SlaveError> {
        if mesh.is_some() {
            return Err(SlaveError::BadSetUp("the solid defines the mesh".into()));
        }
        let mut initial = vec![0.0; 6 * self.rest.len()];
        self.surface(&mut initial);
        Ok(SetUpReply {
            mesh: Some(SurfaceMesh {
                triangles: self.triangles.clone(),
                initial,
            }),
            substeps: self.substeps,
        })
    }

    /// Semi-implicit Euler over the substeps, the fluid force held through the step.
    fn do_step(&mut self, input: StepInput<'_>, output: &mut StepOutput) -> Result<(), SlaveError> {
        Role::Solid.check_step_lengths(self.rest.len(), &input, output)?;
        let fz: f64 = input.data.chunks_exact(3).map(|f| f[2]).sum();
        let dt = 1.0 / f64::from(self.substeps);
        let mut power = 0.0;
        for k in 0..self.substeps {
            let t = input.time + f64::from(k) * dt;
            let (s, c) = (self.omega * t).sin_cos();
            let (zb, wb) = (self.amplitude * c, -self.amplitude * self.omega * s);
            let spring = self.stiffness * (zb - self.z) + self.damping * (wb - self.w);
            self.w += dt * (spring + fz) / self.mass;
            self.z += dt * self.w;
            // What the base delivers to the plate through the mount, mean over the substeps.
            power += spring * wb * dt;
        }
        if !(self.z.is_finite() && self.w.is_finite()) {
            return Err(SlaveError::Numerical {
                step: input.step,
                message: format!("the heave left the finite numbers (z = {})", self.z),
            });
        }
        self.surface(&mut output.data);
        output.substeps = self.substeps;
        output.diagnostics = [0.0; DIAGNOSTIC_SLOTS];
        output.diagnostics[diag::SOLID_INPUT_POWER] = power;
        output.diagnostics[diag::SOLID_LEADING_EDGE_DISPLACEMENT] = self.z;
        self.steps += 1;
        Ok(())
    }

    /// z, ż and the step count, little-endian: what a checkpoint needs to continue bit for bit.
    fn get_state(&mut self) -> Result<Vec<u8>, SlaveError> {
        let mut out = self.z.to_le_bytes().to_vec();
        out.extend(self.w.to_le_bytes());
        out.extend(self.steps.to_le_bytes());
        Ok(out)
    }

    fn set_state(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        let word = |k: usize| -> Result<[u8; 8], SlaveError> {
            state
                .get(8 * k..8 * k + 8)
                .filter(|_| state.len() == 24)
                .map(|w| w.try_into().expect("8 bytes"))
                .ok_or_else(|| SlaveError::State(format!("expected 24 bytes, got {}", state.len())))
        };
        self.z = f64::from_le_bytes(word(0)?);
        self.w = f64::from_le_bytes(word(1)?);
        self.steps = u64::from_le_bytes(word(2)?);
        Ok(())
    }

    fn terminate(&mut self) -> Result<(), SlaveError> {
        Ok(())
    }
}

fn main() {
    let mut out = None;
    let mut sets: Vec<String> = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match (a.as_str(), args.next()) {
            ("--out", Some(v)) => out = Some(PathBuf::from(v)),
            ("--set", Some(v)) => sets.push(v),
            _ => fail(&format!(
                "usage: embed-spring-plate --out DIR [--set key=value ...] (at {a:?})"
            )),
        }
    }
    let out = out.unwrap_or_else(|| fail("--out DIR is required"));
    let (spec, settings) =
        coordinator::settings::load(None, CASE, &sets).unwrap_or_else(|e| fail(&e.to_string()));
    let request = RunRequest {
        spec,
        settings,
        out,
        plan: LaunchPlan {
            // Names for the summary and checkpoints; this program builds the models itself.
            slaves: Slaves::InProcess {
                fluid: "fluid::slave::FluidSlave (lattice Boltzmann)".into(),
                solid: "SpringPlate (coordinator/examples/rust/embed_spring_plate.rs)".into(),
            },
            timeout_s: 120.0,
            checkpoint_every: None,
        },
        run_id: format!("embed-{}", std::process::id()),
        resume: None,
        quiet: true,
    };
    let stop = AtomicBool::new(false);
    let outcome = execute_in_process(
        &request,
        coordinator::solvers::fluid_factory(None),
        Box::new(SpringPlate::new),
        &stop,
    );
    match outcome {
        Ok(Outcome::Finished { dir, summary }) => {
            println!("{} steps written to {}", summary["steps"], dir.display())
        }
        Ok(Outcome::Interrupted { checkpoint, step }) => {
            println!("stopped after step {step}: {}", checkpoint.display())
        }
        Err(e) => {
            eprintln!("embed-spring-plate: {e}");
            std::process::exit(shared::exit::Classified::exit(&e).code());
        }
    }
}

fn fail(msg: &str) -> ! {
    eprintln!("embed-spring-plate: {msg}");
    std::process::exit(shared::exit::Exit::BadInput.code());
}
