//! FMI 3.0 co-simulation export: the same Rust model as the FMI 2.0 one becomes an FMI 3.0 FMU.
//!
//! A model implements `fmu_model::Model` (the version-neutral interface). [`export_fmu!`] emits
//! the 75 `fmi3*` functions of `fmi3FunctionTypes.h`, each a thin `extern "C"` shim over the
//! generic, safe `Instance` state machine; the same table generates `modelDescription.xml` 3.0
//! ([`description`]) and [`pack`] gives the archive's contents. The functions this FMU does not
//! offer (Model Exchange, Scheduled Execution, clocks, event mode, derivatives, configuration
//! mode) are exported too, since importers resolve every symbol of the header, and refuse with
//! `fmi3Error` and a log line naming the capability.
//!
//! The glue mirrors `fmi2-export`: one FMU crate may use both macros, and its one binary then
//! serves the FMI 2.0 and the FMI 3.0 archive (the symbol names do not overlap).
//!
//! Variables are scalars in both versions (`pin[2].force`, not an FMI 3.0 array), so the
//! connections of a study are the same whichever version it loads.

#![deny(clippy::undocumented_unsafe_blocks)]

pub mod description;
/// The C side, for [`export_fmu!`]'s expansion only: not an API.
#[doc(hidden)]
pub mod ffi;
mod instance;
mod logger;
pub mod pack;

pub use fmi3_abi as abi;
pub use fmu_model as model;
pub use instance::Phase;

/// What a serialized FMU state of this glue holds (`fmu_model::snapshot`, magic `FMI3RSST`):
/// the model and the FMI 3.0 calling-sequence state.
pub type Core<M> = fmu_model::Core<M, Phase>;

/// The FMI 3.0 name of a value type: Float64, Int32, Boolean, String.
pub fn spell(ty: fmu_model::Type) -> &'static str {
    match ty {
        fmu_model::Type::Real => "Float64",
        fmu_model::Type::Integer => "Int32",
        fmu_model::Type::Boolean => "Boolean",
        fmu_model::Type::String => "String",
    }
}

/// One exported function, assigned to its typedef from `fmi3-abi` so that a signature that
/// differs from the standard does not compile. For [`export_fmu!`] only.
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi3_fn {
    ($name:ident: $ty:ident ($($arg:ident: $t:ty),* $(,)?) -> $ret:ty $body:block) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name($($arg: $t),*) -> $ret $body
        const _: $ty = $name;
    };
    ($name:ident: $ty:ident ($($arg:ident: $t:ty),* $(,)?) $body:block) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name($($arg: $t),*) $body
        const _: $ty = $name;
    };
}

/// Emit the 75 `fmi3*` C functions of an FMI 3.0 co-simulation FMU for the model type `$model`.
///
/// Use it once, at the root of a `cdylib` crate (beside `fmi2_export::export_fmu!` if the crate
/// exports FMI 2.0 too).
#[macro_export]
macro_rules! export_fmu {
    ($model:ty) => {
        /// The C entry points: each is the FMI 3.0 function of its name, documented by the standard.
        #[allow(non_snake_case, missing_docs, clippy::missing_safety_doc, clippy::too_many_arguments)]
        pub mod fmi3_functions {
            use super::*;
            use $crate::abi::*;
            use $crate::ffi;
            use std::os::raw::c_char;
            type M = $model;
            static TOKEN: $crate::model::token::OwnToken<M> = $crate::model::token::OwnToken::new();

            $crate::__fmi3_fn!(fmi3GetVersion: fmi3GetVersionTYPE () -> *const c_char { ffi::version() });
            $crate::__fmi3_fn!(fmi3SetDebugLogging: fmi3SetDebugLoggingTYPE (c: fmi3Instance, on: fmi3Boolean, n: usize, cats: *const fmi3String) -> fmi3Status { ffi::set_debug_logging::<M>(c, on, n, cats) });
            $crate::__fmi3_fn!(fmi3InstantiateModelExchange: fmi3InstantiateModelExchangeTYPE (_name: fmi3String, _token: fmi3String, _resources: fmi3String, _visible: fmi3Boolean, _logging: fmi3Boolean, _env: fmi3InstanceEnvironment, _log: fmi3LogMessageCallback) -> fmi3Instance { std::ptr::null_mut() });
            $crate::__fmi3_fn!(fmi3InstantiateCoSimulation: fmi3InstantiateCoSimulationTYPE (name: fmi3String, token: fmi3String, _resources: fmi3String, _visible: fmi3Boolean, logging: fmi3Boolean, event_mode_used: fmi3Boolean, _early_return_allowed: fmi3Boolean, _required: *const fmi3ValueReference, n_required: usize, env: fmi3InstanceEnvironment, log: fmi3LogMessageCallback, _intermediate: fmi3IntermediateUpdateCallback) -> fmi3Instance { ffi::instantiate_co_simulation::<M>(ffi::Instantiation { name, token, logging, event_mode_used, n_required_intermediate: n_required, env, log }, &TOKEN) });
            $crate::__fmi3_fn!(fmi3InstantiateScheduledExecution: fmi3InstantiateScheduledExecutionTYPE (_name: fmi3String, _token: fmi3String, _resources: fmi3String, _visible: fmi3Boolean, _logging: fmi3Boolean, _env: fmi3InstanceEnvironment, _log: fmi3LogMessageCallback, _clock: fmi3ClockUpdateCallback, _lock: fmi3LockPreemptionCallback, _unlock: fmi3UnlockPreemptionCallback) -> fmi3Instance { std::ptr::null_mut() });
            $crate::__fmi3_fn!(fmi3FreeInstance: fmi3FreeInstanceTYPE (c: fmi3Instance) { ffi::free_instance::<M>(c) });
            $crate::__fmi3_fn!(fmi3EnterInitializationMode: fmi3EnterInitializationModeTYPE (c: fmi3Instance, tol_defined: fmi3Boolean, tol: fmi3Float64, start: fmi3Float64, stop_defined: fmi3Boolean, stop: fmi3Float64) -> fmi3Status { ffi::enter_initialization_mode::<M>(c, tol_defined, tol, start, stop_defined, stop) });
            $crate::__fmi3_fn!(fmi3ExitInitializationMode: fmi3ExitInitializationModeTYPE (c: fmi3Instance) -> fmi3Status { ffi::exit_initialization_mode::<M>(c) });
            $crate::__fmi3_fn!(fmi3EnterEventMode: fmi3EnterEventModeTYPE (c: fmi3Instance) -> fmi3Status { ffi::unsupported::<M>(c, Function::EnterEventMode) });
            $crate::__fmi3_fn!(fmi3Terminate: fmi3TerminateTYPE (c: fmi3Instance) -> fmi3Status { ffi::terminate::<M>(c) });
            $crate::__fmi3_fn!(fmi3Reset: fmi3ResetTYPE (c: fmi3Instance) -> fmi3Status { ffi::reset::<M>(c) });
            $crate::__fmi3_fn!(fmi3GetFloat32: fmi3GetFloat32TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *mut fmi3Float32, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::GetFloat32, "Float32", vr, n) });
            $crate::__fmi3_fn!(fmi3GetFloat64: fmi3GetFloat64TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, v: *mut fmi3Float64, nv: usize) -> fmi3Status { ffi::get_float64::<M>(c, vr, n, v, nv) });
            $crate::__fmi3_fn!(fmi3GetInt8: fmi3GetInt8TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *mut fmi3Int8, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::GetInt8, "Int8", vr, n) });
            $crate::__fmi3_fn!(fmi3GetUInt8: fmi3GetUInt8TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *mut fmi3UInt8, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::GetUInt8, "UInt8", vr, n) });
            $crate::__fmi3_fn!(fmi3GetInt16: fmi3GetInt16TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *mut fmi3Int16, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::GetInt16, "Int16", vr, n) });
            $crate::__fmi3_fn!(fmi3GetUInt16: fmi3GetUInt16TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *mut fmi3UInt16, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::GetUInt16, "UInt16", vr, n) });
            $crate::__fmi3_fn!(fmi3GetInt32: fmi3GetInt32TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, v: *mut fmi3Int32, nv: usize) -> fmi3Status { ffi::get_int32::<M>(c, vr, n, v, nv) });
            $crate::__fmi3_fn!(fmi3GetUInt32: fmi3GetUInt32TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *mut fmi3UInt32, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::GetUInt32, "UInt32", vr, n) });
            $crate::__fmi3_fn!(fmi3GetInt64: fmi3GetInt64TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *mut fmi3Int64, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::GetInt64, "Int64", vr, n) });
            $crate::__fmi3_fn!(fmi3GetUInt64: fmi3GetUInt64TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *mut fmi3UInt64, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::GetUInt64, "UInt64", vr, n) });
            $crate::__fmi3_fn!(fmi3GetBoolean: fmi3GetBooleanTYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, v: *mut fmi3Boolean, nv: usize) -> fmi3Status { ffi::get_boolean::<M>(c, vr, n, v, nv) });
            $crate::__fmi3_fn!(fmi3GetString: fmi3GetStringTYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, v: *mut fmi3String, nv: usize) -> fmi3Status { ffi::get_string::<M>(c, vr, n, v, nv) });
            $crate::__fmi3_fn!(fmi3GetBinary: fmi3GetBinaryTYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _sizes: *mut usize, _v: *mut fmi3Binary, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::GetBinary, "Binary", vr, n) });
            $crate::__fmi3_fn!(fmi3GetClock: fmi3GetClockTYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *mut fmi3Clock) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::GetClock, "Clock", vr, n) });
            $crate::__fmi3_fn!(fmi3SetFloat32: fmi3SetFloat32TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *const fmi3Float32, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::SetFloat32, "Float32", vr, n) });
            $crate::__fmi3_fn!(fmi3SetFloat64: fmi3SetFloat64TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, v: *const fmi3Float64, nv: usize) -> fmi3Status { ffi::set_float64::<M>(c, vr, n, v, nv) });
            $crate::__fmi3_fn!(fmi3SetInt8: fmi3SetInt8TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *const fmi3Int8, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::SetInt8, "Int8", vr, n) });
            $crate::__fmi3_fn!(fmi3SetUInt8: fmi3SetUInt8TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *const fmi3UInt8, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::SetUInt8, "UInt8", vr, n) });
            $crate::__fmi3_fn!(fmi3SetInt16: fmi3SetInt16TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *const fmi3Int16, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::SetInt16, "Int16", vr, n) });
            $crate::__fmi3_fn!(fmi3SetUInt16: fmi3SetUInt16TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *const fmi3UInt16, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::SetUInt16, "UInt16", vr, n) });
            $crate::__fmi3_fn!(fmi3SetInt32: fmi3SetInt32TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, v: *const fmi3Int32, nv: usize) -> fmi3Status { ffi::set_int32::<M>(c, vr, n, v, nv) });
            $crate::__fmi3_fn!(fmi3SetUInt32: fmi3SetUInt32TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *const fmi3UInt32, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::SetUInt32, "UInt32", vr, n) });
            $crate::__fmi3_fn!(fmi3SetInt64: fmi3SetInt64TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *const fmi3Int64, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::SetInt64, "Int64", vr, n) });
            $crate::__fmi3_fn!(fmi3SetUInt64: fmi3SetUInt64TYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *const fmi3UInt64, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::SetUInt64, "UInt64", vr, n) });
            $crate::__fmi3_fn!(fmi3SetBoolean: fmi3SetBooleanTYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, v: *const fmi3Boolean, nv: usize) -> fmi3Status { ffi::set_boolean::<M>(c, vr, n, v, nv) });
            $crate::__fmi3_fn!(fmi3SetString: fmi3SetStringTYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, v: *const fmi3String, nv: usize) -> fmi3Status { ffi::set_string::<M>(c, vr, n, v, nv) });
            $crate::__fmi3_fn!(fmi3SetBinary: fmi3SetBinaryTYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _sizes: *const usize, _v: *const fmi3Binary, _nv: usize) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::SetBinary, "Binary", vr, n) });
            $crate::__fmi3_fn!(fmi3SetClock: fmi3SetClockTYPE (c: fmi3Instance, vr: *const fmi3ValueReference, n: usize, _v: *const fmi3Clock) -> fmi3Status { ffi::no_variables_of::<M>(c, Function::SetClock, "Clock", vr, n) });
            $crate::__fmi3_fn!(fmi3GetNumberOfVariableDependencies: fmi3GetNumberOfVariableDependenciesTYPE (c: fmi3Instance, _vr: fmi3ValueReference, _n: *mut usize) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetNumberOfVariableDependencies) });
            $crate::__fmi3_fn!(fmi3GetVariableDependencies: fmi3GetVariableDependenciesTYPE (c: fmi3Instance, _dependent: fmi3ValueReference, _ei: *mut usize, _independents: *mut fmi3ValueReference, _eii: *mut usize, _kinds: *mut fmi3DependencyKind, _n: usize) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetVariableDependencies) });
            $crate::__fmi3_fn!(fmi3GetFMUState: fmi3GetFMUStateTYPE (c: fmi3Instance, s: *mut fmi3FMUState) -> fmi3Status { ffi::get_fmu_state::<M>(c, s) });
            $crate::__fmi3_fn!(fmi3SetFMUState: fmi3SetFMUStateTYPE (c: fmi3Instance, s: fmi3FMUState) -> fmi3Status { ffi::set_fmu_state::<M>(c, s) });
            $crate::__fmi3_fn!(fmi3FreeFMUState: fmi3FreeFMUStateTYPE (c: fmi3Instance, s: *mut fmi3FMUState) -> fmi3Status { ffi::free_fmu_state::<M>(c, s) });
            $crate::__fmi3_fn!(fmi3SerializedFMUStateSize: fmi3SerializedFMUStateSizeTYPE (c: fmi3Instance, s: fmi3FMUState, size: *mut usize) -> fmi3Status { ffi::serialized_fmu_state_size::<M>(c, s, size) });
            $crate::__fmi3_fn!(fmi3SerializeFMUState: fmi3SerializeFMUStateTYPE (c: fmi3Instance, s: fmi3FMUState, bytes: *mut fmi3Byte, size: usize) -> fmi3Status { ffi::serialize_fmu_state::<M>(c, s, bytes, size) });
            $crate::__fmi3_fn!(fmi3DeserializeFMUState: fmi3DeserializeFMUStateTYPE (c: fmi3Instance, bytes: *const fmi3Byte, size: usize, s: *mut fmi3FMUState) -> fmi3Status { ffi::deserialize_fmu_state::<M>(c, bytes, size, s) });
            $crate::__fmi3_fn!(fmi3GetDirectionalDerivative: fmi3GetDirectionalDerivativeTYPE (c: fmi3Instance, _u: *const fmi3ValueReference, _nu: usize, _k: *const fmi3ValueReference, _nk: usize, _seed: *const fmi3Float64, _ns: usize, _sens: *mut fmi3Float64, _nsens: usize) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetDirectionalDerivative) });
            $crate::__fmi3_fn!(fmi3GetAdjointDerivative: fmi3GetAdjointDerivativeTYPE (c: fmi3Instance, _u: *const fmi3ValueReference, _nu: usize, _k: *const fmi3ValueReference, _nk: usize, _seed: *const fmi3Float64, _ns: usize, _sens: *mut fmi3Float64, _nsens: usize) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetAdjointDerivative) });
            $crate::__fmi3_fn!(fmi3EnterConfigurationMode: fmi3EnterConfigurationModeTYPE (c: fmi3Instance) -> fmi3Status { ffi::unsupported::<M>(c, Function::EnterConfigurationMode) });
            $crate::__fmi3_fn!(fmi3ExitConfigurationMode: fmi3ExitConfigurationModeTYPE (c: fmi3Instance) -> fmi3Status { ffi::unsupported::<M>(c, Function::ExitConfigurationMode) });
            $crate::__fmi3_fn!(fmi3GetIntervalDecimal: fmi3GetIntervalDecimalTYPE (c: fmi3Instance, _vr: *const fmi3ValueReference, _n: usize, _i: *mut fmi3Float64, _q: *mut fmi3IntervalQualifier) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetIntervalDecimal) });
            $crate::__fmi3_fn!(fmi3GetIntervalFraction: fmi3GetIntervalFractionTYPE (c: fmi3Instance, _vr: *const fmi3ValueReference, _n: usize, _counters: *mut fmi3UInt64, _r: *mut fmi3UInt64, _q: *mut fmi3IntervalQualifier) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetIntervalFraction) });
            $crate::__fmi3_fn!(fmi3GetShiftDecimal: fmi3GetShiftDecimalTYPE (c: fmi3Instance, _vr: *const fmi3ValueReference, _n: usize, _s: *mut fmi3Float64) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetShiftDecimal) });
            $crate::__fmi3_fn!(fmi3GetShiftFraction: fmi3GetShiftFractionTYPE (c: fmi3Instance, _vr: *const fmi3ValueReference, _n: usize, _counters: *mut fmi3UInt64, _r: *mut fmi3UInt64) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetShiftFraction) });
            $crate::__fmi3_fn!(fmi3SetIntervalDecimal: fmi3SetIntervalDecimalTYPE (c: fmi3Instance, _vr: *const fmi3ValueReference, _n: usize, _i: *const fmi3Float64) -> fmi3Status { ffi::unsupported::<M>(c, Function::SetIntervalDecimal) });
            $crate::__fmi3_fn!(fmi3SetIntervalFraction: fmi3SetIntervalFractionTYPE (c: fmi3Instance, _vr: *const fmi3ValueReference, _n: usize, _counters: *const fmi3UInt64, _r: *const fmi3UInt64) -> fmi3Status { ffi::unsupported::<M>(c, Function::SetIntervalFraction) });
            $crate::__fmi3_fn!(fmi3SetShiftDecimal: fmi3SetShiftDecimalTYPE (c: fmi3Instance, _vr: *const fmi3ValueReference, _n: usize, _s: *const fmi3Float64) -> fmi3Status { ffi::unsupported::<M>(c, Function::SetShiftDecimal) });
            $crate::__fmi3_fn!(fmi3SetShiftFraction: fmi3SetShiftFractionTYPE (c: fmi3Instance, _vr: *const fmi3ValueReference, _n: usize, _counters: *const fmi3UInt64, _r: *const fmi3UInt64) -> fmi3Status { ffi::unsupported::<M>(c, Function::SetShiftFraction) });
            $crate::__fmi3_fn!(fmi3EvaluateDiscreteStates: fmi3EvaluateDiscreteStatesTYPE (c: fmi3Instance) -> fmi3Status { ffi::unsupported::<M>(c, Function::EvaluateDiscreteStates) });
            $crate::__fmi3_fn!(fmi3UpdateDiscreteStates: fmi3UpdateDiscreteStatesTYPE (c: fmi3Instance, _a: *mut fmi3Boolean, _b: *mut fmi3Boolean, _c3: *mut fmi3Boolean, _d: *mut fmi3Boolean, _e: *mut fmi3Boolean, _t: *mut fmi3Float64) -> fmi3Status { ffi::unsupported::<M>(c, Function::UpdateDiscreteStates) });
            $crate::__fmi3_fn!(fmi3EnterContinuousTimeMode: fmi3EnterContinuousTimeModeTYPE (c: fmi3Instance) -> fmi3Status { ffi::unsupported::<M>(c, Function::EnterContinuousTimeMode) });
            $crate::__fmi3_fn!(fmi3CompletedIntegratorStep: fmi3CompletedIntegratorStepTYPE (c: fmi3Instance, _no_prior: fmi3Boolean, _a: *mut fmi3Boolean, _b: *mut fmi3Boolean) -> fmi3Status { ffi::unsupported::<M>(c, Function::CompletedIntegratorStep) });
            $crate::__fmi3_fn!(fmi3SetTime: fmi3SetTimeTYPE (c: fmi3Instance, _t: fmi3Float64) -> fmi3Status { ffi::unsupported::<M>(c, Function::SetTime) });
            $crate::__fmi3_fn!(fmi3SetContinuousStates: fmi3SetContinuousStatesTYPE (c: fmi3Instance, _x: *const fmi3Float64, _n: usize) -> fmi3Status { ffi::unsupported::<M>(c, Function::SetContinuousStates) });
            $crate::__fmi3_fn!(fmi3GetContinuousStateDerivatives: fmi3GetContinuousStateDerivativesTYPE (c: fmi3Instance, _x: *mut fmi3Float64, _n: usize) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetContinuousStateDerivatives) });
            $crate::__fmi3_fn!(fmi3GetEventIndicators: fmi3GetEventIndicatorsTYPE (c: fmi3Instance, _x: *mut fmi3Float64, _n: usize) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetEventIndicators) });
            $crate::__fmi3_fn!(fmi3GetContinuousStates: fmi3GetContinuousStatesTYPE (c: fmi3Instance, _x: *mut fmi3Float64, _n: usize) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetContinuousStates) });
            $crate::__fmi3_fn!(fmi3GetNominalsOfContinuousStates: fmi3GetNominalsOfContinuousStatesTYPE (c: fmi3Instance, _x: *mut fmi3Float64, _n: usize) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetNominalsOfContinuousStates) });
            $crate::__fmi3_fn!(fmi3GetNumberOfEventIndicators: fmi3GetNumberOfEventIndicatorsTYPE (c: fmi3Instance, _n: *mut usize) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetNumberOfEventIndicators) });
            $crate::__fmi3_fn!(fmi3GetNumberOfContinuousStates: fmi3GetNumberOfContinuousStatesTYPE (c: fmi3Instance, _n: *mut usize) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetNumberOfContinuousStates) });
            $crate::__fmi3_fn!(fmi3EnterStepMode: fmi3EnterStepModeTYPE (c: fmi3Instance) -> fmi3Status { ffi::unsupported::<M>(c, Function::EnterStepMode) });
            $crate::__fmi3_fn!(fmi3GetOutputDerivatives: fmi3GetOutputDerivativesTYPE (c: fmi3Instance, _vr: *const fmi3ValueReference, _n: usize, _orders: *const fmi3Int32, _v: *mut fmi3Float64, _nv: usize) -> fmi3Status { ffi::unsupported::<M>(c, Function::GetOutputDerivatives) });
            $crate::__fmi3_fn!(fmi3DoStep: fmi3DoStepTYPE (c: fmi3Instance, t: fmi3Float64, h: fmi3Float64, _no_prior: fmi3Boolean, event_handling_needed: *mut fmi3Boolean, terminate_simulation: *mut fmi3Boolean, early_return: *mut fmi3Boolean, last_successful_time: *mut fmi3Float64) -> fmi3Status { ffi::do_step::<M>(c, t, h, ffi::StepOutputs { event_handling_needed, terminate_simulation, early_return, last_successful_time }) });
            $crate::__fmi3_fn!(fmi3ActivateModelPartition: fmi3ActivateModelPartitionTYPE (c: fmi3Instance, _clock: fmi3ValueReference, _t: fmi3Float64) -> fmi3Status { ffi::unsupported::<M>(c, Function::ActivateModelPartition) });
        }
    };
}
