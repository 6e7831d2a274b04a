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

/// Draws the panel's series (lines and points) and its legend on a chart of any axes.
fn draw_points<'a, DB: DrawingBackend + 'a, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    p: &SweepPanel,
    legend_at: SeriesLabelPosition,
) -> R
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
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
            .position(legend_at)
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// The corner of the panel where the legend hides the fewest points: the quarter (in axis
/// coordinates, `map` taking a value to them) that holds the fewest, upper right first.
fn emptiest_corner(
    p: &SweepPanel,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    map: fn(f64) -> f64,
) -> SeriesLabelPosition {
    let mut count = [0usize; 4]; // upper right, upper left, lower right, lower left
    for &(x, y) in p.series.iter().flat_map(|s| s.1.iter()) {
        let u = (map(x) - x0) / (x1 - x0);
        let v = (map(y) - y0) / (y1 - y0);
        if !(u.is_finite() && v.is_finite()) {
            continue;
        }
        let k = match (u >= 0.5, v >= 0.5) {
            (true, true) => 0,
            (false, true) => 1,
            (true, false) => 2,
            (false, false) => 3,
        };
        count[k] += 1;
    }
    match (0..4).min_by_key(|&k| (count[k], k)).unwrap_or(0) {
        0 => SeriesLabelPosition::UpperRight,
        1 => SeriesLabelPosition::UpperLeft,
        2 => SeriesLabelPosition::LowerRight,
        _ => SeriesLabelPosition::LowerLeft,
    }
}

/// A tick label of a logarithmic axis: three significant decimals without trailing zeros
/// (`0.05`, `2`, `300`).
fn log_tick(v: f64) -> String {
    if v >= 1e4 {
        return format!("{v:.0e}");
    }
    let t = format!("{v:.3}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t.is_empty() || t == "-" {
        format!("{v:.1e}")
    } else {
        t.to_string()
    }
}

/// Axis range of positive values on a logarithmic axis: a factor 1.25 beyond the extremes.
fn log_range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite() && *x > 0.0) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (0.1, 10.0);
    }
    (lo / 1.25, hi * 1.25)
}

/// The mesh style of every sweep panel.
fn style_mesh<X, Y, DB>(m: &mut plotters::chart::MeshStyle<'_, '_, X, Y, DB>, param: &str)
where
    X: Ranged,
    Y: Ranged,
    DB: DrawingBackend,
{
    m.x_desc(param)
        .label_style((FAMILY, TICK - 6))
        .axis_desc_style((FAMILY, TICK))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .x_labels(6)
        .y_labels(6);
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    param: &str,
    p: &SweepPanel,
    log: bool,
) -> R {
    let pts = || p.series.iter().flat_map(|s| s.1.iter());
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(20)
        .margin_right(40)
        .caption(&p.metric, (FAMILY, DESC))
        .x_label_area_size(70)
        .y_label_area_size(120);
    if log {
        let (x0, x1) = log_range(pts().map(|q| q.0));
        let (y0, y1) = log_range(pts().map(|q| q.1));
        let mut chart = builder
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(e)?;
        let f = |v: &f64| log_tick(*v);
        let mut mesh = chart.configure_mesh();
        mesh.x_label_formatter(&f).y_label_formatter(&f);
        style_mesh(&mut mesh, param);
        mesh.draw().map_err(e)?;
        let at = emptiest_corner(p, (x0.ln(), x1.ln()), (y0.ln(), y1.ln()), f64::ln);
        draw_points(&mut chart, p, at)
    } else {
        let (x0, x1) = range(pts().map(|q| q.0), 0.05);
        let (y0, y1) = range(pts().map(|q| q.1), 0.08);
        let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(e)?;
        let fx = |v: &f64| format_tick(*v, x1 - x0);
        let fy = |v: &f64| format_tick(*v, y1 - y0);
        let mut mesh = chart.configure_mesh();
        mesh.x_label_formatter(&fx).y_label_formatter(&fy);
        style_mesh(&mut mesh, param);
        mesh.draw().map_err(e)?;
        let at = emptiest_corner(p, (x0, x1), (y0, y1), |v| v);
        draw_points(&mut chart, p, at)
    }
}

fn draw_grid<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    param: &str,
    panels: &[SweepPanel],
    cols: usize,
    log: bool,
) -> R {
    root.fill(&WHITE).map_err(e)?;
    let body = root
        .margin(16, 0, 0, 0)
        .titled(title, (FAMILY, CAPTION))
        .map_err(e)?;
    let rows = panels.len().div_ceil(cols);
    for (area, p) in body.split_evenly((rows, cols)).iter().zip(panels) {
        draw_panel(area, param, p, log)?;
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
    grid_figure(stem, title, param, panels, false)
}

/// Writes STEM.png and STEM.svg: the panels on log–log axes (points ≤ 0 are not drawn): the
/// accuracy–cost (Pareto) figure of a study, error against cost, one series per knob.
pub fn pareto_figure(
    stem: &Path,
    title: &str,
    cost: &str,
    panels: &[SweepPanel],
) -> Result<Vec<PathBuf>, AnalysisError> {
    let positive: Vec<SweepPanel> = panels
        .iter()
        .map(|p| SweepPanel {
            metric: p.metric.clone(),
            series: p
                .series
                .iter()
                .map(|(l, s)| {
                    let pts = s.iter().copied().filter(|q| q.0 > 0.0 && q.1 > 0.0);
                    (l.clone(), pts.collect())
                })
                .collect(),
        })
        .collect();
    grid_figure(stem, title, cost, &positive, true)
}

fn grid_figure(
    stem: &Path,
    title: &str,
    param: &str,
    panels: &[SweepPanel],
    log: bool,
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
        |r| draw_grid(r, title, param, panels, cols, log),
        |r| draw_grid(r, title, param, panels, cols, log),
    )
}
