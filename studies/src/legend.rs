//! Legends and markers shared by every plot.
//!
//! A legend sits in a strip below the axes, its entries in as many columns as fit, so that it
//! never covers data and never takes width from the chart. The plot area is framed in
//! [`FRAME`] and the legend boxed in [`LEGEND_BORDER`]: the tests find both by their colour.
//! Series that may coincide (equal probabilities, equal distributions) carry markers of
//! distinct shapes ([`Shape::of`]) at staggered positions, so each stays visible.

use crate::chart::{Res, FONT};
use plotters::coord::Shift;
use plotters::prelude::*;

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// The outline of every plot area.
pub(crate) const FRAME: RGBColor = RGBColor(90, 90, 90);
/// The outline of every legend box.
pub(crate) const LEGEND_BORDER: RGBColor = RGBColor(170, 170, 170);

/// Height of one legend row, px.
const ROW: u32 = 20;

/// A marker's shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Shape {
    Circle,
    Square,
    TriangleUp,
    Diamond,
    TriangleDown,
    Cross,
    Plus,
    Ring,
}

impl Shape {
    const ALL: [Shape; 8] = [
        Shape::Circle,
        Shape::Square,
        Shape::TriangleUp,
        Shape::Diamond,
        Shape::TriangleDown,
        Shape::Cross,
        Shape::Plus,
        Shape::Ring,
    ];

    /// The shape of series `k`: the palette's colours repeat after 8, so do the shapes, and
    /// series k and k + 8 still differ in neither; 8 points is more than a chart can tell apart.
    pub(crate) fn of(k: usize) -> Shape {
        Shape::ALL[k % Shape::ALL.len()]
    }
}

/// Draws a marker of `shape` centred at pixel `at` of `area`, `r` px in radius.
pub(crate) fn marker(area: &Area<'_>, shape: Shape, at: (i32, i32), r: i32, color: RGBColor) -> Res<()> {
    let (x, y) = at;
    let fill = color.filled();
    let line = color.stroke_width(2);
    let poly =
        |pts: &[(i32, i32)]| Polygon::new(pts.iter().map(|(a, b)| (x + a, y + b)).collect::<Vec<_>>(), fill);
    match shape {
        Shape::Circle => area.draw(&Circle::new(at, r, fill))?,
        Shape::Ring => area.draw(&Circle::new(at, r, line))?,
        Shape::Square => {
            area.draw(&Rectangle::new([(x - r + 1, y - r + 1), (x + r - 1, y + r - 1)], fill))?
        }
        Shape::TriangleUp => area.draw(&poly(&[(0, -r - 1), (r + 1, r), (-r - 1, r)]))?,
        Shape::TriangleDown => area.draw(&poly(&[(0, r + 1), (r + 1, -r), (-r - 1, -r)]))?,
        Shape::Diamond => area.draw(&poly(&[(0, -r - 1), (r + 1, 0), (0, r + 1), (-r - 1, 0)]))?,
        Shape::Cross => {
            area.draw(&PathElement::new(vec![(x - r, y - r), (x + r, y + r)], line))?;
            area.draw(&PathElement::new(vec![(x - r, y + r), (x + r, y - r)], line))?;
        }
        Shape::Plus => {
            area.draw(&PathElement::new(vec![(x - r - 1, y), (x + r + 1, y)], line))?;
            area.draw(&PathElement::new(vec![(x, y - r - 1), (x, y + r + 1)], line))?;
        }
    }
    Ok(())
}

/// What a legend entry shows beside its text.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Glyph {
    /// A line `width` px wide, dashed or not.
    Line { width: u32, dashed: bool },
    /// A line through a marker (a series drawn with markers).
    LineMarker(Shape),
    /// A marker alone.
    Marker(Shape),
    /// A filled square (a bar, a curve's colour).
    Swatch,
    /// A light filled square (a shaded period or band of the chart).
    Shade(f64),
    /// A line and a marker on a light band (an estimate with its interval).
    BandMarker(Shape),
    /// A vertical error bar with caps.
    ErrorBar,
    /// No glyph: a note (the text starts where the glyphs do).
    Note,
}

/// One legend entry.
#[derive(Clone, Debug)]
pub(crate) struct Key {
    pub(crate) text: String,
    pub(crate) color: RGBColor,
    pub(crate) glyph: Glyph,
}

impl Key {
    pub(crate) fn new(text: impl Into<String>, color: RGBColor, glyph: Glyph) -> Key {
        Key { text: text.into(), color, glyph }
    }
}

/// Pixel width of a text at 13 px (sans-serif averages a little over half the size).
pub(crate) fn text_width(s: &str) -> u32 {
    (s.chars().count() as f64 * 7.2).ceil() as u32
}

/// The columns and rows of `keys` in a legend `width` px wide, and each column's width.
fn grid(keys: &[Key], width: u32) -> (usize, usize, u32) {
    let col = keys.iter().map(|k| text_width(&k.text) + 52).max().unwrap_or(0).max(1);
    let cols = ((width.saturating_sub(16) / col) as usize).clamp(1, keys.len().max(1));
    // As few rows as that many columns need, then no more columns than those rows need.
    let rows = keys.len().div_ceil(cols);
    let cols = keys.len().div_ceil(rows.max(1)).max(1);
    (cols, rows, col)
}

/// Height of the legend strip below a chart `width` px wide: `heading` (if any) and `keys`;
/// 0 without keys.
pub(crate) fn height(heading: &str, keys: &[Key], width: u32) -> u32 {
    if keys.is_empty() {
        return 0;
    }
    let (_, rows, _) = grid(keys, width);
    let head = if heading.is_empty() { 0 } else { ROW };
    16 + head + ROW * rows as u32
}

/// Splits `area` into the chart above and the legend strip below.
pub(crate) fn split<'a>(area: &Area<'a>, heading: &str, keys: &[Key]) -> (Area<'a>, Area<'a>) {
    let (w, h) = area.dim_in_pixel();
    let lh = height(heading, keys, w).min(h / 2);
    area.split_vertically(h - lh)
}

/// Draws the legend into its strip: a box from `left` px, `heading` in bold, then the keys in
/// columns, row by row.
pub(crate) fn draw(area: &Area<'_>, left: i32, heading: &str, keys: &[Key]) -> Res<()> {
    if keys.is_empty() {
        return Ok(());
    }
    let (w, _) = area.dim_in_pixel();
    let left = left.clamp(0, (w as i32 / 3).max(0));
    let (cols, rows, col) = grid(keys, w.saturating_sub(left as u32));
    let head = if heading.is_empty() { 0 } else { ROW as i32 };
    let box_w = (cols as u32 * col + 12).max(text_width(heading) + 16).min(w - left as u32 - 2);
    let box_h = head + ROW as i32 * rows as i32 + 8;
    let top = 6;
    area.draw(&Rectangle::new(
        [(left, top), (left + box_w as i32, top + box_h)],
        LEGEND_BORDER.stroke_width(1),
    ))?;
    if !heading.is_empty() {
        let style = (FONT, 13).into_font().style(FontStyle::Bold);
        area.draw(&Text::new(heading.to_string(), (left + 8, top + 6), style))?;
    }
    for (i, k) in keys.iter().enumerate() {
        let (c, r) = (i / rows, i % rows);
        let x = left + 8 + (c as u32 * col) as i32;
        let y = top + head + 4 + ROW as i32 * r as i32 + ROW as i32 / 2;
        glyph(area, k, x, y)?;
        let tx = if k.glyph == Glyph::Note { x } else { x + 34 };
        area.draw(&Text::new(k.text.clone(), (tx, y - 7), (FONT, 13)))?;
    }
    Ok(())
}

/// The glyph of `k` in the 28 px from `x`, centred on row `y`.
fn glyph(area: &Area<'_>, k: &Key, x: i32, y: i32) -> Res<()> {
    let c = k.color;
    let line = |w: u32| PathElement::new(vec![(x, y), (x + 28, y)], c.stroke_width(w));
    match k.glyph {
        Glyph::Line { width, dashed: false } => area.draw(&line(width))?,
        Glyph::Line { width, dashed: true } => {
            for s in [0, 11, 22] {
                area.draw(&PathElement::new(vec![(x + s, y), (x + s + 6, y)], c.stroke_width(width)))?;
            }
        }
        Glyph::LineMarker(s) => {
            area.draw(&line(2))?;
            marker(area, s, (x + 14, y), 5, c)?;
        }
        Glyph::Marker(s) => marker(area, s, (x + 14, y), 5, c)?,
        Glyph::Swatch => area.draw(&Rectangle::new([(x + 2, y - 6), (x + 26, y + 6)], c.filled()))?,
        Glyph::Shade(a) => {
            area.draw(&Rectangle::new([(x + 2, y - 7), (x + 26, y + 7)], c.mix(a).filled()))?
        }
        Glyph::BandMarker(s) => {
            area.draw(&Rectangle::new([(x + 2, y - 7), (x + 26, y + 7)], c.mix(0.2).filled()))?;
            area.draw(&line(2))?;
            marker(area, s, (x + 14, y), 5, c)?;
        }
        Glyph::ErrorBar => {
            let s = c.stroke_width(2);
            area.draw(&PathElement::new(vec![(x + 14, y - 8), (x + 14, y + 8)], s))?;
            area.draw(&PathElement::new(vec![(x + 9, y - 8), (x + 19, y - 8)], s))?;
            area.draw(&PathElement::new(vec![(x + 9, y + 8), (x + 19, y + 8)], s))?;
        }
        Glyph::Note => {}
    }
    Ok(())
}

/// Outlines the plot area of `chart` (in [`FRAME`]) on `root`, the figure's whole area.
pub(crate) fn frame<CT: CoordTranslate>(
    root: &Area<'_>,
    chart: &ChartContext<'_, SVGBackend<'_>, CT>,
) -> Res<()> {
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    root.draw(&Rectangle::new([(xr.start, yr.start), (xr.end - 1, yr.end - 1)], FRAME.stroke_width(1)))?;
    Ok(())
}

/// The left edge of `chart`'s plot area within `area` (where a legend below lines up).
pub(crate) fn left_of<CT: CoordTranslate>(
    area: &Area<'_>,
    chart: &ChartContext<'_, SVGBackend<'_>, CT>,
) -> i32 {
    chart.plotting_area().get_pixel_range().0.start - area.get_base_pixel().0
}

/// Positions of `per` markers along `0..1` for series `k` of `count`: evenly spaced, each series
/// shifted by a fraction of the spacing, so coinciding series put their markers side by side.
pub(crate) fn staggered(k: usize, count: usize, per: usize) -> Vec<f64> {
    let count = count.max(1) as f64;
    (0..per).map(|j| (j as f64 + (k as f64 + 0.5) / count) / per as f64).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(n: usize, len: usize) -> Vec<Key> {
        (0..n).map(|_| Key::new("x".repeat(len), BLACK, Glyph::Swatch)).collect()
    }

    /// Short keys share rows; long ones stack; no keys take no room.
    #[test]
    fn the_legend_takes_columns_as_the_width_allows() {
        assert_eq!(grid(&keys(5, 10), 960).0, 5);
        assert_eq!(grid(&keys(5, 60), 960), (1, 5, 484));
        assert_eq!(grid(&keys(5, 60), 1200), (2, 3, 484));
        assert_eq!(height("", &[], 960), 0);
        assert!(height("point", &keys(5, 60), 960) > height("", &keys(5, 10), 960));
    }

    /// Coinciding series interleave their markers, never on one spot.
    #[test]
    fn staggered_markers_differ_between_series() {
        let (a, b) = (staggered(0, 2, 8), staggered(1, 2, 8));
        assert_eq!(a.len(), 8);
        assert!(a.iter().all(|x| b.iter().all(|y| (x - y).abs() > 0.03)), "{a:?} {b:?}");
        assert!(a.iter().chain(&b).all(|x| (0.0..1.0).contains(x)));
    }
}
