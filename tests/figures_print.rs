//! The committed figures print (issue #40, item 4): every SVG under `results/*/figures`
//! is read back and its text checked as it would print: no text under 7 pt when the
//! figure is printed 17 cm wide (journals ask ≥ 7 pt at final size), nor when one of its
//! panels is printed a column (8.5 cm) wide, so that a one-panel figure is legible in a
//! column; none outside the figure; no two pieces of text on top of each other; and
//! panels of a sane shape.
//!
//! Text boxes are estimated, not measured (no font is loaded): each character is
//! [`GLYPH_EM`] em wide (the width `silo::plot` lays text out by), more than the
//! average advance of the sans-serif faces a viewer substitutes (DejaVu Sans, the
//! widest common one, averages about 0.55 em over lower-case letters, 0.64 em for
//! digits, 0.32 em for a space or a point; Helvetica and Arial less), and
//! [`ASCENT_EM`] + [`DESCENT_EM`] tall around the baseline (DejaVu Sans: 0.76 em above,
//! 0.24 em below). The estimate errs wide, so a pass here is a pass with a real font;
//! rendering the SVGs (e.g. `cairosvg`) confirms it by eye.

use silo::plot::{COLUMN_CM, GLYPH_EM};
use std::path::{Path, PathBuf};

/// Height of a line above its baseline, in em.
const ASCENT_EM: f64 = 0.76;
/// Depth of a line below its baseline, in em.
const DESCENT_EM: f64 = 0.24;
/// One ex in em (the SVG `dy` offsets plotters writes use ex).
const EX_EM: f64 = 0.5;
/// The smallest text, in points, with the figure printed [`PRINT_CM`] wide.
const MIN_PT: f64 = 7.0;
/// A double-column width.
const PRINT_CM: f64 = 17.0;
/// Width over height of one panel of the figure's grid, legend strip included: under
/// 1 the figure spends a page's height on one panel; over 2 its axes are a strip once
/// the title, tick labels and legend have taken their heights (today's scale figure
/// was 2.5 a panel, its axes 1 cm tall at 17 cm).
const PANEL_ASPECT: (f64, f64) = (1.0, 2.0);

/// One `<text>` element: its estimated box in the SVG's drawn coordinates, its font
/// size and what it says.
#[derive(Clone, Debug)]
struct TextBox {
    text: String,
    size: f64,
    /// (x0, y0, x1, y1).
    rect: (f64, f64, f64, f64),
}

/// An attribute's value in an element's opening tag.
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let at = tag.find(&key)? + key.len();
    let len = tag[at..].find('"')?;
    Some(&tag[at..at + len])
}

/// A length in em: "0.76em", "-0.5ex", "" (0).
fn em_of(dy: &str) -> f64 {
    if let Some(v) = dy.strip_suffix("em") {
        v.parse().unwrap()
    } else if let Some(v) = dy.strip_suffix("ex") {
        v.parse::<f64>().unwrap() * EX_EM
    } else if dy.is_empty() {
        0.0
    } else {
        panic!("a dy of {dy:?}")
    }
}

/// The SVG's drawn size: its `viewBox`'s width and height.
fn view_box(svg: &str) -> (f64, f64) {
    let root = &svg[..svg.find('>').unwrap()];
    let v: Vec<f64> = attr(root, "viewBox")
        .expect("a viewBox")
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    (v[2], v[3])
}

/// The panel grid the figure says it has, `(rows, columns)`, from its `<desc>`.
fn grid(svg: &str) -> Option<(usize, usize)> {
    let at = svg.find("<desc>")? + "<desc>".len();
    let desc = &svg[at..at + svg[at..].find("</desc>")?];
    let mut n = desc
        .split(|c: char| !c.is_ascii_digit())
        .filter(|s| !s.is_empty());
    Some((n.next()?.parse().ok()?, n.next()?.parse().ok()?))
}

/// Every `<text>` element's estimated box.
fn text_boxes(svg: &str) -> Vec<TextBox> {
    let mut out = vec![];
    let mut rest = svg;
    while let Some(at) = rest.find("<text ") {
        rest = &rest[at..];
        let close = rest.find('>').unwrap();
        let tag = &rest[..close];
        let end = rest.find("</text>").unwrap();
        let text = rest[close + 1..end]
            .trim()
            .replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&quot;", "\"")
            .replace("&apos;", "'")
            .replace("&amp;", "&");
        rest = &rest[end..];
        let num = |k: &str| attr(tag, k).map(|v| v.parse::<f64>().unwrap());
        let (x, y, size) = (
            num("x").unwrap(),
            num("y").unwrap(),
            num("font-size").unwrap(),
        );
        let w = text.chars().count() as f64 * GLYPH_EM * size;
        let base = y + em_of(attr(tag, "dy").unwrap_or("")) * size;
        let (x0, x1) = match attr(tag, "text-anchor").unwrap_or("start") {
            "middle" => (x - w / 2.0, x + w / 2.0),
            "end" => (x - w, x),
            _ => (x, x + w),
        };
        let mut rect = (x0, base - ASCENT_EM * size, x1, base + DESCENT_EM * size);
        if let Some(t) = attr(tag, "transform") {
            rect = rotated(rect, t);
        }
        out.push(TextBox { text, size, rect });
    }
    out
}

/// A box turned by an SVG `rotate(θ, cx, cy)`: the box around its turned corners.
fn rotated((x0, y0, x1, y1): (f64, f64, f64, f64), t: &str) -> (f64, f64, f64, f64) {
    let inner = t
        .strip_prefix("rotate(")
        .and_then(|s| s.strip_suffix(')'))
        .unwrap_or_else(|| panic!("a transform {t:?}"));
    let v: Vec<f64> = inner
        .split(',')
        .map(|s| s.trim().parse().unwrap())
        .collect();
    let (th, cx, cy) = (v[0].to_radians(), v[1], v[2]);
    let (s, c) = th.sin_cos();
    let turn = |x: f64, y: f64| {
        (
            cx + c * (x - cx) - s * (y - cy),
            cy + s * (x - cx) + c * (y - cy),
        )
    };
    let pts = [turn(x0, y0), turn(x1, y0), turn(x0, y1), turn(x1, y1)];
    let f = |sel: fn(&(f64, f64)) -> f64, min: bool| {
        pts.iter()
            .map(sel)
            .fold(if min { f64::MAX } else { f64::MIN }, |a, b| {
                if min {
                    a.min(b)
                } else {
                    a.max(b)
                }
            })
    };
    (
        f(|p| p.0, true),
        f(|p| p.1, true),
        f(|p| p.0, false),
        f(|p| p.1, false),
    )
}

/// Whether two boxes share an area (touching edges do not).
fn overlap(a: (f64, f64, f64, f64), b: (f64, f64, f64, f64)) -> bool {
    a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
}

/// What is wrong with one figure as printed: one line per fault.
fn faults(svg: &str) -> Vec<String> {
    let mut out = vec![];
    let (vw, vh) = view_box(svg);
    let pt_per_unit = PRINT_CM / 2.54 * 72.0 / vw;
    let boxes = text_boxes(svg);
    if boxes.is_empty() {
        out.push("no text".into());
    }
    for b in &boxes {
        let pt = b.size * pt_per_unit;
        if pt < MIN_PT {
            out.push(format!("{:?}: {pt:.2} pt at {PRINT_CM} cm", b.text));
        }
        let r = b.rect;
        if r.0 < 0.0 || r.1 < 0.0 || r.2 > vw || r.3 > vh {
            out.push(format!("{:?}: outside the figure ({r:.0?})", b.text));
        }
    }
    for (i, a) in boxes.iter().enumerate() {
        for b in &boxes[i + 1..] {
            if overlap(a.rect, b.rect) {
                out.push(format!("{:?} overlaps {:?}", a.text, b.text));
            }
        }
    }
    match grid(svg) {
        None => out.push("no <desc> naming its panel grid".into()),
        Some((rows, cols)) => {
            let column_pt = COLUMN_CM / 2.54 * 72.0 / (vw / cols as f64);
            if let Some(b) = boxes.iter().find(|b| b.size * column_pt < MIN_PT) {
                out.push(format!(
                    "{:?}: {:.2} pt, a panel printed {COLUMN_CM} cm wide",
                    b.text,
                    b.size * column_pt
                ));
            }
            let aspect = (vw / cols as f64) / (vh / rows as f64);
            if aspect < PANEL_ASPECT.0 || aspect > PANEL_ASPECT.1 {
                out.push(format!(
                    "panels {aspect:.2}:1, outside {PANEL_ASPECT:?} ({rows} × {cols})"
                ));
            }
        }
    }
    out
}

/// Every committed figure: `results/*/figures/*.svg`, sorted.
fn committed_figures() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
    let mut out = vec![];
    for study in std::fs::read_dir(&root).unwrap().flatten() {
        let Ok(figs) = std::fs::read_dir(study.path().join("figures")) else {
            continue;
        };
        for f in figs.flatten() {
            if f.path().extension().is_some_and(|x| x == "svg") {
                out.push(f.path());
            }
        }
    }
    out.sort();
    out
}

#[test]
fn every_committed_figure_prints_legibly() {
    let figures = committed_figures();
    assert!(
        figures
            .iter()
            .any(|p| p.ends_with("scale/figures/scale.svg")),
        "{figures:?}"
    );
    let mut report = String::new();
    for p in &figures {
        let svg = std::fs::read_to_string(p).unwrap();
        for f in faults(&svg) {
            report.push_str(&format!("{}: {f}\n", p.display()));
        }
    }
    assert!(report.is_empty(), "{report}");
}

/// The checks catch what they are for, on a synthetic figure.
#[test]
fn the_checks_catch_small_overlapping_clipped_text_and_strip_panels() {
    let text = |x: f64, y: f64, size: f64, anchor: &str, s: &str| {
        format!(
            r#"<text x="{x}" y="{y}" dy="0.76em" text-anchor="{anchor}" font-size="{size}">
{s}
</text>"#
        )
    };
    let head =
        r#"<svg width="1000" height="600" viewBox="0 0 4000 1600"><desc>1 rows, 2 columns</desc>"#;
    // 120 units of 4000 at 17 cm: 14.5 pt; 40 units: 4.8 pt.
    let good = format!(
        "{head}{}{}</svg>",
        text(100.0, 100.0, 120.0, "start", "(a) one"),
        text(2100.0, 100.0, 120.0, "start", "(b) two")
    );
    assert_eq!(faults(&good), Vec::<String>::new());
    let small = format!("{head}{}</svg>", text(100.0, 100.0, 40.0, "start", "tiny"));
    assert!(
        faults(&small)[0].contains("4.82 pt"),
        "{:?}",
        faults(&small)
    );
    // "0.25" at 120 units is 288 wide: a second label 200 to the right overlaps it.
    let over = format!(
        "{head}{}{}</svg>",
        text(500.0, 100.0, 120.0, "end", "0.25"),
        text(700.0, 100.0, 120.0, "end", "0.3")
    );
    assert!(faults(&over)[0].contains("overlaps"), "{:?}", faults(&over));
    let clipped = format!(
        "{head}{}</svg>",
        text(50.0, 100.0, 120.0, "middle", "W (m³/s)")
    );
    assert!(
        faults(&clipped)[0].contains("outside"),
        "{:?}",
        faults(&clipped)
    );
    // A rotated label along the left edge: its box turns upright.
    let turned = format!(
        r#"{head}<text x="32" y="460" dy="0.76em" text-anchor="middle" font-size="120" transform="rotate(270, 32, 460)">
W (cm³/s)
</text></svg>"#
    );
    let b = &text_boxes(&turned)[0];
    assert!((b.rect.2 - b.rect.0 - 120.0).abs() < 1e-9, "{:?}", b.rect);
    assert!(
        (b.rect.3 - b.rect.1 - 9.0 * 0.6 * 120.0).abs() < 1e-9,
        "{:?}",
        b.rect
    );
    let strip = good.replace("1600", "800");
    assert!(
        faults(&strip).iter().any(|f| f.contains("panels 2.50:1")),
        "{:?}",
        faults(&strip)
    );
}
