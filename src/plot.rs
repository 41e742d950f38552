//! Figures as SVG through plotters' SVG backend: text is written as SVG `<text>`, so no
//! font is needed to make them, and the bytes are the same on every run.

use crate::math::Real;
use plotters::prelude::*;

/// Colours of the series, in order (colour-blind-safe, Okabe–Ito).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 0, 0),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 158, 115),
    RGBColor(213, 94, 0),
    RGBColor(0, 114, 178),
    RGBColor(204, 121, 167),
    RGBColor(120, 120, 120),
];

/// One curve or set of markers: (x, y, error) points.
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points (x, y, error bar half-height; 0 for none). NaN y values are skipped.
    pub points: Vec<(Real, Real, Real)>,
    /// Index into [`PALETTE`].
    pub colour: usize,
    /// Join the points with a line.
    pub line: bool,
    /// Dashed line.
    pub dashed: bool,
    /// Draw markers: filled or open circles.
    pub markers: Option<bool>,
}

/// One panel of a figure.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// x-axis label, with units.
    pub x_label: String,
    /// y-axis label, with units.
    pub y_label: String,
    /// The series.
    pub series: Vec<Series>,
    /// Vertical guide lines at these x (with colour index).
    pub guides: Vec<(Real, usize)>,
}

fn range(values: impl Iterator<Item = Real>) -> (Real, Real) {
    let (mut lo, mut hi) = (Real::MAX, Real::MIN);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-300 {
        return (
            lo - 0.5 * lo.abs().max(1e-12),
            hi + 0.5 * hi.abs().max(1e-12),
        );
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Renders panels in a grid of `cols` columns, each `w × h` pixels, as an SVG string.
pub fn render(panels: &[Panel], cols: usize, w: u32, h: u32) -> Result<String, String> {
    let rows = panels.len().div_ceil(cols);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (w * cols as u32, h * rows as u32))
            .into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let areas = root.split_evenly((rows, cols));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            draw_panel(panel, area).map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

fn draw_panel<DB: DrawingBackend>(
    p: &Panel,
    area: &DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let xs = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.0))
        .chain(p.guides.iter().map(|g| g.0));
    let (x0, x1) = range(xs);
    let ys = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().flat_map(|q| [q.1 - q.2, q.1 + q.2]));
    let (y0, y1) = range(ys);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_labels(6)
        .y_labels(6)
        .light_line_style(WHITE)
        .label_style(("sans-serif", 12))
        .draw()?;
    for &(x, c) in &p.guides {
        let col = PALETTE[c % PALETTE.len()];
        chart.draw_series(DashedLineSeries::new(
            vec![(x, y0), (x, y1)],
            4,
            4,
            col.mix(0.6).stroke_width(1),
        ))?;
    }
    for s in &p.series {
        let col = PALETTE[s.colour % PALETTE.len()];
        let pts: Vec<(Real, Real)> = s
            .points
            .iter()
            .filter(|q| q.1.is_finite())
            .map(|q| (q.0, q.1))
            .collect();
        if s.line && s.dashed {
            chart.draw_series(DashedLineSeries::new(
                pts.clone(),
                6,
                4,
                col.stroke_width(2),
            ))?;
        } else if s.line {
            chart.draw_series(LineSeries::new(pts.clone(), col.stroke_width(2)))?;
        }
        let bars: Vec<&(Real, Real, Real)> = s
            .points
            .iter()
            .filter(|q| q.1.is_finite() && q.2 > 0.0)
            .collect();
        chart.draw_series(bars.iter().map(|q| {
            ErrorBar::new_vertical(q.0, q.1 - q.2, q.1, q.1 + q.2, col.stroke_width(1), 6)
        }))?;
        let anno = match s.markers {
            Some(filled) => {
                let style = if filled {
                    col.filled()
                } else {
                    col.stroke_width(2)
                };
                chart.draw_series(pts.iter().map(|&q| Circle::new(q, 4, style)))?
            }
            None => chart.draw_series(std::iter::empty::<Circle<(Real, Real), i32>>())?,
        };
        if !s.label.is_empty() {
            let dashed = s.dashed;
            anno.label(s.label.as_str()).legend(move |(x, y)| {
                if dashed {
                    PathElement::new(vec![(x, y), (x + 8, y)], col.stroke_width(2))
                } else {
                    PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2))
                }
            });
        }
    }
    if p.series.iter().any(|s| !s.label.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 11))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
    }
    Ok(())
}
