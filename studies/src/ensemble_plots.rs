//! Plots of random ensembles (`[sweep] mode = "monte-carlo" | "latin-hypercube" | "sobol"`),
//! drawn from the master's tables, so that an output folder can be plotted again without
//! running anything:
//!
//! * [`probability_vs`]: each event's probability against a grid variable, one line per value of
//!   the other grid variables, with the 95 % Wilson band (`statistics.csv`); against named
//!   points (not numbers), a dot with its interval as a bar per point. Without a grid
//!   variable to plot against, [`probability_vs`] draws every event's probability and interval
//!   in one chart instead.
//! * [`ecdf`]: the empirical distribution function of each numeric metric, one curve per grid
//!   point (`sweep.csv`).
//! * [`convergence`]: the running estimate p(n) of an event's probability over the first n
//!   cases, in case order, with its Wilson interval (`sweep.csv`); the last point is the
//!   estimate and interval of `statistics.csv`.
//! * [`sobol_bars`]: S1 and ST per parameter with their bootstrap confidence
//!   (`sensitivity.csv`).
//! * [`divergence`]: the distance between the disc centres of two runs whose initial states
//!   differ by a tiny amount, on a log scale against time: chaos made visible.
//!
//! Every chart keeps its legend in a strip below the plot, clear of the data; series that can
//! coincide (equal probabilities at two points) carry markers of distinct shapes, staggered or
//! shifted sideways, so that none hides another (`legend.rs`).

use crate::analysis::{sanitize, Divergence};
use crate::chart::{nice_ticks, tick_label, Res, FONT};
use crate::csv_table::Csv;
use crate::legend::{self, text_width, Glyph, Key, Shape};
use crate::metrics::Layout;
use crate::plots::{captioned, decimate, finish, root, wrap, Figure, ORBIT, PALETTE, PIN, WALL};
use crate::table::Table;
use crate::{Error, Result};
use master::statistics::{event_stats, EventStats, CONFIDENCE};
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::series::DashedLineSeries;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The smallest distance drawn on the log axis of [`divergence`], m.
pub(crate) const DIVERGENCE_FLOOR: f64 = 1e-16;

/// Events whose convergence is plotted when present (see [`key_events`]).
pub(crate) const KEY_EVENTS: [&str; 3] =
    ["metric:passed_resonance", "metric:wall_contact_while_pins_in", "metric:backward_whirl"];

/// The numeric output drawn beside the events in [`sobol_bars`] (see [`sobol_outputs`]).
pub(crate) const SOBOL_VALUE: &str = "metric:final_speed_ratio";

/// The most grid points drawn as panels of one Sobol' chart.
const MAX_PANELS: usize = 6;

/// The events of `events` whose convergence is worth a plot: those of `metric:passed_resonance`,
/// `metric:wall_contact_while_pins_in` and `metric:backward_whirl` present, else all of them.
pub fn key_events(events: &[String]) -> Vec<String> {
    let key: Vec<String> =
        KEY_EVENTS.iter().filter(|k| events.iter().any(|e| e == *k)).map(|k| k.to_string()).collect();
    if key.is_empty() {
        events.to_vec()
    } else {
        key
    }
}

/// The outputs of a Sobol' study that get a bar chart: the `metric:` events, then
/// `metric:final_speed_ratio` if it is an output.
pub fn sobol_outputs(events: &[String], values: &[String]) -> Vec<String> {
    let mut out: Vec<String> = events.iter().filter(|e| e.starts_with("metric:")).cloned().collect();
    if values.iter().any(|v| v == SOBOL_VALUE) {
        out.push(SOBOL_VALUE.to_string());
    }
    out
}

/// The event and the numeric outputs of a `statistics.csv`, each in file order.
pub fn outputs_of(statistics: &Csv) -> (Vec<String>, Vec<String>) {
    let (Some(o), Some(p)) = (statistics.col("output"), statistics.col("p")) else {
        return (Vec::new(), Vec::new());
    };
    let (mut events, mut values) = (Vec::<String>::new(), Vec::<String>::new());
    for r in &statistics.rows {
        let list = if r.get(p).is_some_and(|s| !s.is_empty()) { &mut events } else { &mut values };
        if !list.contains(&r[o]) {
            list.push(r[o].clone());
        }
    }
    (events, values)
}

/// The numeric outputs of a `statistics.csv` that take one value in every case (min = max at
/// every grid point, the same at all), with that value: [`ecdf`] draws no curve for them.
pub fn constant_outputs(statistics: &Csv) -> Vec<(String, String)> {
    let (Some(o), Some(lo), Some(hi)) =
        (statistics.col("output"), statistics.col("min"), statistics.col("max"))
    else {
        return Vec::new();
    };
    let (_, values) = outputs_of(statistics);
    values
        .into_iter()
        .filter_map(|v| {
            let rows: Vec<&Vec<String>> = statistics.rows.iter().filter(|r| r[o] == v).collect();
            let first = rows.first()?[lo].clone();
            rows.iter().all(|r| r[lo] == first && r[hi] == first).then_some((v, first))
        })
        .collect()
}

/// The grid columns of a `statistics.csv` or `sensitivity.csv`: those before `output`.
pub fn grid_of(table: &Csv) -> Vec<String> {
    table.col("output").map(|o| table.header[..o].to_vec()).unwrap_or_default()
}

/// An output as titles show it: `metric:` dropped, `final:` values marked as such.
pub(crate) fn pretty(output: &str) -> String {
    if let Some(m) = output.strip_prefix("metric:") {
        m.to_string()
    } else if let Some(f) = output.strip_prefix("final:") {
        format!("{f} (final value)")
    } else {
        output.to_string()
    }
}

/// A metric with its unit, for an axis.
fn with_unit(output: &str) -> String {
    let name = pretty(output);
    let unit = match output.strip_prefix("metric:").unwrap_or("") {
        "wall_contact_time"
        | "wall_contact_time_after_pins_in"
        | "wall_contact_time_while_pins_in"
        | "pins_inserted_at" => "s",
        "max_radius_ratio" => "r_max / r0",
        "pin_impacts" => "count",
        "pin_force_max" => "N",
        "lost_steps" => "steps",
        "final_speed_ratio" => "Ω/ω_n",
        "final_speed" => "rad/s",
        _ => "",
    };
    if unit.is_empty() {
        name
    } else {
        format!("{name} [{unit}]")
    }
}

fn file_stem(output: &str) -> String {
    sanitize(output.strip_prefix("metric:").unwrap_or(output))
}

fn plot_err(path: &Path, message: impl Into<String>) -> Error {
    Error::Plot { path: path.display().to_string(), message: message.into() }
}

fn percent() -> String {
    format!("{:.0} %", 100.0 * CONFIDENCE)
}

// ---- axes ------------------------------------------------------------------------------------

/// A number in 4 significant digits, in scientific notation when far from 1.
fn short(x: f64) -> String {
    if x != 0.0 && !(1e-3..1e4).contains(&x.abs()) {
        format!("{x:.2e}")
    } else {
        format!("{x:.3}")
    }
}

/// A chart axis: numeric with nice ticks, or one position per category.
struct Axis {
    range: Range<f64>,
    ticks: Vec<f64>,
    step: f64,
    max_abs: f64,
    /// Categorical: the name at position i.
    names: Option<Vec<String>>,
}

impl Axis {
    /// Numeric over [lo, hi] padded by `pad` of the span (a degenerate span gets a width).
    fn numeric(lo: f64, hi: f64, pad: f64) -> Axis {
        let (lo, hi) = if hi > lo {
            let d = pad * (hi - lo);
            (lo - d, hi + d)
        } else {
            let d = if lo == 0.0 { 1.0 } else { 0.05 * lo.abs() };
            (lo - d, hi + d)
        };
        let (ticks, step) = nice_ticks(lo, hi, 8);
        Axis { range: lo..hi, ticks, step, max_abs: lo.abs().max(hi.abs()), names: None }
    }

    /// A count axis [0, n] with whole-number ticks.
    fn counts(n: usize) -> Axis {
        let hi = n.max(1) as f64;
        let (mut ticks, mut step) = nice_ticks(0.0, hi, 8);
        if step < 1.0 || step.fract() != 0.0 {
            step = if step < 1.0 { 1.0 } else { 2.0 * step };
            ticks = (0..).map(|k| k as f64 * step).take_while(|t| *t <= hi).collect();
        }
        Axis { range: 0.0..hi, ticks, step, max_abs: hi, names: None }
    }

    /// The probability axis [0, 1].
    fn unit() -> Axis {
        Axis {
            range: -0.02..1.02,
            ticks: (0..=5).map(|k| k as f64 * 0.2).collect(),
            step: 0.2,
            max_abs: 1.0,
            names: None,
        }
    }

    fn categorical(names: Vec<String>) -> Axis {
        let n = names.len();
        Axis {
            range: -0.5..n as f64 - 0.5,
            ticks: (0..n).map(|k| k as f64).collect(),
            step: 1.0,
            max_abs: n as f64,
            names: Some(names),
        }
    }

    fn label(&self, x: f64) -> String {
        match &self.names {
            Some(n) => n.get(x.round().max(0.0) as usize).cloned().unwrap_or_default(),
            None => tick_label(x, self.step, self.max_abs),
        }
    }

    fn coord(&self) -> Ticked {
        Ticked { lo: self.range.start, hi: self.range.end, ticks: self.ticks.clone() }
    }
}

/// A linear f64 coordinate whose ticks (and bold mesh lines) are exactly the given points and
/// which has no light mesh lines; labels come from the chart's label formatter.
struct Ticked {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

impl Ranged for Ticked {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let (len, frac) = (limit.1 - limit.0, (v - self.lo) / (self.hi - self.lo));
        if !frac.is_finite() || len == 0 {
            return limit.0 + len / 2;
        }
        limit.0 + (len as f64 * frac).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

// ---- layout ----------------------------------------------------------------------------------

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// A chart on the ticked axes of [`Axis::coord`].
type TickedChart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<Ticked, Ticked>>;

/// What a 960 x 520 chart with its legend below shows around its data: the axes with their
/// descriptions, and the legend's heading and keys.
struct Frame<'a> {
    x: &'a Axis,
    x_desc: String,
    y: &'a Axis,
    y_desc: String,
    heading: &'a str,
    keys: &'a [Key],
}

impl Frame<'_> {
    /// Writes the figure at `path`: `title` above, the chart with its mesh and axes, the data
    /// drawn by `data` (given the figure's whole area, for markers in pixels), the legend in a
    /// strip below.
    fn draw(
        &self,
        path: &Path,
        title: &str,
        data: impl FnOnce(&mut TickedChart<'_, '_>, &Area<'_>) -> Res<()>,
    ) -> Res<()> {
        let (x, y) = (self.x, self.y);
        let (w, h) = (960, 520);
        let root = root(path, (w, h + legend::height(self.heading, self.keys, w)))?;
        let area = root.titled(title, (FONT, 20))?;
        let (plot, below) = legend::split(&area, self.heading, self.keys);
        let mut chart = ChartBuilder::on(&plot)
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(x.coord(), y.coord())?;
        chart
            .configure_mesh()
            .x_desc(self.x_desc.as_str())
            .y_desc(self.y_desc.as_str())
            .x_label_formatter(&|v| x.label(*v))
            .y_label_formatter(&|v| y.label(*v))
            .label_style((FONT, 14))
            .draw()?;
        data(&mut chart, &root)?;
        legend::frame(&root, &chart)?;
        legend::draw(&below, legend::left_of(&below, &chart), self.heading, self.keys)?;
        root.present()?;
        Ok(())
    }
}

/// Draws markers (shape, pixel, radius, colour) after every line, which would cover them.
fn draw_marks(root: &Area<'_>, marks: &[(Shape, (i32, i32), i32, RGBColor)]) -> Res<()> {
    for &(shape, at, r, c) in marks {
        legend::marker(root, shape, at, r, c)?;
    }
    Ok(())
}

fn color(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

// ---- grid points -----------------------------------------------------------------------------

/// The grid points of a table (by the values of its grid columns), in order of first
/// appearance, and the point of each row.
struct Points {
    values: Vec<Vec<String>>,
    of_row: Vec<usize>,
}

impl Points {
    fn of(csv: &Csv, grid: &[String], rows: &[&Vec<String>]) -> Result<Points> {
        let idx: Vec<usize> = grid
            .iter()
            .map(|g| csv.col(g).ok_or_else(|| Error::Invalid(format!("no grid column `{g}`"))))
            .collect::<Result<_>>()?;
        let mut values: Vec<Vec<String>> = Vec::new();
        let mut of_row = Vec::with_capacity(rows.len());
        for r in rows {
            let v: Vec<String> = idx.iter().map(|&i| r.get(i).cloned().unwrap_or_default()).collect();
            let k = match values.iter().position(|p| *p == v) {
                Some(k) => k,
                None => {
                    values.push(v);
                    values.len() - 1
                }
            };
            of_row.push(k);
        }
        Ok(Points { values, of_row })
    }

    fn label(&self, k: usize) -> String {
        self.values[k].join(", ")
    }
}

/// The cells of each of `outputs` in the `sweep.csv` at `sweep` (grid columns `grid`) that
/// `cell` reads, split by grid point, with the grid points; outputs not in the table are
/// skipped.
#[allow(clippy::type_complexity)]
fn per_point<'o, T>(
    sweep: &Path,
    grid: &[String],
    outputs: &'o [String],
    cell: impl Fn(&str) -> Option<T>,
) -> Result<(Points, Vec<(&'o str, Vec<Vec<T>>)>)> {
    let csv = Csv::read(sweep)?;
    let rows: Vec<&Vec<String>> = csv.rows.iter().collect();
    let points = Points::of(&csv, grid, &rows)?;
    let mut columns = Vec::new();
    for o in outputs {
        let Some(c) = csv.col(o) else { continue };
        let mut per: Vec<Vec<T>> = (0..points.values.len()).map(|_| Vec::new()).collect();
        for (r, &p) in rows.iter().zip(&points.of_row) {
            if let Some(v) = r.get(c).and_then(|s| cell(s)) {
                per[p].push(v);
            }
        }
        columns.push((o.as_str(), per));
    }
    Ok((points, columns))
}

/// The legend heading of grid points: the grid's variable names.
fn grid_heading(grid: &[String]) -> String {
    grid.join(", ")
}

// ---- (a) probability against a grid variable ---------------------------------------------------

/// One event row of `statistics.csv`.
#[derive(Debug, Clone)]
struct EventRow {
    grid: Vec<String>,
    output: String,
    n: usize,
    p: f64,
    lo: f64,
    hi: f64,
}

fn event_rows(st: &Csv, grid: &[String], path: &Path) -> Result<Vec<EventRow>> {
    let col =
        |n: &str| st.col(n).ok_or_else(|| Error::Invalid(format!("{}: no column `{n}`", path.display())));
    let (o, n, p, lo, hi) = (col("output")?, col("n")?, col("p")?, col("p_lo")?, col("p_hi")?);
    let g: Vec<usize> = grid.iter().map(|c| col(c)).collect::<Result<_>>()?;
    let num = |s: &str| s.parse::<f64>().unwrap_or(f64::NAN);
    Ok(st
        .rows
        .iter()
        .filter(|r| r.get(p).is_some_and(|s| !s.is_empty()))
        .map(|r| EventRow {
            grid: g.iter().map(|&i| r[i].clone()).collect(),
            output: r[o].clone(),
            n: r[n].parse().unwrap_or(0),
            p: num(&r[p]),
            lo: num(&r[lo]),
            hi: num(&r[hi]),
        })
        .collect())
}

/// For each event of `statistics`, its probability against the first grid variable that takes
/// more than one value, one line per combination of the other grid variables, the Wilson band
/// shaded: `DIR/probability-<event>-vs-<variable>.svg`. Without such a variable (a pure
/// ensemble), one chart of every event's probability and interval: `DIR/probabilities.svg`.
pub fn probability_vs(statistics: &Path, dir: &Path) -> Result<Vec<Figure>> {
    let st = Csv::read(statistics)?;
    let grid = grid_of(&st);
    let mut rows = event_rows(&st, &grid, statistics)?;
    // The rotor metrics first, then the final values of Boolean variables.
    rows.sort_by_key(|r| !r.output.starts_with("metric:"));
    if rows.is_empty() {
        return Ok(Vec::new());
    }
    let distinct = |i: usize| {
        let mut v: Vec<&str> = Vec::new();
        for r in &rows {
            if !v.contains(&r.grid[i].as_str()) {
                v.push(&r.grid[i]);
            }
        }
        v.len()
    };
    let Some(xi) = (0..grid.len()).find(|&i| distinct(i) > 1) else {
        let path = dir.join("probabilities.svg");
        let points: Vec<Vec<String>> = rows.iter().fold(Vec::new(), |mut acc, r| {
            if !acc.contains(&r.grid) {
                acc.push(r.grid.clone());
            }
            acc
        });
        let caption = if grid.is_empty() {
            "probability of each event".to_string()
        } else {
            format!("probability of each event at {}", labelled(&grid, &points[0]))
        };
        wrap(&path, forest_inner(&rows, &caption, &path))?;
        return Ok(vec![Figure { caption, path }]);
    };
    let mut events: Vec<&str> = Vec::new();
    for r in &rows {
        if !events.contains(&r.output.as_str()) {
            events.push(&r.output);
        }
    }
    events.sort_by_key(|e| !e.starts_with("metric:"));
    let mut out = Vec::new();
    for ev in events {
        let mine: Vec<&EventRow> = rows.iter().filter(|r| r.output == ev).collect();
        let path = dir.join(format!("probability-{}-vs-{}.svg", file_stem(ev), sanitize(&grid[xi])));
        let caption = format!("P({}) against {}", pretty(ev), grid[xi]);
        wrap(&path, probability_inner(&mine, &grid, xi, &caption, &path))?;
        out.push(Figure { caption, path });
    }
    Ok(out)
}

fn labelled(grid: &[String], values: &[String]) -> String {
    grid.iter().zip(values).map(|(g, v)| format!("{g} = {v}")).collect::<Vec<_>>().join(", ")
}

/// The x axis of a probability plot: the values of grid variable `xi` as numbers, else one
/// position per value in file order.
struct GridAxis<'a> {
    names: Vec<&'a str>,
    numeric: bool,
    axis: Axis,
}

impl<'a> GridAxis<'a> {
    fn of(rows: &[&'a EventRow], xi: usize) -> GridAxis<'a> {
        let mut names: Vec<&str> = Vec::new();
        for r in rows {
            if !names.contains(&r.grid[xi].as_str()) {
                names.push(&r.grid[xi]);
            }
        }
        let numeric: Option<Vec<f64>> = names.iter().map(|s| s.parse::<f64>().ok()).collect();
        let axis = match &numeric {
            Some(v) => {
                let (lo, hi) = v.iter().fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(*x), b.max(*x)));
                Axis::numeric(lo, hi, 0.05)
            }
            None => Axis::categorical(names.iter().map(|s| s.to_string()).collect()),
        };
        GridAxis { names, numeric: numeric.is_some(), axis }
    }

    /// Where the value `s` sits on the axis.
    fn pos(&self, s: &str) -> f64 {
        if self.numeric {
            s.parse().unwrap_or(f64::NAN)
        } else {
            self.names.iter().position(|n| *n == s).map_or(f64::NAN, |k| k as f64)
        }
    }
}

fn probability_inner(rows: &[&EventRow], grid: &[String], xi: usize, title: &str, path: &Path) -> Res<()> {
    let gx = GridAxis::of(rows, xi);
    let axis = &gx.axis;
    // The other grid variables group the lines.
    let others: Vec<usize> = (0..grid.len()).filter(|&i| i != xi).collect();
    let key = |r: &EventRow| others.iter().map(|&i| r.grid[i].clone()).collect::<Vec<_>>().join(", ");
    let mut groups: Vec<String> = Vec::new();
    for r in rows {
        let k = key(r);
        if !groups.contains(&k) {
            groups.push(k);
        }
    }
    let n_min = rows.iter().map(|r| r.n).min().unwrap_or(0);
    let n_max = rows.iter().map(|r| r.n).max().unwrap_or(0);
    let n_text = if n_min == n_max { format!("n = {n_min}") } else { format!("n = {n_min}..{n_max}") };
    let nominal = axis.names.is_some();
    let keys = probability_keys(&groups, others.is_empty(), nominal);
    let heading = if others.is_empty() {
        n_text.clone()
    } else {
        others.iter().map(|&i| grid[i].as_str()).collect::<Vec<_>>().join(", ")
    };
    let frame = Frame {
        x: axis,
        x_desc: grid[xi].clone(),
        y: &Axis::unit(),
        y_desc: format!("probability ({} Wilson interval, {n_text})", percent()),
        heading: &heading,
        keys: &keys,
    };
    // Named points (a categorical axis) are not a scale to draw lines across: a dot with its
    // interval as a bar per point, the groups side by side. On a numeric axis the groups are
    // shifted sideways by a little (1.2 % of the axis a group) so equal values stay visible.
    let width = if groups.len() < 2 {
        0.0
    } else if nominal {
        (0.6 / groups.len() as f64).min(0.15)
    } else {
        0.012 * (axis.range.end - axis.range.start)
    };
    let cap_w = if nominal { 0.04 } else { 0.01 * (axis.range.end - axis.range.start) };
    frame.draw(path, title, |chart, root| {
        let mut marks = Vec::new();
        for (k, g) in groups.iter().enumerate() {
            let c = color(k);
            let shift = (k as f64 - (groups.len() - 1) as f64 / 2.0) * width;
            let mut pts: Vec<(f64, &EventRow)> =
                rows.iter().filter(|r| key(r) == *g).map(|r| (gx.pos(&r.grid[xi]) + shift, *r)).collect();
            pts.retain(|(x, r)| x.is_finite() && r.p.is_finite());
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            if nominal || pts.len() == 1 {
                draw_interval_bars(chart, &pts, c, cap_w)?;
            } else {
                draw_interval_band(chart, &pts, c)?;
            }
            marks.extend(pts.iter().map(|(x, r)| (Shape::of(k), chart.backend_coord(&(*x, r.p)), 5, c)));
        }
        draw_marks(root, &marks)
    })
}

/// The legend of a probability plot: one key per group of lines (`groups`), or one for the
/// probability and its interval when nothing groups them (`single`).
fn probability_keys(groups: &[String], single: bool, nominal: bool) -> Vec<Key> {
    let glyph =
        |k: usize| if nominal { Glyph::Marker(Shape::of(k)) } else { Glyph::BandMarker(Shape::of(k)) };
    if single {
        let what = if nominal { "interval (bar)" } else { "band" };
        vec![Key::new(format!("P, {} Wilson {what}", percent()), color(0), glyph(0))]
    } else {
        groups.iter().enumerate().map(|(k, g)| Key::new(g.clone(), color(k), glyph(k))).collect()
    }
}

/// Each point's interval as a vertical bar with caps `cap_w` wide either side.
fn draw_interval_bars(chart: &mut TickedChart, pts: &[(f64, &EventRow)], c: RGBColor, cap_w: f64) -> Res<()> {
    for (x, r) in pts {
        let bar = c.stroke_width(3);
        chart.draw_series(std::iter::once(PathElement::new(vec![(*x, r.lo), (*x, r.hi)], bar)))?;
        for e in [r.lo, r.hi] {
            let cap = vec![(*x - cap_w, e), (*x + cap_w, e)];
            chart.draw_series(std::iter::once(PathElement::new(cap, c.stroke_width(2))))?;
        }
    }
    Ok(())
}

/// The points' intervals as a shaded band, their probabilities as a line through it.
fn draw_interval_band(chart: &mut TickedChart, pts: &[(f64, &EventRow)], c: RGBColor) -> Res<()> {
    let band: Vec<(f64, f64)> =
        pts.iter().map(|(x, r)| (*x, r.lo)).chain(pts.iter().rev().map(|(x, r)| (*x, r.hi))).collect();
    chart.draw_series(std::iter::once(Polygon::new(band, c.mix(0.18).filled())))?;
    chart.draw_series(LineSeries::new(pts.iter().map(|(x, r)| (*x, r.p)), c.stroke_width(2)))?;
    Ok(())
}

/// Every event's probability as a dot with its interval as a bar, one row per event.
fn forest_inner(rows: &[EventRow], title: &str, path: &Path) -> Res<()> {
    let n = rows.len();
    let names: Vec<String> = rows.iter().rev().map(|r| pretty(&r.output)).collect();
    let notes: Vec<String> =
        rows.iter().rev().map(|r| format!("{:.3} [{:.3}, {:.3}], n = {}", r.p, r.lo, r.hi, r.n)).collect();
    let left = names.iter().map(|s| text_width(s)).max().unwrap_or(0) + 20;
    let right = notes.iter().map(|s| text_width(s)).max().unwrap_or(0) + 20;
    let root = root(path, ((620 + left + right).max(900), 140 + 34 * n as u32))?;
    let x = Axis::unit();
    let cats = Axis::categorical(names);
    let notes_axis = Axis::categorical(notes);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(left)
        .right_y_label_area_size(right)
        .build_cartesian_2d(x.coord(), cats.coord())?
        .set_secondary_coord(x.coord(), notes_axis.coord());
    chart
        .configure_mesh()
        .x_desc(format!("probability (dot) and its {} Wilson interval (bar)", percent()))
        .x_label_formatter(&|v| x.label(*v))
        .y_label_formatter(&|v| cats.label(*v))
        .label_style((FONT, 14))
        .draw()?;
    chart
        .configure_secondary_axes()
        .y_label_formatter(&|v| notes_axis.label(*v))
        .label_style((FONT, 13))
        .draw()?;
    for (i, r) in rows.iter().rev().enumerate() {
        let y = i as f64;
        let c = color(0);
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(r.lo, y), (r.hi, y)], c.stroke_width(3))))?;
        for e in [r.lo, r.hi] {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(e, y - 0.15), (e, y + 0.15)],
                c.stroke_width(2),
            )))?;
        }
        chart.draw_series(std::iter::once(Circle::new((r.p, y), 5, c.filled())))?;
    }
    root.present()?;
    Ok(())
}

// ---- (b) ECDF per metric -----------------------------------------------------------------------

/// The most steps drawn per ECDF curve (more cases are drawn at evenly spaced ranks).
const ECDF_POINTS: usize = 2000;

/// Markers per ECDF curve.
const ECDF_MARKERS: usize = 6;

/// For each output in `metrics` found in `sweep` (a `sweep.csv` whose grid columns are
/// `grid`), the ECDF of its per-case values, one curve per grid point:
/// `DIR/ecdf-<metric>.svg`. Outputs without a finite value, or with one value in every case
/// (see [`constant_outputs`]), are skipped.
pub fn ecdf(sweep: &Path, grid: &[String], metrics: &[String], dir: &Path) -> Result<Vec<Figure>> {
    let number = |s: &str| s.parse::<f64>().ok().filter(|v| v.is_finite());
    let (points, columns) = per_point(sweep, grid, metrics, number)?;
    let mut out = Vec::new();
    for (m, mut per) in columns {
        let mut all = per.iter().flatten();
        let Some(first) = all.next().copied() else { continue };
        if all.all(|v| *v == first) {
            continue;
        }
        for v in &mut per {
            v.sort_by(f64::total_cmp);
        }
        let path = dir.join(format!("ecdf-{}.svg", file_stem(m)));
        let caption = format!("distribution of {} (ECDF)", pretty(m));
        wrap(&path, ecdf_inner(&per, &points, grid, m, &caption, &path))?;
        out.push(Figure { caption, path });
    }
    Ok(out)
}

/// The ECDF of sorted `v` as a step path from `x0` (left of the data) to `x1` (right of it).
fn ecdf_path(v: &[f64], x0: f64, x1: f64) -> Vec<(f64, f64)> {
    let n = v.len();
    let ranks: Vec<usize> = if n <= ECDF_POINTS {
        (0..n).collect()
    } else {
        (0..ECDF_POINTS).map(|j| j * (n - 1) / (ECDF_POINTS - 1)).collect()
    };
    let mut out = vec![(x0, 0.0)];
    let mut below = 0.0;
    for i in ranks {
        out.push((v[i], below));
        below = (i + 1) as f64 / n as f64;
        out.push((v[i], below));
    }
    out.push((x1, 1.0));
    out
}

fn ecdf_inner(
    per: &[Vec<f64>],
    points: &Points,
    grid: &[String],
    metric: &str,
    title: &str,
    path: &Path,
) -> Res<()> {
    let all = per.iter().flatten();
    let (lo, hi) = all.fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(*x), b.max(*x)));
    let x = Axis::numeric(lo, hi, 0.04);
    let y = Axis::unit();
    let keys: Vec<Key> = per
        .iter()
        .enumerate()
        .filter(|(_, v)| !v.is_empty())
        .map(|(k, v)| {
            let text = if grid.is_empty() {
                format!("all cases (n = {})", v.len())
            } else {
                format!("{} (n = {})", points.label(k), v.len())
            };
            Key::new(text, color(k), Glyph::LineMarker(Shape::of(k)))
        })
        .collect();
    let heading = grid_heading(grid);
    let frame = Frame {
        x: &x,
        x_desc: with_unit(metric),
        y: &y,
        y_desc: "fraction of cases ≤ x".into(),
        heading: &heading,
        keys: &keys,
    };
    let count = per.len();
    frame.draw(path, title, |chart, root| {
        let mut marks = Vec::new();
        for (k, v) in per.iter().enumerate().filter(|(_, v)| !v.is_empty()) {
            chart.draw_series(LineSeries::new(
                ecdf_path(v, x.range.start, x.range.end),
                color(k).stroke_width(2),
            ))?;
            // Markers where the curve crosses staggered levels: on its risers, at heights of
            // their own, so that equal distributions show every curve's markers.
            for level in legend::staggered(k, count, ECDF_MARKERS) {
                let i = ((level * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
                marks.push((Shape::of(k), chart.backend_coord(&(v[i], level)), 4, color(k)));
            }
        }
        draw_marks(root, &marks)
    })
}

// ---- (c) convergence -------------------------------------------------------------------------

/// The most points drawn per convergence curve.
const CONVERGENCE_POINTS: usize = 2000;

/// Markers per convergence curve.
const CONVERGENCE_MARKERS: usize = 8;

/// An event's cell in `sweep.csv`: `true`/`false` (or `1`/`0`); empty when the case has no
/// outcome.
fn event_cell(s: &str) -> Option<bool> {
    match s.trim() {
        "true" => Some(true),
        "false" => Some(false),
        t => t.parse::<f64>().ok().filter(|v| v.is_finite()).map(|v| v != 0.0),
    }
}

/// The estimate and Wilson interval after each of the first n = 1..len outcomes.
pub fn running_estimate(hits: &[bool]) -> Vec<EventStats> {
    let mut k = 0;
    hits.iter()
        .enumerate()
        .map(|(i, &h)| {
            k += usize::from(h);
            event_stats(k, i + 1).expect("n >= 1")
        })
        .collect()
}

/// For each event in `events` found in `sweep` (a `sweep.csv` whose grid columns are `grid`),
/// the running estimate p(n) and its Wilson interval against the number of cases n, in case
/// order, one curve per grid point (cases without the outcome, e.g. failed ones, are left
/// out, as in `statistics.csv`): `DIR/convergence-<event>.svg`.
pub fn convergence(sweep: &Path, grid: &[String], events: &[String], dir: &Path) -> Result<Vec<Figure>> {
    let (points, columns) = per_point(sweep, grid, events, event_cell)?;
    let mut out = Vec::new();
    for (ev, per) in columns {
        if per.iter().all(Vec::is_empty) {
            continue;
        }
        let path = dir.join(format!("convergence-{}.svg", file_stem(ev)));
        let caption = format!("convergence of P({})", pretty(ev));
        wrap(&path, convergence_inner(&per, &points, grid, &caption, &path))?;
        out.push(Figure { caption, path });
    }
    Ok(out)
}

fn convergence_inner(
    per: &[Vec<bool>],
    points: &Points,
    grid: &[String],
    title: &str,
    path: &Path,
) -> Res<()> {
    let runs: Vec<Vec<EventStats>> = per.iter().map(|h| running_estimate(h)).collect();
    let n_max = per.iter().map(Vec::len).max().unwrap_or(1);
    let x = Axis::counts(n_max);
    let y = Axis::unit();
    let keys: Vec<Key> = runs
        .iter()
        .enumerate()
        .filter_map(|(k, r)| r.last().map(|e| (k, e)))
        .map(|(k, e)| {
            let at = if grid.is_empty() { String::new() } else { format!("{}: ", points.label(k)) };
            let text = format!("{at}p = {:.3} [{:.3}, {:.3}], {}/{}", e.p, e.p_lo, e.p_hi, e.hits, e.n);
            Key::new(text, color(k), Glyph::BandMarker(Shape::of(k)))
        })
        .collect();
    let heading = if grid.is_empty() { "final estimate".to_string() } else { grid_heading(grid) };
    let frame = Frame {
        x: &x,
        x_desc: "number of cases n (in case order)".into(),
        y: &y,
        y_desc: format!("p(n) and its {} Wilson interval", percent()),
        heading: &heading,
        keys: &keys,
    };
    let count = runs.len();
    frame.draw(path, title, |chart, root| {
        let mut marks = Vec::new();
        for (k, r) in runs.iter().enumerate().filter(|(_, r)| !r.is_empty()) {
            let c = color(k);
            let stride = r.len().div_ceil(CONVERGENCE_POINTS).max(1);
            let idx: Vec<usize> = (0..r.len()).step_by(stride).chain([r.len() - 1]).collect();
            let mut idx = idx;
            idx.dedup();
            let at = |i: usize| (i + 1) as f64;
            let band: Vec<(f64, f64)> = idx
                .iter()
                .map(|&i| (at(i), r[i].p_lo))
                .chain(idx.iter().rev().map(|&i| (at(i), r[i].p_hi)))
                .collect();
            chart.draw_series(std::iter::once(Polygon::new(band, c.mix(0.15).filled())))?;
            chart.draw_series(LineSeries::new(idx.iter().map(|&i| (at(i), r[i].p)), c.stroke_width(2)))?;
            // Markers at staggered n: points with equal p(n) (all 0, all 1) show every series.
            for s in legend::staggered(k, count, CONVERGENCE_MARKERS) {
                let i = (s * (r.len() - 1) as f64).round() as usize;
                marks.push((Shape::of(k), chart.backend_coord(&(at(i), r[i].p)), 4, c));
            }
        }
        draw_marks(root, &marks)
    })
}

// ---- (d) Sobol' indices --------------------------------------------------------------------------

/// One parameter's indices at one grid point.
#[derive(Debug, Clone)]
struct IndexRow {
    grid: Vec<String>,
    parameter: String,
    s1: f64,
    s1_conf: f64,
    st: f64,
    st_conf: f64,
}

/// For each output in `outputs` found in `sensitivity` (all of its outputs if `outputs` is
/// empty), grouped bars of S1 and ST per parameter with ±conf error bars, one panel per grid
/// point (the first `MAX_PANELS`): `DIR/sobol-<output>.svg`.
pub fn sobol_bars(sensitivity: &Path, outputs: &[String], dir: &Path) -> Result<Vec<Figure>> {
    let s = Csv::read(sensitivity)?;
    let grid = grid_of(&s);
    let col = |n: &str| {
        s.col(n).ok_or_else(|| Error::Invalid(format!("{}: no column `{n}`", sensitivity.display())))
    };
    let (o, pa) = (col("output")?, col("parameter")?);
    let (s1, s1c, st, stc) = (col("S1")?, col("S1_conf")?, col("ST")?, col("ST_conf")?);
    let num = |x: &str| x.parse::<f64>().unwrap_or(f64::NAN);
    let mut present: Vec<String> = Vec::new();
    for r in &s.rows {
        if !present.contains(&r[o]) {
            present.push(r[o].clone());
        }
    }
    let wanted: Vec<String> = if outputs.is_empty() {
        present.clone()
    } else {
        outputs.iter().filter(|w| present.contains(w)).cloned().collect()
    };
    let mut out = Vec::new();
    for w in &wanted {
        let rows: Vec<IndexRow> = s
            .rows
            .iter()
            .filter(|r| r[o] == *w)
            .map(|r| IndexRow {
                grid: r[..grid.len()].to_vec(),
                parameter: r[pa].clone(),
                s1: num(&r[s1]),
                s1_conf: num(&r[s1c]),
                st: num(&r[st]),
                st_conf: num(&r[stc]),
            })
            .collect();
        let path = dir.join(format!("sobol-{}.svg", file_stem(w)));
        let caption = format!("Sobol' indices of {}", pretty(w));
        wrap(&path, sobol_inner(&rows, &grid, &caption, &path))?;
        out.push(Figure { caption, path });
    }
    Ok(out)
}

fn sobol_inner(rows: &[IndexRow], grid: &[String], title: &str, path: &Path) -> Res<()> {
    let mut params: Vec<String> = Vec::new();
    let mut points: Vec<Vec<String>> = Vec::new();
    for r in rows {
        if !params.contains(&r.parameter) {
            params.push(r.parameter.clone());
        }
        if !points.contains(&r.grid) {
            points.push(r.grid.clone());
        }
    }
    let shown = points.len().min(MAX_PANELS);
    let y = index_scale(rows);
    let x = Axis::categorical(params.clone());
    let keys = sobol_keys(&off_scale(rows, &points[..shown], &y));
    let title = if points.len() > shown {
        format!("{title} (first {shown} of {} grid points)", points.len())
    } else {
        title.to_string()
    };
    let panel_h = 340u32;
    let w = (180 * params.len() as u32 + 160).max(640);
    let root = root(path, (w, 50 + panel_h * shown as u32 + legend::height("", &keys, w)))?;
    let area = root.titled(&title, (FONT, 20))?;
    let (plot, below) = legend::split(&area, "", &keys);
    let panels = plot.split_evenly((shown, 1));
    let mut left = 0;
    for (panel, g) in panels.iter().zip(&points) {
        let caption = (!grid.is_empty()).then(|| labelled(grid, g));
        let chart = sobol_panel(panel, caption, (&x, &y), &params, rows.iter().filter(|r| r.grid == *g))?;
        legend::frame(&root, &chart)?;
        left = legend::left_of(&below, &chart);
    }
    legend::draw(&below, left, "", &keys)?;
    root.present()?;
    Ok(())
}

/// One scale for every panel: [0, 1] at least, stretched to the indices themselves and to the
/// error bars' ends within [-1, 2] (a small ensemble's intervals can be huge); bars beyond it
/// end in an arrowhead and are listed in the legend.
fn index_scale(rows: &[IndexRow]) -> Axis {
    let values = rows.iter().flat_map(|r| [r.s1, r.st]).filter(|v| v.is_finite());
    let (vlo, vhi) = values.fold((0.0f64, 1.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let ends =
        rows.iter().flat_map(|r| [r.s1 - r.s1_conf, r.s1 + r.s1_conf, r.st - r.st_conf, r.st + r.st_conf]);
    let (elo, ehi) = ends.filter(|v| v.is_finite()).fold((0.0f64, 1.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = (vlo.min(elo.max(-1.0)).max(-5.0), vhi.max(ehi.min(2.0)).min(5.0));
    Axis::numeric(lo, hi, 0.03)
}

/// The legend's lines on the error bars of the `shown` grid points that run off the scale `y`.
fn off_scale(rows: &[IndexRow], shown: &[Vec<String>], y: &Axis) -> Vec<String> {
    let (ylo, yhi) = (y.range.start, y.range.end);
    let mut out: Vec<String> = Vec::new();
    for g in shown {
        for r in rows.iter().filter(|r| r.grid == *g) {
            for (name, v, conf) in [("S1", r.s1, r.s1_conf), ("ST", r.st, r.st_conf)] {
                if v.is_finite() && (v + conf > yhi || v - conf < ylo) {
                    let at = if shown.len() > 1 { format!(" at {}", g.join(", ")) } else { String::new() };
                    out.push(format!("{name} {}{at}: {} ± {}", r.parameter, short(v), short(conf)));
                }
            }
        }
    }
    out
}

/// The colours of the S1 and ST bars.
const S1_FILL: RGBColor = PALETTE[0];
const ST_FILL: RGBColor = PALETTE[1];

fn sobol_keys(off_scale: &[String]) -> Vec<Key> {
    let mut keys = vec![
        Key::new("S1 (first order)", S1_FILL, Glyph::Swatch),
        Key::new("ST (total)", ST_FILL, Glyph::Swatch),
        Key::new(format!("±conf ({} bootstrap)", percent()), BLACK, Glyph::ErrorBar),
    ];
    if !off_scale.is_empty() {
        keys.push(Key::new("off the scale (arrowheads):", BLACK, Glyph::Note));
        keys.extend(off_scale.iter().map(|t| Key::new(t.clone(), BLACK, Glyph::Note)));
    }
    keys
}

/// One grid point's panel: the S1 and ST bars of each of `params` side by side.
fn sobol_panel<'a, 'b, 'r>(
    panel: &'a Area<'b>,
    caption: Option<String>,
    (x, y): (&Axis, &Axis),
    params: &[String],
    rows: impl Iterator<Item = &'r IndexRow>,
) -> Res<TickedChart<'a, 'b>> {
    let mut b = ChartBuilder::on(panel);
    b.margin(12).x_label_area_size(35).y_label_area_size(60);
    if let Some(c) = caption {
        b.caption(c, (FONT, 15));
    }
    let mut chart = b.build_cartesian_2d(x.coord(), y.coord())?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .y_desc("Sobol' index")
        .x_label_formatter(&|v| x.label(*v))
        .y_label_formatter(&|v| y.label(*v))
        .label_style((FONT, 14))
        .draw()?;
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(x.range.start, 0.0), (x.range.end, 0.0)],
        BLACK.stroke_width(1),
    )))?;
    for r in rows {
        let Some(i) = params.iter().position(|p| *p == r.parameter) else { continue };
        for (off, v, conf, c) in [(-0.19, r.s1, r.s1_conf, S1_FILL), (0.19, r.st, r.st_conf, ST_FILL)] {
            index_bar(&mut chart, i as f64 + off, (v, conf), c, y)?;
        }
    }
    Ok(chart)
}

/// An index `v` as a bar at `xc`, its ±`conf` as an error bar: a cap where the error bar ends,
/// an arrowhead where it runs off the scale `y`.
fn index_bar(chart: &mut TickedChart, xc: f64, (v, conf): (f64, f64), c: RGBColor, y: &Axis) -> Res<()> {
    let (ylo, yhi) = (y.range.start, y.range.end);
    if !v.is_finite() {
        return Ok(());
    }
    chart.draw_series(std::iter::once(Rectangle::new(
        [(xc - 0.16, 0.0), (xc + 0.16, v.clamp(ylo, yhi))],
        c.filled(),
    )))?;
    if !(conf.is_finite() && conf > 0.0) {
        return Ok(());
    }
    let arrow = 0.035 * (yhi - ylo);
    let (a, b) = ((v - conf).max(ylo), (v + conf).min(yhi));
    let s = BLACK.stroke_width(2);
    chart.draw_series(std::iter::once(PathElement::new(vec![(xc, a), (xc, b)], s)))?;
    for (e, clipped, dir) in [(a, v - conf < ylo, -1.0), (b, v + conf > yhi, 1.0)] {
        if clipped {
            let head = vec![(xc - 0.05, e - dir * arrow), (xc + 0.05, e - dir * arrow), (xc, e)];
            chart.draw_series(std::iter::once(Polygon::new(head, BLACK.filled())))?;
        } else {
            let cap = vec![(xc - 0.06, e), (xc + 0.06, e)];
            chart.draw_series(std::iter::once(PathElement::new(cap, s)))?;
        }
    }
    Ok(())
}

// ---- (e) divergence of two runs ------------------------------------------------------------------

/// The distance between the disc centres of two runs over time.
#[derive(Debug, Clone, PartialEq)]
pub struct DivergenceCurve {
    /// The sample times, s (those of the first run that the second covers).
    pub time: Vec<f64>,
    /// |r_a(t) - r_b(t)|, m (not floored).
    pub distance: Vec<f64>,
}

impl DivergenceCurve {
    /// The distance between the runs in `a` and `b` (trajectory tables with the rotor's `x`
    /// and `y`), at the times of `a` that `b` covers (`b` linearly interpolated when its
    /// times differ).
    pub(crate) fn of(a: &Table, b: &Table, layout: &Layout) -> Result<DivergenceCurve> {
        let (xa, ya) = (a.require(&layout.rotor("x"))?, a.require(&layout.rotor("y"))?);
        let (xb, yb) = (b.require(&layout.rotor("x"))?, b.require(&layout.rotor("y"))?);
        let (ta, tb) = (a.time(), b.time());
        let same =
            ta.len() <= tb.len() && ta.iter().zip(tb).all(|(s, u)| (s - u).abs() <= 1e-9 * s.abs().max(1.0));
        let (mut time, mut distance) = (Vec::with_capacity(ta.len()), Vec::with_capacity(ta.len()));
        let mut j = 0;
        for (i, &t) in ta.iter().enumerate() {
            let (x, y) = if same {
                (xb[i], yb[i])
            } else {
                if tb.is_empty() || t < tb[0] || t > tb[tb.len() - 1] {
                    continue;
                }
                while j + 1 < tb.len() && tb[j + 1] < t {
                    j += 1;
                }
                let k = (j + 1).min(tb.len() - 1);
                let w = if tb[k] > tb[j] { (t - tb[j]) / (tb[k] - tb[j]) } else { 0.0 };
                (xb[j] + w * (xb[k] - xb[j]), yb[j] + w * (yb[k] - yb[j]))
            };
            time.push(t);
            distance.push((xa[i] - x).hypot(ya[i] - y));
        }
        Ok(DivergenceCurve { time, distance })
    }

    /// The first time the distance exceeds `level`.
    pub fn first_above(&self, level: f64) -> Option<f64> {
        self.time.iter().zip(&self.distance).find(|(_, d)| **d > level).map(|(t, _)| *t)
    }

    pub(crate) fn max(&self) -> f64 {
        self.distance.iter().copied().filter(|d| d.is_finite()).fold(0.0, f64::max)
    }
}

/// The distance between the disc centres of the runs in the trajectory CSVs `a` and `b` (the
/// second started with `spec.variable` increased by `spec.delta`) on a log axis against time,
/// floored at 1e-16 m; `limit` (e.g. 2 r0, the largest distance two orbits inside
/// the clearance can have) is drawn as a line. Returns the curve.
pub fn divergence(
    a: &Path,
    b: &Path,
    layout: &Layout,
    spec: &Divergence,
    limit: Option<f64>,
    path: &Path,
) -> Result<DivergenceCurve> {
    let curve = DivergenceCurve::of(&Table::from_path(a)?, &Table::from_path(b)?, layout)?;
    if curve.time.len() < 2 {
        return Err(plot_err(path, "the two runs share fewer than two times"));
    }
    wrap(path, divergence_inner(&curve, spec, limit, path))?;
    Ok(curve)
}

fn divergence_inner(c: &DivergenceCurve, spec: &Divergence, limit: Option<f64>, path: &Path) -> Res<()> {
    let floor = DIVERGENCE_FLOOR.min(spec.delta.abs() / 100.0).max(1e-300);
    let d: Vec<f64> = c.distance.iter().map(|v| v.max(floor)).collect();
    let top = c.max().max(limit.unwrap_or(0.0)).max(spec.delta.abs()).max(floor * 10.0) * 5.0;
    let (e0, e1) = (floor.log10().floor() as i32, top.log10().ceil() as i32);
    let every = if e1 - e0 > 12 { 2 } else { 1 };
    let ticks: Vec<f64> = (e0..=e1).filter(|e| (e - e0) % every == 0).map(|e| 10f64.powi(e)).collect();
    let (t0, t1) = (c.time[0], c.time[c.time.len() - 1]);
    let x = Axis::numeric(t0, t1, 0.0);
    let title =
        format!("Two runs whose {} differs by {:e}: distance of the disc centres", spec.variable, spec.delta);

    let mut keys = vec![Key::new(
        format!("initial difference of {}: {:e}", spec.variable, spec.delta),
        PIN,
        Glyph::Line { width: 1, dashed: true },
    )];
    let limit = limit.filter(|l| *l > 0.0);
    if let Some(l) = limit {
        let text = format!("2 r0 = {:.3} mm (largest possible)", l * 1e3);
        keys.push(Key::new(text, WALL, Glyph::Line { width: 2, dashed: true }));
    }
    keys.push(Key::new(
        format!("distance (floored at {floor:e} m)"),
        ORBIT,
        Glyph::Line { width: 2, dashed: false },
    ));
    let root = root(path, (960, 520 + legend::height("", &keys, 960)))?;
    let (top, below) = legend::split(&root, "", &keys);
    let mut chart = captioned(&top, &title, 20, 70)
        .build_cartesian_2d(x.coord(), (10f64.powi(e0)..10f64.powi(e1)).log_scale().with_key_points(ticks))?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc("|r_a − r_b| [m] (log scale)")
        .x_label_formatter(&|v| x.label(*v))
        .y_label_formatter(&|v| format!("1e{}", v.log10().round() as i32))
        .label_style((FONT, 14))
        .draw()?;
    let hline = |v: f64| vec![(t0, v), (t1, v)];
    chart.draw_series(DashedLineSeries::new(
        hline(spec.delta.abs().max(floor)),
        6,
        4,
        PIN.stroke_width(1),
    ))?;
    if let Some(l) = limit {
        chart.draw_series(DashedLineSeries::new(hline(l), 8, 5, WALL.stroke_width(2)))?;
    }
    chart.draw_series(LineSeries::new(decimate(&c.time, &d, 1500), ORBIT.stroke_width(1)))?;
    finish(&root, &below, &chart, "", &keys)
}

/// Where the divergence runs of an ensemble in `out_dir` are written.
pub(crate) fn divergence_files(out_dir: &Path) -> (PathBuf, PathBuf) {
    let d = out_dir.join("divergence");
    (d.join("base.csv"), d.join("perturbed.csv"))
}
