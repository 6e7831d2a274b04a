//! Figures of a parameter sweep (`saxum sweep`): for one varied parameter, a grid of panels,
//! one per result metric (E, peak, σci, ...), each the metric against the parameter with one
//! series per combination of the other varied values.

use super::*;

/// One panel: a metric and its series of (parameter, metric) points.
pub struct SweepPanel {
    /// The metric with its unit (`E (GPa)`).
    pub metric: String,
    /// (legend label, points sorted by the parameter) per series; an empty label draws no
    /// legend.
    pub series: Vec<(String, Vec<(f64, f64)>)>,
}

const SWEEP_PALETTE: [RGBColor; 6] = [
    RGBColor(20, 60, 170),
    RGBColor(200, 60, 0),
    RGBColor(0, 140, 70),
    RGBColor(140, 0, 160),
    RGBColor(120, 90, 0),
    RGBColor(0, 130, 160),
];

/// Pixels of one panel.
const PANEL: (u32, u32) = (900, 650);

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, param: &str, p: &SweepPanel) -> R {
    let pts = || p.series.iter().flat_map(|s| s.1.iter());
    let (x0, x1) = range(pts().map(|q| q.0), 0.05);
    let (y0, y1) = range(pts().map(|q| q.1), 0.08);
    let mut chart = ChartBuilder::on(area)
        .margin(20)
        .margin_right(40)
        .caption(&p.metric, (FAMILY, DESC))
        .x_label_area_size(70)
        .y_label_area_size(120)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    let fx = |v: &f64| format_tick(*v, x1 - x0);
    let fy = |v: &f64| format_tick(*v, y1 - y0);
    chart
        .configure_mesh()
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(param)
        .label_style((FAMILY, TICK - 6))
        .axis_desc_style((FAMILY, TICK))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .x_labels(6)
        .y_labels(6)
        .draw()
        .map_err(e)?;
    let mut legend = false;
    for (k, (label, s)) in p.series.iter().enumerate() {
        let col = SWEEP_PALETTE[k % SWEEP_PALETTE.len()];
        let style = col.stroke_width(3);
        chart
            .draw_series(LineSeries::new(s.iter().copied(), style))
            .map_err(e)?;
        let a = chart
            .draw_series(s.iter().map(|&q| Circle::new(q, 8, col.filled())))
            .map_err(e)?;
        if !label.is_empty() {
            legend = true;
            a.label(label.as_str())
                .legend(move |(x, y)| Circle::new((x + 10, y), 8, col.filled()));
        }
    }
    if legend {
        chart
            .configure_series_labels()
            .label_font((FAMILY, TICK - 8))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

fn draw_grid<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    param: &str,
    panels: &[SweepPanel],
    cols: usize,
) -> R {
    root.fill(&WHITE).map_err(e)?;
    let body = root
        .margin(16, 0, 0, 0)
        .titled(title, (FAMILY, CAPTION))
        .map_err(e)?;
    let rows = panels.len().div_ceil(cols);
    for (area, p) in body.split_evenly((rows, cols)).iter().zip(panels) {
        draw_panel(area, param, p)?;
    }
    Ok(())
}

/// Writes STEM.png and STEM.svg: one panel per metric against the parameter `param`.
pub fn sweep_figure(
    stem: &Path,
    title: &str,
    param: &str,
    panels: &[SweepPanel],
) -> Result<Vec<PathBuf>, AnalysisError> {
    let cols = match panels.len() {
        0..=1 => 1,
        2..=4 => 2,
        _ => 3,
    };
    let rows = panels.len().div_ceil(cols).max(1);
    let size = (PANEL.0 * cols as u32, PANEL.1 * rows as u32 + 80);
    both(
        stem,
        size,
        |r| draw_grid(r, title, param, panels, cols),
        |r| draw_grid(r, title, param, panels, cols),
    )
}
