//! The FMI 2.0 rules both sides apply, written once: which variables may be set in which phase of the co-simulation state machine
//! (section 4.2.4), and which function may be called in which phase (the calling sequence, as
//! the Reference FMUs' `MASK_fmi2*` bit masks).
//!
//! The exporter (`fmi2-export`) checks its variable table and every `fmi2Set*` with these; the
//! master checks a `modelDescription.xml` (`cosim check`) and refuses to set a variable in a
//! phase where the FMU would have to refuse it. The calling-sequence table lives here, not in
//! the exporter, because its phases are the ones the set rules are stated in, and both belong to
//! the standard rather than to one side.
#![warn(missing_docs)]

use crate::{Causality, Initial, Variability};
/// The attribute rules both versions share, here so that `rules::legal` reads as before.
pub use fmi_types::attribute_rules::*;

use Causality as C;
use Variability as V;

/// The states of the FMI 2.0 co-simulation state machine that an instance distinguishes.
/// `stepInProgress`, `stepFailed` and `stepCanceled` are not among them: a synchronous step that
/// never returns `fmi2Discard` or `fmi2Pending` does not reach them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Phase {
    /// After `fmi2Instantiate` (and after `fmi2Reset`).
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    InitializationMode,
    /// Between communication points: `fmi2DoStep` is called here.
    StepComplete,
    /// After `fmi2Terminate`.
    Terminated,
    /// After a call returned `fmi2Error` that left the model inconsistent: only `Get*`,
    /// `Reset`, `FreeInstance` and the state functions remain.
    Error,
}

impl Phase {
    /// Every phase, in the state machine's order.
    pub const ALL: [Phase; 5] = [
        Phase::Instantiated,
        Phase::InitializationMode,
        Phase::StepComplete,
        Phase::Terminated,
        Phase::Error,
    ];
}

fmi_types::phase_set!(Phase, Phases);

use Phase::*;

/// Every phase of a live instance: the common functions that need no particular state.
const ANY: Phases = Phases::ALL;
/// `fmi2Get*` (and the directional derivatives): once initialization has started.
const GET: Phases = Phases::of(&[InitializationMode, StepComplete, Terminated, Error]);
/// `fmi2Set*` (and the input derivatives): until the end of stepping; which variable in which of
/// these phases is [`settable_in`]'s business.
const SET: Phases = Phases::of(&[Instantiated, InitializationMode, StepComplete]);
/// The status functions: after a step.
const STATUS: Phases = Phases::of(&[StepComplete, Terminated, Error]);

// The calling sequence (FMI 2.0 section 4.2.4, the co-simulation state machine), one line per
// function: the Reference FMUs' masks restricted to the phases above.
fmi_types::calling_sequence! {
    names: CS_FUNCTIONS[34], header: "fmi2FunctionTypes.h";
    GetTypesPlatform => "fmi2GetTypesPlatform": ANY,
    GetVersion => "fmi2GetVersion": ANY,
    SetDebugLogging => "fmi2SetDebugLogging": ANY,
    // Before any instance exists (`startAndEnd`), which is none of an instance's phases.
    Instantiate => "fmi2Instantiate": Phases::NONE,
    FreeInstance => "fmi2FreeInstance": ANY,
    SetupExperiment => "fmi2SetupExperiment": Phases::of(&[Instantiated]),
    EnterInitializationMode => "fmi2EnterInitializationMode": Phases::of(&[Instantiated]),
    ExitInitializationMode => "fmi2ExitInitializationMode": Phases::of(&[InitializationMode]),
    Terminate => "fmi2Terminate": Phases::of(&[StepComplete]),
    Reset => "fmi2Reset": ANY,
    GetReal => "fmi2GetReal": GET,
    GetInteger => "fmi2GetInteger": GET,
    GetBoolean => "fmi2GetBoolean": GET,
    GetString => "fmi2GetString": GET,
    SetReal => "fmi2SetReal": SET,
    SetInteger => "fmi2SetInteger": SET,
    SetBoolean => "fmi2SetBoolean": SET,
    SetString => "fmi2SetString": SET,
    GetFMUstate => "fmi2GetFMUstate": ANY,
    SetFMUstate => "fmi2SetFMUstate": ANY,
    FreeFMUstate => "fmi2FreeFMUstate": ANY,
    SerializedFMUstateSize => "fmi2SerializedFMUstateSize": ANY,
    SerializeFMUstate => "fmi2SerializeFMUstate": ANY,
    DeSerializeFMUstate => "fmi2DeSerializeFMUstate": ANY,
    GetDirectionalDerivative => "fmi2GetDirectionalDerivative": GET,
    SetRealInputDerivatives => "fmi2SetRealInputDerivatives": SET,
    GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives": STATUS,
    DoStep => "fmi2DoStep": Phases::of(&[StepComplete]),
    // Only while an asynchronous step is in progress (`stepInProgress`).
    CancelStep => "fmi2CancelStep": Phases::NONE,
    GetStatus => "fmi2GetStatus": STATUS,
    GetRealStatus => "fmi2GetRealStatus": STATUS,
    GetIntegerStatus => "fmi2GetIntegerStatus": STATUS,
    GetBooleanStatus => "fmi2GetBooleanStatus": STATUS,
    GetStringStatus => "fmi2GetStringStatus": STATUS,
}

/// Whether `fmi2Set*` may write the variable in `phase` (section 4.2.4, the footnotes of the
/// state machine's table): before the end of initialization an input or a non-constant variable
/// with `initial` exact or approx (the standard narrows this to exact-or-input in
/// `initializationMode`; like fmpy, this layer accepts the start-value overrides of approx
/// variables there too); while stepping an input or a tunable parameter; never after that.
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
        StepComplete => causality == C::Input || (causality == C::Parameter && variability == V::Tunable),
        Terminated | Error => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_permissions_by_phase() {
        let tunable = (C::Parameter, V::Tunable, None);
        let fixed = (C::Parameter, V::Fixed, Some(Initial::Exact));
        let input = (C::Input, V::Continuous, None);
        let output = (C::Output, V::Continuous, Some(Initial::Calculated));
        let can = |p, (c, v, i)| settable_in(p, c, v, i);
        for p in [Instantiated, InitializationMode] {
            assert!(can(p, tunable) && can(p, fixed) && can(p, input) && !can(p, output));
        }
        assert!(can(StepComplete, tunable) && can(StepComplete, input));
        assert!(!can(StepComplete, fixed) && !can(StepComplete, output));
        assert!(Phase::ALL[3..].iter().all(|&p| !can(p, input)));
    }

    #[test]
    fn calling_sequence_table() {
        assert_eq!(Function::ALL.len(), 34);
        for (f, name) in Function::ALL.iter().zip(CS_FUNCTIONS) {
            assert_eq!(f.name(), name);
        }
        assert_eq!(
            format!("{:?}", Function::SetReal.allowed()),
            "[Instantiated, InitializationMode, StepComplete]"
        );
        assert!(Function::DoStep.check(StepComplete).is_ok());
        assert_eq!(
            Function::DoStep.check(Instantiated).unwrap_err(),
            "fmi2DoStep is not allowed in state Instantiated (allowed in [StepComplete])"
        );
        assert!(Phase::ALL.iter().all(|&p| Function::FreeInstance.check(p).is_ok()));
        assert!(Phase::ALL.iter().all(|&p| !Function::CancelStep.allowed().contains(p)));
    }
}
