//! One FMU instance: the FMI 2.0 co-simulation calling-sequence state machine over a [`Model`].
//!
//! Everything here is safe Rust on Rust types; [`crate::ffi`] only converts C arguments. An
//! `Err(message)` becomes `fmi2Error` plus a log line naming the function. Which function may
//! be called in which phase, and which variable may be set then, are fmi2-abi's
//! [`rules`](crate::abi::rules): this state machine asks them and moves between the phases.

use crate::abi::{fmi2CallbackFunctions, fmi2Status, rules, Function, Phases};
use crate::logger::Logger;
use crate::Core;
use fmu_model::log::to_cstring;
use fmu_model::states::States;
use fmu_model::table::Table;
use fmu_model::{Access, Model, Type, Value, Variable};
use std::ffi::CString;

pub use crate::abi::Phase;

/// The phases in which `fmi2Set*` may write `v` ([`rules::settable_in`]).
fn settable<M>(v: &Variable<M>) -> Phases {
    let phases: Vec<Phase> = (Phase::ALL.into_iter())
        .filter(|&p| rules::settable_in(p, v.causality, v.variability, v.initial))
        .collect();
    Phases::of(&phases)
}

pub struct Instance<M: Model> {
    pub logger: Logger,
    table: Table<M>,
    /// Where each variable may be set, by value reference: one byte each.
    settable: Vec<Phases>,
    guid: String,
    pub core: Core<M>,
    /// Strings handed out by `fmi2GetString`, alive until the next call on this instance.
    strings: Vec<CString>,
    /// FMU states made by this instance.
    states: States<Core<M>>,
}

use Phase::*;

impl<M: Model> Instance<M> {
    /// `fmi2Instantiate`: refuses a GUID other than `own`, the one its own XML carries
    /// ([`crate::description::guid`]).
    pub fn new(
        name: &str,
        guid: &str,
        own: String,
        callbacks: &fmi2CallbackFunctions,
        logging: bool,
    ) -> Result<Self, String> {
        let logger = Logger::new(callbacks, name, logging);
        if guid != own {
            let msg = format!("fmi2Instantiate: GUID {guid} does not match this binary's {own}");
            logger.error(&msg);
            return Err(msg);
        }
        let table = Table::new();
        let settable = table.vars().iter().map(settable).collect();
        Ok(Instance {
            logger,
            table,
            settable,
            guid: own,
            core: Core::fresh(Instantiated),
            strings: Vec::new(),
            states: States::default(),
        })
    }

    pub fn guid(&self) -> &str {
        &self.guid
    }

    /// Whether `function` may be called now (the calling-sequence table).
    #[inline]
    pub fn require(&self, function: Function) -> Result<(), String> {
        function.check(self.core.phase)
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Result<fmi2Status, String> {
        self.logger.set_debug(on, categories)?;
        Ok(fmi2Status::fmi2OK)
    }

    pub fn setup_experiment(
        &mut self,
        start: f64,
        stop: Option<f64>,
        tolerance: Option<f64>,
    ) -> Result<fmi2Status, String> {
        self.require(Function::SetupExperiment)?;
        self.core.setup(tolerance, start, stop)?;
        Ok(fmi2Status::fmi2OK)
    }

    pub fn enter_initialization_mode(&mut self) -> Result<fmi2Status, String> {
        self.require(Function::EnterInitializationMode)?;
        self.core.phase = InitializationMode;
        self.core.time = self.core.start_time;
        self.core.dirty = true;
        Ok(fmi2Status::fmi2OK)
    }

    pub fn exit_initialization_mode(&mut self) -> Result<fmi2Status, String> {
        self.require(Function::ExitInitializationMode)?;
        if let Err(e) = self.core.model.exit_initialization(self.core.start_time) {
            self.core.phase = Error;
            return Err(e);
        }
        self.core.dirty = false;
        self.core.phase = StepComplete;
        self.logger.event(&format!("initialized at t = {}", self.core.time));
        Ok(fmi2Status::fmi2OK)
    }

    pub fn terminate(&mut self) -> Result<fmi2Status, String> {
        self.require(Function::Terminate)?;
        self.core.phase = Terminated;
        Ok(fmi2Status::fmi2OK)
    }

    pub fn reset(&mut self) -> Result<fmi2Status, String> {
        self.core = Core::fresh(Instantiated);
        Ok(fmi2Status::fmi2OK)
    }

    /// `vr` names a variable of type `ty`.
    #[inline]
    fn check_reference(&self, vr: u32, ty: Type) -> Result<(), String> {
        if self.table.is(vr, ty) {
            Ok(())
        } else {
            Err(self.table.bad_reference(vr, ty, Type::as_str))
        }
    }

    /// `fmi2GetReal/Integer/Boolean`, the per-step path: `read` returns the value of a
    /// variable whose accessor is of the requested type, None otherwise. Every reference is
    /// checked before any value is written (a refused call leaves the caller's array as it
    /// was); no boxing of values on the way.
    #[inline]
    pub fn get_scalars<T>(
        &mut self,
        function: Function,
        ty: Type,
        vrs: &[u32],
        out: &mut [T],
        read: impl Fn(&Access<M>, &M) -> Option<T>,
    ) -> Result<fmi2Status, String> {
        self.require(function)?;
        for &vr in vrs {
            self.check_reference(vr, ty)?;
        }
        self.refresh_outputs()?;
        // Checked above: every reference exists and has this type.
        self.table.read_into(&self.core.model, vrs, out, read);
        Ok(fmi2Status::fmi2OK)
    }

    fn refresh_outputs(&mut self) -> Result<(), String> {
        if self.core.dirty && self.core.phase != Error {
            self.core.model.update_outputs()?;
            self.core.dirty = false;
        }
        Ok(())
    }

    /// `fmi2SetReal/Integer/Boolean`: every reference and phase is checked first, then
    /// `write` range-checks and writes each value in order; the first refusal stops the call
    /// and names the variable. `write` returns whether the value changed: a master may set every
    /// connected input every step while most of them hold their value, so the outputs are
    /// computed again only when one changed (they are a function of the model's values).
    #[inline]
    pub fn set_scalars<T: Copy>(
        &mut self,
        function: Function,
        ty: Type,
        vrs: &[u32],
        values: &[T],
        write: impl Fn(&Variable<M>, &mut M, T) -> Result<bool, String>,
    ) -> Result<fmi2Status, String> {
        self.check_settable(function, ty, vrs)?;
        for (&vr, &x) in vrs.iter().zip(values) {
            self.core.dirty |= write(&self.table.vars()[vr as usize], &mut self.core.model, x)?;
        }
        Ok(fmi2Status::fmi2OK)
    }

    #[inline]
    fn check_settable(&self, function: Function, ty: Type, vrs: &[u32]) -> Result<(), String> {
        self.require(function)?;
        for &vr in vrs {
            self.check_reference(vr, ty)?;
            if !self.settable[vr as usize].contains(self.core.phase) {
                return Err(self.table.not_settable(vr, &self.core.phase));
            }
        }
        Ok(())
    }

    /// `fmi2GetString` (and any type, through [`Value`]): every value reference is checked
    /// before any value is written.
    pub fn get(
        &mut self,
        function: Function,
        ty: Type,
        vrs: &[u32],
        out: &mut dyn FnMut(usize, Value),
    ) -> Result<fmi2Status, String> {
        self.require(function)?;
        for &vr in vrs {
            self.check_reference(vr, ty)?;
        }
        self.refresh_outputs()?;
        for (i, &vr) in vrs.iter().enumerate() {
            out(i, self.table.vars()[vr as usize].get(&self.core.model));
        }
        Ok(fmi2Status::fmi2OK)
    }

    /// `fmi2SetString` (and any type, through [`Value`]): as [`Instance::set_scalars`].
    pub fn set(
        &mut self,
        function: Function,
        ty: Type,
        vrs: &[u32],
        value: &dyn Fn(usize) -> Value,
    ) -> Result<fmi2Status, String> {
        self.check_settable(function, ty, vrs)?;
        for (i, &vr) in vrs.iter().enumerate() {
            self.table.vars()[vr as usize].set(&mut self.core.model, value(i))?;
            self.core.dirty = true;
        }
        Ok(fmi2Status::fmi2OK)
    }

    /// Keep returned C strings alive until the next call, as the standard requires.
    pub fn hold_string(&mut self, s: String) -> *const std::os::raw::c_char {
        self.strings.push(to_cstring(&s));
        self.strings.last().map_or(std::ptr::null(), |c| c.as_ptr())
    }

    pub fn clear_strings(&mut self) {
        self.strings.clear();
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> Result<fmi2Status, String> {
        self.require(Function::DoStep)?;
        self.core.step(t, h, Error)?;
        Ok(fmi2Status::fmi2OK)
    }

    /// `fmi2GetFMUstate`: a new state, or `into` overwritten (must be one of ours).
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

    pub fn restore_state(&mut self, p: usize) -> Result<fmi2Status, String> {
        self.core = self.states.copy(p)?;
        Ok(fmi2Status::fmi2OK)
    }

    pub fn free_state(&mut self, p: usize) -> Result<fmi2Status, String> {
        self.states.free(p).map(|()| fmi2Status::fmi2OK)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmu_model::ModelInfo;
    use serde::{Deserialize, Serialize};

    /// An output `y = 2 u`, counting how often it is computed.
    #[derive(Clone, Serialize, Deserialize)]
    struct Double {
        u: f64,
        n: i32,
        y: f64,
        updates: u32,
    }

    impl Model for Double {
        const INFO: ModelInfo = ModelInfo {
            identifier: "double",
            name: "double",
            description: "test model",
            version: "0",
            author: "tests",
            start_time: 0.0,
            stop_time: 1.0,
            step_size: 0.1,
            variable_step: true,
        };

        fn new() -> Self {
            Double { u: 1.0, n: 0, y: 2.0, updates: 0 }
        }

        fn variables() -> Vec<Variable<Self>> {
            vec![
                Variable::real("u", |s: &Self| s.u).input().range(0.0, 10.0).set_real(|s, v| s.u = v),
                Variable::integer("n", |s: &Self| s.n).input().set_integer(|s, v| s.n = v),
                Variable::real("y", |s: &Self| s.y).output(),
            ]
        }

        fn exit_initialization(&mut self, _: f64) -> Result<(), String> {
            Ok(())
        }

        fn update_outputs(&mut self) -> Result<(), String> {
            self.y = 2.0 * self.u;
            self.updates += 1;
            Ok(())
        }

        fn do_step(&mut self, _: f64, _: f64) -> Result<(), String> {
            Ok(())
        }
    }

    fn initialized() -> Instance<Double> {
        let callbacks = fmi2CallbackFunctions {
            logger: None,
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut(),
        };
        let guid = crate::description::guid::<Double>().unwrap();
        let mut i = Instance::<Double>::new("d", &guid, guid.clone(), &callbacks, false).unwrap();
        i.enter_initialization_mode().unwrap();
        i.exit_initialization_mode().unwrap();
        i
    }

    fn set_u(i: &mut Instance<Double>, u: f64) -> Result<fmi2Status, String> {
        i.set_scalars(Function::SetReal, Type::Real, &[0], &[u], |v, m, x| v.set_real_value(m, x))
    }

    fn y(i: &mut Instance<Double>) -> f64 {
        let mut out = [f64::NAN];
        i.get_scalars(Function::GetReal, Type::Real, &[2], &mut out, |a, m| match a {
            Access::Real(g, _) => Some(g(m)),
            _ => None,
        })
        .unwrap();
        out[0]
    }

    #[test]
    fn the_binarys_guid_is_computed_once_and_is_the_descriptions() {
        let own = fmu_model::token::OwnToken::<Double>::new();
        let g = crate::description::guid::<Double>().unwrap();
        assert_eq!(own.get(crate::description::guid::<Double>).unwrap(), g);
        assert_eq!(own.get(|| Err("computed again".into())).unwrap(), g);
    }

    #[test]
    fn a_set_of_the_value_held_is_skipped_and_any_other_is_written_and_checked() {
        let mut i = initialized();
        assert_eq!(y(&mut i), 2.0);
        let before = i.core.model.updates;
        // The value held: nothing written, the outputs not computed again.
        set_u(&mut i, 1.0).unwrap();
        let n = i.core.model.n;
        i.set_scalars(Function::SetInteger, Type::Integer, &[1], &[n], |v, m, x| v.set_integer_value(m, x))
            .unwrap();
        assert_eq!(y(&mut i), 2.0);
        assert_eq!(i.core.model.updates, before);
        // A new value: written, and the outputs follow it.
        set_u(&mut i, 3.0).unwrap();
        assert_eq!(y(&mut i), 6.0);
        assert_eq!(i.core.model.updates, before + 1);
        // -0.0 is not 0.0's bits: written like any change.
        set_u(&mut i, 0.0).unwrap();
        set_u(&mut i, -0.0).unwrap();
        assert!(i.core.model.u.is_sign_negative());
        // A refusal still names the variable; the value stays.
        let err = set_u(&mut i, 11.0).unwrap_err();
        assert!(err.contains("u = 11") && err.contains("[0, 10]"), "{err}");
        // Outputs cannot be set, whatever their value.
        let err =
            i.set_scalars(Function::SetReal, Type::Real, &[2], &[0.0], |v, m, x| v.set_real_value(m, x));
        assert!(err.unwrap_err().contains("cannot be set"));
    }
}
