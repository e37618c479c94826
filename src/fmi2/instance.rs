//! One FMU instance in safe Rust: the call-sequence state machine of FMI 2.0 Co-Simulation,
//! the checks every call makes before it reaches the [`Slave`], logging, the mapping of
//! errors to `fmi2Status`, and FMU states with their serialized form.
//!
//! Every public method of [`Instance`] is one FMI function. It first checks the
//! [call-sequence table](Function::allowed_states), then its arguments, then calls the slave.
//! A failure is logged through the importer's logger (with the message as the single argument
//! of a constant `"%s"` format, see `ffi.rs`) and moves the instance to [`ModelState::Error`]
//! (`fmi2Error`) or [`ModelState::Fatal`] (`fmi2Fatal`):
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
//! Logging: messages of status `fmi2Warning`, `fmi2Discard`, `fmi2Error` and `fmi2Fatal`
//! (categories `logStatusWarning` and `logStatusError`) are always passed to the logger,
//! whatever the debug-logging settings: the standard (section 2.1.3) defines those statuses as
//! "function logger was called in the FMU" and leaves it to the logger not to show a discard
//! message when logging is off. The debug categories `logEvents` (what the model reports,
//! state transitions) and `logAll` (every FMI call with its arguments) are passed only while
//! enabled: all of them when `fmi2Instantiate` gets `loggingOn = fmi2True`, none when it gets
//! `fmi2False`, and then as `fmi2SetDebugLogging` sets them (no categories: every category to
//! `loggingOn`; otherwise only the named ones). `fmi2SetDebugLogging` accepts the two status
//! categories too, but they cannot be switched off.

use std::any::Any;
use std::collections::HashMap;
use std::ffi::{CStr, CString, c_char};
use std::fmt;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

use super::slave::{
    Causality, ModelDescription, Slave, SlaveError, SlaveFactory, Variability, Variable,
    VariableType,
};
use super::types::{fmi2Boolean, fmi2False, fmi2Status, fmi2StatusKind, fmi2True, fmi2Type};
use super::xml::{causality_name, check_description, type_name, variability_name};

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
    fn from_saved_code(code: u8) -> Option<ModelState> {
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
const fn states(list: &[ModelState]) -> u16 {
    let mut mask = 0;
    let mut i = 0;
    while i < list.len() {
        mask |= list[i].bit();
        i += 1;
    }
    mask
}

use ModelState as S;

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
const SETTERS: u16 = states(&[S::Instantiated, S::InitializationMode, S::StepComplete]);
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

/// Log categories, listed in `<LogCategories>` of `modelDescription.xml`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogCategory {
    StatusError = 0,
    StatusWarning = 1,
    Events = 2,
    All = 3,
}

impl LogCategory {
    pub const ALL: [LogCategory; 4] = [
        LogCategory::StatusError,
        LogCategory::StatusWarning,
        LogCategory::Events,
        LogCategory::All,
    ];

    /// The category name passed to the logger and to `fmi2SetDebugLogging`.
    pub fn name(self) -> &'static str {
        match self {
            LogCategory::StatusError => "logStatusError",
            LogCategory::StatusWarning => "logStatusWarning",
            LogCategory::Events => "logEvents",
            LogCategory::All => "logAll",
        }
    }

    /// The name as a C string, for the logger callback.
    pub fn c_name(self) -> &'static CStr {
        match self {
            LogCategory::StatusError => c"logStatusError",
            LogCategory::StatusWarning => c"logStatusWarning",
            LogCategory::Events => c"logEvents",
            LogCategory::All => c"logAll",
        }
    }

    /// The description written to `modelDescription.xml`.
    pub fn description(self) -> &'static str {
        match self {
            LogCategory::StatusError => {
                "Calls that return fmi2Error or fmi2Fatal, with the reason (always logged)"
            }
            LogCategory::StatusWarning => {
                "Calls that return fmi2Warning or fmi2Discard, with the reason (always logged)"
            }
            LogCategory::Events => "Messages of the model and state transitions of the instance",
            LogCategory::All => "Every FMI function call with its arguments",
        }
    }

    pub fn from_name(name: &str) -> Option<LogCategory> {
        LogCategory::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// Where an instance's messages go: the importer's logger callback (`ffi.rs`), or a recorder
/// in tests. The sink knows the instance name and the component environment.
pub trait LogSink {
    fn log(&self, status: fmi2Status, category: LogCategory, message: &str);
}

/// Why an FMI call failed. The message names the function and the offending value; the
/// status is [`InstanceError::status`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InstanceError {
    #[error("{function}: Illegal call sequence.")]
    IllegalCallSequence {
        function: Function,
        state: ModelState,
    },
    #[error("{function}: {message}")]
    InvalidArgument {
        function: &'static str,
        message: String,
    },
    #[error(
        "{function}: unknown value reference {value_reference}: no {variable_type} variable has it."
    )]
    UnknownValueReference {
        function: &'static str,
        variable_type: &'static str,
        value_reference: u32,
    },
    #[error(
        "{function}: variable {name} (vr {value_reference}) with causality {causality} and variability {variability} cannot be set in state {state}."
    )]
    NotSettable {
        function: &'static str,
        name: String,
        value_reference: u32,
        causality: &'static str,
        variability: &'static str,
        state: ModelState,
    },
    #[error(
        "{function}: value {value:?} for variable {name} (vr {value_reference}) is not a finite number."
    )]
    NonFiniteReal {
        function: &'static str,
        name: String,
        value_reference: u32,
        value: f64,
    },
    #[error(
        "fmi2DoStep: currentCommunicationPoint = {current_communication_point:?} is not the time of the instance, {time:?}."
    )]
    CommunicationPointMismatch {
        current_communication_point: f64,
        time: f64,
    },
    #[error("fmi2DoStep: communication step size must be finite and > 0 but was {step:?}.")]
    NonPositiveStep { step: f64 },
    #[error(
        "fmi2DoStep: the step from {current_communication_point:?} over {step:?} ends at {end:?}, after the stop time {stop_time:?} given to fmi2SetupExperiment."
    )]
    BeyondStopTime {
        current_communication_point: f64,
        step: f64,
        end: f64,
        stop_time: f64,
    },
    #[error("{function}: {reason}")]
    Unsupported {
        function: &'static str,
        reason: &'static str,
    },
    #[error(
        "fmi2SetDebugLogging: unknown log category \"{category}\"; the categories are logStatusError, logStatusWarning, logEvents and logAll."
    )]
    UnknownLogCategory { category: String },
    #[error("{function}: {error}")]
    InvalidFmuState {
        function: &'static str,
        error: StateDecodeError,
    },
    #[error(
        "{function}: the FMU state belongs to model {found_model:?} (GUID {found_guid:?}), not to this instance's model {expected_model:?} (GUID {expected_guid:?})."
    )]
    ForeignFmuState {
        function: &'static str,
        found_model: String,
        found_guid: String,
        expected_model: String,
        expected_guid: String,
    },
    #[error("{function}: {error}")]
    Slave {
        function: &'static str,
        error: SlaveError,
    },
    #[error("{function}: internal error (panic): {message}")]
    Panic {
        function: &'static str,
        message: String,
    },
}

impl InstanceError {
    /// The one place where an error becomes an FMI status: `fmi2Fatal` for a fatal slave
    /// error or a panic, `fmi2Error` for everything else.
    pub fn status(&self) -> fmi2Status {
        match self {
            InstanceError::Slave {
                error: SlaveError::Fatal(_),
                ..
            }
            | InstanceError::Panic { .. } => fmi2Status::fmi2Fatal,
            _ => fmi2Status::fmi2Error,
        }
    }
}

/// Why serialized FMU-state bytes were rejected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StateDecodeError {
    #[error(
        "the serialized FMU state is truncated: it has {length} bytes but its fields need at least {needed}."
    )]
    Truncated { length: usize, needed: usize },
    #[error(
        "the bytes are not a serialized FMU state of this FMU (they do not start with \"KEDFMU\")."
    )]
    NotAnFmuState,
    #[error(
        "the serialized FMU state has format version {found}; this FMU reads version {supported}."
    )]
    UnsupportedVersion { found: u32, supported: u32 },
    #[error("the serialized FMU state is corrupted: {reason}.")]
    Corrupted { reason: String },
}

/// Magic bytes at the start of a serialized FMU state.
pub const STATE_MAGIC: &[u8; 6] = b"KEDFMU";
/// Version of the serialized FMU-state format written and read by this FMU.
pub const STATE_FORMAT_VERSION: u32 = 1;
/// Tag in every [`FmuState`] made here, checked when the importer hands one back.
const FMU_STATE_TAG: u64 = u64::from_le_bytes(*b"KEDstate");

/// 64-bit FNV-1a hash.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, &byte| {
        (hash ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// A saved FMU state (`fmi2FMUstate` points to one on the heap): the instance-layer state and
/// the slave's [`Slave::snapshot`].
///
/// Serialized form (all integers little-endian, `f64` as its IEEE-754 bits):
///
/// ```text
///  "KEDFMU"                 6 bytes   magic
///  format version           u32       = STATE_FORMAT_VERSION
///  GUID                     u32 length + UTF-8 bytes
///  model identifier         u32 length + UTF-8 bytes
///  instance state           u8        ModelState discriminant
///  time                     f64  [s]
///  start time               f64  [s]
///  stop time                u8 defined (0/1) + f64 [s] (0 when undefined)
///  tolerance                u8 defined (0/1) + f64     (0 when undefined)
///  slave bytes              u64 length + bytes
///  checksum                 u64       FNV-1a 64 of every byte before it
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct FmuState {
    tag: u64,
    guid: String,
    model_identifier: String,
    state: ModelState,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    tolerance: Option<f64>,
    slave: Vec<u8>,
}

impl FmuState {
    /// Whether this value was made by this FMU (a best-effort check on pointers handed back
    /// by the importer).
    pub fn has_valid_tag(&self) -> bool {
        self.tag == FMU_STATE_TAG
    }

    pub fn guid(&self) -> &str {
        &self.guid
    }

    pub fn model_identifier(&self) -> &str {
        &self.model_identifier
    }

    pub fn state(&self) -> ModelState {
        self.state
    }

    /// \[s\]
    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn slave_bytes(&self) -> &[u8] {
        &self.slave
    }

    /// The serialized form (see the type's documentation).
    pub fn encode(&self) -> Vec<u8> {
        self.encode_with_version(STATE_FORMAT_VERSION)
    }

    fn encode_with_version(&self, version: u32) -> Vec<u8> {
        fn string(out: &mut Vec<u8>, text: &str) {
            // Strings longer than 4 GiB cannot occur in a model description; saturating keeps
            // the encoder total and the decoder then rejects the blob.
            let length = u32::try_from(text.len()).unwrap_or(u32::MAX);
            out.extend_from_slice(&length.to_le_bytes());
            out.extend_from_slice(text.as_bytes());
        }
        fn optional(out: &mut Vec<u8>, value: Option<f64>) {
            out.push(u8::from(value.is_some()));
            out.extend_from_slice(&value.unwrap_or(0.0).to_bits().to_le_bytes());
        }
        let mut out = Vec::with_capacity(
            64 + self.guid.len() + self.model_identifier.len() + self.slave.len(),
        );
        out.extend_from_slice(STATE_MAGIC);
        out.extend_from_slice(&version.to_le_bytes());
        string(&mut out, &self.guid);
        string(&mut out, &self.model_identifier);
        out.push(self.state as u8);
        out.extend_from_slice(&self.time.to_bits().to_le_bytes());
        out.extend_from_slice(&self.start_time.to_bits().to_le_bytes());
        optional(&mut out, self.stop_time);
        optional(&mut out, self.tolerance);
        out.extend_from_slice(&(self.slave.len() as u64).to_le_bytes());
        out.extend_from_slice(&self.slave);
        let checksum = fnv1a64(&out);
        out.extend_from_slice(&checksum.to_le_bytes());
        out
    }

    /// Reads the serialized form. Rejects, never panics on, and never reads past the end of,
    /// truncated, foreign, wrong-version or corrupted bytes.
    pub fn decode(bytes: &[u8]) -> Result<FmuState, StateDecodeError> {
        let mut reader = Reader { bytes, position: 0 };
        let magic_length = STATE_MAGIC.len().min(bytes.len());
        if bytes[..magic_length] != STATE_MAGIC[..magic_length] {
            return Err(StateDecodeError::NotAnFmuState);
        }
        reader.take(STATE_MAGIC.len())?;
        let version = reader.u32()?;
        if version != STATE_FORMAT_VERSION {
            return Err(StateDecodeError::UnsupportedVersion {
                found: version,
                supported: STATE_FORMAT_VERSION,
            });
        }
        let guid = reader.string("GUID")?;
        let model_identifier = reader.string("model identifier")?;
        let code = reader.u8()?;
        let time = reader.f64()?;
        let start_time = reader.f64()?;
        let stop_time = reader.optional_f64("stop time")?;
        let tolerance = reader.optional_f64("tolerance")?;
        let slave_length = reader.u64()?;
        let slave_length = usize::try_from(slave_length).unwrap_or(usize::MAX);
        let slave = reader.take(slave_length)?.to_vec();
        let body_length = reader.position;
        let checksum = reader.u64()?;
        if reader.position != bytes.len() {
            return Err(StateDecodeError::Corrupted {
                reason: format!(
                    "{} bytes follow the checksum",
                    bytes.len() - reader.position
                ),
            });
        }
        if checksum != fnv1a64(&bytes[..body_length]) {
            return Err(StateDecodeError::Corrupted {
                reason: "the checksum does not match".to_owned(),
            });
        }
        let state =
            ModelState::from_saved_code(code).ok_or_else(|| StateDecodeError::Corrupted {
                reason: format!("{code} is not the code of a state an FMU state can hold"),
            })?;
        Ok(FmuState {
            tag: FMU_STATE_TAG,
            guid,
            model_identifier,
            state,
            time,
            start_time,
            stop_time,
            tolerance,
            slave,
        })
    }
}

/// Bounds-checked little-endian reads.
struct Reader<'a> {
    bytes: &'a [u8],
    position: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, length: usize) -> Result<&'a [u8], StateDecodeError> {
        let end = self.position.saturating_add(length);
        if end > self.bytes.len() {
            return Err(StateDecodeError::Truncated {
                length: self.bytes.len(),
                needed: end,
            });
        }
        let slice = &self.bytes[self.position..end];
        self.position = end;
        Ok(slice)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], StateDecodeError> {
        let mut array = [0; N];
        array.copy_from_slice(self.take(N)?);
        Ok(array)
    }

    fn u8(&mut self) -> Result<u8, StateDecodeError> {
        Ok(self.array::<1>()?[0])
    }

    fn u32(&mut self) -> Result<u32, StateDecodeError> {
        Ok(u32::from_le_bytes(self.array()?))
    }

    fn u64(&mut self) -> Result<u64, StateDecodeError> {
        Ok(u64::from_le_bytes(self.array()?))
    }

    fn f64(&mut self) -> Result<f64, StateDecodeError> {
        Ok(f64::from_bits(self.u64()?))
    }

    fn string(&mut self, what: &str) -> Result<String, StateDecodeError> {
        let length = usize::try_from(self.u32()?).unwrap_or(usize::MAX);
        let bytes = self.take(length)?;
        String::from_utf8(bytes.to_vec()).map_err(|_| StateDecodeError::Corrupted {
            reason: format!("the {what} is not UTF-8"),
        })
    }

    fn optional_f64(&mut self, what: &str) -> Result<Option<f64>, StateDecodeError> {
        let defined = self.u8()?;
        let value = self.f64()?;
        match defined {
            0 => Ok(None),
            1 => Ok(Some(value)),
            other => Err(StateDecodeError::Corrupted {
                reason: format!("the {what} flag is {other}, not 0 or 1"),
            }),
        }
    }
}

/// The file-system path of an `fmuResourceLocation` URI. Accepts `file:///abs/path`,
/// `file:/abs/path` and `file://localhost/abs/path` (percent-decoded; on Windows also
/// `file:///C:/path`), and a plain absolute path as some importers pass it.
pub fn resource_path_from_uri(uri: &str) -> Result<PathBuf, String> {
    let path = match uri.get(..5) {
        Some(scheme) if scheme.eq_ignore_ascii_case("file:") => {
            let rest = &uri[5..];
            match rest.strip_prefix("//") {
                Some(after_authority) => {
                    let slash = after_authority.find('/').ok_or_else(|| {
                        "a file URI needs an absolute path after the host".to_owned()
                    })?;
                    let host = &after_authority[..slash];
                    if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
                        return Err(format!(
                            "host \"{host}\" is not supported (only an empty host or localhost)"
                        ));
                    }
                    percent_decode(&after_authority[slash..])?
                }
                None if rest.starts_with('/') => percent_decode(rest)?,
                None => return Err("a file URI needs an absolute path".to_owned()),
            }
        }
        _ if uri.starts_with('/') => uri.to_owned(),
        _ => {
            return Err(
                "only file URIs (file:///path, file:/path, file://localhost/path) are supported"
                    .to_owned(),
            );
        }
    };
    let path = if cfg!(windows) {
        let bytes = path.as_bytes();
        if bytes.len() >= 3
            && bytes[0] == b'/'
            && bytes[1].is_ascii_alphabetic()
            && bytes[2] == b':'
        {
            path[1..].to_owned()
        } else {
            path
        }
    } else {
        path
    };
    Ok(PathBuf::from(path))
}

/// Decodes `%XX` escapes; a `%` not followed by two hex digits stays as it is.
fn percent_decode(text: &str) -> Result<String, String> {
    fn hex(byte: u8) -> Option<u8> {
        char::from(byte).to_digit(16).map(|d| d as u8)
    }
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let escape = match bytes[i] {
            b'%' => bytes
                .get(i + 1)
                .copied()
                .and_then(hex)
                .zip(bytes.get(i + 2).copied().and_then(hex)),
            _ => None,
        };
        match escape {
            Some((high, low)) => {
                out.push(high << 4 | low);
                i += 3;
            }
            None => {
                out.push(bytes[i]);
                i += 1;
            }
        }
    }
    String::from_utf8(out).map_err(|_| "the decoded path is not UTF-8".to_owned())
}

/// The message of a panic payload.
pub fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(text) = payload.downcast_ref::<&str>() {
        (*text).to_owned()
    } else if let Some(text) = payload.downcast_ref::<String>() {
        text.clone()
    } else {
        "unknown panic payload".to_owned()
    }
}

fn type_slot(variable_type: VariableType) -> usize {
    match variable_type {
        VariableType::Real => 0,
        VariableType::Integer => 1,
        VariableType::Boolean => 2,
        VariableType::String => 3,
    }
}

/// Relative 1e-9 (of at least 1 s) plus absolute 1e-12 s: what two clocks that add the same
/// steps in a different order may differ by.
fn time_tolerance(time: f64) -> f64 {
    1e-9 * time.abs().max(1.0) + 1e-12
}

/// A C string argument for the `logAll` trace: quoted, or `NULL`.
fn c_string_argument(text: Option<&CStr>) -> String {
    text.map_or_else(|| "NULL".to_owned(), |t| format!("{t:?}"))
}

/// C string arguments for the `logAll` trace, separated by commas.
fn c_string_list(list: &[Option<&CStr>]) -> String {
    list.iter()
        .map(|text| c_string_argument(*text))
        .collect::<Vec<_>>()
        .join(", ")
}

/// An optional Real argument for the `logAll` trace: the value, or `undefined`.
fn optional_real(value: Option<f64>) -> String {
    value.map_or_else(|| "undefined".to_owned(), |v| format!("{v:?}"))
}

fn boolean(value: bool) -> fmi2Boolean {
    if value { fmi2True } else { fmi2False }
}

fn ok(result: Result<(), fmi2Status>) -> fmi2Status {
    result.err().unwrap_or(fmi2Status::fmi2OK)
}

/// Whether a variable may be set in a state: fixed parameters in `Instantiated` and
/// `InitializationMode`; tunable parameters and inputs also in `StepComplete`; nothing else
/// ever (outputs, calculated parameters, locals, the independent variable, constants).
fn check_settable(
    function: Function,
    variable: &Variable,
    state: ModelState,
) -> Result<(), InstanceError> {
    let allowed = match (variable.causality, variable.variability) {
        (Causality::Parameter, Variability::Fixed) => {
            states(&[S::Instantiated, S::InitializationMode])
        }
        (Causality::Parameter, Variability::Tunable) | (Causality::Input, _) => SETTERS,
        _ => 0,
    };
    if allowed & state.bit() != 0 {
        Ok(())
    } else {
        Err(InstanceError::NotSettable {
            function: function.name(),
            name: variable.name.clone(),
            value_reference: variable.value_reference,
            causality: causality_name(variable.causality),
            variability: variability_name(variable.variability),
            state,
        })
    }
}

fn lengths_match(function: Function, nvr: usize, values: usize) -> Result<(), InstanceError> {
    if nvr == values {
        Ok(())
    } else {
        Err(InstanceError::InvalidArgument {
            function: function.name(),
            message: format!("{nvr} value references but {values} values."),
        })
    }
}

fn slave_error(function: Function) -> impl FnOnce(SlaveError) -> InstanceError {
    move |error| InstanceError::Slave {
        function: function.name(),
        error,
    }
}

/// One FMU instance: the [`Slave`] behind it, the call-sequence state and the data the FMI
/// layer keeps itself (time, stop time, log settings, the strings handed out by
/// `fmi2GetString`).
pub struct Instance {
    name: String,
    logger: Box<dyn LogSink>,
    /// Indexed by `LogCategory as usize`.
    logging: [bool; 4],
    slave: Box<dyn Slave>,
    guid: String,
    model_identifier: String,
    /// Value reference -> index into the variable table, one map per type.
    index: [HashMap<u32, usize>; 4],
    state: ModelState,
    /// \[s\]
    time: f64,
    /// \[s\]
    start_time: f64,
    /// \[s\]
    stop_time: Option<f64>,
    tolerance: Option<f64>,
    /// The strings of the last `fmi2GetString`, valid until the next one.
    strings: Vec<CString>,
}

impl Instance {
    /// `fmi2Instantiate`. Logs through `logger` and returns `None` when the type is not
    /// Co-Simulation, an argument is NULL or invalid, the factory fails (for example on a
    /// GUID mismatch or missing resources) or the model's variable table breaks the
    /// standard's rules. An unusable `resource_location` is logged as a warning and the
    /// factory gets `None`, as for a NULL location: the factory decides.
    pub fn instantiate(
        instance_name: Option<&CStr>,
        fmu_type: fmi2Type,
        guid: Option<&CStr>,
        resource_location: Option<&CStr>,
        logging_on: bool,
        logger: Box<dyn LogSink>,
        factory: SlaveFactory,
    ) -> Option<Instance> {
        let fail = |message: String| {
            logger.log(
                fmi2Status::fmi2Error,
                LogCategory::StatusError,
                &format!("fmi2Instantiate: {message}"),
            );
            None
        };
        if logging_on {
            logger.log(
                fmi2Status::fmi2OK,
                LogCategory::All,
                &format!(
                    "fmi2Instantiate(instanceName = {}, fmuType = {}, fmuGUID = {}, fmuResourceLocation = {})",
                    c_string_argument(instance_name),
                    fmu_type.0,
                    c_string_argument(guid),
                    c_string_argument(resource_location),
                ),
            );
        }
        let name = match instance_name.map(CStr::to_str) {
            None => return fail("Invalid argument instanceName = NULL.".to_owned()),
            Some(Err(_)) => return fail("instanceName is not UTF-8.".to_owned()),
            Some(Ok(name)) if name.trim().is_empty() => {
                return fail("instanceName must not be empty.".to_owned());
            }
            Some(Ok(name)) => name.to_owned(),
        };
        if fmu_type == fmi2Type::fmi2ModelExchange {
            return fail(
                "this FMU implements FMI 2.0 Co-Simulation only; fmuType = fmi2ModelExchange is not supported."
                    .to_owned(),
            );
        } else if fmu_type != fmi2Type::fmi2CoSimulation {
            return fail(format!(
                "fmuType = {} is neither fmi2ModelExchange (0) nor fmi2CoSimulation (1).",
                fmu_type.0
            ));
        }
        let guid = match guid.map(CStr::to_str) {
            None => return fail("Invalid argument fmuGUID = NULL.".to_owned()),
            Some(Err(_)) => return fail("fmuGUID is not UTF-8.".to_owned()),
            Some(Ok(guid)) => guid.to_owned(),
        };
        let resources = match resource_location.map(CStr::to_str) {
            None => None,
            Some(Ok("")) => None,
            Some(Ok(uri)) => match resource_path_from_uri(uri) {
                Ok(path) => Some(path),
                Err(reason) => {
                    logger.log(
                        fmi2Status::fmi2Warning,
                        LogCategory::StatusWarning,
                        &format!(
                            "fmi2Instantiate: ignoring fmuResourceLocation \"{uri}\": {reason}."
                        ),
                    );
                    None
                }
            },
            Some(Err(_)) => {
                logger.log(
                    fmi2Status::fmi2Warning,
                    LogCategory::StatusWarning,
                    "fmi2Instantiate: ignoring fmuResourceLocation: it is not UTF-8.",
                );
                None
            }
        };
        let slave = match factory(&guid, resources.as_deref()) {
            Ok(slave) => slave,
            Err(error) => return fail(error.to_string()),
        };
        let description = slave.description();
        if description.guid != guid {
            return fail(format!(
                "GUID mismatch: the importer passed {guid:?} but the model has {:?}.",
                description.guid
            ));
        }
        if let Err(problems) = check_description(description) {
            return fail(format!(
                "the model's variable table breaks the FMI 2.0 rules: {problems}."
            ));
        }
        let mut index: [HashMap<u32, usize>; 4] = Default::default();
        for (position, variable) in description.variables.iter().enumerate() {
            index[type_slot(variable.variable_type)].insert(variable.value_reference, position);
        }
        let model_identifier = description.model_identifier.clone();
        Some(Instance {
            name,
            logger,
            logging: [logging_on; 4],
            slave,
            guid,
            model_identifier,
            index,
            state: ModelState::Instantiated,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            tolerance: None,
            strings: Vec::new(),
        })
    }

    /// The instance name given to `fmi2Instantiate`.
    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn state(&self) -> ModelState {
        self.state
    }

    /// Time of the last communication point \[s\].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Stop time given to `fmi2SetupExperiment`, if any \[s\].
    pub fn stop_time(&self) -> Option<f64> {
        self.stop_time
    }

    /// Tolerance given to `fmi2SetupExperiment`, if any (the [`Slave`] API has no place for
    /// it; it is kept in the FMU state).
    pub fn tolerance(&self) -> Option<f64> {
        self.tolerance
    }

    pub fn description(&self) -> &ModelDescription {
        self.slave.description()
    }

    /// Whether messages of a category are currently enabled by the debug-logging settings
    /// (`logStatusError` and `logStatusWarning` messages are logged regardless).
    pub fn is_logged(&self, category: LogCategory) -> bool {
        self.logging[category as usize]
    }

    /// The strings handed out by the last `fmi2GetString`.
    pub fn string_buffer(&self) -> &[CString] {
        &self.strings
    }

    // ---------------------------------------------------------------------------------------
    // Helpers: the call-sequence check, failure handling, logging.

    /// Checks the call-sequence table, then runs `body`; a failure is logged and moves the
    /// instance to `Error` or `Fatal`.
    fn call<T>(
        &mut self,
        function: Function,
        body: impl FnOnce(&mut Self) -> Result<T, InstanceError>,
    ) -> Result<T, fmi2Status> {
        if !function.is_allowed_in(self.state) {
            return Err(self.fail(InstanceError::IllegalCallSequence {
                function,
                state: self.state,
            }));
        }
        body(self).map_err(|error| self.fail(error))
    }

    /// Logs `error` and moves to the state its status implies; `Fatal` is never left.
    fn fail(&mut self, error: InstanceError) -> fmi2Status {
        let status = error.status();
        let mut message = error.to_string();
        if let InstanceError::IllegalCallSequence {
            function: Function::CancelStep,
            ..
        } = &error
        {
            message.push_str(
                " fmi2DoStep of this FMU is synchronous and never returns fmi2Pending, so there is never a step to cancel.",
            );
        }
        self.logger.log(status, LogCategory::StatusError, &message);
        if let InstanceError::IllegalCallSequence { function, state } = &error {
            self.event(&format!("{function} is not allowed in state {state}"));
        }
        self.state = if status == fmi2Status::fmi2Fatal || self.state == ModelState::Fatal {
            ModelState::Fatal
        } else {
            ModelState::Error
        };
        status
    }

    /// Logs an FMI call with its arguments (category `logAll`).
    fn trace(&self, function: Function, arguments: fmt::Arguments<'_>) {
        if self.is_logged(LogCategory::All) {
            self.logger.log(
                fmi2Status::fmi2OK,
                LogCategory::All,
                &format!("{}({arguments})", function.name()),
            );
        }
    }

    /// Logs a message of the model or a state transition (category `logEvents`).
    fn event(&self, message: &str) {
        if self.is_logged(LogCategory::Events) {
            self.logger
                .log(fmi2Status::fmi2OK, LogCategory::Events, message);
        }
    }

    /// Answers `fmi2Discard` with a logged explanation (category `logStatusWarning`). The
    /// state does not change.
    fn discard(&self, function: Function, message: &str) -> fmi2Status {
        self.logger.log(
            fmi2Status::fmi2Discard,
            LogCategory::StatusWarning,
            &format!("{}: {message}", function.name()),
        );
        fmi2Status::fmi2Discard
    }

    fn variable(
        &self,
        function: Function,
        variable_type: VariableType,
        value_reference: u32,
    ) -> Result<&Variable, InstanceError> {
        self.index[type_slot(variable_type)]
            .get(&value_reference)
            .map(|&position| &self.slave.description().variables[position])
            .ok_or(InstanceError::UnknownValueReference {
                function: function.name(),
                variable_type: type_name(variable_type),
                value_reference,
            })
    }

    fn get_values<T>(
        &mut self,
        function: Function,
        variable_type: VariableType,
        value_references: &[u32],
        values: &mut [T],
        get: impl Fn(&dyn Slave, u32) -> Result<T, SlaveError>,
    ) -> Result<(), fmi2Status> {
        self.call(function, |instance| {
            lengths_match(function, value_references.len(), values.len())?;
            for (&value_reference, value) in value_references.iter().zip(values.iter_mut()) {
                instance.variable(function, variable_type, value_reference)?;
                *value =
                    get(instance.slave.as_ref(), value_reference).map_err(slave_error(function))?;
            }
            Ok(())
        })
    }

    /// Checks every value reference, settability and value first, then sets them in order.
    fn set_values<T: Copy>(
        &mut self,
        function: Function,
        variable_type: VariableType,
        value_references: &[u32],
        values: &[T],
        check: impl Fn(&Variable, T) -> Result<(), InstanceError>,
        set: impl Fn(&mut dyn Slave, u32, T) -> Result<(), SlaveError>,
    ) -> Result<(), fmi2Status> {
        self.call(function, |instance| {
            lengths_match(function, value_references.len(), values.len())?;
            for (&value_reference, &value) in value_references.iter().zip(values) {
                let variable = instance.variable(function, variable_type, value_reference)?;
                check_settable(function, variable, instance.state)?;
                check(variable, value)?;
            }
            for (&value_reference, &value) in value_references.iter().zip(values) {
                set(instance.slave.as_mut(), value_reference, value)
                    .map_err(slave_error(function))?;
            }
            Ok(())
        })
    }

    // ---------------------------------------------------------------------------------------
    // FMI functions.

    /// `fmi2SetDebugLogging`. `categories` holds the C strings (`None` for NULL).
    pub fn set_debug_logging(
        &mut self,
        logging_on: bool,
        categories: &[Option<&CStr>],
    ) -> fmi2Status {
        let function = Function::SetDebugLogging;
        self.trace(
            function,
            format_args!(
                "loggingOn = {logging_on}, categories = [{}]",
                c_string_list(categories)
            ),
        );
        ok(self.call(function, |instance| {
            let mut selected = Vec::with_capacity(categories.len());
            for (position, category) in categories.iter().enumerate() {
                let category = category.ok_or_else(|| InstanceError::InvalidArgument {
                    function: function.name(),
                    message: format!("Invalid argument categories[{position}] = NULL."),
                })?;
                let name = category.to_string_lossy();
                selected.push(LogCategory::from_name(&name).ok_or_else(|| {
                    InstanceError::UnknownLogCategory {
                        category: name.into_owned(),
                    }
                })?);
            }
            if selected.is_empty() {
                instance.logging = [logging_on; 4];
            } else {
                for category in selected {
                    instance.logging[category as usize] = logging_on;
                }
            }
            Ok(())
        }))
    }

    /// `fmi2SetupExperiment`: records the start time (the instance's time from now), the stop
    /// time and the tolerance; the slave gets them in `fmi2EnterInitializationMode`.
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> fmi2Status {
        let function = Function::SetupExperiment;
        self.trace(
            function,
            format_args!(
                "tolerance = {}, startTime = {start_time:?}, stopTime = {}",
                optional_real(tolerance),
                optional_real(stop_time)
            ),
        );
        ok(self.call(function, |instance| {
            let invalid = |message: String| InstanceError::InvalidArgument {
                function: function.name(),
                message,
            };
            if !start_time.is_finite() {
                return Err(invalid(format!(
                    "startTime = {start_time:?} is not finite."
                )));
            }
            if let Some(stop) = stop_time
                && !(stop.is_finite() && stop >= start_time)
            {
                return Err(invalid(format!(
                    "stopTime = {stop:?} must be finite and not before startTime = {start_time:?}."
                )));
            }
            if let Some(tolerance) = tolerance
                && !(tolerance.is_finite() && tolerance > 0.0)
            {
                return Err(invalid(format!(
                    "tolerance = {tolerance:?} must be finite and > 0."
                )));
            }
            instance.start_time = start_time;
            instance.time = start_time;
            instance.stop_time = stop_time;
            instance.tolerance = tolerance;
            Ok(())
        }))
    }

    /// `fmi2EnterInitializationMode`: passes the experiment to the slave.
    pub fn enter_initialization_mode(&mut self) -> fmi2Status {
        let function = Function::EnterInitializationMode;
        self.trace(function, format_args!(""));
        ok(self.call(function, |instance| {
            instance
                .slave
                .setup_experiment(instance.start_time, instance.stop_time)
                .map_err(slave_error(function))?;
            instance.state = ModelState::InitializationMode;
            instance.event("entered initialization mode");
            Ok(())
        }))
    }

    /// `fmi2ExitInitializationMode`: the slave builds its initial state; its messages go to
    /// `logEvents`.
    pub fn exit_initialization_mode(&mut self) -> fmi2Status {
        let function = Function::ExitInitializationMode;
        self.trace(function, format_args!(""));
        ok(self.call(function, |instance| {
            let messages = instance
                .slave
                .exit_initialization()
                .map_err(slave_error(function))?;
            for message in &messages {
                instance.event(message);
            }
            instance.state = ModelState::StepComplete;
            instance.event(&format!(
                "initialized at t = {:?} s; ready to step",
                instance.time
            ));
            Ok(())
        }))
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> fmi2Status {
        let function = Function::Terminate;
        self.trace(function, format_args!(""));
        ok(self.call(function, |instance| {
            instance.state = ModelState::Terminated;
            instance.event(&format!("terminated at t = {:?} s", instance.time));
            Ok(())
        }))
    }

    /// `fmi2Reset`: back to `Instantiated` with the start values.
    pub fn reset(&mut self) -> fmi2Status {
        let function = Function::Reset;
        self.trace(function, format_args!(""));
        ok(self.call(function, |instance| {
            instance.slave.reset().map_err(slave_error(function))?;
            instance.state = ModelState::Instantiated;
            instance.time = 0.0;
            instance.start_time = 0.0;
            instance.stop_time = None;
            instance.tolerance = None;
            instance.strings.clear();
            instance.event("reset to the start values");
            Ok(())
        }))
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, value_references: &[u32], values: &mut [f64]) -> fmi2Status {
        self.trace(Function::GetReal, format_args!("vr = {value_references:?}"));
        ok(self.get_values(
            Function::GetReal,
            VariableType::Real,
            value_references,
            values,
            |slave, vr| slave.get_real(vr),
        ))
    }

    /// `fmi2GetInteger`.
    pub fn get_integer(&mut self, value_references: &[u32], values: &mut [i32]) -> fmi2Status {
        self.trace(
            Function::GetInteger,
            format_args!("vr = {value_references:?}"),
        );
        ok(self.get_values(
            Function::GetInteger,
            VariableType::Integer,
            value_references,
            values,
            |slave, vr| slave.get_integer(vr),
        ))
    }

    /// `fmi2GetBoolean`: writes `fmi2True` / `fmi2False`.
    pub fn get_boolean(
        &mut self,
        value_references: &[u32],
        values: &mut [fmi2Boolean],
    ) -> fmi2Status {
        self.trace(
            Function::GetBoolean,
            format_args!("vr = {value_references:?}"),
        );
        ok(self.get_values(
            Function::GetBoolean,
            VariableType::Boolean,
            value_references,
            values,
            |slave, vr| slave.get_boolean(vr).map(boolean),
        ))
    }

    /// `fmi2GetString`: writes pointers into a buffer of the instance that stays valid until
    /// the next `fmi2GetString`, `fmi2Reset`, `fmi2SetFMUstate` or `fmi2FreeInstance`.
    pub fn get_string(
        &mut self,
        value_references: &[u32],
        values: &mut [*const c_char],
    ) -> fmi2Status {
        let function = Function::GetString;
        self.trace(function, format_args!("vr = {value_references:?}"));
        ok(self.call(function, |instance| {
            lengths_match(function, value_references.len(), values.len())?;
            let mut strings = Vec::with_capacity(value_references.len());
            for &value_reference in value_references {
                let variable =
                    instance.variable(function, VariableType::String, value_reference)?;
                let name = variable.name.clone();
                let text = instance
                    .slave
                    .get_string(value_reference)
                    .map_err(slave_error(function))?;
                strings.push(CString::new(text).map_err(|_| InstanceError::Slave {
                    function: function.name(),
                    error: SlaveError::error(format!(
                        "the value of {name} (vr {value_reference}) contains a NUL character"
                    )),
                })?);
            }
            instance.strings = strings;
            for (value, text) in values.iter_mut().zip(&instance.strings) {
                *value = text.as_ptr();
            }
            Ok(())
        }))
    }

    /// `fmi2SetReal`: rejects NaN and infinite values.
    pub fn set_real(&mut self, value_references: &[u32], values: &[f64]) -> fmi2Status {
        let function = Function::SetReal;
        self.trace(
            function,
            format_args!("vr = {value_references:?}, value = {values:?}"),
        );
        ok(self.set_values(
            function,
            VariableType::Real,
            value_references,
            values,
            |variable, value| {
                if value.is_finite() {
                    Ok(())
                } else {
                    Err(InstanceError::NonFiniteReal {
                        function: function.name(),
                        name: variable.name.clone(),
                        value_reference: variable.value_reference,
                        value,
                    })
                }
            },
            |slave, vr, value| slave.set_real(vr, value),
        ))
    }

    /// `fmi2SetInteger`.
    pub fn set_integer(&mut self, value_references: &[u32], values: &[i32]) -> fmi2Status {
        let function = Function::SetInteger;
        self.trace(
            function,
            format_args!("vr = {value_references:?}, value = {values:?}"),
        );
        ok(self.set_values(
            function,
            VariableType::Integer,
            value_references,
            values,
            |_, _| Ok(()),
            |slave, vr, value| slave.set_integer(vr, value),
        ))
    }

    /// `fmi2SetBoolean`: any non-zero value is true.
    pub fn set_boolean(&mut self, value_references: &[u32], values: &[fmi2Boolean]) -> fmi2Status {
        let function = Function::SetBoolean;
        self.trace(
            function,
            format_args!("vr = {value_references:?}, value = {values:?}"),
        );
        ok(self.set_values(
            function,
            VariableType::Boolean,
            value_references,
            values,
            |_, _| Ok(()),
            |slave, vr, value| slave.set_boolean(vr, value != fmi2False),
        ))
    }

    /// `fmi2SetString`. `values` holds the C strings (`None` for NULL, rejected).
    pub fn set_string(&mut self, value_references: &[u32], values: &[Option<&CStr>]) -> fmi2Status {
        let function = Function::SetString;
        self.trace(
            function,
            format_args!(
                "vr = {value_references:?}, value = [{}]",
                c_string_list(values)
            ),
        );
        ok(self.set_values(
            function,
            VariableType::String,
            value_references,
            values,
            |variable, value| {
                let invalid = |problem: &str| InstanceError::InvalidArgument {
                    function: function.name(),
                    message: format!(
                        "the value for variable {} (vr {}) is {problem}.",
                        variable.name, variable.value_reference
                    ),
                };
                match value {
                    None => Err(invalid("NULL")),
                    Some(text) if text.to_str().is_err() => Err(invalid("not UTF-8")),
                    Some(_) => Ok(()),
                }
            },
            |slave, vr, value| {
                let text = value.and_then(|v| v.to_str().ok()).unwrap_or_default();
                slave.set_string(vr, text)
            },
        ))
    }

    /// `fmi2GetFMUstate`: a new state in `target`, or the one already there overwritten.
    pub fn get_fmu_state(&mut self, target: &mut Option<Box<FmuState>>) -> fmi2Status {
        let function = Function::GetFMUstate;
        self.trace(
            function,
            format_args!("existing state = {}", target.is_some()),
        );
        ok(self.call(function, |instance| {
            let state = FmuState {
                tag: FMU_STATE_TAG,
                guid: instance.guid.clone(),
                model_identifier: instance.model_identifier.clone(),
                state: instance.state,
                time: instance.time,
                start_time: instance.start_time,
                stop_time: instance.stop_time,
                tolerance: instance.tolerance,
                slave: instance.slave.snapshot(),
            };
            match target {
                Some(existing) => **existing = state,
                None => *target = Some(Box::new(state)),
            }
            Ok(())
        }))
    }

    fn check_own_state(&self, function: Function, state: &FmuState) -> Result<(), InstanceError> {
        if !state.has_valid_tag() {
            return Err(InstanceError::InvalidArgument {
                function: function.name(),
                message: "the FMUstate pointer does not point to an FMU state of this FMU."
                    .to_owned(),
            });
        }
        if state.guid != self.guid || state.model_identifier != self.model_identifier {
            return Err(InstanceError::ForeignFmuState {
                function: function.name(),
                found_model: state.model_identifier.clone(),
                found_guid: state.guid.clone(),
                expected_model: self.model_identifier.clone(),
                expected_guid: self.guid.clone(),
            });
        }
        Ok(())
    }

    /// `fmi2SetFMUstate`: restores the slave and the instance state (including the
    /// call-sequence state the FMU state was taken in).
    pub fn set_fmu_state(&mut self, state: &FmuState) -> fmi2Status {
        let function = Function::SetFMUstate;
        self.trace(
            function,
            format_args!("state taken at t = {:?} in {}", state.time, state.state),
        );
        ok(self.call(function, |instance| {
            instance.check_own_state(function, state)?;
            instance
                .slave
                .restore(&state.slave)
                .map_err(slave_error(function))?;
            instance.state = state.state;
            instance.time = state.time;
            instance.start_time = state.start_time;
            instance.stop_time = state.stop_time;
            instance.tolerance = state.tolerance;
            instance.strings.clear();
            Ok(())
        }))
    }

    /// `fmi2FreeFMUstate`: drops the state in `target` (nothing there is fine).
    pub fn free_fmu_state(&mut self, target: &mut Option<Box<FmuState>>) -> fmi2Status {
        let function = Function::FreeFMUstate;
        self.trace(function, format_args!("state = {}", target.is_some()));
        ok(self.call(function, |_| {
            *target = None;
            Ok(())
        }))
    }

    /// `fmi2SerializedFMUstateSize`.
    pub fn serialized_fmu_state_size(&mut self, state: &FmuState, size: &mut usize) -> fmi2Status {
        let function = Function::SerializedFMUstateSize;
        self.trace(function, format_args!(""));
        ok(self.call(function, |instance| {
            instance.check_own_state(function, state)?;
            *size = state.encode().len();
            Ok(())
        }))
    }

    /// `fmi2SerializeFMUstate`: `buffer` must have exactly the size from
    /// `fmi2SerializedFMUstateSize`.
    pub fn serialize_fmu_state(&mut self, state: &FmuState, buffer: &mut [u8]) -> fmi2Status {
        let function = Function::SerializeFMUstate;
        self.trace(function, format_args!("size = {}", buffer.len()));
        ok(self.call(function, |instance| {
            instance.check_own_state(function, state)?;
            let bytes = state.encode();
            if bytes.len() != buffer.len() {
                return Err(InstanceError::InvalidArgument {
                    function: function.name(),
                    message: format!(
                        "size = {} but the serialized state has {} bytes (see fmi2SerializedFMUstateSize).",
                        buffer.len(),
                        bytes.len()
                    ),
                });
            }
            buffer.copy_from_slice(&bytes);
            Ok(())
        }))
    }

    /// `fmi2DeSerializeFMUstate`: a new state in `target`, or the one already there
    /// overwritten. Rejects truncated, foreign, wrong-version and corrupted bytes.
    pub fn deserialize_fmu_state(
        &mut self,
        bytes: &[u8],
        target: &mut Option<Box<FmuState>>,
    ) -> fmi2Status {
        let function = Function::DeSerializeFMUstate;
        self.trace(function, format_args!("size = {}", bytes.len()));
        ok(self.call(function, |instance| {
            let state =
                FmuState::decode(bytes).map_err(|error| InstanceError::InvalidFmuState {
                    function: function.name(),
                    error,
                })?;
            instance.check_own_state(function, &state)?;
            match target {
                Some(existing) => **existing = state,
                None => *target = Some(Box::new(state)),
            }
            Ok(())
        }))
    }

    /// `fmi2GetDirectionalDerivative`: not provided.
    pub fn get_directional_derivative(&mut self) -> fmi2Status {
        let function = Function::GetDirectionalDerivative;
        self.trace(function, format_args!(""));
        ok(self.call(function, |_| {
            Err::<(), _>(InstanceError::Unsupported {
                function: function.name(),
                reason: "directional derivatives are not provided (providesDirectionalDerivative=\"false\").",
            })
        }))
    }

    /// `fmi2SetRealInputDerivatives`: only with `canInterpolateInputs`, only for Real inputs,
    /// order >= 1.
    pub fn set_real_input_derivatives(
        &mut self,
        value_references: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> fmi2Status {
        let function = Function::SetRealInputDerivatives;
        self.trace(
            function,
            format_args!("vr = {value_references:?}, order = {orders:?}, value = {values:?}"),
        );
        ok(self.call(function, |instance| {
            if !instance.description().capabilities.can_interpolate_inputs {
                return Err(InstanceError::Unsupported {
                    function: function.name(),
                    reason: "this model cannot interpolate inputs (canInterpolateInputs=\"false\").",
                });
            }
            lengths_match(function, value_references.len(), orders.len())?;
            lengths_match(function, value_references.len(), values.len())?;
            for ((&value_reference, &order), &value) in
                value_references.iter().zip(orders).zip(values)
            {
                let variable = instance.variable(function, VariableType::Real, value_reference)?;
                let invalid = |message: String| InstanceError::InvalidArgument {
                    function: function.name(),
                    message,
                };
                if variable.causality != Causality::Input {
                    return Err(invalid(format!(
                        "variable {} (vr {value_reference}) is not an input.",
                        variable.name
                    )));
                }
                if order < 1 {
                    return Err(invalid(format!(
                        "order = {order} for variable {} (vr {value_reference}) must be >= 1.",
                        variable.name
                    )));
                }
                if !value.is_finite() {
                    return Err(InstanceError::NonFiniteReal {
                        function: function.name(),
                        name: variable.name.clone(),
                        value_reference,
                        value,
                    });
                }
            }
            for ((&value_reference, &order), &value) in
                value_references.iter().zip(orders).zip(values)
            {
                instance
                    .slave
                    .set_real_input_derivative(value_reference, order, value)
                    .map_err(slave_error(function))?;
            }
            Ok(())
        }))
    }

    /// `fmi2GetRealOutputDerivatives`: only for Real outputs, 1 <= order <=
    /// `maxOutputDerivativeOrder`.
    pub fn get_real_output_derivatives(
        &mut self,
        value_references: &[u32],
        orders: &[i32],
        values: &mut [f64],
    ) -> fmi2Status {
        let function = Function::GetRealOutputDerivatives;
        self.trace(
            function,
            format_args!("vr = {value_references:?}, order = {orders:?}"),
        );
        ok(self.call(function, |instance| {
            let max_order = instance.description().capabilities.max_output_derivative_order;
            if max_order == 0 {
                return Err(InstanceError::Unsupported {
                    function: function.name(),
                    reason: "this model provides no output derivatives (maxOutputDerivativeOrder=\"0\").",
                });
            }
            lengths_match(function, value_references.len(), orders.len())?;
            lengths_match(function, value_references.len(), values.len())?;
            for ((&value_reference, &order), value) in
                value_references.iter().zip(orders).zip(values.iter_mut())
            {
                let variable = instance.variable(function, VariableType::Real, value_reference)?;
                if variable.causality != Causality::Output {
                    return Err(InstanceError::InvalidArgument {
                        function: function.name(),
                        message: format!(
                            "variable {} (vr {value_reference}) is not an output.",
                            variable.name
                        ),
                    });
                }
                if order < 1 || i64::from(order) > i64::from(max_order) {
                    return Err(InstanceError::InvalidArgument {
                        function: function.name(),
                        message: format!(
                            "order = {order} for variable {} (vr {value_reference}) must be between 1 and maxOutputDerivativeOrder = {max_order}.",
                            variable.name
                        ),
                    });
                }
                *value = instance
                    .slave
                    .get_real_output_derivative(value_reference, order)
                    .map_err(slave_error(function))?;
            }
            Ok(())
        }))
    }

    /// `fmi2DoStep`: checks that `current_communication_point` is the instance's time t
    /// (within 1e-9 · max(1, |t|) + 1e-12 s), that `step` is finite and > 0 and that the step
    /// does not end after the stop time (with the same tolerance); then steps the slave and
    /// sets the time to `current_communication_point + step`.
    /// `noSetFMUStatePriorToCurrentPoint` is accepted and not needed.
    pub fn do_step(
        &mut self,
        current_communication_point: f64,
        step: f64,
        no_set_fmu_state_prior_to_current_point: bool,
    ) -> fmi2Status {
        let function = Function::DoStep;
        self.trace(
            function,
            format_args!(
                "currentCommunicationPoint = {current_communication_point:?}, communicationStepSize = {step:?}, noSetFMUStatePriorToCurrentPoint = {no_set_fmu_state_prior_to_current_point}"
            ),
        );
        ok(self.call(function, |instance| {
            if !(step.is_finite() && step > 0.0) {
                return Err(InstanceError::NonPositiveStep { step });
            }
            let offset = (current_communication_point - instance.time).abs();
            if offset.is_nan() || offset > time_tolerance(instance.time) {
                return Err(InstanceError::CommunicationPointMismatch {
                    current_communication_point,
                    time: instance.time,
                });
            }
            let end = current_communication_point + step;
            if let Some(stop_time) = instance.stop_time
                && end > stop_time + time_tolerance(stop_time)
            {
                return Err(InstanceError::BeyondStopTime {
                    current_communication_point,
                    step,
                    end,
                    stop_time,
                });
            }
            instance
                .slave
                .do_step(current_communication_point, step)
                .map_err(slave_error(function))?;
            instance.time = end;
            Ok(())
        }))
    }

    /// `fmi2CancelStep`: only allowed in `StepInProgress`, which this FMU never enters, so it
    /// always fails with an illegal call sequence and the reason.
    pub fn cancel_step(&mut self) -> fmi2Status {
        let function = Function::CancelStep;
        self.trace(function, format_args!(""));
        ok(self.call(function, |_| {
            Err::<(), _>(InstanceError::Unsupported {
                function: function.name(),
                reason: "fmi2DoStep is synchronous; there is no step to cancel.",
            })
        }))
    }

    /// The common part of the status queries: the call-sequence check and a known kind.
    fn status_query(
        &mut self,
        function: Function,
        kind: fmi2StatusKind,
    ) -> Result<&'static str, fmi2Status> {
        self.trace(function, format_args!("s = {}", kind.0));
        self.call(function, |_| {
            kind.name().ok_or_else(|| InstanceError::InvalidArgument {
                function: function.name(),
                message: format!("s = {} is not an fmi2StatusKind.", kind.0),
            })
        })
    }

    /// `fmi2GetStatus`: `fmi2Discard` (logged): `fmi2DoStepStatus` and `fmi2PendingStatus`
    /// only have a value after `fmi2DoStep` returned `fmi2Pending`, which it never does.
    pub fn get_status(&mut self, kind: fmi2StatusKind, value: &mut fmi2Status) -> fmi2Status {
        let function = Function::GetStatus;
        match self.status_query(function, kind) {
            Err(status) => status,
            Ok(name) => {
                let _ = value;
                self.discard(
                    function,
                    &format!(
                        "{name} has no value: fmi2DoStep is synchronous and never returns fmi2Pending."
                    ),
                )
            }
        }
    }

    /// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` is the instance's time; other kinds
    /// answer `fmi2Discard` (logged).
    pub fn get_real_status(&mut self, kind: fmi2StatusKind, value: &mut f64) -> fmi2Status {
        let function = Function::GetRealStatus;
        match self.status_query(function, kind) {
            Err(status) => status,
            Ok(_) if kind == fmi2StatusKind::fmi2LastSuccessfulTime => {
                *value = self.time;
                fmi2Status::fmi2OK
            }
            Ok(name) => self.discard(function, &format!("{name} is not a Real status.")),
        }
    }

    /// `fmi2GetIntegerStatus`: FMI 2.0 defines no Integer status; `fmi2Discard` (logged).
    pub fn get_integer_status(&mut self, kind: fmi2StatusKind, value: &mut i32) -> fmi2Status {
        let function = Function::GetIntegerStatus;
        let _ = value;
        match self.status_query(function, kind) {
            Err(status) => status,
            Ok(name) => self.discard(
                function,
                &format!("{name} is not an Integer status (FMI 2.0 defines none)."),
            ),
        }
    }

    /// `fmi2GetBooleanStatus`: `fmi2Terminated` is always false (the model never asks to end
    /// the simulation); other kinds answer `fmi2Discard` (logged).
    pub fn get_boolean_status(
        &mut self,
        kind: fmi2StatusKind,
        value: &mut fmi2Boolean,
    ) -> fmi2Status {
        let function = Function::GetBooleanStatus;
        match self.status_query(function, kind) {
            Err(status) => status,
            Ok(_) if kind == fmi2StatusKind::fmi2Terminated => {
                *value = fmi2False;
                fmi2Status::fmi2OK
            }
            Ok(name) => self.discard(function, &format!("{name} is not a Boolean status.")),
        }
    }

    /// `fmi2GetStringStatus`: `fmi2PendingStatus` only has a value while a step is pending,
    /// which never happens; `fmi2Discard` (logged).
    pub fn get_string_status(
        &mut self,
        kind: fmi2StatusKind,
        value: &mut *const c_char,
    ) -> fmi2Status {
        let function = Function::GetStringStatus;
        let _ = value;
        match self.status_query(function, kind) {
            Err(status) => status,
            Ok(name) => self.discard(
                function,
                &format!(
                    "{name} has no value: fmi2DoStep is synchronous and never returns fmi2Pending."
                ),
            ),
        }
    }

    /// A pointer argument the importer passed as NULL (or otherwise unusable): logged as
    /// `"<function>: <message>"`, `fmi2Error`.
    pub fn invalid_argument(&mut self, function: Function, message: &str) -> fmi2Status {
        self.fail(InstanceError::InvalidArgument {
            function: function.name(),
            message: message.to_owned(),
        })
    }

    /// A panic caught around an FMI call: logged, `fmi2Fatal`, and the instance is `Fatal`.
    pub fn panicked(&mut self, function: Function, payload: &(dyn Any + Send)) -> fmi2Status {
        self.fail(InstanceError::Panic {
            function: function.name(),
            message: panic_message(payload),
        })
    }

    /// `fmi2FreeInstance`: releases the slave (a panic while doing so is logged) and the
    /// instance.
    pub fn free(self) {
        self.trace(Function::FreeInstance, format_args!(""));
        let Instance { slave, logger, .. } = self;
        if let Err(payload) = catch_unwind(AssertUnwindSafe(move || drop(slave))) {
            logger.log(
                fmi2Status::fmi2Fatal,
                LogCategory::StatusError,
                &format!(
                    "fmi2FreeInstance: internal error (panic) while releasing the model: {}",
                    panic_message(payload.as_ref())
                ),
            );
        }
    }

    #[cfg(test)]
    pub(crate) fn force_state(&mut self, state: ModelState) {
        self.state = state;
    }
}

/// A small model behind the unit tests of the FMI layer: a damped mass-spring oscillator,
/// `m x'' + c x' + k x = F(t)`, with the variable shapes the layer must handle (an input,
/// outputs, fixed, tunable and calculated parameters, the independent variable, Integer,
/// Boolean and String variables). The label `"fail"`, `"fatal"` or `"panic"` makes
/// `do_step` fail that way.
#[cfg(test)]
pub(crate) mod test_slave {
    use super::super::slave::*;
    use std::path::Path;

    pub const GUID: &str = "{6d1c3a2e-toy-oscillator-0001}";

    fn unit(name: &str, base_unit: BaseUnit, display_units: Vec<DisplayUnit>) -> UnitDefinition {
        UnitDefinition {
            name: name.to_owned(),
            base_unit: BaseUnit {
                factor: 1.0,
                ..base_unit
            },
            display_units,
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn variable(
        name: &str,
        value_reference: u32,
        variable_type: VariableType,
        causality: Causality,
        variability: Variability,
        initial: Option<Initial>,
        start: Option<Start>,
        unit: Option<&str>,
        description: &str,
    ) -> Variable {
        Variable {
            name: name.to_owned(),
            value_reference,
            variable_type,
            causality,
            variability,
            initial,
            start,
            unit: unit.map(str::to_owned),
            display_unit: None,
            description: description.to_owned(),
        }
    }

    pub fn description() -> ModelDescription {
        use Causality as C;
        use Variability as V;
        use VariableType as T;
        let real = |name: &str,
                    vr: u32,
                    causality: Causality,
                    variability: Variability,
                    initial: Option<Initial>,
                    start: Option<f64>,
                    unit: &str,
                    text: &str| {
            variable(
                name,
                vr,
                T::Real,
                causality,
                variability,
                initial,
                start.map(Start::Real),
                Some(unit),
                text,
            )
        };
        let mut position = real(
            "position",
            2,
            C::Output,
            V::Continuous,
            None,
            None,
            "m",
            "Position of the mass [m]",
        );
        position.display_unit = Some("mm".to_owned());
        ModelDescription {
            model_name: "Toy oscillator".to_owned(),
            model_identifier: "toy".to_owned(),
            guid: GUID.to_owned(),
            description: "Damped mass-spring oscillator for tests of the FMI layer".to_owned(),
            generation_tool: "ked-fmu tests".to_owned(),
            version: "1.0".to_owned(),
            unit_definitions: vec![
                unit(
                    "N",
                    BaseUnit {
                        kg: 1,
                        m: 1,
                        s: -2,
                        ..Default::default()
                    },
                    vec![],
                ),
                unit(
                    "m",
                    BaseUnit {
                        m: 1,
                        ..Default::default()
                    },
                    vec![DisplayUnit {
                        name: "mm".to_owned(),
                        factor: 1000.0,
                        offset: 0.0,
                    }],
                ),
                unit(
                    "m/s",
                    BaseUnit {
                        m: 1,
                        s: -1,
                        ..Default::default()
                    },
                    vec![],
                ),
                unit(
                    "kg",
                    BaseUnit {
                        kg: 1,
                        ..Default::default()
                    },
                    vec![],
                ),
                unit(
                    "N/m",
                    BaseUnit {
                        kg: 1,
                        s: -2,
                        ..Default::default()
                    },
                    vec![],
                ),
                unit(
                    "N.s/m",
                    BaseUnit {
                        kg: 1,
                        s: -1,
                        ..Default::default()
                    },
                    vec![],
                ),
                unit(
                    "rad/s",
                    BaseUnit {
                        s: -1,
                        rad: 1,
                        ..Default::default()
                    },
                    vec![],
                ),
                unit(
                    "s",
                    BaseUnit {
                        s: 1,
                        ..Default::default()
                    },
                    vec![],
                ),
            ],
            variables: vec![
                real(
                    "time",
                    0,
                    C::Independent,
                    V::Continuous,
                    None,
                    None,
                    "s",
                    "Simulation time [s]",
                ),
                real(
                    "force",
                    1,
                    C::Input,
                    V::Continuous,
                    None,
                    Some(0.0),
                    "N",
                    "External force on the mass [N]",
                ),
                position,
                real(
                    "velocity",
                    3,
                    C::Output,
                    V::Continuous,
                    None,
                    None,
                    "m/s",
                    "Velocity of the mass [m/s]",
                ),
                real(
                    "mass",
                    4,
                    C::Parameter,
                    V::Fixed,
                    None,
                    Some(1.0),
                    "kg",
                    "Mass [kg]",
                ),
                real(
                    "stiffness",
                    5,
                    C::Parameter,
                    V::Fixed,
                    None,
                    Some(100.0),
                    "N/m",
                    "Spring stiffness [N/m]",
                ),
                real(
                    "damping",
                    6,
                    C::Parameter,
                    V::Tunable,
                    None,
                    Some(0.5),
                    "N.s/m",
                    "Viscous damping [N.s/m]",
                ),
                real(
                    "initialPosition",
                    7,
                    C::Parameter,
                    V::Fixed,
                    None,
                    Some(0.01),
                    "m",
                    "Position at the start time [m]",
                ),
                real(
                    "naturalFrequency",
                    8,
                    C::CalculatedParameter,
                    V::Fixed,
                    None,
                    None,
                    "rad/s",
                    "Undamped natural frequency sqrt(k/m) [rad/s]",
                ),
                variable(
                    "substeps",
                    0,
                    T::Integer,
                    C::Parameter,
                    V::Fixed,
                    None,
                    Some(Start::Integer(10)),
                    None,
                    "Integration substeps per communication step",
                ),
                variable(
                    "stepCount",
                    1,
                    T::Integer,
                    C::Output,
                    V::Discrete,
                    Some(Initial::Exact),
                    Some(Start::Integer(0)),
                    None,
                    "Number of communication steps taken",
                ),
                variable(
                    "dampingEnabled",
                    0,
                    T::Boolean,
                    C::Parameter,
                    V::Tunable,
                    None,
                    Some(Start::Boolean(true)),
                    None,
                    "Whether the damper acts",
                ),
                variable(
                    "label",
                    0,
                    T::String,
                    C::Parameter,
                    V::Fixed,
                    None,
                    Some(Start::String("oscillator".to_owned())),
                    None,
                    "label <with> \"markup\" & more",
                ),
            ],
            default_experiment: DefaultExperiment {
                start_time: 0.0,
                stop_time: 2.0,
                tolerance: 1e-6,
                step_size: 0.01,
            },
            capabilities: Capabilities {
                can_handle_variable_communication_step_size: true,
                can_interpolate_inputs: true,
                max_output_derivative_order: 1,
                can_get_and_set_fmu_state: true,
                can_serialize_fmu_state: true,
            },
        }
    }

    #[derive(Debug, Clone, PartialEq)]
    struct State {
        time: f64,
        force: f64,
        force_rate: f64,
        position: f64,
        velocity: f64,
        mass: f64,
        stiffness: f64,
        damping: f64,
        initial_position: f64,
        substeps: i32,
        step_count: i32,
        damping_enabled: bool,
        label: String,
    }

    impl State {
        fn start() -> State {
            State {
                time: 0.0,
                force: 0.0,
                force_rate: 0.0,
                position: 0.01,
                velocity: 0.0,
                mass: 1.0,
                stiffness: 100.0,
                damping: 0.5,
                initial_position: 0.01,
                substeps: 10,
                step_count: 0,
                damping_enabled: true,
                label: "oscillator".to_owned(),
            }
        }

        fn acceleration(&self, force: f64) -> f64 {
            let damping = if self.damping_enabled {
                self.damping
            } else {
                0.0
            };
            (force - damping * self.velocity - self.stiffness * self.position) / self.mass
        }
    }

    pub struct Oscillator {
        description: ModelDescription,
        state: State,
    }

    impl Oscillator {
        pub fn new() -> Oscillator {
            Oscillator::with_description(description())
        }

        /// The oscillator behind another (for example a deliberately broken) table.
        pub fn with_description(description: ModelDescription) -> Oscillator {
            Oscillator {
                description,
                state: State::start(),
            }
        }
    }

    /// The [`SlaveFactory`] of the test model: checks the GUID and that `resources` exists.
    pub fn create(guid: &str, resources: Option<&Path>) -> Result<Box<dyn Slave>, SlaveError> {
        if guid != GUID {
            return Err(SlaveError::error(format!(
                "GUID mismatch: the FMU was built with {GUID:?} but {guid:?} was requested"
            )));
        }
        match resources {
            None => Err(SlaveError::error(
                "the resources folder is missing (no fmuResourceLocation)",
            )),
            Some(path) if !path.is_dir() => Err(SlaveError::error(format!(
                "the resources folder {} does not exist",
                path.display()
            ))),
            Some(_) => Ok(Box::new(Oscillator::new())),
        }
    }

    fn unknown(vr: u32) -> SlaveError {
        SlaveError::error(format!("no such value reference {vr}"))
    }

    impl Slave for Oscillator {
        fn description(&self) -> &ModelDescription {
            &self.description
        }

        fn get_real(&self, vr: u32) -> Result<f64, SlaveError> {
            let s = &self.state;
            Ok(match vr {
                0 => s.time,
                1 => s.force,
                2 => s.position,
                3 => s.velocity,
                4 => s.mass,
                5 => s.stiffness,
                6 => s.damping,
                7 => s.initial_position,
                8 => (s.stiffness / s.mass).sqrt(),
                _ => return Err(unknown(vr)),
            })
        }

        fn set_real(&mut self, vr: u32, value: f64) -> Result<(), SlaveError> {
            let s = &mut self.state;
            match vr {
                1 => {
                    s.force = value;
                    s.force_rate = 0.0;
                }
                4 if value <= 0.0 => {
                    return Err(SlaveError::error(format!("mass must be > 0, got {value}")));
                }
                4 => s.mass = value,
                5 => s.stiffness = value,
                6 => s.damping = value,
                7 => {
                    s.initial_position = value;
                    s.position = value;
                }
                _ => return Err(unknown(vr)),
            }
            Ok(())
        }

        fn get_integer(&self, vr: u32) -> Result<i32, SlaveError> {
            match vr {
                0 => Ok(self.state.substeps),
                1 => Ok(self.state.step_count),
                _ => Err(unknown(vr)),
            }
        }

        fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), SlaveError> {
            match vr {
                0 if value >= 1 => {
                    self.state.substeps = value;
                    Ok(())
                }
                0 => Err(SlaveError::error(format!(
                    "substeps must be >= 1, got {value}"
                ))),
                _ => Err(unknown(vr)),
            }
        }

        fn get_boolean(&self, vr: u32) -> Result<bool, SlaveError> {
            match vr {
                0 => Ok(self.state.damping_enabled),
                _ => Err(unknown(vr)),
            }
        }

        fn set_boolean(&mut self, vr: u32, value: bool) -> Result<(), SlaveError> {
            match vr {
                0 => {
                    self.state.damping_enabled = value;
                    Ok(())
                }
                _ => Err(unknown(vr)),
            }
        }

        fn get_string(&self, vr: u32) -> Result<String, SlaveError> {
            match vr {
                0 => Ok(self.state.label.clone()),
                _ => Err(unknown(vr)),
            }
        }

        fn set_string(&mut self, vr: u32, value: &str) -> Result<(), SlaveError> {
            match vr {
                0 => {
                    self.state.label = value.to_owned();
                    Ok(())
                }
                _ => Err(unknown(vr)),
            }
        }

        fn set_real_input_derivative(
            &mut self,
            vr: u32,
            order: i32,
            value: f64,
        ) -> Result<(), SlaveError> {
            match (vr, order) {
                (1, 1) => {
                    self.state.force_rate = value;
                    Ok(())
                }
                _ => Err(SlaveError::error(format!(
                    "no input derivative of order {order} for vr {vr}"
                ))),
            }
        }

        fn get_real_output_derivative(&self, vr: u32, order: i32) -> Result<f64, SlaveError> {
            match (vr, order) {
                (2, 1) => Ok(self.state.velocity),
                (3, 1) => Ok(self.state.acceleration(self.state.force)),
                _ => Err(SlaveError::error(format!(
                    "no output derivative of order {order} for vr {vr}"
                ))),
            }
        }

        fn setup_experiment(
            &mut self,
            start_time: f64,
            _stop_time: Option<f64>,
        ) -> Result<(), SlaveError> {
            self.state.time = start_time;
            Ok(())
        }

        fn exit_initialization(&mut self) -> Result<Vec<String>, SlaveError> {
            self.state.position = self.state.initial_position;
            self.state.velocity = 0.0;
            Ok(vec![format!(
                "initial state: position {} m, velocity 0 m/s",
                self.state.position
            )])
        }

        fn do_step(&mut self, current_time: f64, step: f64) -> Result<(), SlaveError> {
            match self.state.label.as_str() {
                "fail" => return Err(SlaveError::error("the step failed (label \"fail\")")),
                "fatal" => {
                    return Err(SlaveError::Fatal(
                        "the model is corrupted (label \"fatal\")".to_owned(),
                    ));
                }
                "panic" => panic!("the model panicked (label \"panic\")"),
                _ => {}
            }
            let s = &mut self.state;
            let substep = step / f64::from(s.substeps);
            for i in 0..s.substeps {
                let force = s.force + s.force_rate * (f64::from(i) * substep);
                let acceleration = s.acceleration(force);
                s.velocity += acceleration * substep;
                s.position += s.velocity * substep;
            }
            s.force += s.force_rate * step;
            s.time = current_time + step;
            s.step_count += 1;
            Ok(())
        }

        fn reset(&mut self) -> Result<(), SlaveError> {
            self.state = State::start();
            Ok(())
        }

        fn snapshot(&self) -> Vec<u8> {
            let s = &self.state;
            let mut out = Vec::new();
            for value in [
                s.time,
                s.force,
                s.force_rate,
                s.position,
                s.velocity,
                s.mass,
                s.stiffness,
                s.damping,
                s.initial_position,
            ] {
                out.extend_from_slice(&value.to_bits().to_le_bytes());
            }
            out.extend_from_slice(&s.substeps.to_le_bytes());
            out.extend_from_slice(&s.step_count.to_le_bytes());
            out.push(u8::from(s.damping_enabled));
            out.extend_from_slice(s.label.as_bytes());
            out
        }

        fn restore(&mut self, bytes: &[u8]) -> Result<(), SlaveError> {
            const FIXED: usize = 9 * 8 + 4 + 4 + 1;
            if bytes.len() < FIXED {
                return Err(SlaveError::error(format!(
                    "a snapshot has at least {FIXED} bytes, got {}",
                    bytes.len()
                )));
            }
            let real = |i: usize| {
                let mut word = [0; 8];
                word.copy_from_slice(&bytes[8 * i..8 * i + 8]);
                f64::from_bits(u64::from_le_bytes(word))
            };
            let integer = |at: usize| {
                let mut word = [0; 4];
                word.copy_from_slice(&bytes[at..at + 4]);
                i32::from_le_bytes(word)
            };
            let label = String::from_utf8(bytes[FIXED..].to_vec())
                .map_err(|_| SlaveError::error("the label in the snapshot is not UTF-8"))?;
            self.state = State {
                time: real(0),
                force: real(1),
                force_rate: real(2),
                position: real(3),
                velocity: real(4),
                mass: real(5),
                stiffness: real(6),
                damping: real(7),
                initial_position: real(8),
                substeps: integer(72),
                step_count: integer(76),
                damping_enabled: bytes[80] != 0,
                label,
            };
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    type Record = (fmi2Status, LogCategory, String);

    #[derive(Clone, Default)]
    struct Recorder(Arc<Mutex<Vec<Record>>>);

    impl LogSink for Recorder {
        fn log(&self, status: fmi2Status, category: LogCategory, message: &str) {
            self.0
                .lock()
                .unwrap()
                .push((status, category, message.to_owned()));
        }
    }

    impl Recorder {
        fn take(&self) -> Vec<Record> {
            std::mem::take(&mut *self.0.lock().unwrap())
        }

        /// The messages logged with status fmi2Error or fmi2Fatal since the last call.
        fn errors(&self) -> Vec<String> {
            self.take()
                .into_iter()
                .filter(|(s, _, _)| *s >= fmi2Status::fmi2Error)
                .map(|(_, _, m)| m)
                .collect()
        }
    }

    const OK: fmi2Status = fmi2Status::fmi2OK;
    const ERROR: fmi2Status = fmi2Status::fmi2Error;
    const FATAL: fmi2Status = fmi2Status::fmi2Fatal;

    const FORCE: u32 = 1;
    const POSITION: u32 = 2;
    const VELOCITY: u32 = 3;
    const MASS: u32 = 4;
    const DAMPING: u32 = 6;
    const NATURAL_FREQUENCY: u32 = 8;
    const TIME: u32 = 0;
    const SUBSTEPS: u32 = 0;
    const STEP_COUNT: u32 = 1;
    const DAMPING_ENABLED: u32 = 0;
    const LABEL: u32 = 0;

    fn resource_uri() -> CString {
        CString::new(format!("file://{}", std::env::temp_dir().display())).unwrap()
    }

    fn instantiate_with(
        name: &CStr,
        fmu_type: fmi2Type,
        guid: &str,
        location: Option<&CStr>,
    ) -> (Option<Instance>, Recorder) {
        let recorder = Recorder::default();
        let guid = CString::new(guid).unwrap();
        let instance = Instance::instantiate(
            Some(name),
            fmu_type,
            Some(&guid),
            location,
            true,
            Box::new(recorder.clone()),
            test_slave::create,
        );
        (instance, recorder)
    }

    fn instantiated() -> (Instance, Recorder) {
        let uri = resource_uri();
        let (instance, recorder) = instantiate_with(
            c"toy1",
            fmi2Type::fmi2CoSimulation,
            test_slave::GUID,
            Some(&uri),
        );
        let instance = instance.expect("instantiation succeeds");
        recorder.take();
        (instance, recorder)
    }

    /// An instance in StepComplete at t = 0 with stop time 10 s.
    fn initialized() -> (Instance, Recorder) {
        let (mut instance, recorder) = instantiated();
        assert_eq!(instance.setup_experiment(Some(1e-6), 0.0, Some(10.0)), OK);
        assert_eq!(instance.enter_initialization_mode(), OK);
        assert_eq!(instance.exit_initialization_mode(), OK);
        recorder.take();
        (instance, recorder)
    }

    fn real(instance: &mut Instance, vr: u32) -> f64 {
        let mut value = [f64::NAN];
        assert_eq!(instance.get_real(&[vr], &mut value), OK);
        value[0]
    }

    fn encoded_state(instance: &mut Instance) -> Vec<u8> {
        let mut slot = None;
        assert_eq!(instance.get_fmu_state(&mut slot), OK);
        slot.unwrap().encode()
    }

    // --- instantiation ---------------------------------------------------------------------

    #[test]
    fn instantiate_succeeds_in_instantiated_state() {
        let (instance, _) = instantiated();
        assert_eq!(instance.state(), ModelState::Instantiated);
        assert_eq!(instance.name(), "toy1");
        assert_eq!(instance.description().model_identifier, "toy");
    }

    #[test]
    fn instantiate_rejects_a_guid_mismatch_naming_both() {
        let uri = resource_uri();
        let (instance, recorder) =
            instantiate_with(c"x", fmi2Type::fmi2CoSimulation, "{wrong}", Some(&uri));
        assert!(instance.is_none());
        let errors = recorder.errors();
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(errors[0].starts_with("fmi2Instantiate: GUID mismatch"));
        assert!(errors[0].contains("{wrong}") && errors[0].contains(test_slave::GUID));
    }

    #[test]
    fn instantiate_rejects_model_exchange_and_unknown_types() {
        let uri = resource_uri();
        let (instance, recorder) = instantiate_with(
            c"x",
            fmi2Type::fmi2ModelExchange,
            test_slave::GUID,
            Some(&uri),
        );
        assert!(instance.is_none());
        assert!(recorder.errors()[0].contains("fmi2ModelExchange is not supported"));
        let (instance, recorder) =
            instantiate_with(c"x", fmi2Type(7), test_slave::GUID, Some(&uri));
        assert!(instance.is_none());
        assert!(recorder.errors()[0].contains("fmuType = 7"));
    }

    #[test]
    fn instantiate_rejects_null_or_blank_name_and_null_guid() {
        let recorder = Recorder::default();
        let uri = resource_uri();
        let guid = CString::new(test_slave::GUID).unwrap();
        let none = Instance::instantiate(
            None,
            fmi2Type::fmi2CoSimulation,
            Some(&guid),
            Some(&uri),
            false,
            Box::new(recorder.clone()),
            test_slave::create,
        );
        assert!(none.is_none());
        assert_eq!(
            recorder.errors(),
            ["fmi2Instantiate: Invalid argument instanceName = NULL."]
        );
        let (blank, recorder) = instantiate_with(
            c"  ",
            fmi2Type::fmi2CoSimulation,
            test_slave::GUID,
            Some(&uri),
        );
        assert!(blank.is_none());
        assert!(recorder.errors()[0].contains("must not be empty"));
        let recorder = Recorder::default();
        let none = Instance::instantiate(
            Some(c"x"),
            fmi2Type::fmi2CoSimulation,
            None,
            Some(&uri),
            false,
            Box::new(recorder.clone()),
            test_slave::create,
        );
        assert!(none.is_none());
        assert_eq!(
            recorder.errors(),
            ["fmi2Instantiate: Invalid argument fmuGUID = NULL."]
        );
    }

    #[test]
    fn instantiate_passes_none_for_missing_or_unusable_resources() {
        let (instance, recorder) =
            instantiate_with(c"x", fmi2Type::fmi2CoSimulation, test_slave::GUID, None);
        assert!(instance.is_none());
        assert_eq!(
            recorder.errors(),
            ["fmi2Instantiate: the resources folder is missing (no fmuResourceLocation)"]
        );
        let (instance, recorder) = instantiate_with(
            c"x",
            fmi2Type::fmi2CoSimulation,
            test_slave::GUID,
            Some(c"http://example.org/resources"),
        );
        assert!(instance.is_none());
        let messages = recorder.take();
        assert!(
            messages
                .iter()
                .any(|(s, _, m)| *s == fmi2Status::fmi2Warning
                    && m.contains("ignoring fmuResourceLocation \"http://example.org/resources\""))
        );
        assert!(
            messages
                .iter()
                .any(|(s, _, m)| *s == ERROR && m.contains("resources folder is missing"))
        );
        let (instance, recorder) = instantiate_with(
            c"x",
            fmi2Type::fmi2CoSimulation,
            test_slave::GUID,
            Some(c"file:///no/such/folder"),
        );
        assert!(instance.is_none());
        assert!(recorder.errors()[0].contains("/no/such/folder does not exist"));
    }

    #[test]
    fn resource_uris_are_decoded() {
        for (uri, path) in [
            ("file:///tmp/a%20b/resources", "/tmp/a b/resources"),
            ("file:/tmp/x/resources/", "/tmp/x/resources/"),
            ("file://localhost/tmp/x", "/tmp/x"),
            ("FILE://LOCALHOST/tmp/x", "/tmp/x"),
            ("file:///tmp/%C3%A9t%C3%A9", "/tmp/été"),
            ("file:///tmp/100%", "/tmp/100%"),
            ("/tmp/plain", "/tmp/plain"),
        ] {
            assert_eq!(
                resource_path_from_uri(uri).unwrap(),
                PathBuf::from(path),
                "{uri}"
            );
        }
        for uri in [
            "file://server/share/x",
            "http://x/y",
            "file:relative/path",
            "relative",
            "file://",
            "file:///%FF",
        ] {
            assert!(resource_path_from_uri(uri).is_err(), "{uri}");
        }
    }

    #[test]
    fn instantiate_rejects_a_broken_variable_table() {
        fn broken(_: &str, _: Option<&std::path::Path>) -> Result<Box<dyn Slave>, SlaveError> {
            let mut description = test_slave::description();
            description.variables[1].start = None;
            Ok(Box::new(test_slave::Oscillator::with_description(
                description,
            )))
        }
        let recorder = Recorder::default();
        let guid = CString::new(test_slave::GUID).unwrap();
        let instance = Instance::instantiate(
            Some(c"x"),
            fmi2Type::fmi2CoSimulation,
            Some(&guid),
            None,
            false,
            Box::new(recorder.clone()),
            broken,
        );
        assert!(instance.is_none());
        let errors = recorder.errors();
        assert!(errors[0].starts_with("fmi2Instantiate: the model's variable table breaks"));
        assert!(errors[0].contains("\"force\" (Real vr 1): a start value is required"));
    }

    // --- call sequence ---------------------------------------------------------------------

    /// Calls `function` with harmless arguments.
    fn call(instance: &mut Instance, function: Function) -> fmi2Status {
        let mut real_value = [0.0];
        let mut integer_value = [0];
        let mut boolean_value = [0];
        let mut string_value = [std::ptr::null()];
        match function {
            Function::GetTypesPlatform | Function::GetVersion | Function::Instantiate => OK,
            Function::FreeInstance => OK,
            Function::SetDebugLogging => instance.set_debug_logging(true, &[]),
            Function::SetupExperiment => instance.setup_experiment(None, 0.0, None),
            Function::EnterInitializationMode => instance.enter_initialization_mode(),
            Function::ExitInitializationMode => instance.exit_initialization_mode(),
            Function::Terminate => instance.terminate(),
            Function::Reset => instance.reset(),
            Function::GetReal => instance.get_real(&[POSITION], &mut real_value),
            Function::GetInteger => instance.get_integer(&[STEP_COUNT], &mut integer_value),
            Function::GetBoolean => instance.get_boolean(&[DAMPING_ENABLED], &mut boolean_value),
            Function::GetString => instance.get_string(&[LABEL], &mut string_value),
            Function::SetReal => instance.set_real(&[FORCE], &[1.0]),
            Function::SetInteger => instance.set_integer(&[], &[]),
            Function::SetBoolean => instance.set_boolean(&[DAMPING_ENABLED], &[fmi2True]),
            Function::SetString => instance.set_string(&[], &[]),
            Function::GetFMUstate => instance.get_fmu_state(&mut None),
            Function::SetFMUstate => {
                let mut slot = None;
                let saved = instance.state();
                instance.force_state(ModelState::StepComplete);
                assert_eq!(instance.get_fmu_state(&mut slot), OK);
                instance.force_state(saved);
                instance.set_fmu_state(&slot.unwrap())
            }
            Function::FreeFMUstate => instance.free_fmu_state(&mut None),
            Function::SerializedFMUstateSize | Function::SerializeFMUstate => {
                let saved = instance.state();
                let mut slot = None;
                instance.force_state(ModelState::StepComplete);
                assert_eq!(instance.get_fmu_state(&mut slot), OK);
                instance.force_state(saved);
                let state = slot.unwrap();
                let mut size = 0;
                if function == Function::SerializedFMUstateSize {
                    instance.serialized_fmu_state_size(&state, &mut size)
                } else {
                    let mut buffer = vec![0; state.encode().len()];
                    instance.serialize_fmu_state(&state, &mut buffer)
                }
            }
            Function::DeSerializeFMUstate => {
                let saved = instance.state();
                instance.force_state(ModelState::StepComplete);
                let bytes = encoded_state(instance);
                instance.force_state(saved);
                instance.deserialize_fmu_state(&bytes, &mut None)
            }
            Function::GetDirectionalDerivative => instance.get_directional_derivative(),
            Function::SetRealInputDerivatives => {
                instance.set_real_input_derivatives(&[FORCE], &[1], &[0.0])
            }
            Function::GetRealOutputDerivatives => {
                instance.get_real_output_derivatives(&[POSITION], &[1], &mut real_value)
            }
            Function::DoStep => {
                let time = instance.time();
                instance.do_step(time, 0.01, true)
            }
            Function::CancelStep => instance.cancel_step(),
            Function::GetStatus => {
                let mut status = OK;
                instance.get_status(fmi2StatusKind::fmi2DoStepStatus, &mut status)
            }
            Function::GetRealStatus => {
                instance.get_real_status(fmi2StatusKind::fmi2LastSuccessfulTime, &mut 0.0)
            }
            Function::GetIntegerStatus => {
                instance.get_integer_status(fmi2StatusKind::fmi2DoStepStatus, &mut 0)
            }
            Function::GetBooleanStatus => {
                instance.get_boolean_status(fmi2StatusKind::fmi2Terminated, &mut 0)
            }
            Function::GetStringStatus => {
                instance.get_string_status(fmi2StatusKind::fmi2PendingStatus, &mut std::ptr::null())
            }
        }
    }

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

    #[test]
    fn every_function_checks_the_call_sequence() {
        let instance_functions = Function::ALL.into_iter().filter(|f| {
            !matches!(
                f,
                Function::GetTypesPlatform
                    | Function::GetVersion
                    | Function::Instantiate
                    | Function::FreeInstance
            )
        });
        for function in instance_functions {
            for state in ModelState::ALL {
                if state == ModelState::StartAndEnd {
                    continue;
                }
                let (mut instance, recorder) = initialized();
                instance.force_state(state);
                let status = call(&mut instance, function);
                let errors = recorder.errors();
                let illegal = format!("{}: Illegal call sequence.", function.name());
                if function.is_allowed_in(state) {
                    assert!(
                        !errors.contains(&illegal),
                        "{} in {state}: {errors:?}",
                        function.name()
                    );
                } else {
                    assert_eq!(status, ERROR, "{} in {state}", function.name());
                    assert_eq!(
                        errors.len(),
                        1,
                        "{} in {state}: {errors:?}",
                        function.name()
                    );
                    assert!(
                        errors[0].starts_with(&illegal),
                        "{} in {state}: {errors:?}",
                        function.name()
                    );
                    let expected_state = if state == ModelState::Fatal {
                        ModelState::Fatal
                    } else {
                        ModelState::Error
                    };
                    assert_eq!(instance.state(), expected_state);
                }
            }
        }
    }

    #[test]
    fn the_normal_sequence_runs() {
        let (mut instance, recorder) = instantiated();
        assert_eq!(instance.set_real(&[MASS], &[2.0]), OK);
        assert_eq!(instance.setup_experiment(None, 1.5, Some(2.5)), OK);
        assert_eq!(instance.enter_initialization_mode(), OK);
        assert_eq!(instance.state(), ModelState::InitializationMode);
        assert_eq!(
            real(&mut instance, NATURAL_FREQUENCY),
            (100.0f64 / 2.0).sqrt()
        );
        assert_eq!(instance.exit_initialization_mode(), OK);
        assert_eq!(instance.state(), ModelState::StepComplete);
        let x0 = real(&mut instance, POSITION);
        assert_eq!(x0, 0.01);
        for i in 0..10 {
            let t = 1.5 + f64::from(i) * 0.1;
            assert_eq!(instance.do_step(t, 0.1, false), OK, "{:?}", recorder.take());
        }
        assert!((instance.time() - 2.5).abs() < 1e-12);
        assert!((real(&mut instance, TIME) - 2.5).abs() < 1e-12);
        assert_ne!(real(&mut instance, POSITION), x0);
        let mut count = [0];
        assert_eq!(instance.get_integer(&[STEP_COUNT], &mut count), OK);
        assert_eq!(count, [10]);
        let mut last = 0.0;
        assert_eq!(
            instance.get_real_status(fmi2StatusKind::fmi2LastSuccessfulTime, &mut last),
            OK
        );
        assert_eq!(last, instance.time());
        assert_eq!(instance.terminate(), OK);
        assert_eq!(instance.state(), ModelState::Terminated);
        let mut value = [0.0];
        assert_eq!(instance.get_real(&[VELOCITY], &mut value), OK);
        assert!(recorder.errors().is_empty());
        instance.free();
    }

    #[test]
    fn an_error_leaves_only_free_reset_and_getters() {
        let (mut instance, recorder) = initialized();
        assert_eq!(instance.get_real(&[99], &mut [0.0]), ERROR);
        assert_eq!(instance.state(), ModelState::Error);
        recorder.take();
        let mut value = [0.0];
        assert_eq!(instance.get_real(&[POSITION], &mut value), OK);
        assert_eq!(instance.do_step(0.0, 0.1, false), ERROR);
        assert_eq!(recorder.errors()[0], "fmi2DoStep: Illegal call sequence.");
        assert_eq!(instance.set_real(&[FORCE], &[1.0]), ERROR);
        assert_eq!(instance.terminate(), ERROR);
        assert_eq!(instance.reset(), OK);
        assert_eq!(instance.state(), ModelState::Instantiated);
    }

    #[test]
    fn a_slave_error_in_do_step_is_an_error_and_fatal_is_fatal() {
        let (mut instance, recorder) = instantiated();
        assert_eq!(instance.set_string(&[LABEL], &[Some(c"fail")]), OK);
        assert_eq!(instance.enter_initialization_mode(), OK);
        assert_eq!(instance.exit_initialization_mode(), OK);
        recorder.take();
        assert_eq!(instance.do_step(0.0, 0.1, false), ERROR);
        assert_eq!(
            recorder.errors(),
            ["fmi2DoStep: the step failed (label \"fail\")"]
        );
        assert_eq!(instance.state(), ModelState::Error);
        assert_eq!(instance.time(), 0.0);

        let (mut instance, recorder) = instantiated();
        assert_eq!(instance.set_string(&[LABEL], &[Some(c"fatal")]), OK);
        assert_eq!(instance.enter_initialization_mode(), OK);
        assert_eq!(instance.exit_initialization_mode(), OK);
        recorder.take();
        assert_eq!(instance.do_step(0.0, 0.1, false), FATAL);
        assert_eq!(instance.state(), ModelState::Fatal);
        let records: Vec<Record> = recorder
            .take()
            .into_iter()
            .filter(|(s, _, _)| *s != OK)
            .collect();
        assert_eq!(
            records,
            [(
                FATAL,
                LogCategory::StatusError,
                "fmi2DoStep: the model is corrupted (label \"fatal\")".to_owned()
            )]
        );
        for function in [
            Function::GetReal,
            Function::Reset,
            Function::SetDebugLogging,
        ] {
            assert_eq!(call(&mut instance, function), ERROR);
            assert_eq!(
                recorder.errors()[0],
                format!("{}: Illegal call sequence.", function.name())
            );
            assert_eq!(instance.state(), ModelState::Fatal);
        }
        instance.free();
    }

    #[test]
    fn a_panic_makes_the_instance_fatal() {
        let (mut instance, recorder) = initialized();
        let payload: Box<dyn Any + Send> = Box::new("index out of bounds");
        assert_eq!(instance.panicked(Function::DoStep, payload.as_ref()), FATAL);
        assert_eq!(instance.state(), ModelState::Fatal);
        assert_eq!(
            recorder.errors(),
            ["fmi2DoStep: internal error (panic): index out of bounds"]
        );
        assert_eq!(call(&mut instance, Function::GetReal), ERROR);
    }

    #[test]
    fn cancel_step_and_directional_derivatives_are_refused_with_a_reason() {
        let (mut instance, recorder) = initialized();
        assert_eq!(instance.cancel_step(), ERROR);
        let errors = recorder.errors();
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(errors[0].starts_with("fmi2CancelStep: Illegal call sequence."));
        assert!(errors[0].contains("never a step to cancel"));

        let (mut instance, recorder) = initialized();
        assert_eq!(instance.get_directional_derivative(), ERROR);
        assert!(recorder.errors()[0].contains("providesDirectionalDerivative=\"false\""));
    }

    #[test]
    fn status_queries() {
        let (mut instance, recorder) = initialized();
        assert_eq!(instance.do_step(0.0, 0.25, false), OK);
        let mut time = 0.0;
        assert_eq!(
            instance.get_real_status(fmi2StatusKind::fmi2LastSuccessfulTime, &mut time),
            OK
        );
        assert_eq!(time, 0.25);
        let mut terminated = fmi2True;
        assert_eq!(
            instance.get_boolean_status(fmi2StatusKind::fmi2Terminated, &mut terminated),
            OK
        );
        assert_eq!(terminated, fmi2False);
        let mut status = fmi2Status::fmi2OK;
        assert_eq!(
            instance.get_status(fmi2StatusKind::fmi2DoStepStatus, &mut status),
            fmi2Status::fmi2Discard
        );
        let records = recorder.take();
        assert_eq!(records.last().unwrap().0, fmi2Status::fmi2Discard);
        assert!(
            records
                .last()
                .unwrap()
                .2
                .contains("never returns fmi2Pending")
        );
        assert_eq!(instance.state(), ModelState::StepComplete);
        // The reason of a discard is logged with debug logging off too.
        assert_eq!(instance.set_debug_logging(false, &[]), OK);
        recorder.take();
        let mut text = std::ptr::null();
        assert_eq!(
            instance.get_string_status(fmi2StatusKind::fmi2PendingStatus, &mut text),
            fmi2Status::fmi2Discard
        );
        assert!(text.is_null());
        assert_eq!(
            recorder.take(),
            [(
                fmi2Status::fmi2Discard,
                LogCategory::StatusWarning,
                "fmi2GetStringStatus: fmi2PendingStatus has no value: fmi2DoStep is synchronous and never returns fmi2Pending.".to_owned()
            )]
        );
        assert_eq!(
            instance.get_integer_status(fmi2StatusKind(42), &mut 0),
            ERROR
        );
        assert!(recorder.errors()[0].contains("s = 42 is not an fmi2StatusKind"));
    }

    // --- get / set ---------------------------------------------------------------------------

    #[test]
    fn unknown_value_references_are_named() {
        let (mut instance, recorder) = initialized();
        assert_eq!(instance.get_real(&[POSITION, 99], &mut [0.0, 0.0]), ERROR);
        assert_eq!(
            recorder.errors(),
            ["fmi2GetReal: unknown value reference 99: no Real variable has it."]
        );
        let (mut instance, recorder) = instantiated();
        assert_eq!(instance.set_integer(&[7], &[1]), ERROR);
        assert_eq!(
            recorder.errors(),
            ["fmi2SetInteger: unknown value reference 7: no Integer variable has it."]
        );
        let (mut instance, recorder) = initialized();
        assert_eq!(instance.get_boolean(&[1], &mut [0]), ERROR);
        assert!(recorder.errors()[0].contains("no Boolean variable"));
    }

    #[test]
    fn empty_arrays_are_fine() {
        let (mut instance, _) = initialized();
        assert_eq!(instance.get_real(&[], &mut []), OK);
        assert_eq!(instance.set_real(&[], &[]), OK);
        assert_eq!(instance.get_string(&[], &mut []), OK);
        assert_eq!(instance.state(), ModelState::StepComplete);
    }

    #[test]
    fn fixed_parameters_only_before_the_end_of_initialization() {
        let (mut instance, recorder) = instantiated();
        assert_eq!(instance.set_real(&[MASS], &[2.0]), OK);
        assert_eq!(instance.enter_initialization_mode(), OK);
        assert_eq!(instance.set_real(&[MASS], &[3.0]), OK);
        assert_eq!(instance.set_integer(&[SUBSTEPS], &[4]), OK);
        assert_eq!(instance.set_string(&[LABEL], &[Some(c"mine")]), OK);
        assert_eq!(instance.exit_initialization_mode(), OK);
        recorder.take();
        assert_eq!(instance.set_real(&[MASS], &[4.0]), ERROR);
        assert_eq!(
            recorder.errors(),
            [
                "fmi2SetReal: variable mass (vr 4) with causality parameter and variability fixed cannot be set in state StepComplete."
            ]
        );
        assert_eq!(instance.state(), ModelState::Error);
        assert_eq!(real(&mut instance, MASS), 3.0);
        let mut label = [std::ptr::null()];
        assert_eq!(instance.get_string(&[LABEL], &mut label), OK);
        assert_eq!(instance.string_buffer()[0].as_c_str(), c"mine");
        assert_eq!(label[0], instance.string_buffer()[0].as_ptr());
    }

    #[test]
    fn tunable_parameters_and_inputs_during_the_simulation() {
        let (mut instance, recorder) = initialized();
        assert_eq!(instance.set_real(&[DAMPING, FORCE], &[2.0, 5.0]), OK);
        assert_eq!(instance.set_boolean(&[DAMPING_ENABLED], &[0]), OK);
        let mut enabled = [fmi2True];
        assert_eq!(instance.get_boolean(&[DAMPING_ENABLED], &mut enabled), OK);
        assert_eq!(enabled, [fmi2False]);
        assert_eq!(instance.set_integer(&[SUBSTEPS], &[3]), ERROR);
        assert!(recorder.errors()[0].contains("substeps (vr 0) with causality parameter and variability fixed cannot be set in state StepComplete"));
    }

    #[test]
    fn outputs_calculated_parameters_and_time_are_never_settable() {
        for (vr, text) in [
            (
                POSITION,
                "variable position (vr 2) with causality output and variability continuous cannot be set in state Instantiated.",
            ),
            (
                NATURAL_FREQUENCY,
                "variable naturalFrequency (vr 8) with causality calculatedParameter and variability fixed cannot be set in state Instantiated.",
            ),
            (
                TIME,
                "variable time (vr 0) with causality independent and variability continuous cannot be set in state Instantiated.",
            ),
        ] {
            let (mut instance, recorder) = instantiated();
            assert_eq!(instance.set_real(&[vr], &[1.0]), ERROR);
            assert_eq!(recorder.errors(), [format!("fmi2SetReal: {text}")]);
        }
        let (mut instance, recorder) = initialized();
        assert_eq!(instance.set_integer(&[STEP_COUNT], &[3]), ERROR);
        assert!(recorder.errors()[0].contains("stepCount (vr 1) with causality output"));
    }

    #[test]
    fn non_finite_reals_are_rejected_with_value_and_name() {
        for (value, text) in [
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
            (f64::NEG_INFINITY, "-inf"),
        ] {
            let (mut instance, recorder) = initialized();
            assert_eq!(instance.set_real(&[FORCE], &[value]), ERROR);
            assert_eq!(
                recorder.errors(),
                [format!(
                    "fmi2SetReal: value {text} for variable force (vr 1) is not a finite number."
                )]
            );
        }
        // Nothing is set when one value of the call is rejected.
        let (mut instance, _) = instantiated();
        assert_eq!(instance.set_real(&[MASS, FORCE], &[5.0, f64::NAN]), ERROR);
        assert_eq!(instance.reset(), OK);
        assert_eq!(instance.enter_initialization_mode(), OK);
        assert_eq!(real(&mut instance, MASS), 1.0);
    }

    #[test]
    fn slave_value_errors_are_reported() {
        let (mut instance, recorder) = instantiated();
        assert_eq!(instance.set_real(&[MASS], &[-1.0]), ERROR);
        assert_eq!(recorder.errors(), ["fmi2SetReal: mass must be > 0, got -1"]);
    }

    #[test]
    fn null_strings_are_rejected() {
        let (mut instance, recorder) = instantiated();
        assert_eq!(instance.set_string(&[LABEL], &[None]), ERROR);
        assert_eq!(
            recorder.errors(),
            ["fmi2SetString: the value for variable label (vr 0) is NULL."]
        );
    }

    #[test]
    fn returned_strings_stay_valid_until_the_next_call() {
        let (mut instance, _) = initialized();
        let mut first = [std::ptr::null()];
        assert_eq!(instance.get_string(&[LABEL], &mut first), OK);
        let kept = instance.string_buffer()[0].clone();
        assert_eq!(instance.do_step(0.0, 0.1, false), OK);
        assert_eq!(instance.string_buffer()[0], kept);
        assert_eq!(instance.string_buffer()[0].as_ptr(), first[0]);
    }

    #[test]
    fn input_and_output_derivatives() {
        let (mut instance, recorder) = initialized();
        assert_eq!(
            instance.set_real_input_derivatives(&[FORCE], &[1], &[10.0]),
            OK
        );
        assert_eq!(instance.do_step(0.0, 0.1, false), OK);
        assert!((real(&mut instance, FORCE) - 1.0).abs() < 1e-12);
        let mut derivative = [0.0];
        assert_eq!(
            instance.get_real_output_derivatives(&[POSITION], &[1], &mut derivative),
            OK
        );
        assert_eq!(derivative[0], real(&mut instance, VELOCITY));
        assert_eq!(
            instance.get_real_output_derivatives(&[POSITION], &[2], &mut derivative),
            ERROR
        );
        assert!(
            recorder.errors()[0].contains("must be between 1 and maxOutputDerivativeOrder = 1")
        );
        let (mut instance, recorder) = initialized();
        assert_eq!(
            instance.set_real_input_derivatives(&[MASS], &[1], &[1.0]),
            ERROR
        );
        assert!(recorder.errors()[0].contains("mass (vr 4) is not an input"));
    }

    // --- fmi2DoStep --------------------------------------------------------------------------

    #[test]
    fn do_step_rejects_non_positive_steps() {
        for (step, text) in [(0.0, "0.0"), (-0.1, "-0.1"), (f64::NAN, "NaN")] {
            let (mut instance, recorder) = initialized();
            assert_eq!(instance.do_step(0.0, step, false), ERROR);
            assert_eq!(
                recorder.errors(),
                [format!(
                    "fmi2DoStep: communication step size must be finite and > 0 but was {text}."
                )]
            );
            assert_eq!(instance.state(), ModelState::Error);
        }
    }

    #[test]
    fn do_step_checks_the_communication_point() {
        let (mut instance, recorder) = initialized();
        assert_eq!(instance.do_step(0.0, 0.1, false), OK);
        assert_eq!(instance.do_step(0.2, 0.1, false), ERROR);
        assert_eq!(
            recorder.errors(),
            ["fmi2DoStep: currentCommunicationPoint = 0.2 is not the time of the instance, 0.1."]
        );
        // Rounding differences of a importer's clock are accepted.
        let (mut instance, _) = initialized();
        let mut t = 0.0;
        for _ in 0..10 {
            assert_eq!(instance.do_step(t, 0.1, false), OK);
            t += 0.1;
        }
        assert_eq!(instance.do_step(1.0, 0.1, false), OK);
        assert_eq!(instance.do_step(1.1 + 5e-10, 0.1, false), OK);
    }

    #[test]
    fn do_step_respects_the_stop_time() {
        let (mut instance, recorder) = instantiated();
        assert_eq!(instance.setup_experiment(None, 0.0, Some(0.3)), OK);
        assert_eq!(instance.enter_initialization_mode(), OK);
        assert_eq!(instance.exit_initialization_mode(), OK);
        assert_eq!(instance.do_step(0.0, 0.1, false), OK);
        assert_eq!(instance.do_step(0.1, 0.1, false), OK);
        // 0.2 + 0.1 = 0.30000000000000004: within the tolerance of the stop time.
        assert_eq!(instance.do_step(0.2, 0.1, false), OK);
        recorder.take();
        let t = instance.time();
        assert_eq!(instance.do_step(t, 0.1, false), ERROR);
        let errors = recorder.errors();
        assert!(
            errors[0]
                .starts_with("fmi2DoStep: the step from 0.30000000000000004 over 0.1 ends at 0.4")
        );
        assert!(errors[0].contains("after the stop time 0.3"));
    }

    #[test]
    fn setup_experiment_checks_its_arguments() {
        let (mut instance, recorder) = instantiated();
        assert_eq!(instance.setup_experiment(None, 1.0, Some(0.5)), ERROR);
        assert!(
            recorder.errors()[0]
                .contains("stopTime = 0.5 must be finite and not before startTime = 1.0")
        );
        let (mut instance, recorder) = instantiated();
        assert_eq!(instance.setup_experiment(Some(-1.0), 0.0, None), ERROR);
        assert!(recorder.errors()[0].contains("tolerance = -1.0"));
    }

    // --- FMU state ---------------------------------------------------------------------------

    #[test]
    fn fmu_state_round_trip_is_bit_exact() {
        let (mut instance, recorder) = initialized();
        assert_eq!(instance.set_real(&[FORCE], &[0.3]), OK);
        for i in 0..5 {
            assert_eq!(instance.do_step(f64::from(i) * 0.1, 0.1, false), OK);
        }
        let mut slot = None;
        assert_eq!(instance.get_fmu_state(&mut slot), OK);
        let state = slot.take().unwrap();
        let mut size = 0;
        assert_eq!(instance.serialized_fmu_state_size(&state, &mut size), OK);
        let mut bytes = vec![0; size];
        assert_eq!(instance.serialize_fmu_state(&state, &mut bytes), OK);
        assert_eq!(&bytes[..6], b"KEDFMU");
        assert_eq!(bytes[6..10], STATE_FORMAT_VERSION.to_le_bytes());

        let mut reference = [0.0; 2];
        let t = instance.time();
        assert_eq!(instance.do_step(t, 0.1, false), OK);
        assert_eq!(instance.get_real(&[POSITION, VELOCITY], &mut reference), OK);

        let mut restored = None;
        assert_eq!(instance.deserialize_fmu_state(&bytes, &mut restored), OK);
        let restored = restored.unwrap();
        assert_eq!(*restored, *state);
        assert_eq!(restored.encode(), bytes);
        assert_eq!(instance.set_fmu_state(&restored), OK);
        assert_eq!(instance.time().to_bits(), t.to_bits());
        assert_eq!(encoded_state(&mut instance), bytes);
        assert_eq!(instance.do_step(t, 0.1, false), OK);
        let mut again = [0.0; 2];
        assert_eq!(instance.get_real(&[POSITION, VELOCITY], &mut again), OK);
        assert_eq!(again.map(f64::to_bits), reference.map(f64::to_bits));
        assert!(recorder.errors().is_empty());
    }

    #[test]
    fn get_fmu_state_overwrites_an_existing_state_in_place() {
        let (mut instance, _) = initialized();
        let mut slot = None;
        assert_eq!(instance.get_fmu_state(&mut slot), OK);
        let address: *const FmuState = &**slot.as_ref().unwrap();
        assert_eq!(instance.do_step(0.0, 0.1, false), OK);
        assert_eq!(instance.get_fmu_state(&mut slot), OK);
        assert_eq!(&**slot.as_ref().unwrap() as *const FmuState, address);
        assert_eq!(slot.as_ref().unwrap().time(), 0.1);
        assert_eq!(instance.free_fmu_state(&mut slot), OK);
        assert!(slot.is_none());
        assert_eq!(instance.free_fmu_state(&mut slot), OK);
    }

    #[test]
    fn set_fmu_state_restores_the_call_sequence_state() {
        let (mut instance, _) = initialized();
        let mut slot = None;
        assert_eq!(instance.get_fmu_state(&mut slot), OK);
        assert_eq!(instance.do_step(0.0, 0.1, false), OK);
        assert_eq!(instance.do_step(0.0, 0.1, false), ERROR);
        assert_eq!(instance.state(), ModelState::Error);
        assert_eq!(instance.set_fmu_state(slot.as_ref().unwrap()), OK);
        assert_eq!(instance.state(), ModelState::StepComplete);
        assert_eq!(instance.time(), 0.0);
        assert_eq!(instance.do_step(0.0, 0.1, false), OK);
    }

    fn foreign_state() -> FmuState {
        let (mut instance, _) = initialized();
        let mut slot = None;
        assert_eq!(instance.get_fmu_state(&mut slot), OK);
        let mut state = *slot.unwrap();
        state.guid = "{another model}".to_owned();
        state.model_identifier = "other".to_owned();
        state
    }

    #[test]
    fn states_of_another_model_are_rejected() {
        let foreign = foreign_state();
        let (mut instance, recorder) = initialized();
        assert_eq!(instance.set_fmu_state(&foreign), ERROR);
        let errors = recorder.errors();
        assert!(errors[0].starts_with("fmi2SetFMUstate: the FMU state belongs to model \"other\""));
        assert!(errors[0].contains(test_slave::GUID));

        let (mut instance, recorder) = initialized();
        assert_eq!(
            instance.deserialize_fmu_state(&foreign.encode(), &mut None),
            ERROR
        );
        assert!(recorder.errors()[0].contains("belongs to model \"other\""));

        let mut untagged = foreign_state();
        untagged.tag = 0;
        let (mut instance, recorder) = initialized();
        assert_eq!(instance.set_fmu_state(&untagged), ERROR);
        assert!(recorder.errors()[0].contains("does not point to an FMU state of this FMU"));
    }

    #[test]
    fn every_truncation_is_rejected() {
        let (mut instance, _) = initialized();
        assert_eq!(instance.do_step(0.0, 0.1, false), OK);
        let bytes = encoded_state(&mut instance);
        for length in 0..bytes.len() {
            let error = FmuState::decode(&bytes[..length]).unwrap_err();
            assert!(
                matches!(error, StateDecodeError::Truncated { length: l, .. } if l == length),
                "{length}: {error}"
            );
            let (mut instance, recorder) = initialized();
            let mut target = None;
            assert_eq!(
                instance.deserialize_fmu_state(&bytes[..length], &mut target),
                ERROR
            );
            assert!(target.is_none());
            assert!(
                recorder.errors()[0]
                    .starts_with("fmi2DeSerializeFMUstate: the serialized FMU state is truncated")
            );
        }
    }

    #[test]
    fn every_corrupted_byte_is_rejected() {
        let (mut instance, _) = initialized();
        let bytes = encoded_state(&mut instance);
        for position in 0..bytes.len() {
            for flip in [0x01, 0x80, 0xff] {
                let mut corrupted = bytes.clone();
                corrupted[position] ^= flip;
                assert!(
                    FmuState::decode(&corrupted).is_err(),
                    "byte {position} ^ {flip:#x} accepted"
                );
            }
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(matches!(
            FmuState::decode(&longer),
            Err(StateDecodeError::Corrupted { .. })
        ));
    }

    #[test]
    fn foreign_and_wrong_version_blobs_are_rejected() {
        let (mut instance, recorder) = initialized();
        assert_eq!(
            instance.deserialize_fmu_state(b"PK\x03\x04 not a state at all", &mut None),
            ERROR
        );
        assert!(recorder.errors()[0].contains("do not start with \"KEDFMU\""));

        let mut slot = None;
        let (mut instance, recorder) = initialized();
        assert_eq!(instance.get_fmu_state(&mut slot), OK);
        let newer = slot.unwrap().encode_with_version(2);
        assert_eq!(instance.deserialize_fmu_state(&newer, &mut None), ERROR);
        assert_eq!(
            recorder.errors(),
            [
                "fmi2DeSerializeFMUstate: the serialized FMU state has format version 2; this FMU reads version 1."
            ]
        );
        assert_eq!(
            FmuState::decode(b"KED"),
            Err(StateDecodeError::Truncated {
                length: 3,
                needed: 6
            })
        );
    }

    // --- reset, logging ----------------------------------------------------------------------

    #[test]
    fn reset_restores_the_start_values() {
        let (mut instance, _) = instantiated();
        assert_eq!(instance.set_real(&[MASS], &[7.0]), OK);
        assert_eq!(instance.setup_experiment(None, 3.0, Some(4.0)), OK);
        assert_eq!(instance.enter_initialization_mode(), OK);
        assert_eq!(instance.exit_initialization_mode(), OK);
        assert_eq!(instance.do_step(3.0, 0.5, false), OK);
        assert_eq!(instance.terminate(), OK);
        assert_eq!(instance.reset(), OK);
        assert_eq!(instance.state(), ModelState::Instantiated);
        assert_eq!(instance.time(), 0.0);
        assert_eq!(instance.stop_time(), None);
        assert_eq!(instance.enter_initialization_mode(), OK);
        assert_eq!(real(&mut instance, MASS), 1.0);
        let mut count = [9];
        assert_eq!(instance.get_integer(&[STEP_COUNT], &mut count), OK);
        assert_eq!(count, [0]);
    }

    #[test]
    fn debug_logging_categories() {
        let (mut instance, recorder) = instantiated();
        assert!(LogCategory::ALL.into_iter().all(|c| instance.is_logged(c)));
        assert_eq!(instance.set_debug_logging(false, &[]), OK);
        assert!(LogCategory::ALL.into_iter().all(|c| !instance.is_logged(c)));
        assert_eq!(instance.set_debug_logging(true, &[Some(c"logEvents")]), OK);
        assert!(instance.is_logged(LogCategory::Events));
        assert!(!instance.is_logged(LogCategory::All));
        recorder.take();
        assert_eq!(instance.enter_initialization_mode(), OK);
        assert_eq!(instance.exit_initialization_mode(), OK);
        let records = recorder.take();
        assert!(
            records
                .iter()
                .all(|(s, c, _)| *s == OK && *c == LogCategory::Events)
        );
        assert!(
            records
                .iter()
                .any(|(_, _, m)| m == "initial state: position 0.01 m, velocity 0 m/s")
        );

        assert_eq!(instance.set_debug_logging(true, &[Some(c"logAll")]), OK);
        assert_eq!(instance.do_step(0.0, 0.1, true), OK);
        let records = recorder.take();
        assert_eq!(records[0].1, LogCategory::All);
        assert!(records[0].2.starts_with(
            "fmi2DoStep(currentCommunicationPoint = 0.0, communicationStepSize = 0.1"
        ));

        // Errors are logged whatever the settings.
        assert_eq!(instance.set_debug_logging(false, &[]), OK);
        recorder.take();
        assert_eq!(instance.get_real(&[42], &mut [0.0]), ERROR);
        assert_eq!(recorder.errors().len(), 1);
    }

    #[test]
    fn unknown_or_null_log_category_is_an_error() {
        let (mut instance, recorder) = instantiated();
        assert_eq!(
            instance.set_debug_logging(true, &[Some(c"logEvents"), Some(c"logEverything")]),
            ERROR
        );
        assert_eq!(
            recorder.errors(),
            [
                "fmi2SetDebugLogging: unknown log category \"logEverything\"; the categories are logStatusError, logStatusWarning, logEvents and logAll."
            ]
        );
        let (mut instance, recorder) = instantiated();
        assert_eq!(instance.set_debug_logging(true, &[None]), ERROR);
        assert!(recorder.errors()[0].contains("categories[0] = NULL"));
    }
}
