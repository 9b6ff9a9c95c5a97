//! Draws the hovering validation figure (docs/hovering.svg): C_L and C_D against t/T of a
//! finished `coordinator run` of the hovering case, with Li et al. (2015), Eldredge (2007)
//! and Wang, Birch & Dickinson's experiment (2004) from `tests/data/`.
//!
//! `hovering-figure RUN_DIR CHORD BOX_CELLS OUT.svg [RUN_DIR ...]`: each run is labelled by its
//! surface method (`fluid.surface_method` of its `summary.json`), so the cut links and the
//! immersed boundary can be drawn over one another. A PNG of the same name is written beside
//! the SVG.
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use system_tests::hovering::{data_dir, reference, Hovering};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 5 {
        eprintln!("usage: hovering-figure RUN_DIR CHORD BOX_CELLS OUT.svg [RUN_DIR ...]");
        std::process::exit(shared::exit::Exit::BadInput.code());
    }
    let num = |s: &str| {
        s.parse::<usize>().unwrap_or_else(|e| {
            eprintln!("hovering-figure: {s:?}: {e}");
            std::process::exit(shared::exit::Exit::BadInput.code())
        })
    };
    let h = Hovering {
        chord: num(&a[2]),
        box_cells: num(&a[3]),
        periods: 4.0,
    };
    let runs: Vec<&std::path::Path> = std::iter::once(&a[1])
        .chain(&a[5..])
        .map(std::path::Path::new)
        .collect();
    if let Err(e) = draw(&h, &runs, &a[4]) {
        eprintln!("hovering-figure: {e}");
        std::process::exit(shared::exit::Exit::Failed.code());
    }
}

/// The legend's name for a run: its surface method, read from its `summary.json`.
fn label(run: &std::path::Path) -> Result<String, String> {
    let path = run.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let summary: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let method = summary["spec"]["fluid"]["surface_method"]
        .as_str()
        .unwrap_or("links");
    Ok(match method {
        "immersed" => "flexswim, immersed boundary".to_string(),
        _ => "flexswim, cut links".to_string(),
    })
}

const SIZE: (u32, u32) = (900, 700);

fn draw(
    h: &Hovering,
    runs: &[&std::path::Path],
    out: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut ours = Vec::new();
    for run in runs {
        ours.push((h.coefficients(run)?, label(run)?));
    }
    // Text layout needs font metrics; the embedded font needs no system font.
    coordinator::study::figures::register_font()?;
    draw_on(&SVGBackend::new(out, SIZE).into_drawing_area(), h, &ours)?;
    let png = std::path::Path::new(out).with_extension("png");
    let mut buf = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    draw_on(
        &BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area(),
        h,
        &ours,
    )?;
    coordinator::study::figures::write_png(&png, SIZE, &buf)?;
    Ok(())
}

fn draw_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    h: &Hovering,
    ours: &[(Vec<[f64; 3]>, String)],
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 1));
    for (k, (panel, (name, file))) in panels
        .iter()
        .zip([
            ("C_L", "liftCoefficientRe75"),
            ("C_D", "dragCoefficientRe75"),
        ])
        .enumerate()
    {
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("hovering plate, Re = 75: {name} (chord {} nodes)", h.chord),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..4.0, -2.0..3.0)?;
        chart.configure_mesh().x_desc("t/T").y_desc(name).draw()?;
        // The first run on top (thick red); the others first, thin, under the references.
        for ((rows, name), color) in ours[1..].iter().zip([MAGENTA, CYAN].iter().cycle()) {
            curve(&mut chart, rows, k, name, color.mix(0.6).stroke_width(1))?;
        }
        let refs = [
            ("li_et_al_2015_flapping_", "Li et al. 2015 (computed)", BLUE),
            ("eldredge_2007_flapping_", "Eldredge 2007 (computed)", GREEN),
            (
                "wang_et_al_2004_flapping_",
                "Wang et al. 2004 (experiment)",
                BLACK,
            ),
        ];
        for (prefix, label, color) in refs {
            let d = reference(&data_dir().join(format!("{prefix}{file}.dat")))?;
            let pts = d.iter().filter(|p| p[0] <= 4.0).map(|p| (p[0], p[1]));
            if prefix.starts_with("wang") {
                chart
                    .draw_series(pts.map(|p| Circle::new(p, 2, color.filled())))?
                    .label(label)
                    .legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()));
            } else {
                chart
                    .draw_series(LineSeries::new(pts, color))?
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            }
        }
        curve(&mut chart, &ours[0].0, k, &ours[0].1, RED.stroke_width(2))?;
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// Draws column `1 + k` (C_L or C_D) of a run's coefficients against t/T, with its legend entry.
fn curve<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    rows: &[[f64; 3]],
    k: usize,
    name: &str,
    style: ShapeStyle,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    chart
        .draw_series(LineSeries::new(
            rows.iter()
                .filter(|r| r[0] <= 4.0)
                .map(|r| (r[0], r[1 + k])),
            style,
        ))?
        .label(name)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    Ok(())
}
