//! FMI 2.0 co-simulation export: a Rust model becomes an FMU.
//!
//! A model implements `fmu_model::Model` (the version-neutral interface: its variable table,
//! initialization and `do_step`). [`export_fmu!`] then emits the 34 `fmi2*` functions of a
//! co-simulation FMU, each a thin `extern "C"` shim over the generic, safe `Instance` state
//! machine. The same table generates `modelDescription.xml` 2.0 ([`description`]), so the binary
//! and its XML cannot disagree, and [`pack`] gives the archive's contents.
//!
//! The split follows the Reference FMUs (`model.c` over one shared `fmi2Functions.c`): the model
//! knows nothing of the C ABI, this crate knows nothing of the model's physics, and `fmi3-export`
//! is the same glue for FMI 3.0 over the same model.

#![deny(clippy::undocumented_unsafe_blocks)]

pub mod description;
/// The C side, for [`export_fmu!`]'s expansion only: not an API.
#[doc(hidden)]
pub mod ffi;
mod instance;
mod logger;
pub mod pack;

pub use fmi2_abi as abi;
pub use fmu_model as model;
pub use instance::Phase;

/// What a serialized FMU state of this glue holds (`fmu_model::snapshot`): the model and the
/// FMI 2.0 calling-sequence state.
pub type Core<M> = fmu_model::Core<M, Phase>;

/// Emit the 34 `fmi2*` C functions of a co-simulation FMU for the model type `$model`.
///
/// Use it once, at the root of a `cdylib` crate. Each function is assigned to its typedef from
/// `fmi2-abi`, so a signature that differs from the standard does not compile.
#[macro_export]
macro_rules! export_fmu {
    ($model:ty) => {
        /// The C entry points: each is the FMI 2.0 function of its name, documented by the standard.
        #[allow(non_snake_case, missing_docs, clippy::missing_safety_doc)]
        pub mod fmi2_functions {
            use super::*;
            use $crate::abi::*;
            use $crate::ffi;
            use std::os::raw::c_char;
            type M = $model;

            macro_rules! typed {
                ($name:ident : $ty:ty) => {
                    const _: $ty = $name;
                };
            }

            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                ffi::types_platform()
            }
            typed!(fmi2GetTypesPlatform: fmi2GetTypesPlatformTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetVersion() -> *const c_char {
                ffi::version()
            }
            typed!(fmi2GetVersion: fmi2GetVersionTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: fmi2Component,
                on: fmi2Boolean,
                n: usize,
                cats: *const fmi2String,
            ) -> fmi2Status {
                ffi::set_debug_logging::<M>(c, on, n, cats)
            }
            typed!(fmi2SetDebugLogging: fmi2SetDebugLoggingTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: fmi2String,
                kind: fmi2Type,
                guid: fmi2String,
                resources: fmi2String,
                functions: *const fmi2CallbackFunctions,
                visible: fmi2Boolean,
                logging: fmi2Boolean,
            ) -> fmi2Component {
                ffi::instantiate::<M>(name, kind, guid, resources, functions, visible, logging, &GUID)
            }
            static GUID: $crate::model::token::OwnToken<M> = $crate::model::token::OwnToken::new();
            typed!(fmi2Instantiate: fmi2InstantiateTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
                ffi::free_instance::<M>(c)
            }
            typed!(fmi2FreeInstance: fmi2FreeInstanceTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: fmi2Component,
                tol_defined: fmi2Boolean,
                tol: fmi2Real,
                start: fmi2Real,
                stop_defined: fmi2Boolean,
                stop: fmi2Real,
            ) -> fmi2Status {
                ffi::setup_experiment::<M>(c, tol_defined, tol, start, stop_defined, stop)
            }
            typed!(fmi2SetupExperiment: fmi2SetupExperimentTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
                ffi::enter_initialization_mode::<M>(c)
            }
            typed!(fmi2EnterInitializationMode: fmi2EnterInitializationModeTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
                ffi::exit_initialization_mode::<M>(c)
            }
            typed!(fmi2ExitInitializationMode: fmi2ExitInitializationModeTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
                ffi::terminate::<M>(c)
            }
            typed!(fmi2Terminate: fmi2TerminateTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
                ffi::reset::<M>(c)
            }
            typed!(fmi2Reset: fmi2ResetTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                ffi::get_real::<M>(c, vr, n, v)
            }
            typed!(fmi2GetReal: fmi2GetRealTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Integer,
            ) -> fmi2Status {
                ffi::get_integer::<M>(c, vr, n, v)
            }
            typed!(fmi2GetInteger: fmi2GetIntegerTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Boolean,
            ) -> fmi2Status {
                ffi::get_boolean::<M>(c, vr, n, v)
            }
            typed!(fmi2GetBoolean: fmi2GetBooleanTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2String,
            ) -> fmi2Status {
                ffi::get_string::<M>(c, vr, n, v)
            }
            typed!(fmi2GetString: fmi2GetStringTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Real,
            ) -> fmi2Status {
                ffi::set_real::<M>(c, vr, n, v)
            }
            typed!(fmi2SetReal: fmi2SetRealTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Integer,
            ) -> fmi2Status {
                ffi::set_integer::<M>(c, vr, n, v)
            }
            typed!(fmi2SetInteger: fmi2SetIntegerTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Boolean,
            ) -> fmi2Status {
                ffi::set_boolean::<M>(c, vr, n, v)
            }
            typed!(fmi2SetBoolean: fmi2SetBooleanTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2String,
            ) -> fmi2Status {
                ffi::set_string::<M>(c, vr, n, v)
            }
            typed!(fmi2SetString: fmi2SetStringTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(
                c: fmi2Component,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                ffi::get_fmu_state::<M>(c, s)
            }
            typed!(fmi2GetFMUstate: fmi2GetFMUstateTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(
                c: fmi2Component,
                s: fmi2FMUstate,
            ) -> fmi2Status {
                ffi::set_fmu_state::<M>(c, s)
            }
            typed!(fmi2SetFMUstate: fmi2SetFMUstateTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(
                c: fmi2Component,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                ffi::free_fmu_state::<M>(c, s)
            }
            typed!(fmi2FreeFMUstate: fmi2FreeFMUstateTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: fmi2Component,
                s: fmi2FMUstate,
                size: *mut usize,
            ) -> fmi2Status {
                ffi::serialized_fmu_state_size::<M>(c, s, size)
            }
            typed!(fmi2SerializedFMUstateSize: fmi2SerializedFMUstateSizeTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: fmi2Component,
                s: fmi2FMUstate,
                bytes: *mut fmi2Byte,
                size: usize,
            ) -> fmi2Status {
                ffi::serialize_fmu_state::<M>(c, s, bytes, size)
            }
            typed!(fmi2SerializeFMUstate: fmi2SerializeFMUstateTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: fmi2Component,
                bytes: *const fmi2Byte,
                size: usize,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                ffi::deserialize_fmu_state::<M>(c, bytes, size, s)
            }
            typed!(fmi2DeSerializeFMUstate: fmi2DeSerializeFMUstateTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: fmi2Component,
                _u: *const fmi2ValueReference,
                _nu: usize,
                _k: *const fmi2ValueReference,
                _nk: usize,
                _dk: *const fmi2Real,
                _du: *mut fmi2Real,
            ) -> fmi2Status {
                ffi::unsupported::<M>(c, Function::GetDirectionalDerivative)
            }
            typed!(fmi2GetDirectionalDerivative: fmi2GetDirectionalDerivativeTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _n: usize,
                _order: *const fmi2Integer,
                _v: *const fmi2Real,
            ) -> fmi2Status {
                ffi::unsupported::<M>(c, Function::SetRealInputDerivatives)
            }
            typed!(fmi2SetRealInputDerivatives: fmi2SetRealInputDerivativesTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _n: usize,
                _order: *const fmi2Integer,
                _v: *mut fmi2Real,
            ) -> fmi2Status {
                ffi::unsupported::<M>(c, Function::GetRealOutputDerivatives)
            }
            typed!(fmi2GetRealOutputDerivatives: fmi2GetRealOutputDerivativesTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(
                c: fmi2Component,
                t: fmi2Real,
                h: fmi2Real,
                no_prior: fmi2Boolean,
            ) -> fmi2Status {
                ffi::do_step::<M>(c, t, h, no_prior)
            }
            typed!(fmi2DoStep: fmi2DoStepTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
                ffi::unsupported::<M>(c, Function::CancelStep)
            }
            typed!(fmi2CancelStep: fmi2CancelStepTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: fmi2Component,
                k: fmi2StatusKind,
                v: *mut fmi2Status,
            ) -> fmi2Status {
                ffi::get_status::<M>(c, k, v)
            }
            typed!(fmi2GetStatus: fmi2GetStatusTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: fmi2Component,
                k: fmi2StatusKind,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                ffi::get_real_status::<M>(c, k, v)
            }
            typed!(fmi2GetRealStatus: fmi2GetRealStatusTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: fmi2Component,
                k: fmi2StatusKind,
                v: *mut fmi2Integer,
            ) -> fmi2Status {
                ffi::get_integer_status::<M>(c, k, v)
            }
            typed!(fmi2GetIntegerStatus: fmi2GetIntegerStatusTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: fmi2Component,
                k: fmi2StatusKind,
                v: *mut fmi2Boolean,
            ) -> fmi2Status {
                ffi::get_boolean_status::<M>(c, k, v)
            }
            typed!(fmi2GetBooleanStatus: fmi2GetBooleanStatusTYPE);
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: fmi2Component,
                k: fmi2StatusKind,
                v: *mut fmi2String,
            ) -> fmi2Status {
                ffi::get_string_status::<M>(c, k, v)
            }
            typed!(fmi2GetStringStatus: fmi2GetStringStatusTYPE);
        }
    };
}
