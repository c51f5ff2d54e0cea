//! The FMI 3.0 co-simulation functions this master calls, resolved from a loaded binary, and
//! the `logMessage` callback it passes (FMI 3.0's is not variadic, so it is plain Rust).

use fmi3_abi as abi3;
use libloading::Library;

/// The symbols an FMI 3.0 CS binary must export for this master to drive it.
#[derive(Clone, Copy)]
pub(crate) struct Functions3 {
    pub get_version: abi3::fmi3GetVersionTYPE,
    pub set_debug_logging: abi3::fmi3SetDebugLoggingTYPE,
    pub instantiate: abi3::fmi3InstantiateCoSimulationTYPE,
    pub free_instance: abi3::fmi3FreeInstanceTYPE,
    pub enter_initialization_mode: abi3::fmi3EnterInitializationModeTYPE,
    pub exit_initialization_mode: abi3::fmi3ExitInitializationModeTYPE,
    pub terminate: abi3::fmi3TerminateTYPE,
    pub reset: abi3::fmi3ResetTYPE,
    pub get_float64: abi3::fmi3GetFloat64TYPE,
    pub get_int32: abi3::fmi3GetInt32TYPE,
    pub get_boolean: abi3::fmi3GetBooleanTYPE,
    pub get_string: abi3::fmi3GetStringTYPE,
    pub set_float64: abi3::fmi3SetFloat64TYPE,
    pub set_int32: abi3::fmi3SetInt32TYPE,
    pub set_boolean: abi3::fmi3SetBooleanTYPE,
    pub set_string: abi3::fmi3SetStringTYPE,
    pub do_step: abi3::fmi3DoStepTYPE,
    // The other types: looked up by the master when a variable of the type is moved (an FMU
    // must export them all, but one that lacks a type it does not use still runs).
    pub get_float32: Option<abi3::fmi3GetFloat32TYPE>,
    pub get_int8: Option<abi3::fmi3GetInt8TYPE>,
    pub get_uint8: Option<abi3::fmi3GetUInt8TYPE>,
    pub get_int16: Option<abi3::fmi3GetInt16TYPE>,
    pub get_uint16: Option<abi3::fmi3GetUInt16TYPE>,
    pub get_uint32: Option<abi3::fmi3GetUInt32TYPE>,
    pub get_int64: Option<abi3::fmi3GetInt64TYPE>,
    pub get_uint64: Option<abi3::fmi3GetUInt64TYPE>,
    pub set_float32: Option<abi3::fmi3SetFloat32TYPE>,
    pub set_int8: Option<abi3::fmi3SetInt8TYPE>,
    pub set_uint8: Option<abi3::fmi3SetUInt8TYPE>,
    pub set_int16: Option<abi3::fmi3SetInt16TYPE>,
    pub set_uint16: Option<abi3::fmi3SetUInt16TYPE>,
    pub set_uint32: Option<abi3::fmi3SetUInt32TYPE>,
    pub set_int64: Option<abi3::fmi3SetInt64TYPE>,
    pub set_uint64: Option<abi3::fmi3SetUInt64TYPE>,
    // For a rollback (the adaptive algorithm), when the FMU says canGetAndSetFMUState.
    pub get_fmu_state: Option<abi3::fmi3GetFMUStateTYPE>,
    pub set_fmu_state: Option<abi3::fmi3SetFMUStateTYPE>,
    pub free_fmu_state: Option<abi3::fmi3FreeFMUStateTYPE>,
}

/// The functions of `lib`, or the name of the first required one it lacks.
pub(crate) fn resolve3(lib: &Library) -> std::result::Result<Functions3, &'static str> {
    macro_rules! req {
        ($name:literal) => {
            // SAFETY: the type is the standard's signature for this symbol (fmi3-abi's typedef).
            *unsafe { lib.get(concat!($name, "\0").as_bytes()) }.map_err(|_| $name)?
        };
    }
    macro_rules! opt {
        ($name:literal) => {
            // SAFETY: as in req!: the standard's signature for this symbol.
            unsafe { lib.get(concat!($name, "\0").as_bytes()) }.ok().map(|s| *s)
        };
    }
    Ok(Functions3 {
        get_version: req!("fmi3GetVersion"),
        set_debug_logging: req!("fmi3SetDebugLogging"),
        instantiate: req!("fmi3InstantiateCoSimulation"),
        free_instance: req!("fmi3FreeInstance"),
        enter_initialization_mode: req!("fmi3EnterInitializationMode"),
        exit_initialization_mode: req!("fmi3ExitInitializationMode"),
        terminate: req!("fmi3Terminate"),
        reset: req!("fmi3Reset"),
        get_float64: req!("fmi3GetFloat64"),
        get_int32: req!("fmi3GetInt32"),
        get_boolean: req!("fmi3GetBoolean"),
        get_string: req!("fmi3GetString"),
        set_float64: req!("fmi3SetFloat64"),
        set_int32: req!("fmi3SetInt32"),
        set_boolean: req!("fmi3SetBoolean"),
        set_string: req!("fmi3SetString"),
        do_step: req!("fmi3DoStep"),
        get_float32: opt!("fmi3GetFloat32"),
        get_int8: opt!("fmi3GetInt8"),
        get_uint8: opt!("fmi3GetUInt8"),
        get_int16: opt!("fmi3GetInt16"),
        get_uint16: opt!("fmi3GetUInt16"),
        get_uint32: opt!("fmi3GetUInt32"),
        get_int64: opt!("fmi3GetInt64"),
        get_uint64: opt!("fmi3GetUInt64"),
        set_float32: opt!("fmi3SetFloat32"),
        set_int8: opt!("fmi3SetInt8"),
        set_uint8: opt!("fmi3SetUInt8"),
        set_int16: opt!("fmi3SetInt16"),
        set_uint16: opt!("fmi3SetUInt16"),
        set_uint32: opt!("fmi3SetUInt32"),
        set_int64: opt!("fmi3SetInt64"),
        set_uint64: opt!("fmi3SetUInt64"),
        get_fmu_state: opt!("fmi3GetFMUState"),
        set_fmu_state: opt!("fmi3SetFMUState"),
        free_fmu_state: opt!("fmi3FreeFMUState"),
    })
}
