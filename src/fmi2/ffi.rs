//! The C side of the FMI 2.0 functions and the macro that exports them
//! ([`export_fmi2!`](crate::export_fmi2)): the only unsafe code of the crate.
//!
//! `fmi2_do_step` here is `fmi2DoStep` with the C signature, as a Rust function; the macro
//! defines the exported `extern "C" fn fmi2DoStep` as one call of it (and passes the model's
//! [`SlaveFactory`] to [`fmi2_instantiate`]). Each function turns the C arguments into safe
//! Rust (null checks, slices, C strings), then calls one [`Instance`] method inside
//! `catch_unwind`, so a panic becomes `fmi2Fatal` with a logged message and never unwinds
//! into the host (the release profile keeps `panic = "unwind"` for this). The instance is a
//! `Box<Instance>` whose pointer is the `fmi2Component`; `fmi2FreeInstance` takes the box back
//! and drops it. An `fmi2FMUstate` the importer passes is never dereferenced: the instance
//! looks it up among the states it handed out (`fmu_state.rs`). There is no global state.
//!
//! Contract with the importer, as in the standard: a component is NULL or a pointer returned
//! by `fmi2Instantiate` and not yet freed, used by one thread at a time; arrays have the length
//! passed with them; strings are NUL-terminated; FMU states are NULL or pointers returned by
//! this instance's `fmi2GetFMUstate` / `fmi2DeSerializeFMUstate` and not yet freed (anything
//! else is refused with `fmi2Error`, see above). A NULL
//! component makes a function return `fmi2Error` (or do nothing, for `fmi2FreeInstance`),
//! since there is no instance to log through.
#![allow(unsafe_code, non_snake_case)]

use std::ffi::{CStr, CString, c_char};
use std::mem::size_of;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::ptr::null_mut;

use super::instance::{Instance, panic_message};
use super::logging::{LogCategory, LogSink};
use super::slave::SlaveFactory;
use super::state_machine::Function;
use super::types::{
    TYPES_PLATFORM, VERSION, fmi2Boolean, fmi2Byte, fmi2CallbackFunctions, fmi2CallbackLogger,
    fmi2Component, fmi2ComponentEnvironment, fmi2FMUstate, fmi2False, fmi2Integer, fmi2Real,
    fmi2Status, fmi2StatusKind, fmi2String, fmi2Type, fmi2ValueReference,
};

use fmi2Status::{fmi2Error, fmi2Fatal};

/// The importer's logger callback with its component environment and the instance name.
#[derive(Clone)]
struct CallbackLogger {
    logger: Option<fmi2CallbackLogger>,
    environment: fmi2ComponentEnvironment,
    instance_name: CString,
}

// SAFETY: the logger moves with its instance (which the importer may call from one thread and
// then another, never from two at once) into the instance's `Log`, whose lock every message
// passes, so the importer's logger is never called concurrently; and it is called only during
// an FMI call on the instance: the instance's own messages, and those of the progress
// reporters of `Log::progress`, which the call's guard revokes when the call returns (waiting
// for a message under way), whatever a slave does with them. The component environment and
// the logger are valid during a call; `environment` is an opaque pointer the FMU only passes
// back to the logger.
unsafe impl Send for CallbackLogger {}

impl LogSink for CallbackLogger {
    fn log(&self, status: fmi2Status, category: LogCategory, message: &str) {
        let Some(logger) = self.logger else {
            return;
        };
        let message = if message.contains('\0') {
            message.replace('\0', "\u{FFFD}")
        } else {
            message.to_owned()
        };
        let message = CString::new(message).unwrap_or_default();
        // SAFETY: `logger` is the importer's callback with the FMI 2.0 logger signature. The
        // message is passed as the argument of a constant "%s" format, never as the format,
        // so a '%' in it is not interpreted; all strings are NUL-terminated and live across
        // the call.
        unsafe {
            logger(
                self.environment,
                self.instance_name.as_ptr(),
                status,
                category.c_name().as_ptr(),
                c"%s".as_ptr(),
                message.as_ptr(),
            );
        }
    }
}

/// The instance behind a component, or `None` for NULL.
///
/// # Safety
/// `c` is NULL or a live component from `fmi2Instantiate`, not used concurrently.
unsafe fn instance<'a>(c: fmi2Component) -> Option<&'a mut Instance> {
    // SAFETY: by the contract above, a non-null `c` points to a live `Instance` that nobody
    // else accesses during this call.
    unsafe { c.cast::<Instance>().as_mut() }
}

/// A C string argument, or `None` for NULL.
///
/// # Safety
/// `s` is NULL or a NUL-terminated string that outlives `'a`.
unsafe fn c_str<'a>(s: fmi2String) -> Option<&'a CStr> {
    if s.is_null() {
        None
    } else {
        // SAFETY: non-null and NUL-terminated by the contract above.
        Some(unsafe { CStr::from_ptr(s) })
    }
}

/// Checks an array argument: NULL is fine only for length 0, and the length must describe
/// an allocation that can exist. The error is the message to log.
fn check_array<T>(pointer: *const T, length: usize, name: &str) -> Result<(), String> {
    if length == 0 {
        Ok(())
    } else if pointer.is_null() {
        Err(format!("Invalid argument {name} = NULL."))
    } else if length > isize::MAX as usize / size_of::<T>().max(1) {
        Err(format!(
            "Invalid argument: {length} elements of {name} cannot exist."
        ))
    } else {
        Ok(())
    }
}

/// An input array (after [`check_array`]).
///
/// # Safety
/// Unless `length` is 0, `pointer` points to `length` initialised elements that outlive `'a`
/// and are not written during it.
unsafe fn input<'a, T>(pointer: *const T, length: usize) -> &'a [T] {
    if length == 0 {
        &[]
    } else {
        // SAFETY: non-null (checked), valid for `length` elements by the contract above.
        unsafe { std::slice::from_raw_parts(pointer, length) }
    }
}

/// An output array (after [`check_array`]).
///
/// # Safety
/// Unless `length` is 0, `pointer` points to `length` writable elements that outlive `'a`
/// and are not accessed otherwise during it.
unsafe fn output<'a, T>(pointer: *mut T, length: usize) -> &'a mut [T] {
    if length == 0 {
        &mut []
    } else {
        // SAFETY: non-null (checked), valid and exclusive for `length` elements by the
        // contract above.
        unsafe { std::slice::from_raw_parts_mut(pointer, length) }
    }
}

/// Runs one instance method; a panic becomes `fmi2Fatal` with a logged message.
fn guarded(
    instance: &mut Instance,
    function: Function,
    body: impl FnOnce(&mut Instance) -> fmi2Status,
) -> fmi2Status {
    match catch_unwind(AssertUnwindSafe(|| body(&mut *instance))) {
        Ok(status) => status,
        Err(payload) => catch_unwind(AssertUnwindSafe(|| {
            instance.panicked(function, payload.as_ref())
        }))
        .unwrap_or(fmi2Fatal),
    }
}

/// The importer's `fmi2FMUstate` variable behind a non-null `*mut fmi2FMUstate` argument.
///
/// # Safety
/// `slot` is non-null and points to the importer's `fmi2FMUstate` variable, valid for reads
/// and writes and not accessed otherwise during `'a`.
unsafe fn state_slot<'a>(slot: *mut fmi2FMUstate) -> &'a mut fmi2FMUstate {
    // SAFETY: non-null (checked by the caller) and valid by the contract above. The value
    // it holds is only compared with the states the instance handed out, never dereferenced.
    unsafe { &mut *slot }
}

// -------------------------------------------------------------------------------------------
// Inquire platform and version, logging.

pub fn fmi2_get_types_platform() -> *const c_char {
    TYPES_PLATFORM.as_ptr()
}

pub fn fmi2_get_version() -> *const c_char {
    VERSION.as_ptr()
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_set_debug_logging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::SetDebugLogging;
    if let Err(message) = check_array(categories, nCategories, "categories") {
        return instance.invalid_argument(function, &message);
    }
    // SAFETY: `categories` holds `nCategories` strings, each NULL or NUL-terminated.
    let categories: Vec<Option<&CStr>> = unsafe { input(categories, nCategories) }
        .iter()
        // SAFETY: each element is NULL or a NUL-terminated string living across the call.
        .map(|&category| unsafe { c_str(category) })
        .collect();
    guarded(instance, function, |i| {
        i.set_debug_logging(loggingOn != fmi2False, &categories)
    })
}

// -------------------------------------------------------------------------------------------
// Creation and destruction.

/// # Safety
/// See the module documentation; `functions` is NULL or points to the importer's callbacks.
#[allow(clippy::too_many_arguments)] // The seven of the standard and the factory.
pub unsafe fn fmi2_instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
    factory: SlaveFactory,
) -> fmi2Component {
    let _ = visible;
    // SAFETY: `functions` is NULL or points to a valid `fmi2CallbackFunctions`.
    let Some(functions) = (unsafe { functions.as_ref() }).copied() else {
        return null_mut();
    };
    // SAFETY: the string arguments are NULL or NUL-terminated and live across the call.
    let (name, guid, location) = unsafe {
        (
            c_str(instanceName),
            c_str(fmuGUID),
            c_str(fmuResourceLocation),
        )
    };
    let logger = CallbackLogger {
        logger: functions.logger,
        environment: functions.componentEnvironment,
        instance_name: name.map(CStr::to_owned).unwrap_or_default(),
    };
    let fallback = logger.clone();
    let created = catch_unwind(AssertUnwindSafe(|| {
        Instance::instantiate(
            name,
            fmuType,
            guid,
            location,
            loggingOn != fmi2False,
            Box::new(logger),
            factory,
        )
    }));
    match created {
        Ok(Some(instance)) => Box::into_raw(Box::new(instance)).cast(),
        Ok(None) => null_mut(),
        Err(payload) => {
            let message = format!(
                "fmi2Instantiate: internal error (panic): {}",
                panic_message(payload.as_ref())
            );
            let _ = catch_unwind(AssertUnwindSafe(|| {
                fallback.log(fmi2Fatal, LogCategory::StatusError, &message)
            }));
            null_mut()
        }
    }
}

/// # Safety
/// See the module documentation; `c` is not used after this call.
pub unsafe fn fmi2_free_instance(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    // SAFETY: a non-null component is the pointer of a `Box<Instance>` from fmi2Instantiate,
    // freed here exactly once.
    let instance = unsafe { Box::from_raw(c.cast::<Instance>()) };
    let _ = catch_unwind(AssertUnwindSafe(move || instance.free()));
}

// -------------------------------------------------------------------------------------------
// Initialization, termination, reset.

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_setup_experiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let tolerance = (toleranceDefined != fmi2False).then_some(tolerance);
    let stop_time = (stopTimeDefined != fmi2False).then_some(stopTime);
    guarded(instance, Function::SetupExperiment, |i| {
        i.setup_experiment(tolerance, startTime, stop_time)
    })
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_enter_initialization_mode(c: fmi2Component) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    guarded(instance, Function::EnterInitializationMode, |i| {
        i.enter_initialization_mode()
    })
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_exit_initialization_mode(c: fmi2Component) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    guarded(instance, Function::ExitInitializationMode, |i| {
        i.exit_initialization_mode()
    })
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_terminate(c: fmi2Component) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    guarded(instance, Function::Terminate, |i| i.terminate())
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_reset(c: fmi2Component) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    guarded(instance, Function::Reset, |i| i.reset())
}

// -------------------------------------------------------------------------------------------
// Getting and setting variable values.

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_get_real(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::GetReal;
    if let Err(message) =
        check_array(vr, nvr, "vr[]").and_then(|()| check_array(value, nvr, "value[]"))
    {
        return instance.invalid_argument(function, &message);
    }
    // SAFETY: both arrays have `nvr` elements (checked non-null when nvr > 0).
    let (vr, value) = unsafe { (input(vr, nvr), output(value, nvr)) };
    guarded(instance, function, |i| i.get_real(vr, value))
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_get_integer(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::GetInteger;
    if let Err(message) =
        check_array(vr, nvr, "vr[]").and_then(|()| check_array(value, nvr, "value[]"))
    {
        return instance.invalid_argument(function, &message);
    }
    // SAFETY: both arrays have `nvr` elements (checked non-null when nvr > 0).
    let (vr, value) = unsafe { (input(vr, nvr), output(value, nvr)) };
    guarded(instance, function, |i| i.get_integer(vr, value))
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_get_boolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::GetBoolean;
    if let Err(message) =
        check_array(vr, nvr, "vr[]").and_then(|()| check_array(value, nvr, "value[]"))
    {
        return instance.invalid_argument(function, &message);
    }
    // SAFETY: both arrays have `nvr` elements (checked non-null when nvr > 0).
    let (vr, value) = unsafe { (input(vr, nvr), output(value, nvr)) };
    guarded(instance, function, |i| i.get_boolean(vr, value))
}

/// The strings written to `value` stay valid until the next `fmi2GetString` on this
/// instance (or its reset, restore or free).
///
/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_get_string(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::GetString;
    if let Err(message) =
        check_array(vr, nvr, "vr[]").and_then(|()| check_array(value, nvr, "value[]"))
    {
        return instance.invalid_argument(function, &message);
    }
    // SAFETY: both arrays have `nvr` elements (checked non-null when nvr > 0).
    let (vr, value) = unsafe { (input(vr, nvr), output(value, nvr)) };
    guarded(instance, function, |i| i.get_string(vr, value))
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_set_real(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::SetReal;
    if let Err(message) =
        check_array(vr, nvr, "vr[]").and_then(|()| check_array(value, nvr, "value[]"))
    {
        return instance.invalid_argument(function, &message);
    }
    // SAFETY: both arrays have `nvr` elements (checked non-null when nvr > 0).
    let (vr, value) = unsafe { (input(vr, nvr), input(value, nvr)) };
    guarded(instance, function, |i| i.set_real(vr, value))
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_set_integer(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::SetInteger;
    if let Err(message) =
        check_array(vr, nvr, "vr[]").and_then(|()| check_array(value, nvr, "value[]"))
    {
        return instance.invalid_argument(function, &message);
    }
    // SAFETY: both arrays have `nvr` elements (checked non-null when nvr > 0).
    let (vr, value) = unsafe { (input(vr, nvr), input(value, nvr)) };
    guarded(instance, function, |i| i.set_integer(vr, value))
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_set_boolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::SetBoolean;
    if let Err(message) =
        check_array(vr, nvr, "vr[]").and_then(|()| check_array(value, nvr, "value[]"))
    {
        return instance.invalid_argument(function, &message);
    }
    // SAFETY: both arrays have `nvr` elements (checked non-null when nvr > 0).
    let (vr, value) = unsafe { (input(vr, nvr), input(value, nvr)) };
    guarded(instance, function, |i| i.set_boolean(vr, value))
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_set_string(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::SetString;
    if let Err(message) =
        check_array(vr, nvr, "vr[]").and_then(|()| check_array(value, nvr, "value[]"))
    {
        return instance.invalid_argument(function, &message);
    }
    // SAFETY: both arrays have `nvr` elements (checked non-null when nvr > 0).
    let (vr, value) = unsafe { (input(vr, nvr), input(value, nvr)) };
    let values: Vec<Option<&CStr>> = value
        .iter()
        // SAFETY: each string is NULL or NUL-terminated and lives across the call.
        .map(|&text| unsafe { c_str(text) })
        .collect();
    guarded(instance, function, |i| i.set_string(vr, &values))
}

// -------------------------------------------------------------------------------------------
// FMU state.

/// # Safety
/// See the module documentation; `FMUstate` is NULL or points to the importer's
/// `fmi2FMUstate`.
pub unsafe fn fmi2_get_fmu_state(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::GetFMUstate;
    if FMUstate.is_null() {
        return instance.invalid_argument(function, "Invalid argument FMUstate = NULL.");
    }
    // SAFETY: `FMUstate` is non-null and points to the importer's variable.
    let slot = unsafe { state_slot(FMUstate) };
    guarded(instance, function, |i| i.get_fmu_state(slot))
}

/// `FMUstate` is only compared with the states the instance handed out.
///
/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_set_fmu_state(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    guarded(instance, Function::SetFMUstate, |i| {
        i.set_fmu_state(FMUstate)
    })
}

/// A NULL `FMUstate`, or one pointing to NULL, is accepted and does nothing.
///
/// # Safety
/// See the module documentation; `FMUstate` is NULL or points to the importer's
/// `fmi2FMUstate`.
pub unsafe fn fmi2_free_fmu_state(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::FreeFMUstate;
    if FMUstate.is_null() {
        return guarded(instance, function, |i| i.free_fmu_state(&mut null_mut()));
    }
    // SAFETY: `FMUstate` is non-null and points to the importer's variable.
    let slot = unsafe { state_slot(FMUstate) };
    guarded(instance, function, |i| i.free_fmu_state(slot))
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_serialized_fmu_state_size(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::SerializedFMUstateSize;
    // SAFETY: `size` is NULL or points to the importer's writable size_t.
    let Some(size) = (unsafe { size.as_mut() }) else {
        return instance.invalid_argument(function, "Invalid argument size = NULL.");
    };
    guarded(instance, function, |i| {
        i.serialized_fmu_state_size(FMUstate, size)
    })
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_serialize_fmu_state(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::SerializeFMUstate;
    let bytes = serializedState.cast::<u8>();
    if let Err(message) = check_array(bytes, size, "serializedState") {
        return instance.invalid_argument(function, &message);
    }
    // SAFETY: `serializedState` has `size` writable bytes (checked non-null when size > 0).
    let buffer = unsafe { output(bytes, size) };
    guarded(instance, function, |i| {
        i.serialize_fmu_state(FMUstate, buffer)
    })
}

/// # Safety
/// See the module documentation; `FMUstate` is NULL or points to the importer's
/// `fmi2FMUstate`.
pub unsafe fn fmi2_deserialize_fmu_state(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::DeSerializeFMUstate;
    let bytes = serializedState.cast::<u8>();
    if let Err(message) = check_array(bytes, size, "serializedState") {
        return instance.invalid_argument(function, &message);
    }
    if FMUstate.is_null() {
        return instance.invalid_argument(function, "Invalid argument FMUstate = NULL.");
    }
    // SAFETY: `serializedState` has `size` readable bytes (checked non-null when size > 0).
    let bytes = unsafe { input(bytes, size) };
    // SAFETY: `FMUstate` is non-null and points to the importer's variable.
    let slot = unsafe { state_slot(FMUstate) };
    guarded(instance, function, |i| i.deserialize_fmu_state(bytes, slot))
}

// -------------------------------------------------------------------------------------------
// Derivatives.

/// dvUnknown = J dvKnown at the current communication point ([`Instance::get_directional_derivative`]).
///
/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_get_directional_derivative(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::GetDirectionalDerivative;
    if let Err(message) = check_array(vUnknown_ref, nUnknown, "vUnknown_ref[]")
        .and_then(|()| check_array(dvUnknown, nUnknown, "dvUnknown[]"))
        .and_then(|()| check_array(vKnown_ref, nKnown, "vKnown_ref[]"))
        .and_then(|()| check_array(dvKnown, nKnown, "dvKnown[]"))
    {
        return instance.invalid_argument(function, &message);
    }
    // SAFETY: the unknowns' arrays have `nUnknown` elements, the knowns' `nKnown` (checked
    // non-null when the count is > 0).
    let (unknowns, knowns, seed, out) = unsafe {
        (
            input(vUnknown_ref, nUnknown),
            input(vKnown_ref, nKnown),
            input(dvKnown, nKnown),
            output(dvUnknown, nUnknown),
        )
    };
    guarded(instance, function, |i| {
        i.get_directional_derivative(unknowns, knowns, seed, out)
    })
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_set_real_input_derivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::SetRealInputDerivatives;
    if let Err(message) = check_array(vr, nvr, "vr[]")
        .and_then(|()| check_array(order, nvr, "order[]"))
        .and_then(|()| check_array(value, nvr, "value[]"))
    {
        return instance.invalid_argument(function, &message);
    }
    // SAFETY: the three arrays have `nvr` elements (checked non-null when nvr > 0).
    let (vr, order, value) = unsafe { (input(vr, nvr), input(order, nvr), input(value, nvr)) };
    guarded(instance, function, |i| {
        i.set_real_input_derivatives(vr, order, value)
    })
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_get_real_output_derivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::GetRealOutputDerivatives;
    if let Err(message) = check_array(vr, nvr, "vr[]")
        .and_then(|()| check_array(order, nvr, "order[]"))
        .and_then(|()| check_array(value, nvr, "value[]"))
    {
        return instance.invalid_argument(function, &message);
    }
    // SAFETY: the three arrays have `nvr` elements (checked non-null when nvr > 0).
    let (vr, order, value) = unsafe { (input(vr, nvr), input(order, nvr), output(value, nvr)) };
    guarded(instance, function, |i| {
        i.get_real_output_derivatives(vr, order, value)
    })
}

// -------------------------------------------------------------------------------------------
// Stepping and status.

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_do_step(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    guarded(instance, Function::DoStep, |i| {
        i.do_step(
            currentCommunicationPoint,
            communicationStepSize,
            noSetFMUStatePriorToCurrentPoint != fmi2False,
        )
    })
}

/// Always `fmi2Error`: `fmi2DoStep` is synchronous, so there is never a step to cancel.
///
/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_cancel_step(c: fmi2Component) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    guarded(instance, Function::CancelStep, |i| i.cancel_step())
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_get_status(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::GetStatus;
    // SAFETY: `value` is NULL or points to the importer's writable fmi2Status.
    let Some(value) = (unsafe { value.as_mut() }) else {
        return instance.invalid_argument(function, "Invalid argument value = NULL.");
    };
    guarded(instance, function, |i| i.get_status(s, value))
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_get_real_status(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::GetRealStatus;
    // SAFETY: `value` is NULL or points to the importer's writable fmi2Real.
    let Some(value) = (unsafe { value.as_mut() }) else {
        return instance.invalid_argument(function, "Invalid argument value = NULL.");
    };
    guarded(instance, function, |i| i.get_real_status(s, value))
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_get_integer_status(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::GetIntegerStatus;
    // SAFETY: `value` is NULL or points to the importer's writable fmi2Integer.
    let Some(value) = (unsafe { value.as_mut() }) else {
        return instance.invalid_argument(function, "Invalid argument value = NULL.");
    };
    guarded(instance, function, |i| i.get_integer_status(s, value))
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_get_boolean_status(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::GetBooleanStatus;
    // SAFETY: `value` is NULL or points to the importer's writable fmi2Boolean.
    let Some(value) = (unsafe { value.as_mut() }) else {
        return instance.invalid_argument(function, "Invalid argument value = NULL.");
    };
    guarded(instance, function, |i| i.get_boolean_status(s, value))
}

/// # Safety
/// See the module documentation.
pub unsafe fn fmi2_get_string_status(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    // SAFETY: `c` is NULL or a live component.
    let Some(instance) = (unsafe { instance(c) }) else {
        return fmi2Error;
    };
    let function = Function::GetStringStatus;
    // SAFETY: `value` is NULL or points to the importer's writable fmi2String.
    let Some(value) = (unsafe { value.as_mut() }) else {
        return instance.invalid_argument(function, "Invalid argument value = NULL.");
    };
    guarded(instance, function, |i| i.get_string_status(s, value))
}

// -------------------------------------------------------------------------------------------
// The export macro.

/// Exports the 34 FMI 2.0 Co-Simulation functions from the invoking library, with `factory`
/// (a [`SlaveFactory`] expression) creating the slave of
/// each `fmi2Instantiate`. Invoke it once per library; see the documentation of
/// [`crate::fmi2`] for why this is a macro.
///
/// ```text
/// ked_fmu::export_fmi2!(crate::fmu::create_slave);          // fmi2DoStep, ...
/// ked_fmu::export_fmi2!(my_factory, prefix = "MyModel_");   // MyModel_fmi2DoStep, ...
/// ```
///
/// Each exported function is one call of its counterpart in [`crate::fmi2::ffi`]; the
/// generated module carries `#[allow(unsafe_code)]`, so the invoking crate may keep
/// `#![deny(unsafe_code)]`.
#[macro_export]
macro_rules! export_fmi2 {
    ($factory:expr) => {
        $crate::export_fmi2!($factory, prefix = "");
    };
    ($factory:expr, prefix = $prefix:literal) => {
        /// The factory behind the exported `fmi2Instantiate`.
        #[doc(hidden)]
        const __KED_FMI2_FACTORY: $crate::fmi2::slave::SlaveFactory = $factory;

        /// The exported FMI 2.0 functions (generated by `export_fmi2!`).
        #[doc(hidden)]
        #[allow(unsafe_code, non_snake_case)]
        pub mod __fmi2_exports {
            use ::std::ffi::c_char;
            use $crate::fmi2::ffi;
            use $crate::fmi2::types::{
                fmi2Boolean, fmi2Byte, fmi2CallbackFunctions, fmi2Component, fmi2FMUstate,
                fmi2Integer, fmi2Real, fmi2Status, fmi2StatusKind, fmi2String, fmi2Type,
                fmi2ValueReference,
            };

            #[unsafe(export_name = concat!($prefix, "fmi2GetTypesPlatform"))]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                ffi::fmi2_get_types_platform()
            }

            #[unsafe(export_name = concat!($prefix, "fmi2GetVersion"))]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                ffi::fmi2_get_version()
            }

            #[unsafe(export_name = concat!($prefix, "fmi2SetDebugLogging"))]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: fmi2Component,
                loggingOn: fmi2Boolean,
                nCategories: usize,
                categories: *const fmi2String,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_set_debug_logging`.
                unsafe { ffi::fmi2_set_debug_logging(c, loggingOn, nCategories, categories) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2Instantiate"))]
            pub unsafe extern "C" fn fmi2Instantiate(
                instanceName: fmi2String,
                fmuType: fmi2Type,
                fmuGUID: fmi2String,
                fmuResourceLocation: fmi2String,
                functions: *const fmi2CallbackFunctions,
                visible: fmi2Boolean,
                loggingOn: fmi2Boolean,
            ) -> fmi2Component {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_instantiate`.
                unsafe {
                    ffi::fmi2_instantiate(
                        instanceName,
                        fmuType,
                        fmuGUID,
                        fmuResourceLocation,
                        functions,
                        visible,
                        loggingOn,
                        super::__KED_FMI2_FACTORY,
                    )
                }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2FreeInstance"))]
            pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_free_instance`.
                unsafe { ffi::fmi2_free_instance(c) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2SetupExperiment"))]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: fmi2Component,
                toleranceDefined: fmi2Boolean,
                tolerance: fmi2Real,
                startTime: fmi2Real,
                stopTimeDefined: fmi2Boolean,
                stopTime: fmi2Real,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_setup_experiment`.
                unsafe {
                    ffi::fmi2_setup_experiment(
                        c,
                        toleranceDefined,
                        tolerance,
                        startTime,
                        stopTimeDefined,
                        stopTime,
                    )
                }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2EnterInitializationMode"))]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_enter_initialization_mode`.
                unsafe { ffi::fmi2_enter_initialization_mode(c) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2ExitInitializationMode"))]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_exit_initialization_mode`.
                unsafe { ffi::fmi2_exit_initialization_mode(c) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2Terminate"))]
            pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_terminate`.
                unsafe { ffi::fmi2_terminate(c) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2Reset"))]
            pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_reset`.
                unsafe { ffi::fmi2_reset(c) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2GetReal"))]
            pub unsafe extern "C" fn fmi2GetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                nvr: usize,
                value: *mut fmi2Real,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_get_real`.
                unsafe { ffi::fmi2_get_real(c, vr, nvr, value) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2GetInteger"))]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                nvr: usize,
                value: *mut fmi2Integer,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_get_integer`.
                unsafe { ffi::fmi2_get_integer(c, vr, nvr, value) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2GetBoolean"))]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                nvr: usize,
                value: *mut fmi2Boolean,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_get_boolean`.
                unsafe { ffi::fmi2_get_boolean(c, vr, nvr, value) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2GetString"))]
            pub unsafe extern "C" fn fmi2GetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                nvr: usize,
                value: *mut fmi2String,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_get_string`.
                unsafe { ffi::fmi2_get_string(c, vr, nvr, value) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2SetReal"))]
            pub unsafe extern "C" fn fmi2SetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                nvr: usize,
                value: *const fmi2Real,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_set_real`.
                unsafe { ffi::fmi2_set_real(c, vr, nvr, value) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2SetInteger"))]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                nvr: usize,
                value: *const fmi2Integer,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_set_integer`.
                unsafe { ffi::fmi2_set_integer(c, vr, nvr, value) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2SetBoolean"))]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                nvr: usize,
                value: *const fmi2Boolean,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_set_boolean`.
                unsafe { ffi::fmi2_set_boolean(c, vr, nvr, value) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2SetString"))]
            pub unsafe extern "C" fn fmi2SetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                nvr: usize,
                value: *const fmi2String,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_set_string`.
                unsafe { ffi::fmi2_set_string(c, vr, nvr, value) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2GetFMUstate"))]
            pub unsafe extern "C" fn fmi2GetFMUstate(
                c: fmi2Component,
                FMUstate: *mut fmi2FMUstate,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_get_fmu_state`.
                unsafe { ffi::fmi2_get_fmu_state(c, FMUstate) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2SetFMUstate"))]
            pub unsafe extern "C" fn fmi2SetFMUstate(
                c: fmi2Component,
                FMUstate: fmi2FMUstate,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_set_fmu_state`.
                unsafe { ffi::fmi2_set_fmu_state(c, FMUstate) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2FreeFMUstate"))]
            pub unsafe extern "C" fn fmi2FreeFMUstate(
                c: fmi2Component,
                FMUstate: *mut fmi2FMUstate,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_free_fmu_state`.
                unsafe { ffi::fmi2_free_fmu_state(c, FMUstate) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2SerializedFMUstateSize"))]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: fmi2Component,
                FMUstate: fmi2FMUstate,
                size: *mut usize,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_serialized_fmu_state_size`.
                unsafe { ffi::fmi2_serialized_fmu_state_size(c, FMUstate, size) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2SerializeFMUstate"))]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: fmi2Component,
                FMUstate: fmi2FMUstate,
                serializedState: *mut fmi2Byte,
                size: usize,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_serialize_fmu_state`.
                unsafe { ffi::fmi2_serialize_fmu_state(c, FMUstate, serializedState, size) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2DeSerializeFMUstate"))]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: fmi2Component,
                serializedState: *const fmi2Byte,
                size: usize,
                FMUstate: *mut fmi2FMUstate,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_deserialize_fmu_state`.
                unsafe { ffi::fmi2_deserialize_fmu_state(c, serializedState, size, FMUstate) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2GetDirectionalDerivative"))]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: fmi2Component,
                vUnknown_ref: *const fmi2ValueReference,
                nUnknown: usize,
                vKnown_ref: *const fmi2ValueReference,
                nKnown: usize,
                dvKnown: *const fmi2Real,
                dvUnknown: *mut fmi2Real,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_get_directional_derivative`.
                unsafe {
                    ffi::fmi2_get_directional_derivative(
                        c,
                        vUnknown_ref,
                        nUnknown,
                        vKnown_ref,
                        nKnown,
                        dvKnown,
                        dvUnknown,
                    )
                }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2SetRealInputDerivatives"))]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                nvr: usize,
                order: *const fmi2Integer,
                value: *const fmi2Real,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_set_real_input_derivatives`.
                unsafe { ffi::fmi2_set_real_input_derivatives(c, vr, nvr, order, value) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2GetRealOutputDerivatives"))]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                nvr: usize,
                order: *const fmi2Integer,
                value: *mut fmi2Real,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_get_real_output_derivatives`.
                unsafe { ffi::fmi2_get_real_output_derivatives(c, vr, nvr, order, value) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2DoStep"))]
            pub unsafe extern "C" fn fmi2DoStep(
                c: fmi2Component,
                currentCommunicationPoint: fmi2Real,
                communicationStepSize: fmi2Real,
                noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_do_step`.
                unsafe {
                    ffi::fmi2_do_step(
                        c,
                        currentCommunicationPoint,
                        communicationStepSize,
                        noSetFMUStatePriorToCurrentPoint,
                    )
                }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2CancelStep"))]
            pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_cancel_step`.
                unsafe { ffi::fmi2_cancel_step(c) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2GetStatus"))]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: fmi2Component,
                s: fmi2StatusKind,
                value: *mut fmi2Status,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_get_status`.
                unsafe { ffi::fmi2_get_status(c, s, value) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2GetRealStatus"))]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: fmi2Component,
                s: fmi2StatusKind,
                value: *mut fmi2Real,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_get_real_status`.
                unsafe { ffi::fmi2_get_real_status(c, s, value) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2GetIntegerStatus"))]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: fmi2Component,
                s: fmi2StatusKind,
                value: *mut fmi2Integer,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_get_integer_status`.
                unsafe { ffi::fmi2_get_integer_status(c, s, value) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2GetBooleanStatus"))]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: fmi2Component,
                s: fmi2StatusKind,
                value: *mut fmi2Boolean,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_get_boolean_status`.
                unsafe { ffi::fmi2_get_boolean_status(c, s, value) }
            }

            #[unsafe(export_name = concat!($prefix, "fmi2GetStringStatus"))]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: fmi2Component,
                s: fmi2StatusKind,
                value: *mut fmi2String,
            ) -> fmi2Status {
                // SAFETY: the importer's contract of the FMI 2.0 standard is the one of
                // `ffi::fmi2_get_string_status`.
                unsafe { ffi::fmi2_get_string_status(c, s, value) }
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn platform_and_version() {
        // SAFETY: both return pointers to static NUL-terminated strings.
        unsafe {
            assert_eq!(CStr::from_ptr(fmi2_get_types_platform()), c"default");
            assert_eq!(CStr::from_ptr(fmi2_get_version()), c"2.0");
        }
    }

    #[test]
    fn null_component_is_an_error_and_free_is_a_no_op() {
        // SAFETY: NULL components and arguments are part of the contract.
        unsafe {
            fmi2_free_instance(null_mut());
            assert_eq!(fmi2_do_step(null_mut(), 0.0, 0.1, 0), fmi2Error);
            assert_eq!(
                fmi2_get_real(null_mut(), std::ptr::null(), 0, null_mut()),
                fmi2Error
            );
            assert_eq!(fmi2_free_fmu_state(null_mut(), null_mut()), fmi2Error);
            assert!(
                fmi2_instantiate(
                    c"x".as_ptr(),
                    fmi2Type::fmi2CoSimulation,
                    c"guid".as_ptr(),
                    std::ptr::null(),
                    std::ptr::null(),
                    0,
                    0,
                    crate::fmi2::test_slave::create,
                )
                .is_null()
            );
        }
    }

    #[test]
    fn array_checks() {
        assert!(check_array::<f64>(std::ptr::null(), 0, "v").is_ok());
        assert_eq!(
            check_array::<f64>(std::ptr::null(), 1, "value[]"),
            Err("Invalid argument value[] = NULL.".to_owned())
        );
        let x = 0.0f64;
        assert!(check_array(&x as *const f64, usize::MAX / 4, "v").is_err());
    }
}
