//! The plots a rotordynamicist reads, as SVG (plotters' SVG backend needs no system fonts; PNG
//! would, so it is left to a converter such as `rsvg-convert`, see [`svg_to_png`]).
//!
//! * [`orbit`]: the disc centre path inside the bearing, in centre coordinates: the wall-contact
//!   circle r0 = R_b - R_d, each pin as a radial bar from r0 inward by its protrusion, and the
//!   free-region boundary r_free(φ) (docs/model.md, pin geometry), equal axis scales.
//! * [`radius`]: r(t) with r0 and the free-region bounds toward a pin and between pins.
//! * [`speed`]: Ω/ω_n over time (Hz on the right axis) with the resonance bands shaded, the
//!   passage threshold, and the periods with the pins in.
//! * [`sweep`]: one outcome against a swept parameter, one line per value of a second one.

use crate::metrics::{Layout, Metrics, Setup};
use crate::table::Table;
use crate::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::series::DashedLineSeries;
use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

pub(crate) type Res<T> = std::result::Result<T, Box<dyn std::error::Error>>;

pub(crate) const FONT: &str = "sans-serif";
pub(crate) const ORBIT: RGBColor = RGBColor(31, 90, 180);
pub(crate) const WALL: RGBColor = BLACK;
pub(crate) const PIN: RGBColor = RGBColor(200, 30, 30);
const FREE: RGBColor = RGBColor(20, 140, 60);
const CORNER: RGBColor = RGBColor(230, 130, 0);
const BAND: RGBColor = RGBColor(255, 165, 0);
const PINS_IN: RGBColor = RGBColor(70, 130, 230);
pub(crate) const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

pub(crate) fn wrap(path: &Path, r: Res<()>) -> Result<()> {
    r.map_err(|e| Error::Plot { path: path.display().to_string(), message: e.to_string() })
}

pub(crate) fn root(path: &Path, size: (u32, u32)) -> Res<DrawingArea<SVGBackend<'_>, Shift>> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE)?;
    Ok(root)
}

/// Keeps the min and max of each of `buckets` equal time slices, in time order, so a long run
/// draws the same envelope with a few thousand points.
pub(crate) fn decimate(t: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(y.len());
    if n <= 4 * buckets || n < 2 {
        return (0..n).filter(|&k| y[k].is_finite()).map(|k| (t[k], y[k])).collect();
    }
    let per = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for start in (0..n).step_by(per) {
        let end = (start + per).min(n);
        let idx = (start..end).filter(|&k| y[k].is_finite());
        let (mut lo, mut hi) = (None::<usize>, None::<usize>);
        for k in idx {
            if lo.is_none_or(|l| y[k] < y[l]) {
                lo = Some(k);
            }
            if hi.is_none_or(|h| y[k] > y[h]) {
                hi = Some(k);
            }
        }
        if let (Some(a), Some(b)) = (lo, hi) {
            let (a, b) = (a.min(b), a.max(b));
            out.push((t[a], y[a]));
            if b != a {
                out.push((t[b], y[b]));
            }
        }
    }
    out
}

/// Drops orbit points closer than `tol` to the last kept one (the picture cannot show them).
fn thin_path(x: &[f64], y: &[f64], tol: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (&a, &b) in x.iter().zip(y) {
        if !a.is_finite() || !b.is_finite() {
            continue;
        }
        match out.last() {
            Some(&(pa, pb)) if (a - pa).hypot(b - pb) < tol => {}
            _ => out.push((a, b)),
        }
    }
    if let (Some(&a), Some(&b)) = (x.last(), y.last()) {
        if a.is_finite() && b.is_finite() && out.last() != Some(&(a, b)) {
            out.push((a, b));
        }
    }
    out
}

/// Protrusion of each pin to draw, m: the largest recorded, else the setup's fixed value.
pub fn drawn_protrusions(table: &Table, layout: &Layout, setup: &Setup) -> Vec<f64> {
    (1..=setup.pin_count())
        .map(|i| match table.column(&layout.pin_protrusion(i)) {
            Some(c) => c.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max),
            None => setup.protrusion.unwrap_or(0.0),
        })
        .collect()
}

fn mm(v: f64) -> f64 {
    v * 1e3
}

/// Orbit of the disc centre inside the bearing (mm), with the wall-contact circle, the pins at
/// their largest protrusion and the free-region boundary.
pub fn orbit(table: &Table, layout: &Layout, setup: &Setup, title: &str, path: &Path) -> Result<()> {
    wrap(path, orbit_inner(table, layout, setup, title, path))
}

fn orbit_inner(table: &Table, layout: &Layout, setup: &Setup, title: &str, path: &Path) -> Res<()> {
    let x = table.require(&layout.rotor("x"))?;
    let y = table.require(&layout.rotor("y"))?;
    let r0 = mm(setup.gap());
    let prot = drawn_protrusions(table, layout, setup);
    let has_pins = prot.iter().any(|&l| l > 0.0);
    let rmax = x.iter().zip(y).map(|(a, b)| mm(a.hypot(*b))).filter(|v| v.is_finite()).fold(0.0, f64::max);
    let span = 1.12 * r0.max(rmax);

    // Taller than wide: the extra height above the bearing holds the legend, clear of the orbit.
    let root = root(path, (720, 840))?;
    let area = root.titled(title, (FONT, 22))?;
    let (w, h) = area.dim_in_pixel();
    let (margin, xlab, ylab) = (15u32, 50u32, 60u32);
    // Equal scales: the same mm per pixel on both axes.
    let (pw, ph) = ((w - 2 * margin - ylab) as f64, (h - 2 * margin - xlab) as f64);
    let (xr, yr) = if pw > ph {
        (-span * pw / ph..span * pw / ph, -span..span)
    } else {
        (-span..span, -span..span * (2.0 * ph / pw - 1.0))
    };
    let mut chart = ChartBuilder::on(&area)
        .margin(margin)
        .x_label_area_size(xlab)
        .y_label_area_size(ylab)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .x_desc("x [mm]")
        .y_desc("y [mm]")
        .light_line_style(WHITE)
        .label_style((FONT, 14))
        .draw()?;

    let circle = |rad: f64| {
        (0..=360).map(move |k| (rad * (k as f64).to_radians().cos(), rad * (k as f64).to_radians().sin()))
    };
    chart
        .draw_series(LineSeries::new(circle(r0), WALL.stroke_width(2)))?
        .label(format!("wall contact r0 = {r0:.3} mm"))
        .legend(line_key(WALL.stroke_width(2)));

    if has_pins {
        let free: Vec<(f64, f64)> = (0..=720)
            .map(|k| {
                let phi = TAU * k as f64 / 720.0;
                let rf = mm(models::geometry::free_radius(
                    phi,
                    setup.r_disc,
                    setup.r_bearing,
                    &setup.pin_angles,
                    &prot,
                ));
                (rf * phi.cos(), rf * phi.sin())
            })
            .collect();
        chart
            .draw_series(DashedLineSeries::new(free, 6, 4, FREE.stroke_width(2)))?
            .label("free-region boundary r_free(φ)")
            .legend(line_key(FREE.stroke_width(2)));
        let lmax = prot.iter().copied().fold(0.0, f64::max);
        for (k, (&a, &l)) in setup.pin_angles.iter().zip(&prot).enumerate() {
            let (s, c) = a.sin_cos();
            let (ra, rb) = (r0, r0 - mm(l));
            let bar = LineSeries::new(vec![(ra * c, ra * s), (rb * c, rb * s)], PIN.stroke_width(6));
            let drawn = chart.draw_series(bar)?;
            if k == 0 {
                drawn
                    .label(format!("pins, protrusion up to {:.3} mm", mm(lmax)))
                    .legend(line_key(PIN.stroke_width(6)));
            }
        }
    }

    let tol = span / 1500.0;
    let pts = thin_path(
        &x.iter().map(|v| mm(*v)).collect::<Vec<_>>(),
        &y.iter().map(|v| mm(*v)).collect::<Vec<_>>(),
        tol,
    );
    chart
        .draw_series(LineSeries::new(pts.iter().copied(), ORBIT.stroke_width(1)))?
        .label("disc centre path")
        .legend(line_key(ORBIT.stroke_width(2)));
    if let (Some(&first), Some(&last)) = (pts.first(), pts.last()) {
        chart
            .draw_series(std::iter::once(Circle::new(first, 4, FREE.filled())))?
            .label("start")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, FREE.filled()));
        chart
            .draw_series(std::iter::once(Cross::new(last, 6, PIN.stroke_width(2))))?
            .label("end")
            .legend(|(x, y)| Cross::new((x + 10, y), 6, PIN.stroke_width(2)));
    }
    finish(&mut chart, &root, SeriesLabelPosition::UpperLeft)
}

/// Shades the intervals over the full height of a time plot.
fn shade_intervals<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    iv: &[[f64; 2]],
    y: (f64, f64),
    label: &str,
) -> Res<()>
where
    DB::ErrorType: 'static,
{
    if iv.is_empty() {
        return Ok(());
    }
    let style = PINS_IN.mix(0.15).filled();
    chart
        .draw_series(iv.iter().map(|[a, b]| Rectangle::new([(*a, y.0), (*b, y.1)], style)))?
        .label(label)
        .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], style));
    Ok(())
}

/// A legend key: a short line drawn in `style`.
pub(crate) fn line_key(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style)
}

fn pins_in_label(m: &Metrics) -> &'static str {
    if m.pins_fixed {
        "pins in (fixed)"
    } else {
        "pins in"
    }
}

/// One run's table, its column layout, the setup it ran and its metrics: what the time plots
/// read.
#[derive(Clone, Copy)]
pub struct RunData<'a> {
    pub table: &'a Table,
    pub layout: &'a Layout,
    pub setup: &'a Setup,
    pub metrics: &'a Metrics,
}

/// The chart builder of a one-chart figure: `title` in `font` px above, 15 px margins, 45 px
/// under the x axis and `ylab` px left of the y axis.
pub(crate) fn captioned<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: &str,
    font: u32,
    ylab: u32,
) -> ChartBuilder<'a, 'b, DB> {
    let mut b = ChartBuilder::on(area);
    b.caption(title, (FONT, font)).margin(15).x_label_area_size(45).y_label_area_size(ylab);
    b
}

/// Draws the legend box of `chart`'s labelled series at `pos` and writes out `root`.
pub(crate) fn finish<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    root: &DrawingArea<DB, Shift>,
    pos: SeriesLabelPosition,
) -> Res<()>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(pos)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .label_font((FONT, 13))
        .draw()?;
    root.present()?;
    Ok(())
}

/// Radius of the disc centre over time (mm) with r0, the free-region bounds (pins at their largest
/// protrusion) and the periods with the pins in.
pub fn radius(run: &RunData, title: &str, path: &Path) -> Result<()> {
    wrap(path, radius_inner(run, title, path))
}

fn radius_inner(run: &RunData, title: &str, path: &Path) -> Res<()> {
    let RunData { table, layout, setup, metrics: m } = *run;
    let t = table.time();
    let x = table.require(&layout.rotor("x"))?;
    let y = table.require(&layout.rotor("y"))?;
    let r: Vec<f64> = x.iter().zip(y).map(|(a, b)| mm(a.hypot(*b))).collect();
    let r0 = mm(setup.gap());
    // The top 30 % is left for the legend, above the data.
    let top = 1.02 * r0.max(r.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max)) / 0.7;
    let (t0, t1) = (m.t_start, m.t_end.max(m.t_start + 1e-9));

    let root = root(path, (960, 480))?;
    let mut chart = captioned(&root, title, 22, 60).build_cartesian_2d(t0..t1, 0.0..top)?;
    chart.configure_mesh().x_desc("time [s]").y_desc("radius r [mm]").label_style((FONT, 14)).draw()?;
    shade_intervals(&mut chart, &m.pins_in_intervals, (0.0, top), pins_in_label(m))?;

    let hline = |v: f64| vec![(t0, v), (t1, v)];
    chart
        .draw_series(LineSeries::new(hline(r0), WALL.stroke_width(2)))?
        .label(format!("r0 = {r0:.3} mm (wall contact)"))
        .legend(line_key(WALL.stroke_width(2)));
    let prot = drawn_protrusions(table, layout, setup);
    if let Some(l) = prot.iter().copied().reduce(f64::min).filter(|l| *l > 0.0) {
        if let Some((pin, corner)) = setup.free_bounds(l) {
            chart
                .draw_series(DashedLineSeries::new(hline(mm(pin)), 8, 5, PIN.stroke_width(2)))?
                .label(format!("r_free toward a pin = {:.3} mm", mm(pin)))
                .legend(line_key(PIN.stroke_width(2)));
            chart
                .draw_series(DashedLineSeries::new(hline(mm(corner)), 8, 5, CORNER.stroke_width(2)))?
                .label(format!("r_free between pins = {:.3} mm", mm(corner)))
                .legend(line_key(CORNER.stroke_width(2)));
        }
    }
    chart
        .draw_series(LineSeries::new(decimate(t, &r, 1500), ORBIT.stroke_width(1)))?
        .label("r(t)")
        .legend(line_key(ORBIT.stroke_width(2)));
    finish(&mut chart, &root, SeriesLabelPosition::UpperRight)
}

/// Spin speed over time as Ω/ω_n (Hz on the right axis), with the resonance bands shaded, the
/// passage threshold and the periods with the pins in.
pub fn speed(run: &RunData, title: &str, path: &Path) -> Result<()> {
    wrap(path, speed_inner(run, title, path))
}

fn speed_inner(run: &RunData, title: &str, path: &Path) -> Res<()> {
    let RunData { table, layout, setup, metrics: m } = *run;
    let t = table.time();
    let wn = setup.omega_n;
    let om: Vec<f64> = table.require(&layout.rotor("omega"))?.iter().map(|w| w / wn).collect();
    let passage = m.passage_ratio;
    let bands: Vec<(f64, f64)> = setup
        .resonances()
        .iter()
        .map(|w| ((1.0 - setup.band) * w / wn, (1.0 + setup.band) * w / wn))
        .collect();
    let data_max = om.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max);
    let data_min = om.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::min);
    // Show the first band and the passage line even if the run never gets there.
    let bottom = if data_min < 0.0 { 1.05 * data_min } else { 0.0 };
    let high = 1.03 * data_max.max(passage).max(bands.first().map_or(0.0, |b| b.1));
    // The top 28 % is left for the legend, above the data.
    let top = bottom + (high - bottom) / 0.72;
    let (t0, t1) = (m.t_start, m.t_end.max(m.t_start + 1e-9));

    let root = root(path, (960, 480))?;
    let mut chart = captioned(&root, title, 22, 60)
        .right_y_label_area_size(60)
        .build_cartesian_2d(t0..t1, bottom..top)?
        .set_secondary_coord(t0..t1, bottom * wn / TAU..top * wn / TAU);
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc(format!("Ω/ω_n  (ω_n = {wn:.3} rad/s)"))
        .label_style((FONT, 14))
        .draw()?;
    chart.configure_secondary_axes().y_desc("Ω/2π [Hz]").label_style((FONT, 14)).draw()?;

    let band_style = BAND.mix(0.25).filled();
    let drawn =
        chart.draw_series(bands.iter().map(|&(lo, hi)| Rectangle::new([(t0, lo), (t1, hi)], band_style)))?;
    drawn
        .label(format!("resonance band ±{:.0} %", 100.0 * setup.band))
        .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], band_style));
    shade_intervals(&mut chart, &m.pins_in_intervals, (bottom, top), pins_in_label(m))?;
    chart
        .draw_series(DashedLineSeries::new(vec![(t0, passage), (t1, passage)], 8, 5, PIN.stroke_width(1)))?
        .label(format!("passage Ω = {passage:.2} ω_n"))
        .legend(line_key(PIN.stroke_width(1)));
    chart
        .draw_series(LineSeries::new(decimate(t, &om, 1500), ORBIT.stroke_width(2)))?
        .label("Ω/ω_n")
        .legend(line_key(ORBIT.stroke_width(2)));
    finish(&mut *chart, &root, SeriesLabelPosition::UpperLeft)
}

/// One case of a sweep: the swept value `x`, the value of the grouping parameter, the outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPoint {
    pub x: f64,
    pub group: String,
    pub y: f64,
}

/// Axis texts of a sweep plot.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepLabels {
    /// The swept parameter, with its unit.
    pub x: String,
    /// The outcome metric, with its unit.
    pub y: String,
    /// The grouping parameter (legend entries read `<group> = <value>`).
    pub group: String,
}

/// Outcome against the swept parameter, one line with markers per group, in the order the groups
/// first appear.
pub fn sweep(points: &[SweepPoint], labels: &SweepLabels, title: &str, path: &Path) -> Result<()> {
    wrap(path, sweep_inner(points, labels, title, path))
}

fn sweep_inner(points: &[SweepPoint], labels: &SweepLabels, title: &str, path: &Path) -> Res<()> {
    let pts: Vec<&SweepPoint> = points.iter().filter(|p| p.x.is_finite() && p.y.is_finite()).collect();
    if pts.is_empty() {
        return Err("no finite sweep points".into());
    }
    let mut groups: Vec<&str> = Vec::new();
    for p in &pts {
        if !groups.contains(&p.group.as_str()) {
            groups.push(&p.group);
        }
    }
    let (xmin, xmax) = pts.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.x), b.max(p.x)));
    let (ymin, ymax) = pts.iter().fold((0.0f64, f64::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
    let dx = if xmax > xmin { 0.05 * (xmax - xmin) } else { 0.5 * xmin.abs().max(1.0) };
    let ytop = if ymax > ymin { ymax + 0.1 * (ymax - ymin) } else { ymin + 1.0 };

    let root = root(path, (800, 500))?;
    let mut chart = captioned(&root, title, 22, 70).build_cartesian_2d(xmin - dx..xmax + dx, ymin..ytop)?;
    chart
        .configure_mesh()
        .x_desc(labels.x.as_str())
        .y_desc(labels.y.as_str())
        .label_style((FONT, 14))
        .draw()?;
    for (k, g) in groups.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let mut line: Vec<(f64, f64)> = pts.iter().filter(|p| p.group == *g).map(|p| (p.x, p.y)).collect();
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))?
            .label(format!("{} = {g}", labels.group))
            .legend(line_key(color.stroke_width(2)));
        chart.draw_series(line.iter().map(|&p| Circle::new(p, 4, color.filled())))?;
    }
    finish(&mut chart, &root, SeriesLabelPosition::UpperRight)
}

/// A plot written for a run: what it shows and where.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    pub caption: String,
    pub path: PathBuf,
}

/// Writes the orbit, radius and (if Ω is recorded) speed plots of one run into `dir` as
/// `<name>-orbit.svg`, `<name>-radius.svg`, `<name>-speed.svg`.
pub fn run_plots(
    table: &Table,
    layout: &Layout,
    setup: &Setup,
    metrics: &Metrics,
    name: &str,
    dir: &Path,
) -> Result<Vec<Figure>> {
    let run = RunData { table, layout, setup, metrics };
    let mut out = Vec::new();
    let p = dir.join(format!("{name}-orbit.svg"));
    orbit(table, layout, setup, &format!("{name}: orbit of the disc centre"), &p)?;
    out.push(Figure { caption: "orbit of the disc centre inside the bearing".into(), path: p });
    let p = dir.join(format!("{name}-radius.svg"));
    radius(&run, &format!("{name}: radius over time"), &p)?;
    out.push(Figure { caption: "radius over time".into(), path: p });
    if table.column(&layout.rotor("omega")).is_some() {
        let p = dir.join(format!("{name}-speed.svg"));
        speed(&run, &format!("{name}: spin speed"), &p)?;
        out.push(Figure { caption: "spin speed over time".into(), path: p });
    }
    Ok(out)
}

/// Converts an SVG to PNG with `rsvg-convert` (Debian: librsvg2-bin) if it is on the PATH.
pub fn svg_to_png(svg: &Path, png: &Path) -> Result<()> {
    let out = std::process::Command::new("rsvg-convert")
        .arg("-b")
        .arg("white")
        .arg("-o")
        .arg(png)
        .arg(svg)
        .output()
        .map_err(|e| Error::Plot {
            path: png.display().to_string(),
            message: format!("running rsvg-convert: {e}"),
        })?;
    if !out.status.success() {
        let msg = String::from_utf8_lossy(&out.stderr).into_owned();
        return Err(Error::Plot { path: png.display().to_string(), message: format!("rsvg-convert: {msg}") });
    }
    Ok(())
}

/// Converts each figure to PNG beside its SVG ([`svg_to_png`]). On a terminal a bar shows the
/// figures done, the rate and the time left (rsvg-convert takes ~0.1-0.5 s a figure, and a
/// report may have hundreds); elsewhere (CI logs, pipes) nothing is drawn.
pub fn to_png<'a>(figures: impl IntoIterator<Item = &'a Figure>) -> Result<()> {
    let figures: Vec<&Figure> = figures.into_iter().collect();
    let bar = indicatif::ProgressBar::new(figures.len() as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "PNG {pos}/{len} figures [{elapsed_precise}, {eta} left] {per_sec} {wide_bar}",
    ) {
        bar.set_style(style);
    }
    for f in figures {
        svg_to_png(&f.path, &f.path.with_extension("png"))?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::tests::{spiral_then_backward_roll, table};
    use crate::metrics::Options;

    /// Parses the SVG with quick-xml (it must be well formed) and returns the element names and
    /// the text contents.
    fn svg_parts(path: &Path) -> (Vec<String>, Vec<String>) {
        use quick_xml::events::Event;
        let text = std::fs::read_to_string(path).unwrap();
        let mut rd = quick_xml::Reader::from_str(&text);
        let (mut elems, mut texts) = (Vec::new(), Vec::new());
        let mut depth = 0i32;
        loop {
            match rd.read_event().unwrap_or_else(|e| panic!("{}: {e}", path.display())) {
                Event::Start(e) => {
                    depth += 1;
                    elems.push(String::from_utf8_lossy(e.name().as_ref()).into_owned());
                }
                Event::Empty(e) => elems.push(String::from_utf8_lossy(e.name().as_ref()).into_owned()),
                Event::End(_) => depth -= 1,
                Event::Text(t) => texts.push(t.unescape().unwrap().into_owned()),
                Event::Eof => break,
                _ => {}
            }
        }
        assert_eq!(depth, 0, "unbalanced tags in {}", path.display());
        assert_eq!(elems.first().map(String::as_str), Some("svg"));
        (elems, texts)
    }

    fn has_text(texts: &[String], s: &str) -> bool {
        texts.iter().any(|t| t.contains(s))
    }

    /// Panics unless every text of `wanted` is in `texts`, the texts of the `plot` plot.
    fn assert_texts(texts: &[String], plot: &str, wanted: &[&str]) {
        for s in wanted {
            assert!(has_text(texts, s), "{plot}: no `{s}` in {texts:?}");
        }
    }

    /// A pins run like S11/E2: spiral out, pins inserted from 3 s to 12 s at 1.1 L_min, the
    /// orbit then bouncing inside the free region as a square-ish path; Ω ramps through ω_n.
    fn pins_run(setup: &Setup) -> Table {
        let dt = 1e-3;
        let n = 15_001;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let l = setup.protrusion.unwrap();
        let (mut x, mut y, mut om, mut ins, mut p) = (vec![], vec![], vec![], vec![], vec![]);
        for &s in &t {
            let w = setup.omega_n * (0.3 + 0.12 * s);
            let phi = 1.05 * setup.omega_n * s;
            // The orbit grows to just inside the free region and stays there.
            let rf = setup.free_radius(phi, l);
            let rad = rf * (s / 4.0).min(0.97);
            x.push(rad * phi.cos());
            y.push(rad * phi.sin());
            om.push(w);
            let prot = (((s - 1.0) / 2.0).clamp(0.0, 1.0) * l)
                .min(if s > 12.0 { l * (1.0 - (s - 12.0)) } else { l })
                .max(0.0);
            p.push(prot);
            ins.push(if (3.0..12.0).contains(&s) { 1.0 } else { 0.0 });
        }
        let mut cols =
            vec![("time", t), ("rotor.x", x), ("rotor.y", y), ("rotor.omega", om), ("pins.inserted", ins)];
        let names: Vec<String> = (1..=4).map(|i| format!("pins.pin[{i}].protrusion")).collect();
        for nm in &names {
            cols.push((nm.as_str(), p.clone()));
        }
        table(cols)
    }

    /// The run plots of `tab` (default layout and options) named `name` in `dir`.
    fn plots_of(tab: &Table, setup: &Setup, name: &str, dir: &Path) -> Vec<Figure> {
        let layout = Layout::default();
        let m = Metrics::compute(tab, &layout, setup, &Options::default()).unwrap();
        run_plots(tab, &layout, setup, &m, name, dir).unwrap()
    }

    /// Keeps a copy of the figures to look at when asked (STUDIES_PLOT_DIR=/some/dir cargo test
    /// -p studies).
    fn keep<'a>(paths: impl IntoIterator<Item = &'a Path>) {
        if let Ok(keep) = std::env::var("STUDIES_PLOT_DIR") {
            for p in paths {
                std::fs::copy(p, Path::new(&keep).join(p.file_name().unwrap())).unwrap();
            }
        }
    }

    #[test]
    fn run_plots_write_well_formed_svgs_with_their_elements() {
        let dir = tempfile::tempdir().unwrap();
        let setup = Setup::appendix_a();
        let figs = plots_of(&pins_run(&setup), &setup, "pins", dir.path());
        assert_eq!(figs.len(), 3);

        let (e, txt) = svg_parts(&figs[0].path);
        assert!(e.iter().filter(|n| *n == "polyline" || *n == "path").count() >= 6, "{e:?}");
        assert_texts(
            &txt,
            "orbit",
            &[
                "disc centre path",
                "wall contact r0 = 5.000 mm",
                "free-region boundary",
                "pins, protrusion up to 1.749 mm",
                "x [mm]",
                "y [mm]",
            ],
        );
        let (e, txt) = svg_parts(&figs[1].path);
        assert!(e.iter().any(|n| n == "rect"), "pins-in shading");
        assert_texts(
            &txt,
            "radius",
            &[
                "r(t)",
                "r0 = 5.000 mm",
                "r_free toward a pin = 3.251 mm",
                "r_free between pins = 4.758 mm",
                "pins in",
            ],
        );
        let (_, txt) = svg_parts(&figs[2].path);
        assert_texts(
            &txt,
            "speed",
            &["Ω/ω_n", "resonance band ±20 %", "pins in", "passage Ω = 1.50 ω_n", "Ω/2π [Hz]"],
        );
        keep(figs.iter().map(|f| f.path.as_path()));
    }

    #[test]
    fn no_pin_run_draws_no_pins() {
        let dir = tempfile::tempdir().unwrap();
        let setup = Setup::appendix_a().without_pins();
        let figs = plots_of(&spiral_then_backward_roll(&setup).0, &setup, "nopins", dir.path());
        let (_, txt) = svg_parts(&figs[0].path);
        assert!(
            has_text(&txt, "disc centre path")
                && !has_text(&txt, "protrusion")
                && !has_text(&txt, "free-region"),
            "{txt:?}"
        );
        let (_, txt) = svg_parts(&figs[2].path);
        assert!(!has_text(&txt, "pins in"));
        // The thinning keeps the file small: 20 001 samples, far fewer points.
        let size = std::fs::metadata(&figs[0].path).unwrap().len();
        assert!(size < 400_000, "{size} bytes");
        keep(figs.iter().map(|f| f.path.as_path()));
    }

    #[test]
    fn sweep_plot_has_one_line_per_group() {
        let dir = tempfile::tempdir().unwrap();
        let mut pts = Vec::new();
        for (g, scale) in [("4", 1.0), ("6", 0.6), ("8", 0.3)] {
            for rate in [50.0, 100.0, 200.0, 400.0] {
                pts.push(SweepPoint { x: rate, group: g.into(), y: scale * 100.0 / rate });
            }
        }
        let labels = SweepLabels {
            x: "pulse rate [1/s]".into(),
            y: "wall contact time [s]".into(),
            group: "pins".into(),
        };
        let p = dir.path().join("sweep.svg");
        sweep(&pts, &labels, "are the pins fast enough?", &p).unwrap();
        let (e, txt) = svg_parts(&p);
        assert!(e.iter().filter(|n| *n == "circle").count() >= 12);
        assert_texts(
            &txt,
            "sweep",
            &["pins = 4", "pins = 6", "pins = 8", "pulse rate [1/s]", "wall contact time [s]"],
        );
        assert!(sweep(&[], &labels, "empty", &dir.path().join("e.svg")).is_err());
        keep([p.as_path()]);
    }

    #[test]
    fn decimation_keeps_the_envelope() {
        let t: Vec<f64> = (0..100_000).map(|k| k as f64).collect();
        let y: Vec<f64> = t.iter().map(|s| (s * 0.37).sin()).collect();
        let d = decimate(&t, &y, 500);
        assert!(d.len() <= 1002);
        let (lo, hi) = d.iter().fold((1.0f64, -1.0f64), |(a, b), p| (a.min(p.1), b.max(p.1)));
        assert!(lo < -0.999 && hi > 0.999);
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));
    }
}
