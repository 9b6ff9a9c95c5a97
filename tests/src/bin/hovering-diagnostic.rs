//! The hovering case driven in one process, the rigid plate's prescribed motion straight into
//! the fluid solver (the same spec, mesh and motion as `coordinator run` with
//! `solid slave --model rigid --hovering`), recording per step the force next to the boundary
//! changes: nodes refilled, links created and destroyed (issue 14's diagnostic).
//!
//! `hovering-diagnostic CHORD BOX_CELLS PERIODS OUT.csv [--set KEY=VALUE]...`
//!
//! Prints the means of C_L and C_D over t/T = 1–4, their residual RMS about a centred running
//! mean over T/10, and the RMS step-to-step change of C_L on steps with and without a refill.
use fluid::FluidSolver;
use shared::slave::Slave;
use solid::rigid::{RigidConfig, RigidSlave};
use std::io::Write;
use system_tests::hovering::{residuals, window_mean, Hovering, SPAN};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 5 {
        eprintln!("usage: hovering-diagnostic CHORD BOX_CELLS PERIODS OUT.csv [--set K=V]...");
        std::process::exit(shared::exit::Exit::BadInput.code());
    }
    let h = Hovering {
        chord: a[1].parse().expect("CHORD"),
        box_cells: a[2].parse().expect("BOX_CELLS"),
        periods: a[3].parse().expect("PERIODS"),
    };
    let mut sets = h.sets();
    let mut k = 5;
    while k + 1 < a.len() && a[k] == "--set" {
        sets.push(a[k + 1].clone());
        k += 2;
    }
    let spec = shared::Spec::from_overrides(&sets).expect("spec");
    let config = RigidConfig::hovering(&spec, h.chord as f64, (SPAN + 2) as f64, 1.0);
    let mut plate = RigidSlave::new(config).expect("plate");
    let mesh = plate.set_up(None).expect("mesh").mesh.expect("mesh");
    let n = mesh.initial.len() / 6;
    let mut fluid = FluidSolver::from_spec(&spec, &mesh.triangles, n).expect("fluid");
    let place = spec.fluid.standalone_position();
    let (mut pos, mut vel) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
    let mut state = vec![0.0; 6 * n];
    let steps = (h.periods * h.period()).round() as u64;
    let mut out = std::io::BufWriter::new(std::fs::File::create(&a[4]).expect("OUT.csv"));
    writeln!(out, "step,t_over_T,force_x,force_z,c_l,c_d,refilled,created,destroyed,refill_fx,refill_fz,created_fx,created_fz").unwrap();
    let mut rows = Vec::with_capacity(steps as usize);
    for step in 0..steps {
        // Fluid step n sees the plate at t = n, as in the coupled run.
        plate.lab_surface(step as f64, &mut state);
        for (k, s) in state.chunks_exact(6).enumerate() {
            pos[k] = [s[0] + place[0], s[1] + place[1], s[2] + place[2]];
            vel[k] = [s[3], s[4], s[5]];
        }
        let f = fluid.step(&pos, &vel).expect("fluid step");
        let (fx, fz) = f.iter().fold((0.0, 0.0), |(x, z), v| (x + v[0], z + v[2]));
        let (refilled, created, destroyed) = fluid.last_boundary_changes();
        let [r, n] = fluid.last_force_parts();
        let c = h.coefficient(step as f64 + 0.5, fx, fz);
        writeln!(
            out,
            "{step},{},{fx},{fz},{},{},{refilled},{created},{destroyed},{},{},{},{}",
            c[0], c[1], c[2], r[0], r[2], n[0], n[2]
        )
        .unwrap();
        rows.push((c, refilled));
    }
    let lift: Vec<[f64; 2]> = rows.iter().map(|(c, _)| [c[0], c[1]]).collect();
    let drag: Vec<[f64; 2]> = rows.iter().map(|(c, _)| [c[0], c[2]]).collect();
    let all: Vec<[f64; 3]> = rows.iter().map(|(c, _)| *c).collect();
    let [rl, rd] = residuals(&all);
    println!(
        "mean C_L {:.4} C_D {:.4} (t/T 1–4); residual RMS C_L {rl:.4} C_D {rd:.4}",
        window_mean(&lift, 1.0, 4.0),
        window_mean(&drag, 1.0, 4.0),
    );
    // Step-to-step change of C_L split by whether the step refilled nodes.
    let (mut with, mut without) = ((0.0, 0usize), (0.0, 0usize));
    for w in rows.windows(2) {
        if w[1].0[0] < 1.0 {
            continue;
        }
        let d = (w[1].0[1] - w[0].0[1]).powi(2);
        let bin = if w[1].1 > 0 { &mut with } else { &mut without };
        bin.0 += d;
        bin.1 += 1;
    }
    let rms = |b: (f64, usize)| (b.0 / b.1.max(1) as f64).sqrt();
    println!(
        "RMS ΔC_L per step: {:.4} on {} steps with refills, {:.4} on {} without",
        rms(with),
        with.1,
        rms(without),
        without.1
    );
}
