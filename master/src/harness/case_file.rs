//! `cosim test`'s case files: `[defaults]` and `[[case]]` tables with parameters, inputs that
//! follow signals and `[[case.expect]]` checks, checked against the FMU as a whole before any
//! case runs, then each case run on a fresh [`Harness`].

use super::{Drive, Harness, Signal};
use crate::convert::convert_value;
use crate::error::{Error, Result};
use crate::instance::{trace::Trace, Fmu};
use crate::located::{toml_error, Lines};
use crate::model_description::{ModelDescription, ScalarVariable, Value, VarType};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::Path;
use std::sync::Arc;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCases {
    defaults: Option<RawDefaults>,
    #[serde(default)]
    case: Vec<Spanned<RawCase>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawDefaults {
    start: Option<f64>,
    step: Option<f64>,
    #[serde(default)]
    parameters: BTreeMap<Spanned<String>, Spanned<toml::Value>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCase {
    name: Option<String>,
    start: Option<f64>,
    step: Option<Spanned<f64>>,
    stop: Option<f64>,
    #[serde(default)]
    parameters: BTreeMap<Spanned<String>, Spanned<toml::Value>>,
    #[serde(default)]
    inputs: BTreeMap<Spanned<String>, Spanned<toml::Value>>,
    #[serde(default)]
    expect: Vec<Spanned<RawExpect>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawExpect {
    variable: Spanned<String>,
    time: f64,
    /// Check at every communication point in `[time, until]`.
    until: Option<f64>,
    /// A number, or a boolean (true = 1) for a Boolean output.
    value: Option<Spanned<toml::Value>>,
    /// `>=` and `<=` bounds (instead of, or besides, `value`).
    min: Option<Spanned<toml::Value>>,
    max: Option<Spanned<toml::Value>>,
    tolerance: Option<f64>,
    rtol: Option<f64>,
}

/// What an expectation asks of a value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Expected {
    /// Equal to within `tolerance` (absolute, relative parts added).
    #[allow(missing_docs)] // the fields are the words of the line above
    Value { value: f64, tolerance: f64 },
    /// `min <= x <= max` (a missing bound is infinite).
    #[allow(missing_docs)] // the fields are the words of the line above
    Range { min: f64, max: f64 },
}

impl Expected {
    /// How far `got` is outside what is expected (0 when it holds; infinite for NaN).
    pub(crate) fn violation(&self, got: f64) -> f64 {
        if got.is_nan() {
            return f64::INFINITY;
        }
        match *self {
            Expected::Value { value, tolerance } => ((got - value).abs() - tolerance).max(0.0),
            Expected::Range { min, max } => (min - got).max(got - max).max(0.0),
        }
    }

    /// The distance that [`Failure`] reports: from the value, or from the bound crossed.
    fn off_by(&self, got: f64) -> f64 {
        match *self {
            Expected::Value { value, .. } => (got - value).abs(),
            Expected::Range { .. } => self.violation(got),
        }
    }
}

impl std::fmt::Display for Expected {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Expected::Value { value, tolerance } => write!(f, "{value} ± {tolerance}"),
            Expected::Range { min, max } if max == f64::INFINITY => write!(f, ">= {min}"),
            Expected::Range { min, max } if min == f64::NEG_INFINITY => write!(f, "<= {max}"),
            Expected::Range { min, max } => write!(f, "in [{min}, {max}]"),
        }
    }
}

/// One expectation that did not hold: at its worst point, with how many of its points failed.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// The variable checked.
    pub variable: String,
    /// The worst point (or, when `not_reached`, where the run ended).
    pub time: f64,
    /// Its value there.
    pub got: f64,
    /// What was expected.
    pub expected: Expected,
    /// The expectation's line in the cases file.
    pub line: usize,
    /// The points of `[from, until]` that failed, and those checked.
    pub failed_points: usize,
    /// The points checked.
    pub points: usize,
    /// The checked interval of time.
    pub from: f64,
    /// End of the checked interval.
    pub until: f64,
    /// The run ended before the expectation's last time.
    pub not_reached: bool,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.not_reached && self.failed_points == 0 {
            return write!(
                f,
                "line {}: `{}` at t = {}: not reached (the run ended at t = {})",
                self.line, self.variable, self.until, self.time
            );
        }
        write!(f, "line {}: `{}` ", self.line, self.variable)?;
        if self.points > 1 {
            write!(
                f,
                "failed at {} of {} points in [{}, {}], worst ",
                self.failed_points, self.points, self.from, self.until
            )?;
        }
        write!(
            f,
            "at t = {}: got {}, expected {} (off by {:.3e})",
            self.time,
            self.got,
            self.expected,
            self.expected.off_by(self.got)
        )?;
        if self.not_reached {
            write!(f, "; not reached after t = {}", self.time)?;
        }
        Ok(())
    }
}

/// The result of one case.
#[derive(Debug)]
pub struct CaseReport {
    /// The case's name.
    pub name: String,
    /// Points checked, all expectations together, and how many of them failed.
    pub checked: usize,
    /// Failed expectations.
    pub failed: usize,
    /// One per expectation that did not hold.
    pub failures: Vec<Failure>,
    /// The FMU failed (the case could not finish).
    pub error: Option<Error>,
}

impl CaseReport {
    /// Whether no expectation failed.
    pub fn passed(&self) -> bool {
        self.failures.is_empty() && self.error.is_none()
    }
}

struct Expect {
    var: String,
    from: f64,
    until: f64,
    expected: Expected,
    line: usize,
}

/// The worst point so far of one expectation.
#[derive(Default)]
struct Tally {
    points: usize,
    failed: usize,
    worst: Option<(f64, f64, f64)>,
}

/// Runs every case of a case file on `fmu` (one fresh instance per case, named `caseN`): the
/// whole file is checked first (`CaseFile::plan`), then each case runs (`run_case`), its FMI
/// calls into `trace` if given.
pub fn run_cases(fmu_path: &Path, cases_file: &Path, trace: Option<&Trace>) -> Result<Vec<CaseReport>> {
    let (text, raw) = read(cases_file)?;
    let fmu = Fmu::load(fmu_path)?;
    let file = CaseFile { path: cases_file, lines: Lines::new(&text), md: &fmu.md };
    let planned = file.plan(raw)?;
    Ok(planned.into_iter().enumerate().map(|(ci, p)| run_case(&fmu, ci, p, trace)).collect())
}

/// The case file's text and its raw shape (at least one case).
fn read(cases_file: &Path) -> Result<(String, RawCases)> {
    // The case file is input: unreadable is bad input (exit 2), not an I/O error on results.
    let text = std::fs::read_to_string(cases_file)
        .map_err(|e| Error::file(cases_file, 0, 0, format!("cannot read the case file: {e}"), None))?;
    let lines = Lines::new(&text);
    let raw: RawCases = toml::from_str(&text).map_err(|e| toml_error(cases_file, &lines, &e))?;
    if raw.case.is_empty() {
        return Err(Error::file(cases_file, 0, 0, "no [[case]] in the file", None));
    }
    Ok((text, raw))
}

/// One case, checked against the FMU and ready to run.
struct Planned {
    name: String,
    start: f64,
    step: f64,
    stop: f64,
    params: Vec<(ScalarVariable, Value)>,
    inputs: Vec<(ScalarVariable, Drive)>,
    expects: Vec<Expect>,
}

/// The case file being checked against the FMU's model description.
struct CaseFile<'a> {
    path: &'a Path,
    lines: Lines,
    md: &'a ModelDescription,
}

impl CaseFile<'_> {
    fn err(&self, span: Range<usize>, msg: String, hint: Option<String>) -> Error {
        let (l, c) = self.lines.at(span.start);
        Error::file(self.path, l, c, msg, hint)
    }

    fn lookup(&self, name: &Spanned<String>) -> Result<ScalarVariable> {
        self.md.variable(name.get_ref()).cloned().ok_or_else(|| {
            self.err(
                name.span(),
                format!("the FMU has no variable `{}`", name.get_ref()),
                crate::error::suggest(name.get_ref(), self.md.names()),
            )
        })
    }

    /// Checks the whole file before anything runs.
    fn plan(&self, raw: RawCases) -> Result<Vec<Planned>> {
        let defaults = raw.defaults.unwrap_or_default();
        raw.case.into_iter().enumerate().map(|(ci, c)| self.plan_case(&defaults, ci, c)).collect()
    }

    fn plan_case(&self, defaults: &RawDefaults, ci: usize, c: Spanned<RawCase>) -> Result<Planned> {
        let cspan = c.span();
        let c = c.into_inner();
        let name = c.name.clone().unwrap_or_else(|| format!("case-{}", ci + 1));
        let start = c.start.or(defaults.start).unwrap_or(0.0);
        let step = self.step(defaults, &c, &name, cspan)?;
        let params = self.parameters(defaults, &c)?;
        let inputs = self.inputs(&c)?;
        let mut expects = Vec::new();
        let mut last = start;
        for e in &c.expect {
            let e = self.expect(e, &c, start, step)?;
            last = last.max(e.until);
            expects.push(e);
        }
        let stop = c.stop.unwrap_or(last);
        Ok(Planned { name, start, step, stop, params, inputs, expects })
    }

    /// The case's step, else the defaults', else the FMU's default experiment's.
    fn step(&self, defaults: &RawDefaults, c: &RawCase, name: &str, cspan: Range<usize>) -> Result<f64> {
        match (&c.step, defaults.step) {
            (Some(s), _) => {
                if !(*s.get_ref() > 0.0 && s.get_ref().is_finite()) {
                    return Err(self.err(s.span(), format!("case `{name}`: step must be positive"), None));
                }
                Ok(*s.get_ref())
            }
            (None, Some(s)) if s > 0.0 && s.is_finite() => Ok(s),
            (None, Some(_)) => Err(self.err(0..0, "defaults.step must be positive".into(), None)),
            (None, None) => self.md.default_experiment.as_ref().and_then(|d| d.step_size).ok_or_else(|| {
                self.err(
                    cspan,
                    format!("case `{name}` gives no step (and the FMU has no default step)"),
                    None,
                )
            }),
        }
    }

    /// The defaults' parameters, then the case's (a later value of one variable wins).
    fn parameters(&self, defaults: &RawDefaults, c: &RawCase) -> Result<Vec<(ScalarVariable, Value)>> {
        let mut params = Vec::new();
        for (k, v) in defaults.parameters.iter().chain(c.parameters.iter()) {
            let var = self.lookup(k)?;
            if !var.settable_before_init() {
                return Err(self.err(
                    k.span(),
                    format!("`{}` is not a parameter or input (causality {})", var.name, var.causality),
                    None,
                ));
            }
            let val = convert_value(&var, v.get_ref()).map_err(|m| self.err(v.span(), m, None))?;
            params.retain(|(p, _): &(ScalarVariable, Value)| p.name != var.name);
            params.push((var, val));
        }
        Ok(params)
    }

    fn inputs(&self, c: &RawCase) -> Result<Vec<(ScalarVariable, Drive)>> {
        let mut inputs = Vec::new();
        for (k, v) in &c.inputs {
            let var = self.lookup(k)?;
            if !var.settable_while_stepping() {
                return Err(self.err(
                    k.span(),
                    format!("`{}` is not an input (causality {})", var.name, var.causality),
                    None,
                ));
            }
            let dir = self.path.parent().unwrap_or(Path::new("."));
            let sig = Signal::from_toml(v.get_ref(), dir)
                .and_then(|s| crate::signal::check_for(&var, &s).map(|_| s))
                .map_err(|m| self.err(v.span(), format!("input `{}`: {m}", var.name), None))?;
            inputs.push((var, Drive::Signal(sig)));
        }
        Ok(inputs)
    }

    /// One `[[case.expect]]`: its variable, its times (communication points inside the case)
    /// and what it expects.
    fn expect(&self, e: &Spanned<RawExpect>, c: &RawCase, start: f64, step: f64) -> Result<Expect> {
        let (line, _) = self.lines.at(e.span().start);
        let e = e.get_ref();
        let var = self.lookup(&e.variable)?;
        let at = e.variable.span();
        if var.ty == VarType::String {
            return Err(self.err(at, format!("`{}` is a String", var.name), None));
        }
        let until = e.until.unwrap_or(e.time);
        if e.time < start || until < e.time {
            return Err(self.err(
                at,
                format!(
                    "expectation for `{}`: time {} (until {until}) is outside the case",
                    var.name, e.time
                ),
                None,
            ));
        }
        if let Some(s) = c.stop.filter(|s| until > *s + step * 1e-6) {
            return Err(self.err(
                at,
                format!("expectation for `{}`: t = {until} is after the case's stop = {s}", var.name),
                Some("check it by t = stop, or move stop".into()),
            ));
        }
        let k = (e.time - start) / step;
        if (k - k.round()).abs() > 1e-6 {
            return Err(self.err(
                at,
                format!(
                    "expectation for `{}`: t = {} is not a communication point of step {step}",
                    var.name, e.time
                ),
                None,
            ));
        }
        let expected = self.expected(e, &var.name)?;
        Ok(Expect { var: var.name.clone(), from: e.time, until, expected, line })
    }

    /// `value` with `tolerance`/`rtol`, or `min` and/or `max`.
    fn expected(&self, e: &RawExpect, var: &str) -> Result<Expected> {
        let number = |v: &Spanned<toml::Value>, what: &str| -> Result<f64> {
            match v.get_ref() {
                toml::Value::Float(x) => Ok(*x),
                toml::Value::Integer(x) => Ok(*x as f64),
                toml::Value::Boolean(b) => Ok(*b as i32 as f64),
                other => Err(self.err(
                    v.span(),
                    format!("expectation for `{var}`: `{what}` must be a number or a boolean, not {other}"),
                    None,
                )),
            }
        };
        match (&e.value, &e.min, &e.max) {
            (Some(v), None, None) => {
                let value = number(v, "value")?;
                let abs = e.tolerance.unwrap_or(if e.rtol.is_some() { 0.0 } else { 1e-9 });
                Ok(Expected::Value { value, tolerance: abs + e.rtol.unwrap_or(0.0) * value.abs() })
            }
            (None, lo, hi) if lo.is_some() || hi.is_some() => {
                if e.tolerance.is_some() || e.rtol.is_some() {
                    return Err(self.err(
                        e.variable.span(),
                        format!("expectation for `{var}`: `min`/`max` are bounds and take no tolerance"),
                        None,
                    ));
                }
                Ok(Expected::Range {
                    min: lo.as_ref().map(|v| number(v, "min")).transpose()?.unwrap_or(f64::NEG_INFINITY),
                    max: hi.as_ref().map(|v| number(v, "max")).transpose()?.unwrap_or(f64::INFINITY),
                })
            }
            _ => Err(self.err(
                e.variable.span(),
                format!(
                    "expectation for `{var}`: give `value` (with `tolerance`/`rtol`), or `min` and/or `max`"
                ),
                None,
            )),
        }
    }
}

/// Runs one planned case on a fresh instance; an FMU failure ends the case (reported in
/// [`CaseReport::error`]) after the points checked so far.
fn run_case(fmu: &Arc<Fmu>, ci: usize, p: Planned, trace: Option<&Trace>) -> CaseReport {
    let mut tallies: Vec<Tally> = p.expects.iter().map(|_| Tally::default()).collect();
    let mut end = p.start;
    let tol = p.step * 1e-6;
    let res = (|| -> Result<()> {
        let mut h = Harness::from_fmu(fmu, &format!("case{}", ci + 1), trace)?;
        for (var, val) in &p.params {
            h.inst.set(var, val)?;
        }
        h.inputs = p.inputs;
        h.init(p.start, p.step)?;
        check(&mut h, &p.expects, &mut tallies, tol)?;
        while h.time() < p.stop - tol {
            let before = h.time();
            let more = h.step()?;
            // A clean early end is checked where it ended (if the FMU got anywhere).
            if more || h.time() > before {
                check(&mut h, &p.expects, &mut tallies, tol)?;
            }
            if !more {
                break;
            }
        }
        end = h.time();
        let _ = h.terminate();
        Ok(())
    })();
    let mut report =
        CaseReport { name: p.name, checked: 0, failed: 0, failures: Vec::new(), error: res.err() };
    for (e, t) in p.expects.iter().zip(&tallies) {
        report.checked += t.points;
        report.failed += t.failed;
        if let Some(f) = t.failure(e, end, tol) {
            report.failures.push(f);
        }
    }
    report
}

/// Checks the expectations that cover the harness's current time.
fn check(h: &mut Harness, expects: &[Expect], tallies: &mut [Tally], tol: f64) -> Result<()> {
    let t = h.time();
    for (e, tally) in expects.iter().zip(tallies.iter_mut()) {
        if t < e.from - tol || t > e.until + tol {
            continue;
        }
        let got = h.real(&e.var)?;
        tally.points += 1;
        let bad = e.expected.violation(got);
        if bad > 0.0 {
            tally.failed += 1;
            if tally.worst.is_none_or(|w| bad > w.2) {
                tally.worst = Some((t, got, bad));
            }
        }
    }
    Ok(())
}

impl Tally {
    /// The failure of expectation `e` in a run that ended at `end`, if it failed or was not
    /// reached.
    fn failure(&self, e: &Expect, end: f64, tol: f64) -> Option<Failure> {
        let not_reached = e.until > end + tol;
        if self.failed == 0 && !not_reached {
            return None;
        }
        let (time, got) = self.worst.map_or((end, f64::NAN), |w| (w.0, w.1));
        Some(Failure {
            variable: e.var.clone(),
            time: if e.until == e.from && self.failed > 0 { e.from } else { time },
            got,
            expected: e.expected,
            line: e.line,
            failed_points: self.failed,
            points: self.points,
            from: e.from,
            until: e.until,
            not_reached,
        })
    }
}
