//! Figures as SVG through plotters' SVG backend: text is written as SVG `<text>`, so no
//! font is needed to make them, and the bytes are the same on every run.
//!
//! Print quality: each panel is laid out to be printed one column, [`COLUMN_CM`] wide,
//! with its text at [`TEXT_PT`] (titles [`TITLE_PT`]) there, so a two-column figure
//! printed across a page (17 cm) has 8 pt text and a one-panel figure printed in a
//! column has it too (issue #40; `tests/figures_print.rs` checks the committed figures
//! against 7 pt at 17 cm, their text boxes against each other and against the
//! figure's edges, and their panels' shape). Layout makes room for text by estimate,
//! each character [`GLYPH_EM`] em wide: axis label areas fit their tick labels, there
//! are as many ticks as fit, the title has its own strip above the axes, and the legend
//! strip below them has as many columns as its entries fit (the same rows for every
//! panel, so that the axes of a row of panels line up). The figure is drawn at [`SUB`]
//! times its size and shown at its size through the SVG's `viewBox`, so coordinates
//! fall on quarter pixels; dashed curves are one path with a `stroke-dasharray`, not
//! hundreds of segments; each legend entry shows its series' line style and marker
//! (open or filled, circle, triangle, square or diamond); tick labels carry no needless
//! decimals (degrees read "20", not "20.0"). The SVG's `<desc>` names its panel grid.

use crate::math::Real;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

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

/// The printed width of one panel: a journal's single column, in cm.
pub const COLUMN_CM: f64 = 8.5;

/// Tick, legend, axis and note text in points, a panel printed [`COLUMN_CM`] wide.
pub const TEXT_PT: f64 = 8.0;

/// Panel titles in points, a panel printed [`COLUMN_CM`] wide.
pub const TITLE_PT: f64 = 9.0;

/// The advance of one character in em, for laying out text without a font: wider than
/// the average of the sans-serif faces a viewer substitutes (DejaVu Sans, the widest
/// common one, averages about 0.55 em over lower-case letters and 0.64 em over digits,
/// 0.32 em for a space or a point), so that what fits by estimate fits in print.
pub const GLYPH_EM: f64 = 0.6;

/// plotters' SVG backend writes a font's `font-size` as the size asked of it / 1.24,
/// so sizes are asked 1.24 times the em they are to have.
const PLOTTERS_EM: f64 = 1.24;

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
    /// A diamond half as large again as the other shapes: a reference point's, drawn
    /// last so that markers on or near it stay visible inside it.
    Diamond,
}

/// A horizontal band across the axes (an equivalence margin), shaded behind the data.
#[derive(Clone, Debug, Default)]
pub struct Band {
    /// Its lower and upper y.
    pub y: (Real, Real),
    /// Legend text (none when empty).
    pub label: String,
}

/// Which side of its point a [`Note`] is written on, centred on the point's height.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Side {
    /// To the right, starting just clear of the marker.
    #[default]
    Right,
    /// To the left, ending just clear of the marker.
    Left,
}

/// Text beside one data point, naming it.
#[derive(Clone, Debug, Default)]
pub struct Note {
    /// The point (x, y) in data coordinates.
    pub at: (Real, Real),
    /// What it says.
    pub text: String,
    /// Where it goes.
    pub side: Side,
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
    /// Horizontal bands, shaded behind everything else.
    pub bands: Vec<Band>,
    /// Text beside data points.
    pub notes: Vec<Note>,
    /// A smaller panel drawn in this one's upper right corner.
    pub inset: Option<Box<Panel>>,
    /// The x values (points, notes, guides) are log10 of the quantity shown: ticks
    /// are evenly spaced in the log and labelled with the quantity itself.
    pub x_log10: bool,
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

/// `v` to `digits` significant digits, trailing zeros cut (a log axis's tick label).
fn significant(v: Real, digits: i32) -> String {
    if !(v.is_finite() && v > 0.0) {
        return tick(v, 1.0);
    }
    let step = 10.0_f64.powi(v.log10().floor() as i32 + 1 - digits);
    tick((v / step).round() * step, step)
}

/// Sizes in drawn pixels for a panel `width` shown pixels wide.
#[derive(Clone, Copy)]
struct Sizes {
    /// Tick, legend, axis and note text: the size asked of plotters.
    text: u32,
    /// Panel titles: the size asked of plotters.
    title: u32,
    /// The em of `text`, as written in the SVG.
    em: f64,
    /// One shown pixel.
    px: f64,
}

impl Sizes {
    /// `scale` shrinks margins, markers and strokes (an inset's), never the text below
    /// its print size.
    fn of(width: u32, scale: f64) -> Sizes {
        // Drawn pixels per printed point, the panel printed one column wide.
        let per_pt = (width * SUB) as f64 / (COLUMN_CM / 2.54 * 72.0);
        let text = (TEXT_PT * per_pt * PLOTTERS_EM).ceil();
        Sizes {
            text: text as u32,
            title: (TITLE_PT * per_pt * PLOTTERS_EM).ceil() as u32,
            em: text / PLOTTERS_EM,
            px: SUB as f64 * scale,
        }
    }
    fn u(&self, shown: f64) -> u32 {
        (shown * self.px).round() as u32
    }
    fn i(&self, shown: f64) -> i32 {
        (shown * self.px).round() as i32
    }
    /// `n` em of text, in drawn pixels.
    fn ems(&self, n: f64) -> u32 {
        (n * self.em).ceil() as u32
    }
    /// The estimated width of `s` in text of this size, in drawn pixels.
    fn width_of(&self, s: &str) -> u32 {
        (s.chars().count() as f64 * GLYPH_EM * self.em).ceil() as u32
    }
    /// The height of one legend row.
    fn line_h(&self) -> u32 {
        self.ems(1.5)
    }
}

/// Renders panels in a grid of `cols` columns, each `w × h` pixels, as an SVG string.
/// Each panel is laid out to print [`COLUMN_CM`] wide.
pub fn render(panels: &[Panel], cols: usize, w: u32, h: u32) -> Result<String, String> {
    let rows = panels.len().div_ceil(cols);
    let (tw, th) = (w * cols as u32, h * rows as u32);
    let sizes = Sizes::of(w, 1.0);
    // Every panel's legend strip as tall as the tallest, so that axes line up.
    let legend_rows = panels
        .iter()
        .map(|p| legend_grid(p, w * SUB, sizes).1)
        .max()
        .unwrap_or(0);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (tw * SUB, th * SUB)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let areas = root.split_evenly((rows, cols));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            draw_panel(panel, area, sizes, legend_rows).map_err(|e| e.to_string())?;
            if let Some(inset) = &panel.inset {
                let (pw, ph) = area.dim_in_pixel();
                let sub = area.clone().shrink(
                    ((0.5 * pw as f64) as u32, (0.1 * ph as f64) as u32),
                    ((0.48 * pw as f64) as u32, (0.46 * ph as f64) as u32),
                );
                sub.fill(&WHITE).map_err(|e| e.to_string())?;
                draw_panel(inset, &sub, Sizes::of(w, 0.8), 0).map_err(|e| e.to_string())?;
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(finish_svg(&buf, tw, th, (rows, cols)))
}

/// Shows the drawing at its size (the `viewBox` keeps the drawn coordinates), names its
/// panel grid in a `<desc>`, and turns the marked strokes into dashed ones.
fn finish_svg(svg: &str, tw: u32, th: u32, (rows, cols): (usize, usize)) -> String {
    let drawn = format!(r#"width="{}" height="{}""#, tw * SUB, th * SUB);
    let shown = format!(r#"width="{tw}" height="{th}""#);
    let dash = format!(r#"stroke-dasharray="{},{}""#, 6 * SUB, 4 * SUB);
    let guide = format!(
        r#"opacity="0.6" stroke-dasharray="{},{}""#,
        4 * SUB,
        4 * SUB
    );
    let svg = svg
        .replacen(&drawn, &shown, 1)
        .replace(&format!(r#"opacity="{DASH_MARK}""#), &dash)
        .replace(&format!(r#"opacity="{GUIDE_MARK}""#), &guide);
    let desc = format!(
        "\n<desc>{rows} rows, {cols} columns of panels, each to print {COLUMN_CM} cm wide</desc>"
    );
    match svg.find('>') {
        Some(at) => format!("{}{desc}{}", &svg[..=at], &svg[at + 1..]),
        None => svg,
    }
}

/// A panel's legend: its labelled series and bands, and the (columns, rows) they take
/// in a strip `width` drawn pixels wide.
fn legend_grid(p: &Panel, width: u32, z: Sizes) -> (usize, u32) {
    let labels = p
        .series
        .iter()
        .map(|s| s.label.as_str())
        .chain(p.bands.iter().map(|b| b.label.as_str()))
        .filter(|l| !l.is_empty());
    let (n, widest) = labels.fold((0, 0), |(n, w), l| (n + 1, w.max(z.width_of(l))));
    if n == 0 {
        return (1, 0);
    }
    let entry = z.u(sample_px(p) + 8.0) + widest + z.ems(1.0);
    let width = width.saturating_sub(z.u(12.0));
    let per_row = ((width / entry) as usize).clamp(1, n);
    (per_row, n.div_ceil(per_row) as u32)
}

/// The width of a legend entry's sample in shown pixels: room for a line where a
/// labelled series has one, else for a marker.
fn sample_px(p: &Panel) -> f64 {
    if p.series.iter().any(|s| s.line && !s.label.is_empty()) {
        30.0
    } else {
        14.0
    }
}

/// The labels of ticks at the key points of `lo..hi`, at most `n`, with the decimals
/// their spacing needs.
fn ticks(lo: Real, hi: Real, n: usize) -> (Vec<String>, Real) {
    use plotters::coord::ranged1d::Ranged;
    let keys = RangedCoordf64::from(lo..hi).key_points(n);
    let step = match keys.as_slice() {
        [a, b, ..] => b - a,
        _ => (hi - lo) / 6.0,
    };
    (keys.iter().map(|&v| tick(v, step)).collect(), step)
}

/// Draws one panel: its title strip, axes, bands, guides, series, notes, and a legend
/// strip of `legend_rows` rows below them.
fn draw_panel<DB: DrawingBackend>(
    p: &Panel,
    area: &DrawingArea<DB, plotters::coord::Shift>,
    z: Sizes,
    legend_rows: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (aw, ah) = area.dim_in_pixel();
    let title_h = if p.title.is_empty() {
        z.u(4.0)
    } else {
        (1.5 * z.title as f64 / PLOTTERS_EM).ceil() as u32
    };
    let legend_h = if legend_rows == 0 {
        0
    } else {
        legend_rows * z.line_h() + z.u(6.0)
    };
    let (title_area, rest) = area.split_vertically(title_h);
    let (plot_area, legend_area) = rest.split_vertically(ah.saturating_sub(title_h + legend_h));
    if !p.title.is_empty() {
        let style = TextStyle::from(("sans-serif", z.title).into_font())
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Top));
        title_area.draw(&Text::new(
            p.title.clone(),
            ((aw / 2) as i32, z.i(2.0)),
            style,
        ))?;
    }
    let xs = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.0))
        .chain(p.guides.iter().map(|g| g.0));
    let (x0, x1) = range(xs);
    let ys = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().flat_map(|q| [q.1 - q.2, q.1 + q.2]))
        .chain(p.bands.iter().flat_map(|b| [b.y.0, b.y.1]));
    let (y0, y1) = range(ys);
    let mut chart = build_axes(p, &plot_area, z, (x0, x1), (y0, y1))?;
    for b in &p.bands {
        chart.draw_series(std::iter::once(Rectangle::new(
            [(x0, b.y.0), (x1, b.y.1)],
            BAND.filled(),
        )))?;
    }
    for &(x, c) in &p.guides {
        let col = PALETTE[c % PALETTE.len()];
        chart.draw_series(LineSeries::new(
            vec![(x, y0), (x, y1)],
            col.mix(GUIDE_MARK).stroke_width(z.u(1.0)),
        ))?;
    }
    for s in &p.series {
        draw_series(&mut chart, s, z)?;
    }
    draw_notes(&chart, p, z)?;
    draw_legend(&legend_area, p, z)
}

/// A panel's axes: data coordinates (x, y) on the backend.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A box in drawn pixels: (x0, y0, x1, y1).
type PxBox = (i32, i32, i32, i32);

/// The notes of a panel, each on the first side of its point, in the order preferred
/// side, other side, then the diagonals one, two and three lines above or below (each
/// pair of lines both sides before the next), where its box stays
/// inside the axes and clear of the notes already placed, the markers and the error
/// bars (its own point's included); failing that, the first clear of the notes and
/// markers alone (text may cross a bar); failing that, its preferred side.
fn draw_notes<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    p: &Panel,
    z: Sizes,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let at = |x: Real, y: Real| chart.backend_coord(&(x, y));
    let r = z.i(6.0);
    // Notes and markers (never covered), error bars (avoided where possible).
    let (mut taken, mut bars): (Vec<PxBox>, Vec<PxBox>) = (vec![], vec![]);
    for s in &p.series {
        for &(x, y, e) in s
            .points
            .iter()
            .filter(|q| q.0.is_finite() && q.1.is_finite())
        {
            let (px, py) = at(x, y);
            taken.push((px - r, py - r, px + r, py + r));
            if e > 0.0 {
                let (top, bottom) = (at(x, y + e).1, at(x, y - e).1);
                bars.push((px - z.i(3.0), top, px + z.i(3.0), bottom));
            }
        }
    }
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let clear = |b: PxBox, taken: &[PxBox]| {
        b.0 >= xr.start
            && b.2 <= xr.end
            && b.1 >= yr.start
            && b.3 <= yr.end
            && taken
                .iter()
                .all(|t| !(b.0 < t.2 && t.0 < b.2 && b.1 < t.3 && t.1 < b.3))
    };
    let (gap, h) = (z.i(9.0), z.em.ceil() as i32);
    for n in &p.notes {
        let (px, py) = at(n.at.0, n.at.1);
        let w = z.width_of(&n.text) as i32;
        let sides = match n.side {
            Side::Right => [1, -1],
            Side::Left => [-1, 1],
        };
        let mut tries = vec![];
        for dy in [0, -h, h, -2 * h, 2 * h, -3 * h, 3 * h] {
            for sx in sides {
                tries.push((sx, dy));
            }
        }
        let boxed = |(sx, dy): (i32, i32)| {
            let x0 = if sx > 0 { px + gap } else { px - gap - w };
            (x0, py + dy - h / 2, x0 + w, py + dy + h / 2)
        };
        let pick = (tries.iter().copied())
            .find(|&t| clear(boxed(t), &taken) && clear(boxed(t), &bars))
            .or_else(|| tries.iter().copied().find(|&t| clear(boxed(t), &taken)))
            .unwrap_or(tries[0]);
        // Kept clear by a few pixels more than its text: glyphs outgrow the estimate.
        let (b, pad) = (boxed(pick), z.i(3.0));
        taken.push((b.0 - pad, b.1 - pad, b.2 + pad, b.3 + pad));
        let hpos = if pick.0 > 0 { HPos::Left } else { HPos::Right };
        let style = TextStyle::from(("sans-serif", z.text).into_font())
            .color(&BLACK)
            .pos(Pos::new(hpos, VPos::Center));
        let offset = (pick.0 * gap, pick.1);
        chart
            .plotting_area()
            .draw(&(EmptyElement::at(n.at) + Text::new(n.text.clone(), offset, style)))?;
    }
    Ok(())
}

/// The shade of a [`Band`].
const BAND: RGBColor = RGBColor(225, 225, 225);

/// The axes of a panel over `xr × yr` in `plot_area`: label areas that fit their tick
/// labels and axis labels, as many ticks as fit (at most 6), and margins that keep the
/// outermost tick labels inside the panel and clear of its title.
fn build_axes<'a, DB: DrawingBackend + 'a>(
    p: &Panel,
    plot_area: &DrawingArea<DB, plotters::coord::Shift>,
    z: Sizes,
    (x0, x1): (Real, Real),
    (y0, y1): (Real, Real),
) -> Result<Chart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    let (pw, ph) = plot_area.dim_in_pixel();
    let tick_mark = z.u(4.0);
    let x_area = 2 * tick_mark + z.ems(2.4);
    let y_room = ph.saturating_sub(x_area + z.ems(1.0));
    let ny = ((y_room as f64 / (2.2 * z.em)) as usize).clamp(2, 6);
    let (ylabels, ystep) = ticks(y0, y1, ny);
    let widest = |l: &[String]| l.iter().map(|s| z.width_of(s)).max().unwrap_or(0);
    let desc = if p.y_label.is_empty() { 0 } else { z.ems(1.4) };
    let y_area = desc + widest(&ylabels) + 2 * tick_mark + z.ems(0.3);
    // x ticks: as many as fit with a gap of 1.5 em between labels.
    let (x6, _) = ticks(x0, x1, 6);
    let x_room = pw.saturating_sub(y_area);
    let nx = ((x_room / (widest(&x6) + z.ems(1.5)).max(1)) as usize).clamp(2, 6);
    let (xlabels, xstep) = ticks(x0, x1, nx);
    let right = (widest(&xlabels) / 2 + z.ems(0.3)).max(z.u(8.0));
    let mut chart = ChartBuilder::on(plot_area)
        .margin_top(z.ems(0.7))
        .margin_right(right)
        .margin_left(z.u(4.0))
        .margin_bottom(z.u(2.0))
        .x_label_area_size(x_area)
        .y_label_area_size(y_area)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let xf = |v: &Real| {
        if p.x_log10 {
            significant(10.0_f64.powf(*v), 2)
        } else {
            tick(*v, xstep)
        }
    };
    let yf = |v: &Real| tick(*v, ystep);
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_labels(nx)
        .y_labels(ny)
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .set_all_tick_mark_size(tick_mark)
        .light_line_style(WHITE)
        .axis_style(BLACK.stroke_width(z.u(1.0)))
        .label_style(("sans-serif", z.text))
        .axis_desc_style(("sans-serif", z.text))
        .draw()?;
    Ok(chart)
}

/// One series: its line, error bars and markers.
fn draw_series<DB: DrawingBackend, CT>(
    chart: &mut ChartContext<'_, DB, CT>,
    s: &Series,
    z: Sizes,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    CT: plotters::coord::CoordTranslate<From = (Real, Real)>,
{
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
    Ok(())
}

/// The legend strip: the labelled series, then the labelled bands, as many to a row as
/// fit, each its line sample, marker or shade, and label.
fn draw_legend<DB: DrawingBackend>(
    legend_area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel,
    z: Sizes,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (aw, _) = legend_area.dim_in_pixel();
    let (per_row, _) = legend_grid(p, aw, z);
    let col_w = (aw / per_row as u32) as i32;
    let line_h = z.line_h() as i32;
    let series = p.series.iter().filter(|s| !s.label.is_empty()).map(Some);
    let bands = p.bands.iter().filter(|b| !b.label.is_empty());
    let entries = series.chain(bands.clone().map(|_| None));
    let labels = p
        .series
        .iter()
        .map(|s| &s.label)
        .chain(p.bands.iter().map(|b| &b.label))
        .filter(|l| !l.is_empty());
    for (k, (entry, label)) in entries.zip(labels).enumerate() {
        let x = z.i(12.0) + (k % per_row) as i32 * col_w;
        let y = (k / per_row) as i32 * line_h + line_h / 2;
        let sample = z.i(sample_px(p));
        match entry {
            Some(s) => {
                let col = PALETTE[s.colour % PALETTE.len()];
                if s.line {
                    legend_area.draw(&PathElement::new(
                        vec![(x, y), (x + sample, y)],
                        stroke(col, s.dashed, z),
                    ))?;
                }
                if let Some(filled) = s.markers {
                    draw_marker(legend_area, (x + sample / 2, y), s.shape, filled, col, z)?;
                }
            }
            None => {
                let half = (0.35 * z.em) as i32;
                legend_area.draw(&Rectangle::new(
                    [(x, y - half), (x + sample, y + half)],
                    BAND.filled(),
                ))?;
            }
        }
        let style = TextStyle::from(("sans-serif", z.text).into_font())
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        legend_area.draw(&Text::new(label.clone(), (x + sample + z.i(8.0), y), style))?;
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
    // Outlines as paths: the backend writes a rectangle's outline without its width.
    let outline = |corners: Vec<(i32, i32)>| {
        let mut closed = corners.clone();
        closed.push(corners[0]);
        EmptyElement::at(at.clone()) + PathElement::new(closed, style)
    };
    match shape {
        Shape::Circle => area.draw(&(EmptyElement::at(at) + Circle::new((0, 0), r as u32, style))),
        Shape::Triangle => {
            let corners = vec![(0, -r - 1), (r + 1, r), (-r - 1, r)];
            if filled {
                area.draw(&(EmptyElement::at(at) + Polygon::new(corners, style)))
            } else {
                area.draw(&outline(corners))
            }
        }
        Shape::Diamond => {
            let d = r * 3 / 2 + 1;
            let corners = vec![(0, -d), (d, 0), (0, d), (-d, 0)];
            if filled {
                area.draw(&(EmptyElement::at(at) + Polygon::new(corners, style)))
            } else {
                area.draw(&outline(corners))
            }
        }
        Shape::Square if !filled => area.draw(&outline(vec![(-r, -r), (r, -r), (r, r), (-r, r)])),
        Shape::Square => {
            area.draw(&(EmptyElement::at(at) + Rectangle::new([(-r, -r), (r, r)], style)))
        }
    }
}
