//! Minimal line plots to SVG (plotters, SVG backend only: no fonts or system libraries), and
//! the one panel builder the arena, the reproduction and the demo share.
//!
//! Input: panels of named (x, y) series, in the caller's units (the axis labels say which);
//! output: one SVG file with the panels stacked, 900 px wide and 260 px per panel. Series are
//! built from rows with [`series`] (decimated to a point budget), panels with [`Panel::new`]
//! or, one per body axis p, q, r, with [`per_axis`]. Non-finite points are ignored for the
//! axis ranges.

use plotters::prelude::*;
use std::path::Path;

/// One named line.
pub struct Series<'a> {
    pub name: &'a str,
    pub points: Vec<(f64, f64)>,
}

/// One panel with its title and y label.
pub struct Panel<'a> {
    pub title: String,
    pub y_label: &'a str,
    pub series: Vec<Series<'a>>,
}

impl<'a> Panel<'a> {
    pub fn new(title: impl Into<String>, y_label: &'a str, series: Vec<Series<'a>>) -> Self {
        Self {
            title: title.into(),
            y_label,
            series,
        }
    }
}

/// A plot that could not be drawn or written (the backend's message).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct PlotError(pub String);

fn plot_err(e: impl std::fmt::Display) -> PlotError {
    PlotError(e.to_string())
}

/// The line `name` through `xy(row)` for every row, decimated to at most `max_points`.
pub fn series<'a, R>(
    name: &'a str,
    rows: &[R],
    max_points: usize,
    xy: impl Fn(&R) -> (f64, f64),
) -> Series<'a> {
    Series {
        name,
        points: decimate(rows.iter().map(xy).collect(), max_points),
    }
}

/// One panel per body axis, `panel(i)` for i = 0, 1, 2 (p, q, r).
pub fn per_axis<'a>(panel: impl Fn(usize) -> Panel<'a>) -> Vec<Panel<'a>> {
    (0..3).map(panel).collect()
}

const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// Keep at most `n` evenly spaced points.
pub fn decimate(points: Vec<(f64, f64)>, n: usize) -> Vec<(f64, f64)> {
    if points.len() <= n {
        return points;
    }
    let step = points.len().div_ceil(n);
    points.into_iter().step_by(step).collect()
}

/// Write the panels, stacked vertically, to `path` (SVG).
pub fn write_svg(path: &Path, x_label: &str, panels: &[Panel]) -> Result<(), PlotError> {
    let h = 260 * panels.len() as u32;
    let root = SVGBackend::new(path, (900, h)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for s in &panel.series {
            for &(x, y) in &s.points {
                if x.is_finite() && y.is_finite() {
                    x0 = x0.min(x);
                    x1 = x1.max(x);
                    y0 = y0.min(y);
                    y1 = y1.max(y);
                }
            }
        }
        if !(x0 < x1) {
            (x0, x1) = (0.0, 1.0);
        }
        if !(y0 < y1) {
            (y0, y1) = (y0.min(0.0) - 1.0, y1.max(0.0) + 1.0);
        }
        let pad = 0.05 * (y1 - y0);
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(panel.y_label)
            .draw()
            .map_err(plot_err)?;
        for (i, s) in panel.series.iter().enumerate() {
            let c = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), c.stroke_width(1)))
                .map_err(plot_err)?
                .label(s.name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)
}
