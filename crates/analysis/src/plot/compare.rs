//! Side-by-side figures of one specimen under several methods (`saxum compare`):
//!
//! * `compare_stress_strain` — σ1 − σ3 (MPa) and εv (%) against ε1 (%), one curve per method,
//!   each method's peak marked;
//! * `compare_localization` — the strain concentration index against the stress in % of each
//!   method's own peak, with each method's onset threshold;
//! * `compare_maps` — mid-plane maps, one column per method, one row per field: damage (DEM:
//!   the broken-bond fraction of each particle; GPD: D) and the cumulative deviatoric strain
//!   of the same strain code, each row on one colour scale shared by its maps;
//! * `compare_overview` — the curves and the index on top, the maps below: one figure that
//!   shows where the methods agree and where they differ.

use super::*;
use crate::report::{FieldMap, LocalizationSummary};

/// One method's results, as the report of its run folder gives them.
pub struct CompareRun<'a> {
    /// Column label (the method block's label).
    pub label: &'a str,
    /// Its `curve.csv` rows.
    pub rows: &'a [CurveRow],
    /// Its curve analysis.
    pub curve: Option<&'a CurveAnalysis>,
    /// Its localization index and onset.
    pub localization: Option<&'a LocalizationSummary>,
    /// Its mid-plane fields.
    pub maps: &'a [FieldMap],
}

const PALETTE: [RGBColor; 4] = [
    RGBColor(20, 60, 170),
    RGBColor(200, 60, 0),
    RGBColor(0, 140, 70),
    RGBColor(140, 0, 160),
];

fn colour(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// The map rows: (field name in the run's report, row title, colour-bar label).
const MAP_ROWS: [(&str, &str, &str); 2] = [
    ("damage_midplane", "damage", "damage"),
    (
        "strain_final_midplane",
        "cumulative deviatoric strain",
        "ε_dev",
    ),
];

struct Series {
    q: Vec<Curve>,
    ev: Vec<Curve>,
    peaks: Vec<Marker>,
    index: Vec<Curve>,
    onsets: Vec<Marker>,
}

fn series(runs: &[CompareRun]) -> Series {
    let mut s = Series {
        q: vec![],
        ev: vec![],
        peaks: vec![],
        index: vec![],
        onsets: vec![],
    };
    for (k, r) in runs.iter().enumerate() {
        let rows = loading(r.rows);
        let sg = sign_of(r.curve, &rows);
        let c = colour(k);
        s.q.push((
            r.label.to_string(),
            rows.iter()
                .map(|x| (sg * x.eps[0] * 100.0, sg * x.deviatoric() / 1e6))
                .collect(),
            c,
        ));
        s.ev.push((
            r.label.to_string(),
            rows.iter()
                .map(|x| (sg * x.eps[0] * 100.0, x.eps_v * 100.0))
                .collect(),
            c,
        ));
        if let Some(a) = r.curve {
            s.peaks.push(Marker(
                format!("{} peak {:.1} MPa", r.label, a.peak.stress / 1e6),
                sg * a.peak.eps1 * 100.0,
                c,
            ));
        }
        if let Some(l) = r.localization {
            s.index.push((
                format!("{} index", r.label),
                l.onset
                    .frames
                    .iter()
                    .filter(|f| f.pre_peak && f.index.is_finite())
                    .map(|f| (f.frac_of_peak * 100.0, f.index))
                    .collect(),
                c,
            ));
            if let Some(o) = l.onset.onset {
                s.onsets.push(Marker(
                    format!("{} onset {:.0}% of peak", r.label, o.frac_of_peak * 100.0),
                    o.frac_of_peak * 100.0,
                    c,
                ));
            }
        }
    }
    s
}

fn filled<DB: DrawingBackend>(r: &DrawingArea<DB, Shift>) -> R {
    r.fill(&WHITE).map_err(e)
}

fn draw_curves<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, s: &Series, title: &str) -> R {
    let (_, h) = area.dim_in_pixel();
    let (top, bottom) = area.split_vertically((h as f64 * 0.56) as u32);
    panel(
        &top,
        Some(title),
        "",
        "σ1 − σ3 (MPa)",
        &s.q,
        &s.peaks,
        SeriesLabelPosition::LowerRight,
        true,
    )?;
    panel(
        &bottom,
        None,
        "axial strain ε1 (%)",
        "volumetric strain εv (%)",
        &s.ev,
        &s.peaks,
        SeriesLabelPosition::LowerLeft,
        false,
    )
}

fn draw_index<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, s: &Series, title: &str) -> R {
    if s.index.iter().all(|c| c.1.is_empty()) {
        area.draw(&Text::new(
            "no localization index (no strain snapshots)".to_string(),
            (60, 80),
            (FAMILY, DESC),
        ))
        .map_err(e)?;
        return Ok(());
    }
    panel(
        area,
        Some(title),
        "stress (% of the method's peak)",
        "share of top 10% particles",
        &s.index,
        &s.onsets,
        SeriesLabelPosition::UpperLeft,
        true,
    )
}

/// The map sections and shared scales: per row, (row title, colour label, scale, per run
/// the section or None when that run has no such field).
type MapGrid = Vec<(
    String,
    String,
    (f64, f64),
    Vec<(String, Option<MidplaneMap>)>,
)>;

fn map_grid(runs: &[CompareRun]) -> MapGrid {
    MAP_ROWS
        .iter()
        .map(|(name, title, label)| {
            let cells: Vec<(String, Option<MidplaneMap>)> = runs
                .iter()
                .map(|r| {
                    let m = r.maps.iter().find(|m| m.name == *name);
                    let t = m.map(|m| m.title.clone()).unwrap_or_default();
                    let head = if t.is_empty() {
                        r.label.to_string()
                    } else {
                        format!("{}: {t}", r.label)
                    };
                    (head, m.map(FieldMap::section))
                })
                .collect();
            let scale = colour_range(
                cells
                    .iter()
                    .filter_map(|(_, m)| m.as_ref().map(|m| m.values.as_slice())),
            );
            (title.to_string(), label.to_string(), scale, cells)
        })
        .collect()
}

fn draw_maps<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, grid: &MapGrid) -> R {
    let rows = area.split_evenly((grid.len().max(1), 1));
    for ((title, label, scale, cells), row) in grid.iter().zip(rows) {
        let cols = row.split_evenly((1, cells.len().max(1)));
        for ((head, m), cell) in cells.iter().zip(cols) {
            match m {
                Some(m) if !m.values.is_empty() => draw_map(&cell, m, head, label, Some(*scale))?,
                _ => {
                    cell.fill(&WHITE).map_err(e)?;
                    cell.draw(&Text::new(
                        format!("{head}: no {title} map (none in the run: no snapshots, or the field is zero everywhere)"),
                        (40, 80),
                        (FAMILY, DESC),
                    ))
                    .map_err(e)?;
                }
            }
        }
    }
    Ok(())
}

/// Height of the overview's top row (curves and index), px.
const OVERVIEW_TOP: u32 = 1200;

fn draw_overview<DB: DrawingBackend>(
    r: &DrawingArea<DB, Shift>,
    s: &Series,
    grid: &MapGrid,
    t_ss: &str,
    t_ix: &str,
) -> R {
    r.fill(&WHITE).map_err(e)?;
    let (w, _) = r.dim_in_pixel();
    let (top, bottom) = r.split_vertically(OVERVIEW_TOP);
    let (left, right) = top.split_horizontally(w / 2);
    draw_curves(&left, s, t_ss)?;
    draw_index(&right, s, t_ix)?;
    draw_maps(&bottom, grid)
}

/// Writes the four comparison figures (PNG and SVG) into `dir`; `title` heads them.
pub fn compare_figures(
    runs: &[CompareRun],
    title: &str,
    dir: &Path,
) -> Result<Vec<PathBuf>, AnalysisError> {
    let s = series(runs);
    let grid = map_grid(runs);
    let mut out = Vec::new();
    let t_ss = format!("{title}: stress–strain");
    out.extend(both(
        &dir.join("compare_stress_strain"),
        SIZE,
        |r| filled(r).and_then(|_| draw_curves(r, &s, &t_ss)),
        |r| filled(r).and_then(|_| draw_curves(r, &s, &t_ss)),
    )?);
    let t_ix = format!("{title}: localization index");
    out.extend(both(
        &dir.join("compare_localization"),
        SIZE,
        |r| filled(r).and_then(|_| draw_index(r, &s, &t_ix)),
        |r| filled(r).and_then(|_| draw_index(r, &s, &t_ix)),
    )?);
    let cols = runs.len().max(1) as u32;
    let map_size = (1300 * cols, 1000 * grid.len() as u32);
    out.extend(both(
        &dir.join("compare_maps"),
        map_size,
        |r| draw_maps(r, &grid),
        |r| draw_maps(r, &grid),
    )?);
    let size = (map_size.0.max(2600), OVERVIEW_TOP + map_size.1);
    out.extend(both(
        &dir.join("compare_overview"),
        size,
        |r| draw_overview(r, &s, &grid, &t_ss, &t_ix),
        |r| draw_overview(r, &s, &grid, &t_ss, &t_ix),
    )?);
    Ok(out)
}
