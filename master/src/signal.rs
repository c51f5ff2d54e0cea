//! Input signals of time: constant, step, ramp, pulse, table (linear or hold) and a CSV file of
//! `time, value` columns. One parser and one evaluation for a study's `[fmu.NAME.inputs]`
//! ([`crate::study`]) and a case file's `inputs` (`cosim test`, [`crate::harness`]).
//!
//! An input takes its signal's value at each communication point and holds it over the step
//! that follows (the FMU sees a piecewise-constant input; an FMU that interpolates inputs is
//! not given derivatives). Before initialization it takes the value at the start time.

use crate::model_description::{BaseType, ScalarVariable, Value};
use std::path::Path;

/// A signal of time.
#[derive(Debug, Clone, PartialEq)]
pub enum Signal {
    /// The same value at every time.
    Constant(f64),
    /// `before` until `time`, then `after`.
    Step {
        /// When the step happens.
        time: f64,
        /// Value before it.
        before: f64,
        /// Value from it on.
        after: f64,
    },
    /// `offset` until `start`, then rising with `slope`, held after `stop` (if any).
    Ramp {
        /// When the ramp starts.
        start: f64,
        /// Rise per second.
        slope: f64,
        /// Value before the start.
        offset: f64,
        /// When the ramp holds its value.
        stop: Option<f64>,
    },
    /// `offset + amplitude` on `[start, start + width)`, else `offset`; repeated every `period`
    /// when one is given.
    Pulse {
        /// Start of the first pulse.
        start: f64,
        /// Duration of a pulse.
        width: f64,
        /// Height of a pulse over `offset`.
        amplitude: f64,
        /// Value between pulses.
        offset: f64,
        /// Time between pulse starts (`None`: a single pulse).
        period: Option<f64>,
    },
    /// `(time, value)` points, sorted by time; held before the first and after the last;
    /// `linear` interpolates between points, else each value holds until the next point.
    Table {
        /// (time, value) points, in increasing time.
        points: Vec<(f64, f64)>,
        /// Whether to interpolate linearly.
        linear: bool,
    },
}

impl Signal {
    /// The signal's value at time `t`.
    pub fn at(&self, t: f64) -> f64 {
        match self {
            Signal::Constant(v) => *v,
            Signal::Step { time, before, after } => {
                if reached(t, *time) {
                    *after
                } else {
                    *before
                }
            }
            Signal::Ramp { start, slope, offset, stop } => {
                let tt = stop.map_or(t, |s| t.min(s));
                if tt <= *start {
                    *offset
                } else {
                    *offset + *slope * (tt - *start)
                }
            }
            Signal::Pulse { start, width, amplitude, offset, period } => {
                if !reached(t, *start) {
                    return *offset;
                }
                // The pulse that began last.
                let begin = match period {
                    Some(p) => {
                        let mut n = ((t - start) / p).floor().max(0.0);
                        if reached(t, start + (n + 1.0) * p) {
                            n += 1.0;
                        }
                        start + n * p
                    }
                    None => *start,
                };
                if reached(t, begin + width) {
                    *offset
                } else {
                    offset + amplitude
                }
            }
            Signal::Table { points, linear } => table_at(points, *linear, t),
        }
    }

    /// Every value the signal can take is one of finitely many levels (no ramp, no
    /// interpolation): what an Integer or Boolean input needs.
    pub fn levels(&self) -> Option<Vec<f64>> {
        match self {
            Signal::Constant(v) => Some(vec![*v]),
            Signal::Step { before, after, .. } => Some(vec![*before, *after]),
            Signal::Ramp { slope, offset, .. } => (*slope == 0.0).then(|| vec![*offset]),
            Signal::Pulse { amplitude, offset, .. } => Some(vec![*offset, offset + amplitude]),
            Signal::Table { points, linear } => {
                let distinct = points.windows(2).all(|w| w[0].1 == w[1].1);
                (!linear || distinct).then(|| points.iter().map(|p| p.1).collect())
            }
        }
    }

    /// The signal as a study file writes it (what [`Signal::from_toml`] reads back).
    pub(crate) fn to_toml(&self) -> toml::Value {
        use toml::Value as T;
        let table =
            |pairs: Vec<(&str, T)>| T::Table(pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect());
        match self {
            Signal::Constant(v) => T::Float(*v),
            Signal::Step { time, before, after } => table(vec![
                ("step", T::Float(*time)),
                ("before", T::Float(*before)),
                ("after", T::Float(*after)),
            ]),
            Signal::Ramp { start, slope, offset, stop } => {
                let mut p = vec![
                    ("ramp", T::Float(*start)),
                    ("slope", T::Float(*slope)),
                    ("offset", T::Float(*offset)),
                ];
                if let Some(s) = stop {
                    p.push(("until", T::Float(*s)));
                }
                table(p)
            }
            Signal::Pulse { start, width, amplitude, offset, period } => {
                let mut p = vec![
                    ("pulse", T::Float(*start)),
                    ("width", T::Float(*width)),
                    ("amplitude", T::Float(*amplitude)),
                    ("offset", T::Float(*offset)),
                ];
                if let Some(x) = period {
                    p.push(("period", T::Float(*x)));
                }
                table(p)
            }
            Signal::Table { points, linear } => table(vec![
                (
                    "table",
                    T::Array(
                        points.iter().map(|(t, v)| T::Array(vec![T::Float(*t), T::Float(*v)])).collect(),
                    ),
                ),
                ("interpolation", T::String(if *linear { "linear" } else { "hold" }.into())),
            ]),
        }
    }

    /// Parses a signal: a number or boolean (constant), or a table with `step`, `ramp`,
    /// `pulse`, `table` or `csv`; `dir` anchors a relative CSV path.
    pub(crate) fn from_toml(v: &toml::Value, dir: &Path) -> Result<Signal, String> {
        use toml::Value as T;
        match v {
            T::Float(x) if x.is_finite() => Ok(Signal::Constant(*x)),
            T::Integer(x) => Ok(Signal::Constant(*x as f64)),
            T::Boolean(b) => Ok(Signal::Constant(*b as i32 as f64)),
            T::Table(t) if t.contains_key("step") => {
                check_keys(t, &["step", "before", "after"])?;
                Ok(Signal::Step {
                    time: number(t, "step")?.unwrap_or(0.0),
                    before: number(t, "before")?.unwrap_or(0.0),
                    after: number(t, "after")?.ok_or("a step needs `after`")?,
                })
            }
            T::Table(t) if t.contains_key("ramp") => {
                check_keys(t, &["ramp", "slope", "offset", "until"])?;
                Ok(Signal::Ramp {
                    start: number(t, "ramp")?.unwrap_or(0.0),
                    slope: number(t, "slope")?.ok_or("a ramp needs `slope`")?,
                    offset: number(t, "offset")?.unwrap_or(0.0),
                    stop: number(t, "until")?,
                })
            }
            T::Table(t) if t.contains_key("pulse") => pulse_from_toml(t),
            T::Table(t) if t.contains_key("table") => {
                check_keys(t, &["table", "interpolation"])?;
                checked_table(table_rows(&t["table"])?, interpolation(t)?)
            }
            T::Table(t) if t.contains_key("csv") => {
                check_keys(t, &["csv", "column", "interpolation"])?;
                let file = t["csv"].as_str().ok_or("`csv` must be a file name")?;
                let column = match t.get("column") {
                    None => None,
                    Some(c) => Some(c.as_str().ok_or("`column` must be a column name")?),
                };
                checked_table(read_csv(&dir.join(file), column)?, interpolation(t)?)
            }
            other => Err(format!(
                "an input signal is a number, a boolean, or a table with `step`, `ramp`, `pulse`, `table` or `csv`, not {other}"
            )),
        }
    }
}

/// Key `k` of a signal's table as a number (a boolean is 0 or 1), if present.
fn number(t: &toml::Table, k: &str) -> Result<Option<f64>, String> {
    use toml::Value as T;
    match t.get(k) {
        None => Ok(None),
        Some(T::Float(x)) if x.is_finite() => Ok(Some(*x)),
        Some(T::Integer(x)) => Ok(Some(*x as f64)),
        Some(T::Boolean(b)) => Ok(Some(*b as i32 as f64)),
        Some(o) => Err(format!("`{k}` must be a finite number, not {o}")),
    }
}

/// Refuses a key of `t` that is not `allowed` (a misspelt key would silently take a default).
fn check_keys(t: &toml::Table, allowed: &[&str]) -> Result<(), String> {
    for k in t.keys() {
        if !allowed.contains(&k.as_str()) {
            return Err(format!("unknown key `{k}` (allowed: {})", allowed.join(", ")));
        }
    }
    Ok(())
}

/// A table's `interpolation`: whether it is linear (the default) rather than `hold`.
fn interpolation(t: &toml::Table) -> Result<bool, String> {
    match t.get("interpolation").map(|v| v.as_str()) {
        None => Ok(true),
        Some(Some("linear")) => Ok(true),
        Some(Some("hold")) => Ok(false),
        Some(o) => Err(format!("interpolation {o:?}: use \"linear\" or \"hold\"")),
    }
}

/// A table signal, whose points must be some and in time order.
fn checked_table(points: Vec<(f64, f64)>, linear: bool) -> Result<Signal, String> {
    if points.is_empty() {
        return Err("the table is empty".into());
    }
    if let Some(w) = points.windows(2).find(|w| w[1].0 < w[0].0) {
        return Err(format!("table times must not decrease ({} after {})", w[1].0, w[0].0));
    }
    Ok(Signal::Table { points, linear })
}

/// `{ pulse = START, width, amplitude, offset, period }`: a width above 0 and a period, if
/// any, of at least the width.
fn pulse_from_toml(t: &toml::Table) -> Result<Signal, String> {
    check_keys(t, &["pulse", "width", "amplitude", "offset", "period"])?;
    let width = number(t, "width")?.ok_or("a pulse needs `width`")?;
    let period = number(t, "period")?;
    if width <= 0.0 {
        return Err(format!("a pulse's width must be positive, not {width}"));
    }
    if let Some(p) = period.filter(|p| *p < width) {
        return Err(format!("a pulse's period ({p}) must be at least its width ({width})"));
    }
    Ok(Signal::Pulse {
        start: number(t, "pulse")?.unwrap_or(0.0),
        width,
        amplitude: number(t, "amplitude")?.ok_or("a pulse needs `amplitude`")?,
        offset: number(t, "offset")?.unwrap_or(0.0),
        period,
    })
}

/// `table = [[time, value], ...]`: the points, as written.
fn table_rows(rows: &toml::Value) -> Result<Vec<(f64, f64)>, String> {
    use toml::Value as T;
    let rows = rows.as_array().ok_or("`table` must be a list of [time, value]")?;
    let mut points = Vec::with_capacity(rows.len());
    for r in rows {
        let pair = r.as_array().filter(|p| p.len() == 2).ok_or("each table row is [time, value]")?;
        let f = |x: &T| {
            x.as_float()
                .filter(|x| x.is_finite())
                .or_else(|| x.as_integer().map(|i| i as f64))
                .or_else(|| x.as_bool().map(|b| b as i32 as f64))
                .ok_or("table entries must be finite numbers")
        };
        points.push((f(&pair[0])?, f(&pair[1])?));
    }
    Ok(points)
}

/// `t` is at or past `edge`, up to the rounding of communication points (`0.2 + 0.1` is past
/// 0.3, and the point `30 x 0.01` is at 0.3): a signal's steps fall on the points a user means.
fn reached(t: f64, edge: f64) -> bool {
    t >= edge - 1e-12 * edge.abs()
}

fn table_at(points: &[(f64, f64)], linear: bool, t: f64) -> f64 {
    let Some(first) = points.first() else {
        return 0.0;
    };
    if t <= first.0 {
        return first.1;
    }
    if !linear {
        let k = points.partition_point(|p| reached(t, p.0));
        return points[k.max(1) - 1].1;
    }
    let k = points.partition_point(|p| p.0 <= t);
    if k >= points.len() {
        return points[points.len() - 1].1;
    }
    let (a, b) = (points[k - 1], points[k]);
    if !linear || b.0 == a.0 {
        a.1
    } else {
        a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
    }
}

/// `time, value` rows of a CSV file: the first column is the time, the value is `column` (by
/// its header name) or the second column. A first row that is not numbers is the header.
fn read_csv(path: &Path, column: Option<&str>) -> Result<Vec<(f64, f64)>, String> {
    let shown = path.display();
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(crate::user_file::open_regular(path, crate::user_file::MAX_SIGNAL_BYTES)?);
    let mut points = Vec::new();
    let mut col = None;
    let mut line = 0;
    for rec in r.records() {
        line += 1;
        let rec = rec.map_err(|e| format!("{shown}: {e}"))?;
        let nums: Option<Vec<f64>> = rec.iter().map(|f| f.parse::<f64>().ok()).collect();
        let Some(nums) = nums else {
            if line == 1 && points.is_empty() {
                // The header names the columns.
                if let Some(c) = column {
                    col = Some(rec.iter().position(|h| h == c).ok_or_else(|| {
                        let names: Vec<&str> = rec.iter().collect();
                        format!("{shown} has no column `{c}` (its columns: {})", names.join(", "))
                    })?);
                }
                continue;
            }
            return Err(format!("{shown}, row {line}: not numbers"));
        };
        let k = match (col, column) {
            (Some(k), _) => k,
            (None, Some(c)) => return Err(format!("{shown} has no header row to find column `{c}` in")),
            (None, None) => 1,
        };
        if nums.len() <= k || nums.len() < 2 {
            return Err(format!(
                "{shown}, row {line}: {} columns, the time and a value are needed",
                nums.len()
            ));
        }
        if !(nums[0].is_finite() && nums[k].is_finite()) {
            return Err(format!("{shown}, row {line}: the time and value must be finite"));
        }
        points.push((nums[0], nums[k]));
    }
    if points.is_empty() {
        return Err(format!("{shown} has no rows"));
    }
    Ok(points)
}

/// A signal's value at one time as a value of `var`'s type: Integer inputs take integral
/// values only, Booleans are true for non-zero.
pub(crate) fn value_for(var: &ScalarVariable, x: f64) -> Result<Value, String> {
    match var.ty.base() {
        BaseType::Real => Ok(Value::Real(x)),
        BaseType::Integer => {
            if x.fract() != 0.0 || !x.is_finite() || x.abs() > i32::MAX as f64 {
                return Err(format!("input `{}` is an Integer; its signal gave {x}", var.name));
            }
            var.native
                .check_int(x as i128)
                .map_err(|m| format!("input `{}`: its signal gave {m}", var.name))?;
            Ok(Value::Integer(x as i32))
        }
        BaseType::Boolean => Ok(Value::Boolean(x != 0.0)),
        BaseType::String => Err(format!("input `{}` is a String: signals are numbers", var.name)),
    }
}

/// Why `signal` cannot drive `var`, checked before a run: a String input, or an Integer or
/// Boolean one with a ramp, an interpolated table or a level that is not an integer.
pub(crate) fn check_for(var: &ScalarVariable, signal: &Signal) -> Result<(), String> {
    if let Some(e) = &var.element {
        return Err(format!(
            "`{}` is an element of the FMI 3.0 array `{}`, which is set whole: signals drive scalar inputs",
            var.name, e.array
        ));
    }
    match var.ty.base() {
        BaseType::Real => Ok(()),
        BaseType::String => Err(format!("`{}` is a String input: signals are numbers", var.name)),
        base => {
            let levels = signal.levels().ok_or_else(|| {
                format!(
                    "`{}` is {} input: a ramp or an interpolated table would give it fractions (use `interpolation = \"hold\"`)",
                    var.name,
                    if base == BaseType::Integer { "an Integer" } else { "a Boolean" }
                )
            })?;
            levels.iter().try_for_each(|x| value_for(var, *x).map(|_| ()))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sig(text: &str) -> Result<Signal, String> {
        let t: toml::Table = toml::from_str(&format!("s = {text}")).unwrap();
        Signal::from_toml(&t["s"], Path::new("."))
    }

    #[test]
    fn every_kind_of_signal() {
        assert_eq!(sig("2.5").unwrap().at(7.0), 2.5);
        assert_eq!(sig("true").unwrap().at(0.0), 1.0);
        let s = sig("{ step = 1.0, before = 1, after = 3 }").unwrap();
        assert_eq!((s.at(0.999), s.at(1.0)), (1.0, 3.0));
        let r = sig("{ ramp = 1.0, slope = 2.0, offset = 1.0, until = 2.0 }").unwrap();
        assert_eq!((r.at(0.5), r.at(1.5), r.at(3.0)), (1.0, 2.0, 3.0));
        let p = sig("{ pulse = 3.0, width = 0.01, amplitude = 100.0 }").unwrap();
        assert_eq!((p.at(2.999), p.at(3.0), p.at(3.005), p.at(3.01)), (0.0, 100.0, 100.0, 0.0));
        let p = sig("{ pulse = 1.0, width = 0.5, amplitude = 2.0, offset = -1.0, period = 2.0 }").unwrap();
        assert_eq!((p.at(0.0), p.at(1.2), p.at(1.6), p.at(3.2), p.at(4.0)), (-1.0, 1.0, -1.0, 1.0, -1.0));
        let t = sig("{ table = [[0, 0], [1, 10], [2, 0]] }").unwrap();
        assert_eq!((t.at(-1.0), t.at(0.5), t.at(1.5), t.at(9.0)), (0.0, 5.0, 5.0, 0.0));
        let h = sig("{ table = [[0, 0], [1, 10], [2, 0]], interpolation = \"hold\" }").unwrap();
        assert_eq!((h.at(0.5), h.at(1.0), h.at(1.999)), (0.0, 10.0, 10.0));
    }

    #[test]
    fn a_signal_reads_back_what_it_writes() {
        for text in [
            "2.5",
            "{ step = 1.0, before = 1, after = 3 }",
            "{ ramp = 1.0, slope = 2.0, offset = 1.0, until = 2.0 }",
            "{ ramp = 1.0, slope = 2.0 }",
            "{ pulse = 1.0, width = 0.5, amplitude = 2.0, offset = -1.0, period = 2.0 }",
            "{ table = [[0, 0], [1, 10]], interpolation = \"hold\" }",
        ] {
            let s = sig(text).unwrap();
            assert_eq!(Signal::from_toml(&s.to_toml(), Path::new(".")).unwrap(), s, "{text}");
        }
    }

    #[test]
    fn bad_signals_say_why() {
        assert!(sig("{ pulse = 1.0, amplitude = 1 }").unwrap_err().contains("needs `width`"));
        assert!(sig("{ pulse = 1.0, width = 0, amplitude = 1 }").unwrap_err().contains("positive"));
        assert!(sig("{ pulse = 1.0, width = 2, amplitude = 1, period = 1 }").unwrap_err().contains("period"));
        assert!(sig("{ table = [[1, 0], [0, 1]] }").unwrap_err().contains("must not decrease"));
        assert!(sig("{ ramp = 1.0, slop = 2 }").unwrap_err().contains("unknown key `slop`"));
        assert!(sig("\"high\"").unwrap_err().contains("an input signal is"));
        assert!(sig("{ csv = \"/no/such.csv\" }").unwrap_err().contains("cannot read"));
        // Issue 32 item 4: a device (or a FIFO) is refused at once, not read for ever.
        assert!(sig("{ csv = \"/dev/zero\" }").unwrap_err().contains("not a regular file"));
    }

    #[test]
    fn csv_files_with_and_without_a_header() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("a.csv"), "# a bump\ntime, fx, fy\n0, 0, 1\n1, 10, 2\n2, 0, 3\n")
            .unwrap();
        std::fs::write(d.path().join("b.csv"), "0,5\n1,7\n").unwrap();
        let t: toml::Table = toml::from_str(
            "a = { csv = \"a.csv\", column = \"fy\", interpolation = \"hold\" }\nb = { csv = \"b.csv\" }\nc = { csv = \"a.csv\", column = \"fz\" }",
        )
        .unwrap();
        let a = Signal::from_toml(&t["a"], d.path()).unwrap();
        assert_eq!(a, Signal::Table { points: vec![(0.0, 1.0), (1.0, 2.0), (2.0, 3.0)], linear: false });
        let b = Signal::from_toml(&t["b"], d.path()).unwrap();
        assert_eq!(b.at(0.5), 6.0);
        let e = Signal::from_toml(&t["c"], d.path()).unwrap_err();
        assert!(e.contains("no column `fz` (its columns: time, fx, fy)"), "{e}");
    }
}
