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
use crate::instance::trace::Trace;
use crate::instance::{Fmu, Instance, InstanceOptions};
use crate::model_description::{ScalarVariable, Value, VarType};
use std::path::Path;
use std::sync::Arc;

/// A value for [`Harness::set`]: converted to the variable's declared type.
#[allow(missing_docs)] // the variants are the FMI 2.0 types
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
pub use case_file::{run_cases, CaseReport, Expected, Failure};

mod case_file;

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
        Harness::from_fmu(&Fmu::load(fmu)?, "instance", None)
    }

    /// A new instance of an already loaded FMU (instances are independent), its calls into
    /// `trace` if given.
    pub(crate) fn from_fmu(fmu: &Arc<Fmu>, name: &str, trace: Option<&Trace>) -> Result<Harness> {
        let inst = Instance::new(fmu, name, InstanceOptions { logging_on: false, trace: trace.cloned() })?;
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

    /// The instance, for what the harness does not wrap.
    pub fn instance(&mut self) -> &mut Instance {
        &mut self.inst
    }

    /// The current simulation time.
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
        let v = crate::convert::convert_value(&var, &value.into().to_toml()).map_err(Error::Usage)?;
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
                return Err(Error::FmuMisbehaved(format!(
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

    /// A variable's value, by name.
    pub fn get(&mut self, name: &str) -> Result<Value> {
        let var = self.variable(name)?;
        self.inst.get(&var)
    }

    /// A numeric variable as f64 (Integer and Boolean converted).
    pub fn real(&mut self, name: &str) -> Result<f64> {
        let v = self.get(name)?;
        v.as_f64().ok_or_else(|| Error::Usage(format!("`{name}` is a String, not a number")))
    }

    /// An Integer variable, by name (an error for other types).
    pub fn integer(&mut self, name: &str) -> Result<i32> {
        match self.get(name)? {
            Value::Integer(i) => Ok(i),
            other => Err(Error::Usage(format!("`{name}` is {other}, not an Integer"))),
        }
    }

    /// A Boolean variable, by name (an error for other types).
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
