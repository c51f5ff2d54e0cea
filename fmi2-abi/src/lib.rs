//! The FMI 2.0 C ABI, declared by hand from the standard's headers
//! (`fmi2TypesPlatform.h`, `fmi2FunctionTypes.h`, FMI 2.0.4).
//!
//! Why not `fmi-sys`: it generates these with bindgen, which needs libclang at build time (absent
//! on a fresh machine), and with its `fmi2` feature it leaks an importer-side symbol into an
//! exporter. The ABI is frozen, so forty declarations are cheaper than a C toolchain dependency.
//! Both sides use these types: `fmi2-export` (the FMU side) and `master` (the importer side), and
//! the export macro assigns every exported function to its `*TYPE` alias, so a signature that
//! drifts from the standard fails to compile.
//!
//! Beside the ABI, the standard's rules that both sides apply ([`rules`]: legal attribute
//! combinations, start values, set permissions and the calling sequence) and the one [`Value`]
//! type.
#![allow(non_camel_case_types, non_upper_case_globals, non_snake_case)]
// The C declarations keep the headers' names and are documented there; `rules` warns.
#![allow(missing_docs)]
#![forbid(unsafe_code)]

use std::os::raw::{c_char, c_double, c_int, c_uint, c_void};

pub mod rules;
pub use fmi_types::{BaseType, Value};
pub use fmi_types::{Causality, Initial, Variability};
pub use rules::{Function, Phase, Phases, CS_FUNCTIONS};

pub type fmi2Component = *mut c_void;
pub type fmi2ComponentEnvironment = *mut c_void;
pub type fmi2FMUstate = *mut c_void;
pub type fmi2ValueReference = c_uint;
pub type fmi2Real = c_double;
pub type fmi2Integer = c_int;
pub type fmi2Boolean = c_int;
pub type fmi2Char = c_char;
pub type fmi2String = *const fmi2Char;
pub type fmi2Byte = c_char;

pub const fmi2True: fmi2Boolean = 1;
pub const fmi2False: fmi2Boolean = 0;

// The three C enums are declared as transparent `int` newtypes, not Rust enums: a foreign FMU
// or master may pass any int, and an out-of-range Rust enum is undefined behaviour.

/// `fmi2Status`. Ordered by severity (OK < Warning < Discard < Error < Fatal).
#[repr(transparent)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct fmi2Status(pub c_int);

pub const fmi2OK: fmi2Status = fmi2Status(0);
pub const fmi2Warning: fmi2Status = fmi2Status(1);
pub const fmi2Discard: fmi2Status = fmi2Status(2);
pub const fmi2Error: fmi2Status = fmi2Status(3);
pub const fmi2Fatal: fmi2Status = fmi2Status(4);
pub const fmi2Pending: fmi2Status = fmi2Status(5);

impl fmi2Status {
    pub const fmi2OK: Self = fmi2OK;
    pub const fmi2Warning: Self = fmi2Warning;
    pub const fmi2Discard: Self = fmi2Discard;
    pub const fmi2Error: Self = fmi2Error;
    pub const fmi2Fatal: Self = fmi2Fatal;
    pub const fmi2Pending: Self = fmi2Pending;

    /// The standard's name of the status, or `fmi2Status(n)` for a value outside the enum.
    pub fn name(self) -> String {
        match self.0 {
            0 => "fmi2OK".into(),
            1 => "fmi2Warning".into(),
            2 => "fmi2Discard".into(),
            3 => "fmi2Error".into(),
            4 => "fmi2Fatal".into(),
            5 => "fmi2Pending".into(),
            n => format!("fmi2Status({n})"),
        }
    }
}

/// `fmi2Type`.
#[repr(transparent)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct fmi2Type(pub c_int);

pub const fmi2ModelExchange: fmi2Type = fmi2Type(0);
pub const fmi2CoSimulation: fmi2Type = fmi2Type(1);

impl fmi2Type {
    pub const fmi2ModelExchange: Self = fmi2ModelExchange;
    pub const fmi2CoSimulation: Self = fmi2CoSimulation;
}

/// `fmi2StatusKind`.
#[repr(transparent)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct fmi2StatusKind(pub c_int);

pub const fmi2DoStepStatus: fmi2StatusKind = fmi2StatusKind(0);
pub const fmi2PendingStatus: fmi2StatusKind = fmi2StatusKind(1);
pub const fmi2LastSuccessfulTime: fmi2StatusKind = fmi2StatusKind(2);
pub const fmi2Terminated: fmi2StatusKind = fmi2StatusKind(3);

impl fmi2StatusKind {
    pub const fmi2DoStepStatus: Self = fmi2DoStepStatus;
    pub const fmi2PendingStatus: Self = fmi2PendingStatus;
    pub const fmi2LastSuccessfulTime: Self = fmi2LastSuccessfulTime;
    pub const fmi2Terminated: Self = fmi2Terminated;
}

/// The C-variadic logger: Rust may call it, but cannot define one on stable.
pub type fmi2CallbackLogger = Option<
    unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...),
>;
pub type fmi2CallbackAllocateMemory = Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>;
pub type fmi2CallbackFreeMemory = Option<unsafe extern "C" fn(*mut c_void)>;
pub type fmi2StepFinished = Option<unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status)>;

#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct fmi2CallbackFunctions {
    pub logger: fmi2CallbackLogger,
    pub allocateMemory: fmi2CallbackAllocateMemory,
    pub freeMemory: fmi2CallbackFreeMemory,
    pub stepFinished: fmi2StepFinished,
    pub componentEnvironment: fmi2ComponentEnvironment,
}

type C = fmi2Component;
type Vr = *const fmi2ValueReference;

// Common functions (fmi2FunctionTypes.h).
pub type fmi2GetTypesPlatformTYPE = unsafe extern "C" fn() -> *const c_char;
pub type fmi2GetVersionTYPE = unsafe extern "C" fn() -> *const c_char;
pub type fmi2SetDebugLoggingTYPE =
    unsafe extern "C" fn(C, fmi2Boolean, usize, *const fmi2String) -> fmi2Status;
pub type fmi2InstantiateTYPE = unsafe extern "C" fn(
    fmi2String,
    fmi2Type,
    fmi2String,
    fmi2String,
    *const fmi2CallbackFunctions,
    fmi2Boolean,
    fmi2Boolean,
) -> fmi2Component;
pub type fmi2FreeInstanceTYPE = unsafe extern "C" fn(C);
pub type fmi2SetupExperimentTYPE =
    unsafe extern "C" fn(C, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real) -> fmi2Status;
pub type fmi2EnterInitializationModeTYPE = unsafe extern "C" fn(C) -> fmi2Status;
pub type fmi2ExitInitializationModeTYPE = unsafe extern "C" fn(C) -> fmi2Status;
pub type fmi2TerminateTYPE = unsafe extern "C" fn(C) -> fmi2Status;
pub type fmi2ResetTYPE = unsafe extern "C" fn(C) -> fmi2Status;
pub type fmi2GetRealTYPE = unsafe extern "C" fn(C, Vr, usize, *mut fmi2Real) -> fmi2Status;
pub type fmi2GetIntegerTYPE = unsafe extern "C" fn(C, Vr, usize, *mut fmi2Integer) -> fmi2Status;
pub type fmi2GetBooleanTYPE = unsafe extern "C" fn(C, Vr, usize, *mut fmi2Boolean) -> fmi2Status;
pub type fmi2GetStringTYPE = unsafe extern "C" fn(C, Vr, usize, *mut fmi2String) -> fmi2Status;
pub type fmi2SetRealTYPE = unsafe extern "C" fn(C, Vr, usize, *const fmi2Real) -> fmi2Status;
pub type fmi2SetIntegerTYPE = unsafe extern "C" fn(C, Vr, usize, *const fmi2Integer) -> fmi2Status;
pub type fmi2SetBooleanTYPE = unsafe extern "C" fn(C, Vr, usize, *const fmi2Boolean) -> fmi2Status;
pub type fmi2SetStringTYPE = unsafe extern "C" fn(C, Vr, usize, *const fmi2String) -> fmi2Status;
pub type fmi2GetFMUstateTYPE = unsafe extern "C" fn(C, *mut fmi2FMUstate) -> fmi2Status;
pub type fmi2SetFMUstateTYPE = unsafe extern "C" fn(C, fmi2FMUstate) -> fmi2Status;
pub type fmi2FreeFMUstateTYPE = unsafe extern "C" fn(C, *mut fmi2FMUstate) -> fmi2Status;
pub type fmi2SerializedFMUstateSizeTYPE = unsafe extern "C" fn(C, fmi2FMUstate, *mut usize) -> fmi2Status;
pub type fmi2SerializeFMUstateTYPE =
    unsafe extern "C" fn(C, fmi2FMUstate, *mut fmi2Byte, usize) -> fmi2Status;
pub type fmi2DeSerializeFMUstateTYPE =
    unsafe extern "C" fn(C, *const fmi2Byte, usize, *mut fmi2FMUstate) -> fmi2Status;
pub type fmi2GetDirectionalDerivativeTYPE =
    unsafe extern "C" fn(C, Vr, usize, Vr, usize, *const fmi2Real, *mut fmi2Real) -> fmi2Status;

// Co-simulation functions.
pub type fmi2SetRealInputDerivativesTYPE =
    unsafe extern "C" fn(C, Vr, usize, *const fmi2Integer, *const fmi2Real) -> fmi2Status;
pub type fmi2GetRealOutputDerivativesTYPE =
    unsafe extern "C" fn(C, Vr, usize, *const fmi2Integer, *mut fmi2Real) -> fmi2Status;
pub type fmi2DoStepTYPE = unsafe extern "C" fn(C, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status;
pub type fmi2CancelStepTYPE = unsafe extern "C" fn(C) -> fmi2Status;
pub type fmi2GetStatusTYPE = unsafe extern "C" fn(C, fmi2StatusKind, *mut fmi2Status) -> fmi2Status;
pub type fmi2GetRealStatusTYPE = unsafe extern "C" fn(C, fmi2StatusKind, *mut fmi2Real) -> fmi2Status;
pub type fmi2GetIntegerStatusTYPE = unsafe extern "C" fn(C, fmi2StatusKind, *mut fmi2Integer) -> fmi2Status;
pub type fmi2GetBooleanStatusTYPE = unsafe extern "C" fn(C, fmi2StatusKind, *mut fmi2Boolean) -> fmi2Status;
pub type fmi2GetStringStatusTYPE = unsafe extern "C" fn(C, fmi2StatusKind, *mut fmi2String) -> fmi2Status;

/// `fmi2TypesPlatform` and `fmi2Version` as the standard's macros define them, as C strings
/// (what `fmi2GetTypesPlatform` and `fmi2GetVersion` return) and as text.
pub const TYPES_PLATFORM_C: &std::ffi::CStr = c"default";
pub const VERSION_C: &std::ffi::CStr = c"2.0";
pub const TYPES_PLATFORM: &str = c_text(TYPES_PLATFORM_C);
pub const VERSION: &str = c_text(VERSION_C);

const fn c_text(s: &'static std::ffi::CStr) -> &'static str {
    match s.to_str() {
        Ok(t) => t,
        Err(_) => panic!("not UTF-8"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::size_of;

    /// The header's sizes on the LP64 platforms FMI 2.0 binaries target (`linux64`).
    #[test]
    fn sizes_match_the_c_headers() {
        assert_eq!(size_of::<fmi2ValueReference>(), 4);
        assert_eq!(size_of::<fmi2Integer>(), 4);
        assert_eq!(size_of::<fmi2Boolean>(), 4);
        assert_eq!(size_of::<fmi2Real>(), 8);
        assert_eq!(size_of::<fmi2Status>(), 4);
        assert_eq!(size_of::<fmi2Type>(), 4);
        assert_eq!(size_of::<fmi2StatusKind>(), 4);
        // Five pointers, in the header's order.
        assert_eq!(size_of::<fmi2CallbackFunctions>(), 5 * size_of::<usize>());
        assert_eq!(std::mem::offset_of!(fmi2CallbackFunctions, componentEnvironment), 32);
        assert_eq!(fmi2Pending.0, 5);
        assert_eq!(fmi2Terminated.0, 3);
        assert!(fmi2Warning < fmi2Error);
    }

    #[test]
    fn the_function_list_has_no_duplicates() {
        let mut names = CS_FUNCTIONS.to_vec();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), 34);
    }
}
