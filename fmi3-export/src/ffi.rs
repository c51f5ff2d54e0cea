//! The C side: argument checks and conversions, then a call into the instance (`Instance`).
//!
//! Every function catches panics (nothing unwinds across the ABI), refuses null pointers, and
//! turns an `Err` into `fmi3Error` with a log line that names the function.
//!
//! # Safety
//!
//! One contract for every function here, the FMI 3.0 standard's: an instance is a pointer
//! returned by `instantiate_co_simulation` for the same `M` and not yet freed, and each non-null
//! array holds the number of elements the call says. NULL pointers are checked, not assumed
//! away. Every `unsafe` block below relies on that contract and nothing else unless its comment
//! says so.
#![allow(clippy::missing_safety_doc)]

use crate::abi::*;
use crate::instance::Instance;
use crate::logger::Logger;
use fmu_model::c_args::{panic_text, slice, slice_mut, text};
use fmu_model::snapshot::{self, MAGIC3};
use fmu_model::token::OwnToken;
use fmu_model::{Access, Model, Type};
use std::panic::{catch_unwind, AssertUnwindSafe};

pub fn version() -> *const std::os::raw::c_char {
    VERSION_C.as_ptr()
}

/// Run `f` on the instance behind `c`: the one place that dereferences an instance pointer.
/// Inlined into each function, as in fmi2-export: the per-step calls pay no extra call.
#[inline(always)]
unsafe fn with<M: Model>(
    c: fmi3Instance,
    function: Function,
    f: impl FnOnce(&mut Instance<M>) -> Result<(), String>,
) -> fmi3Status {
    if c.is_null() {
        return fmi3Error;
    }
    // SAFETY: c was returned by instantiate_co_simulation::<M> and not yet freed (the contract).
    let inst = unsafe { &mut *(c as *mut Instance<M>) };
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(Ok(())) => fmi3OK,
        Ok(Err(msg)) => refused(inst, function, &msg),
        Err(p) => {
            inst.core.phase = Phase::Error;
            refused(inst, function, &format!("internal error: {}", panic_text(&*p)))
        }
    }
}

#[cold]
#[inline(never)]
fn refused<M: Model>(inst: &Instance<M>, function: Function, msg: &str) -> fmi3Status {
    inst.logger.error(&format!("{}: {msg}", function.name()));
    fmi3Error
}

/// The arguments of `fmi3InstantiateCoSimulation`, in its order.
pub struct Instantiation {
    pub name: fmi3String,
    pub token: fmi3String,
    pub logging: fmi3Boolean,
    pub event_mode_used: fmi3Boolean,
    pub n_required_intermediate: usize,
    pub env: fmi3InstanceEnvironment,
    pub log: fmi3LogMessageCallback,
}

pub unsafe fn instantiate_co_simulation<M: Model>(args: Instantiation, own: &OwnToken<M>) -> fmi3Instance {
    let made = catch_unwind(AssertUnwindSafe(|| -> Result<Box<Instance<M>>, String> {
        let logger = Logger::new(args.log, args.env, args.logging != 0);
        let refuse = |msg: String| {
            logger.error(&format!("fmi3InstantiateCoSimulation: {msg}"));
            Err(msg)
        };
        // SAFETY: a non-null instanceName is a C string (the contract above).
        let name = unsafe { text(args.name, "instanceName") }.unwrap_or_default();
        if name.is_empty() {
            return refuse("instanceName is NULL or empty".into());
        }
        if args.event_mode_used != 0 {
            return refuse(
                "eventModeUsed is true, but this FMU has no Event Mode (hasEventMode is false)".into(),
            );
        }
        if args.n_required_intermediate > 0 {
            return refuse(format!(
                "{} requiredIntermediateVariables, but this FMU provides no intermediate updates (providesIntermediateUpdate is false)",
                args.n_required_intermediate
            ));
        }
        // SAFETY: as for instanceName.
        let token = match unsafe { text(args.token, "instantiationToken") } {
            Ok(g) => g,
            Err(e) => return refuse(e),
        };
        let own = match own.get(crate::description::token::<M>) {
            Ok(own) => own,
            Err(e) => return refuse(e),
        };
        match Instance::<M>::new(&token, own, logger) {
            Ok(i) => Ok(Box::new(i)),
            Err(e) => refuse(e),
        }
    }));
    match made {
        Ok(Ok(b)) => Box::into_raw(b) as fmi3Instance,
        _ => std::ptr::null_mut(),
    }
}

pub unsafe fn free_instance<M: Model>(c: fmi3Instance) {
    if c.is_null() {
        return;
    }
    // SAFETY: c came from Box::into_raw in instantiate and is freed once (the contract).
    let _ = catch_unwind(AssertUnwindSafe(|| drop(unsafe { Box::from_raw(c as *mut Instance<M>) })));
}

pub unsafe fn set_debug_logging<M: Model>(
    c: fmi3Instance,
    on: fmi3Boolean,
    n: usize,
    cats: *const fmi3String,
) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe {
        with::<M>(c, Function::SetDebugLogging, |i| {
            let cats = slice(cats, n, "categories")?;
            let names = cats.iter().map(|&p| text(p, "category")).collect::<Result<Vec<_>, _>>()?;
            i.set_debug_logging(on != 0, &names)
        })
    }
}

pub unsafe fn enter_initialization_mode<M: Model>(
    c: fmi3Instance,
    tol_defined: fmi3Boolean,
    tol: fmi3Float64,
    start: fmi3Float64,
    stop_defined: fmi3Boolean,
    stop: fmi3Float64,
) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe {
        with::<M>(c, Function::EnterInitializationMode, |i| {
            i.enter_initialization_mode(
                (tol_defined != 0).then_some(tol),
                start,
                (stop_defined != 0).then_some(stop),
            )
        })
    }
}

pub unsafe fn exit_initialization_mode<M: Model>(c: fmi3Instance) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe { with::<M>(c, Function::ExitInitializationMode, |i| i.exit_initialization_mode()) }
}

pub unsafe fn terminate<M: Model>(c: fmi3Instance) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe { with::<M>(c, Function::Terminate, |i| i.terminate()) }
}

pub unsafe fn reset<M: Model>(c: fmi3Instance) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe {
        with::<M>(c, Function::Reset, |i| {
            i.reset();
            Ok(())
        })
    }
}

pub unsafe fn get_float64<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n: usize,
    v: *mut fmi3Float64,
    nv: usize,
) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe {
        with::<M>(c, Function::GetFloat64, |i| {
            let vrs = slice(vr, n, "valueReferences")?;
            let out = slice_mut(v, n.min(nv), "values")?;
            i.get_float64(vrs, out, nv)
        })
    }
}

macro_rules! getter {
    ($fn:ident, $function:ident, $ty:ident, $c:ty, $conv:expr) => {
        pub unsafe fn $fn<M: Model>(
            c: fmi3Instance,
            vr: *const fmi3ValueReference,
            n: usize,
            v: *mut $c,
            nv: usize,
        ) -> fmi3Status {
            // SAFETY: the contract above.
            unsafe {
                with::<M>(c, Function::$function, |i| {
                    let vrs = slice(vr, n, "valueReferences")?;
                    let out = slice_mut(v, n.min(nv), "values")?;
                    i.get_scalars(Function::$function, Type::$ty, vrs, out, nv, |a, m| match a {
                        Access::$ty(g, _) => Some($conv(g(m))),
                        _ => None,
                    })
                })
            }
        }
    };
}

getter!(get_int32, GetInt32, Integer, fmi3Int32, |x| x);
getter!(get_boolean, GetBoolean, Boolean, fmi3Boolean, |x: bool| x as fmi3Boolean);

pub unsafe fn get_string<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n: usize,
    v: *mut fmi3String,
    nv: usize,
) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe {
        with::<M>(c, Function::GetString, |i| {
            let vrs = slice(vr, n, "valueReferences")?;
            let out = slice_mut(v, n.min(nv), "values")?;
            let texts = i.get_strings(vrs, nv)?;
            for (o, p) in out.iter_mut().zip(i.hold_strings(texts)) {
                *o = p;
            }
            Ok(())
        })
    }
}

macro_rules! setter {
    ($fn:ident, $function:ident, $ty:ident, $c:ty, $write:ident, $conv:expr) => {
        pub unsafe fn $fn<M: Model>(
            c: fmi3Instance,
            vr: *const fmi3ValueReference,
            n: usize,
            v: *const $c,
            nv: usize,
        ) -> fmi3Status {
            // SAFETY: the contract above.
            unsafe {
                with::<M>(c, Function::$function, |i| {
                    let vrs = slice(vr, n, "valueReferences")?;
                    let vals = slice(v, n.min(nv), "values")?;
                    i.set_scalars(Function::$function, Type::$ty, vrs, vals, nv, |var, m, x| {
                        var.$write(m, $conv(x))
                    })
                })
            }
        }
    };
}

setter!(set_float64, SetFloat64, Real, fmi3Float64, set_real_value, |x| x);
setter!(set_int32, SetInt32, Integer, fmi3Int32, set_integer_value, |x| x);
// Any nonzero byte is true (a Rust bool could not hold what a C caller may pass).
setter!(set_boolean, SetBoolean, Boolean, fmi3Boolean, set_boolean_value, |x: fmi3Boolean| x != 0);

pub unsafe fn set_string<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n: usize,
    v: *const fmi3String,
    nv: usize,
) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe {
        with::<M>(c, Function::SetString, |i| {
            let vrs = slice(vr, n, "valueReferences")?;
            let ptrs = slice(v, n.min(nv), "values")?;
            // Copy now: the caller may free its strings after the call.
            let texts = ptrs.iter().map(|&p| text(p, "value")).collect::<Result<Vec<_>, _>>()?;
            i.set_strings(vrs, texts, nv)
        })
    }
}

/// A get or set of a type this FMU has no variable of (Float32, the other integers, Binary,
/// Clock): allowed in the states its function is, and fine for no references; any reference
/// is refused by name of the type.
pub unsafe fn no_variables_of<M: Model>(
    c: fmi3Instance,
    function: Function,
    ty: &str,
    vr: *const fmi3ValueReference,
    n: usize,
) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe {
        with::<M>(c, function, |i| {
            i.require(function)?;
            match slice(vr, n, "valueReferences")?.first() {
                None => Ok(()),
                Some(vr) => Err(format!("value reference {vr}: this FMU has no {ty} variables")),
            }
        })
    }
}

/// The outputs of `fmi3DoStep`: all four pointers must be valid (the standard gives no NULL).
pub struct StepOutputs {
    pub event_handling_needed: *mut fmi3Boolean,
    pub terminate_simulation: *mut fmi3Boolean,
    pub early_return: *mut fmi3Boolean,
    pub last_successful_time: *mut fmi3Float64,
}

pub unsafe fn do_step<M: Model>(
    c: fmi3Instance,
    t: fmi3Float64,
    h: fmi3Float64,
    out: StepOutputs,
) -> fmi3Status {
    // SAFETY: the contract above; the four output pointers are checked for NULL before use.
    unsafe {
        with::<M>(c, Function::DoStep, |i| {
            let flags = [out.event_handling_needed, out.terminate_simulation, out.early_return];
            if flags.iter().any(|p| p.is_null()) || out.last_successful_time.is_null() {
                return Err("an output argument (eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime) is NULL".into());
            }
            let result = i.do_step(t, h);
            // This FMU has no events, never ends the simulation and never returns early: it is
            // at t + h after a step, still at t after a failed one.
            for p in flags {
                *p = fmi3False;
            }
            *out.last_successful_time = i.core.time;
            result
        })
    }
}

pub unsafe fn get_fmu_state<M: Model>(c: fmi3Instance, s: *mut fmi3FMUState) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe {
        with::<M>(c, Function::GetFMUState, |i| {
            if s.is_null() {
                return Err("FMUState is NULL".into());
            }
            let into = (!(*s).is_null()).then(|| *s as usize);
            *s = i.save_state(into)? as fmi3FMUState;
            Ok(())
        })
    }
}

pub unsafe fn set_fmu_state<M: Model>(c: fmi3Instance, s: fmi3FMUState) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe { with::<M>(c, Function::SetFMUState, |i| i.restore_state(s as usize)) }
}

pub unsafe fn free_fmu_state<M: Model>(c: fmi3Instance, s: *mut fmi3FMUState) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe {
        with::<M>(c, Function::FreeFMUState, |i| {
            if s.is_null() || (*s).is_null() {
                return Ok(()); // freeing nothing is allowed
            }
            i.free_state(*s as usize)?;
            *s = std::ptr::null_mut();
            Ok(())
        })
    }
}

fn encoded<M: Model>(i: &mut Instance<M>, s: fmi3FMUState) -> Result<Vec<u8>, String> {
    let token = i.token().to_string();
    snapshot::encode(i.own_state(s as usize)?, MAGIC3, &token)
}

pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi3Instance,
    s: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe {
        with::<M>(c, Function::SerializedFMUStateSize, |i| {
            if size.is_null() {
                return Err("size is NULL".into());
            }
            *size = encoded(i, s)?.len();
            Ok(())
        })
    }
}

pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi3Instance,
    s: fmi3FMUState,
    out: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe {
        with::<M>(c, Function::SerializeFMUState, |i| {
            let bytes = encoded(i, s)?;
            if size < bytes.len() {
                return Err(format!("buffer of {size} bytes is too small: the state needs {}", bytes.len()));
            }
            slice_mut(out, bytes.len(), "serializedState")?.copy_from_slice(&bytes);
            Ok(())
        })
    }
}

pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi3Instance,
    bytes: *const fmi3Byte,
    size: usize,
    s: *mut fmi3FMUState,
) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe {
        with::<M>(c, Function::DeserializeFMUState, |i| {
            if s.is_null() {
                return Err("FMUState is NULL".into());
            }
            let data = slice(bytes, size, "serializedState")?;
            let core = snapshot::decode::<M, Phase>(data, MAGIC3, i.token())?;
            // A state this FMU can be in: it has no Event Mode and no structural parameters, so
            // a blob in those modes is forged.
            if matches!(core.phase, Phase::EventMode | Phase::ConfigurationMode | Phase::ReconfigurationMode)
            {
                return Err(format!(
                    "serialized FMU state refused: it is in {:?}, a state this FMU never enters (hasEventMode false, no structural parameters)",
                    core.phase
                ));
            }
            if !(*s).is_null() {
                *i.own_state(*s as usize)? = core;
            } else {
                *s = i.adopt_state(core) as fmi3FMUState;
            }
            Ok(())
        })
    }
}

/// A function this FMU does not support: refused in every state, with why (the capability
/// flag or the interface type that would offer it).
pub unsafe fn unsupported<M: Model>(c: fmi3Instance, function: Function) -> fmi3Status {
    // SAFETY: the contract above.
    unsafe {
        with::<M>(c, function, |i| {
            if function.allowed() == Phases::NONE {
                return Err("not a co-simulation function: this FMU is co-simulation only".into());
            }
            i.require(function)?;
            Err(format!("not supported by this FMU: {}", unsupported_because(function)))
        })
    }
}

fn unsupported_because(function: Function) -> &'static str {
    use Function::*;
    match function {
        GetNumberOfVariableDependencies | GetVariableDependencies => {
            "providesPerElementDependencies is false"
        }
        GetDirectionalDerivative | GetAdjointDerivative => {
            "providesDirectionalDerivatives and providesAdjointDerivatives are false"
        }
        EnterConfigurationMode | ExitConfigurationMode => "it has no structural parameters",
        GetOutputDerivatives => "maxOutputDerivativeOrder is 0",
        EnterEventMode | EnterStepMode | EvaluateDiscreteStates | UpdateDiscreteStates => {
            "hasEventMode is false"
        }
        _ => "it has no clocks",
    }
}
