//! The FMI 3.0 C ABI, declared by hand from the standard's headers (`fmi3PlatformTypes.h`,
//! `fmi3FunctionTypes.h`, FMI 3.0 as shipped with the Reference FMUs).
//!
//! Why by hand, as for FMI 2.0 (`fmi2-abi`): bindgen would need libclang at build time, and the
//! ABI is frozen, so some eighty declarations are cheaper than a C toolchain dependency. Every
//! function typedef of `fmi3FunctionTypes.h` has its `*TYPE` alias here, Model Exchange and
//! Scheduled Execution included: an exporter assigns each exported function to its alias, so a
//! signature that drifts from the standard fails to compile, and an importer loads symbols as
//! these types.
//!
//! Unlike FMI 2.0, the header fixes every width (`stdint.h`, `stdbool.h`), so the aliases are
//! Rust's fixed-width types rather than `c_int` and friends. `fmi3Boolean` and `fmi3Clock` are
//! C99 `bool`, one byte, declared here as `u8` rather than Rust's `bool`: a hostile or buggy
//! caller can pass any byte, and a Rust `bool` holding anything but 0 or 1 is undefined
//! behaviour. Both sides read nonzero as true and write 0 or 1.
//!
//! Beside the ABI, the co-simulation calling sequence and set permissions ([`rules`]). The
//! attribute vocabulary FMI 2.0 and 3.0 share (causality, variability, initial) comes from
//! `fmi-types` and is re-exported.
#![allow(non_camel_case_types, non_upper_case_globals)]
// The C declarations keep the headers' names and are documented there; `rules` warns.
#![allow(missing_docs)]
#![forbid(unsafe_code)]

use std::os::raw::{c_char, c_int, c_void};

pub mod rules;
pub use fmi_types::{Causality, Initial, Variability};
pub use rules::{Function, Phase, Phases, FUNCTIONS};

pub type fmi3Instance = *mut c_void;
pub type fmi3InstanceEnvironment = *mut c_void;
pub type fmi3FMUState = *mut c_void;
pub type fmi3ValueReference = u32;
pub type fmi3Float32 = f32;
pub type fmi3Float64 = f64;
pub type fmi3Int8 = i8;
pub type fmi3UInt8 = u8;
pub type fmi3Int16 = i16;
pub type fmi3UInt16 = u16;
pub type fmi3Int32 = i32;
pub type fmi3UInt32 = u32;
pub type fmi3Int64 = i64;
pub type fmi3UInt64 = u64;
pub type fmi3Boolean = u8;
pub type fmi3Char = c_char;
pub type fmi3String = *const fmi3Char;
pub type fmi3Byte = u8;
/// Binary data whose length travels beside it (`valueSizes`), not a terminated string.
pub type fmi3Binary = *const fmi3Byte;
pub type fmi3Clock = u8;

pub const fmi3True: fmi3Boolean = 1;
pub const fmi3False: fmi3Boolean = 0;
pub const fmi3ClockActive: fmi3Clock = 1;
pub const fmi3ClockInactive: fmi3Clock = 0;

// The three C enums are declared as transparent `int` newtypes, not Rust enums: a foreign FMU
// or importer may pass any int, and an out-of-range Rust enum is undefined behaviour.

/// `fmi3Status`. Ordered by severity (OK < Warning < Discard < Error < Fatal); FMI 3.0 dropped
/// FMI 2.0's `Pending` with the asynchronous step.
#[repr(transparent)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct fmi3Status(pub c_int);

pub const fmi3OK: fmi3Status = fmi3Status(0);
pub const fmi3Warning: fmi3Status = fmi3Status(1);
pub const fmi3Discard: fmi3Status = fmi3Status(2);
pub const fmi3Error: fmi3Status = fmi3Status(3);
pub const fmi3Fatal: fmi3Status = fmi3Status(4);

impl fmi3Status {
    pub const fmi3OK: Self = fmi3OK;
    pub const fmi3Warning: Self = fmi3Warning;
    pub const fmi3Discard: Self = fmi3Discard;
    pub const fmi3Error: Self = fmi3Error;
    pub const fmi3Fatal: Self = fmi3Fatal;

    /// The standard's name of the status, or `fmi3Status(n)` for a value outside the enum.
    pub fn name(self) -> String {
        match self.0 {
            0 => "fmi3OK".into(),
            1 => "fmi3Warning".into(),
            2 => "fmi3Discard".into(),
            3 => "fmi3Error".into(),
            4 => "fmi3Fatal".into(),
            n => format!("fmi3Status({n})"),
        }
    }
}

/// `fmi3DependencyKind`, what `fmi3GetVariableDependencies` reports per dependency.
#[repr(transparent)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct fmi3DependencyKind(pub c_int);

pub const fmi3Independent: fmi3DependencyKind = fmi3DependencyKind(0);
pub const fmi3Constant: fmi3DependencyKind = fmi3DependencyKind(1);
pub const fmi3Fixed: fmi3DependencyKind = fmi3DependencyKind(2);
pub const fmi3Tunable: fmi3DependencyKind = fmi3DependencyKind(3);
pub const fmi3Discrete: fmi3DependencyKind = fmi3DependencyKind(4);
pub const fmi3Dependent: fmi3DependencyKind = fmi3DependencyKind(5);

impl fmi3DependencyKind {
    pub const fmi3Independent: Self = fmi3Independent;
    pub const fmi3Constant: Self = fmi3Constant;
    pub const fmi3Fixed: Self = fmi3Fixed;
    pub const fmi3Tunable: Self = fmi3Tunable;
    pub const fmi3Discrete: Self = fmi3Discrete;
    pub const fmi3Dependent: Self = fmi3Dependent;
}

/// `fmi3IntervalQualifier`, what `fmi3GetInterval*` says of a clock's interval.
#[repr(transparent)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct fmi3IntervalQualifier(pub c_int);

pub const fmi3IntervalNotYetKnown: fmi3IntervalQualifier = fmi3IntervalQualifier(0);
pub const fmi3IntervalUnchanged: fmi3IntervalQualifier = fmi3IntervalQualifier(1);
pub const fmi3IntervalChanged: fmi3IntervalQualifier = fmi3IntervalQualifier(2);

impl fmi3IntervalQualifier {
    pub const fmi3IntervalNotYetKnown: Self = fmi3IntervalNotYetKnown;
    pub const fmi3IntervalUnchanged: Self = fmi3IntervalUnchanged;
    pub const fmi3IntervalChanged: Self = fmi3IntervalChanged;
}

// The callbacks an importer passes to `fmi3Instantiate*`. The FMI 3.0 logger is no longer
// variadic (the FMU formats the message), so Rust can define one on stable.
pub type fmi3LogMessageCallback =
    Option<unsafe extern "C" fn(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String)>;
pub type fmi3ClockUpdateCallback = Option<unsafe extern "C" fn(fmi3InstanceEnvironment)>;
/// `(instanceEnvironment, intermediateUpdateTime, intermediateVariableSetRequested,
/// intermediateVariableGetAllowed, intermediateStepFinished, canReturnEarly,
/// earlyReturnRequested, earlyReturnTime)`.
pub type fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        fmi3InstanceEnvironment,
        fmi3Float64,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Float64,
    ),
>;
pub type fmi3LockPreemptionCallback = Option<unsafe extern "C" fn()>;
pub type fmi3UnlockPreemptionCallback = Option<unsafe extern "C" fn()>;

type I = fmi3Instance;
type Vr = *const fmi3ValueReference;
type S = fmi3Status;

// Common functions (fmi3FunctionTypes.h, in its order).
pub type fmi3GetVersionTYPE = unsafe extern "C" fn() -> *const c_char;
pub type fmi3SetDebugLoggingTYPE = unsafe extern "C" fn(I, fmi3Boolean, usize, *const fmi3String) -> S;
/// `(instanceName, instantiationToken, resourcePath, visible, loggingOn, instanceEnvironment,
/// logMessage)`.
pub type fmi3InstantiateModelExchangeTYPE = unsafe extern "C" fn(
    fmi3String,
    fmi3String,
    fmi3String,
    fmi3Boolean,
    fmi3Boolean,
    fmi3InstanceEnvironment,
    fmi3LogMessageCallback,
) -> fmi3Instance;
/// `(instanceName, instantiationToken, resourcePath, visible, loggingOn, eventModeUsed,
/// earlyReturnAllowed, requiredIntermediateVariables, nRequiredIntermediateVariables,
/// instanceEnvironment, logMessage, intermediateUpdate)`.
pub type fmi3InstantiateCoSimulationTYPE = unsafe extern "C" fn(
    fmi3String,
    fmi3String,
    fmi3String,
    fmi3Boolean,
    fmi3Boolean,
    fmi3Boolean,
    fmi3Boolean,
    Vr,
    usize,
    fmi3InstanceEnvironment,
    fmi3LogMessageCallback,
    fmi3IntermediateUpdateCallback,
) -> fmi3Instance;
/// `(instanceName, instantiationToken, resourcePath, visible, loggingOn, instanceEnvironment,
/// logMessage, clockUpdate, lockPreemption, unlockPreemption)`.
pub type fmi3InstantiateScheduledExecutionTYPE = unsafe extern "C" fn(
    fmi3String,
    fmi3String,
    fmi3String,
    fmi3Boolean,
    fmi3Boolean,
    fmi3InstanceEnvironment,
    fmi3LogMessageCallback,
    fmi3ClockUpdateCallback,
    fmi3LockPreemptionCallback,
    fmi3UnlockPreemptionCallback,
) -> fmi3Instance;
pub type fmi3FreeInstanceTYPE = unsafe extern "C" fn(I);
/// `(instance, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime)`: FMI 2.0's
/// `fmi2SetupExperiment` folded in.
pub type fmi3EnterInitializationModeTYPE =
    unsafe extern "C" fn(I, fmi3Boolean, fmi3Float64, fmi3Float64, fmi3Boolean, fmi3Float64) -> S;
pub type fmi3ExitInitializationModeTYPE = unsafe extern "C" fn(I) -> S;
pub type fmi3EnterEventModeTYPE = unsafe extern "C" fn(I) -> S;
pub type fmi3TerminateTYPE = unsafe extern "C" fn(I) -> S;
pub type fmi3ResetTYPE = unsafe extern "C" fn(I) -> S;

// Getters and setters: `(instance, valueReferences, nValueReferences, values, nValues)`, where
// `nValues` counts array elements (one per scalar variable). Binary adds `valueSizes` before
// `values`; Clock has no `nValues`.
pub type fmi3GetFloat32TYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3Float32, usize) -> S;
pub type fmi3GetFloat64TYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3Float64, usize) -> S;
pub type fmi3GetInt8TYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3Int8, usize) -> S;
pub type fmi3GetUInt8TYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3UInt8, usize) -> S;
pub type fmi3GetInt16TYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3Int16, usize) -> S;
pub type fmi3GetUInt16TYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3UInt16, usize) -> S;
pub type fmi3GetInt32TYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3Int32, usize) -> S;
pub type fmi3GetUInt32TYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3UInt32, usize) -> S;
pub type fmi3GetInt64TYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3Int64, usize) -> S;
pub type fmi3GetUInt64TYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3UInt64, usize) -> S;
pub type fmi3GetBooleanTYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3Boolean, usize) -> S;
pub type fmi3GetStringTYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3String, usize) -> S;
pub type fmi3GetBinaryTYPE = unsafe extern "C" fn(I, Vr, usize, *mut usize, *mut fmi3Binary, usize) -> S;
pub type fmi3GetClockTYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3Clock) -> S;
pub type fmi3SetFloat32TYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3Float32, usize) -> S;
pub type fmi3SetFloat64TYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3Float64, usize) -> S;
pub type fmi3SetInt8TYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3Int8, usize) -> S;
pub type fmi3SetUInt8TYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3UInt8, usize) -> S;
pub type fmi3SetInt16TYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3Int16, usize) -> S;
pub type fmi3SetUInt16TYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3UInt16, usize) -> S;
pub type fmi3SetInt32TYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3Int32, usize) -> S;
pub type fmi3SetUInt32TYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3UInt32, usize) -> S;
pub type fmi3SetInt64TYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3Int64, usize) -> S;
pub type fmi3SetUInt64TYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3UInt64, usize) -> S;
pub type fmi3SetBooleanTYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3Boolean, usize) -> S;
pub type fmi3SetStringTYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3String, usize) -> S;
pub type fmi3SetBinaryTYPE = unsafe extern "C" fn(I, Vr, usize, *const usize, *const fmi3Binary, usize) -> S;
pub type fmi3SetClockTYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3Clock) -> S;

// Variable dependencies.
pub type fmi3GetNumberOfVariableDependenciesTYPE =
    unsafe extern "C" fn(I, fmi3ValueReference, *mut usize) -> S;
/// `(instance, dependent, elementIndicesOfDependent, independents, elementIndicesOfIndependents,
/// dependencyKinds, nDependencies)`.
pub type fmi3GetVariableDependenciesTYPE = unsafe extern "C" fn(
    I,
    fmi3ValueReference,
    *mut usize,
    *mut fmi3ValueReference,
    *mut usize,
    *mut fmi3DependencyKind,
    usize,
) -> S;

// The FMU state.
pub type fmi3GetFMUStateTYPE = unsafe extern "C" fn(I, *mut fmi3FMUState) -> S;
pub type fmi3SetFMUStateTYPE = unsafe extern "C" fn(I, fmi3FMUState) -> S;
pub type fmi3FreeFMUStateTYPE = unsafe extern "C" fn(I, *mut fmi3FMUState) -> S;
pub type fmi3SerializedFMUStateSizeTYPE = unsafe extern "C" fn(I, fmi3FMUState, *mut usize) -> S;
pub type fmi3SerializeFMUStateTYPE = unsafe extern "C" fn(I, fmi3FMUState, *mut fmi3Byte, usize) -> S;
pub type fmi3DeserializeFMUStateTYPE =
    unsafe extern "C" fn(I, *const fmi3Byte, usize, *mut fmi3FMUState) -> S;

// Partial derivatives: `(instance, unknowns, nUnknowns, knowns, nKnowns, seed, nSeed,
// sensitivity, nSensitivity)`.
pub type fmi3GetDirectionalDerivativeTYPE =
    unsafe extern "C" fn(I, Vr, usize, Vr, usize, *const fmi3Float64, usize, *mut fmi3Float64, usize) -> S;
pub type fmi3GetAdjointDerivativeTYPE =
    unsafe extern "C" fn(I, Vr, usize, Vr, usize, *const fmi3Float64, usize, *mut fmi3Float64, usize) -> S;

// Configuration and reconfiguration mode.
pub type fmi3EnterConfigurationModeTYPE = unsafe extern "C" fn(I) -> S;
pub type fmi3ExitConfigurationModeTYPE = unsafe extern "C" fn(I) -> S;

// Clocks: intervals as `(..., intervals, qualifiers)` or `(..., counters, resolutions,
// qualifiers)`, shifts likewise without qualifiers.
pub type fmi3GetIntervalDecimalTYPE =
    unsafe extern "C" fn(I, Vr, usize, *mut fmi3Float64, *mut fmi3IntervalQualifier) -> S;
pub type fmi3GetIntervalFractionTYPE =
    unsafe extern "C" fn(I, Vr, usize, *mut fmi3UInt64, *mut fmi3UInt64, *mut fmi3IntervalQualifier) -> S;
pub type fmi3GetShiftDecimalTYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3Float64) -> S;
pub type fmi3GetShiftFractionTYPE = unsafe extern "C" fn(I, Vr, usize, *mut fmi3UInt64, *mut fmi3UInt64) -> S;
pub type fmi3SetIntervalDecimalTYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3Float64) -> S;
pub type fmi3SetIntervalFractionTYPE =
    unsafe extern "C" fn(I, Vr, usize, *const fmi3UInt64, *const fmi3UInt64) -> S;
pub type fmi3SetShiftDecimalTYPE = unsafe extern "C" fn(I, Vr, usize, *const fmi3Float64) -> S;
pub type fmi3SetShiftFractionTYPE =
    unsafe extern "C" fn(I, Vr, usize, *const fmi3UInt64, *const fmi3UInt64) -> S;

// Discrete states.
pub type fmi3EvaluateDiscreteStatesTYPE = unsafe extern "C" fn(I) -> S;
/// `(instance, discreteStatesNeedUpdate, terminateSimulation, nominalsOfContinuousStatesChanged,
/// valuesOfContinuousStatesChanged, nextEventTimeDefined, nextEventTime)`.
pub type fmi3UpdateDiscreteStatesTYPE = unsafe extern "C" fn(
    I,
    *mut fmi3Boolean,
    *mut fmi3Boolean,
    *mut fmi3Boolean,
    *mut fmi3Boolean,
    *mut fmi3Boolean,
    *mut fmi3Float64,
) -> S;

// Model Exchange functions.
pub type fmi3EnterContinuousTimeModeTYPE = unsafe extern "C" fn(I) -> S;
/// `(instance, noSetFMUStatePriorToCurrentPoint, enterEventMode, terminateSimulation)`.
pub type fmi3CompletedIntegratorStepTYPE =
    unsafe extern "C" fn(I, fmi3Boolean, *mut fmi3Boolean, *mut fmi3Boolean) -> S;
pub type fmi3SetTimeTYPE = unsafe extern "C" fn(I, fmi3Float64) -> S;
pub type fmi3SetContinuousStatesTYPE = unsafe extern "C" fn(I, *const fmi3Float64, usize) -> S;
pub type fmi3GetContinuousStateDerivativesTYPE = unsafe extern "C" fn(I, *mut fmi3Float64, usize) -> S;
pub type fmi3GetEventIndicatorsTYPE = unsafe extern "C" fn(I, *mut fmi3Float64, usize) -> S;
pub type fmi3GetContinuousStatesTYPE = unsafe extern "C" fn(I, *mut fmi3Float64, usize) -> S;
pub type fmi3GetNominalsOfContinuousStatesTYPE = unsafe extern "C" fn(I, *mut fmi3Float64, usize) -> S;
pub type fmi3GetNumberOfEventIndicatorsTYPE = unsafe extern "C" fn(I, *mut usize) -> S;
pub type fmi3GetNumberOfContinuousStatesTYPE = unsafe extern "C" fn(I, *mut usize) -> S;

// Co-Simulation functions.
pub type fmi3EnterStepModeTYPE = unsafe extern "C" fn(I) -> S;
/// `(instance, valueReferences, nValueReferences, orders, values, nValues)`.
pub type fmi3GetOutputDerivativesTYPE =
    unsafe extern "C" fn(I, Vr, usize, *const fmi3Int32, *mut fmi3Float64, usize) -> S;
/// `(instance, currentCommunicationPoint, communicationStepSize,
/// noSetFMUStatePriorToCurrentPoint, eventHandlingNeeded, terminateSimulation, earlyReturn,
/// lastSuccessfulTime)`.
pub type fmi3DoStepTYPE = unsafe extern "C" fn(
    I,
    fmi3Float64,
    fmi3Float64,
    fmi3Boolean,
    *mut fmi3Boolean,
    *mut fmi3Boolean,
    *mut fmi3Boolean,
    *mut fmi3Float64,
) -> S;

// Scheduled Execution functions.
pub type fmi3ActivateModelPartitionTYPE = unsafe extern "C" fn(I, fmi3ValueReference, fmi3Float64) -> S;

/// `fmi3Version` as the standard's macro defines it, as a C string (what `fmi3GetVersion`
/// returns) and as text.
pub const VERSION_C: &std::ffi::CStr = c"3.0";
pub const fmi3Version: &str = "3.0";

#[cfg(test)]
mod tests {
    use super::*;

    /// The header's sizes: fixed widths everywhere, `bool` one byte, the enums C `int`s.
    #[test]
    fn sizes_match_the_c_headers() {
        assert_eq!(size_of::<fmi3ValueReference>(), 4);
        assert_eq!(size_of::<fmi3Boolean>(), 1);
        assert_eq!(size_of::<fmi3Clock>(), 1);
        assert_eq!(size_of::<fmi3Float32>(), 4);
        assert_eq!(size_of::<fmi3Status>(), 4);
        assert_eq!(size_of::<fmi3DependencyKind>(), 4);
        assert_eq!(size_of::<fmi3IntervalQualifier>(), 4);
        // A `None` callback is a null pointer, as the C side passes it.
        assert_eq!(size_of::<fmi3LogMessageCallback>(), size_of::<usize>());
        assert_eq!(size_of::<fmi3IntermediateUpdateCallback>(), size_of::<usize>());
        assert_eq!(fmi3Fatal.0, 4);
        assert_eq!(fmi3Dependent.0, 5);
        assert_eq!(fmi3IntervalChanged.0, 2);
        assert!(fmi3Warning < fmi3Error && fmi3Discard < fmi3Fatal);
    }

    #[test]
    fn names_and_version() {
        assert_eq!(fmi3Discard.name(), "fmi3Discard");
        assert_eq!(fmi3Status(5).name(), "fmi3Status(5)");
        assert_eq!(VERSION_C.to_str(), Ok(fmi3Version));
    }
}
