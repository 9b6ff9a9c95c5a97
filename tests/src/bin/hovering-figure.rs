//! Draws the hovering validation figure (docs/hovering.svg): C_L and C_D against t/T of a
//! finished `coordinator run` of the hovering case, with Li et al. (2015), Eldredge (2007)
//! and Wang, Birch & Dickinson's experiment (2004) from `tests/data/`.
//!
//! `hovering-figure RUN_DIR CHORD BOX_CELLS OUT.svg`
use plotters::prelude::*;
use system_tests::hovering::{data_dir, reference, Hovering};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 5 {
        eprintln!("usage: hovering-figure RUN_DIR CHORD BOX_CELLS OUT.svg");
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
    if let Err(e) = draw(&h, std::path::Path::new(&a[1]), &a[4]) {
        eprintln!("hovering-figure: {e}");
        std::process::exit(shared::exit::Exit::Failed.code());
    }
}

fn draw(h: &Hovering, run: &std::path::Path, out: &str) -> Result<(), Box<dyn std::error::Error>> {
    let ours = h.coefficients(run)?;
    // Text layout needs font metrics; the embedded font needs no system font.
    coordinator::study::figures::register_font()?;
    let root = SVGBackend::new(out, (900, 700)).into_drawing_area();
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
        chart
            .draw_series(LineSeries::new(
                ours.iter()
                    .filter(|r| r[0] <= 4.0)
                    .map(|r| (r[0], r[1 + k])),
                RED.stroke_width(2),
            ))?
            .label("flexswim (LBM + rigid plate)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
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
