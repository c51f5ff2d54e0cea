//! The plots a rotordynamicist reads, as SVG (plotters' SVG backend needs no system fonts; PNG
//! would, so it is left to a converter such as `rsvg-convert`, see [`to_png`]).
//!
//! * [`run_plots`], for each run: the orbit (the disc centre path inside the bearing, in centre
//!   coordinates: the wall-contact circle r0 = R_b - R_d, each pin as a radial bar from r0
//!   inward by its protrusion, and the free-region boundary r_free(φ) (docs/model.md, pin
//!   geometry), equal axis scales); the radius r(t) with r0 and the free-region bounds toward a
//!   pin and between pins; the speed Ω/ω_n over time (Hz on the right axis) with the resonance
//!   bands shaded, the passage threshold, and the periods with the pins in.
//! * [`sweep`]: one outcome against a swept parameter, one line per value of a second one.

use crate::chart::{nice_ticks, tick_label, Res, FONT};
use crate::legend::{self, Glyph, Key, Shape};
use crate::metrics::{Layout, Metrics, Setup};
use crate::table::Table;
use crate::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::series::DashedLineSeries;
use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

pub(crate) const ORBIT: RGBColor = RGBColor(31, 90, 180);
pub(crate) const WALL: RGBColor = BLACK;
pub(crate) const PIN: RGBColor = RGBColor(200, 30, 30);
/// The free-region boundary of the orbit: grey, apart from the time colours of the path.
const FREE_ORBIT: RGBColor = RGBColor(110, 110, 110);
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

/// Drops orbit points (t, x, y) closer than `tol` to the last kept one (the picture cannot show
/// them), keeping the last.
fn thin_path(t: &[f64], x: &[f64], y: &[f64], tol: f64) -> Vec<(f64, f64, f64)> {
    let mut out: Vec<(f64, f64, f64)> = Vec::new();
    let mut last = None;
    for ((&s, &a), &b) in t.iter().zip(x).zip(y) {
        if !a.is_finite() || !b.is_finite() {
            continue;
        }
        last = Some((s, a, b));
        match out.last() {
            Some(&(_, pa, pb)) if (a - pa).hypot(b - pb) < tol => {}
            _ => out.push((s, a, b)),
        }
    }
    if let Some(l) = last.filter(|l| out.last() != Some(l)) {
        out.push(l);
    }
    out
}

/// Protrusion of each pin to draw, m: the largest recorded, else the setup's fixed value.
pub(crate) fn drawn_protrusions(table: &Table, layout: &Layout, setup: &Setup) -> Vec<f64> {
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

/// The colour of time fraction `f` (0 the start, 1 the end) on the orbit: viridis from dark
/// violet to green-yellow, stopping short of its pale yellow end, which is lost on white.
pub(crate) fn time_colour(f: f64) -> RGBColor {
    const RAMP: [(u8, u8, u8); 9] = [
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
    let u = 0.9 * f.clamp(0.0, 1.0) * (RAMP.len() - 1) as f64;
    let (i, w) = ((u.floor() as usize).min(RAMP.len() - 2), u - u.floor().min((RAMP.len() - 2) as f64));
    let mix = |a: u8, b: u8| (a as f64 + w * (b as f64 - a as f64)).round() as u8;
    let (a, b) = (RAMP[i], RAMP[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Pieces of the orbit drawn in one colour each.
const ORBIT_PIECES: usize = 160;

/// One piece of the orbit: its time span and its points (the previous piece's last point
/// first, so that the path is unbroken).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Piece {
    pub(crate) from: f64,
    pub(crate) to: f64,
    pub(crate) points: Vec<(f64, f64)>,
}

/// Splits the thinned path `pts` (t, x, y) into [`ORBIT_PIECES`] equal spans of [t0, t1], also
/// cut at each time of `cuts` (the pins going in or out), so that no piece straddles a change
/// of the pins' state and each piece's colour is of its own times.
pub(crate) fn orbit_pieces(pts: &[(f64, f64, f64)], t0: f64, t1: f64, cuts: &[f64]) -> Vec<Piece> {
    let span = (t1 - t0).max(1e-12);
    let mut edges: Vec<f64> =
        (0..=ORBIT_PIECES).map(|k| t0 + span * k as f64 / ORBIT_PIECES as f64).collect();
    edges.extend(cuts.iter().copied().filter(|c| *c > t0 && *c < t1));
    edges.sort_by(f64::total_cmp);
    edges.dedup_by(|a, b| (*a - *b).abs() < 1e-9 * span);
    let mut out: Vec<Piece> = Vec::new();
    let mut k = 0;
    for w in edges.windows(2) {
        let (from, to) = (w[0], w[1]);
        let mut points: Vec<(f64, f64)> =
            out.last().and_then(|p| p.points.last().copied()).into_iter().collect();
        while k < pts.len() && (pts[k].0 < to || (to == t1 && pts[k].0 <= to)) {
            points.push((pts[k].1, pts[k].2));
            k += 1;
        }
        if points.len() >= 2 {
            out.push(Piece { from, to, points });
        } else if let Some(p) = points.first().copied() {
            // Too few samples in this span: it continues the next piece.
            if out.is_empty() {
                out.push(Piece { from, to, points: vec![p] });
            }
        }
    }
    out.retain(|p| p.points.len() >= 2);
    out
}

/// Times as a legend lists them: the first four, then how many more.
fn times_list(ts: &[f64]) -> String {
    let mut s: Vec<String> = ts.iter().take(4).map(|t| format!("{t:.2}")).collect();
    if ts.len() > 4 {
        s.push(format!("and {} more", ts.len() - 4));
    }
    format!("{} s", s.join(", "))
}

/// Orbit of the disc centre inside the bearing (mm), with the wall-contact circle, the pins at
/// their largest protrusion and the free-region boundary. The path is coloured by time (the
/// scale on the right, with the periods of the pins in beside it), and marked where the pins
/// go in and come out: 20 s of orbit are a tangle otherwise.
pub(crate) fn orbit(run: &RunData, title: &str, path: &Path) -> Result<()> {
    wrap(path, orbit_inner(run, title, path))
}

/// The orbit's chart: millimetres on both axes.
type OrbitChart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn orbit_inner(run: &RunData, title: &str, path: &Path) -> Res<()> {
    let RunData { table, layout, setup, metrics: m } = *run;
    let t = table.time();
    let x = table.require(&layout.rotor("x"))?;
    let y = table.require(&layout.rotor("y"))?;
    let r0 = mm(setup.gap());
    let prot = drawn_protrusions(table, layout, setup);
    let rmax = x.iter().zip(y).map(|(a, b)| mm(a.hypot(*b))).filter(|v| v.is_finite()).fold(0.0, f64::max);
    let span = 1.08 * r0.max(rmax);
    let (t0, t1) = (m.t_start, m.t_end.max(m.t_start + 1e-9));
    let ins: Vec<f64> = m.pins_in_intervals.iter().map(|iv| iv[0]).collect();
    // A period still open at the end is not a retraction.
    let outs: Vec<f64> = m.pins_in_intervals.iter().map(|iv| iv[1]).filter(|b| *b < t1 - 1e-9).collect();
    let keys = orbit_keys(m, r0, &prot, (t0, t1), (&ins, &outs));

    let (w, h) = (800u32, 760u32);
    let root = root(path, (w, h + legend::height("", &keys, w)))?;
    let area = root.titled(title, (FONT, 22))?;
    let (upper, below) = legend::split(&area, "", &keys);
    let (main, bar) = upper.split_horizontally(w - 110);
    let mut chart = orbit_axes(&main, span)?;
    draw_bearing(&mut chart, setup, r0, &prot)?;
    let tol = span / 1500.0;
    let pts = thin_path(
        t,
        &x.iter().map(|v| mm(*v)).collect::<Vec<_>>(),
        &y.iter().map(|v| mm(*v)).collect::<Vec<_>>(),
        tol,
    );
    draw_orbit_path(&root, &mut chart, &pts, (t0, t1), (&ins, &outs))?;
    time_scale(&bar, &chart, (t0, t1), &m.pins_in_intervals, &ins, &outs)?;
    finish(&root, &below, &chart, "", &keys)
}

/// The orbit's legend: the bearing and pins, the path, and the pins' going in (`ins`) and out
/// (`outs`).
fn orbit_keys(
    m: &Metrics,
    r0: f64,
    prot: &[f64],
    (t0, t1): (f64, f64),
    (ins, outs): (&[f64], &[f64]),
) -> Vec<Key> {
    let lmax = prot.iter().copied().fold(0.0, f64::max);
    let mut keys = vec![Key::new(
        format!("wall contact r0 = {r0:.3} mm"),
        WALL,
        Glyph::Line { width: 2, dashed: false },
    )];
    if prot.iter().any(|&l| l > 0.0) {
        keys.push(Key::new(
            "free-region boundary r_free(φ)",
            FREE_ORBIT,
            Glyph::Line { width: 2, dashed: true },
        ));
        keys.push(Key::new(
            format!("pins, protrusion up to {:.3} mm", mm(lmax)),
            PIN,
            Glyph::Line { width: 6, dashed: false },
        ));
    }
    keys.push(Key::new(
        "disc centre path, coloured by time",
        time_colour(0.5),
        Glyph::Line { width: 2, dashed: false },
    ));
    keys.push(Key::new(format!("start, t = {t0:.2} s"), BLACK, Glyph::Marker(Shape::Ring)));
    keys.push(Key::new(format!("end, t = {t1:.2} s"), BLACK, Glyph::Marker(Shape::Cross)));
    if !ins.is_empty() {
        keys.push(Key::new(
            format!("{} at {}", pins_in_label(m), times_list(ins)),
            BLACK,
            Glyph::Marker(Shape::TriangleUp),
        ));
    }
    if !outs.is_empty() {
        keys.push(Key::new(
            format!("pins out at {}", times_list(outs)),
            BLACK,
            Glyph::Marker(Shape::TriangleDown),
        ));
    }
    if !m.pins_in_intervals.is_empty() {
        keys.push(Key::new("pins in (bar by the time scale)", PINS_IN, Glyph::Swatch));
    }
    keys
}

/// The orbit's axes on `main`, ±`span` mm at least.
fn orbit_axes<'a, 'b>(main: &'a DrawingArea<SVGBackend<'b>, Shift>, span: f64) -> Res<OrbitChart<'a, 'b>> {
    let (mw, mh) = main.dim_in_pixel();
    let (margin, xlab, ylab) = (15u32, 50u32, 60u32);
    // Equal scales: the same mm per pixel on both axes, the bearing centred.
    let (pw, ph) = ((mw - 2 * margin - ylab) as f64, (mh - 2 * margin - xlab) as f64);
    let (xr, yr) = if pw > ph {
        (-span * pw / ph..span * pw / ph, -span..span)
    } else {
        (-span..span, -span * ph / pw..span * ph / pw)
    };
    let mut chart = ChartBuilder::on(main)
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
    Ok(chart)
}

/// The wall-contact circle r0 (mm), and with pins the free-region boundary and each pin as a
/// radial bar of its protrusion `prot`.
fn draw_bearing(chart: &mut OrbitChart, setup: &Setup, r0: f64, prot: &[f64]) -> Res<()> {
    let circle = |rad: f64| {
        (0..=360).map(move |k| (rad * (k as f64).to_radians().cos(), rad * (k as f64).to_radians().sin()))
    };
    chart.draw_series(LineSeries::new(circle(r0), WALL.stroke_width(2)))?;
    if !prot.iter().any(|&l| l > 0.0) {
        return Ok(());
    }
    let free: Vec<(f64, f64)> = (0..=720)
        .map(|k| {
            let phi = TAU * k as f64 / 720.0;
            let rf = mm(models::geometry::free_radius(
                phi,
                setup.r_disc,
                setup.r_bearing,
                &setup.pin_angles,
                prot,
            ));
            (rf * phi.cos(), rf * phi.sin())
        })
        .collect();
    chart.draw_series(DashedLineSeries::new(free, 6, 4, FREE_ORBIT.stroke_width(2)))?;
    for (&a, &l) in setup.pin_angles.iter().zip(prot) {
        let (s, c) = a.sin_cos();
        let (ra, rb) = (r0, r0 - mm(l));
        chart.draw_series(LineSeries::new(vec![(ra * c, ra * s), (rb * c, rb * s)], PIN.stroke_width(6)))?;
    }
    Ok(())
}

/// The thinned path `pts` (t, x, y in mm) coloured by time over [t0, t1], with triangles where
/// the pins go in (`ins`) and out (`outs`), a ring at the start and a cross at the end.
fn draw_orbit_path(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    chart: &mut OrbitChart,
    pts: &[(f64, f64, f64)],
    (t0, t1): (f64, f64),
    (ins, outs): (&[f64], &[f64]),
) -> Res<()> {
    let cuts: Vec<f64> = ins.iter().chain(outs).copied().collect();
    for piece in orbit_pieces(pts, t0, t1, &cuts) {
        let c = time_colour((0.5 * (piece.from + piece.to) - t0) / (t1 - t0));
        chart.draw_series(LineSeries::new(piece.points, c.stroke_width(1)))?;
    }
    // The disc where a time falls: the last sample at or before it.
    let at = |s: f64| {
        pts.iter().rev().find(|p| p.0 <= s + 1e-12).or(pts.first()).map(|p| chart.backend_coord(&(p.1, p.2)))
    };
    for (times, shape) in [(ins, Shape::TriangleUp), (outs, Shape::TriangleDown)] {
        for &s in times.iter() {
            if let Some(p) = at(s) {
                legend::marker(root, shape, p, 7, WHITE)?;
                legend::marker(root, shape, p, 5, BLACK)?;
            }
        }
    }
    if let (Some(first), Some(last)) = (pts.first(), pts.last()) {
        legend::marker(root, Shape::Ring, chart.backend_coord(&(first.1, first.2)), 5, BLACK)?;
        legend::marker(root, Shape::Cross, chart.backend_coord(&(last.1, last.2)), 6, BLACK)?;
    }
    Ok(())
}

/// The time scale beside the orbit: the colours from t0 (bottom) to t1 (top) over the plot's
/// height, with ticks, the periods with the pins in as a bar on its left, and the pins' going in
/// and out as triangles.
fn time_scale<CT: CoordTranslate>(
    bar: &DrawingArea<SVGBackend<'_>, Shift>,
    chart: &ChartContext<'_, SVGBackend<'_>, CT>,
    (t0, t1): (f64, f64),
    pins_in: &[[f64; 2]],
    ins: &[f64],
    outs: &[f64],
) -> Res<()> {
    let (_, yr) = chart.plotting_area().get_pixel_range();
    let base = bar.get_base_pixel().1;
    let (top, bottom) = (yr.start - base, yr.end - 1 - base);
    let ypix = |s: f64| bottom - (((s - t0) / (t1 - t0)) * (bottom - top) as f64).round() as i32;
    let (x0, x1) = (22, 40);
    let steps = 120;
    for k in 0..steps {
        let (a, b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
        let (ya, yb) = (ypix(t0 + a * (t1 - t0)), ypix(t0 + b * (t1 - t0)));
        bar.draw(&Rectangle::new([(x0, yb), (x1, ya)], time_colour(0.5 * (a + b)).filled()))?;
    }
    bar.draw(&Rectangle::new([(x0, top), (x1, bottom)], BLACK.mix(0.5).stroke_width(1)))?;
    // Under the scale, clear of its top tick label.
    bar.draw(&Text::new("time [s]", (x0 - 10, bottom + 12), (FONT, 13)))?;
    let (ticks, step) = nice_ticks(t0, t1, 8);
    let max_abs = t0.abs().max(t1.abs());
    for s in ticks {
        let yy = ypix(s);
        bar.draw(&PathElement::new(vec![(x1, yy), (x1 + 4, yy)], BLACK.stroke_width(1)))?;
        let label = tick_label(s, step, max_abs);
        bar.draw(&Text::new(label, (x1 + 7, yy - 6), (FONT, 12)))?;
    }
    for iv in pins_in {
        bar.draw(&Rectangle::new([(x0 - 9, ypix(iv[1])), (x0 - 4, ypix(iv[0]))], PINS_IN.filled()))?;
    }
    for (times, shape) in [(ins, Shape::TriangleUp), (outs, Shape::TriangleDown)] {
        for &s in times {
            legend::marker(bar, shape, (x0 - 15, ypix(s)), 4, BLACK)?;
        }
    }
    Ok(())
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
) -> Res<()>
where
    DB::ErrorType: 'static,
{
    let style = PINS_IN.mix(PINS_IN_ALPHA).filled();
    chart.draw_series(iv.iter().map(|[a, b]| Rectangle::new([(*a, y.0), (*b, y.1)], style)))?;
    Ok(())
}

/// The opacity of the pins-in shading of the time plots.
const PINS_IN_ALPHA: f64 = 0.15;

/// The legend key of the pins-in shading, if there is any.
fn pins_in_key(m: &Metrics) -> Option<Key> {
    (!m.pins_in_intervals.is_empty())
        .then(|| Key::new(pins_in_label(m), PINS_IN, Glyph::Shade(PINS_IN_ALPHA)))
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
pub(crate) struct RunData<'a> {
    pub(crate) table: &'a Table,
    pub(crate) layout: &'a Layout,
    pub(crate) setup: &'a Setup,
    pub(crate) metrics: &'a Metrics,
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

/// Outlines the plot area of `chart`, draws the legend (`heading`, `keys`) in the strip `below`
/// lined up with it, and writes out `root`.
pub(crate) fn finish<CT: CoordTranslate>(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    below: &DrawingArea<SVGBackend<'_>, Shift>,
    chart: &ChartContext<'_, SVGBackend<'_>, CT>,
    heading: &str,
    keys: &[Key],
) -> Res<()> {
    legend::frame(root, chart)?;
    legend::draw(below, legend::left_of(below, chart), heading, keys)?;
    root.present()?;
    Ok(())
}

/// Radius of the disc centre over time (mm) with r0, the free-region bounds (pins at their largest
/// protrusion) and the periods with the pins in.
pub(crate) fn radius(run: &RunData, title: &str, path: &Path) -> Result<()> {
    wrap(path, radius_inner(run, title, path))
}

fn radius_inner(run: &RunData, title: &str, path: &Path) -> Res<()> {
    let RunData { table, layout, setup, metrics: m } = *run;
    let t = table.time();
    let x = table.require(&layout.rotor("x"))?;
    let y = table.require(&layout.rotor("y"))?;
    let r: Vec<f64> = x.iter().zip(y).map(|(a, b)| mm(a.hypot(*b))).collect();
    let r0 = mm(setup.gap());
    let top = 1.05 * r0.max(r.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max));
    let (t0, t1) = (m.t_start, m.t_end.max(m.t_start + 1e-9));
    let prot = drawn_protrusions(table, layout, setup);
    let bounds =
        prot.iter().copied().reduce(f64::min).filter(|l| *l > 0.0).and_then(|l| setup.free_bounds(l));

    let mut keys: Vec<Key> = pins_in_key(m).into_iter().collect();
    keys.push(Key::new(
        format!("r0 = {r0:.3} mm (wall contact)"),
        WALL,
        Glyph::Line { width: 2, dashed: false },
    ));
    if let Some((pin, corner)) = bounds {
        let dashed = Glyph::Line { width: 2, dashed: true };
        keys.push(Key::new(format!("r_free toward a pin = {:.3} mm", mm(pin)), PIN, dashed));
        keys.push(Key::new(format!("r_free between pins = {:.3} mm", mm(corner)), CORNER, dashed));
    }
    keys.push(Key::new("r(t)", ORBIT, Glyph::Line { width: 2, dashed: false }));

    let root = root(path, (960, 440 + legend::height("", &keys, 960)))?;
    let (upper, below) = legend::split(&root, "", &keys);
    let mut chart = captioned(&upper, title, 22, 60).build_cartesian_2d(t0..t1, 0.0..top)?;
    chart.configure_mesh().x_desc("time [s]").y_desc("radius r [mm]").label_style((FONT, 14)).draw()?;
    shade_intervals(&mut chart, &m.pins_in_intervals, (0.0, top))?;
    let hline = |v: f64| vec![(t0, v), (t1, v)];
    chart.draw_series(LineSeries::new(hline(r0), WALL.stroke_width(2)))?;
    if let Some((pin, corner)) = bounds {
        chart.draw_series(DashedLineSeries::new(hline(mm(pin)), 8, 5, PIN.stroke_width(2)))?;
        chart.draw_series(DashedLineSeries::new(hline(mm(corner)), 8, 5, CORNER.stroke_width(2)))?;
    }
    chart.draw_series(LineSeries::new(decimate(t, &r, 1500), ORBIT.stroke_width(1)))?;
    finish(&root, &below, &chart, "", &keys)
}

/// Spin speed over time as Ω/ω_n (Hz on the right axis), with the resonance bands shaded, the
/// passage threshold and the periods with the pins in.
pub(crate) fn speed(run: &RunData, title: &str, path: &Path) -> Result<()> {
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
    let top = 1.05 * data_max.max(passage).max(bands.first().map_or(0.0, |b| b.1));
    let (t0, t1) = (m.t_start, m.t_end.max(m.t_start + 1e-9));

    const BAND_ALPHA: f64 = 0.25;
    let mut keys = vec![Key::new(
        format!("resonance band ±{:.0} %", 100.0 * setup.band),
        BAND,
        Glyph::Shade(BAND_ALPHA),
    )];
    keys.extend(pins_in_key(m));
    keys.push(Key::new(format!("passage Ω = {passage:.2} ω_n"), PIN, Glyph::Line { width: 1, dashed: true }));
    keys.push(Key::new("Ω/ω_n", ORBIT, Glyph::Line { width: 2, dashed: false }));

    let root = root(path, (960, 440 + legend::height("", &keys, 960)))?;
    let (upper, below) = legend::split(&root, "", &keys);
    let mut chart = captioned(&upper, title, 22, 60)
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

    let band_style = BAND.mix(BAND_ALPHA).filled();
    chart.draw_series(bands.iter().map(|&(lo, hi)| Rectangle::new([(t0, lo), (t1, hi)], band_style)))?;
    shade_intervals(&mut chart, &m.pins_in_intervals, (bottom, top))?;
    chart.draw_series(DashedLineSeries::new(
        vec![(t0, passage), (t1, passage)],
        8,
        5,
        PIN.stroke_width(1),
    ))?;
    chart.draw_series(LineSeries::new(decimate(t, &om, 1500), ORBIT.stroke_width(2)))?;
    finish(&root, &below, &chart, "", &keys)
}

/// One case of a sweep: the swept value `x`, the value of the grouping parameter, the outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPoint {
    pub(crate) x: f64,
    pub(crate) group: String,
    pub(crate) y: f64,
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

    let keys: Vec<Key> = groups
        .iter()
        .enumerate()
        .map(|(k, g)| {
            Key::new(
                format!("{} = {g}", labels.group),
                PALETTE[k % PALETTE.len()],
                Glyph::LineMarker(Shape::of(k)),
            )
        })
        .collect();
    let root = root(path, (800, 500 + legend::height("", &keys, 800)))?;
    let (upper, below) = legend::split(&root, "", &keys);
    let mut chart = captioned(&upper, title, 22, 70).build_cartesian_2d(xmin - dx..xmax + dx, ymin..ytop)?;
    chart
        .configure_mesh()
        .x_desc(labels.x.as_str())
        .y_desc(labels.y.as_str())
        .label_style((FONT, 14))
        .draw()?;
    // Groups with equal outcomes would hide each other: each is shifted sideways by a little
    // (1 % of the axis a group) and has a marker shape of its own.
    let shift = |k: usize| (k as f64 - (groups.len() - 1) as f64 / 2.0) * 0.01 * (xmax - xmin + 2.0 * dx);
    for (k, g) in groups.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let mut line: Vec<(f64, f64)> =
            pts.iter().filter(|p| p.group == *g).map(|p| (p.x + shift(k), p.y)).collect();
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart.draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))?;
        for p in &line {
            legend::marker(&root, Shape::of(k), chart.backend_coord(p), 5, color)?;
        }
    }
    finish(&root, &below, &chart, "", &keys)
}

/// A plot written for a run: what it shows and where.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// What the plot shows, as the report's image caption.
    pub caption: String,
    /// The SVG file written.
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
    orbit(&run, &format!("{name}: orbit of the disc centre"), &p)?;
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
pub(crate) fn svg_to_png(svg: &Path, png: &Path) -> Result<()> {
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

/// Converts each figure to PNG beside its SVG with `rsvg-convert` (Debian: librsvg2-bin) if it is
/// on the PATH. On a terminal a bar shows the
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

    use crate::svg_test::{self as svg, Svg};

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

        let svg = Svg::read(&figs[0].path);
        assert!(svg.count("polyline") >= 6, "{:?}", svg.elems);
        let keys = [
            "disc centre path",
            "wall contact r0 = 5.000 mm",
            "free-region boundary",
            "pins, protrusion up to 1.749 mm",
            "pins in at 3.00 s",
            "pins out at 12.00 s",
        ];
        svg.assert_has(keys.iter().copied().chain(["x [mm]", "y [mm]", "time [s]"]));
        svg.assert_legend_outside(&keys);
        let svg = Svg::read(&figs[1].path);
        assert!(svg.count("rect") > 0, "pins-in shading");
        let keys = [
            "r(t)",
            "r0 = 5.000 mm",
            "r_free toward a pin = 3.251 mm",
            "r_free between pins = 4.758 mm",
            "pins in",
        ];
        svg.assert_has(keys);
        svg.assert_legend_outside(&keys);
        let svg = Svg::read(&figs[2].path);
        let keys = ["Ω/ω_n", "resonance band ±20 %", "pins in", "passage Ω = 1.50 ω_n"];
        svg.assert_has(keys.iter().copied().chain(["Ω/2π [Hz]"]));
        svg.assert_legend_outside(&keys);
        keep(figs.iter().map(|f| f.path.as_path()));
    }

    /// The colours of the orbit's path in the SVG (1 px polylines of the time colours), in order.
    fn path_colours(svg: &Svg) -> Vec<String> {
        svg.elems
            .iter()
            .filter(|(n, a)| n == "polyline" && a.iter().any(|(k, v)| k == "stroke-width" && v == "1"))
            .filter_map(|(_, a)| a.iter().find(|(k, _)| k == "stroke").map(|(_, v)| v.clone()))
            .collect()
    }

    fn hex(c: RGBColor) -> String {
        format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
    }

    /// The orbit is coloured by time: no piece of the path spans the pins going in (3 s) or out
    /// (12 s), the pieces before 3 s have colours of their own, not those after, and the SVG
    /// draws the path in those colours; the time scale's ticks and the pins-in bar beside it
    /// are there.
    #[test]
    fn the_orbit_is_coloured_by_time_and_marks_the_pins() {
        let dir = tempfile::tempdir().unwrap();
        let setup = Setup::appendix_a();
        let tab = pins_run(&setup);
        let layout = Layout::default();
        let m = Metrics::compute(&tab, &layout, &setup, &Options::default()).unwrap();
        assert_eq!(m.pins_in_intervals.len(), 1);
        let [on, off] = m.pins_in_intervals[0];
        assert!((on - 3.0).abs() < 2e-3 && (off - 12.0).abs() < 2e-3, "{on} {off}");

        let x = tab.column("rotor.x").unwrap().iter().map(|v| v * 1e3).collect::<Vec<_>>();
        let y = tab.column("rotor.y").unwrap().iter().map(|v| v * 1e3).collect::<Vec<_>>();
        let pts = thin_path(tab.time(), &x, &y, 1e-3);
        let pieces = orbit_pieces(&pts, m.t_start, m.t_end, &[on, off]);
        assert!(pieces.len() >= ORBIT_PIECES, "{}", pieces.len());
        for p in &pieces {
            for cut in [on, off] {
                assert!(!(p.from < cut && p.to > cut), "{p:?} spans {cut}");
            }
        }
        let colour =
            |p: &Piece| hex(time_colour((0.5 * (p.from + p.to) - m.t_start) / (m.t_end - m.t_start)));
        let before: Vec<String> = pieces.iter().filter(|p| p.to <= on).map(colour).collect();
        let after: Vec<String> = pieces.iter().filter(|p| p.from >= on).map(colour).collect();
        assert!(!before.is_empty() && !after.is_empty());
        assert!(before.iter().all(|c| !after.contains(c)), "a colour both before and after the pins go in");

        let path = dir.path().join("orbit.svg");
        orbit(&RunData { table: &tab, layout: &layout, setup: &setup, metrics: &m }, "orbit", &path).unwrap();
        let svg = Svg::read(&path);
        let drawn = path_colours(&svg);
        assert!(drawn.contains(&before[0]) && drawn.contains(after.last().unwrap()), "{drawn:?}");
        svg.assert_has(["time [s]", "0", "14"]);
        // The bar of the pins in beside the time scale.
        assert_eq!(svg.count_with("rect", "fill", &hex(PINS_IN)), 2, "the bar and its key");
        // The pins going in and out, on the orbit, on the time scale and in the legend.
        assert!(svg.markers("polygon", "#000000").len() >= 6);
        keep([path.as_path()]);
    }

    #[test]
    fn no_pin_run_draws_no_pins() {
        let dir = tempfile::tempdir().unwrap();
        let setup = Setup::appendix_a().without_pins();
        let figs = plots_of(&spiral_then_backward_roll(&setup).0, &setup, "nopins", dir.path());
        let svg = Svg::read(&figs[0].path);
        assert!(
            svg.has("disc centre path")
                && !svg.has("protrusion")
                && !svg.has("free-region")
                && !svg.has("pins in"),
            "{:?}",
            svg.texts
        );
        svg.assert_legend_outside(&["disc centre path", "start, t = 0.00 s"]);
        assert!(!Svg::read(&figs[2].path).has("pins in"));
        // The thinning keeps the file small: 20 001 samples, far fewer points.
        let size = std::fs::metadata(&figs[0].path).unwrap().len();
        assert!(size < 400_000, "{size} bytes");
        keep(figs.iter().map(|f| f.path.as_path()));
    }

    /// One line per group; groups with equal outcomes (6 and 8 here) both stay visible, by their
    /// markers' shapes and a small sideways shift.
    #[test]
    fn sweep_plot_has_one_line_per_group() {
        let dir = tempfile::tempdir().unwrap();
        let mut pts = Vec::new();
        for (g, scale) in [("4", 1.0), ("6", 0.3), ("8", 0.3)] {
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
        let svg = Svg::read(&p);
        assert_eq!(svg.curves().len(), 3);
        // Circles for 4, squares for 6, triangles for 8: four markers each and a key's.
        let squares = svg.markers("rect", &hex(PALETTE[1]));
        let triangles = svg.markers("polygon", &hex(PALETTE[2]));
        assert_eq!(
            (svg.markers("circle", &hex(PALETTE[0])).len(), squares.len(), triangles.len()),
            (5, 5, 5)
        );
        assert!(svg::nearest(&squares, &triangles) >= 3.0, "equal outcomes drawn on one spot");
        let keys = ["pins = 4", "pins = 6", "pins = 8"];
        svg.assert_has(keys.iter().copied().chain(["pulse rate [1/s]", "wall contact time [s]"]));
        svg.assert_legend_outside(&keys);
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
