//! Figures as SVG through plotters' SVG backend: text is written as SVG `<text>`, so no
//! font is needed to make them, and the bytes are the same on every run.
//!
//! Print quality: the figure is drawn at [`SUB`] times its size and shown at its size
//! through the SVG's `viewBox`, so coordinates fall on quarter pixels, not whole ones;
//! text is at least 8 pt when the figure is printed 7 in wide; dashed curves are one
//! path with a `stroke-dasharray`, not hundreds of segments; each panel's legend sits in
//! a strip below its axes, clear of the data, and shows each series' line style and
//! marker (open or filled, circle, triangle or square); tick labels carry no needless
//! decimals (degrees read "20", not "20.0").

use crate::math::Real;
use plotters::prelude::*;

/// Colours of the series, in order (colour-blind-safe: Okabe–Ito, then Tol's muted
/// wine, olive and indigo, so that ten series have ten colours).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(0, 0, 0),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 158, 115),
    RGBColor(213, 94, 0),
    RGBColor(0, 114, 178),
    RGBColor(204, 121, 167),
    RGBColor(120, 120, 120),
    RGBColor(136, 34, 85),
    RGBColor(51, 34, 136),
];

/// The drawing's scale over the shown size: coordinates to 1/`SUB` pixel.
pub const SUB: u32 = 4;

/// Text height in shown pixels per shown pixel of figure width: 8 pt on a figure
/// printed 7 in wide (8/72 in of 7 in).
const PRINT_TEXT: f64 = 8.0 / 72.0 / 7.0;

/// Opacities that mark a stroke as dashed in the backend's output, replaced by a
/// `stroke-dasharray` afterwards (the backend cannot dash a path itself): a series' and
/// a guide's.
const DASH_MARK: f64 = 0.997;
const GUIDE_MARK: f64 = 0.603;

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
    /// Draw markers: filled or open.
    pub markers: Option<bool>,
    /// The markers' shape.
    pub shape: Shape,
}

/// A marker's shape.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Shape {
    /// A circle.
    #[default]
    Circle,
    /// A triangle, point up.
    Triangle,
    /// A square.
    Square,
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
    /// A smaller panel drawn in this one's upper right corner.
    pub inset: Option<Box<Panel>>,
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

/// A tick label with as many decimals as ticks `step` apart need, trailing zeros cut.
pub fn tick(v: Real, step: Real) -> String {
    let decimals = if step > 0.0 && step.is_finite() {
        (-step.log10()).ceil().max(0.0) as usize
    } else {
        3
    };
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// Sizes in drawn pixels for a figure `width` shown pixels wide.
#[derive(Clone, Copy)]
struct Sizes {
    /// Tick, legend and axis text.
    text: u32,
    /// Panel titles.
    title: u32,
    /// One shown pixel.
    px: f64,
}

impl Sizes {
    /// `scale` shrinks margins, markers and strokes (an inset's), never the text below
    /// its print size.
    fn of(width: u32, scale: f64) -> Sizes {
        let text = (width as f64 * PRINT_TEXT).ceil();
        Sizes {
            text: (text * SUB as f64).round() as u32,
            title: (1.15 * text * SUB as f64).round() as u32,
            px: SUB as f64 * scale,
        }
    }
    fn u(&self, shown: f64) -> u32 {
        (shown * self.px).round() as u32
    }
    fn i(&self, shown: f64) -> i32 {
        (shown * self.px).round() as i32
    }
}

/// Renders panels in a grid of `cols` columns, each `w × h` pixels, as an SVG string.
pub fn render(panels: &[Panel], cols: usize, w: u32, h: u32) -> Result<String, String> {
    let rows = panels.len().div_ceil(cols);
    let (tw, th) = (w * cols as u32, h * rows as u32);
    let sizes = Sizes::of(tw, 1.0);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (tw * SUB, th * SUB)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let areas = root.split_evenly((rows, cols));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            draw_panel(panel, area, sizes).map_err(|e| e.to_string())?;
            if let Some(inset) = &panel.inset {
                let (pw, ph) = area.dim_in_pixel();
                let sub = area.clone().shrink(
                    ((0.52 * pw as f64) as u32, (0.1 * ph as f64) as u32),
                    ((0.46 * pw as f64) as u32, (0.44 * ph as f64) as u32),
                );
                sub.fill(&WHITE).map_err(|e| e.to_string())?;
                draw_panel(inset, &sub, Sizes::of(tw, 0.8)).map_err(|e| e.to_string())?;
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(finish_svg(&buf, tw, th))
}

/// Shows the drawing at its size (the `viewBox` keeps the drawn coordinates) and turns
/// the marked strokes into dashed ones.
fn finish_svg(svg: &str, tw: u32, th: u32) -> String {
    let drawn = format!(r#"width="{}" height="{}""#, tw * SUB, th * SUB);
    let shown = format!(r#"width="{tw}" height="{th}""#);
    let dash = format!(r#"stroke-dasharray="{},{}""#, 6 * SUB, 4 * SUB);
    let guide = format!(
        r#"opacity="0.6" stroke-dasharray="{},{}""#,
        4 * SUB,
        4 * SUB
    );
    svg.replacen(&drawn, &shown, 1)
        .replace(&format!(r#"opacity="{DASH_MARK}""#), &dash)
        .replace(&format!(r#"opacity="{GUIDE_MARK}""#), &guide)
}

/// Draws one panel: axes, guides, series, and a legend strip below them.
fn draw_panel<DB: DrawingBackend>(
    p: &Panel,
    area: &DrawingArea<DB, plotters::coord::Shift>,
    z: Sizes,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let labelled: Vec<&Series> = p.series.iter().filter(|s| !s.label.is_empty()).collect();
    let (_, ah) = area.dim_in_pixel();
    let per_row = 2;
    let line_h = (1.5 * z.text as f64).round() as u32;
    let legend_h = if labelled.is_empty() {
        0
    } else {
        labelled.len().div_ceil(per_row) as u32 * line_h + z.u(6.0)
    };
    let (plot_area, legend_area) = area.split_vertically(ah.saturating_sub(legend_h));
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
    let mut chart = ChartBuilder::on(&plot_area)
        .caption(&p.title, ("sans-serif", z.title))
        .margin(z.u(8.0))
        .x_label_area_size(2 * z.text + z.u(8.0))
        .y_label_area_size(4 * z.text + z.u(8.0))
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let (xstep, ystep) = ((x1 - x0) / 6.0, (y1 - y0) / 6.0);
    let xf = |v: &Real| tick(*v, xstep);
    let yf = |v: &Real| tick(*v, ystep);
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .light_line_style(WHITE)
        .axis_style(BLACK.stroke_width(z.u(1.0)))
        .label_style(("sans-serif", z.text))
        .axis_desc_style(("sans-serif", z.text))
        .draw()?;
    for &(x, c) in &p.guides {
        let col = PALETTE[c % PALETTE.len()];
        chart.draw_series(LineSeries::new(
            vec![(x, y0), (x, y1)],
            col.mix(GUIDE_MARK).stroke_width(z.u(1.0)),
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
        if s.line {
            chart.draw_series(LineSeries::new(pts.clone(), stroke(col, s.dashed, z)))?;
        }
        let bars: Vec<&(Real, Real, Real)> = s
            .points
            .iter()
            .filter(|q| q.1.is_finite() && q.2 > 0.0)
            .collect();
        chart.draw_series(bars.iter().map(|q| {
            ErrorBar::new_vertical(
                q.0,
                q.1 - q.2,
                q.1,
                q.1 + q.2,
                col.stroke_width(z.u(1.0)),
                z.u(6.0),
            )
        }))?;
        if let Some(filled) = s.markers {
            for &q in &pts {
                draw_marker(chart.plotting_area(), q, s.shape, filled, col, z)?;
            }
        }
    }
    draw_legend(&legend_area, &labelled, per_row, line_h, z)
}

/// The legend strip: the labelled series, `per_row` to a row of height `line_h`, each
/// its line sample, marker and label.
fn draw_legend<DB: DrawingBackend>(
    legend_area: &DrawingArea<DB, plotters::coord::Shift>,
    labelled: &[&Series],
    per_row: usize,
    line_h: u32,
    z: Sizes,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for (k, s) in labelled.iter().enumerate() {
        let (aw, _) = legend_area.dim_in_pixel();
        let col_w = (aw / per_row as u32) as i32;
        let x = z.i(12.0) + (k % per_row) as i32 * col_w;
        let y = (k / per_row) as i32 * line_h as i32 + (line_h / 2) as i32;
        let col = PALETTE[s.colour % PALETTE.len()];
        let sample = z.i(30.0);
        if s.line {
            legend_area.draw(&PathElement::new(
                vec![(x, y), (x + sample, y)],
                stroke(col, s.dashed, z),
            ))?;
        }
        if let Some(filled) = s.markers {
            draw_marker(legend_area, (x + sample / 2, y), s.shape, filled, col, z)?;
        }
        legend_area.draw(&Text::new(
            s.label.clone(),
            (x + sample + z.i(8.0), y - z.text as i32 / 2),
            ("sans-serif", z.text).into_font().color(&BLACK),
        ))?;
    }
    Ok(())
}

/// A series' line: solid, or marked to become dashed.
fn stroke(col: RGBColor, dashed: bool, z: Sizes) -> ShapeStyle {
    if dashed {
        col.mix(DASH_MARK).stroke_width(z.u(2.0))
    } else {
        col.stroke_width(z.u(2.0))
    }
}

/// Draws a marker at `at` (data or pixel coordinates of `area`), open or filled.
fn draw_marker<DB: DrawingBackend, CT: plotters::coord::CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    at: CT::From,
    shape: Shape,
    filled: bool,
    col: RGBColor,
    z: Sizes,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    CT::From: Clone,
{
    let style = if filled {
        col.filled()
    } else {
        col.stroke_width(z.u(1.5))
    };
    let r = z.i(4.5);
    match shape {
        Shape::Circle => area.draw(&(EmptyElement::at(at) + Circle::new((0, 0), r as u32, style))),
        Shape::Triangle => {
            let corners = vec![(0, -r - 1), (r + 1, r), (-r - 1, r)];
            if filled {
                area.draw(&(EmptyElement::at(at) + Polygon::new(corners, style)))
            } else {
                let mut closed = corners.clone();
                closed.push(corners[0]);
                area.draw(&(EmptyElement::at(at) + PathElement::new(closed, style)))
            }
        }
        // Outlines as paths: the backend writes a rectangle's outline without its width.
        Shape::Square if !filled => area.draw(
            &(EmptyElement::at(at)
                + PathElement::new(vec![(-r, -r), (r, -r), (r, r), (-r, r), (-r, -r)], style)),
        ),
        Shape::Square => {
            area.draw(&(EmptyElement::at(at) + Rectangle::new([(-r, -r), (r, r)], style)))
        }
    }
}
