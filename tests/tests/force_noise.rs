//! The `force-noise` tool against a history whose noise is known: a unit sine stroke plus a
//! ±ε alternation from step to step, 250 samples per period. A centred window of width w
//! holds n = 2m + 1 samples (m = ⌊125 w⌋; no sample sits on its edge), over which the
//! alternation averages to ±ε/n, leaving ε(1 − 1/n), and the sine to sin · D with
//! D = (1/n) Σ_{|j|≤m} cos(2πj/250), leaving RMS (1 − D)/√2. The two add in quadrature (their
//! product alternates in sign and averages out); the amplitude, half the peak-to-peak, is 1 + ε.
use std::f64::consts::PI;
use std::process::Command;

#[test]
fn force_noise_measures_a_known_noise() {
    let dir = tempfile::tempdir().unwrap();
    let (eps, per_period) = (0.05, 250);
    let mut csv = String::from("step,t_over_T,force_x,force_z,drive_force_z\n");
    // Past the measured periods (6–10), so no window is cut short by the end of the run.
    for k in 0..=11 * per_period {
        let t = k as f64 / per_period as f64;
        let noise = if k % 2 == 0 { eps } else { -eps };
        let f = (2.0 * PI * t).sin() + noise;
        csv.push_str(&format!("{k},{t},{f},{f},{f}\n"));
    }
    std::fs::write(dir.path().join("timeseries.csv"), csv).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_force-noise"))
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8(out.stdout).unwrap();
    let row = text.lines().nth(1).unwrap();
    let values: Vec<f64> = row
        .split(['|', ','])
        .skip(1)
        .map(|s| s.trim().trim_end_matches('%').trim().parse().unwrap())
        .collect();
    assert_eq!(values.len(), 6, "{row}");
    for (k, w) in [0.1f64, 0.02].iter().enumerate() {
        let m = (w * per_period as f64 / 2.0).floor() as i32;
        let n = f64::from(2 * m + 1);
        let d = (-m..=m)
            .map(|j| (2.0 * PI * f64::from(j) / per_period as f64).cos())
            .sum::<f64>()
            / n;
        let (alternation, stroke) = (eps * (1.0 - 1.0 / n), (1.0 - d) / 2f64.sqrt());
        let want = 100.0 * alternation.hypot(stroke) / (1.0 + eps);
        for col in 0..3 {
            let got = values[2 * col + k];
            // Printed to 0.01 %; the cross term and the sampled peaks move it by less.
            assert!(
                (got - want).abs() < 0.02,
                "window {w}: {got} % against {want:.3} %"
            );
        }
    }
    // A run that ends before the periods asked for is refused, naming where it ends.
    let short = Command::new(env!("CARGO_BIN_EXE_force-noise"))
        .args([dir.path().to_str().unwrap(), "--periods", "6", "12"])
        .output()
        .unwrap();
    assert_eq!(short.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&short.stderr).contains("timeseries ends at t/T = 11.00"));
}
