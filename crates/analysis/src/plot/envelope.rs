//! The envelope figure of a calibration: σ1 at failure against σ2, one colour per σ3; lab
//! points as open circles, simulated points as filled triangles joined by lines (the σ2
//! effect of each method at a glance).

use super::*;

/// Writes STEM.png and STEM.svg of failure points `(σ3, σ2, σ1 lab, σ1 simulated)` (MPa; a
/// non-finite simulated value is not drawn).
pub fn envelope_figure(
    stem: &Path,
    title: &str,
    pts: &[(f64, f64, f64, f64)],
) -> Result<Vec<PathBuf>, AnalysisError> {
    both(
        stem,
        SIZE,
        |r| draw_envelope(r, title, pts),
        |r| draw_envelope(r, title, pts),
    )
}

/// The distinct σ3 levels of the points (within 0.5% of each other).
fn levels(pts: &[(f64, f64, f64, f64)]) -> Vec<f64> {
    let mut l: Vec<f64> = pts.iter().map(|p| p.0).filter(|x| x.is_finite()).collect();
    l.sort_by(f64::total_cmp);
    l.dedup_by(|a, b| (*a - *b).abs() <= 0.005 * b.abs().max(1e-9));
    l
}

fn draw_envelope<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    pts: &[(f64, f64, f64, f64)],
) -> R {
    root.fill(&WHITE).map_err(e)?;
    let lv = levels(pts);
    let (x0, x1) = range(pts.iter().map(|p| p.1), 0.05);
    let (y0, y1) = range(pts.iter().flat_map(|p| [p.2, p.3]), 0.08);
    let mut chart = ChartBuilder::on(root)
        .margin(24)
        .margin_right(40)
        .caption(title, (FAMILY, DESC))
        .x_label_area_size(80)
        .y_label_area_size(130)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    let fx = |v: &f64| format_tick(*v, x1 - x0);
    let fy = |v: &f64| format_tick(*v, y1 - y0);
    chart
        .configure_mesh()
        .x_desc("σ2 (MPa)")
        .y_desc("σ1 at failure (MPa)")
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style((FAMILY, TICK))
        .axis_desc_style((FAMILY, DESC))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()
        .map_err(e)?;
    let n = lv.len().max(2) - 1;
    for (i, s3) in lv.iter().enumerate() {
        let col = viridis(0.9 * i as f64 / n as f64);
        let near = |p: &&(f64, f64, f64, f64)| (p.0 - s3).abs() <= 0.005 * s3.abs().max(1e-9);
        let mut lab: Vec<(f64, f64)> = pts.iter().filter(near).map(|p| (p.1, p.2)).collect();
        let mut sim: Vec<(f64, f64)> = pts
            .iter()
            .filter(near)
            .filter(|p| p.3.is_finite())
            .map(|p| (p.1, p.3))
            .collect();
        lab.sort_by(|a, b| a.0.total_cmp(&b.0));
        sim.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(sim.iter().copied(), col.stroke_width(3)))
            .map_err(e)?;
        chart
            .draw_series(
                sim.iter()
                    .map(|&q| TriangleMarker::new(q, 11, col.filled())),
            )
            .map_err(e)?;
        chart
            .draw_series(lab.iter().map(|&q| Circle::new(q, 9, col.stroke_width(3))))
            .map_err(e)?
            .label(format!("σ3 = {s3:.0} MPa"))
            .legend(move |(x, y)| Rectangle::new([(x, y - 8), (x + 24, y + 8)], col.filled()));
    }
    let black = RGBColor(30, 30, 30);
    chart
        .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
        .map_err(e)?
        .label("lab")
        .legend(move |(x, y)| Circle::new((x + 12, y), 9, black.stroke_width(3)));
    chart
        .draw_series(std::iter::empty::<TriangleMarker<(f64, f64), i32>>())
        .map_err(e)?
        .label("simulated")
        .legend(move |(x, y)| TriangleMarker::new((x + 12, y), 11, black.filled()));
    chart
        .configure_series_labels()
        .label_font((FAMILY, TICK - 6))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(e)?;
    Ok(())
}
