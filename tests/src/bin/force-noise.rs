//! Force noise of finished coupled runs (issue 14's measure), from their `timeseries.csv`.
//!
//! `force-noise CASE_DIR [CASE_DIR ...] [--periods A B]` (default periods 6 to 10): for
//! `force_x`, `force_z` and `drive_force_z` over t/T ∈ [A, B], the RMS of the residual about a
//! centred running mean over T/10 and over T/50 ([`residual_rms`]), as a fraction of the
//! force's amplitude (half its peak-to-peak over the same periods). One markdown row per run;
//! docs/method.md, "Immersed boundary", has the measurements.
use std::path::Path;
use system_tests::hovering::{residual_rms, timeseries_columns};

const COLUMNS: [&str; 3] = ["force_x", "force_z", "drive_force_z"];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(rows) => {
            let head: Vec<String> = COLUMNS.iter().map(|c| format!("{c} T/10, T/50")).collect();
            println!("case | {}", head.join(" | "));
            for r in rows {
                println!("{r}");
            }
        }
        Err(e) => {
            eprintln!("force-noise: {e}");
            eprintln!("usage: force-noise CASE_DIR [CASE_DIR ...] [--periods A B]");
            std::process::exit(shared::exit::Exit::BadInput.code());
        }
    }
}

fn run(args: &[String]) -> Result<Vec<String>, String> {
    let (mut cases, mut periods) = (Vec::new(), [6.0, 10.0]);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "--periods" {
            for p in &mut periods {
                let v = it.next().ok_or("--periods needs two numbers")?;
                *p = v.parse().map_err(|e| format!("--periods: {v:?}: {e}"))?;
            }
            if periods[0].partial_cmp(&periods[1]) != Some(std::cmp::Ordering::Less) {
                return Err(format!(
                    "--periods: {} is not before {}",
                    periods[0], periods[1]
                ));
            }
        } else {
            cases.push(a.as_str());
        }
    }
    if cases.is_empty() {
        return Err("no case directory given".into());
    }
    cases.iter().map(|c| row(Path::new(c), periods)).collect()
}

/// The markdown row of one run.
fn row(dir: &Path, [a, b]: [f64; 2]) -> Result<String, String> {
    let mut names = vec!["t_over_T"];
    names.extend(COLUMNS);
    let rows = timeseries_columns(dir, &names)?;
    let end = rows.last().map_or(0.0, |r| r[0]);
    if end < b - 0.1 {
        return Err(format!(
            "{}: its timeseries ends at t/T = {end:.2}, before {b}",
            dir.display()
        ));
    }
    let mut cells = Vec::new();
    for k in 1..names.len() {
        let series: Vec<[f64; 2]> = rows.iter().map(|r| [r[0], r[k]]).collect();
        let inside = series.iter().filter(|s| s[0] >= a && s[0] <= b);
        let (lo, hi) = inside.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            (lo.min(s[1]), hi.max(s[1]))
        });
        let amplitude = 0.5 * (hi - lo);
        let [n10, n50] = [0.1, 0.02].map(|w| residual_rms(&series, a, b, w) / amplitude);
        cells.push(format!("{:.2} %, {:.2} %", 100.0 * n10, 100.0 * n50));
    }
    Ok(format!("{} | {}", dir.display(), cells.join(" | ")))
}
