//! The study's table: one row per case with its axis points, the swept keys' values, the
//! steady window of its `summary.json` and every steady-state quantity, as `results.csv` and
//! `results.json`. Only what the cases' summaries hold goes in (no wall times), so the table of
//! a study is the same however often it was stopped and continued, and on whichever machine.

use super::file::{value_text, Case, Study};
use serde_json::Value;
use std::path::Path;

/// The steady-state quantities of `summary.json` (`steady`), vectors split into `_x`, `_y`,
/// `_z`: the measures of every period, in the order of `periods.csv`.
pub const QUANTITIES: &[&str] = &crate::record::summary::PeriodMeasures::NAMES;

/// Axis title of a quantity in figures, with its scale (docs/method.md §1, §5).
pub fn quantity_label(q: &str) -> String {
    match q {
        "U_over_U0" => "U/U0 (body lengths per period)".into(),
        "P_over_P0" => "P/P0, P0 = ½ρU0³wL".into(),
        "economy" => "economy (U/U0)/(P/P0)".into(),
        "te_amplitude_over_A0" => "δt/A0 (trailing edge)".into(),
        "cm_amplitude_over_A0" => "δc/A0 (centroid)".into(),
        "phase_lag_over_pi" => "phase lag Δθ/π".into(),
        "st_leading" => "St_l = 2 f A0 / U".into(),
        "st_trailing" => "St_t = 2 f δt / U".into(),
        "drive_force_amplitude_over_F0" => "driving-force amplitude / F0, F0 = ½ρU0²wL".into(),
        "mean_force_over_F0_x" => "mean F_x / F0 (thrust < 0)".into(),
        "mean_force_over_F0_y" => "mean F_y / F0 (lateral)".into(),
        "mean_force_over_F0_z" => "mean F_z / F0 (lift)".into(),
        "te_angle" => "trailing-edge angle α_t (rad)".into(),
        "relative_angle" => "α_r = arctan(ωA0/U) (rad)".into(),
        "mean_moment_over_F0L_z" => "mean M_z / (F0 L) (turning moment)".into(),
        "frame_velocity_over_U0" => "grid frame velocity / U0".into(),
        other => other.replace("_over_", " / "),
    }
}

/// The value of quantity `q` in a summary's `steady` object.
pub fn quantity(steady: &Value, q: &str) -> Option<f64> {
    if let Some(v) = steady.get(q).and_then(Value::as_f64) {
        return Some(v);
    }
    let (base, axis) = q.rsplit_once('_')?;
    let k = ["x", "y", "z"].iter().position(|a| *a == axis)?;
    steady.get(base)?.get(k)?.as_f64()
}

/// How a case stands.
#[derive(Debug, Clone, PartialEq)]
pub enum CaseState {
    /// Finished: its summary.
    Done(Value),
    /// Failed with this message.
    Failed(String),
    /// Not run (yet), or interrupted.
    Pending,
}

/// One row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The case.
    pub case: Case,
    /// Its state.
    pub state: CaseState,
}

impl Row {
    /// The steady value of `q`, if the case finished with a steady state.
    pub fn value(&self, q: &str) -> Option<f64> {
        match &self.state {
            CaseState::Done(s) => quantity(s.get("steady")?, q),
            _ => None,
        }
    }

    /// (period number, value of `q`) for each period of `summary.json`'s `per_period`, if the
    /// case finished: period k (from 0) ends at t/T = k + 1, which is its number here.
    pub fn per_period(&self, q: &str) -> Vec<(f64, f64)> {
        let CaseState::Done(s) = &self.state else {
            return Vec::new();
        };
        let Some(periods) = s.get("per_period").and_then(Value::as_array) else {
            return Vec::new();
        };
        periods
            .iter()
            .filter_map(|p| Some((p.get("period")?.as_f64()? + 1.0, quantity(p, q)?)))
            .collect()
    }
}

fn status(state: &CaseState) -> &'static str {
    match state {
        CaseState::Done(s) if s["steady"].is_null() => "done_not_steady",
        CaseState::Done(_) => "done",
        CaseState::Failed(_) => "failed",
        CaseState::Pending => "pending",
    }
}

fn num(v: Option<f64>) -> String {
    v.map(|v| format!("{v:?}")).unwrap_or_default()
}

/// Column names: case, status, one per axis (its label), one per swept key, the steady window,
/// then the quantities.
fn header(study: &Study) -> Vec<String> {
    let mut h = vec!["case".to_string(), "status".to_string()];
    h.extend(study.axes.iter().map(|a| a.name.clone()));
    h.extend(study.axes.iter().flat_map(|a| a.keys.iter().cloned()));
    h.extend(
        ["periods_simulated", "steady_first_period", "steady_periods"]
            .iter()
            .map(|s| s.to_string()),
    );
    h.extend(study.quantities.iter().cloned());
    h
}

fn cells(study: &Study, row: &Row) -> Vec<String> {
    let mut c = vec![row.case.id.clone(), status(&row.state).to_string()];
    c.extend(
        study
            .axes
            .iter()
            .zip(&row.case.point)
            .map(|(a, &j)| a.labels[j].clone()),
    );
    c.extend(
        study
            .axes
            .iter()
            .zip(&row.case.point)
            .flat_map(|(a, &j)| a.values[j].iter().map(value_text)),
    );
    let summary = match &row.state {
        CaseState::Done(s) => Some(s),
        _ => None,
    };
    let steady = summary.map(|s| &s["steady"]);
    c.push(num(summary.and_then(|s| s["periods_simulated"].as_f64())));
    c.push(num(steady.and_then(|s| s["first_period"].as_f64())));
    c.push(num(steady.and_then(|s| s["periods"].as_f64())));
    c.extend(study.quantities.iter().map(|q| num(row.value(q))));
    c
}

/// Writes `results.csv` and `results.json` into `dir`.
pub fn write(dir: &Path, study: &Study, rows: &[Row]) -> std::io::Result<()> {
    let csv_path = dir.join("results.csv");
    let tmp = dir.join("results.csv.tmp");
    {
        let mut w = csv::Writer::from_path(&tmp)?;
        w.write_record(header(study))?;
        for r in rows {
            w.write_record(cells(study, r))?;
        }
        w.flush()?;
    }
    std::fs::rename(&tmp, &csv_path)?;
    let json: Vec<Value> = rows
        .iter()
        .map(|r| {
            let mut axes = serde_json::Map::new();
            let mut keys = serde_json::Map::new();
            for (a, &j) in study.axes.iter().zip(&r.case.point) {
                axes.insert(a.name.clone(), Value::String(a.labels[j].clone()));
                for (k, v) in a.keys.iter().zip(&a.values[j]) {
                    keys.insert(k.clone(), serde_json::to_value(v).unwrap_or(Value::Null));
                }
            }
            let (steady, error) = match &r.state {
                CaseState::Done(s) => (s["steady"].clone(), Value::Null),
                CaseState::Failed(e) => (Value::Null, Value::String(e.clone())),
                CaseState::Pending => (Value::Null, Value::Null),
            };
            serde_json::json!({
                "case": r.case.id,
                "status": status(&r.state),
                "axes": axes,
                "keys": keys,
                "steady": steady,
                "error": error,
            })
        })
        .collect();
    let doc = serde_json::json!({
        "study": study.name,
        "description": study.description,
        "cases": json,
    });
    let text = serde_json::to_string_pretty(&doc).map_err(std::io::Error::other)?;
    std::fs::write(dir.join("results.json"), text + "\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// results.csv holds the values summary.json records: serde_json reads them exactly (its
    /// `float_roundtrip` feature; the default parser was one ulp off on this value of a study).
    #[test]
    fn summary_numbers_are_read_exactly() {
        for text in ["3.2374983394197413e-34", "0.1", "1.0986122886681098"] {
            let v: Value = serde_json::from_str(text).unwrap();
            let exact = text.parse::<f64>().unwrap();
            assert_eq!(v.as_f64().unwrap().to_bits(), exact.to_bits(), "{text}");
        }
    }

    #[test]
    fn vector_quantities_are_split() {
        let s = serde_json::json!({"U_over_U0": 1.5, "mean_force_over_F0": [0.1, -0.2, 0.3]});
        assert_eq!(quantity(&s, "U_over_U0"), Some(1.5));
        assert_eq!(quantity(&s, "mean_force_over_F0_y"), Some(-0.2));
        assert_eq!(quantity(&s, "economy"), None);
    }
}
