//! The study's figures, `figures/<name>.svg` and `.png`: the figure's quantities against its
//! x (an axis or a quantity) over the finished, steady cases that match its `where`, one
//! curve per point of its `series` axis, with axis titles, units and a legend; or, with
//! x = `period`, each finished case's quantities period by period, one curve per case. The PNG is
//! drawn into a buffer by plotters' bitmap backend (text with the embedded DejaVu Sans, so no
//! system font is needed) and encoded with `png`.

use super::file::{Figure, Study};
use super::results::{quantity_label, Row};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const SIZE: (u32, u32) = (900, 650);
const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// One curve: its legend and its points, sorted by x.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Legend entry.
    pub legend: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
}

/// The curves of `fig` from `rows`.
pub fn curves(study: &Study, fig: &Figure, rows: &[Row]) -> Vec<Curve> {
    let axis_index = |n: &str| study.axes.iter().position(|a| a.name == n);
    if fig.by_period {
        return history(study, fig, rows);
    }
    let series = fig.series.as_deref().and_then(axis_index);
    let groups: Vec<Option<usize>> = match series {
        Some(k) => (0..study.axes[k].values.len()).map(Some).collect(),
        None => vec![None],
    };
    let x_of = |r: &Row| match axis_index(&fig.x) {
        Some(k) => study.axes[k].number(r.case.point[k]),
        None => r.value(&fig.x),
    };
    let mut out = Vec::new();
    for q in &fig.y {
        for g in &groups {
            let mut points: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| study.matches(&r.case.point, &fig.filter))
                .filter(|r| match (series, g) {
                    (Some(k), Some(j)) => r.case.point[k] == *j,
                    _ => true,
                })
                .filter_map(|r| Some((x_of(r)?, r.value(q)?)))
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut legend = Vec::new();
            if fig.y.len() > 1 {
                legend.push(quantity_label(q));
            }
            if let (Some(k), Some(j)) = (series, g) {
                let a = &study.axes[k];
                legend.push(format!("{} = {}", a.label, a.labels[*j]));
            }
            out.push(Curve {
                legend: if legend.is_empty() {
                    quantity_label(q)
                } else {
                    legend.join(", ")
                },
                points,
            });
        }
    }
    out
}

/// A figure over [`super::file::PERIOD_X`]: per quantity, one curve per finished case that `where` selects,
/// its values period by period.
fn history(study: &Study, fig: &Figure, rows: &[Row]) -> Vec<Curve> {
    let mut out = Vec::new();
    for q in &fig.y {
        for r in rows
            .iter()
            .filter(|r| study.matches(&r.case.point, &fig.filter))
        {
            let points: Vec<(f64, f64)> = r
                .per_period(q)
                .into_iter()
                .filter(|(_, y)| y.is_finite())
                .collect();
            if points.is_empty() {
                continue;
            }
            let legend = if fig.y.len() > 1 {
                format!("{}, {}", quantity_label(q), r.case.id)
            } else {
                r.case.id.clone()
            };
            out.push(Curve { legend, points });
        }
    }
    out
}

fn span(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = if hi > lo {
        0.06 * (hi - lo)
    } else {
        0.1 * lo.abs().max(1.0)
    };
    (lo - pad)..(hi + pad)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    study: &Study,
    fig: &Figure,
    curves: &[Curve],
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let all = || curves.iter().flat_map(|c| c.points.iter());
    let xs = span(all().map(|p| p.0));
    let ys = span(all().map(|p| p.1));
    let caption = if all().next().is_none() {
        let what = if fig.by_period { "" } else { " steady" };
        format!("{} (no finished{what} case yet)", fig.title)
    } else {
        fig.title.clone()
    };
    let mut chart = ChartBuilder::on(root)
        .caption(caption, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(xs, ys)?;
    let x_desc =
        fig.x_label
            .clone()
            .unwrap_or_else(|| match study.axes.iter().find(|a| a.name == fig.x) {
                Some(a) => a.label.clone(),
                None if fig.by_period => "period (t/T at its end)".into(),
                None => quantity_label(&fig.x),
            });
    let y_desc = fig.y_label.clone().unwrap_or_else(|| {
        fig.y
            .iter()
            .map(|q| quantity_label(q))
            .collect::<Vec<_>>()
            .join("; ")
    });
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .axis_desc_style(("sans-serif", 17))
        .label_style(("sans-serif", 14))
        .draw()?;
    for (i, c) in curves.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(
                c.points.iter().copied(),
                color.stroke_width(2),
            ))?
            .label(c.legend.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart.draw_series(c.points.iter().map(|&p| Circle::new(p, 4, color.filled())))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    root.present()?;
    Ok(())
}

/// Registers the embedded font as plotters' `sans-serif` (once).
pub fn register_font() -> Result<(), String> {
    static ONCE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    ONCE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| "the embedded font does not load".to_string())
    })
    .clone()
}

/// Draws `fig` from `rows` into `dir/<name>.svg` and `dir/<name>.png`.
pub fn write(dir: &Path, study: &Study, fig: &Figure, rows: &[Row]) -> Result<(), String> {
    register_font()?;
    let curves = curves(study, fig, rows);
    let svg = dir.join(format!("{}.svg", fig.name));
    {
        let root = SVGBackend::new(&svg, SIZE).into_drawing_area();
        draw(&root, study, fig, &curves).map_err(|e| format!("{}: {e}", svg.display()))?;
    }
    let png_path = dir.join(format!("{}.png", fig.name));
    let mut buf = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        draw(&root, study, fig, &curves).map_err(|e| format!("{}: {e}", png_path.display()))?;
    }
    write_png(&png_path, SIZE, &buf).map_err(|e| format!("{}: {e}", png_path.display()))
}

/// Encodes an RGB buffer as PNG.
pub fn write_png(path: &Path, size: (u32, u32), rgb: &[u8]) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), size.0, size.1);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(|e| e.to_string())?;
    w.write_image_data(rgb).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::results::CaseState;

    /// One curve per series point, only the cases `where` selects, points sorted by x, and a
    /// case without a steady state left out.
    #[test]
    fn curves_follow_series_and_where() {
        let study = Study::parse(
            "[study]\n[base]\nswimmer = { mass_ratio = 1.0, frequency_ratio = 1.1 }\n\
             [[axis]]\nname = \"e\"\nkey = \"actuation.leading_edge\"\nvalues = [\"free\", \"held\"]\n\
             [[axis]]\nname = \"T\"\nkey = \"swimmer.mass_ratio\"\nvalues = [0.5, 1.0]\n\
             [[axis]]\nname = \"phi\"\nkey = \"swimmer.frequency_ratio\"\nvalues = [1.5, 0.5]\n\
             [[figure]]\nname = \"f\"\nx = \"phi\"\ny = \"U_over_U0\"\nseries = \"T\"\nwhere = { e = \"free\" }\n",
            Path::new("t.toml"),
        )
        .unwrap();
        let rows: Vec<Row> = study
            .cases()
            .into_iter()
            .map(|case| {
                let [e, t, p] = [case.point[0], case.point[1], case.point[2]];
                let u = 100.0 * e as f64 + 10.0 * t as f64 + p as f64;
                let steady = if (e, t, p) == (0, 1, 1) {
                    serde_json::Value::Null
                } else {
                    serde_json::json!({ "U_over_U0": u })
                };
                Row {
                    case,
                    state: CaseState::Done(serde_json::json!({ "steady": steady })),
                }
            })
            .collect();
        let c = curves(&study, &study.figures[0], &rows);
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].legend, "T = 0.5");
        assert_eq!(c[0].points, [(0.5, 1.0), (1.5, 0.0)]);
        assert_eq!(c[1].points, [(1.5, 10.0)]);
    }

    /// x = "period": one curve per finished case that `where` selects, its per-period values
    /// numbered from 1, a pending case and a non-finite value left out, vectors split.
    #[test]
    fn history_draws_each_finished_case_period_by_period() {
        let study = Study::parse(
            "[study]\n[base]\nswimmer = { mass_ratio = 1.0, frequency_ratio = 1.1 }\n\
             [[axis]]\nname = \"phi\"\nkey = \"swimmer.frequency_ratio\"\nvalues = [1.1, 1.7, 2.0]\n\
             [[axis]]\nname = \"e\"\nkey = \"actuation.leading_edge\"\nvalues = [\"free\", \"held\"]\n\
             [[figure]]\nname = \"h\"\nx = \"period\"\ny = [\"U_over_U0\", \"mean_force_over_F0_z\"]\n\
             where = { e = \"free\" }\n",
            Path::new("t.toml"),
        )
        .unwrap();
        let rows: Vec<Row> = study
            .cases()
            .into_iter()
            .map(|case| {
                let phi = case.point[0];
                let state = if phi == 2 {
                    CaseState::Pending
                } else {
                    let per_period: Vec<_> = (0..3)
                        .map(|k| {
                            let u = if (phi, k) == (1, 1) {
                                f64::NAN
                            } else {
                                k as f64 + 0.1 * phi as f64
                            };
                            serde_json::json!({ "period": k, "U_over_U0": u,
                                "mean_force_over_F0": [0.0, 0.0, -(k as f64)] })
                        })
                        .collect();
                    CaseState::Done(serde_json::json!({ "per_period": per_period, "steady": null }))
                };
                Row { case, state }
            })
            .collect();
        let c = curves(&study, &study.figures[0], &rows);
        let legends: Vec<&str> = c.iter().map(|c| c.legend.as_str()).collect();
        assert_eq!(
            legends,
            [
                "U/U0 (body lengths per period), phi=1.1,e=free",
                "U/U0 (body lengths per period), phi=1.7,e=free",
                "mean F_z / F0 (lift), phi=1.1,e=free",
                "mean F_z / F0 (lift), phi=1.7,e=free",
            ]
        );
        assert_eq!(c[0].points, [(1.0, 0.0), (2.0, 1.0), (3.0, 2.0)]);
        assert_eq!(c[1].points, [(1.0, 0.1), (3.0, 2.1)]);
        assert_eq!(c[3].points, [(1.0, -0.0), (2.0, -1.0), (3.0, -2.0)]);
    }
}
