//! `summary.json`: the resolved spec, the code version, how the run went (steps, transport,
//! timing per side) and the per-period swimmer measures that follow from the recorded time
//! series alone (docs/method.md §5): U/U0, P/P0, economy, trailing-edge and centroid amplitudes
//! over A0, mean force over F0, the phase lag of the trailing-edge deflection behind the
//! leading edge, the Strouhal numbers and the driving-force amplitude; plus their mean over
//! the steady periods (from the first period after which U changes by less than 1 % per
//! period, or the last `coordinator.steady_periods`).
//!
//! Scales (docs/method.md §1): U0 = L / τ, P0 = ½ ρ U0³ w L, F0 = ½ ρ U0² w L, ρ = 1.

use super::Recorder;
use crate::master::Timing;
use crate::settings::CoordinatorSpec;
use crate::swimmer::col;
use serde::Serialize;
use shared::Spec;

/// Measures of one stroke period.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PeriodMeasures {
    /// 0-based index of the period.
    pub period: usize,
    /// Swimming speed relative to the far field, −(Δx_cm/τ − ū_far), over U0.
    #[serde(rename = "U_over_U0")]
    pub u_over_u0: f64,
    /// Mean input power over P0.
    #[serde(rename = "P_over_P0")]
    pub p_over_p0: f64,
    /// (U/U0) / (P/P0).
    pub economy: f64,
    /// Half the peak-to-peak z excursion of the trailing edge over A0.
    #[serde(rename = "te_amplitude_over_A0")]
    pub te_amplitude_over_a0: f64,
    /// Half the peak-to-peak z excursion of the centroid over A0.
    #[serde(rename = "cm_amplitude_over_A0")]
    pub cm_amplitude_over_a0: f64,
    /// Mean hydrodynamic force on the plate (x, y, z) over F0.
    #[serde(rename = "mean_force_over_F0")]
    pub mean_force_over_f0: [f64; 3],
    /// Phase lag Δθ/π of the deflection d(t) = z_te(t) − z_le(t) behind the leading-edge
    /// motion z_le(t), from their first Fourier coefficients at ω over the period; in
    /// (−½, 3/2], so ½ marks the natural frequency (docs/method.md §5).
    pub phase_lag_over_pi: f64,
    /// St_l = 2 f A0 / U.
    pub st_leading: f64,
    /// St_t = 2 f δ_t / U with δ_t the trailing-edge amplitude.
    pub st_trailing: f64,
    /// Half the peak-to-peak driving force (z) on the leading edge over F0.
    #[serde(rename = "drive_force_amplitude_over_F0")]
    pub drive_force_amplitude_over_f0: f64,
    /// Half the peak-to-peak trailing-edge angle α_t, radians.
    pub te_angle: f64,
    /// α_r = arctan(ω A0 / U), radians (the angle of the leading edge's relative velocity).
    pub relative_angle: f64,
    /// Mean hydrodynamic moment about the centroid (x, y, z), lattice units.
    pub mean_moment: [f64; 3],
    /// Mean moment over F0 L.
    #[serde(rename = "mean_moment_over_F0L")]
    pub mean_moment_over_f0l: [f64; 3],
    /// Mean velocity V_x of the grid frame relative to the lab frame over U0 (0 unless the
    /// coordinator follows the swimmer; then ≈ −U/U0 plus the far field's drift).
    #[serde(rename = "frame_velocity_over_U0")]
    pub frame_velocity_over_u0: f64,
}

impl PeriodMeasures {
    /// The scalar measures in one fixed order, vectors split into `_x`, `_y`, `_z`: the
    /// columns of `periods.csv` after `period` and the quantities of a study's `results.csv`.
    pub const NAMES: [&'static str; 21] = [
        "U_over_U0",
        "P_over_P0",
        "economy",
        "te_amplitude_over_A0",
        "cm_amplitude_over_A0",
        "mean_force_over_F0_x",
        "mean_force_over_F0_y",
        "mean_force_over_F0_z",
        "phase_lag_over_pi",
        "st_leading",
        "st_trailing",
        "drive_force_amplitude_over_F0",
        "te_angle",
        "relative_angle",
        "mean_moment_x",
        "mean_moment_y",
        "mean_moment_z",
        "mean_moment_over_F0L_x",
        "mean_moment_over_F0L_y",
        "mean_moment_over_F0L_z",
        "frame_velocity_over_U0",
    ];

    /// The values of [`Self::NAMES`], in that order.
    pub fn values(&self) -> [f64; 21] {
        let [fx, fy, fz] = self.mean_force_over_f0;
        let [mx, my, mz] = self.mean_moment;
        let [nx, ny, nz] = self.mean_moment_over_f0l;
        [
            self.u_over_u0,
            self.p_over_p0,
            self.economy,
            self.te_amplitude_over_a0,
            self.cm_amplitude_over_a0,
            fx,
            fy,
            fz,
            self.phase_lag_over_pi,
            self.st_leading,
            self.st_trailing,
            self.drive_force_amplitude_over_f0,
            self.te_angle,
            self.relative_angle,
            mx,
            my,
            mz,
            nx,
            ny,
            nz,
            self.frame_velocity_over_u0,
        ]
    }

    /// The inverse of [`Self::values`] (for means over periods).
    fn from_values(period: usize, v: [f64; 21]) -> PeriodMeasures {
        PeriodMeasures {
            period,
            u_over_u0: v[0],
            p_over_p0: v[1],
            economy: v[2],
            te_amplitude_over_a0: v[3],
            cm_amplitude_over_a0: v[4],
            mean_force_over_f0: [v[5], v[6], v[7]],
            phase_lag_over_pi: v[8],
            st_leading: v[9],
            st_trailing: v[10],
            drive_force_amplitude_over_f0: v[11],
            te_angle: v[12],
            relative_angle: v[13],
            mean_moment: [v[14], v[15], v[16]],
            mean_moment_over_f0l: [v[17], v[18], v[19]],
            frame_velocity_over_u0: v[20],
        }
    }
}

/// Phase θ of a signal x(t) ≈ X cos(ωt − θ) sampled at `t`, from its first Fourier
/// coefficient Σ x e^{−iωt} = (N X / 2) e^{−iθ}.
fn phase(samples: impl Iterator<Item = (f64, f64)>, omega: f64) -> f64 {
    let (mut re, mut im) = (0.0, 0.0);
    for (t, x) in samples {
        re += x * (omega * t).cos();
        im -= x * (omega * t).sin();
    }
    -im.atan2(re)
}

/// Wraps an angle into (−π/2, 3π/2].
fn wrap_lag(mut a: f64) -> f64 {
    use std::f64::consts::PI;
    while a > 1.5 * PI {
        a -= 2.0 * PI;
    }
    while a <= -0.5 * PI {
        a += 2.0 * PI;
    }
    a
}

/// Splits the rows into whole periods and measures each.
pub fn per_period(rec: &Recorder, spec: &Spec) -> Vec<PeriodMeasures> {
    let steps = period_steps(spec);
    (0..rec.rows.len() / steps)
        .map(|k| measure_period(rec, spec, k))
        .collect()
}

/// Fluid steps per stroke period, as the summary splits the rows: τ rounded, at least 1.
pub fn period_steps(spec: &Spec) -> usize {
    spec.actuation.period.round().max(1.0) as usize
}

/// The measures of whole period `k` (0-based); `rec` must hold its rows.
pub fn measure_period(rec: &Recorder, spec: &Spec, k: usize) -> PeriodMeasures {
    let tau = spec.actuation.period;
    let l = spec.swimmer.length;
    let w = spec.swimmer.leading_width();
    let u0 = l / tau;
    let p0 = 0.5 * u0.powi(3) * w * l;
    let f0 = 0.5 * u0 * u0 * w * l;
    let a0 = spec.actuation.amplitude;
    let steps = period_steps(spec);
    let rows = &rec.rows[k * steps..(k + 1) * steps];
    let n = rows.len() as f64;
    let mean = |c: usize| rows.iter().map(|r| r.values[c]).sum::<f64>() / n;
    let half_range = |c: usize| {
        let (lo, hi) = rows
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
                (lo.min(r.values[c]), hi.max(r.values[c]))
            });
        0.5 * (hi - lo)
    };
    // Centroid x before the period: the last row of the previous one, or the start.
    let x_start = if k == 0 {
        rows[0].values[8]
    } else {
        rec.rows[k * steps - 1].values[8]
    };
    let x_end = rows[rows.len() - 1].values[8];
    let u = -((x_end - x_start) / tau - mean(19));
    let p = mean(14);
    let a = |v: f64| if a0 > 0.0 { v / a0 } else { f64::NAN };
    let omega = 2.0 * std::f64::consts::PI / tau;
    let lead = phase(rows.iter().map(|r| (r.values[0], r.values[4])), omega);
    let deflection = phase(
        rows.iter()
            .map(|r| (r.values[0], r.values[7] - r.values[4])),
        omega,
    );
    let lag = wrap_lag(deflection - lead) / std::f64::consts::PI;
    let freq = 1.0 / tau;
    let delta_t = half_range(7);
    PeriodMeasures {
        period: k,
        u_over_u0: u / u0,
        p_over_p0: p / p0,
        economy: (u / u0) / (p / p0),
        te_amplitude_over_a0: a(half_range(7)),
        cm_amplitude_over_a0: a(half_range(10)),
        mean_force_over_f0: [mean(11) / f0, mean(12) / f0, mean(13) / f0],
        phase_lag_over_pi: lag,
        st_leading: 2.0 * freq * a0 / u,
        st_trailing: 2.0 * freq * delta_t / u,
        drive_force_amplitude_over_f0: half_range(15) / f0,
        te_angle: half_range(col::TE_ANGLE),
        relative_angle: (omega * a0 / u).atan(),
        mean_moment: [0, 1, 2].map(|c| mean(col::MOMENT_X + c)),
        mean_moment_over_f0l: [0, 1, 2].map(|c| mean(col::MOMENT_X + c) / (f0 * l)),
        frame_velocity_over_u0: mean(col::FRAME_VX) / u0,
    }
}

/// Index of the first steady period: U changes by < 1 % per period from there on (with the
/// leading edge held, U is no measure; the trailing-edge amplitude is used instead).
pub fn first_steady(periods: &[PeriodMeasures], held: bool) -> Option<usize> {
    let key = |p: &PeriodMeasures| {
        if held {
            p.te_amplitude_over_a0
        } else {
            p.u_over_u0
        }
    };
    let changes_little = |k: usize| {
        let (a, b) = (key(&periods[k - 1]), key(&periods[k]));
        (b - a).abs() <= 0.01 * b.abs().max(1e-12)
    };
    (1..periods.len()).find(|&start| (start..periods.len()).all(changes_little))
}

/// The first period of the steady window: the last `last` periods if given (all of them if
/// fewer were simulated), else [`first_steady`].
pub fn steady_window(periods: &[PeriodMeasures], held: bool, last: Option<u32>) -> Option<usize> {
    match last {
        Some(n) if !periods.is_empty() => Some(periods.len().saturating_sub(n as usize)),
        Some(_) => None,
        None => first_steady(periods, held),
    }
}

/// The summary document.
pub fn build(
    spec: &Spec,
    settings: &CoordinatorSpec,
    rec: &Recorder,
    timing: &Timing,
    wall_s: f64,
    transport: &str,
    slaves: serde_json::Value,
) -> serde_json::Value {
    let periods = per_period(rec, spec);
    let held = spec.actuation.leading_edge == shared::spec::LeadingEdge::Held;
    let window = match settings.steady_periods {
        Some(n) => format!("the last {n} periods (coordinator.steady_periods)"),
        None if held => {
            "from the first period after which the trailing-edge amplitude changes < 1 % per period"
                .into()
        }
        None => "from the first period after which U changes < 1 % per period".into(),
    };
    let steady = steady_window(&periods, held, settings.steady_periods).map(|first| {
        let s = &periods[first..];
        let n = s.len() as f64;
        let mut sum = [0.0; 21];
        for p in s {
            for (a, v) in sum.iter_mut().zip(p.values()) {
                *a += v;
            }
        }
        let mean = PeriodMeasures::from_values(first, sum.map(|a| a / n));
        let mut steady = serde_json::to_value(mean).expect("measures serialise");
        let obj = steady.as_object_mut().expect("measures are an object");
        obj.remove("period");
        obj.insert("window".into(), window.into());
        obj.insert("first_period".into(), first.into());
        obj.insert("periods".into(), s.len().into());
        steady
    });
    let last = rec.rows.last().map(|r| r.values.to_vec());
    let coupling = timing.transport_s + timing.solid_s;
    serde_json::json!({
        "code_version": concat!("flexswim coordinator ", env!("CARGO_PKG_VERSION")),
        "spec": spec,
        "coordinator": settings,
        "follows_swimmer": settings.follows(spec),
        "transport": transport,
        "slaves": slaves,
        "steps": rec.rows.len(),
        "periods_simulated": rec.rows.len() as f64 / spec.actuation.period,
        "last_sample": last.map(|v| {
            crate::swimmer::COLUMNS.iter().zip(v).map(|(c, v)| (c.to_string(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>()
        }),
        "steady": steady,
        "per_period": periods,
        "timing": {
            "fluid_s": timing.fluid_s,
            "solid_s": timing.solid_s,
            "transport_s": timing.transport_s,
            "wall_s": wall_s,
            "fluid_node_updates": timing.fluid_node_updates,
            // Million node updates per second of the fluid's own compute time.
            "fluid_mlups": timing.fluid_mlups(),
            "coupling_overhead_fraction": if wall_s > 0.0 { coupling / wall_s } else { 0.0 },
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::swimmer::Row;
    use shared::slave::SurfaceMesh;

    /// Rows of a plate whose centroid moves at −u (in −x) through a still far field, whose
    /// trailing edge oscillates as z = a sin ωt, with constant power p and force f: the
    /// measures must come out as these numbers in the documented scales.
    #[test]
    fn measures_of_a_prescribed_motion() {
        let spec = Spec::from_overrides(&[
            "actuation.period=40".into(),
            crate::testing::TEST_RIGIDITY.into(),
            crate::testing::TEST_VISCOSITY.into(),
        ])
        .unwrap();
        let tau = 40.0;
        let (u, a, p, f) = (0.3, 2.5, 0.7, [0.1, 0.0, -0.2]);
        let (a0, w_t) = (spec.actuation.amplitude, 2.0 * std::f64::consts::PI / tau);
        // Deflection d = z_te − z_le = D cos(ωt − 0.3π) behind z_le = A0 cos ωt.
        let (d_amp, lag) = (1.5, 0.3 * std::f64::consts::PI);
        let mesh = SurfaceMesh {
            triangles: vec![[0, 1, 2]],
            initial: vec![0.0; 18],
        };
        let mut rec = Recorder::new(&mesh, tau, 5);
        for step in 1..=120u64 {
            let t = step as f64;
            let mut v = [0.0; crate::swimmer::NCOL];
            v[0] = t;
            v[4] = a0 * (w_t * t).cos();
            v[7] = v[4] + d_amp * (w_t * t - lag).cos();
            v[15] = a * (w_t * t).sin();
            v[8] = -u * t;
            v[11..14].copy_from_slice(&f);
            v[14] = p;
            rec.rows.push(Row { step, values: v });
        }
        let l = spec.swimmer.length;
        let w = spec.swimmer.leading_width();
        let u0 = l / tau;
        let periods = per_period(&rec, &spec);
        assert_eq!(periods.len(), 3);
        for m in &periods[1..] {
            assert!((m.u_over_u0 - u / u0).abs() < 1e-12, "{m:?}");
            assert!((m.p_over_p0 - p / (0.5 * u0.powi(3) * w * l)).abs() < 1e-12);
            // z_te = A0 cos ωt + D cos(ωt − lag): amplitude |A0 + D e^{−i lag}|, sampled at 40
            // points per period, so the sampled peak may miss the true one slightly.
            let te = (a0 * a0 + d_amp * d_amp + 2.0 * a0 * d_amp * lag.cos()).sqrt();
            assert!(
                (m.te_amplitude_over_a0 - te / a0).abs() < 5e-3 * te / a0,
                "{m:?}"
            );
            assert!((m.phase_lag_over_pi - 0.3).abs() < 1e-12, "{m:?}");
            let u_rel = m.u_over_u0 * u0;
            assert!((m.st_leading - 2.0 * a0 / tau / u_rel).abs() < 1e-12);
            let f0 = 0.5 * u0 * u0 * w * l;
            assert!(
                (m.drive_force_amplitude_over_f0 - a / f0).abs() < 1e-12,
                "{m:?}"
            );
            assert!((m.mean_force_over_f0[2] - f[2] / (0.5 * u0 * u0 * w * l)).abs() < 1e-12);
        }
        // The first period starts from its own first sample, one step short of a period.
        assert!((periods[0].u_over_u0 - u / u0 * 39.0 / 40.0).abs() < 1e-12);
        assert_eq!(first_steady(&periods, false), Some(2));
        assert_eq!(steady_window(&periods, false, None), Some(2));
        assert_eq!(steady_window(&periods, false, Some(1)), Some(2));
        assert_eq!(steady_window(&periods, false, Some(3)), Some(0));
        assert_eq!(steady_window(&periods, false, Some(9)), Some(0));
        assert_eq!(steady_window(&[], false, Some(2)), None);
    }

    #[test]
    fn lag_wraps_into_the_documented_range() {
        use std::f64::consts::PI;
        for x in [-0.4, 0.0, 0.5, 1.2, 1.5] {
            for turns in [-2.0, 0.0, 2.0] {
                let back = wrap_lag(x * PI + turns * PI) / PI;
                assert!((back - x).abs() < 1e-12, "{x} {turns} -> {back}");
            }
        }
    }
}
