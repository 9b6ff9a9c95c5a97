//! The hovering case driven in one process ([`Hovering::run_in_process`]), recording per step
//! the force next to the boundary changes: nodes refilled, links created and destroyed
//! (issue 14's diagnostic).
//!
//! `hovering-diagnostic CHORD BOX_CELLS PERIODS OUT.csv [--set KEY=VALUE]...`
//!
//! Prints the means of C_L and C_D over t/T = 1–4, their residual RMS about a centred running
//! mean over T/10 and over T/50, and the RMS step-to-step change of C_L on steps with and
//! without a refill.
use std::io::Write;
use system_tests::hovering::{residuals, residuals_over, window_mean, Hovering};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let usage = || -> ! {
        eprintln!("usage: hovering-diagnostic CHORD BOX_CELLS PERIODS OUT.csv [--set K=V]...");
        std::process::exit(shared::exit::Exit::BadInput.code());
    };
    if a.len() < 5 {
        usage();
    }
    let (Ok(chord), Ok(box_cells), Ok(periods)) = (a[1].parse(), a[2].parse(), a[3].parse()) else {
        usage();
    };
    let h = Hovering {
        chord,
        box_cells,
        periods,
    };
    let mut sets = Vec::new();
    let mut k = 5;
    while k < a.len() {
        if a[k] != "--set" || k + 1 >= a.len() {
            usage();
        }
        sets.push(a[k + 1].clone());
        k += 2;
    }
    let rows = h.run_in_process(&sets).unwrap_or_else(|e| {
        eprintln!("hovering-diagnostic: {e}");
        std::process::exit(shared::exit::Exit::BadInput.code());
    });
    let write = || -> std::io::Result<()> {
        let mut out = std::io::BufWriter::new(std::fs::File::create(&a[4])?);
        writeln!(out, "step,t_over_T,force_x,force_z,c_l,c_d,refilled,created,destroyed,refill_fx,refill_fz,created_fx,created_fz")?;
        for (step, r) in rows.iter().enumerate() {
            let (c, (n, cr, de), [p, q]) = (r.coefficients, r.changes, r.parts);
            writeln!(
                out,
                "{step},{},{},{},{},{},{n},{cr},{de},{},{},{},{}",
                c[0], r.force[0], r.force[1], c[1], c[2], p[0], p[2], q[0], q[2]
            )?;
        }
        out.flush()
    };
    if let Err(e) = write() {
        eprintln!("hovering-diagnostic: {}: {e}", a[4]);
        std::process::exit(shared::exit::Exit::BadInput.code());
    }
    let all: Vec<[f64; 3]> = rows.iter().map(|r| r.coefficients).collect();
    let lift: Vec<[f64; 2]> = all.iter().map(|c| [c[0], c[1]]).collect();
    let drag: Vec<[f64; 2]> = all.iter().map(|c| [c[0], c[2]]).collect();
    let [rl, rd] = residuals(&all);
    let [sl, sd] = residuals_over(&all, 0.02);
    println!(
        "mean C_L {:.4} C_D {:.4} (t/T 1–4); residual RMS C_L {rl:.4} C_D {rd:.4} (T/10), {sl:.4} {sd:.4} (T/50)",
        window_mean(&lift, 1.0, 4.0),
        window_mean(&drag, 1.0, 4.0),
    );
    // Step-to-step change of C_L split by whether the step refilled nodes.
    let (mut with, mut without) = ((0.0, 0usize), (0.0, 0usize));
    for w in rows.windows(2) {
        if w[1].coefficients[0] < 1.0 {
            continue;
        }
        let d = (w[1].coefficients[1] - w[0].coefficients[1]).powi(2);
        let bin = if w[1].changes.0 > 0 {
            &mut with
        } else {
            &mut without
        };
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
