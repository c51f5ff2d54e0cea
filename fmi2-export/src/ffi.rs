//! The C side: argument checks and conversions, then a call into the instance (`Instance`).
//!
//! Every function catches panics (nothing unwinds across the ABI), refuses null pointers, and
//! turns an `Err` into `fmi2Error` with a log line that names the function.
//!
//! # Safety
//!
//! One contract for every function here, the FMI 2.0 standard's: a component is a pointer
//! returned by `instantiate` for the same `M` and not yet freed, and each non-null array holds
//! the number of elements the call says. NULL pointers are checked, not assumed away. Every
//! `unsafe` block below relies on that contract and nothing else unless its comment says so.
//!
//! Which function may be called in which phase is the calling-sequence table of fmi2-abi
//! (`Function::allowed`), which the instance consults.
#![allow(clippy::missing_safety_doc)]

use crate::abi::*;
use crate::instance::Instance;
use fmi2_abi::Function;
use fmu_model::c_args::{panic_text, slice, slice_mut, text};
use fmu_model::snapshot::{self, MAGIC};
use fmu_model::token::OwnToken;
use fmu_model::{Access, Model, Type, Value};
use std::os::raw::c_char;
use std::panic::{catch_unwind, AssertUnwindSafe};

pub fn types_platform() -> *const c_char {
    fmi2_abi::TYPES_PLATFORM_C.as_ptr()
}

pub fn version() -> *const c_char {
    fmi2_abi::VERSION_C.as_ptr()
}

/// Run `f` on the instance behind `c`: the one place that dereferences a component pointer.
/// Inlined into each function, so that the per-step calls pay no extra call.
#[inline(always)]
unsafe fn with<M: Model>(
    c: fmi2Component,
    function: Function,
    f: impl FnOnce(&mut Instance<M>) -> Result<fmi2Status, String>,
) -> fmi2Status {
    if c.is_null() {
        return fmi2Error;
    }
    // SAFETY: c was returned by instantiate::<M> and not yet freed (the caller's contract).
    let inst = unsafe { &mut *(c as *mut Instance<M>) };
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(Ok(s)) => s,
        Ok(Err(msg)) => refused(inst, function, &msg),
        Err(p) => {
            inst.core.phase = crate::Phase::Error;
            refused(inst, function, &format!("internal error: {}", panic_text(&*p)))
        }
    }
}

#[cold]
#[inline(never)]
fn refused<M: Model>(inst: &Instance<M>, function: Function, msg: &str) -> fmi2Status {
    inst.logger.error(&format!("{}: {msg}", function.name()));
    fmi2Error
}

// fmi2Instantiate's seven arguments, and the binary's GUID.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate<M: Model>(
    name: fmi2String,
    kind: fmi2Type,
    guid: fmi2String,
    _resources: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging: fmi2Boolean,
    own_guid: &OwnToken<M>,
) -> fmi2Component {
    let made = catch_unwind(AssertUnwindSafe(|| -> Result<Box<Instance<M>>, String> {
        if functions.is_null() {
            return Err("functions is NULL".into());
        }
        // SAFETY: non-null, points to the caller's callback struct; we copy it.
        let callbacks = unsafe { *functions };
        // SAFETY: a non-null instanceName is a C string (the contract above).
        let name = unsafe { text(name, "instanceName") }.unwrap_or_default();
        let logger = crate::logger::Logger::new(&callbacks, &name, false);
        let refuse = |msg: String| {
            logger.error(&format!("fmi2Instantiate: {msg}"));
            Err(msg)
        };
        if name.is_empty() {
            return refuse("instanceName is NULL or empty".into());
        }
        if kind != fmi2CoSimulation {
            return refuse(format!(
                "fmuType {} is not fmi2CoSimulation: this FMU is co-simulation only",
                kind.0
            ));
        }
        // SAFETY: as for instanceName.
        let guid = match unsafe { text(guid, "fmuGUID") } {
            Ok(g) => g,
            Err(e) => return refuse(e),
        };
        let own = match own_guid.get(crate::description::guid::<M>) {
            Ok(own) => own,
            Err(e) => return refuse(e),
        };
        Instance::<M>::new(&name, &guid, own, &callbacks, logging != 0).map(Box::new)
    }));
    match made {
        Ok(Ok(b)) => Box::into_raw(b) as fmi2Component,
        _ => std::ptr::null_mut(),
    }
}

pub unsafe fn free_instance<M: Model>(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    // SAFETY: c came from Box::into_raw in instantiate and is freed once (caller's contract).
    let _ = catch_unwind(AssertUnwindSafe(|| drop(unsafe { Box::from_raw(c as *mut Instance<M>) })));
}

pub unsafe fn set_debug_logging<M: Model>(
    c: fmi2Component,
    on: fmi2Boolean,
    n: usize,
    cats: *const fmi2String,
) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe {
        with::<M>(c, Function::SetDebugLogging, |i| {
            let cats = slice(cats, n, "categories")?;
            let names = cats.iter().map(|&p| text(p, "category")).collect::<Result<Vec<_>, _>>()?;
            i.set_debug_logging(on != 0, &names)
        })
    }
}

pub unsafe fn setup_experiment<M: Model>(
    c: fmi2Component,
    tol_defined: fmi2Boolean,
    tol: fmi2Real,
    start: fmi2Real,
    stop_defined: fmi2Boolean,
    stop: fmi2Real,
) -> fmi2Status {
    // The tolerance goes to the model (Model::setup_experiment), which maps it to its
    // integrator's tolerance if it has one.
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe {
        with::<M>(c, Function::SetupExperiment, |i| {
            i.setup_experiment(start, (stop_defined != 0).then_some(stop), (tol_defined != 0).then_some(tol))
        })
    }
}

pub unsafe fn enter_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe { with::<M>(c, Function::EnterInitializationMode, |i| i.enter_initialization_mode()) }
}

pub unsafe fn exit_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe { with::<M>(c, Function::ExitInitializationMode, |i| i.exit_initialization_mode()) }
}

pub unsafe fn terminate<M: Model>(c: fmi2Component) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe { with::<M>(c, Function::Terminate, |i| i.terminate()) }
}

pub unsafe fn reset<M: Model>(c: fmi2Component) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe { with::<M>(c, Function::Reset, |i| i.reset()) }
}

macro_rules! getter {
    ($fn:ident, $function:ident, $ty:ident, $c:ty, $conv:expr) => {
        pub unsafe fn $fn<M: Model>(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            n: usize,
            v: *mut $c,
        ) -> fmi2Status {
            // SAFETY: the contract above (a live component of this M, arrays of the stated length).
            unsafe {
                with::<M>(c, Function::$function, |i| {
                    let vrs = slice(vr, n, "vr")?;
                    let out = slice_mut(v, n, "value")?;
                    i.get_scalars(Function::$function, Type::$ty, vrs, out, |a, m| match a {
                        Access::$ty(g, _) => Some($conv(g(m))),
                        _ => None,
                    })
                })
            }
        }
    };
}

getter!(get_real, GetReal, Real, fmi2Real, |x| x);
getter!(get_integer, GetInteger, Integer, fmi2Integer, |x| x);
getter!(get_boolean, GetBoolean, Boolean, fmi2Boolean, |x: bool| x as fmi2Boolean);

pub unsafe fn get_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    v: *mut fmi2String,
) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe {
        with::<M>(c, Function::GetString, |i| {
            let vrs = slice(vr, n, "vr")?;
            let out = slice_mut(v, n, "value")?;
            let mut texts = vec![String::new(); n];
            let s = i.get(Function::GetString, Type::String, vrs, &mut |k, val| {
                if let Value::String(x) = val {
                    texts[k] = x;
                }
            })?;
            i.clear_strings();
            for (k, t) in texts.into_iter().enumerate() {
                out[k] = i.hold_string(t);
            }
            Ok(s)
        })
    }
}

macro_rules! setter {
    ($fn:ident, $function:ident, $ty:ident, $c:ty, $write:ident, $conv:expr) => {
        pub unsafe fn $fn<M: Model>(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            n: usize,
            v: *const $c,
        ) -> fmi2Status {
            // SAFETY: the contract above (a live component of this M, arrays of the stated length).
            unsafe {
                with::<M>(c, Function::$function, |i| {
                    let vrs = slice(vr, n, "vr")?;
                    let vals = slice(v, n, "value")?;
                    i.set_scalars(Function::$function, Type::$ty, vrs, vals, |var, m, x| {
                        var.$write(m, $conv(x))
                    })
                })
            }
        }
    };
}

setter!(set_real, SetReal, Real, fmi2Real, set_real_value, |x| x);
setter!(set_integer, SetInteger, Integer, fmi2Integer, set_integer_value, |x| x);
setter!(set_boolean, SetBoolean, Boolean, fmi2Boolean, set_boolean_value, |x| x != 0);

pub unsafe fn set_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    v: *const fmi2String,
) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe {
        with::<M>(c, Function::SetString, |i| {
            let vrs = slice(vr, n, "vr")?;
            let ptrs = slice(v, n, "value")?;
            // Copy now: the caller may free its strings after the call.
            let texts = ptrs.iter().map(|&p| text(p, "value")).collect::<Result<Vec<_>, _>>()?;
            i.set(Function::SetString, Type::String, vrs, &|k| Value::String(texts[k].clone()))
        })
    }
}

pub unsafe fn do_step<M: Model>(
    c: fmi2Component,
    t: fmi2Real,
    h: fmi2Real,
    _no_prior: fmi2Boolean,
) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe { with::<M>(c, Function::DoStep, |i| i.do_step(t, h)) }
}

pub unsafe fn get_fmu_state<M: Model>(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe {
        with::<M>(c, Function::GetFMUstate, |i| {
            if s.is_null() {
                return Err("FMUstate is NULL".into());
            }
            let into = (!(*s).is_null()).then(|| *s as usize);
            *s = i.save_state(into)? as fmi2FMUstate;
            Ok(fmi2OK)
        })
    }
}

pub unsafe fn set_fmu_state<M: Model>(c: fmi2Component, s: fmi2FMUstate) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe { with::<M>(c, Function::SetFMUstate, |i| i.restore_state(s as usize)) }
}

pub unsafe fn free_fmu_state<M: Model>(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe {
        with::<M>(c, Function::FreeFMUstate, |i| {
            if s.is_null() || (*s).is_null() {
                return Ok(fmi2OK); // freeing nothing is allowed
            }
            i.free_state(*s as usize)?;
            *s = std::ptr::null_mut();
            Ok(fmi2OK)
        })
    }
}

pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi2Component,
    s: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe {
        with::<M>(c, Function::SerializedFMUstateSize, |i| {
            if size.is_null() {
                return Err("size is NULL".into());
            }
            let guid = i.guid().to_string();
            let bytes = snapshot::encode(i.own_state(s as usize)?, MAGIC, &guid)?;
            *size = bytes.len();
            Ok(fmi2OK)
        })
    }
}

pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi2Component,
    s: fmi2FMUstate,
    out: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe {
        with::<M>(c, Function::SerializeFMUstate, |i| {
            let guid = i.guid().to_string();
            let bytes = snapshot::encode(i.own_state(s as usize)?, MAGIC, &guid)?;
            if size < bytes.len() {
                return Err(format!("buffer of {size} bytes is too small: the state needs {}", bytes.len()));
            }
            let out = slice_mut(out as *mut u8, bytes.len(), "serializedState")?;
            out.copy_from_slice(&bytes);
            Ok(fmi2OK)
        })
    }
}

pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: usize,
    s: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe {
        with::<M>(c, Function::DeSerializeFMUstate, |i| {
            if s.is_null() {
                return Err("FMUstate is NULL".into());
            }
            let data = slice(bytes as *const u8, size, "serializedState")?;
            let core = snapshot::decode::<M, crate::Phase>(data, MAGIC, i.guid())?;
            if !(*s).is_null() {
                *i.own_state(*s as usize)? = core;
            } else {
                *s = i.adopt_state(core) as fmi2FMUstate;
            }
            Ok(fmi2OK)
        })
    }
}

/// Functions this FMU declares it does not support (capability flags false): fmi2Error.
pub unsafe fn unsupported<M: Model>(c: fmi2Component, function: Function) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe { with::<M>(c, function, |_| Err("not supported by this FMU (see its capability flags)".into())) }
}

pub unsafe fn get_status<M: Model>(c: fmi2Component, k: fmi2StatusKind, _v: *mut fmi2Status) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe {
        with::<M>(c, Function::GetStatus, |i| {
            i.require(Function::GetStatus)?;
            Err(format!(
                "status kind {} is only defined for asynchronous steps, which this FMU does not do",
                k.0
            ))
        })
    }
}

pub unsafe fn get_real_status<M: Model>(c: fmi2Component, k: fmi2StatusKind, v: *mut fmi2Real) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe {
        with::<M>(c, Function::GetRealStatus, |i| {
            i.require(Function::GetRealStatus)?;
            if v.is_null() {
                return Err("value is NULL".into());
            }
            if k != fmi2LastSuccessfulTime {
                return Err(format!("status kind {} has no Real value (only fmi2LastSuccessfulTime)", k.0));
            }
            *v = i.core.time;
            Ok(fmi2OK)
        })
    }
}

pub unsafe fn get_integer_status<M: Model>(
    c: fmi2Component,
    k: fmi2StatusKind,
    _v: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe {
        with::<M>(c, Function::GetIntegerStatus, |i| {
            i.require(Function::GetIntegerStatus)?;
            Err(format!("status kind {} has no Integer value", k.0))
        })
    }
}

pub unsafe fn get_boolean_status<M: Model>(
    c: fmi2Component,
    k: fmi2StatusKind,
    v: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe {
        with::<M>(c, Function::GetBooleanStatus, |i| {
            i.require(Function::GetBooleanStatus)?;
            if v.is_null() {
                return Err("value is NULL".into());
            }
            if k != fmi2Terminated {
                return Err(format!("status kind {} has no Boolean value (only fmi2Terminated)", k.0));
            }
            // This FMU never asks to end a simulation early.
            *v = fmi2False;
            Ok(fmi2OK)
        })
    }
}

pub unsafe fn get_string_status<M: Model>(
    c: fmi2Component,
    k: fmi2StatusKind,
    _v: *mut fmi2String,
) -> fmi2Status {
    // SAFETY: the contract above (a live component of this M, arrays of the stated length).
    unsafe {
        with::<M>(c, Function::GetStringStatus, |i| {
            i.require(Function::GetStringStatus)?;
            Err(format!(
                "status kind {} has no String value (fmi2PendingStatus needs asynchronous steps)",
                k.0
            ))
        })
    }
}
