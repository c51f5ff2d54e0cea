//! The FMI 3.0 co-simulation rules both sides apply, written once: which function may be called
//! in which state (the calling sequence, as the Reference FMUs' `MASK_fmi3*` bit masks in
//! `fmi3Functions.c`) and which variable `fmi3Set*` may write in which state (the "allowed
//! function calls" of each state in the standard's sections 2.3 and 4.2, which the masks do not
//! encode per variable).
//!
//! The table covers every function of `fmi3FunctionTypes.h`, not only the co-simulation ones:
//! the Model Exchange and Scheduled Execution functions are allowed in no phase, so an exporter
//! of co-simulation FMUs refuses them through the same [`Function::check`] as a call out of
//! sequence. The attribute rules FMI 2.0 and 3.0 share (legal combinations, default `initial`)
//! are `fmi_types::attribute_rules`.
#![warn(missing_docs)]

use crate::{Causality, Initial, Variability};
use fmi_types::attribute_rules::effective_initial;

use Causality as C;
use Variability as V;

/// The states of the FMI 3.0 co-simulation state machine that an instance distinguishes, named
/// as in the Reference FMUs' `ModelState` (`model.h`). Not among them: `StartAndEnd` (no
/// instance yet), `IntermediateUpdateMode` (we never call the intermediate-update callback, so
/// an instance never is in it), `StepDiscarded` (a step that never returns `fmi3Discard` does not
/// reach it), and the Model Exchange and Scheduled Execution states (`ContinuousTimeMode`,
/// `ClockActivationMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Phase {
    /// After `fmi3InstantiateCoSimulation` (and after `fmi3Reset`).
    Instantiated,
    /// Entered from `Instantiated` to set structural parameters; back to `Instantiated` on exit.
    ConfigurationMode,
    /// Between `fmi3EnterInitializationMode` and `fmi3ExitInitializationMode`.
    InitializationMode,
    /// Between communication points: `fmi3DoStep` is called here.
    StepMode,
    /// Only when the importer instantiated with `eventModeUsed`.
    EventMode,
    /// Entered from `StepMode` or `EventMode` to set tunable structural parameters; exits to
    /// `StepMode`.
    ReconfigurationMode,
    /// After `fmi3Terminate`.
    Terminated,
    /// After a call returned `fmi3Error`: the standard leaves `fmi3SetFMUState`, `fmi3Reset` and
    /// `fmi3FreeInstance` (section 2.2.3); the getters stay too, their values for debugging only.
    Error,
}

impl Phase {
    /// Every phase, in the state machine's order.
    pub const ALL: [Phase; 8] = [
        Phase::Instantiated,
        Phase::ConfigurationMode,
        Phase::InitializationMode,
        Phase::StepMode,
        Phase::EventMode,
        Phase::ReconfigurationMode,
        Phase::Terminated,
        Phase::Error,
    ];
}

fmi_types::phase_set!(Phase, Phases);

use Phase::*;

/// `MASK_AnyState`: every phase of a live instance.
const ANY: Phases = Phases::ALL;
/// `fmi3Get*` (`MASK_fmi3GetFloat32`): every state of a live instance (unlike FMI 2.0, also
/// `Instantiated`, for start values), and after an error for debugging. No phase refuses them,
/// so there is no `gettable_in`.
const GET: Phases = Phases::ALL;
/// `fmi3Set*` (`MASK_fmi3SetFloat32`, `MASK_fmi3SetInt8`) without `Terminated`, which the masks
/// admit but the standard's `Terminated` state does not (it lists only getters). Which variable
/// in which of these phases is [`settable_in`]'s business.
const SET: Phases = Phases::of(&[
    Instantiated,
    ConfigurationMode,
    InitializationMode,
    StepMode,
    EventMode,
    ReconfigurationMode,
]);
/// The directional and adjoint derivatives (`MASK_fmi3GetDirectionalDerivative`), and after an
/// error like any getter.
const DERIVATIVES: Phases = Phases::of(&[InitializationMode, StepMode, EventMode, Terminated, Error]);
/// Clock activation: the Reference FMUs' masks are `MASK_AnyState`, but clocks are only active
/// in Event Mode (section 4.2, Step Mode: "clocked variables can not be set or get").
const CLOCK: Phases = Phases::of(&[EventMode]);
/// Clock intervals and shifts: the Reference FMUs' masks are `MASK_AnyState` or absent (the
/// shifts are not implemented there), so these are the two states whose descriptions in the
/// standard list them.
const INTERVAL: Phases = Phases::of(&[InitializationMode, EventMode]);
/// The two configuration modes, which `fmi3ExitConfigurationMode` leaves.
const CONFIGURING: Phases = Phases::of(&[ConfigurationMode, ReconfigurationMode]);
/// Model Exchange or Scheduled Execution only: a co-simulation instance refuses it everywhere.
const NOT_CS: Phases = Phases::NONE;

// The calling sequence, one line per function: the Reference FMUs' masks restricted to the
// phases above, where the standard does not confine a function more narrowly.
fmi_types::calling_sequence! {
    names: FUNCTIONS[75], header: "fmi3FunctionTypes.h";
    GetVersion => "fmi3GetVersion": ANY,
    SetDebugLogging => "fmi3SetDebugLogging": ANY,
    InstantiateModelExchange => "fmi3InstantiateModelExchange": NOT_CS,
    // Before any instance exists (`StartAndEnd`), which is none of an instance's phases.
    InstantiateCoSimulation => "fmi3InstantiateCoSimulation": Phases::NONE,
    InstantiateScheduledExecution => "fmi3InstantiateScheduledExecution": NOT_CS,
    FreeInstance => "fmi3FreeInstance": ANY,
    EnterInitializationMode => "fmi3EnterInitializationMode": Phases::of(&[Instantiated]),
    ExitInitializationMode => "fmi3ExitInitializationMode": Phases::of(&[InitializationMode]),
    // Only if instantiated with `eventModeUsed`, which the table cannot see.
    EnterEventMode => "fmi3EnterEventMode": Phases::of(&[StepMode]),
    Terminate => "fmi3Terminate": Phases::of(&[StepMode, EventMode, ReconfigurationMode]),
    Reset => "fmi3Reset": ANY,
    GetFloat32 => "fmi3GetFloat32": GET,
    GetFloat64 => "fmi3GetFloat64": GET,
    GetInt8 => "fmi3GetInt8": GET,
    GetUInt8 => "fmi3GetUInt8": GET,
    GetInt16 => "fmi3GetInt16": GET,
    GetUInt16 => "fmi3GetUInt16": GET,
    GetInt32 => "fmi3GetInt32": GET,
    GetUInt32 => "fmi3GetUInt32": GET,
    GetInt64 => "fmi3GetInt64": GET,
    GetUInt64 => "fmi3GetUInt64": GET,
    GetBoolean => "fmi3GetBoolean": GET,
    GetString => "fmi3GetString": GET,
    GetBinary => "fmi3GetBinary": GET,
    GetClock => "fmi3GetClock": CLOCK,
    SetFloat32 => "fmi3SetFloat32": SET,
    SetFloat64 => "fmi3SetFloat64": SET,
    SetInt8 => "fmi3SetInt8": SET,
    SetUInt8 => "fmi3SetUInt8": SET,
    SetInt16 => "fmi3SetInt16": SET,
    SetUInt16 => "fmi3SetUInt16": SET,
    SetInt32 => "fmi3SetInt32": SET,
    SetUInt32 => "fmi3SetUInt32": SET,
    SetInt64 => "fmi3SetInt64": SET,
    SetUInt64 => "fmi3SetUInt64": SET,
    SetBoolean => "fmi3SetBoolean": SET,
    SetString => "fmi3SetString": SET,
    SetBinary => "fmi3SetBinary": SET,
    SetClock => "fmi3SetClock": CLOCK,
    GetNumberOfVariableDependencies => "fmi3GetNumberOfVariableDependencies": ANY,
    GetVariableDependencies => "fmi3GetVariableDependencies": ANY,
    // Restoring a state is the standard's way out of `Error`.
    GetFMUState => "fmi3GetFMUState": ANY,
    SetFMUState => "fmi3SetFMUState": ANY,
    FreeFMUState => "fmi3FreeFMUState": ANY,
    SerializedFMUStateSize => "fmi3SerializedFMUStateSize": ANY,
    SerializeFMUState => "fmi3SerializeFMUState": ANY,
    DeserializeFMUState => "fmi3DeserializeFMUState": ANY,
    GetDirectionalDerivative => "fmi3GetDirectionalDerivative": DERIVATIVES,
    GetAdjointDerivative => "fmi3GetAdjointDerivative": DERIVATIVES,
    // To `ConfigurationMode` from `Instantiated`, to `ReconfigurationMode` from the others.
    EnterConfigurationMode => "fmi3EnterConfigurationMode": Phases::of(&[Instantiated, StepMode, EventMode]),
    ExitConfigurationMode => "fmi3ExitConfigurationMode": CONFIGURING,
    GetIntervalDecimal => "fmi3GetIntervalDecimal": INTERVAL,
    GetIntervalFraction => "fmi3GetIntervalFraction": INTERVAL,
    GetShiftDecimal => "fmi3GetShiftDecimal": INTERVAL,
    GetShiftFraction => "fmi3GetShiftFraction": INTERVAL,
    SetIntervalDecimal => "fmi3SetIntervalDecimal": INTERVAL,
    SetIntervalFraction => "fmi3SetIntervalFraction": INTERVAL,
    SetShiftDecimal => "fmi3SetShiftDecimal": INTERVAL,
    SetShiftFraction => "fmi3SetShiftFraction": INTERVAL,
    // The masks allow any state (`MASK_fmi3NewDiscreteStates`) or none exists; the standard
    // lists both in Event Mode only.
    EvaluateDiscreteStates => "fmi3EvaluateDiscreteStates": Phases::of(&[EventMode]),
    UpdateDiscreteStates => "fmi3UpdateDiscreteStates": Phases::of(&[EventMode]),
    EnterContinuousTimeMode => "fmi3EnterContinuousTimeMode": NOT_CS,
    CompletedIntegratorStep => "fmi3CompletedIntegratorStep": NOT_CS,
    SetTime => "fmi3SetTime": NOT_CS,
    SetContinuousStates => "fmi3SetContinuousStates": NOT_CS,
    GetContinuousStateDerivatives => "fmi3GetContinuousStateDerivatives": NOT_CS,
    GetEventIndicators => "fmi3GetEventIndicators": NOT_CS,
    GetContinuousStates => "fmi3GetContinuousStates": NOT_CS,
    GetNominalsOfContinuousStates => "fmi3GetNominalsOfContinuousStates": NOT_CS,
    GetNumberOfEventIndicators => "fmi3GetNumberOfEventIndicators": NOT_CS,
    GetNumberOfContinuousStates => "fmi3GetNumberOfContinuousStates": NOT_CS,
    // The mask also has `InitializationMode`, but the standard enters Step Mode from there by
    // `fmi3ExitInitializationMode`; this leaves Event Mode.
    EnterStepMode => "fmi3EnterStepMode": Phases::of(&[EventMode]),
    GetOutputDerivatives => "fmi3GetOutputDerivatives": Phases::of(&[StepMode, Terminated, Error]),
    DoStep => "fmi3DoStep": Phases::of(&[StepMode]),
    ActivateModelPartition => "fmi3ActivateModelPartition": NOT_CS,
}

/// Whether `fmi3Set*` may write the variable in `phase` of a co-simulation instance. The
/// Reference FMUs check only the state, so the source is the standard's "allowed function calls"
/// of each state (sections 2.3 and 4.2):
/// - `Instantiated`: a non-constant variable with `initial` exact or approx (its start or guess
///   value), and an input (FMI 3.0 gives inputs no `initial`, but every input carries a start
///   value that the importer may override, as FMI 2.0 allowed here).
/// - `InitializationMode`: the same. The standard narrows this to `initial` exact (and inputs);
///   like `fmi2-abi` and fmpy, this layer accepts the start-value overrides of approx variables
///   there too.
/// - `StepMode`, `EventMode`: an input, or a parameter with variability tunable.
/// - `ConfigurationMode`, `ReconfigurationMode`: only structural parameters, which `Causality`
///   does not have (no FMU here declares one), so nothing.
/// - `Terminated`, `Error`: nothing.
///
/// So constants, calculated outputs and locals, and the independent variable are never
/// settable; an output or local with a start value (`initial` exact or approx) only until
/// initialization ends.
pub fn settable_in(
    phase: Phase,
    causality: Causality,
    variability: Variability,
    initial: Option<Initial>,
) -> bool {
    match phase {
        Instantiated | InitializationMode => {
            causality == C::Input
                || (variability != V::Constant
                    && matches!(
                        effective_initial(causality, variability, initial),
                        Some(Initial::Exact | Initial::Approx)
                    ))
        }
        StepMode | EventMode => {
            causality == C::Input || (causality == C::Parameter && variability == V::Tunable)
        }
        ConfigurationMode | ReconfigurationMode | Terminated | Error => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_permissions_by_phase() {
        type Var = (Causality, Variability, Option<Initial>);
        let tunable: Var = (C::Parameter, V::Tunable, None);
        let fixed: Var = (C::Parameter, V::Fixed, Some(Initial::Exact));
        let input: Var = (C::Input, V::Continuous, None);
        let output: Var = (C::Output, V::Continuous, None);
        let start_output: Var = (C::Output, V::Discrete, Some(Initial::Exact));
        let constant: Var = (C::Local, V::Constant, None);
        let calculated: Var = (C::CalculatedParameter, V::Fixed, None);
        let time: Var = (C::Independent, V::Continuous, None);
        let all = |p, vars: &[Var]| vars.iter().all(|&(c, v, i)| settable_in(p, c, v, i));
        let none = |p, vars: &[Var]| !vars.iter().any(|&(c, v, i)| settable_in(p, c, v, i));
        for p in [Instantiated, InitializationMode] {
            assert!(all(p, &[tunable, fixed, input, start_output]), "{p:?}");
            assert!(none(p, &[output, calculated]), "{p:?}");
        }
        for p in [StepMode, EventMode] {
            assert!(all(p, &[tunable, input]) && none(p, &[fixed, output, start_output]), "{p:?}");
        }
        for p in [ConfigurationMode, ReconfigurationMode, Terminated, Error] {
            assert!(none(p, &[tunable, fixed, input, start_output]), "{p:?}");
        }
        for p in Phase::ALL {
            assert!(none(p, &[output, constant, calculated, time]), "{p:?}");
            // What may be set is always a subset of where the table lets `fmi3Set*` be called.
            let settable = !none(p, &[tunable, fixed, input, start_output]);
            assert!(!settable || Function::SetFloat64.allowed().contains(p), "{p:?}");
        }
    }

    #[test]
    fn phases_are_a_bit_set() {
        assert!(Phase::ALL.into_iter().eq(Phases::ALL.iter()));
        assert!(Phases::ALL.contains(Error) && !Phases::NONE.contains(Instantiated));
        let p = Phases::of(&[EventMode, Instantiated]);
        assert_eq!(format!("{p:?}"), "[Instantiated, EventMode]");
    }

    #[test]
    fn function_names_are_the_headers() {
        assert_eq!(Function::ALL.len(), 75);
        for (f, name) in Function::ALL.iter().zip(FUNCTIONS) {
            assert_eq!(f.name(), name);
            assert!(name.starts_with("fmi3") && name.len() > 4, "{name}");
        }
        let mut names = FUNCTIONS.to_vec();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), FUNCTIONS.len());
    }

    #[test]
    fn calling_sequence_table() {
        assert_eq!(Function::DoStep.allowed(), Phases::of(&[StepMode]));
        assert!(Function::DoStep.check(StepMode).is_ok());
        assert_eq!(
            Function::DoStep.check(Instantiated).unwrap_err(),
            "fmi3DoStep is not allowed in state Instantiated (allowed in [StepMode])"
        );
        assert_eq!(Function::ExitInitializationMode.allowed(), Phases::of(&[InitializationMode]));
        assert_eq!(Function::EnterInitializationMode.allowed(), Phases::of(&[Instantiated]));
        assert_eq!(
            format!("{:?}", Function::SetFloat64.allowed()),
            "[Instantiated, ConfigurationMode, InitializationMode, StepMode, EventMode, ReconfigurationMode]"
        );
        assert!(Function::Terminate.check(InitializationMode).is_err());
        assert!(Function::Terminate.check(StepMode).is_ok());
        // Every state has a way out: the instance can always be freed, reset and restored.
        for f in [Function::FreeInstance, Function::Reset, Function::SetFMUState] {
            assert!(Phase::ALL.iter().all(|&p| f.check(p).is_ok()), "{f:?}");
        }
        // The Model Exchange and Scheduled Execution functions, and instantiation, nowhere.
        let nowhere = [
            Function::InstantiateModelExchange,
            Function::InstantiateCoSimulation,
            Function::SetTime,
            Function::GetContinuousStates,
            Function::CompletedIntegratorStep,
            Function::ActivateModelPartition,
        ];
        assert!(nowhere.iter().all(|f| f.allowed() == Phases::NONE));
        // Every getter and setter of a value type shares one row (not the clock's).
        let types = [
            "Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64",
            "Boolean", "String", "Binary",
        ];
        for f in Function::ALL {
            let name = f.name();
            let value_type = types.contains(&&name[7..]);
            if name.starts_with("fmi3Get") && value_type {
                assert_eq!(f.allowed(), Function::GetFloat64.allowed(), "{name}");
            } else if name.starts_with("fmi3Set") && value_type {
                assert_eq!(f.allowed(), Function::SetFloat64.allowed(), "{name}");
            }
        }
    }
}
