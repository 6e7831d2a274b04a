//! Figures for papers and reports: PNG (1600 × 1200 px) and SVG, drawn with plotters.
//!
//! Text uses DejaVu Sans, embedded in the binary (`assets/DejaVuSans.ttf`, Bitstream Vera /
//! DejaVu licence in `assets/DejaVuSans-LICENSE.txt`, which permits redistribution) and
//! registered with plotters' `register_font`, so no system font is needed. Tick labels are
//! 30 px, axis titles 36 px, captions 44 px: readable when a figure is shrunk to a column.
//!
//! * [`stress_strain_figure`] — two panels against axial strain ε1 (%): σ1 − σ3 (MPa) and εv
//!   (%), with σci, σcd and the peak as dashed vertical lines;
//! * [`cracks_figure`] — cumulative crack counts by mode vs ε1, same markers;
//! * [`midplane_figure`] — a scalar field on the particles near a mid-plane, coloured
//!   (viridis), with a colour bar; axes in m at equal scale;
//! * [`localization_figure`] — the concentration index vs stress (% of peak), threshold and
//!   onset marked.
//!
//! Each function writes `STEM.png` and `STEM.svg` atomically (PNG rendered to a temporary
//! sibling and renamed) and returns both paths.

use plotters::coord::Shift;
use plotters::prelude::*;
use saxum_core::crack::{CrackEvent, CrackMode};
use saxum_core::record::CurveRow;
use saxum_core::Vec3;
use std::path::{Path, PathBuf};
use std::sync::Once;

mod compare;
pub use compare::{compare_figures, CompareRun};
mod envelope;
pub use envelope::envelope_figure;
mod sweep;
pub use sweep::{pareto_figure, sweep_figure, SweepPanel};

use crate::curve::CurveAnalysis;
use crate::localization::LocalizationOnset;
use crate::AnalysisError;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();
const FAMILY: &str = "sans-serif";
/// Figure size in pixels.
pub const SIZE: (u32, u32) = (1600, 1200);
const TICK: u32 = 30;
const DESC: u32 = 36;
const CAPTION: u32 = 44;

fn fonts() {
    REGISTER.call_once(|| {
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

type R = Result<(), String>;

fn e<E: std::fmt::Debug>(x: E) -> String {
    format!("{x:?}")
}

/// Renders the same drawing to STEM.png and STEM.svg.
fn both(
    stem: &Path,
    size: (u32, u32),
    png: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> R,
    svg: impl Fn(&DrawingArea<SVGBackend, Shift>) -> R,
) -> Result<Vec<PathBuf>, AnalysisError> {
    fonts();
    let png_path = stem.with_extension("png");
    let svg_path = stem.with_extension("svg");
    let err = |p: &Path, msg: String| AnalysisError::Plot {
        path: p.to_path_buf(),
        msg,
    };
    if let Some(d) = stem.parent() {
        if !d.as_os_str().is_empty() {
            std::fs::create_dir_all(d).map_err(|x| AnalysisError::io(d, x))?;
        }
    }
    let name = stem
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = stem.with_file_name(format!(".{name}.{}.tmp.png", std::process::id()));
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        let r = png(&root).and_then(|_| root.present().map_err(e));
        if let Err(m) = r {
            let _ = std::fs::remove_file(&tmp);
            return Err(err(&png_path, m));
        }
    }
    std::fs::rename(&tmp, &png_path).map_err(|x| AnalysisError::io(&png_path, x))?;
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, size).into_drawing_area();
        svg(&root).map_err(|m| err(&svg_path, m))?;
        root.present().map_err(|m| err(&svg_path, e(m)))?;
    }
    saxum_core::io::write_atomic(&svg_path, s.as_bytes())
        .map_err(|x| AnalysisError::io(&svg_path, x))?;
    Ok(vec![png_path, svg_path])
}

fn range(v: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-300 {
        let d = if lo.abs() > 0.0 { 0.05 * lo.abs() } else { 1.0 };
        return (lo - d, hi + d);
    }
    let d = (hi - lo) * pad;
    (lo - d, hi + d)
}

/// A vertical marker: label, x value (plot units), colour.
#[derive(Clone)]
struct Marker(String, f64, RGBColor);

const C_CI: RGBColor = RGBColor(0, 150, 60);
const C_CD: RGBColor = RGBColor(230, 120, 0);
const C_PEAK: RGBColor = RGBColor(200, 0, 0);
const C_MAIN: RGBColor = RGBColor(20, 60, 170);

fn markers(a: Option<&CurveAnalysis>, sign: f64) -> Vec<Marker> {
    let mut v = Vec::new();
    if let Some(a) = a {
        let pct = |f: f64| f * 100.0;
        if let Some(p) = a.sigma_ci {
            v.push(Marker(
                format!(
                    "σci = {:.1} MPa ({:.0}% of peak)",
                    p.stress / 1e6,
                    pct(p.frac_of_peak)
                ),
                sign * p.eps1 * 100.0,
                C_CI,
            ));
        }
        if let Some(p) = a.sigma_cd {
            v.push(Marker(
                format!(
                    "σcd = {:.1} MPa ({:.0}% of peak)",
                    p.stress / 1e6,
                    pct(p.frac_of_peak)
                ),
                sign * p.eps1 * 100.0,
                C_CD,
            ));
        }
        let label = if a.loading == "tension" {
            "UTS"
        } else {
            "peak"
        };
        v.push(Marker(
            format!("{label} = {:.1} MPa", a.peak.stress / 1e6),
            sign * a.peak.eps1 * 100.0,
            C_PEAK,
        ));
    }
    v
}

fn sign_of(a: Option<&CurveAnalysis>, rows: &[CurveRow]) -> f64 {
    match a {
        Some(a) if a.loading == "tension" => -1.0,
        Some(_) => 1.0,
        None => {
            let m = rows
                .iter()
                .map(|r| r.deviatoric())
                .max_by(|x, y| x.abs().total_cmp(&y.abs()))
                .unwrap_or(1.0);
            if m < 0.0 {
                -1.0
            } else {
                1.0
            }
        }
    }
}

/// A labelled curve: legend text, points, colour.
type Curve = (String, Vec<(f64, f64)>, RGBColor);

/// Draws one x–y panel with several curves and vertical markers.
/// A white figure holding one panel, legend at the upper left (the same drawing for the PNG
/// and the SVG backend).
fn single_panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    xdesc: &str,
    ydesc: &str,
    curves: &[Curve],
    marks: &[Marker],
) -> R {
    root.fill(&WHITE).map_err(e)?;
    panel(
        root,
        Some(title),
        xdesc,
        ydesc,
        curves,
        marks,
        SeriesLabelPosition::UpperLeft,
        true,
    )
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: Option<&str>,
    xdesc: &str,
    ydesc: &str,
    curves: &[Curve],
    marks: &[Marker],
    legend_pos: SeriesLabelPosition,
    legend_marks: bool,
) -> R {
    let (x0, x1) = range(
        curves
            .iter()
            .flat_map(|c| c.1.iter().map(|p| p.0))
            .chain(marks.iter().map(|m| m.1)),
        0.02,
    );
    let (y0, y1) = range(curves.iter().flat_map(|c| c.1.iter().map(|p| p.1)), 0.06);
    let mut b = ChartBuilder::on(area);
    b.margin(24)
        .margin_right(48)
        .x_label_area_size(90)
        .y_label_area_size(150);
    if let Some(c) = caption {
        b.caption(c, (FAMILY, CAPTION));
    }
    let mut chart = b.build_cartesian_2d(x0..x1, y0..y1).map_err(e)?;
    let fx = |v: &f64| axis_tick(*v, x1 - x0);
    let fy = |v: &f64| axis_tick(*v, y1 - y0);
    chart
        .configure_mesh()
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(xdesc)
        .y_desc(ydesc)
        .label_style((FAMILY, TICK))
        .axis_desc_style((FAMILY, DESC))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .x_labels(8)
        .y_labels(7)
        .draw()
        .map_err(e)?;
    for (label, pts, col) in curves {
        let style = col.stroke_width(4);
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), style))
            .map_err(e)?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 50, y)], style));
    }
    for m in marks {
        let style = m.2.stroke_width(3);
        let a = chart
            .draw_series(DashedLineSeries::new(
                vec![(m.1, y0), (m.1, y1)],
                18,
                10,
                style,
            ))
            .map_err(e)?;
        if legend_marks {
            a.label(m.0.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 50, y)], style));
        }
    }
    chart
        .configure_series_labels()
        .label_font((FAMILY, TICK))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .margin(16)
        .legend_area_size(60)
        .position(legend_pos)
        .draw()
        .map_err(e)?;
    Ok(())
}

fn loading(rows: &[CurveRow]) -> Vec<CurveRow> {
    let v: Vec<CurveRow> = rows.iter().filter(|r| r.phase == 1).copied().collect();
    if v.is_empty() {
        rows.to_vec()
    } else {
        v
    }
}

/// Stress–strain figure: σ1 − σ3 (MPa) and εv (%) vs ε1 (%), two panels, with σci, σcd and
/// peak marked when `analysis` is given. Writes STEM.png and STEM.svg.
pub fn stress_strain_figure(
    rows: &[CurveRow],
    analysis: Option<&CurveAnalysis>,
    title: &str,
    stem: &Path,
) -> Result<Vec<PathBuf>, AnalysisError> {
    let rows = loading(rows);
    let s = sign_of(analysis, &rows);
    let q: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (s * r.eps[0] * 100.0, s * r.deviatoric() / 1e6))
        .collect();
    let ev: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (s * r.eps[0] * 100.0, r.eps_v * 100.0))
        .collect();
    let marks = markers(analysis, s);
    let ylabel = if s > 0.0 {
        "σ1 − σ3 (MPa)"
    } else {
        "tensile stress (MPa)"
    };
    let d = draw_ss(&q, &ev, &marks, title, ylabel);
    both(stem, SIZE, |r| draw_generic(r, &d), |r| draw_generic(r, &d))
}

/// Everything a two-panel stress–strain drawing needs.
struct Ss<'a> {
    q: &'a [(f64, f64)],
    ev: &'a [(f64, f64)],
    marks: &'a [Marker],
    title: &'a str,
    ylabel: &'a str,
}

fn draw_ss<'a>(
    q: &'a [(f64, f64)],
    ev: &'a [(f64, f64)],
    marks: &'a [Marker],
    title: &'a str,
    ylabel: &'a str,
) -> Ss<'a> {
    Ss {
        q,
        ev,
        marks,
        title,
        ylabel,
    }
}

fn draw_generic<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, d: &Ss) -> R {
    root.fill(&WHITE).map_err(e)?;
    let (top, bottom) = root.split_vertically((SIZE.1 as f64 * 0.56) as u32);
    panel(
        &top,
        Some(d.title),
        "",
        d.ylabel,
        &[("σ1 − σ3".into(), d.q.to_vec(), C_MAIN)],
        d.marks,
        SeriesLabelPosition::LowerRight,
        true,
    )?;
    panel(
        &bottom,
        None,
        "axial strain ε1 (%)",
        "volumetric strain εv (%)",
        &[(
            "εv (compaction +)".into(),
            d.ev.to_vec(),
            RGBColor(60, 60, 60),
        )],
        d.marks,
        SeriesLabelPosition::LowerLeft,
        false,
    )
}

/// Cumulative crack counts (tensile, shear, total) vs ε1 (%), σci, σcd and peak marked. The
/// crack log is used when given, else the counters of `curve.csv`.
pub fn cracks_figure(
    rows: &[CurveRow],
    cracks: &[CrackEvent],
    analysis: Option<&CurveAnalysis>,
    title: &str,
    stem: &Path,
) -> Result<Vec<PathBuf>, AnalysisError> {
    let rows = loading(rows);
    let s = sign_of(analysis, &rows);
    let mut steps: Vec<(u64, CrackMode)> = cracks.iter().map(|c| (c.step, c.mode)).collect();
    steps.sort_by_key(|c| c.0);
    let first = rows.first().map(|r| r.step).unwrap_or(0);
    let base = rows
        .first()
        .map(|r| (r.cracks_tensile, r.cracks_shear))
        .unwrap_or((0, 0));
    let (mut t, mut sh, mut k) = (0u64, 0u64, 0usize);
    let mut ct = Vec::new();
    let mut cs = Vec::new();
    let mut call = Vec::new();
    for r in &rows {
        let (a, b) = if cracks.is_empty() {
            (
                r.cracks_tensile.saturating_sub(base.0),
                r.cracks_shear.saturating_sub(base.1),
            )
        } else {
            while k < steps.len() && steps[k].0 <= r.step {
                if steps[k].0 > first {
                    match steps[k].1 {
                        CrackMode::Tensile => t += 1,
                        CrackMode::Shear => sh += 1,
                    }
                }
                k += 1;
            }
            (t, sh)
        };
        let x = s * r.eps[0] * 100.0;
        ct.push((x, a as f64));
        cs.push((x, b as f64));
        call.push((x, (a + b) as f64));
    }
    let marks = markers(analysis, s);
    let curves = vec![
        ("total".to_string(), call, RGBColor(30, 30, 30)),
        ("tensile (mode I)".to_string(), ct, C_MAIN),
        ("shear (mode II)".to_string(), cs, RGBColor(170, 0, 170)),
    ];
    let (xl, yl) = ("axial strain ε1 (%)", "cracks (count)");
    let draw = |root: &DrawingArea<BitMapBackend, Shift>| -> R {
        single_panel(root, title, xl, yl, &curves, &marks)
    };
    let draw_svg = |root: &DrawingArea<SVGBackend, Shift>| -> R {
        single_panel(root, title, xl, yl, &curves, &marks)
    };
    both(stem, SIZE, draw, draw_svg)
}

/// Particles near a mid-plane, projected on it.
#[derive(Debug, Clone, PartialEq)]
pub struct MidplaneMap {
    /// In-plane coordinates (horizontal, vertical), m.
    pub xy: Vec<(f64, f64)>,
    /// Field values.
    pub values: Vec<f64>,
    /// Radii (for marker size), m.
    pub radius: Vec<f64>,
    /// Horizontal axis index (0 = x, 1 = y, 2 = z).
    pub h_axis: usize,
    /// Vertical axis index.
    pub v_axis: usize,
}

/// Selects the particles within `half_thickness` of the plane `pos[normal_axis] = coord`
/// (NaN values dropped). The vertical axis of the map is `v_axis` (use σ1's axis), the
/// horizontal one the remaining axis.
pub fn midplane_section(
    pos: &[Vec3],
    radius: &[f64],
    values: &[f64],
    normal_axis: usize,
    v_axis: usize,
    coord: f64,
    half_thickness: f64,
) -> MidplaneMap {
    let h_axis = (0..3)
        .find(|&k| k != normal_axis && k != v_axis)
        .unwrap_or(0);
    let mut m = MidplaneMap {
        xy: vec![],
        values: vec![],
        radius: vec![],
        h_axis,
        v_axis,
    };
    for i in 0..pos.len().min(values.len()) {
        if (pos[i][normal_axis] - coord).abs() <= half_thickness && values[i].is_finite() {
            m.xy.push((pos[i][h_axis], pos[i][v_axis]));
            m.values.push(values[i]);
            m.radius.push(radius.get(i).copied().unwrap_or(0.0));
        }
    }
    m
}

/// Viridis colour map (9 control points, linear interpolation), t ∈ [0, 1].
pub fn viridis(t: f64) -> RGBColor {
    const C: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * 8.0;
    let k = (t.floor() as usize).min(7);
    let f = t - k as f64;
    let l = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    RGBColor(
        l(C[k].0, C[k + 1].0),
        l(C[k].1, C[k + 1].1),
        l(C[k].2, C[k + 1].2),
    )
}

/// Colour range of a field: from the minimum to the 99th percentile (so a few outliers do
/// not wash the map out), over all the given value sets (a shared scale for side-by-side maps).
pub fn colour_range<'a>(sets: impl IntoIterator<Item = &'a [f64]>) -> (f64, f64) {
    let mut s: Vec<f64> = sets
        .into_iter()
        .flat_map(|v| v.iter().copied())
        .filter(|x| x.is_finite())
        .collect();
    if s.len() <= 20 {
        return range(s.iter().copied(), 0.0);
    }
    s.sort_by(|a, b| a.total_cmp(b));
    let lo = s[0];
    (
        lo,
        s[((s.len() - 1) as f64 * 0.99) as usize].max(lo + 1e-300),
    )
}

fn draw_map<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    m: &MidplaneMap,
    title: &str,
    label: &str,
    scale: Option<(f64, f64)>,
) -> R {
    root.fill(&WHITE).map_err(e)?;
    let names = ["x", "y", "z"];
    let (hx0, hx1) = range(m.xy.iter().map(|p| p.0), 0.03);
    let (vy0, vy1) = range(m.xy.iter().map(|p| p.1), 0.03);
    let (lo, hi) = scale.unwrap_or_else(|| colour_range([m.values.as_slice()]));
    let (w, h) = root.dim_in_pixel();
    let title_h = 90u32;
    let bar_w = 330u32;
    // Equal scale: size the plot box to the data aspect, then put the colour bar beside it.
    let (xa, ya) = (170u32, 100u32);
    let avail_w = (w - bar_w - xa - 60) as f64;
    let avail_h = (h - title_h - ya - 40) as f64;
    let aspect = (hx1 - hx0) / (vy1 - vy0);
    let (pw, ph) = if avail_w / avail_h > aspect {
        (avail_h * aspect, avail_h)
    } else {
        (avail_w, avail_w / aspect)
    };
    let box_w = pw as u32 + xa + 40;
    let box_h = ph as u32 + ya + 30;
    let used = box_w + bar_w;
    let pad_l = (w - used) / 2;
    let (_, rest) = root.split_horizontally(pad_l);
    let (left, rest) = rest.split_horizontally(box_w);
    let (bar, _) = rest.split_horizontally(bar_w);
    let area = left.margin(title_h, h - title_h - box_h, 0, 0);
    let tw = (title.chars().count() as f64 * CAPTION as f64 * 0.55) as i32;
    root.draw(&Text::new(
        title.to_string(),
        ((w as i32 - tw) / 2, 20),
        (FAMILY, CAPTION),
    ))
    .map_err(e)?;
    let mut chart = ChartBuilder::on(&area)
        .margin_right(30)
        .margin_top(20)
        .x_label_area_size(ya)
        .y_label_area_size(xa)
        .build_cartesian_2d(hx0..hx1, vy0..vy1)
        .map_err(e)?;
    let xd = format!("{} (m)", names[m.h_axis]);
    let yd = format!("{} (m)", names[m.v_axis]);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(xd.as_str())
        .y_desc(yd.as_str())
        .label_style((FAMILY, TICK))
        .axis_desc_style((FAMILY, DESC))
        .x_labels(5)
        .y_labels(8)
        .draw()
        .map_err(e)?;
    let px_per_m = chart.plotting_area().dim_in_pixel().0 as f64 / (hx1 - hx0);
    let mut order: Vec<usize> = (0..m.values.len()).collect();
    order.sort_by(|&a, &b| m.values[a].total_cmp(&m.values[b])); // high values on top
    chart
        .draw_series(order.iter().map(|&i| {
            let r = ((m.radius[i] * px_per_m).round() as i32).clamp(2, 40);
            let c = viridis((m.values[i] - lo) / (hi - lo));
            Circle::new(m.xy[i], r, c.filled())
        }))
        .map_err(e)?;
    // Colour bar.
    let bar = bar.margin(title_h + 70, h - title_h - box_h + ya, 40, 10);
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(10)
        .y_label_area_size(0)
        .right_y_label_area_size(150)
        .x_label_area_size(10)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(e)?;
    let fmt = |v: &f64| format_tick(*v, hi - lo);
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_label_formatter(&fmt)
        .label_style((FAMILY, TICK))
        .draw()
        .map_err(e)?;
    let n = 128;
    cb.draw_series((0..n).map(|k| {
        let a = lo + (hi - lo) * k as f64 / n as f64;
        let b = lo + (hi - lo) * (k + 1) as f64 / n as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            viridis((k as f64 + 0.5) / n as f64).filled(),
        )
    }))
    .map_err(e)?;
    cb.draw_series(std::iter::once(Rectangle::new(
        [(0.0, lo), (1.0, hi)],
        BLACK.stroke_width(2),
    )))
    .map_err(e)?;
    // Text on `root` is placed relative to its own origin.
    let (bx, by) = bar.get_base_pixel();
    let (rx, ry) = root.get_base_pixel();
    root.draw(&Text::new(
        label.to_string(),
        (bx - rx, by - ry - 60),
        (FAMILY, DESC),
    ))
    .map_err(e)?;
    Ok(())
}

/// Tick label of a linear axis: integers for spans above 20, else 1–3 decimals.
fn axis_tick(v: f64, span: f64) -> String {
    let v = if v.abs() < 1e-12 * span.abs().max(1e-300) {
        0.0
    } else {
        v
    };
    if span > 20.0 {
        format!("{v:.0}")
    } else if span > 2.0 {
        format!("{v:.1}")
    } else if span > 0.2 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

/// Tick label with a precision adapted to the span (scientific below 1e-2).
fn format_tick(v: f64, span: f64) -> String {
    if span.abs() < 1e-2 || v.abs() >= 1e4 {
        format!("{v:.2e}")
    } else if span < 1.0 {
        format!("{v:.3}")
    } else {
        format!("{v:.1}")
    }
}

/// Map of a scalar field on a mid-plane section (see [`midplane_section`]), coloured with a
/// colour bar labelled `label`. Writes STEM.png and STEM.svg.
pub fn midplane_figure(
    map: &MidplaneMap,
    title: &str,
    label: &str,
    stem: &Path,
) -> Result<Vec<PathBuf>, AnalysisError> {
    both(
        stem,
        SIZE,
        |r| draw_map(r, map, title, label, None),
        |r| draw_map(r, map, title, label, None),
    )
}

/// Concentration index vs stress (% of peak), threshold and onset marked.
pub fn localization_figure(
    onset: &LocalizationOnset,
    title: &str,
    stem: &Path,
) -> Result<Vec<PathBuf>, AnalysisError> {
    let pre: Vec<(f64, f64)> = onset
        .frames
        .iter()
        .filter(|f| f.pre_peak && f.index.is_finite())
        .map(|f| (f.frac_of_peak * 100.0, f.index))
        .collect();
    let mut marks = Vec::new();
    if let Some(o) = onset.onset {
        marks.push(Marker(
            format!("onset at {:.1}% of peak", o.frac_of_peak * 100.0),
            o.frac_of_peak * 100.0,
            C_PEAK,
        ));
    }
    let thr: Vec<(f64, f64)> = if pre.is_empty() {
        vec![]
    } else {
        let (a, b) = range(pre.iter().map(|p| p.0), 0.0);
        vec![(a, onset.threshold), (b, onset.threshold)]
    };
    let curves = vec![
        ("index (pre-peak increments)".to_string(), pre, C_MAIN),
        ("threshold".to_string(), thr, C_CD),
    ];
    let (xl, yl) = ("stress (% of peak)", "share of top 10% particles");
    let draw = |root: &DrawingArea<BitMapBackend, Shift>| -> R {
        single_panel(root, title, xl, yl, &curves, &marks)
    };
    let draw_svg = |root: &DrawingArea<SVGBackend, Shift>| -> R {
        single_panel(root, title, xl, yl, &curves, &marks)
    };
    both(stem, SIZE, draw, draw_svg)
}
