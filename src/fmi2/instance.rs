//! One FMU instance in safe Rust: the checks every FMI call makes before it reaches the
//! [`Slave`] and the mapping of errors to `fmi2Status`.
//!
//! Every public method of [`Instance`] is one FMI function. It first checks the
//! [call-sequence table](Function::allowed_states) (`state_machine.rs`), then its arguments
//! (value references, causality and variability, finite values, lengths, the communication
//! point), then calls the slave. A failure is logged through the importer's logger
//! (`logging.rs`; the message is the single argument of a constant `"%s"` format, see
//! `ffi.rs`) and moves the instance to [`ModelState::Error`] (`fmi2Error`) or
//! [`ModelState::Fatal`] (`fmi2Fatal`); [`InstanceError::status`] is the one place where an
//! error becomes a status. FMU states are kept in the instance's [`FmuStates`]
//! (`fmu_state.rs`), the resource URI is read by `uri.rs`.

use std::any::Any;
use std::collections::HashMap;
use std::ffi::{CStr, CString, c_char};
use std::fmt;
use std::panic::{AssertUnwindSafe, catch_unwind};

use super::fmu_state::{FmuState, FmuStates, StateDecodeError};
use super::logging::{
    Log, LogCategory, LogSink, ProgressGuard, c_string_argument, c_string_list, optional_real,
};
use super::slave::{
    Causality, ModelDescription, Slave, SlaveError, SlaveFactory, Variability, Variable,
    VariableType,
};
use super::state_machine::{Function, ModelState, S, SETTERS, states};
use super::types::{
    fmi2Boolean, fmi2FMUstate, fmi2False, fmi2Status, fmi2StatusKind, fmi2True, fmi2Type,
};
use super::uri::resource_path_from_uri;
use super::xml::{causality_name, check_description, type_name, variability_name};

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

/// The state behind `handle` in `states`: refused when NULL or not a state the instance
/// handed out (the pointer is only compared, never dereferenced).
fn known_state(
    states: &FmuStates,
    function: Function,
    handle: fmi2FMUstate,
) -> Result<&FmuState, InstanceError> {
    if handle.is_null() {
        return Err(InstanceError::InvalidArgument {
            function: function.name(),
            message: "Invalid argument FMUstate = NULL.".to_owned(),
        });
    }
    states
            .get(handle)
            .ok_or_else(|| InstanceError::InvalidArgument {
                function: function.name(),
                message: format!(
                    "FMUstate = {handle:p} is not an FMU state of this instance (it was not returned by fmi2GetFMUstate or fmi2DeSerializeFMUstate of this instance, or it was freed)."
                ),
            })
}

/// One FMU instance: the [`Slave`] behind it, the call-sequence state and the data the FMI
/// layer keeps itself (time, stop time, log settings, the strings handed out by
/// `fmi2GetString`, the FMU states handed out).
pub struct Instance {
    name: String,
    log: Log,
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
    /// The FMU states handed out and not yet freed.
    fmu_states: FmuStates,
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
            log: Log::new(logger, logging_on),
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
            fmu_states: FmuStates::default(),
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
        self.log.debug.is_enabled(category)
    }

    /// Number of FMU states handed out and not yet freed.
    pub fn fmu_state_count(&self) -> usize {
        self.fmu_states.len()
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
        self.log.status(status, LogCategory::StatusError, &message);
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
        self.log.trace(function.name(), arguments);
    }

    /// Logs a message of the model or a state transition (category `logEvents`).
    fn event(&self, message: &str) {
        self.log.event(message);
    }

    /// Answers `fmi2Discard` with a logged explanation (category `logStatusWarning`). The
    /// state does not change.
    fn discard(&self, function: Function, message: &str) -> fmi2Status {
        self.log.status(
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
            instance.log.debug.set(logging_on, &selected);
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
        self.call(function, |instance| {
            let call = instance.observed();
            let messages = instance.slave.exit_initialization();
            instance.unobserved(call);
            let messages = messages.map_err(slave_error(function))?;
            for message in &messages {
                instance.event(message);
            }
            instance.state = ModelState::StepComplete;
            instance.event(&format!(
                "initialized at t = {:?} s; ready to step",
                instance.time
            ));
            Ok(instance.warn(function))
        })
        .unwrap_or_else(|status| status)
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
        // Outputs read in initialization mode may build the initial state.
        let call = (self.state == ModelState::InitializationMode).then(|| self.observed());
        let status = ok(self.get_values(
            Function::GetReal,
            VariableType::Real,
            value_references,
            values,
            |slave, vr| slave.get_real(vr),
        ));
        if let Some(call) = call {
            self.unobserved(call);
        }
        status
    }

    /// Gives the slave the progress reporter of the call under way ([`Log::progress`]);
    /// [`Instance::unobserved`] takes it back when the call returns.
    fn observed(&mut self) -> ProgressGuard {
        let (progress, call) = self.log.progress();
        self.slave.observe_progress(Some(progress));
        call
    }

    fn unobserved(&mut self, call: ProgressGuard) {
        self.slave.observe_progress(None);
        drop(call);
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

    /// `fmi2GetFMUstate`: a new state when `*target` is NULL, else the state `*target` points
    /// to overwritten in place; refused when `*target` is not a state this instance handed out.
    pub fn get_fmu_state(&mut self, target: &mut fmi2FMUstate) -> fmi2Status {
        let function = Function::GetFMUstate;
        self.trace(
            function,
            format_args!("existing state = {}", !target.is_null()),
        );
        ok(self.call(function, |instance| {
            if !target.is_null() {
                instance.own_state(function, *target)?;
            }
            let state = FmuState {
                guid: instance.guid.clone(),
                model_identifier: instance.model_identifier.clone(),
                state: instance.state,
                time: instance.time,
                start_time: instance.start_time,
                stop_time: instance.stop_time,
                tolerance: instance.tolerance,
                slave: instance.slave.snapshot(),
            };
            instance.store_state(state, target);
            Ok(())
        }))
    }

    /// `state` into the state `*target` points to (one of ours, checked), or into a new one.
    fn store_state(&mut self, state: FmuState, target: &mut fmi2FMUstate) {
        match self.fmu_states.get_mut(*target) {
            Some(existing) => *existing = state,
            None => *target = self.fmu_states.insert(state),
        }
    }

    /// The state behind `handle`: refused when NULL or not a state this instance handed out
    /// (the pointer is only compared, never dereferenced).
    fn own_state(
        &self,
        function: Function,
        handle: fmi2FMUstate,
    ) -> Result<&FmuState, InstanceError> {
        known_state(&self.fmu_states, function, handle)
    }

    /// Refuses a (decoded) state of another model.
    fn check_same_model(&self, function: Function, state: &FmuState) -> Result<(), InstanceError> {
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
    pub fn set_fmu_state(&mut self, handle: fmi2FMUstate) -> fmi2Status {
        let function = Function::SetFMUstate;
        match self.fmu_states.get(handle) {
            Some(state) => {
                let (time, saved_in) = (state.time, state.state);
                self.trace(
                    function,
                    format_args!("state taken at t = {time:?} in {saved_in}"),
                );
            }
            None => self.trace(function, format_args!("FMUstate = {handle:p}")),
        }
        ok(self.call(function, |instance| {
            let state = known_state(&instance.fmu_states, function, handle)?;
            instance.check_same_model(function, state)?;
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

    /// `fmi2FreeFMUstate`: forgets and drops the state `*target` points to and sets
    /// `*target` to NULL (NULL is fine and does nothing); refused for a pointer this instance
    /// did not hand out.
    pub fn free_fmu_state(&mut self, target: &mut fmi2FMUstate) -> fmi2Status {
        let function = Function::FreeFMUstate;
        self.trace(function, format_args!("FMUstate = {:p}", *target));
        ok(self.call(function, |instance| {
            if target.is_null() {
                return Ok(());
            }
            instance.own_state(function, *target)?;
            instance.fmu_states.remove(*target);
            *target = std::ptr::null_mut();
            Ok(())
        }))
    }

    /// `fmi2SerializedFMUstateSize`.
    pub fn serialized_fmu_state_size(
        &mut self,
        handle: fmi2FMUstate,
        size: &mut usize,
    ) -> fmi2Status {
        let function = Function::SerializedFMUstateSize;
        self.trace(function, format_args!("FMUstate = {handle:p}"));
        ok(self.call(function, |instance| {
            *size = instance.own_state(function, handle)?.encode().len();
            Ok(())
        }))
    }

    /// `fmi2SerializeFMUstate`: `buffer` must have exactly the size from
    /// `fmi2SerializedFMUstateSize`.
    pub fn serialize_fmu_state(&mut self, handle: fmi2FMUstate, buffer: &mut [u8]) -> fmi2Status {
        let function = Function::SerializeFMUstate;
        self.trace(
            function,
            format_args!("FMUstate = {handle:p}, size = {}", buffer.len()),
        );
        ok(self.call(function, |instance| {
            let bytes = instance.own_state(function, handle)?.encode();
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

    /// `fmi2DeSerializeFMUstate`: a new state when `*target` is NULL, else the state
    /// `*target` points to (one of ours) overwritten. Rejects truncated, foreign,
    /// wrong-version and corrupted bytes and states of another model.
    pub fn deserialize_fmu_state(&mut self, bytes: &[u8], target: &mut fmi2FMUstate) -> fmi2Status {
        let function = Function::DeSerializeFMUstate;
        self.trace(function, format_args!("size = {}", bytes.len()));
        ok(self.call(function, |instance| {
            if !target.is_null() {
                instance.own_state(function, *target)?;
            }
            let state =
                FmuState::decode(bytes).map_err(|error| InstanceError::InvalidFmuState {
                    function: function.name(),
                    error,
                })?;
            instance.check_same_model(function, &state)?;
            instance.store_state(state, target);
            Ok(())
        }))
    }

    /// `fmi2GetDirectionalDerivative`: `dv_unknown` = J `dv_known` with J the partial
    /// derivatives of the Real outputs `unknowns` with respect to the Real inputs `knowns`
    /// at the current communication point. Refuses a model without the capability, empty
    /// lists, unknown value references, unknowns that are not outputs and knowns that are
    /// not inputs (naming the variable) and non-finite seeds.
    pub fn get_directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> fmi2Status {
        let function = Function::GetDirectionalDerivative;
        self.trace(
            function,
            format_args!(
                "vUnknown_ref = {unknowns:?}, vKnown_ref = {knowns:?}, dvKnown = {dv_known:?}"
            ),
        );
        ok(self.call(function, |instance| {
            if !instance.description().capabilities.provides_directional_derivative {
                return Err(InstanceError::Unsupported {
                    function: function.name(),
                    reason: "directional derivatives are not provided (providesDirectionalDerivative=\"false\").",
                });
            }
            let invalid = |message: String| InstanceError::InvalidArgument {
                function: function.name(),
                message,
            };
            if unknowns.is_empty() {
                return Err(invalid(
                    "nUnknown = 0: there is no unknown to differentiate (vUnknown_ref must list Real outputs)."
                        .into(),
                ));
            }
            if knowns.is_empty() {
                return Err(invalid(
                    "nKnown = 0: there is no known to differentiate by (vKnown_ref must list Real inputs)."
                        .into(),
                ));
            }
            lengths_match(function, unknowns.len(), dv_unknown.len())?;
            lengths_match(function, knowns.len(), dv_known.len())?;
            for &value_reference in unknowns {
                let variable = instance.variable(function, VariableType::Real, value_reference)?;
                if variable.causality != Causality::Output {
                    return Err(invalid(format!(
                        "vUnknown_ref: variable {} (vr {value_reference}) has causality {}; the unknowns of a co-simulation directional derivative are outputs.",
                        variable.name,
                        causality_name(variable.causality)
                    )));
                }
            }
            for (&value_reference, &seed) in knowns.iter().zip(dv_known) {
                let variable = instance.variable(function, VariableType::Real, value_reference)?;
                if variable.causality != Causality::Input {
                    return Err(invalid(format!(
                        "vKnown_ref: variable {} (vr {value_reference}) has causality {}; the knowns of a co-simulation directional derivative are inputs.",
                        variable.name,
                        causality_name(variable.causality)
                    )));
                }
                if !seed.is_finite() {
                    return Err(invalid(format!(
                        "dvKnown = {seed:?} for variable {} (vr {value_reference}) is not a finite number.",
                        variable.name
                    )));
                }
            }
            instance
                .slave
                .directional_derivative(unknowns, knowns, dv_known, dv_unknown)
                .map_err(slave_error(function))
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
        self.call(function, |instance| {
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
            Ok(instance.warn(function))
        })
        .unwrap_or_else(|status| status)
    }

    /// Logs the slave's pending warnings under `logStatusWarning` (always logged); the status
    /// of the call: `fmi2Warning` if there were any, else `fmi2OK`.
    fn warn(&mut self, function: Function) -> fmi2Status {
        let warnings = self.slave.take_warnings();
        for warning in &warnings {
            self.log.status(
                fmi2Status::fmi2Warning,
                LogCategory::StatusWarning,
                &format!("{}: {warning}", function.name()),
            );
        }
        if warnings.is_empty() {
            fmi2Status::fmi2OK
        } else {
            fmi2Status::fmi2Warning
        }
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
        if !self.fmu_states.is_empty() {
            self.event(&format!(
                "fmi2FreeInstance: releasing {} FMU states the importer did not free",
                self.fmu_states.len()
            ));
        }
        let Instance {
            slave,
            log,
            fmu_states,
            ..
        } = self;
        drop(fmu_states);
        if let Err(payload) = catch_unwind(AssertUnwindSafe(move || drop(slave))) {
            log.status(
                fmi2Status::fmi2Fatal,
                LogCategory::StatusError,
                &format!(
                    "fmi2FreeInstance: internal error (panic) while releasing the model: {}",
                    panic_message(payload.as_ref())
                ),
            );
        }
    }

    /// Keeps a state made elsewhere, as if this instance had handed it out.
    #[cfg(test)]
    pub(crate) fn adopt_state(&mut self, state: FmuState) -> fmi2FMUstate {
        self.fmu_states.insert(state)
    }

    #[cfg(test)]
    pub(crate) fn force_state(&mut self, state: ModelState) {
        self.state = state;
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
            crate::fmi2::test_slave::create,
        );
        (instance, recorder)
    }

    fn instantiated() -> (Instance, Recorder) {
        let uri = resource_uri();
        let (instance, recorder) = instantiate_with(
            c"toy1",
            fmi2Type::fmi2CoSimulation,
            crate::fmi2::test_slave::GUID,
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

    /// A new FMU state of the instance (its handle).
    fn new_state(instance: &mut Instance) -> fmi2FMUstate {
        let mut slot = std::ptr::null_mut();
        assert_eq!(instance.get_fmu_state(&mut slot), OK);
        assert!(!slot.is_null());
        slot
    }

    /// The state behind a handle of the instance.
    fn state_of(instance: &Instance, handle: fmi2FMUstate) -> &FmuState {
        instance
            .fmu_states
            .get(handle)
            .expect("a state of the instance")
    }

    fn encoded_state(instance: &mut Instance) -> Vec<u8> {
        let handle = new_state(instance);
        let bytes = state_of(instance, handle).encode();
        assert_eq!(instance.free_fmu_state(&mut { handle }), OK);
        bytes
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
        assert!(errors[0].contains("{wrong}") && errors[0].contains(crate::fmi2::test_slave::GUID));
    }

    #[test]
    fn instantiate_rejects_model_exchange_and_unknown_types() {
        let uri = resource_uri();
        let (instance, recorder) = instantiate_with(
            c"x",
            fmi2Type::fmi2ModelExchange,
            crate::fmi2::test_slave::GUID,
            Some(&uri),
        );
        assert!(instance.is_none());
        assert!(recorder.errors()[0].contains("fmi2ModelExchange is not supported"));
        let (instance, recorder) =
            instantiate_with(c"x", fmi2Type(7), crate::fmi2::test_slave::GUID, Some(&uri));
        assert!(instance.is_none());
        assert!(recorder.errors()[0].contains("fmuType = 7"));
    }

    #[test]
    fn instantiate_rejects_null_or_blank_name_and_null_guid() {
        let recorder = Recorder::default();
        let uri = resource_uri();
        let guid = CString::new(crate::fmi2::test_slave::GUID).unwrap();
        let none = Instance::instantiate(
            None,
            fmi2Type::fmi2CoSimulation,
            Some(&guid),
            Some(&uri),
            false,
            Box::new(recorder.clone()),
            crate::fmi2::test_slave::create,
        );
        assert!(none.is_none());
        assert_eq!(
            recorder.errors(),
            ["fmi2Instantiate: Invalid argument instanceName = NULL."]
        );
        let (blank, recorder) = instantiate_with(
            c"  ",
            fmi2Type::fmi2CoSimulation,
            crate::fmi2::test_slave::GUID,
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
            crate::fmi2::test_slave::create,
        );
        assert!(none.is_none());
        assert_eq!(
            recorder.errors(),
            ["fmi2Instantiate: Invalid argument fmuGUID = NULL."]
        );
    }

    #[test]
    fn instantiate_passes_none_for_missing_or_unusable_resources() {
        let (instance, recorder) = instantiate_with(
            c"x",
            fmi2Type::fmi2CoSimulation,
            crate::fmi2::test_slave::GUID,
            None,
        );
        assert!(instance.is_none());
        assert_eq!(
            recorder.errors(),
            ["fmi2Instantiate: the resources folder is missing (no fmuResourceLocation)"]
        );
        let (instance, recorder) = instantiate_with(
            c"x",
            fmi2Type::fmi2CoSimulation,
            crate::fmi2::test_slave::GUID,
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
            crate::fmi2::test_slave::GUID,
            Some(c"file:///no/such/folder"),
        );
        assert!(instance.is_none());
        assert!(recorder.errors()[0].contains("/no/such/folder does not exist"));
    }

    #[test]
    fn instantiate_rejects_a_broken_variable_table() {
        fn broken(_: &str, _: Option<&std::path::Path>) -> Result<Box<dyn Slave>, SlaveError> {
            let mut description = crate::fmi2::test_slave::description();
            description.variables[1].start = None;
            Ok(Box::new(
                crate::fmi2::test_slave::Oscillator::with_description(description),
            ))
        }
        let recorder = Recorder::default();
        let guid = CString::new(crate::fmi2::test_slave::GUID).unwrap();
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
            Function::GetFMUstate => instance.get_fmu_state(&mut std::ptr::null_mut()),
            Function::SetFMUstate => {
                let saved = instance.state();
                instance.force_state(ModelState::StepComplete);
                let slot = new_state(instance);
                instance.force_state(saved);
                instance.set_fmu_state(slot)
            }
            Function::FreeFMUstate => instance.free_fmu_state(&mut std::ptr::null_mut()),
            Function::SerializedFMUstateSize | Function::SerializeFMUstate => {
                let saved = instance.state();
                instance.force_state(ModelState::StepComplete);
                let slot = new_state(instance);
                instance.force_state(saved);
                let mut size = 0;
                if function == Function::SerializedFMUstateSize {
                    instance.serialized_fmu_state_size(slot, &mut size)
                } else {
                    let mut buffer = vec![0; state_of(instance, slot).encode().len()];
                    instance.serialize_fmu_state(slot, &mut buffer)
                }
            }
            Function::DeSerializeFMUstate => {
                let saved = instance.state();
                instance.force_state(ModelState::StepComplete);
                let bytes = encoded_state(instance);
                instance.force_state(saved);
                instance.deserialize_fmu_state(&bytes, &mut std::ptr::null_mut())
            }
            Function::GetDirectionalDerivative => {
                let mut out = [0.0];
                instance.get_directional_derivative(&[POSITION], &[FORCE], &[1.0], &mut out)
            }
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
        let mut out = [0.0];
        assert_eq!(
            instance.get_directional_derivative(&[POSITION], &[FORCE], &[1.0], &mut out),
            ERROR
        );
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
        let state = new_state(&mut instance);
        let mut size = 0;
        assert_eq!(instance.serialized_fmu_state_size(state, &mut size), OK);
        let mut bytes = vec![0; size];
        assert_eq!(instance.serialize_fmu_state(state, &mut bytes), OK);
        assert_eq!(&bytes[..6], b"KEDFMU");
        assert_eq!(
            bytes[6..8],
            crate::fmi2::fmu_state::STATE_FORMAT_VERSION.to_le_bytes()
        );

        let mut reference = [0.0; 2];
        let t = instance.time();
        assert_eq!(instance.do_step(t, 0.1, false), OK);
        assert_eq!(instance.get_real(&[POSITION, VELOCITY], &mut reference), OK);

        let mut restored = std::ptr::null_mut();
        assert_eq!(instance.deserialize_fmu_state(&bytes, &mut restored), OK);
        assert_ne!(restored, state);
        assert_eq!(state_of(&instance, restored), state_of(&instance, state));
        assert_eq!(state_of(&instance, restored).encode(), bytes);
        assert_eq!(instance.set_fmu_state(restored), OK);
        assert_eq!(instance.time().to_bits(), t.to_bits());
        assert_eq!(encoded_state(&mut instance), bytes);
        assert_eq!(instance.do_step(t, 0.1, false), OK);
        let mut again = [0.0; 2];
        assert_eq!(instance.get_real(&[POSITION, VELOCITY], &mut again), OK);
        assert_eq!(again.map(f64::to_bits), reference.map(f64::to_bits));
        assert!(recorder.errors().is_empty());
        assert_eq!(instance.fmu_state_count(), 2);
    }

    #[test]
    fn get_fmu_state_overwrites_an_existing_state_in_place() {
        let (mut instance, _) = initialized();
        let mut slot = new_state(&mut instance);
        let address = slot;
        assert_eq!(instance.do_step(0.0, 0.1, false), OK);
        assert_eq!(instance.get_fmu_state(&mut slot), OK);
        assert_eq!(slot, address);
        assert_eq!(state_of(&instance, slot).time(), 0.1);
        assert_eq!(instance.fmu_state_count(), 1);
        // Deserializing into it overwrites it in place too.
        let bytes = encoded_state(&mut instance);
        assert_eq!(instance.deserialize_fmu_state(&bytes, &mut slot), OK);
        assert_eq!(slot, address);
        assert_eq!(instance.free_fmu_state(&mut slot), OK);
        assert!(slot.is_null());
        assert_eq!(instance.fmu_state_count(), 0);
        assert_eq!(instance.free_fmu_state(&mut slot), OK);
    }

    #[test]
    fn set_fmu_state_restores_the_call_sequence_state() {
        let (mut instance, _) = initialized();
        let slot = new_state(&mut instance);
        assert_eq!(instance.do_step(0.0, 0.1, false), OK);
        assert_eq!(instance.do_step(0.0, 0.1, false), ERROR);
        assert_eq!(instance.state(), ModelState::Error);
        assert_eq!(instance.set_fmu_state(slot), OK);
        assert_eq!(instance.state(), ModelState::StepComplete);
        assert_eq!(instance.time(), 0.0);
        assert_eq!(instance.do_step(0.0, 0.1, false), OK);
    }

    fn foreign_state() -> FmuState {
        let (mut instance, _) = initialized();
        let slot = new_state(&mut instance);
        let mut state = state_of(&instance, slot).clone();
        state.guid = "{another model}".to_owned();
        state.model_identifier = "other".to_owned();
        state
    }

    #[test]
    fn states_of_another_model_are_rejected() {
        let (mut instance, recorder) = initialized();
        let foreign = instance.adopt_state(foreign_state());
        assert_eq!(instance.set_fmu_state(foreign), ERROR);
        let errors = recorder.errors();
        assert!(errors[0].starts_with("fmi2SetFMUstate: the FMU state belongs to model \"other\""));
        assert!(errors[0].contains(crate::fmi2::test_slave::GUID));

        let (mut instance, recorder) = initialized();
        let mut target = std::ptr::null_mut();
        assert_eq!(
            instance.deserialize_fmu_state(&foreign_state().encode(), &mut target),
            ERROR
        );
        assert!(target.is_null());
        assert!(recorder.errors()[0].contains("belongs to model \"other\""));
    }

    /// A pointer the instance did not hand out (of another instance, freed, a stray address)
    /// is refused by every function that takes one, and the instance's states are untouched.
    #[test]
    fn unknown_state_pointers_are_refused_never_dereferenced() {
        let (mut other, _) = initialized();
        let of_other = new_state(&mut other);
        let (mut instance, recorder) = initialized();
        let own = new_state(&mut instance);
        let mut freed = new_state(&mut instance);
        let stale = freed;
        assert_eq!(instance.free_fmu_state(&mut freed), OK);
        let stray: fmi2FMUstate = std::ptr::without_provenance_mut(0x10);
        for pointer in [of_other, stale, stray] {
            let message = format!("FMUstate = {pointer:p} is not an FMU state of this instance");
            let mut size = 0;
            let mut slot = pointer;
            let statuses = [
                instance.set_fmu_state(pointer),
                instance.serialized_fmu_state_size(pointer, &mut size),
                instance.serialize_fmu_state(pointer, &mut [0; 4]),
                instance.get_fmu_state(&mut slot),
                instance.deserialize_fmu_state(&encoded_state(&mut other), &mut slot),
                instance.free_fmu_state(&mut slot),
            ];
            assert_eq!(statuses, [ERROR; 6]);
            assert_eq!(slot, pointer);
            let errors = recorder.errors();
            assert_eq!(errors.len(), 6);
            assert!(errors.iter().all(|e| e.contains(&message)), "{errors:?}");
            assert_eq!(instance.set_fmu_state(own), OK);
        }
        assert_eq!(instance.fmu_state_count(), 1);
        assert_eq!(instance.set_fmu_state(std::ptr::null_mut()), ERROR);
        assert!(recorder.errors()[0].ends_with("Invalid argument FMUstate = NULL."));
    }

    #[test]
    fn every_truncation_is_rejected() {
        let (mut instance, _) = initialized();
        assert_eq!(instance.do_step(0.0, 0.1, false), OK);
        let bytes = encoded_state(&mut instance);
        for length in 0..bytes.len() {
            let error = FmuState::decode(&bytes[..length]).unwrap_err();
            assert_eq!(error, StateDecodeError::Truncated { length });
            let (mut instance, recorder) = initialized();
            let mut target = std::ptr::null_mut();
            assert_eq!(
                instance.deserialize_fmu_state(&bytes[..length], &mut target),
                ERROR
            );
            assert!(target.is_null());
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
            instance
                .deserialize_fmu_state(b"PK\x03\x04 not a state at all", &mut std::ptr::null_mut()),
            ERROR
        );
        assert!(recorder.errors()[0].contains("do not start with \"KEDFMU\""));

        // A blob of format version 1 (the hand-written layout before the codec): the version
        // was a u32, so its low half is read as 1.
        let (mut instance, recorder) = initialized();
        let mut old = encoded_state(&mut instance);
        old.splice(6..8, [1, 0, 0, 0]);
        let body = old.len() - 8;
        let checksum = crate::codec::fnv1a64(&old[..body]);
        old[body..].copy_from_slice(&checksum.to_le_bytes());
        assert_eq!(
            instance.deserialize_fmu_state(&old, &mut std::ptr::null_mut()),
            ERROR
        );
        assert_eq!(
            recorder.errors(),
            [
                "fmi2DeSerializeFMUstate: the serialized FMU state has format version 1; this FMU reads version 2."
            ]
        );
        assert_eq!(
            FmuState::decode(b"KED"),
            Err(StateDecodeError::Truncated { length: 3 })
        );
    }

    #[test]
    fn free_instance_releases_the_states_the_importer_kept() {
        let (mut instance, recorder) = initialized();
        for _ in 0..3 {
            new_state(&mut instance);
        }
        assert_eq!(instance.fmu_state_count(), 3);
        instance.free();
        assert!(
            recorder
                .take()
                .iter()
                .any(|(_, _, m)| m.contains("releasing 3 FMU states the importer did not free"))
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

    /// Issue 11 item 8: after `loggingOn = true` at instantiation, a list of categories with
    /// `loggingOn = true` enables exactly those, so the `logAll` trace stops.
    #[test]
    fn a_category_list_enables_exactly_those() {
        let (mut instance, recorder) = initialized();
        assert_eq!(instance.do_step(0.0, 0.1, false), OK);
        assert!(
            recorder
                .take()
                .iter()
                .any(|(_, c, _)| *c == LogCategory::All)
        );
        assert_eq!(
            instance.set_debug_logging(true, &[Some(c"logEvents"), Some(c"logStatusError")]),
            OK
        );
        assert!(!instance.is_logged(LogCategory::All));
        recorder.take();
        assert_eq!(instance.do_step(0.1, 0.1, false), OK);
        assert_eq!(instance.terminate(), OK);
        let records = recorder.take();
        assert!(
            records.iter().all(|(_, c, _)| *c == LogCategory::Events),
            "{records:?}"
        );
        assert!(
            records
                .iter()
                .any(|(_, _, m)| m.starts_with("terminated at t = 0.2"))
        );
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
