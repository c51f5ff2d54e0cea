//! Unit-testing one FMU alone: load it, set parameters, drive its inputs from signals, a table
//! or a closure, step, and read outputs, in a few lines:
//!
//! ```no_run
//! use master::harness::{Harness, Signal};
//! let mut h = Harness::new("target/fmu/dahlquist.fmu".as_ref())?;
//! h.set("k", 2.0)?.input("u", Signal::Step { time: 0.5, before: 0.0, after: 1.0 })?;
//! h.init(0.0, 1e-3)?;
//! h.run_until(1.0)?;
//! let x = h.real("x")?;
//! # Ok::<(), master::Error>(())
//! ```
//!
//! `cosim test FMU CASES.toml` runs case files through the same harness ([`run_cases`]).
//! Inputs are set to their signal's value at each communication point, right after the step
//! that reached it, and held by the FMU over the next step.

use crate::error::{Error, Result};
use crate::instance::{Fmu, Instance, InstanceOptions};
use crate::model_description::{ScalarVariable, Value, VarType};
use crate::study::{toml_error, Lines};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use toml::Spanned;

/// A value for [`Harness::set`]: converted to the variable's declared type.
#[derive(Debug, Clone, PartialEq)]
pub enum Param {
    Real(f64),
    Integer(i64),
    Boolean(bool),
    String(String),
}

impl From<f64> for Param {
    fn from(v: f64) -> Self {
        Param::Real(v)
    }
}
impl From<i32> for Param {
    fn from(v: i32) -> Self {
        Param::Integer(v.into())
    }
}
impl From<i64> for Param {
    fn from(v: i64) -> Self {
        Param::Integer(v)
    }
}
impl From<bool> for Param {
    fn from(v: bool) -> Self {
        Param::Boolean(v)
    }
}
impl From<&str> for Param {
    fn from(v: &str) -> Self {
        Param::String(v.to_string())
    }
}

impl Param {
    fn to_toml(&self) -> toml::Value {
        match self {
            Param::Real(v) => toml::Value::Float(*v),
            Param::Integer(v) => toml::Value::Integer(*v),
            Param::Boolean(v) => toml::Value::Boolean(*v),
            Param::String(v) => toml::Value::String(v.clone()),
        }
    }
}

pub use crate::signal::Signal;

/// What drives an input: a signal, or a closure of time ([`Harness::input_fn`]).
enum Drive {
    Signal(Signal),
    Fn(Box<dyn FnMut(f64) -> f64 + Send>),
}

impl Drive {
    fn at(&mut self, t: f64) -> f64 {
        match self {
            Drive::Signal(s) => s.at(t),
            Drive::Fn(f) => f(t),
        }
    }
}

/// One FMU instance under test.
pub struct Harness {
    inst: Instance,
    inputs: Vec<(ScalarVariable, Drive)>,
    time: f64,
    step: f64,
    start: f64,
    steps: u64,
    initialized: bool,
}

impl std::fmt::Debug for Harness {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Harness").field("instance", &self.inst.name()).field("time", &self.time).finish()
    }
}

impl Harness {
    /// Unpacks and loads `fmu`, and instantiates it as `instance`.
    pub fn new(fmu: &Path) -> Result<Harness> {
        Harness::from_fmu(&Fmu::load(fmu)?, "instance")
    }

    /// A new instance of an already loaded FMU (instances are independent).
    pub fn from_fmu(fmu: &Arc<Fmu>, name: &str) -> Result<Harness> {
        let inst = Instance::new(fmu, name, InstanceOptions::default())?;
        Ok(Harness {
            inst,
            inputs: Vec::new(),
            time: 0.0,
            step: 0.0,
            start: 0.0,
            steps: 0,
            initialized: false,
        })
    }

    fn variable(&self, name: &str) -> Result<ScalarVariable> {
        let md = self.inst.model_description();
        md.variable(name).cloned().ok_or_else(|| {
            let hint = crate::error::suggest(name, md.names()).map(|h| format!(" ({h})")).unwrap_or_default();
            Error::Usage(format!("the FMU `{}` has no variable `{name}`{hint}", md.model_name))
        })
    }

    pub fn instance(&mut self) -> &mut Instance {
        &mut self.inst
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// Sets a parameter (or an input's initial value) before [`Harness::init`], or a tunable
    /// parameter or input afterwards.
    pub fn set(&mut self, name: &str, value: impl Into<Param>) -> Result<&mut Self> {
        let var = self.variable(name)?;
        let ok = if self.initialized { var.settable_while_stepping() } else { var.settable_before_init() };
        if !ok {
            return Err(Error::Usage(format!(
                "`{name}` (causality {}, variability {}) cannot be set {}",
                var.causality,
                var.variability,
                if self.initialized { "while stepping" } else { "before initialization" }
            )));
        }
        let v = crate::study::convert_value(&var, &value.into().to_toml()).map_err(Error::Usage)?;
        self.inst.set(&var, &v)?;
        Ok(self)
    }

    /// Drives an input (Real, Integer or Boolean) from a signal, sampled at each step start.
    pub fn input(&mut self, name: &str, signal: Signal) -> Result<&mut Self> {
        let var = self.variable(name)?;
        crate::signal::check_for(&var, &signal).map_err(Error::Usage)?;
        self.drive(var, Drive::Signal(signal))
    }

    /// Drives an input from a closure of time.
    pub fn input_fn(&mut self, name: &str, f: impl FnMut(f64) -> f64 + Send + 'static) -> Result<&mut Self> {
        let var = self.variable(name)?;
        self.drive(var, Drive::Fn(Box::new(f)))
    }

    fn drive(&mut self, var: ScalarVariable, drive: Drive) -> Result<&mut Self> {
        if !var.settable_while_stepping() {
            return Err(Error::Usage(format!(
                "`{}` is not an input or tunable parameter (causality {})",
                var.name, var.causality
            )));
        }
        if var.ty == VarType::String {
            return Err(Error::Usage(format!("`{}` is a String: signals are numbers", var.name)));
        }
        self.inputs.retain(|(v, _)| v.name != var.name);
        self.inputs.push((var, drive));
        Ok(self)
    }

    fn apply_inputs(&mut self) -> Result<()> {
        let t = self.time;
        for (var, drive) in &mut self.inputs {
            let v = crate::signal::value_for(var, drive.at(t))
                .map_err(|m| Error::Usage(format!("{m} at t = {t}")))?;
            self.inst.set(var, &v)?;
        }
        Ok(())
    }

    /// Sets up the experiment at `start` with communication step `step`, applies the input
    /// signals' start values, and runs initialization mode.
    pub fn init(&mut self, start: f64, step: f64) -> Result<&mut Self> {
        if !(step.is_finite() && step > 0.0) {
            return Err(Error::Usage(format!("the step must be positive, not {step}")));
        }
        self.inst.setup_experiment(None, start, None)?;
        self.time = start;
        self.start = start;
        self.step = step;
        self.apply_inputs()?;
        self.inst.enter_initialization_mode()?;
        self.inst.exit_initialization_mode()?;
        self.initialized = true;
        Ok(self)
    }

    /// One communication step. `Ok(false)` when the FMU ended the run (Discard + Terminated).
    pub fn step(&mut self) -> Result<bool> {
        if !self.initialized {
            return Err(Error::Usage("call init() before step()".into()));
        }
        let t_next = self.start + (self.steps + 1) as f64 * self.step;
        let h = t_next - self.time;
        match self.inst.do_step(self.time, h)? {
            crate::instance::StepOutcome::Done => {}
            crate::instance::StepOutcome::Discarded { terminated: true, last_successful_time } => {
                // The FMU ended at its last successful time (the step's start if it does not say).
                if let Some(t) = last_successful_time.filter(|t| t.is_finite()) {
                    self.time = t.clamp(self.time, t_next);
                }
                return Ok(false);
            }
            crate::instance::StepOutcome::Discarded { .. } => {
                return Err(Error::Usage(format!(
                    "`{}` discarded the step at t = {} without terminating",
                    self.inst.name(),
                    self.time
                )))
            }
        }
        self.steps += 1;
        self.time = t_next;
        // Inputs take their value at the new time at once, so outputs read now (with direct
        // feedthrough) see them; the FMU holds them over the next step.
        self.apply_inputs()?;
        Ok(true)
    }

    /// Steps until the time reaches `t` (to within a millionth of a step).
    pub fn run_until(&mut self, t: f64) -> Result<bool> {
        while self.time < t - self.step * 1e-6 {
            if !self.step()? {
                return Ok(false);
            }
        }
        Ok(true)
    }

    pub fn get(&mut self, name: &str) -> Result<Value> {
        let var = self.variable(name)?;
        self.inst.get(&var)
    }

    /// A numeric variable as f64 (Integer and Boolean converted).
    pub fn real(&mut self, name: &str) -> Result<f64> {
        let v = self.get(name)?;
        v.as_f64().ok_or_else(|| Error::Usage(format!("`{name}` is a String, not a number")))
    }

    pub fn integer(&mut self, name: &str) -> Result<i32> {
        match self.get(name)? {
            Value::Integer(i) => Ok(i),
            other => Err(Error::Usage(format!("`{name}` is {other}, not an Integer"))),
        }
    }

    pub fn boolean(&mut self, name: &str) -> Result<bool> {
        match self.get(name)? {
            Value::Boolean(b) => Ok(b),
            other => Err(Error::Usage(format!("`{name}` is {other}, not a Boolean"))),
        }
    }

    /// fmi2Terminate (the instance is freed when the harness is dropped).
    pub fn terminate(&mut self) -> Result<()> {
        self.inst.terminate()
    }
}

// ---- case files (`cosim test`) ----------------------------------------------------------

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
    Value { value: f64, tolerance: f64 },
    /// `min <= x <= max` (a missing bound is infinite).
    Range { min: f64, max: f64 },
}

impl Expected {
    /// How far `got` is outside what is expected (0 when it holds; infinite for NaN).
    pub fn violation(&self, got: f64) -> f64 {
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
    pub variable: String,
    /// The worst point (or, when `not_reached`, where the run ended).
    pub time: f64,
    pub got: f64,
    pub expected: Expected,
    pub line: usize,
    /// The points of `[from, until]` that failed, and those checked.
    pub failed_points: usize,
    pub points: usize,
    pub from: f64,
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
    pub name: String,
    /// Points checked, all expectations together, and how many of them failed.
    pub checked: usize,
    pub failed: usize,
    /// One per expectation that did not hold.
    pub failures: Vec<Failure>,
    /// The FMU failed (the case could not finish).
    pub error: Option<Error>,
}

impl CaseReport {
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

/// Runs every case of a case file on `fmu` (one fresh instance per case).
pub fn run_cases(fmu_path: &Path, cases_file: &Path) -> Result<Vec<CaseReport>> {
    // The case file is input: unreadable is bad input (exit 2), not an I/O error on results.
    let text = std::fs::read_to_string(cases_file)
        .map_err(|e| Error::file(cases_file, 0, 0, format!("cannot read the case file: {e}"), None))?;
    let lines = Lines::new(&text);
    let raw: RawCases = toml::from_str(&text).map_err(|e| toml_error(cases_file, &lines, &e))?;
    if raw.case.is_empty() {
        return Err(Error::file(cases_file, 0, 0, "no [[case]] in the file", None));
    }
    let defaults = raw.defaults.unwrap_or_default();
    let fmu = Fmu::load(fmu_path)?;
    let md = &fmu.md;
    let ferr = |span: std::ops::Range<usize>, msg: String, hint: Option<String>| {
        let (l, c) = lines.at(span.start);
        Error::file(cases_file, l, c, msg, hint)
    };
    let lookup = |name: &Spanned<String>| -> Result<ScalarVariable> {
        md.variable(name.get_ref()).cloned().ok_or_else(|| {
            ferr(
                name.span(),
                format!("the FMU has no variable `{}`", name.get_ref()),
                crate::error::suggest(name.get_ref(), md.names()),
            )
        })
    };

    // Check the whole file before running anything.
    struct Planned {
        name: String,
        start: f64,
        step: f64,
        stop: f64,
        params: Vec<(ScalarVariable, Value)>,
        inputs: Vec<(ScalarVariable, Drive)>,
        expects: Vec<Expect>,
    }
    let mut planned = Vec::new();
    for (ci, c) in raw.case.into_iter().enumerate() {
        let cspan = c.span();
        let c = c.into_inner();
        let name = c.name.unwrap_or_else(|| format!("case-{}", ci + 1));
        let start = c.start.or(defaults.start).unwrap_or(0.0);
        let step = match (&c.step, defaults.step) {
            (Some(s), _) => {
                if !(*s.get_ref() > 0.0 && s.get_ref().is_finite()) {
                    return Err(ferr(s.span(), format!("case `{name}`: step must be positive"), None));
                }
                *s.get_ref()
            }
            (None, Some(s)) if s > 0.0 && s.is_finite() => s,
            (None, Some(_)) => return Err(ferr(0..0, "defaults.step must be positive".into(), None)),
            (None, None) => md.default_experiment.as_ref().and_then(|d| d.step_size).ok_or_else(|| {
                ferr(
                    cspan.clone(),
                    format!("case `{name}` gives no step (and the FMU has no default step)"),
                    None,
                )
            })?,
        };
        let mut params = Vec::new();
        for (k, v) in defaults.parameters.iter().chain(c.parameters.iter()) {
            let var = lookup(k)?;
            if !var.settable_before_init() {
                return Err(ferr(
                    k.span(),
                    format!("`{}` is not a parameter or input (causality {})", var.name, var.causality),
                    None,
                ));
            }
            let val = crate::study::convert_value(&var, v.get_ref()).map_err(|m| ferr(v.span(), m, None))?;
            params.retain(|(p, _): &(ScalarVariable, Value)| p.name != var.name);
            params.push((var, val));
        }
        let mut inputs = Vec::new();
        for (k, v) in &c.inputs {
            let var = lookup(k)?;
            if !var.settable_while_stepping() {
                return Err(ferr(
                    k.span(),
                    format!("`{}` is not an input (causality {})", var.name, var.causality),
                    None,
                ));
            }
            let dir = cases_file.parent().unwrap_or(Path::new("."));
            let sig = Signal::from_toml(v.get_ref(), dir)
                .and_then(|s| crate::signal::check_for(&var, &s).map(|_| s))
                .map_err(|m| ferr(v.span(), format!("input `{}`: {m}", var.name), None))?;
            inputs.push((var, Drive::Signal(sig)));
        }
        let mut expects = Vec::new();
        let mut last = start;
        for e in c.expect {
            let (l, _) = lines.at(e.span().start);
            let e = e.into_inner();
            let var = lookup(&e.variable)?;
            if var.ty == VarType::String {
                return Err(ferr(e.variable.span(), format!("`{}` is a String", var.name), None));
            }
            let until = e.until.unwrap_or(e.time);
            if e.time < start || until < e.time {
                return Err(ferr(
                    e.variable.span(),
                    format!(
                        "expectation for `{}`: time {} (until {until}) is outside the case",
                        var.name, e.time
                    ),
                    None,
                ));
            }
            if let Some(s) = c.stop.filter(|s| until > *s + step * 1e-6) {
                return Err(ferr(
                    e.variable.span(),
                    format!("expectation for `{}`: t = {until} is after the case's stop = {s}", var.name),
                    Some("check it by t = stop, or move stop".into()),
                ));
            }
            let k = (e.time - start) / step;
            if (k - k.round()).abs() > 1e-6 {
                return Err(ferr(
                    e.variable.span(),
                    format!(
                        "expectation for `{}`: t = {} is not a communication point of step {step}",
                        var.name, e.time
                    ),
                    None,
                ));
            }
            let number = |v: &Spanned<toml::Value>, what: &str| -> Result<f64> {
                match v.get_ref() {
                    toml::Value::Float(x) => Ok(*x),
                    toml::Value::Integer(x) => Ok(*x as f64),
                    toml::Value::Boolean(b) => Ok(*b as i32 as f64),
                    other => Err(ferr(
                        v.span(),
                        format!(
                            "expectation for `{}`: `{what}` must be a number or a boolean, not {other}",
                            var.name
                        ),
                        None,
                    )),
                }
            };
            let expected = match (&e.value, &e.min, &e.max) {
                (Some(v), None, None) => {
                    let value = number(v, "value")?;
                    let abs = e.tolerance.unwrap_or(if e.rtol.is_some() { 0.0 } else { 1e-9 });
                    Expected::Value { value, tolerance: abs + e.rtol.unwrap_or(0.0) * value.abs() }
                }
                (None, lo, hi) if lo.is_some() || hi.is_some() => {
                    if e.tolerance.is_some() || e.rtol.is_some() {
                        return Err(ferr(
                            e.variable.span(),
                            format!(
                                "expectation for `{}`: `min`/`max` are bounds and take no tolerance",
                                var.name
                            ),
                            None,
                        ));
                    }
                    Expected::Range {
                        min: lo.as_ref().map(|v| number(v, "min")).transpose()?.unwrap_or(f64::NEG_INFINITY),
                        max: hi.as_ref().map(|v| number(v, "max")).transpose()?.unwrap_or(f64::INFINITY),
                    }
                }
                _ => {
                    return Err(ferr(
                        e.variable.span(),
                        format!(
                        "expectation for `{}`: give `value` (with `tolerance`/`rtol`), or `min` and/or `max`",
                        var.name
                    ),
                        None,
                    ))
                }
            };
            last = last.max(until);
            expects.push(Expect { var: var.name.clone(), from: e.time, until, expected, line: l });
        }
        let stop = c.stop.unwrap_or(last);
        planned.push(Planned { name, start, step, stop, params, inputs, expects });
    }

    let mut reports = Vec::new();
    for (ci, p) in planned.into_iter().enumerate() {
        let mut report =
            CaseReport { name: p.name.clone(), checked: 0, failed: 0, failures: Vec::new(), error: None };
        let mut tallies: Vec<Tally> = p.expects.iter().map(|_| Tally::default()).collect();
        let mut end = p.start;
        let res = (|| -> Result<()> {
            let mut h = Harness::from_fmu(&fmu, &format!("case{}", ci + 1))?;
            for (var, val) in &p.params {
                h.inst.set(var, val)?;
            }
            h.inputs = p.inputs;
            h.init(p.start, p.step)?;
            let tol = p.step * 1e-6;
            let check = |h: &mut Harness, tallies: &mut [Tally]| -> Result<()> {
                let t = h.time();
                for (e, tally) in p.expects.iter().zip(tallies.iter_mut()) {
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
            };
            check(&mut h, &mut tallies)?;
            while h.time() < p.stop - tol {
                let before = h.time();
                let more = h.step()?;
                // A clean early end is checked where it ended (if the FMU got anywhere).
                if more || h.time() > before {
                    check(&mut h, &mut tallies)?;
                }
                if !more {
                    break;
                }
            }
            end = h.time();
            let _ = h.terminate();
            Ok(())
        })();
        let tol = p.step * 1e-6;
        for (e, t) in p.expects.iter().zip(&tallies) {
            report.checked += t.points;
            report.failed += t.failed;
            let not_reached = e.until > end + tol;
            if t.failed == 0 && !not_reached {
                continue;
            }
            let (time, got) = t.worst.map_or((end, f64::NAN), |w| (w.0, w.1));
            report.failures.push(Failure {
                variable: e.var.clone(),
                time: if e.until == e.from && t.failed > 0 { e.from } else { time },
                got,
                expected: e.expected,
                line: e.line,
                failed_points: t.failed,
                points: t.points,
                from: e.from,
                until: e.until,
                not_reached,
            });
        }
        if let Err(e) = res {
            report.error = Some(e);
        }
        reports.push(report);
    }
    Ok(reports)
}
