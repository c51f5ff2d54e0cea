//! One FMU instance: the FMI 3.0 co-simulation calling-sequence state machine over a [`Model`].
//!
//! Everything here is safe Rust on Rust types; [`crate::ffi`] only converts C arguments. An
//! `Err(message)` becomes `fmi3Error` plus a log line naming the function. Which function may
//! be called in which state, and which variable may be set then, are fmi3-abi's
//! [`rules`](crate::abi::rules): this state machine asks them and moves between the states.
//!
//! Beside the table's variables, the instance answers for the independent variable `time`
//! (value reference [`Instance::time_reference`], one past the table): FMI 3.0 asks every FMU
//! to declare it, and a get of it returns the current communication point.

use crate::abi::{rules, Function, Phases};
use crate::logger::Logger;
use crate::{spell, Core};
use fmu_model::log::to_cstring;
use fmu_model::states::States;
use fmu_model::table::Table;
use fmu_model::{Access, Model, Type, Value, Variable};
use std::ffi::CString;

pub use crate::abi::Phase;
use Phase::*;

/// The phases in which `fmi3Set*` may write `v` ([`rules::settable_in`]).
fn settable<M>(v: &Variable<M>) -> Phases {
    let phases: Vec<Phase> = (Phase::ALL.into_iter())
        .filter(|&p| rules::settable_in(p, v.causality, v.variability, v.initial))
        .collect();
    Phases::of(&phases)
}

#[cold]
#[inline(never)]
fn count_mismatch(n_refs: usize, n_values: usize) -> String {
    format!("nValues = {n_values} for {n_refs} value references: every variable of this FMU is a scalar")
}

pub struct Instance<M: Model> {
    pub logger: Logger,
    table: Table<M>,
    /// Where each variable may be set, by value reference: one byte each.
    settable: Vec<Phases>,
    token: String,
    pub core: Core<M>,
    /// Strings handed out by `fmi3GetString`, alive until the next call on this instance.
    strings: Vec<CString>,
    /// FMU states made by this instance.
    states: States<Core<M>>,
}

impl<M: Model> Instance<M> {
    /// `fmi3InstantiateCoSimulation`: refuses a token other than `own`, the one its own XML
    /// carries ([`crate::description::token`]).
    pub fn new(token: &str, own: String, logger: Logger) -> Result<Self, String> {
        if token != own {
            return Err(format!("instantiationToken {token} does not match this binary's {own}"));
        }
        let table = Table::new();
        let settable = table.vars().iter().map(settable).collect();
        Ok(Instance {
            logger,
            table,
            settable,
            token: own,
            core: Core::fresh(Instantiated),
            strings: Vec::new(),
            states: States::default(),
        })
    }

    /// The instantiation token, which a serialized state carries.
    pub fn token(&self) -> &str {
        &self.token
    }

    /// The value reference of the independent variable `time`: one past the table's.
    pub fn time_reference(&self) -> u32 {
        self.table.vars().len() as u32
    }

    /// Whether `function` may be called now (the calling-sequence table).
    #[inline]
    pub fn require(&self, function: Function) -> Result<(), String> {
        function.check(self.core.phase)
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        self.logger.set_debug(on, categories)
    }

    /// `fmi3EnterInitializationMode`: FMI 2.0's `fmi2SetupExperiment` and
    /// `fmi2EnterInitializationMode` in one.
    pub fn enter_initialization_mode(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<(), String> {
        self.require(Function::EnterInitializationMode)?;
        self.core.setup(tolerance, start, stop)?;
        self.core.phase = InitializationMode;
        self.core.dirty = true;
        Ok(())
    }

    /// `fmi3ExitInitializationMode`: into Step Mode (this FMU has no Event Mode).
    pub fn exit_initialization_mode(&mut self) -> Result<(), String> {
        self.require(Function::ExitInitializationMode)?;
        if let Err(e) = self.core.model.exit_initialization(self.core.start_time) {
            self.core.phase = Error;
            return Err(e);
        }
        self.core.dirty = false;
        self.core.phase = StepMode;
        self.logger.event(&format!("initialized at t = {}", self.core.time));
        Ok(())
    }

    pub fn terminate(&mut self) -> Result<(), String> {
        self.require(Function::Terminate)?;
        self.core.phase = Terminated;
        Ok(())
    }

    pub fn reset(&mut self) {
        self.core = Core::fresh(Instantiated);
    }

    /// `vr` names a variable of type `ty`.
    #[inline]
    fn check_reference(&self, vr: u32, ty: Type) -> Result<(), String> {
        if self.table.is(vr, ty) {
            Ok(())
        } else {
            Err(self.bad_reference(vr, ty))
        }
    }

    #[cold]
    #[inline(never)]
    fn bad_reference(&self, vr: u32, ty: Type) -> String {
        if vr == self.time_reference() {
            format!("value reference {vr} is time, the independent variable (a Float64 that cannot be set)")
        } else {
            self.table.bad_reference(vr, ty, spell)
        }
    }

    /// Scalars only: `nValues` is the number of value references.
    #[inline]
    fn check_count(n_refs: usize, n_values: usize) -> Result<(), String> {
        if n_refs == n_values {
            Ok(())
        } else {
            Err(count_mismatch(n_refs, n_values))
        }
    }

    fn refresh_outputs(&mut self) -> Result<(), String> {
        // Before initialization the values are the start values; after an error, whatever
        // they were (for debugging only).
        let computed = matches!(self.core.phase, InitializationMode | StepMode | Terminated);
        if self.core.dirty && computed {
            self.core.model.update_outputs()?;
            self.core.dirty = false;
        }
        Ok(())
    }

    /// `fmi3GetFloat64`: as [`Instance::get_scalars`], plus the independent variable, which
    /// only the refused path looks for (the per-step gets name table variables).
    #[inline]
    pub fn get_float64(&mut self, vrs: &[u32], out: &mut [f64], n_values: usize) -> Result<(), String> {
        let read = |a: &Access<M>, m: &M| match a {
            Access::Real(g, _) => Some(g(m)),
            _ => None,
        };
        match self.get_scalars(Function::GetFloat64, Type::Real, vrs, out, n_values, read) {
            Err(_) if vrs.contains(&self.time_reference()) => self.get_with_time(vrs, out, n_values),
            done => done,
        }
    }

    /// A get that names the time among Float64 variables.
    #[cold]
    fn get_with_time(&mut self, vrs: &[u32], out: &mut [f64], n_values: usize) -> Result<(), String> {
        let time = self.time_reference();
        self.require(Function::GetFloat64)?;
        Self::check_count(vrs.len(), n_values)?;
        for &vr in vrs.iter().filter(|&&vr| vr != time) {
            self.check_reference(vr, Type::Real)?;
        }
        self.refresh_outputs()?;
        for (o, &vr) in out.iter_mut().zip(vrs) {
            *o = match self.table.vars().get(vr as usize) {
                Some(v) => v.get(&self.core.model).as_f64().unwrap_or(f64::NAN),
                None => self.core.time,
            };
        }
        Ok(())
    }

    /// `fmi3GetInt32/Boolean` (and Float64 without the time), the per-step path: `read`
    /// returns the value of a variable whose accessor is of the requested type. Every reference
    /// is checked before any value is written (a refused call leaves the caller's array as it
    /// was); no boxing of values on the way.
    #[inline]
    pub fn get_scalars<T>(
        &mut self,
        function: Function,
        ty: Type,
        vrs: &[u32],
        out: &mut [T],
        n_values: usize,
        read: impl Fn(&Access<M>, &M) -> Option<T>,
    ) -> Result<(), String> {
        self.require(function)?;
        Self::check_count(vrs.len(), n_values)?;
        for &vr in vrs {
            self.check_reference(vr, ty)?;
        }
        self.refresh_outputs()?;
        // Checked above: every reference exists and has this type.
        self.table.read_into(&self.core.model, vrs, out, read);
        Ok(())
    }

    /// `fmi3SetFloat64/Int32/Boolean`: every reference and state is checked first, then
    /// `write` range-checks and writes each value in order; the first refusal stops the call
    /// and names the variable. `write` returns whether the value changed (the outputs are
    /// computed again only then).
    #[inline]
    pub fn set_scalars<T: Copy>(
        &mut self,
        function: Function,
        ty: Type,
        vrs: &[u32],
        values: &[T],
        n_values: usize,
        write: impl Fn(&Variable<M>, &mut M, T) -> Result<bool, String>,
    ) -> Result<(), String> {
        self.check_settable(function, ty, vrs, n_values)?;
        for (&vr, &x) in vrs.iter().zip(values) {
            self.core.dirty |= write(&self.table.vars()[vr as usize], &mut self.core.model, x)?;
        }
        Ok(())
    }

    #[inline(always)]
    fn check_settable(
        &self,
        function: Function,
        ty: Type,
        vrs: &[u32],
        n_values: usize,
    ) -> Result<(), String> {
        self.require(function)?;
        Self::check_count(vrs.len(), n_values)?;
        for &vr in vrs {
            self.check_reference(vr, ty)?;
            if !self.settable[vr as usize].contains(self.core.phase) {
                return Err(self.table.not_settable(vr, &self.core.phase));
            }
        }
        Ok(())
    }

    /// `fmi3GetString`: the values, every reference checked before any is read.
    pub fn get_strings(&mut self, vrs: &[u32], n_values: usize) -> Result<Vec<String>, String> {
        self.require(Function::GetString)?;
        Self::check_count(vrs.len(), n_values)?;
        for &vr in vrs {
            self.check_reference(vr, Type::String)?;
        }
        self.refresh_outputs()?;
        Ok(vrs
            .iter()
            .map(|&vr| match self.table.vars()[vr as usize].get(&self.core.model) {
                Value::String(s) => s,
                other => other.to_string(),
            })
            .collect())
    }

    /// `fmi3SetString`: as [`Instance::set_scalars`].
    pub fn set_strings(&mut self, vrs: &[u32], values: Vec<String>, n_values: usize) -> Result<(), String> {
        self.check_settable(Function::SetString, Type::String, vrs, n_values)?;
        for (&vr, x) in vrs.iter().zip(values) {
            self.table.vars()[vr as usize].set(&mut self.core.model, Value::String(x))?;
            self.core.dirty = true;
        }
        Ok(())
    }

    /// Keep returned C strings alive until the next call, as the standard requires.
    pub fn hold_strings(&mut self, texts: Vec<String>) -> Vec<*const std::os::raw::c_char> {
        self.strings = texts.iter().map(|s| to_cstring(s)).collect();
        self.strings.iter().map(|c| c.as_ptr()).collect()
    }

    /// `fmi3DoStep` to `t + h`, landing exactly there (this FMU never returns early).
    #[inline]
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        self.require(Function::DoStep)?;
        self.core.step(t, h, Error)
    }

    /// `fmi3GetFMUState`: a new state, or `into` overwritten (must be one of ours).
    pub fn save_state(&mut self, into: Option<usize>) -> Result<usize, String> {
        self.states.save(&self.core, into)
    }

    /// Keep `state` and return its handle.
    pub fn adopt_state(&mut self, state: Core<M>) -> usize {
        self.states.adopt(state)
    }

    /// A state made by this instance and not yet freed.
    pub fn own_state(&mut self, p: usize) -> Result<&mut Core<M>, String> {
        self.states.get_mut(p)
    }

    pub fn restore_state(&mut self, p: usize) -> Result<(), String> {
        self.core = self.states.copy(p)?;
        Ok(())
    }

    pub fn free_state(&mut self, p: usize) -> Result<(), String> {
        self.states.free(p)
    }
}
