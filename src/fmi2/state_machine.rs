//! The call-sequence state machine of FMI 2.0 Co-Simulation (FMI 2.0.4, section 4.2.4): the
//! states an instance can be in ([`ModelState`]), the 34 functions ([`Function`]) and, for
//! each function, the one mask of states in which it may be called
//! ([`Function::allowed_states`]), checked first by every call, as in the Reference FMUs.
//!
//! ```text
//!  StartAndEnd --Instantiate--> Instantiated --EnterInitializationMode--> InitializationMode
//!                                   ^                                            |
//!                                   |                               ExitInitializationMode
//!                                 Reset                                          v
//!                                   +------- Terminated <--Terminate-- StepComplete <--+
//!                                                                            |  DoStep |
//!                                                                            +---------+
//!   any fmi2Error -> Error (then only FreeInstance, Reset, GetXXX, debug logging and FMU state)
//!   any fmi2Fatal -> Fatal (then only FreeInstance)
//! ```
//!
//! `StepInProgress`, `StepFailed` and `StepCanceled` are in the table but never entered:
//! `fmi2DoStep` is synchronous and never returns `fmi2Pending` or `fmi2Discard`.
//!
//! The unit test writes the standard's table out independently and compares it state by
//! state with the masks.

use std::fmt;

/// States of the FMI 2.0 Co-Simulation call sequence (FMI 2.0.4, section 4.2.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelState {
    StartAndEnd = 0,
    Instantiated = 1,
    InitializationMode = 2,
    StepComplete = 3,
    /// Never entered: `fmi2DoStep` is synchronous.
    StepInProgress = 4,
    /// Never entered: `fmi2DoStep` never returns `fmi2Discard`.
    StepFailed = 5,
    /// Never entered: there is no step to cancel.
    StepCanceled = 6,
    Terminated = 7,
    Error = 8,
    Fatal = 9,
}

impl ModelState {
    /// All states, in discriminant order.
    pub const ALL: [ModelState; 10] = [
        ModelState::StartAndEnd,
        ModelState::Instantiated,
        ModelState::InitializationMode,
        ModelState::StepComplete,
        ModelState::StepInProgress,
        ModelState::StepFailed,
        ModelState::StepCanceled,
        ModelState::Terminated,
        ModelState::Error,
        ModelState::Fatal,
    ];

    /// The state's bit in a mask of [`Function::allowed_states`].
    pub const fn bit(self) -> u16 {
        1 << self as u16
    }

    pub fn name(self) -> &'static str {
        match self {
            ModelState::StartAndEnd => "StartAndEnd",
            ModelState::Instantiated => "Instantiated",
            ModelState::InitializationMode => "InitializationMode",
            ModelState::StepComplete => "StepComplete",
            ModelState::StepInProgress => "StepInProgress",
            ModelState::StepFailed => "StepFailed",
            ModelState::StepCanceled => "StepCanceled",
            ModelState::Terminated => "Terminated",
            ModelState::Error => "Error",
            ModelState::Fatal => "Fatal",
        }
    }

    /// States an FMU state may hold (those in which `fmi2GetFMUstate` is allowed).
    pub(super) fn from_saved_code(code: u8) -> Option<ModelState> {
        ModelState::ALL
            .get(usize::from(code))
            .copied()
            .filter(|state| Function::GetFMUstate.is_allowed_in(*state))
    }
}

impl fmt::Display for ModelState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A mask of states, from a list.
pub(super) const fn states(list: &[ModelState]) -> u16 {
    let mut mask = 0;
    let mut i = 0;
    while i < list.len() {
        mask |= list[i].bit();
        i += 1;
    }
    mask
}

pub(super) use ModelState as S;

/// Every state an instance can be in except `StepInProgress` and `Fatal`.
const LIVE: u16 = states(&[
    S::Instantiated,
    S::InitializationMode,
    S::StepComplete,
    S::StepFailed,
    S::StepCanceled,
    S::Terminated,
    S::Error,
]);
const GETTERS: u16 = states(&[
    S::InitializationMode,
    S::StepComplete,
    S::StepFailed,
    S::StepCanceled,
    S::Terminated,
    S::Error,
]);
pub(super) const SETTERS: u16 = states(&[S::Instantiated, S::InitializationMode, S::StepComplete]);
const STATUS_QUERIES: u16 = states(&[
    S::StepComplete,
    S::StepInProgress,
    S::StepFailed,
    S::Terminated,
]);

/// The 34 functions of FMI 2.0 common + Co-Simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Function {
    GetTypesPlatform,
    GetVersion,
    SetDebugLogging,
    Instantiate,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFMUstate,
    SetFMUstate,
    FreeFMUstate,
    SerializedFMUstateSize,
    SerializeFMUstate,
    DeSerializeFMUstate,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
}

impl Function {
    pub const ALL: [Function; 34] = [
        Function::GetTypesPlatform,
        Function::GetVersion,
        Function::SetDebugLogging,
        Function::Instantiate,
        Function::FreeInstance,
        Function::SetupExperiment,
        Function::EnterInitializationMode,
        Function::ExitInitializationMode,
        Function::Terminate,
        Function::Reset,
        Function::GetReal,
        Function::GetInteger,
        Function::GetBoolean,
        Function::GetString,
        Function::SetReal,
        Function::SetInteger,
        Function::SetBoolean,
        Function::SetString,
        Function::GetFMUstate,
        Function::SetFMUstate,
        Function::FreeFMUstate,
        Function::SerializedFMUstateSize,
        Function::SerializeFMUstate,
        Function::DeSerializeFMUstate,
        Function::GetDirectionalDerivative,
        Function::SetRealInputDerivatives,
        Function::GetRealOutputDerivatives,
        Function::DoStep,
        Function::CancelStep,
        Function::GetStatus,
        Function::GetRealStatus,
        Function::GetIntegerStatus,
        Function::GetBooleanStatus,
        Function::GetStringStatus,
    ];

    /// The exported C name, e.g. `"fmi2DoStep"`.
    pub fn name(self) -> &'static str {
        match self {
            Function::GetTypesPlatform => "fmi2GetTypesPlatform",
            Function::GetVersion => "fmi2GetVersion",
            Function::SetDebugLogging => "fmi2SetDebugLogging",
            Function::Instantiate => "fmi2Instantiate",
            Function::FreeInstance => "fmi2FreeInstance",
            Function::SetupExperiment => "fmi2SetupExperiment",
            Function::EnterInitializationMode => "fmi2EnterInitializationMode",
            Function::ExitInitializationMode => "fmi2ExitInitializationMode",
            Function::Terminate => "fmi2Terminate",
            Function::Reset => "fmi2Reset",
            Function::GetReal => "fmi2GetReal",
            Function::GetInteger => "fmi2GetInteger",
            Function::GetBoolean => "fmi2GetBoolean",
            Function::GetString => "fmi2GetString",
            Function::SetReal => "fmi2SetReal",
            Function::SetInteger => "fmi2SetInteger",
            Function::SetBoolean => "fmi2SetBoolean",
            Function::SetString => "fmi2SetString",
            Function::GetFMUstate => "fmi2GetFMUstate",
            Function::SetFMUstate => "fmi2SetFMUstate",
            Function::FreeFMUstate => "fmi2FreeFMUstate",
            Function::SerializedFMUstateSize => "fmi2SerializedFMUstateSize",
            Function::SerializeFMUstate => "fmi2SerializeFMUstate",
            Function::DeSerializeFMUstate => "fmi2DeSerializeFMUstate",
            Function::GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            Function::SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            Function::GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            Function::DoStep => "fmi2DoStep",
            Function::CancelStep => "fmi2CancelStep",
            Function::GetStatus => "fmi2GetStatus",
            Function::GetRealStatus => "fmi2GetRealStatus",
            Function::GetIntegerStatus => "fmi2GetIntegerStatus",
            Function::GetBooleanStatus => "fmi2GetBooleanStatus",
            Function::GetStringStatus => "fmi2GetStringStatus",
        }
    }

    /// The call-sequence table: the mask of states ([`ModelState::bit`]) in which the function
    /// may be called, after the FMI 2.0 Co-Simulation state machine and the Reference FMUs.
    ///
    /// Two choices where the standard's table and text differ: `fmi2FreeInstance` is allowed
    /// in `Fatal` (so the importer can release the memory), and the FMU-state functions are
    /// allowed in `Error` (the standard's text on `fmi2Error` says the simulation may be
    /// restarted from a stored FMU state with `fmi2SetFMUstate`).
    pub fn allowed_states(self) -> u16 {
        match self {
            Function::GetTypesPlatform | Function::GetVersion => {
                LIVE | states(&[S::StartAndEnd, S::StepInProgress])
            }
            Function::SetDebugLogging => LIVE | S::StepInProgress.bit(),
            Function::Instantiate => S::StartAndEnd.bit(),
            Function::FreeInstance => LIVE | S::Fatal.bit(),
            Function::SetupExperiment | Function::EnterInitializationMode => S::Instantiated.bit(),
            Function::ExitInitializationMode => S::InitializationMode.bit(),
            Function::Terminate => states(&[S::StepComplete, S::StepFailed]),
            Function::Reset => LIVE,
            Function::GetReal
            | Function::GetInteger
            | Function::GetBoolean
            | Function::GetString
            | Function::GetDirectionalDerivative => GETTERS,
            Function::SetReal
            | Function::SetInteger
            | Function::SetBoolean
            | Function::SetString
            | Function::SetRealInputDerivatives => SETTERS,
            Function::GetFMUstate
            | Function::SetFMUstate
            | Function::FreeFMUstate
            | Function::SerializedFMUstateSize
            | Function::SerializeFMUstate
            | Function::DeSerializeFMUstate => LIVE,
            Function::GetRealOutputDerivatives => states(&[
                S::StepComplete,
                S::StepFailed,
                S::StepCanceled,
                S::Terminated,
                S::Error,
            ]),
            Function::DoStep => S::StepComplete.bit(),
            Function::CancelStep => S::StepInProgress.bit(),
            Function::GetStatus
            | Function::GetRealStatus
            | Function::GetIntegerStatus
            | Function::GetBooleanStatus
            | Function::GetStringStatus => STATUS_QUERIES,
        }
    }

    pub fn is_allowed_in(self, state: ModelState) -> bool {
        self.allowed_states() & state.bit() != 0
    }
}

impl fmt::Display for Function {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The standard's table, written out independently of [`Function::allowed_states`]:
    /// for each function, the states (as initials) in which it may be called.
    /// I=Instantiated N=InitializationMode C=StepComplete P=StepInProgress F=StepFailed
    /// X=StepCanceled T=Terminated E=Error Z=Fatal S=StartAndEnd
    const EXPECTED: [(&str, &str); 34] = [
        ("fmi2GetTypesPlatform", "S I N C P F X T E"),
        ("fmi2GetVersion", "S I N C P F X T E"),
        ("fmi2SetDebugLogging", "I N C P F X T E"),
        ("fmi2Instantiate", "S"),
        ("fmi2FreeInstance", "I N C F X T E Z"),
        ("fmi2SetupExperiment", "I"),
        ("fmi2EnterInitializationMode", "I"),
        ("fmi2ExitInitializationMode", "N"),
        ("fmi2Terminate", "C F"),
        ("fmi2Reset", "I N C F X T E"),
        ("fmi2GetReal", "N C F X T E"),
        ("fmi2GetInteger", "N C F X T E"),
        ("fmi2GetBoolean", "N C F X T E"),
        ("fmi2GetString", "N C F X T E"),
        ("fmi2SetReal", "I N C"),
        ("fmi2SetInteger", "I N C"),
        ("fmi2SetBoolean", "I N C"),
        ("fmi2SetString", "I N C"),
        ("fmi2GetFMUstate", "I N C F X T E"),
        ("fmi2SetFMUstate", "I N C F X T E"),
        ("fmi2FreeFMUstate", "I N C F X T E"),
        ("fmi2SerializedFMUstateSize", "I N C F X T E"),
        ("fmi2SerializeFMUstate", "I N C F X T E"),
        ("fmi2DeSerializeFMUstate", "I N C F X T E"),
        ("fmi2GetDirectionalDerivative", "N C F X T E"),
        ("fmi2SetRealInputDerivatives", "I N C"),
        ("fmi2GetRealOutputDerivatives", "C F X T E"),
        ("fmi2DoStep", "C"),
        ("fmi2CancelStep", "P"),
        ("fmi2GetStatus", "C P F T"),
        ("fmi2GetRealStatus", "C P F T"),
        ("fmi2GetIntegerStatus", "C P F T"),
        ("fmi2GetBooleanStatus", "C P F T"),
        ("fmi2GetStringStatus", "C P F T"),
    ];

    fn initial(state: ModelState) -> &'static str {
        match state {
            ModelState::StartAndEnd => "S",
            ModelState::Instantiated => "I",
            ModelState::InitializationMode => "N",
            ModelState::StepComplete => "C",
            ModelState::StepInProgress => "P",
            ModelState::StepFailed => "F",
            ModelState::StepCanceled => "X",
            ModelState::Terminated => "T",
            ModelState::Error => "E",
            ModelState::Fatal => "Z",
        }
    }

    #[test]
    fn call_sequence_table_matches_the_standard() {
        assert_eq!(Function::ALL.len(), EXPECTED.len());
        for (function, (name, allowed)) in Function::ALL.into_iter().zip(EXPECTED) {
            assert_eq!(function.name(), name);
            let allowed: Vec<&str> = allowed.split(' ').collect();
            for state in ModelState::ALL {
                assert_eq!(
                    function.is_allowed_in(state),
                    allowed.contains(&initial(state)),
                    "{name} in {state}"
                );
            }
        }
    }
}
